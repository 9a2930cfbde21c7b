version: 1
tracks:
  elbow:
    keys: [[0, 0], [1, 45]
  wrist_pitch:
    keys: [[0, 0]]
