"""The robot file against its MJCF model: every joint and actuator found, of the kind the file says.

One check, used by the sim (which drives the actuators), by IK and gravity (which read the joints) and by
``player check`` for every animation, so that ``check`` refuses in the same words whatever ``play`` would.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco

from player.errors import RobotConfigError
from player.kinematics.actuators import refusal
from player.robot import PdGains, Robot

__all__ = ["ResolvedJoints", "check_robot_model", "resolve_joints", "resolve_robot_joints"]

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
    gains: Sequence[PdGains | None] | None = None,
    robot_source: str | None = None,
) -> ResolvedJoints:
    """Find each joint and the actuator that drives it, and check that the sim can drive it.

    The sim drives position servos, and torque actuators through the robot file's PD (see
    :mod:`player.kinematics.actuators`); anything else is refused here, so that ``check`` says it as ``play`` does.

    Args:
        model: The compiled model.
        source: The MJCF file, for messages.
        joint_names: The joints, in robot order.
        actuator_names: Each joint's actuator (default: named like the joint).
        kinds: Each joint's type as the robot file states it (``hinge`` or ``slide``), checked when given.
        gains: Each joint's PD gains from the robot file (None: none given).
        robot_source: The robot file the names come from: when given, an error names it and the joint's field
            there (``joints.<name>``, ``.actuator``, ``.type``), and the model in its text.

    Raises:
        RobotConfigError: Naming the joint or actuator that is missing or not what it should be.
    """
    actuator_names = list(joint_names) if actuator_names is None else list(actuator_names)

    def fail(problem: str, name: str, field: str = "") -> RobotConfigError:
        if robot_source is None:
            return RobotConfigError(problem, source=source)
        return RobotConfigError(
            f"{problem} (in {source})", source=robot_source, field=f"joints.{name}{field}"
        )

    qpos, dof, actuators = [], [], []
    for index, name in enumerate(joint_names):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0:
            raise fail(f"the model has no joint {name!r}", name)
        kind = _KINDS.get(int(model.jnt_type[joint]))
        if kind is None:
            raise fail(f"joint {name!r} is not a hinge or slide joint", name)
        if kinds is not None and kinds[index] != kind:
            raise fail(
                f"joint {name!r} is a {kind} joint in the model, but the robot file says type: {kinds[index]}",
                name,
                ".type",
            )
        actuator_name = actuator_names[index]
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator_name)
        if actuator < 0:
            raise fail(
                f"the model has no actuator {actuator_name!r} for joint {name!r} (give the joint `actuator:` in "
                "the robot file when its name differs)",
                name,
                ".actuator",
            )
        why = refusal(model, actuator, joint, gains is not None and gains[index] is not None)
        if why is not None:
            unit = ("N/m", "N s/m") if kind == "slide" else ("N m/rad", "N m s/rad")
            raise fail(
                f"actuator {actuator_name!r} of joint {name!r} {why}; the sim drives a <position> actuator, or a "
                f"<motor>/<general> (joint transmission, no activation dynamics) through the PD of the joint's "
                f"`gains: {{kp: ..., kd: ...}}` in the robot file (kp in {unit[0]}, kd in {unit[1]})",
                name,
                ".actuator",
            )
        qpos.append(int(model.jnt_qposadr[joint]))
        dof.append(int(model.jnt_dofadr[joint]))
        actuators.append(actuator)
    return ResolvedJoints(qpos, dof, actuators)


def check_robot_model(robot: Robot) -> mujoco.MjModel:
    """Load the robot's model as the sim will and check every joint and actuator against the robot file.

    The model is :func:`player.kinematics.mjcf.load_model`'s (gains applied, a fixed base welded); it is returned.

    Raises:
        RobotConfigError: The model does not load (MuJoCo's message on one line, or the mesh file missing with
            the path MuJoCo looked in), or a joint or actuator is missing, of another kind, or not drivable.
    """
    from player.kinematics.mjcf import load_model  # mjcf imports this module to resolve the joints

    model = load_model(robot)
    resolve_robot_joints(model, robot)
    return model


def resolve_robot_joints(model: mujoco.MjModel, robot: Robot) -> ResolvedJoints:
    """:func:`resolve_joints` with everything the robot file says of its joints (actuators, types, gains)."""
    return resolve_joints(
        model,
        str(robot.model_path),
        robot.joint_names,
        [j.actuator for j in robot.joints],
        [j.kind for j in robot.joints],
        [j.gains for j in robot.joints],
        robot_source=robot.source,
    )
