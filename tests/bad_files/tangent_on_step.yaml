version: 1
tracks:
  elbow:
    interpolation: step
    keys: [[0, 0], {t: 1, value: 45, tangent: 30}]
