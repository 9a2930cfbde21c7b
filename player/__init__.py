"""Keyframe motion player for Dynamixel servos and a MuJoCo simulated arm.

The public API, flat: load an animation and a robot, plan the run (everything checked before anything moves),
play the plan on a backend; :func:`smooth_stop` turns Ctrl-C and SIGTERM into the smooth stop. README.md's
"Scripting" section shows whole scripts (play, puppet, render, doctor).

>>> from player import load_animation, load_robot, plan, play, open_backend
"""

from player.animation import Animation, JointTrack, PoseTrack, load_animation, save_animation
from player.backends.base import Backend, JointState
from player.backends.registry import create_backend, open_backend
from player.errors import (
    AnimationError,
    BackendError,
    CommunicationError,
    InputError,
    KinematicsError,
    LimitViolationError,
    NotSupportedError,
    OptionError,
    PlayerError,
    PlayerWarning,
    PortBusyError,
    RobotConfigError,
    ServoHardwareError,
    UnknownNameError,
    UnknownOptionError,
)
from player.interpolation.joint_curve import INTERPOLATIONS, TANGENT_RULES, JointCurve, Key
from player.interpolation.orientation_curve import ORIENTATION_METHODS, OrientationCurve
from player.playback import (
    Clock,
    FakeClock,
    MonotonicClock,
    Motion,
    Playback,
    PlaybackOptions,
    PlaybackSummary,
    SafetyFilter,
    Telemetry,
    Ticker,
    Violation,
    build_motion,
    preflight,
)
from player.playback.session import Plan, plan, play
from player.robot import Robot, configs_dir, load_robot
from player.signals import StopRequest, smooth_stop

__all__ = [
    "INTERPOLATIONS",
    "ORIENTATION_METHODS",
    "TANGENT_RULES",
    "Animation",
    "AnimationError",
    "Backend",
    "BackendError",
    "Clock",
    "CommunicationError",
    "FakeClock",
    "InputError",
    "JointCurve",
    "JointState",
    "JointTrack",
    "Key",
    "KinematicsError",
    "LimitViolationError",
    "MonotonicClock",
    "Motion",
    "NotSupportedError",
    "OptionError",
    "OrientationCurve",
    "Plan",
    "Playback",
    "PlaybackOptions",
    "PlaybackSummary",
    "PlayerError",
    "PlayerWarning",
    "PortBusyError",
    "PoseTrack",
    "Robot",
    "RobotConfigError",
    "SafetyFilter",
    "ServoHardwareError",
    "StopRequest",
    "Telemetry",
    "Ticker",
    "UnknownNameError",
    "UnknownOptionError",
    "Violation",
    "build_motion",
    "configs_dir",
    "create_backend",
    "load_animation",
    "load_robot",
    "open_backend",
    "plan",
    "play",
    "preflight",
    "save_animation",
    "smooth_stop",
]
