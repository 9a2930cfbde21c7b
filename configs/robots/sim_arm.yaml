# The default robot: a 6-DOF desktop arm of Dynamixel XM430-W350 servos (IDs 1..6 on one Protocol 2.0 bus).
# The same file drives the MuJoCo model (`model`) and the real arm (`bus`, `servo`). Angles in degrees.
# Position limits sit 5 deg inside the MJCF joint ranges; velocity limits stay below the no-load speed
# (46 rpm = 276 deg/s) with torque to spare for gravity and acceleration. lag_s is the servo's own lag: the
# measured position behind a continuous 0.5 Hz sine setpoint on sim/scene.xml (about damping / kp; see
# sim/README.md). A controller that holds each setpoint for one tick dt adds dt / 2 on top.
version: 1
name: sim_arm
model: package://sim/scene.xml   # sim/scene.xml of the installed player (a path is relative to this file)
units: deg

bus:
  port: /dev/ttyUSB0
  baud: 1000000
  watchdog_ms: 100
  on_fault: hold

joints:
  base:
    limits: {lower: -170, upper: 170, velocity: 200, acceleration: 1200}
    home: 0
    lag_s: 0.0441
    servo: {id: 1, model: XM430-W350, offset: 0, direction: 1}
  shoulder:
    limits: {lower: -100, upper: 100, velocity: 180, acceleration: 1000}
    home: 15
    lag_s: 0.0452
    servo: {id: 2, model: XM430-W350, offset: 0, direction: 1}
  elbow:
    limits: {lower: -135, upper: 135, velocity: 180, acceleration: 1000}
    home: 75
    lag_s: 0.0438
    servo: {id: 3, model: XM430-W350, offset: 0, direction: 1}
  wrist_pitch:
    limits: {lower: -115, upper: 115, velocity: 240, acceleration: 2000}
    home: 90
    lag_s: 0.0438
    servo: {id: 4, model: XM430-W350, offset: 0, direction: 1}
  wrist_roll:
    limits: {lower: -170, upper: 170, velocity: 240, acceleration: 2000}
    home: 0
    lag_s: 0.0439
    servo: {id: 5, model: XM430-W350, offset: 0, direction: 1}
  wrist_yaw:
    limits: {lower: -115, upper: 115, velocity: 240, acceleration: 2000}
    home: 0
    lag_s: 0.0439
    servo: {id: 6, model: XM430-W350, offset: 0, direction: 1}
