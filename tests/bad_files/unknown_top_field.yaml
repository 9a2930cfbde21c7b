version: 1
trakcs:
  elbow:
    keys: [[0, 0], [1, 45]]
