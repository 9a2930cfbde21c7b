version: 1
tracks:
  elbow:
    interpolation: linear
