version: 1
poses:
  tool:
    weights: {position: 1, orientation: -0.5}
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
