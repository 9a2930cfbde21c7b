version: 1
tracks:
  elbow:
    interpolation: cubic
    keys: [[0, 0], [1, 45]]
