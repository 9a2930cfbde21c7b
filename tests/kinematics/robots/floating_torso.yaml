# Test robot for tests/kinematics: the sim arm's limits (deg) on floating_torso.xml.
version: 1
name: floating_torso
model: floating_torso.xml
units: deg
joints:
  base: {limits: {lower: -170, upper: 170, velocity: 200, acceleration: 1200}, home: 0, servo: {id: 1, model: XM430-W350}}
  shoulder: {limits: {lower: -100, upper: 100, velocity: 180, acceleration: 1000}, home: 15, servo: {id: 2, model: XM430-W350}}
  elbow: {limits: {lower: -135, upper: 135, velocity: 180, acceleration: 1000}, home: 75, servo: {id: 3, model: XM430-W350}}
  wrist_pitch: {limits: {lower: -115, upper: 115, velocity: 240, acceleration: 2000}, home: 60, servo: {id: 4, model: XM430-W350}}
  wrist_roll: {limits: {lower: -170, upper: 170, velocity: 240, acceleration: 2000}, home: 0, servo: {id: 5, model: XM430-W350}}
  wrist_yaw: {limits: {lower: -115, upper: 115, velocity: 240, acceleration: 2000}, home: 0, servo: {id: 6, model: XM430-W350}}
