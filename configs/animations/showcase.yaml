# Every interpolation mode on the simulated arm, one per joint, for the README: `player plot` this file to see
# how each mode passes through the same kind of keys. (showcase_tangents.yaml does the same for the Hermite
# tangent rules.) 6 s, starting and ending at home; small moves well inside the limits.
version: 1
units: deg
tracks:
  wrist_roll:
    interpolation: step          # holds each key until the next one: for grippers and lights, not arms
    keys: [[0, 0], [1.5, 10], [3.0, -10], [4.5, 5], [6, 0]]
  shoulder:
    interpolation: linear        # straight lines: constant speed, a kink (infinite acceleration) at each key
    keys: [[0, 15], [1.5, 30], [3.0, 20], [4.5, 35], [6, 15]]
  elbow:
    interpolation: polynomial    # one polynomial through all 5 keys: smooth, but it bulges between keys
    keys: [[0, 75], [1.5, 60], [3.0, 70], [4.5, 55], [6, 75]]
  wrist_pitch:
    interpolation: hermite       # the default: piecewise cubic, C1; here with the default monotone rule
    keys: [[0, 90], [1.5, 75], [3.0, 80], [4.5, 65], [6, 90]]
  base:
    interpolation: hermite
    tangents: explicit           # every key gives its slope (deg/s); tangent_in/out make a deliberate kink
    keys:
      - {t: 0, value: 0, tangent: 0}
      - {t: 1.5, value: 20, tangent: 15}
      - {t: 3.0, value: 30, tangent_in: 10, tangent_out: -10}
      - {t: 4.5, value: 10, tangent: -15}
      - {t: 6, value: 0, tangent: 0}
  wrist_yaw:
    interpolation: hermite
    tangents: zero               # stop at every key (ease in and out): smoothstep segments
    keys: [[0, 0], [1.5, 20], [3.0, -10], [4.5, 15], [6, 0]]
