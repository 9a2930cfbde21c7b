version: 1
poses:
  tool:
    keys:
      - {t: 0.0, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
      - {t: 2.0, position: [0.2, 0.1, 0.15], quat: [1, 0, 0, 0]}
      - {t: 1.5, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
