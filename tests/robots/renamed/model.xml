<!--
  renamed: a 6-joint hobby arm (a Koch-like leader/follower layout) whose joint names differ from the shipped
  arm's and whose actuators are named `<joint>_act` (tests/test_own_robots.py). XL430-W250s at the shoulder and
  elbow, XL330-M288s at the wrist and the (hinged) gripper, a `tool` site. Primitive geoms, no contacts.

  XL430-W250 (11.1 V): stall 1.4 N m, no-load 5.97 rad/s -> damping 0.23 N m s/rad, kp 6.45 N m/rad.
  XL330-M288 (5 V): stall 0.52 N m, no-load 103 rpm = 10.8 rad/s -> damping 0.52 / 10.8 = 0.048 N m s/rad;
  kp = 6.25 x (0.52 / 885) x (4096 / 2 pi) = 2.39 N m/rad. Armature: reflected rotor inertia estimates
  (0.004 and 0.001 kg m^2).
-->
<mujoco model="renamed">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="renamed">
      <geom contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
      <site size="0.005" rgba="1 0.3 0.1 1"/>
      <default class="xl430">
        <joint damping="0.23" armature="0.004"/>
        <position kp="6.45" forcerange="-1.4 1.4" inheritrange="1"/>
      </default>
      <default class="xl330">
        <joint damping="0.048" armature="0.001"/>
        <position kp="2.39" forcerange="-0.52 0.52" inheritrange="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" rgba="0.2 0.3 0.4 1" contype="0" conaffinity="0"/>
    <body name="base" childclass="renamed">
      <geom name="base_plate" type="box" size="0.04 0.04 0.005" pos="0 0 0.005" mass="0.15"/>
      <body name="pan_link" pos="0 0 0.04">
        <joint name="shoulder_pan" class="xl430" axis="0 0 1" range="-2.618 2.618"/>
        <geom name="pan_servo" type="box" size="0.0143 0.0178 0.017" pos="0 0 0.01" mass="0.057"/>
        <body name="upper_arm" pos="0 0 0.03">
          <joint name="shoulder_lift" class="xl430" axis="0 1 0" range="-1.745 1.745"/>
          <geom name="upper_arm_link" type="capsule" fromto="0 0 0 0 0 0.108" size="0.008" mass="0.03"/>
          <geom name="elbow_servo" type="box" size="0.0143 0.0178 0.017" pos="0 0 0.108" mass="0.057"/>
          <body name="forearm" pos="0 0 0.108">
            <joint name="elbow_flex" class="xl430" axis="0 1 0" range="-2.53 1.57"/>
            <geom name="forearm_link" type="capsule" fromto="0 0 0 0 0 0.1" size="0.007" mass="0.02"/>
            <geom name="wrist_servo" type="box" size="0.0101 0.0115 0.0101" pos="0 0 0.1" mass="0.018"/>
            <body name="wrist" pos="0 0 0.1">
              <joint name="wrist_flex" class="xl330" axis="0 1 0" range="-1.92 1.92"/>
              <geom name="roll_servo" type="box" size="0.0101 0.0101 0.0115" pos="0 0 0.02" mass="0.018"/>
              <body name="hand" pos="0 0 0.035">
                <joint name="wrist_roll" class="xl330" axis="0 0 1" range="-2.79 2.79"/>
                <geom name="hand_plate" type="box" size="0.02 0.012 0.003" mass="0.012"/>
                <geom name="gripper_servo" type="box" size="0.0101 0.0115 0.0101" pos="0.015 0 0.012" mass="0.018"/>
                <site name="tool" pos="0 0 0.05"/>
                <body name="jaw" pos="0.015 0 0.012">
                  <joint name="gripper" class="xl330" axis="0 1 0" range="-0.17 1.75"/>
                  <geom name="jaw_link" type="box" size="0.003 0.01 0.025" pos="0 0 0.025" mass="0.008"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="shoulder_pan_act" class="xl430" joint="shoulder_pan"/>
    <position name="shoulder_lift_act" class="xl430" joint="shoulder_lift"/>
    <position name="elbow_flex_act" class="xl430" joint="elbow_flex"/>
    <position name="wrist_flex_act" class="xl330" joint="wrist_flex"/>
    <position name="wrist_roll_act" class="xl330" joint="wrist_roll"/>
    <position name="gripper_act" class="xl330" joint="gripper"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -0.3 1.2 0.6 0 0.3" ctrl="0 -0.3 1.2 0.6 0 0.3"/>
  </keyframe>
</mujoco>
