# The demo for the simulated 6-DOF arm (configs/robots/sim_arm.yaml), played by `player demo`.
# 12 s: from the ready pose the arm reaches out to its right, sweeps across to its left while the wrist turns to
# follow, dips low in front, and settles back. Every joint moves; the wrist keys trail the arm's by a few tenths
# of a second (follow-through), which reads as one gesture rather than six.
# Starts and ends at the robot's home pose (base 0, shoulder 15, elbow 75, wrist_pitch 90, wrist_roll 0,
# wrist_yaw 0 deg). Default tangents (monotone): no overshoot past any key, so the keys are the extremes.
# Peak speeds stay below 60 deg/s (`player info` lists them); values stay at least 15 deg inside the limits.
version: 1
units: deg
tracks:
  base:
    keys: [[0, 0], [1.0, 0], [3.5, 40], [6.5, -40], [9.0, 0], [12, 0]]
  shoulder:
    keys: [[0, 15], [1.2, 15], [3.5, 35], [5.0, 22], [6.5, 35], [8.5, 45], [10.5, 15], [12, 15]]
  elbow:
    keys: [[0, 75], [1.2, 75], [3.5, 50], [5.0, 65], [6.5, 50], [8.5, 40], [10.5, 75], [12, 75]]
  wrist_pitch:
    keys: [[0, 90], [1.5, 90], [3.8, 70], [5.3, 85], [6.8, 70], [8.8, 65], [10.8, 90], [12, 90]]
  wrist_roll:
    keys: [[0, 0], [2.0, 0], [4.0, 40], [6.8, -40], [9.0, 20], [10.8, 0], [12, 0]]
  wrist_yaw:
    keys: [[0, 0], [2.5, 0], [4.3, 20], [7.0, -20], [9.3, 0], [12, 0]]
