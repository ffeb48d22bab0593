<!-- A three-finger tendon hand that is none of ours (a test fixture), built as the Pupin
     hand is: each finger's flexor runs from a servo drum (a slide joint wound by a
     position servo, gear 1/r_w with r_w = 5 mm, 4 mm on the thumb) through a series spring
     (springlength "0 L": taut at the straight finger) over guide sites on the palm and
     the proximal link to its anchor on the distal link; the thumb also swings on an
     abduction joint turned by a motor. The actuators are listed in an order of their own
     (the joint motor first, the drums not in tendon order): 4 actuators, 3 tendons. It
     asks for capstan friction mu = 0.1 at the guides. -->
<mujoco model="hand3">
  <compiler angle="radian"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <custom>
    <numeric name="pulley_friction" data="0.1"/>
  </custom>
  <default>
    <joint damping="0.002" armature="1e-5"/>
    <geom contype="0" conaffinity="0" density="1000"/>
    <site size="0.002"/>
    <default class="drum">
      <!-- the drum at the cable: armature = rotor inertia / r_w^2, damping = servo
           back-EMF (stall torque / no-load speed) / r_w^2 -->
      <joint type="slide" axis="-1 0 0" damping="2400" armature="0.04" stiffness="0"/>
    </default>
    <default class="drum_servo">
      <position gear="200" kp="5" kv="0.05" forcerange="-0.3 0.3" ctrlrange="-0.5 12"/>
    </default>
  </default>
  <worldbody>
    <body name="forearm" pos="0 0 0.2">
      <geom type="box" size="0.03 0.04 0.008"/>
      <site name="thumb_guide" pos="0.0 -0.03 -0.01"/>
      <site name="index_guide" pos="0.0 0.02 -0.01"/>
      <site name="middle_guide" pos="0.0 0.0 -0.01"/>
      <body name="thumb_drum_body" pos="-0.08 -0.03 -0.01">
        <joint name="thumb_drum" class="drum"/>
        <geom type="sphere" size="0.004"/>
        <site name="thumb_drum_site"/>
      </body>
      <body name="index_drum_body" pos="-0.08 0.02 -0.01">
        <joint name="index_drum" class="drum"/>
        <geom type="sphere" size="0.004"/>
        <site name="index_drum_site"/>
      </body>
      <body name="middle_drum_body" pos="-0.08 0 -0.01">
        <joint name="middle_drum" class="drum"/>
        <geom type="sphere" size="0.004"/>
        <site name="middle_drum_site"/>
      </body>
      <body name="thumb_metacarpal" pos="0.03 -0.03 0">
        <joint name="thumb_abd" axis="0 0 1" range="-0.5 0.5" stiffness="0.02"/>
        <geom type="sphere" size="0.006"/>
        <body name="thumb_proximal" pos="0.01 0 0">
          <joint name="thumb_mcp" axis="0 1 0" range="0 1.4" stiffness="0.02"/>
          <geom type="capsule" fromto="0 0 0 0.035 0 0" size="0.006"/>
          <site name="thumb_flex_p" pos="0.018 0 -0.008"/>
          <body name="thumb_distal" pos="0.035 0 0">
            <joint name="thumb_pip" axis="0 1 0" range="0 1.4" stiffness="0.01"/>
            <geom type="capsule" fromto="0 0 0 0.025 0 0" size="0.005"/>
            <site name="thumb_flex_end" pos="0.012 0 -0.007"/>
            <site name="thumb_tip" pos="0.03 0 0"/>
          </body>
        </body>
      </body>
      <body name="index_proximal" pos="0.03 0.02 0">
        <joint name="index_mcp" axis="0 1 0" range="0 1.4" stiffness="0.02"/>
        <geom type="capsule" fromto="0 0 0 0.04 0 0" size="0.006"/>
        <site name="index_flex_p" pos="0.02 0 -0.008"/>
        <body name="index_distal" pos="0.04 0 0">
          <joint name="index_pip" axis="0 1 0" range="0 1.4" stiffness="0.01"/>
          <geom type="capsule" fromto="0 0 0 0.03 0 0" size="0.005"/>
          <site name="index_flex_end" pos="0.015 0 -0.007"/>
          <site name="index_tip" pos="0.035 0 0"/>
        </body>
      </body>
      <body name="middle_proximal" pos="0.03 0 0">
        <joint name="middle_mcp" axis="0 1 0" range="0 1.4" stiffness="0.02"/>
        <geom type="capsule" fromto="0 0 0 0.045 0 0" size="0.006"/>
        <site name="middle_flex_p" pos="0.022 0 -0.008"/>
        <body name="middle_distal" pos="0.045 0 0">
          <joint name="middle_pip" axis="0 1 0" range="0 1.4" stiffness="0.01"/>
          <geom type="capsule" fromto="0 0 0 0.032 0 0" size="0.005"/>
          <site name="middle_flex_end" pos="0.016 0 -0.007"/>
          <site name="middle_tip" pos="0.037 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="thumb_flexor" stiffness="1500" springlength="0 0.1670517088" width="0.0008">
      <site site="thumb_drum_site"/><site site="thumb_guide"/><site site="thumb_flex_p"/>
      <site site="thumb_flex_end"/>
    </spatial>
    <spatial name="index_flexor" stiffness="1500" springlength="0 0.1650542668" width="0.0008">
      <site site="index_drum_site"/><site site="index_guide"/><site site="index_flex_p"/>
      <site site="index_flex_end"/>
    </spatial>
    <spatial name="middle_flexor" stiffness="1500" springlength="0 0.1710512657" width="0.0008">
      <site site="middle_drum_site"/><site site="middle_guide"/><site site="middle_flex_p"/>
      <site site="middle_flex_end"/>
    </spatial>
  </tendon>
  <actuator>
    <motor name="thumb_abd_motor" joint="thumb_abd" ctrlrange="-0.2 0.2"/>
    <position name="middle_drum_servo" joint="middle_drum" class="drum_servo"/>
    <!-- the thumb's drum is smaller, 4 mm: so the drums differ, and the hand has no
         one drum radius -->
    <position name="thumb_drum_servo" joint="thumb_drum" class="drum_servo" gear="250"/>
    <position name="index_drum_servo" joint="index_drum" class="drum_servo"/>
  </actuator>
</mujoco>
