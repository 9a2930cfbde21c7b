version: 1
poses:
  tool:
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15], quat: [0, 0, 1]}
