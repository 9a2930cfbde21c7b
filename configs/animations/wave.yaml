# A wave for the simulated arm: the arm turns a little towards you and rises to point up, the wrist swings side
# to side (wrist_yaw turns about the forearm's x axis, so the tool tip moves sideways) while the elbow bobs in
# time with it, then the arm comes back home. 10.5 s.
# The swinging joint uses `tangents: zero`: like a pendulum, it comes to rest at each end of a swing and is
# fastest in the middle (each half swing is a smoothstep, close to a sine). Every track starts and ends at rest
# at the home pose; peak speeds stay below 60 deg/s.
version: 1
units: deg
tracks:
  base:
    keys: [[0, 0], [1.0, 0], [2.5, 15], [8.0, 15], [10.0, 0], [10.5, 0]]
  shoulder:
    keys: [[0, 15], [0.5, 15], [2.5, -10], [8.0, -10], [10.0, 15], [10.5, 15]]
  elbow:
    keys: [[0, 75], [0.5, 75], [2.5, 30], [3.7, 24], [4.9, 30], [6.1, 24], [7.3, 30], [10.0, 75], [10.5, 75]]
  wrist_pitch:
    keys: [[0, 90], [0.5, 90], [2.5, 20], [8.0, 20], [10.0, 90], [10.5, 90]]
  wrist_roll:
    keys: [[0, 0], [10.5, 0]]
  wrist_yaw:
    tangents: zero
    keys: [[0, 0], [2.5, 0], [3.1, 20], [4.3, -20], [5.5, 20], [6.7, -20], [7.6, 0], [10.5, 0]]
