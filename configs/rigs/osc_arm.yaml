# An example rig: an OSC app (TouchOSC, a DAW, a script) drives the simulated arm's base and elbow, and nods the
# wrist on top of whatever clip plays. Send floats (or doubles) to UDP 127.0.0.1:9000:
#   /arm/base   -1..1  (a stick or an XY pad; centred = 0)
#   /arm/elbow   0..1  (a fader)
#   /arm/nod    -1..1  (added to the clip's wrist_pitch, +-20 deg)
version: 1
units: deg
fade_s: 0.5                     # transitions: entering/leaving live, loss and return, clip switches
inputs:
  osc: {port: 9000, host: 127.0.0.1}
channels:
  base:
    source: osc:/arm/base
    range: [-1, 1]
    to: [-90, 90]
    curve: expo 0.3             # finer near the centre
    deadzone: 0.05
    filter: {type: one-euro, min_cutoff: 1.0, beta: 5.0, spring_ms: 20}
    on_loss: clip
  elbow:
    source: osc:/arm/elbow
    range: [0.0, 1.0]
    to: [30, 120]
    filter: {type: one-euro, spring_ms: 30}   # the spring smooths the steps of a stream that is not in step
    on_loss: hold
  wrist_pitch:
    source: osc:/arm/nod
    to: [-20, 20]
    mode: add                   # clip + live offset
    on_loss: clip
    timeout_s: 0.25
