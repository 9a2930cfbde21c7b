version: 1
tracks:
  elbow:
    keys: [[0, 0], {t: 1, value: .NaN}]
