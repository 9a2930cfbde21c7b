version: 1
units: grad
tracks:
  elbow:
    keys: [[0, 0], [1, 45]]
