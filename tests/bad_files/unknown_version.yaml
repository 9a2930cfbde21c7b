version: 2
tracks:
  elbow:
    keys: [[0, 0], [1, 45]]
