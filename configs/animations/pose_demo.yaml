# Pose-track demo for the sim arm: the tool tip draws a figure eight (14 cm across, 7 cm deep) in a horizontal
# plane 9 cm above the table. On the way the tool turns +-40 deg about the vertical and tips 12 deg back at the far
# end of the loop (forward at the near end); the first and last second tilt it in and out of the loop.
# Positions are metres in the world frame of sim/scene.xml; quaternions are w, x, y, z; the tool points straight
# down at quat [0, 0, 1, 0]. Played through inverse kinematics (player/kinematics.py): compiled at the control
# rate before anything moves; `player check` shows the IK report.
version: 1
poses:
  tool:
    orientation: slerp
    tangents: catmull-rom
    keys:
      - {t: 0.0, position: [0.1700, 0.0000, 0.0900], quat: [0.00000000, 0.00000000, 1.00000000, 0.00000000]}
      - {t: 1.0, position: [0.1700, 0.0000, 0.0900], quat: [0.00000000, 0.00000000, 1.00000000, 0.00000000]}
      - {t: 2.0, position: [0.2050, 0.0495, 0.0900], quat: [0.10136048, -0.24298974, 0.96438052, -0.02553925]}
      - {t: 3.0, position: [0.1700, 0.0700, 0.0900], quat: [0.00000000, -0.34202014, 0.93969262, -0.00000000]}
      - {t: 4.0, position: [0.1350, 0.0495, 0.0900], quat: [-0.10136048, -0.24298974, 0.96438052, 0.02553925]}
      - {t: 5.0, position: [0.1700, 0.0000, 0.0900], quat: [-0.00000000, -0.00000000, 1.00000000, 0.00000000]}
      - {t: 6.0, position: [0.2050, -0.0495, 0.0900], quat: [0.10136048, 0.24298974, 0.96438052, 0.02553925]}
      - {t: 7.0, position: [0.1700, -0.0700, 0.0900], quat: [0.00000000, 0.34202014, 0.93969262, 0.00000000]}
      - {t: 8.0, position: [0.1350, -0.0495, 0.0900], quat: [-0.10136048, 0.24298974, 0.96438052, -0.02553925]}
      - {t: 9.0, position: [0.1700, -0.0000, 0.0900], quat: [-0.00000000, 0.00000000, 1.00000000, -0.00000000]}
      - {t: 10.0, position: [0.1700, 0.0000, 0.0900], quat: [0.00000000, 0.00000000, 1.00000000, 0.00000000]}
