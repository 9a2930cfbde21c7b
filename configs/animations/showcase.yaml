# Every interpolation mode on the simulated arm, one per joint, for the README: `player plot` this file to see
# how each mode passes through the same kind of keys. (showcase_tangents.yaml does the same for the Hermite
# tangent rules.) 6 s, starting and ending at home; small moves well inside the limits at the default 100 Hz.
# A step jumps in one tick and a linear track turns in one tick, so their moves are kept small: at 100 Hz a step
# of 0.2 deg already reaches the wrist's 2000 deg/s^2, and a linear kink of 10 deg/s the shoulder's 1000. At a
# higher --rate the same jumps are faster, and `player check` lists them, as it should.
version: 1
units: deg
tracks:
  wrist_roll:
    interpolation: step          # holds each key until the next one: for grippers and lights, not arms
    keys: [[0, 0], [1.5, 0.15], [3.0, 0], [4.5, -0.15], [6, 0]]   # deg
  shoulder:
    interpolation: linear        # straight lines: constant speed, a kink (infinite acceleration) at each key
    keys: [[0, 15], [1.5, 21], [3.0, 18], [4.5, 22], [6, 15]]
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
      - {t: 3.0, value: 30, tangent_in: 4, tangent_out: -4}
      - {t: 4.5, value: 10, tangent: -15}
      - {t: 6, value: 0, tangent: 0}
  wrist_yaw:
    interpolation: hermite
    tangents: zero               # stop at every key (ease in and out): smoothstep segments
    keys: [[0, 0], [1.5, 20], [3.0, -10], [4.5, 15], [6, 0]]
