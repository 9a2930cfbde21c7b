version: 1
tracks:
  elbow:
    keys:
      - [0.0, 0]
      - [1.0, 45]
      - [0.5, 10]
