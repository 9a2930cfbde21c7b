version: 1
tracks:
  elbow:
    tangnets: zero
    keys: [[0, 0], [1, 45]]
