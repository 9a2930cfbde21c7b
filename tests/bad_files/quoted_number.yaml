version: 1
tracks:
  elbow:
    keys: [[0, 0], ["1.5", 45]]
