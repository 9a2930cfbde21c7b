# Every Hermite tangent rule on the simulated arm, one per joint, all through similar keys: `player plot` this
# file to compare them. Tangents are in deg/s. 6 s, starting and ending at home.
version: 1
units: deg
tracks:
  base:
    tangents: monotone           # the default (= scipy PchipInterpolator): never overshoots a key
    keys: [[0, 0], [1.0, 20], [2.5, 25], [4.0, -15], [6, 0]]
  shoulder:
    tangents: catmull-rom        # slope = chord through the neighbours; may overshoot
    keys: [[0, 15], [1.0, 35], [2.5, 40], [4.0, 0], [6, 15]]
  elbow:
    tangents: cardinal
    tension: 0.5                 # (1 - tension) x Catmull-Rom: tighter
    keys: [[0, 75], [1.0, 55], [2.5, 50], [4.0, 90], [6, 75]]
  wrist_pitch:
    tangents: kochanek-bartels   # tension, continuity, bias (track defaults here, per key below)
    tension: -0.2
    keys: [[0, 90], [1.0, 70], {t: 2.5, value: 65, bias: 0.5}, {t: 4.0, value: 95, continuity: -0.5}, [6, 90]]
  wrist_roll:
    tangents: zero               # stop at every key
    keys: [[0, 0], [1.0, 20], [2.5, 25], [4.0, -15], [6, 0]]
  wrist_yaw:
    tangents: explicit           # slopes given on every key
    keys:
      - {t: 0, value: 0, tangent: 0}
      - {t: 1.0, value: 20, tangent: 20}
      - {t: 2.5, value: 25, tangent: 0}
      - {t: 4.0, value: -15, tangent: -5}
      - {t: 6, value: 0, tangent: 0}
