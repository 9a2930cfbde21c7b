"""Kinematics: inverse kinematics on the robot's MJCF model and the compilation of pose tracks to joint streams.

A flat public API over these modules: :mod:`player.kinematics.mjcf` (the one MJCF loader), :mod:`player.kinematics.ik_solver` (the damped-least-squares solver),
:mod:`player.kinematics.pose_compiler` (pose tracks solved at the control rate into a ``Motion``) and
:mod:`player.kinematics.ik_report` (unreachable intervals and branch flips found while compiling).
"""

from __future__ import annotations

from player.kinematics.ik_report import BranchFlip, IKReport, UnreachableInterval
from player.kinematics.ik_solver import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKSolver,
    chain_joint_names,
)
from player.kinematics.mjcf import load_mjcf, load_model, site_names
from player.kinematics.pose_compiler import CompiledPoses, compile_pose_tracks
from player.kinematics.robot_model import ResolvedJoints, check_robot_model, resolve_joints

__all__ = [
    "ORIENTATION_TOLERANCE",
    "POSITION_TOLERANCE",
    "BranchFlip",
    "CompiledPoses",
    "IKReport",
    "IKResult",
    "IKSolver",
    "ResolvedJoints",
    "UnreachableInterval",
    "chain_joint_names",
    "check_robot_model",
    "compile_pose_tracks",
    "load_mjcf",
    "load_model",
    "resolve_joints",
    "site_names",
]
