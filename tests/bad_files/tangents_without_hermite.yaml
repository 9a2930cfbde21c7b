version: 1
tracks:
  elbow:
    interpolation: linear
    tangents: zero
    keys: [[0, 0], [1, 45]]
