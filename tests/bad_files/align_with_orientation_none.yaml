version: 1
poses:
  tool:
    orientation: none
    align: {axis: [0, 0, 1]}
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15]}
