version: 1
tracks:
  elbow:
    tangents: explicit
    keys:
      - {t: 0, value: 0, tangent: 0}
      - {t: 1, value: 45, tangent: 30}
      - {t: 2, value: 0}
