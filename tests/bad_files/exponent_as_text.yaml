version: 1
tracks:
  elbow:
    keys: [[0, 0], [1e-3, 45]]
