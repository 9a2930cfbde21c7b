"""Kinematics: inverse kinematics on the robot's MJCF model and the compilation of pose tracks to joint streams.

A flat public API over these modules: :mod:`player.kinematics.mjcf` (the one MJCF loader, with
:mod:`player.kinematics.actuators`, the PD of ``gains``, and :mod:`player.kinematics.floating_base`, ``base:
fixed``), :mod:`player.kinematics.robot_model` (the robot file against its model),
:mod:`player.kinematics.ik_solver` (the damped-least-squares solver, with the constraints of
:class:`player.animation.PoseConstraint`),
:mod:`player.kinematics.path_tracker` (global start, local tracking, re-seeding: a whole path solved continuously),
:mod:`player.kinematics.pose_compiler` (pose tracks solved at the control rate into a ``Motion``) and
:mod:`player.kinematics.ik_report` (unreachable intervals and branch flips found while compiling).
"""

from __future__ import annotations

from player.kinematics.actuators import drive_with_gains, joint_stiffness
from player.kinematics.floating_base import HOME_KEYFRAME, home_qpos
from player.kinematics.ik_report import BranchFlip, IKReport, UnreachableInterval
from player.kinematics.ik_solver import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKSolver,
    chain_joint_names,
)
from player.kinematics.mjcf import load_mjcf, load_model, site_names
from player.kinematics.path_tracker import MISS_REASONS, TrackedPath, classify_miss, track_path
from player.kinematics.pose_compiler import CompiledPoses, compile_pose_tracks
from player.kinematics.robot_model import ResolvedJoints, check_robot_model, resolve_joints

__all__ = [
    "HOME_KEYFRAME",
    "MISS_REASONS",
    "ORIENTATION_TOLERANCE",
    "POSITION_TOLERANCE",
    "BranchFlip",
    "CompiledPoses",
    "IKReport",
    "IKResult",
    "IKSolver",
    "ResolvedJoints",
    "TrackedPath",
    "UnreachableInterval",
    "chain_joint_names",
    "check_robot_model",
    "classify_miss",
    "compile_pose_tracks",
    "drive_with_gains",
    "home_qpos",
    "joint_stiffness",
    "load_mjcf",
    "load_model",
    "resolve_joints",
    "site_names",
    "track_path",
]
