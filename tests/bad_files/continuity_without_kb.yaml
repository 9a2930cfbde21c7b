version: 1
tracks:
  elbow:
    tangents: cardinal
    keys: [[0, 0], {t: 1, value: 45, continuity: 0.3}, [2, 0]]
