"""Keyframe motion player for Dynamixel servos and a MuJoCo simulated arm.

The public API, flat: load an animation and a robot, build a motion, play it on a backend.

>>> from player import load_animation, load_robot, build_motion
"""

from player.animation import Animation, JointTrack, PoseTrack, load_animation, save_animation
from player.backends.base import Backend, JointState
from player.backends.registry import create_backend
from player.errors import (
    AnimationError,
    BackendError,
    CommunicationError,
    InputError,
    KinematicsError,
    LimitViolationError,
    NotSupportedError,
    PlayerError,
    PlayerWarning,
    PortBusyError,
    RobotConfigError,
    ServoHardwareError,
    UnknownNameError,
)
from player.interpolation.joint_curve import INTERPOLATIONS, TANGENT_RULES, JointCurve, Key
from player.interpolation.orientation_curve import ORIENTATION_METHODS, OrientationCurve
from player.playback.clock import FakeClock, MonotonicClock, Ticker
from player.playback.loop import Playback, PlaybackOptions, PlaybackSummary
from player.playback.motion import Motion, build_motion
from player.playback.safety import SafetyFilter, Violation, preflight
from player.playback.telemetry import Telemetry
from player.robot import Robot, load_robot

__all__ = [
    "INTERPOLATIONS",
    "ORIENTATION_METHODS",
    "TANGENT_RULES",
    "Animation",
    "AnimationError",
    "Backend",
    "BackendError",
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
    "OrientationCurve",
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
    "Telemetry",
    "Ticker",
    "UnknownNameError",
    "Violation",
    "build_motion",
    "create_backend",
    "load_animation",
    "load_robot",
    "preflight",
    "save_animation",
]
