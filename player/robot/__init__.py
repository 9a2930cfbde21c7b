"""The robot: its description (:mod:`.model`), the robot file's reader (:mod:`.reader`) and editor (:mod:`.edit`).

The MJCF draft (``player robot init``) reads MuJoCo models, so it lives with the kinematics:
:mod:`player.kinematics.robot_draft`.
"""

from player.robot.model import (
    BASE_MODES,
    FAULT_POLICIES,
    JOINT_TYPES,
    SERVO_MODELS,
    SLIDE_UNITS,
    TRACKING_POLICIES,
    UNITS,
    BusConfig,
    JointSpec,
    PdGains,
    Robot,
    ServoSpec,
)
from player.robot.reader import (
    DYNAMIXEL_BAUDS,
    PACKAGE_SCHEME,
    configs_dir,
    default_robot_path,
    load_robot,
    package_path,
    parse_robot,
    resolve_model_path,
)

__all__ = [
    "BASE_MODES",
    "DYNAMIXEL_BAUDS",
    "FAULT_POLICIES",
    "JOINT_TYPES",
    "PACKAGE_SCHEME",
    "SERVO_MODELS",
    "SLIDE_UNITS",
    "TRACKING_POLICIES",
    "UNITS",
    "BusConfig",
    "JointSpec",
    "PdGains",
    "Robot",
    "ServoSpec",
    "configs_dir",
    "default_robot_path",
    "load_robot",
    "package_path",
    "parse_robot",
    "resolve_model_path",
]
