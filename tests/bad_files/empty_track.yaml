version: 1
tracks:
  elbow:
    keys: []
