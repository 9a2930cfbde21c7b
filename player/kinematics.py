"""Kinematics: inverse kinematics on the robot's MJCF model and the compilation of pose tracks to joint streams.

A flat public API over three modules: :mod:`player.ik_solver` (the damped-least-squares solver),
:mod:`player.pose_compiler` (pose tracks solved at the control rate into a ``Motion``) and
:mod:`player.ik_report` (unreachable intervals and branch flips found while compiling).
"""

from __future__ import annotations

from player.ik_report import BranchFlip, IKReport, UnreachableInterval
from player.ik_solver import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKSolver,
    chain_joint_names,
    load_model,
    site_names,
)
from player.pose_compiler import CompiledPoses, compile_pose_tracks

__all__ = [
    "ORIENTATION_TOLERANCE",
    "POSITION_TOLERANCE",
    "BranchFlip",
    "CompiledPoses",
    "IKReport",
    "IKResult",
    "IKSolver",
    "UnreachableInterval",
    "chain_joint_names",
    "compile_pose_tracks",
    "load_model",
    "site_names",
]
