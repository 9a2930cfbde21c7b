"""The one MJCF loader: a robot's MuJoCo model, with MuJoCo's errors re-raised as ours on one line."""

from __future__ import annotations

import os

import mujoco

from player.errors import RobotConfigError
from player.robot import Robot

__all__ = ["load_mjcf", "load_model", "site_names"]


def load_mjcf(path: str | os.PathLike[str]) -> mujoco.MjModel:
    """Load an MJCF file.

    Raises:
        RobotConfigError: When MuJoCo cannot parse or compile it; the message is MuJoCo's, on one line.
    """
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        # MuJoCo's message spans lines ("XML parse error 6:\nError=..."); the CLI promises one line.
        problem = " ".join(str(exc).split())
        raise RobotConfigError(
            f"cannot load the MJCF model: {problem} (reported by MuJoCo)", source=str(path)
        ) from exc


def load_model(robot: Robot) -> mujoco.MjModel:
    """Load the robot's MJCF model (see :func:`load_mjcf`)."""
    return load_mjcf(robot.model_path)


def site_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """Names of every named site of ``model``."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite))
    return tuple(n for n in names if n)
