<!-- A small 20-joint humanoid on a free joint, for the tests: a torso on a free joint, two legs of six hinges
     and two arms of four, each hinge driven by a <motor> named <joint>_act (torque input, gear 1; the sim closes
     the robot file's PD around it). No floor: a floating base falls freely under gravity. -->
<mujoco model="humanoid20">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <default>
    <joint damping="0.5" armature="0.01" range="-1.5 1.5"/>
    <geom type="capsule" size="0.03" density="500" contype="0" conaffinity="0"/>
    <motor ctrlrange="-60 60"/>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 1.0">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.15 0.2"/>
      <body name="left_thigh" pos="0 0.08 -0.22">
        <joint name="left_hip_yaw" axis="0 0 1"/>
        <joint name="left_hip_roll" axis="1 0 0"/>
        <joint name="left_hip_pitch" axis="0 1 0"/>
        <geom fromto="0 0 0 0 0 -0.3"/>
        <body name="left_shin" pos="0 0 -0.3">
          <joint name="left_knee" axis="0 1 0" range="0 2.4"/>
          <geom fromto="0 0 0 0 0 -0.3"/>
          <body name="left_foot" pos="0 0 -0.3">
            <joint name="left_ankle_pitch" axis="0 1 0"/>
            <joint name="left_ankle_roll" axis="1 0 0"/>
            <geom type="box" size="0.08 0.04 0.02"/>
          </body>
        </body>
      </body>
      <body name="right_thigh" pos="0 -0.08 -0.22">
        <joint name="right_hip_yaw" axis="0 0 1"/>
        <joint name="right_hip_roll" axis="1 0 0"/>
        <joint name="right_hip_pitch" axis="0 1 0"/>
        <geom fromto="0 0 0 0 0 -0.3"/>
        <body name="right_shin" pos="0 0 -0.3">
          <joint name="right_knee" axis="0 1 0" range="0 2.4"/>
          <geom fromto="0 0 0 0 0 -0.3"/>
          <body name="right_foot" pos="0 0 -0.3">
            <joint name="right_ankle_pitch" axis="0 1 0"/>
            <joint name="right_ankle_roll" axis="1 0 0"/>
            <geom type="box" size="0.08 0.04 0.02"/>
          </body>
        </body>
      </body>
      <body name="left_upper_arm" pos="0 0.19 0.17">
        <joint name="left_shoulder_pitch" axis="0 1 0"/>
        <joint name="left_shoulder_roll" axis="1 0 0"/>
        <joint name="left_shoulder_yaw" axis="0 0 1"/>
        <geom fromto="0 0 0 0 0 -0.25" size="0.025"/>
        <body name="left_forearm" pos="0 0 -0.25">
          <joint name="left_elbow" axis="0 1 0" range="-2.4 0"/>
          <geom fromto="0 0 0 0 0 -0.22" size="0.02"/>
          <site name="left_hand" pos="0 0 -0.24"/>
        </body>
      </body>
      <body name="right_upper_arm" pos="0 -0.19 0.17">
        <joint name="right_shoulder_pitch" axis="0 1 0"/>
        <joint name="right_shoulder_roll" axis="1 0 0"/>
        <joint name="right_shoulder_yaw" axis="0 0 1"/>
        <geom fromto="0 0 0 0 0 -0.25" size="0.025"/>
        <body name="right_forearm" pos="0 0 -0.25">
          <joint name="right_elbow" axis="0 1 0" range="-2.4 0"/>
          <geom fromto="0 0 0 0 0 -0.22" size="0.02"/>
          <site name="right_hand" pos="0 0 -0.24"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="left_hip_yaw_act" joint="left_hip_yaw"/>
    <motor name="left_hip_roll_act" joint="left_hip_roll"/>
    <motor name="left_hip_pitch_act" joint="left_hip_pitch"/>
    <motor name="left_knee_act" joint="left_knee"/>
    <motor name="left_ankle_pitch_act" joint="left_ankle_pitch"/>
    <motor name="left_ankle_roll_act" joint="left_ankle_roll"/>
    <motor name="right_hip_yaw_act" joint="right_hip_yaw"/>
    <motor name="right_hip_roll_act" joint="right_hip_roll"/>
    <motor name="right_hip_pitch_act" joint="right_hip_pitch"/>
    <motor name="right_knee_act" joint="right_knee"/>
    <motor name="right_ankle_pitch_act" joint="right_ankle_pitch"/>
    <motor name="right_ankle_roll_act" joint="right_ankle_roll"/>
    <motor name="left_shoulder_pitch_act" joint="left_shoulder_pitch"/>
    <motor name="left_shoulder_roll_act" joint="left_shoulder_roll"/>
    <motor name="left_shoulder_yaw_act" joint="left_shoulder_yaw"/>
    <motor name="left_elbow_act" joint="left_elbow"/>
    <motor name="right_shoulder_pitch_act" joint="right_shoulder_pitch"/>
    <motor name="right_shoulder_roll_act" joint="right_shoulder_roll"/>
    <motor name="right_shoulder_yaw_act" joint="right_shoulder_yaw"/>
    <motor name="right_elbow_act" joint="right_elbow"/>
  </actuator>
  <keyframe>
    <!-- root: 0.95 m up, tilted 0.1 rad about x (a distinct home pose); knees and elbows bent. -->
    <key name="home" qpos="0.05 0 0.95 0.99875026 0.04997917 0 0
                           0 0 -0.3 0.6 -0.3 0   0 0 -0.3 0.6 -0.3 0
                           0.2 0.1 0 -0.5   0.2 -0.1 0 -0.5"/>
  </keyframe>
</mujoco>
