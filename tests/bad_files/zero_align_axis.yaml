version: 1
poses:
  tool:
    align: {axis: [0, 0, 0]}
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
