<!-- A 4-joint test arm (base yaw, three pitches), the shipped arm's links without its wrist roll and yaw: it can
     place the tool tip anywhere in its workspace but cannot choose the tool's orientation (position-only IK). -->
<mujoco model="arm4">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="turntable" pos="0 0 0.055">
      <joint name="base" axis="0 0 1" range="-3.0543 3.0543"/>
      <geom type="cylinder" size="0.03 0.01"/>
      <body name="upper_arm" pos="0 0 0.035">
        <joint name="shoulder" axis="0 1 0" range="-1.8326 1.8326"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.13" size="0.01"/>
        <body name="forearm" pos="0 0 0.13">
          <joint name="elbow" axis="0 1 0" range="-2.4435 2.4435"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.12" size="0.01"/>
          <body name="hand" pos="0 0 0.12">
            <joint name="wrist_pitch" axis="0 1 0" range="-2.0944 2.0944"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.06" size="0.008"/>
            <site name="tool" pos="0 0 0.08"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
