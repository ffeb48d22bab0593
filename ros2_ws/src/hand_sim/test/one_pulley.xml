<!-- The smallest tendon drive with a closed form (a test fixture): one link on a hinge,
     a cable from a fixed site wrapped round a 1 cm pulley on the link's axis (under it
     and up its far side, about 120 deg) to an anchor on the link above the axis, so the
     moment arm is the pulley radius, 1 cm, at every angle in the joint's range. The
     cable is a series spring stretched 1 cm at the start (springlength = path length -
     0.01 m, k = 1000 N/m: 10 N), and a tendon motor pulls it (ctrl -10: 10 N more).
     No gravity. -->
<mujoco model="one_pulley">
  <compiler angle="radian"/>
  <option gravity="0 0 0" timestep="0.001"/>
  <worldbody>
    <site name="origin" pos="-0.05 0 -0.01" size="0.002"/>
    <body name="link">
      <joint name="hinge" axis="0 1 0" range="-0.5 1" damping="0.01"/>
      <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.004" contype="0" conaffinity="0"/>
      <geom name="pulley" type="cylinder" size="0.01 0.003" zaxis="0 1 0" contype="0"
            conaffinity="0"/>
      <site name="side" pos="0.015 0 -0.015" size="0.001"/>
      <site name="anchor" pos="0 0 0.02" size="0.002"/>
      <site name="link_tip" pos="0.05 0 0" size="0.002"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="cable" stiffness="1000" springlength="0 0.0782644591" width="0.0005">
      <site site="origin"/><geom geom="pulley" sidesite="side"/><site site="anchor"/>
    </spatial>
  </tendon>
  <actuator>
    <motor name="pull" tendon="cable" ctrlrange="-10 0"/>
  </actuator>
</mujoco>
