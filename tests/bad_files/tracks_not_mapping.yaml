version: 1
tracks:
  - elbow
  - shoulder
