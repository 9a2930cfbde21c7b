<!--
  humanoid20: a 20-hinge mini humanoid on a free joint (tests/test_own_robots.py): the torso floats; each leg has
  6 joints (hip yaw, roll, pitch, knee, ankle pitch, roll) on Dynamixel XM430-W350s, each arm 4 (shoulder pitch,
  roll, yaw, elbow) on XL430-W250s. About 2.7 kg, 0.33 m tall at home (a slight crouch). Only the feet touch
  the floor (every other geom is visual), which keeps a step cheap.

  XM430-W350 (12 V): stall 4.1 N m, no-load 4.82 rad/s -> damping 0.85 N m s/rad, kp 18.9 N m/rad (sim/README.md).
  XL430-W250 (11.1 V): stall 1.4 N m, no-load 5.97 rad/s -> damping 0.23 N m s/rad, kp 6.45 N m/rad.
  Armature: reflected rotor inertia estimates. Pitch joints turn about +y (positive moves a hanging limb's end
  towards -x: backwards), roll joints about +x, yaw joints about +z.
-->
<mujoco model="humanoid20">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="humanoid20">
      <geom contype="0" conaffinity="0" rgba="0.8 0.8 0.82 1"/>
      <site size="0.005" rgba="1 0.3 0.1 1"/>
      <default class="xm430">
        <joint damping="0.85" armature="0.01"/>
        <position kp="18.9" forcerange="-4.1 4.1" inheritrange="1"/>
        <geom type="box" size="0.0143 0.017 0.0233" mass="0.082" rgba="0.12 0.12 0.12 1"/>
      </default>
      <default class="xl430">
        <joint damping="0.23" armature="0.004"/>
        <position kp="6.45" forcerange="-1.4 1.4" inheritrange="1"/>
        <geom type="box" size="0.0143 0.017 0.0178" mass="0.057" rgba="0.12 0.12 0.12 1"/>
      </default>
      <default class="limb">
        <geom type="capsule" size="0.01" mass="0.04"/>
      </default>
      <default class="foot">
        <geom type="box" size="0.06 0.035 0.008" mass="0.06" contype="1" conaffinity="1" condim="3" friction="1 0.02 0.001"
          rgba="0.3 0.3 0.3 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.01" rgba="0.2 0.3 0.4 1" contype="1" conaffinity="1"/>
    <body name="torso" pos="0 0 0.3" childclass="humanoid20">
      <freejoint name="root"/>
      <geom name="chest" type="box" size="0.04 0.07 0.06" mass="0.9"/>
      <geom name="head" type="sphere" size="0.035" pos="0 0 0.1" mass="0.1"/>
      <site name="head_site" pos="0 0 0.1"/>

      <body name="left_hip" pos="0 0.05 -0.07">
        <joint name="left_hip_yaw" class="xm430" axis="0 0 1" range="-0.8 0.8"/>
        <geom name="left_hip_yaw_servo" class="xm430" pos="0 0 -0.01"/>
        <body name="left_hip_roll_link" pos="0 0 -0.02">
          <geom name="left_hip_roll_servo" class="xm430" pos="0 0 -0.005" size="0.017 0.0143 0.0143"/>
          <joint name="left_hip_roll" class="xm430" axis="1 0 0" range="-0.5 0.7"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" class="xm430" axis="0 1 0" range="-1.6 0.8"/>
            <geom name="left_thigh_servo" class="xm430" pos="0 0 -0.02"/>
            <geom name="left_thigh_link" class="limb" fromto="0 0 -0.03 0 0 -0.1"/>
            <body name="left_shin" pos="0 0 -0.1">
              <joint name="left_knee" class="xm430" axis="0 1 0" range="-0.1 2.2"/>
              <geom name="left_knee_servo" class="xm430" pos="0 0 -0.03"/>
              <geom name="left_shin_link" class="limb" fromto="0 0 -0.05 0 0 -0.1"/>
              <body name="left_ankle" pos="0 0 -0.1">
                <joint name="left_ankle_pitch" class="xm430" axis="0 1 0" range="-1.0 1.0"/>
                <geom name="left_ankle_servo" class="xm430" pos="0 0 -0.005" size="0.0143 0.017 0.01"/>
                <body name="left_foot" pos="0 0 -0.015">
                  <joint name="left_ankle_roll" class="xm430" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="left_sole" class="foot" pos="0.01 0 -0.008"/>
                  <site name="left_foot_site" pos="0.01 0 -0.016"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip" pos="0 -0.05 -0.07">
        <joint name="right_hip_yaw" class="xm430" axis="0 0 1" range="-0.8 0.8"/>
        <geom name="right_hip_yaw_servo" class="xm430" pos="0 0 -0.01"/>
        <body name="right_hip_roll_link" pos="0 0 -0.02">
          <geom name="right_hip_roll_servo" class="xm430" pos="0 0 -0.005" size="0.017 0.0143 0.0143"/>
          <joint name="right_hip_roll" class="xm430" axis="1 0 0" range="-0.7 0.5"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" class="xm430" axis="0 1 0" range="-1.6 0.8"/>
            <geom name="right_thigh_servo" class="xm430" pos="0 0 -0.02"/>
            <geom name="right_thigh_link" class="limb" fromto="0 0 -0.03 0 0 -0.1"/>
            <body name="right_shin" pos="0 0 -0.1">
              <joint name="right_knee" class="xm430" axis="0 1 0" range="-0.1 2.2"/>
              <geom name="right_knee_servo" class="xm430" pos="0 0 -0.03"/>
              <geom name="right_shin_link" class="limb" fromto="0 0 -0.05 0 0 -0.1"/>
              <body name="right_ankle" pos="0 0 -0.1">
                <joint name="right_ankle_pitch" class="xm430" axis="0 1 0" range="-1.0 1.0"/>
                <geom name="right_ankle_servo" class="xm430" pos="0 0 -0.005" size="0.0143 0.017 0.01"/>
                <body name="right_foot" pos="0 0 -0.015">
                  <joint name="right_ankle_roll" class="xm430" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="right_sole" class="foot" pos="0.01 0 -0.008"/>
                  <site name="right_foot_site" pos="0.01 0 -0.016"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_shoulder" pos="0 0.085 0.04">
        <joint name="left_shoulder_pitch" class="xl430" axis="0 1 0" range="-3.0 3.0"/>
        <geom name="left_shoulder_servo" class="xl430" pos="0 0.01 0"/>
        <body name="left_upper_arm" pos="0 0.02 0">
          <geom name="left_shoulder_roll_servo" class="xl430" pos="0 0 -0.005" size="0.017 0.0143 0.0143"/>
          <joint name="left_shoulder_roll" class="xl430" axis="1 0 0" range="-0.3 2.5"/>
          <body name="left_upper_arm_yaw">
            <joint name="left_shoulder_yaw" class="xl430" axis="0 0 1" range="-1.5 1.5"/>
            <geom name="left_upper_arm_link" class="limb" fromto="0 0 -0.01 0 0 -0.07" size="0.008" mass="0.03"/>
            <body name="left_forearm" pos="0 0 -0.08">
              <joint name="left_elbow" class="xl430" axis="0 1 0" range="-2.2 0.1"/>
              <geom name="left_elbow_servo" class="xl430"/>
              <geom name="left_forearm_link" class="limb" fromto="0 0 -0.02 0 0 -0.08" size="0.008" mass="0.03"/>
              <site name="left_hand" pos="0 0 -0.09"/>
            </body>
          </body>
        </body>
      </body>

      <body name="right_shoulder" pos="0 -0.085 0.04">
        <joint name="right_shoulder_pitch" class="xl430" axis="0 1 0" range="-3.0 3.0"/>
        <geom name="right_shoulder_servo" class="xl430" pos="0 -0.01 0"/>
        <body name="right_upper_arm" pos="0 -0.02 0">
          <geom name="right_shoulder_roll_servo" class="xl430" pos="0 0 -0.005" size="0.017 0.0143 0.0143"/>
          <joint name="right_shoulder_roll" class="xl430" axis="1 0 0" range="-2.5 0.3"/>
          <body name="right_upper_arm_yaw">
            <joint name="right_shoulder_yaw" class="xl430" axis="0 0 1" range="-1.5 1.5"/>
            <geom name="right_upper_arm_link" class="limb" fromto="0 0 -0.01 0 0 -0.07" size="0.008" mass="0.03"/>
            <body name="right_forearm" pos="0 0 -0.08">
              <joint name="right_elbow" class="xl430" axis="0 1 0" range="-2.2 0.1"/>
              <geom name="right_elbow_servo" class="xl430"/>
              <geom name="right_forearm_link" class="limb" fromto="0 0 -0.02 0 0 -0.08" size="0.008" mass="0.03"/>
              <site name="right_hand" pos="0 0 -0.09"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_yaw" class="xm430" joint="left_hip_yaw"/>
    <position name="left_hip_roll" class="xm430" joint="left_hip_roll"/>
    <position name="left_hip_pitch" class="xm430" joint="left_hip_pitch"/>
    <position name="left_knee" class="xm430" joint="left_knee"/>
    <position name="left_ankle_pitch" class="xm430" joint="left_ankle_pitch"/>
    <position name="left_ankle_roll" class="xm430" joint="left_ankle_roll"/>
    <position name="right_hip_yaw" class="xm430" joint="right_hip_yaw"/>
    <position name="right_hip_roll" class="xm430" joint="right_hip_roll"/>
    <position name="right_hip_pitch" class="xm430" joint="right_hip_pitch"/>
    <position name="right_knee" class="xm430" joint="right_knee"/>
    <position name="right_ankle_pitch" class="xm430" joint="right_ankle_pitch"/>
    <position name="right_ankle_roll" class="xm430" joint="right_ankle_roll"/>
    <position name="left_shoulder_pitch" class="xl430" joint="left_shoulder_pitch"/>
    <position name="left_shoulder_roll" class="xl430" joint="left_shoulder_roll"/>
    <position name="left_shoulder_yaw" class="xl430" joint="left_shoulder_yaw"/>
    <position name="left_elbow" class="xl430" joint="left_elbow"/>
    <position name="right_shoulder_pitch" class="xl430" joint="right_shoulder_pitch"/>
    <position name="right_shoulder_roll" class="xl430" joint="right_shoulder_roll"/>
    <position name="right_shoulder_yaw" class="xl430" joint="right_shoulder_yaw"/>
    <position name="right_elbow" class="xl430" joint="right_elbow"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0.3126 1 0 0 0 0 0 -0.3 0.6 -0.3 0 0 0 -0.3 0.6 -0.3 0 0 0.15 0 -0.4 0 -0.15 0 -0.4" ctrl="0 0 -0.3 0.6 -0.3 0 0 0 -0.3 0.6 -0.3 0 0 0.15 0 -0.4 0 -0.15 0 -0.4"/>
  </keyframe>
</mujoco>
