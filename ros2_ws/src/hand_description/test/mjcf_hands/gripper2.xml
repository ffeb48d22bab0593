<!-- A two-finger tendon gripper that is none of ours (a test fixture). Each finger's
     flexor, pulled by a tendon motor, runs from the palm along the proximal link and
     is wound round a 6 mm pulley geom on the distal joint (anchored on top of it, so its
     arm there is the pulley radius); a passive elastic extensor over the knuckles (wrap
     sites only, no actuator) straightens the finger. The palm turns on a wrist joint
     with a position servo: 4 tendons, 3 actuators. It asks for no capstan friction and
     runs at its own 500 Hz. -->
<mujoco model="gripper2">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <default>
    <joint damping="0.002" armature="1e-5"/>
    <geom contype="0" conaffinity="0" density="1000"/>
    <site size="0.002"/>
  </default>
  <worldbody>
    <body name="palm" pos="0 0 0.2">
      <joint name="wrist" type="hinge" axis="1 0 0" range="-1 1" damping="0.02"/>
      <geom type="box" size="0.02 0.03 0.008"/>
      <site name="left_flex_origin" pos="0.0 0.015 -0.01"/>
      <site name="left_ext_origin" pos="0.02 0.015 0.008"/>
      <site name="right_flex_origin" pos="0.0 -0.015 -0.01"/>
      <site name="right_ext_origin" pos="0.02 -0.015 0.008"/>
      <body name="left_proximal" pos="0.02 0.015 0">
        <joint name="left_mcp" axis="0 1 0" range="0 1.4" stiffness="0.02"/>
        <geom type="capsule" fromto="0 0 0 0.04 0 0" size="0.006"/>
        <site name="left_flex_p" pos="0.02 0 -0.008"/>
        <site name="left_ext_p" pos="0.04 0 0.008"/>
        <body name="left_distal" pos="0.04 0 0">
          <joint name="left_pip" axis="0 1 0" range="0 1.4" stiffness="0.01"/>
          <geom type="capsule" fromto="0 0 0 0.03 0 0" size="0.005"/>
          <geom name="left_pip_pulley" type="cylinder" size="0.006 0.004" zaxis="0 1 0"
                mass="0.001"/>
          <site name="left_pip_side" pos="0.01 0 -0.01"/>
          <site name="left_flex_end" pos="0 0 0.009"/>
          <site name="left_ext_end" pos="0.015 0 0.006"/>
          <site name="left_tip" pos="0.035 0 0"/>
        </body>
      </body>
      <body name="right_proximal" pos="0.02 -0.015 0">
        <joint name="right_mcp" axis="0 1 0" range="0 1.4" stiffness="0.02"/>
        <geom type="capsule" fromto="0 0 0 0.04 0 0" size="0.006"/>
        <site name="right_flex_p" pos="0.02 0 -0.008"/>
        <site name="right_ext_p" pos="0.04 0 0.008"/>
        <body name="right_distal" pos="0.04 0 0">
          <joint name="right_pip" axis="0 1 0" range="0 1.4" stiffness="0.01"/>
          <geom type="capsule" fromto="0 0 0 0.03 0 0" size="0.005"/>
          <geom name="right_pip_pulley" type="cylinder" size="0.006 0.004" zaxis="0 1 0"
                mass="0.001"/>
          <site name="right_pip_side" pos="0.01 0 -0.01"/>
          <site name="right_flex_end" pos="0 0 0.009"/>
          <site name="right_ext_end" pos="0.015 0 0.006"/>
          <site name="right_tip" pos="0.035 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="left_flexor" width="0.0008">
      <site site="left_flex_origin"/><site site="left_flex_p"/>
      <geom geom="left_pip_pulley" sidesite="left_pip_side"/><site site="left_flex_end"/>
    </spatial>
    <!-- elastic extensor: a spring at rest in the straight finger (MuJoCo's default
         springlength, the length at qpos0) -->
    <spatial name="left_extensor" width="0.0008" stiffness="50">
      <site site="left_ext_origin"/><site site="left_ext_p"/><site site="left_ext_end"/>
    </spatial>
    <spatial name="right_flexor" width="0.0008">
      <site site="right_flex_origin"/><site site="right_flex_p"/>
      <geom geom="right_pip_pulley" sidesite="right_pip_side"/><site site="right_flex_end"/>
    </spatial>
    <spatial name="right_extensor" width="0.0008" stiffness="50">
      <site site="right_ext_origin"/><site site="right_ext_p"/><site site="right_ext_end"/>
    </spatial>
  </tendon>
  <actuator>
    <!-- a motor pulls its tendon with -force (ctrl -20..0: 0..20 N) -->
    <motor name="left_flexor_motor" tendon="left_flexor" ctrlrange="-20 0"/>
    <position name="wrist_servo" joint="wrist" kp="2" kv="0.05" ctrlrange="-1 1"/>
    <motor name="right_flexor_motor" tendon="right_flexor" ctrlrange="-20 0"/>
  </actuator>
</mujoco>
