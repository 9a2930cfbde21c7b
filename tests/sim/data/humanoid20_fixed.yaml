# Test robot: tests/sim/data/humanoid20.xml, a 20-joint humanoid on a free joint (base: fixed).
# <motor> actuators named <joint>_act, driven by the sim through each joint's PD `gains`
# (kp in N m/rad, kd in N m s/rad). Angles in degrees.
version: 1
name: humanoid20_fixed
model: humanoid20.xml
units: deg
base: fixed

joints:
  left_hip_yaw:
    actuator: left_hip_yaw_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 1, model: XM430-W350}
  left_hip_roll:
    actuator: left_hip_roll_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 2, model: XM430-W350}
  left_hip_pitch:
    actuator: left_hip_pitch_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: -17.1887
    gains: {kp: 40, kd: 1.0}
    servo: {id: 3, model: XM430-W350}
  left_knee:
    actuator: left_knee_act
    limits: {lower: 0, upper: 130, velocity: 180, acceleration: 1000}
    home: 34.3775
    gains: {kp: 40, kd: 1.0}
    servo: {id: 4, model: XM430-W350}
  left_ankle_pitch:
    actuator: left_ankle_pitch_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: -17.1887
    gains: {kp: 40, kd: 1.0}
    servo: {id: 5, model: XM430-W350}
  left_ankle_roll:
    actuator: left_ankle_roll_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 6, model: XM430-W350}
  right_hip_yaw:
    actuator: right_hip_yaw_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 7, model: XM430-W350}
  right_hip_roll:
    actuator: right_hip_roll_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 8, model: XM430-W350}
  right_hip_pitch:
    actuator: right_hip_pitch_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: -17.1887
    gains: {kp: 40, kd: 1.0}
    servo: {id: 9, model: XM430-W350}
  right_knee:
    actuator: right_knee_act
    limits: {lower: 0, upper: 130, velocity: 180, acceleration: 1000}
    home: 34.3775
    gains: {kp: 40, kd: 1.0}
    servo: {id: 10, model: XM430-W350}
  right_ankle_pitch:
    actuator: right_ankle_pitch_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: -17.1887
    gains: {kp: 40, kd: 1.0}
    servo: {id: 11, model: XM430-W350}
  right_ankle_roll:
    actuator: right_ankle_roll_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 12, model: XM430-W350}
  left_shoulder_pitch:
    actuator: left_shoulder_pitch_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 11.4592
    gains: {kp: 40, kd: 1.0}
    servo: {id: 13, model: XM430-W350}
  left_shoulder_roll:
    actuator: left_shoulder_roll_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 5.7296
    gains: {kp: 40, kd: 1.0}
    servo: {id: 14, model: XM430-W350}
  left_shoulder_yaw:
    actuator: left_shoulder_yaw_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 15, model: XM430-W350}
  left_elbow:
    actuator: left_elbow_act
    limits: {lower: -130, upper: 0, velocity: 180, acceleration: 1000}
    home: -28.6479
    gains: {kp: 40, kd: 1.0}
    servo: {id: 16, model: XM430-W350}
  right_shoulder_pitch:
    actuator: right_shoulder_pitch_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 11.4592
    gains: {kp: 40, kd: 1.0}
    servo: {id: 17, model: XM430-W350}
  right_shoulder_roll:
    actuator: right_shoulder_roll_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: -5.7296
    gains: {kp: 40, kd: 1.0}
    servo: {id: 18, model: XM430-W350}
  right_shoulder_yaw:
    actuator: right_shoulder_yaw_act
    limits: {lower: -80, upper: 80, velocity: 180, acceleration: 1000}
    home: 0.0
    gains: {kp: 40, kd: 1.0}
    servo: {id: 19, model: XM430-W350}
  right_elbow:
    actuator: right_elbow_act
    limits: {lower: -130, upper: 0, velocity: 180, acceleration: 1000}
    home: -28.6479
    gains: {kp: 40, kd: 1.0}
    servo: {id: 20, model: XM430-W350}
