<!--
  sim_arm: a 6-DOF desktop arm built from Dynamixel XM430-W350 servos.

  Layout follows MuJoCo Menagerie: this file holds the robot (one <default> class per servo type, actuator name =
  joint name, a `home` keyframe, a `tool` site); scene.xml adds floor, light and camera. Every number is explained
  in README.md (datasheet value, derivation, or estimate).

  Zero pose: every link points straight up (+z). Pitch joints turn about +y (positive tips the arm towards +x),
  wrist_roll turns about the wrist's long axis, wrist_yaw about the axis perpendicular to both.
-->
<mujoco model="sim_arm">
  <compiler angle="radian" autolimits="true"/>

  <!-- 2 ms with implicitfast: the stiffest mode (kp / armature) is ~43 rad/s, far from the step limit, and the
       damping term is integrated implicitly. -->
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="sim_arm">
      <!-- Geoms are visual only: no self-collision or floor contact (joint limits keep the arm in range), which
           keeps one mj_step at a few microseconds. -->
      <geom contype="0" conaffinity="0" group="2" material="bracket"/>
      <site group="5" size="0.005" rgba="1 0.3 0.1 1"/>
      <default class="xm430">
        <!-- XM430-W350 at 12 V: kp = Position P Gain 800 (KPP = 800/128 = 6.25) converted to N m/rad; forcerange =
             stall torque 4.1 N m; damping = stall torque / no-load speed (46 rpm = 4.82 rad/s); armature =
             reflected rotor inertia estimate. -->
        <joint damping="0.85" armature="0.01" frictionloss="0"/>
        <position kp="18.9" forcerange="-4.1 4.1" inheritrange="1"/>
        <default class="xm430_housing">
          <!-- 28.5 x 46.5 x 34 mm, 82 g (datasheet). Long side along the local z axis. -->
          <geom type="box" size="0.01425 0.017 0.02325" mass="0.082" material="servo"/>
        </default>
      </default>
      <default class="bracket">
        <geom type="box" mass="0.02"/>
      </default>
      <default class="link">
        <geom type="capsule" size="0.008" mass="0.03"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="servo" rgba="0.12 0.12 0.12 1"/>
    <material name="bracket" rgba="0.75 0.76 0.78 1"/>
    <material name="tool" rgba="0.9 0.45 0.1 1"/>
  </asset>

  <worldbody>
    <body name="base_link" childclass="sim_arm">
      <geom name="base_plate" type="cylinder" size="0.05 0.004" pos="0 0 0.004" mass="0.15"/>
      <geom name="base_servo" class="xm430_housing" pos="0 0 0.03"/>
      <body name="turntable" pos="0 0 0.055">
        <joint name="base" class="xm430" axis="0 0 1" range="-3.0543 3.0543"/>
        <geom name="turntable_bracket" class="bracket" size="0.02 0.02 0.004" pos="0 0 0.004"/>
        <!-- The shoulder servo lies on its side so that its horn axis is +y. -->
        <geom name="shoulder_servo" class="xm430_housing" pos="0 0 0.02" euler="1.5708 0 0"/>
        <body name="upper_arm" pos="0 0 0.035">
          <joint name="shoulder" class="xm430" axis="0 1 0" range="-1.8326 1.8326"/>
          <geom name="upper_arm_link" class="link" fromto="0 0 0 0 0 0.11"/>
          <geom name="elbow_servo" class="xm430_housing" pos="0 0 0.13" euler="1.5708 0 0"/>
          <body name="forearm" pos="0 0 0.13">
            <joint name="elbow" class="xm430" axis="0 1 0" range="-2.4435 2.4435"/>
            <geom name="forearm_link" class="link" fromto="0 0 0 0 0 0.10"/>
            <geom name="wrist_pitch_servo" class="xm430_housing" pos="0 0 0.12" euler="1.5708 0 0"/>
            <body name="wrist_pitch_link" pos="0 0 0.12">
              <joint name="wrist_pitch" class="xm430" axis="0 1 0" range="-2.0944 2.0944"/>
              <geom name="wrist_pitch_bracket" class="bracket" size="0.02 0.02 0.003" pos="0 0 0.006" mass="0.015"/>
              <!-- Upright: its horn axis is the wrist's long axis (+z). -->
              <geom name="wrist_roll_servo" class="xm430_housing" pos="0 0 0.018" euler="1.5708 0 0"/>
              <body name="wrist_roll_link" pos="0 0 0.035">
                <joint name="wrist_roll" class="xm430" axis="0 0 1" range="-3.0543 3.0543"/>
                <geom name="wrist_roll_bracket" class="bracket" size="0.02 0.02 0.003" pos="0 0 0.003" mass="0.015"/>
                <!-- On its side with the horn axis along +x: the wrist_yaw axis. -->
                <geom name="wrist_yaw_servo" class="xm430_housing" pos="0 0 0.02" euler="0 1.5708 0"/>
                <body name="wrist_yaw_link" pos="0 0 0.025">
                  <joint name="wrist_yaw" class="xm430" axis="1 0 0" range="-2.0944 2.0944"/>
                  <geom name="flange" type="cylinder" size="0.015 0.004" pos="0 0 0.026" mass="0.015"
                    material="tool"/>
                  <geom name="tool_tip" type="capsule" fromto="0 0 0.03 0 0 0.045" size="0.004" mass="0.005"
                    material="tool"/>
                  <site name="tool" pos="0 0 0.05"/>
                </body>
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
    <position name="wrist_pitch" class="xm430" joint="wrist_pitch"/>
    <position name="wrist_roll" class="xm430" joint="wrist_roll"/>
    <position name="wrist_yaw" class="xm430" joint="wrist_yaw"/>
  </actuator>

  <keyframe>
    <!-- Ready pose: upper arm leaning 15 deg forward, forearm 90 deg further, tool pointing straight down. -->
    <key name="home" qpos="0 0.2617994 1.3089969 1.5707963 0 0" ctrl="0 0.2617994 1.3089969 1.5707963 0 0"/>
  </keyframe>
</mujoco>
