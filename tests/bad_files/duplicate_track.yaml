version: 1
tracks:
  elbow:
    keys: [[0, 0], [1, 45]]
  shoulder:
    keys: [[0, 0], [1, 10]]
  elbow:
    keys: [[0, 0], [2, -30]]
