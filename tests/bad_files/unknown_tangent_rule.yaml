version: 1
tracks:
  elbow:
    tangents: catmull
    keys: [[0, 0], [1, 45], [2, 0]]
