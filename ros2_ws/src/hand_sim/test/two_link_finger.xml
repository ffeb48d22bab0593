<mujoco model="two_link_finger">
  <option timestep="0.001"/>
  <worldbody>
    <body name="base">
      <site name="anchor" pos="0 0 -0.02"/>
      <body name="link1" pos="0 0 0">
        <joint name="knuckle" type="hinge" axis="0 1 0" range="0 1.5" limited="true"
               stiffness="0.01" damping="0.01"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.008" mass="0.02"/>
        <site name="s1" pos="0.03 0 -0.01"/>
        <body name="link2" pos="0.05 0 0">
          <joint name="middle_joint" type="hinge" axis="0 1 0" range="0 1.5" limited="true"
                 stiffness="0.01" damping="0.01"/>
          <geom type="capsule" fromto="0 0 0 0.04 0 0" size="0.007" mass="0.015"/>
          <site name="s2" pos="0.03 0 -0.008"/>
          <site name="finger_tip" pos="0.045 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flexor" width="0.001">
      <site site="anchor"/><site site="s1"/><site site="s2"/>
    </spatial>
  </tendon>
  <actuator>
    <motor name="flexor_motor" tendon="flexor" gear="1" ctrlrange="-5 0" ctrllimited="true"/>
  </actuator>
</mujoco>
