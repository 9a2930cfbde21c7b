version: 1
tracks:
  elbow:
    keys:
      - [0.0, 0]
      - {t: 1.0, value: 45}
      - {t: 1.0, value: 50}
