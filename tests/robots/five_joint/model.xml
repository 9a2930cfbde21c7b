<!--
  five_joint: a 5-joint test arm (tests/test_own_robots.py): base yaw, shoulder and elbow pitch on Dynamixel
  XM430-W350s, wrist pitch and roll on XL430-W250s, a `tool` site. Primitive geoms, no contacts.

  XM430-W350 (12 V): stall 4.1 N m, no-load 4.82 rad/s -> damping 0.85 N m s/rad, kp 18.9 N m/rad (sim/README.md).
  XL430-W250 (11.1 V): stall 1.4 N m, no-load 57 rpm = 5.97 rad/s -> damping 1.4 / 5.97 = 0.23 N m s/rad;
  kp = 6.25 x (1.4 / 885) x (4096 / 2 pi) = 6.45 N m/rad. Armature: reflected rotor inertia estimates.
-->
<mujoco model="five_joint">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="five_joint">
      <geom contype="0" conaffinity="0" rgba="0.75 0.76 0.78 1"/>
      <site size="0.005" rgba="1 0.3 0.1 1"/>
      <default class="xm430">
        <joint damping="0.85" armature="0.01"/>
        <position kp="18.9" forcerange="-4.1 4.1" inheritrange="1"/>
      </default>
      <default class="xl430">
        <joint damping="0.23" armature="0.004"/>
        <position kp="6.45" forcerange="-1.4 1.4" inheritrange="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" rgba="0.2 0.3 0.4 1" contype="0" conaffinity="0"/>
    <body name="base_link" childclass="five_joint">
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
            <body name="wrist" pos="0 0 0.11">
              <joint name="wrist_pitch" class="xl430" axis="0 1 0" range="-2.094 2.094"/>
              <geom name="wrist_link" type="capsule" fromto="0 0 0 0 0 0.04" size="0.007" mass="0.02"/>
              <geom name="roll_servo" type="box" size="0.0143 0.017 0.0178" pos="0 0 0.05" mass="0.057"/>
              <body name="hand" pos="0 0 0.07">
                <joint name="wrist_roll" class="xl430" axis="0 0 1" range="-2.967 2.967"/>
                <geom name="flange" type="cylinder" size="0.015 0.004" pos="0 0 0.004" mass="0.015"/>
                <site name="tool" pos="0 0 0.03"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="base" class="xm430" joint="base"/>
    <position name="shoulder" class="xm430" joint="shoulder"/>
    <position name="elbow" class="xm430" joint="elbow"/>
    <position name="wrist_pitch" class="xl430" joint="wrist_pitch"/>
    <position name="wrist_roll" class="xl430" joint="wrist_roll"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.2 1.2 1.2 0" ctrl="0 0.2 1.2 1.2 0"/>
  </keyframe>
</mujoco>
