<!-- A Hello Robot Stretch-shaped test robot: a lift, then a telescoping arm of three segments whose two outer
     segments follow the driven one through <equality><joint> (each extends as much as the one before), and a
     wrist yaw whose range (-29 to 229 deg) is lopsided past half a servo turn. Only `lift`, `arm` and `wrist_yaw` have actuators; the tool site is at the end of the arm. -->
<mujoco model="telescoping">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81"/>
  <!-- The carriage rides on the mast and the segments inside each other: no contacts between the robot's parts. -->
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <geom type="plane" size="0 0 1"/>
    <body name="mast">
      <geom type="box" size="0.03 0.03 0.5" pos="0 0 0.5" mass="5"/>
      <body name="carriage" pos="0 0 0.3">
        <joint name="lift" type="slide" axis="0 0 1" range="0 0.6" damping="60" armature="1"/>
        <geom type="box" size="0.05 0.05 0.05" mass="1"/>
        <body name="arm_l3" pos="0.05 0 0">
          <joint name="arm" type="slide" axis="1 0 0" range="0 0.13" damping="40" armature="0.5"/>
          <geom type="box" size="0.1 0.02 0.02" pos="0.1 0 0" mass="0.3"/>
          <body name="arm_l2" pos="0.02 0 0">
            <joint name="arm_l2" type="slide" axis="1 0 0" range="0 0.13" armature="0.1"/>
            <geom type="box" size="0.1 0.018 0.018" pos="0.1 0 0" mass="0.2"/>
            <body name="arm_l1" pos="0.02 0 0">
              <joint name="arm_l1" type="slide" axis="1 0 0" range="0 0.13" armature="0.1"/>
              <geom type="box" size="0.1 0.016 0.016" pos="0.1 0 0" mass="0.2"/>
              <body name="wrist" pos="0.2 0 0">
                <joint name="wrist_yaw" axis="0 0 1" range="-0.5 4" damping="0.5" armature="0.01"/>
                <geom type="capsule" fromto="0 0 0 0.06 0 0" size="0.01" mass="0.1"/>
                <site name="tool" pos="0.06 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="l2_follows_arm" joint1="arm_l2" joint2="arm" polycoef="0 1 0 0 0"/>
    <joint name="l1_follows_l2" joint1="arm_l1" joint2="arm_l2" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <position name="lift" joint="lift" kp="2000" forcerange="-60 60"/>
    <position name="arm" joint="arm" kp="1000" forcerange="-40 40"/>
    <position name="wrist_yaw" joint="wrist_yaw" kp="10" forcerange="-1 1"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0.2 0.05 0.05 0.05 0" ctrl="0.2 0.05 0"/>
  </keyframe>
</mujoco>
