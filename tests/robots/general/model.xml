<!--
  general: a 4-joint test arm driven by <general> actuators (tests/test_own_robots.py). base, shoulder and elbow
  are position servos written as <general> (gainprm = kp, biasprm = 0 -kp 0, an XM430-W350's numbers: kp 18.9
  N m/rad, stall 4.1 N m, damping 0.85 N m s/rad); the wrist is a torque-controlled XL430-W250 (a <motor>,
  ctrl = torque in N m, 1.4 N m stall): the sim closes the PD around it with the robot file's `gains`.
  Primitive geoms, no contacts; a `tool` site.
-->
<mujoco model="general">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="general_arm">
      <geom contype="0" conaffinity="0" rgba="0.6 0.65 0.7 1"/>
      <site size="0.005" rgba="1 0.3 0.1 1"/>
      <default class="xm430">
        <joint damping="0.85" armature="0.01"/>
        <general gaintype="fixed" biastype="affine" gainprm="18.9" biasprm="0 -18.9 0" forcerange="-4.1 4.1"/>
      </default>
      <default class="xl430_torque">
        <joint damping="0.23" armature="0.004"/>
        <motor gear="1" ctrlrange="-1.4 1.4" forcerange="-1.4 1.4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" rgba="0.2 0.3 0.4 1" contype="0" conaffinity="0"/>
    <body name="base_link" childclass="general_arm">
      <geom name="base_plate" type="cylinder" size="0.05 0.005" pos="0 0 0.005" mass="0.2"/>
      <body name="turntable" pos="0 0 0.06">
        <joint name="base" class="xm430" axis="0 0 1" range="-2.967 2.967"/>
        <geom name="shoulder_servo" type="box" size="0.0143 0.0233 0.017" pos="0 0 0.02" mass="0.1"/>
        <body name="upper_arm" pos="0 0 0.035">
          <joint name="shoulder" class="xm430" axis="0 1 0" range="-1.833 1.833"/>
          <geom name="upper_arm_link" type="capsule" fromto="0 0 0 0 0 0.13" size="0.01" mass="0.05"/>
          <geom name="elbow_servo" type="box" size="0.0143 0.0233 0.017" pos="0 0 0.13" mass="0.082"/>
          <body name="forearm" pos="0 0 0.13">
            <joint name="elbow" class="xm430" axis="0 1 0" range="-2.443 2.443"/>
            <geom name="forearm_link" type="capsule" fromto="0 0 0 0 0 0.11" size="0.008" mass="0.04"/>
            <geom name="wrist_servo" type="box" size="0.0143 0.0178 0.017" pos="0 0 0.11" mass="0.057"/>
            <body name="hand" pos="0 0 0.11">
              <joint name="wrist" class="xl430_torque" axis="0 1 0" range="-2.094 2.094"/>
              <geom name="hand_link" type="capsule" fromto="0 0 0 0 0 0.05" size="0.007" mass="0.025"/>
              <site name="tool" pos="0 0 0.06"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="base" class="xm430" joint="base" ctrlrange="-2.967 2.967"/>
    <general name="shoulder" class="xm430" joint="shoulder" ctrlrange="-1.833 1.833"/>
    <general name="elbow" class="xm430" joint="elbow" ctrlrange="-2.443 2.443"/>
    <motor name="wrist" class="xl430_torque" joint="wrist"/>
  </actuator>

  <keyframe>
    <!-- The wrist's motor gives no torque at rest (ctrl 0): at home the hand hangs straight down, where gravity
         holds it (a damped pendulum) until the sim's PD takes over. -->
    <key name="home" qpos="0 0.2 1.0 1.94" ctrl="0 0.2 1.0 0"/>
  </keyframe>
</mujoco>
