<!-- A 5-joint test arm: the shipped arm without its wrist roll. The wrist's two crossed axes (pitch about y, then
     yaw about x) can point the tool's z axis in any direction, but not also choose the turn about it: it can
     follow a position and one tool axis (align), not a full pose. -->
<mujoco model="arm5">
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
          <body name="wrist" pos="0 0 0.12">
            <joint name="wrist_pitch" axis="0 1 0" range="-2.0944 2.0944"/>
            <geom type="sphere" size="0.012"/>
            <body name="hand" pos="0 0 0.03">
              <joint name="wrist_yaw" axis="1 0 0" range="-2.0944 2.0944"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.008"/>
              <site name="tool" pos="0 0 0.05"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
