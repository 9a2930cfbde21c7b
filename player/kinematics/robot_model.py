"""The robot file against its MJCF model: every joint and actuator found, of the kind the file says.

One check, used by the sim (which drives the actuators), by IK and gravity (which read the joints) and by
``player check`` for every animation, so that ``check`` refuses in the same words whatever ``play`` would.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco

from player.errors import RobotConfigError
from player.kinematics.mjcf import load_model
from player.robot import Robot

__all__ = ["ResolvedJoints", "check_robot_model", "resolve_joints"]

_KINDS = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}


class ResolvedJoints(NamedTuple):
    """Where the robot's joints live in a model, in robot joint order.

    Attributes:
        qpos: Addresses in ``qpos``.
        dof: Addresses in ``qvel``.
        actuators: Actuator ids.
    """

    qpos: list[int]
    dof: list[int]
    actuators: list[int]


def resolve_joints(
    model: mujoco.MjModel,
    source: str,
    joint_names: Sequence[str],
    actuator_names: Sequence[str] | None = None,
    kinds: Sequence[str] | None = None,
) -> ResolvedJoints:
    """Find each joint and the position actuator that drives it.

    Args:
        model: The compiled model.
        source: The MJCF file, for messages.
        joint_names: The joints, in robot order.
        actuator_names: Each joint's actuator (default: named like the joint).
        kinds: Each joint's type as the robot file states it (``hinge`` or ``slide``), checked when given.

    Raises:
        RobotConfigError: Naming the joint or actuator that is missing or not what it should be.
    """
    actuator_names = list(joint_names) if actuator_names is None else list(actuator_names)
    qpos, dof, actuators = [], [], []
    for index, name in enumerate(joint_names):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0:
            raise RobotConfigError(f"the model has no joint {name!r}", source=source)
        kind = _KINDS.get(int(model.jnt_type[joint]))
        if kind is None:
            raise RobotConfigError(f"joint {name!r} is not a hinge or slide joint", source=source)
        if kinds is not None and kinds[index] != kind:
            raise RobotConfigError(
                f"joint {name!r} is a {kind} joint in the model, but the robot file says type: {kinds[index]}",
                source=source,
            )
        actuator_name = actuator_names[index]
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator_name)
        if actuator < 0:
            raise RobotConfigError(
                f"the model has no actuator {actuator_name!r} for joint {name!r} (give the joint `actuator:` in "
                "the robot file when its name differs)",
                source=source,
            )
        if (
            int(model.actuator_trntype[actuator]) != int(mujoco.mjtTrn.mjTRN_JOINT)
            or model.actuator_trnid[actuator, 0] != joint
        ):
            raise RobotConfigError(f"actuator {actuator_name!r} does not drive joint {name!r}", source=source)
        if model.actuator_biasprm[actuator, 1] != -model.actuator_gainprm[actuator, 0]:
            raise RobotConfigError(
                f"actuator {actuator_name!r} is not a position actuator (<position>, or <general> with "
                "biasprm = -gainprm); the sim drives position servos",
                source=source,
            )
        qpos.append(int(model.jnt_qposadr[joint]))
        dof.append(int(model.jnt_dofadr[joint]))
        actuators.append(actuator)
    return ResolvedJoints(qpos, dof, actuators)


def check_robot_model(robot: Robot) -> mujoco.MjModel:
    """Load the robot's model and check every joint and actuator against the robot file; return the model.

    Raises:
        RobotConfigError: The model does not load (MuJoCo's message, on one line), or a joint or actuator is
            missing or of another kind.
    """
    model = load_model(robot)
    resolve_joints(
        model,
        str(robot.model_path),
        robot.joint_names,
        [j.actuator for j in robot.joints],
        [j.kind for j in robot.joints],
    )
    return model
