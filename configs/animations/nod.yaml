# A nod: the arm leans in a little and the wrist nods three times, stopping briefly at each end of a nod
# (`tangents: zero` eases in and out of every key), then straightens up. 7 s; starts and ends at rest at home.
version: 1
units: deg
tracks:
  shoulder:
    keys: [[0, 15], [0.3, 15], [1.2, 25], [5.6, 25], [6.6, 15], [7, 15]]
  elbow:
    keys: [[0, 75], [0.3, 75], [1.2, 65], [5.6, 65], [6.6, 75], [7, 75]]
  wrist_pitch:
    tangents: zero
    keys: [[0, 90], [1.2, 90], [1.9, 70], [2.6, 95], [3.3, 70], [4.0, 95], [4.7, 70], [5.6, 90], [7, 90]]
