version: 1
tracks:
  elbow:
    tangents: cardinal
    tension: 1.5
    keys: [[0, 0], [1, 45], [2, 0]]
