version: 1
tracks:
  elbow:
    keys: [[-0.5, 0], [1, 45]]
