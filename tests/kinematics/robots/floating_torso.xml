<!-- A floating torso (free joint) carrying the shipped arm's six joints: IK holds the torso where it is and
     solves the arm (a humanoid's hand relative to its torso). -->
<mujoco model="floating_torso">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="torso" pos="0 0 1.0">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.15 0.2"/>
      <body name="turntable" pos="0.1 0 0.1" euler="0 1.5708 0">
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
              <body name="roll" pos="0 0 0.035">
                <joint name="wrist_roll" axis="0 0 1" range="-3.0543 3.0543"/>
                <geom type="box" size="0.015 0.015 0.01"/>
                <body name="hand" pos="0 0 0.025">
                  <joint name="wrist_yaw" axis="1 0 0" range="-2.0944 2.0944"/>
                  <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.008"/>
                  <site name="hand" pos="0 0 0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
