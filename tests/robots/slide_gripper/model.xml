<!--
  slide_gripper: a test robot for `player robot init` and the own-robot chain (tests/test_own_robots.py).

  A 3-hinge arm of Dynamixel XM430-W350 servos (base yaw, shoulder and elbow pitch) with a parallel gripper: the
  left finger is a slide joint driven by an XL330-M288 through a rack and pinion; the right finger is a second
  slide joint tied to the left one by an <equality><joint> (a mimic finger: it is not driven). Primitive geoms
  only, no contacts (joint limits keep the arm in range).

  Numbers: XM430-W350 stall 4.1 N m, no-load 4.82 rad/s, so damping = 4.1 / 4.82 = 0.85 N m s/rad and kp = 18.9
  N m/rad (sim/README.md); XL330-M288 stall 0.52 N m on a 10 mm pinion = 52 N, held to 20 N of grip; finger
  damping = 20 N / 0.1 m/s. Armature: reflected rotor inertia estimates (0.01 kg m^2 for the XM430, a 0.02 kg
  effective mass for the rack).
-->
<mujoco model="slide_gripper">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="slide_gripper">
      <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.72 1"/>
      <site size="0.005" rgba="1 0.3 0.1 1"/>
      <default class="xm430">
        <joint type="hinge" damping="0.85" armature="0.01"/>
        <position kp="18.9" forcerange="-4.1 4.1" inheritrange="1"/>
      </default>
      <default class="finger">
        <joint type="slide" damping="200" armature="0.02"/>
        <position kp="2000" forcerange="-20 20" inheritrange="1"/>
        <geom type="box" size="0.004 0.008 0.02" mass="0.01"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" rgba="0.2 0.3 0.4 1" contype="0" conaffinity="0"/>
    <body name="base_link" childclass="slide_gripper">
      <geom name="base_plate" type="cylinder" size="0.05 0.005" pos="0 0 0.005" mass="0.2"/>
      <geom name="base_servo" type="box" size="0.0143 0.017 0.0233" pos="0 0 0.033" mass="0.082"/>
      <body name="turntable" pos="0 0 0.06">
        <joint name="base_yaw" class="xm430" axis="0 0 1" range="-2.618 2.618"/>
        <geom name="shoulder_servo" type="box" size="0.0143 0.0233 0.017" pos="0 0 0.02" mass="0.1"/>
        <body name="upper_arm" pos="0 0 0.035">
          <joint name="shoulder" class="xm430" axis="0 1 0" range="-1.745 1.745"/>
          <geom name="upper_arm_link" type="capsule" fromto="0 0 0 0 0 0.12" size="0.01" mass="0.05"/>
          <geom name="elbow_servo" type="box" size="0.0143 0.0233 0.017" pos="0 0 0.12" mass="0.082"/>
          <body name="forearm" pos="0 0 0.12">
            <joint name="elbow" class="xm430" axis="0 1 0" range="-2.269 2.269"/>
            <geom name="forearm_link" type="capsule" fromto="0 0 0 0 0 0.1" size="0.008" mass="0.04"/>
            <body name="gripper" pos="0 0 0.1">
              <geom name="palm" type="box" size="0.03 0.012 0.01" mass="0.06"/>
              <geom name="gripper_servo" type="box" size="0.01 0.01 0.0115" pos="0 0.02 0" mass="0.018"/>
              <site name="grasp" pos="0 0 0.04"/>
              <body name="left_finger" pos="0.005 0 0.03">
                <joint name="finger" class="finger" axis="1 0 0" range="0 0.02"/>
                <geom name="left_finger_pad" class="finger"/>
              </body>
              <body name="right_finger" pos="-0.005 0 0.03">
                <joint name="finger_mimic" class="finger" axis="-1 0 0" range="0 0.02"/>
                <geom name="right_finger_pad" class="finger"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- The right finger mirrors the left one: finger_mimic = finger. -->
    <joint name="finger_mimic_tie" joint1="finger_mimic" joint2="finger" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <position name="base_yaw" class="xm430" joint="base_yaw"/>
    <position name="shoulder" class="xm430" joint="shoulder"/>
    <position name="elbow" class="xm430" joint="elbow"/>
    <position name="finger" class="finger" joint="finger"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.3 1.2 0.01 0.01" ctrl="0 0.3 1.2 0.01"/>
  </keyframe>
</mujoco>
