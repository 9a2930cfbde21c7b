"""A robot file drafted from any MJCF model: the joints it can drive, with limits from the model's physics.

``player robot init`` runs :func:`draft_robot` and writes the draft with
:func:`player.kinematics.robot_draft_yaml.format_robot_draft`. This module walks the model (which joints an
actuator can drive, which are tied, free or ball joints, the home state); the rules that set each driven joint's
numbers are in :mod:`player.kinematics.joint_draft`, stated there and repeated in the file's comments.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from player.errors import RobotConfigError
from player.kinematics.floating_base import floating_bases
from player.kinematics.joint_draft import (
    SERVO_TABLE,
    Actuation,
    DraftRules,
    JointDraft,
    NotDrivable,
    ServoRating,
    draft_joint,
)
from player.kinematics.mjcf import load_mjcf, site_names

__all__ = [
    "SERVO_TABLE",
    "DraftRules",
    "JointDraft",
    "RobotDraft",
    "ServoRating",
    "UndrivenJoint",
    "draft_robot",
]


class UndrivenJoint(NamedTuple):
    """A joint of the model that the draft leaves out, and why."""

    name: str
    reason: str


@dataclass(frozen=True)
class RobotDraft:
    """A robot file's content drafted from an MJCF model.

    Attributes:
        name: The model's name.
        model_path: The MJCF file (absolute).
        rules: The rules that produced it.
        joints: The driven joints, in model order.
        undriven: Joints left out (mimic fingers, joints without a usable actuator, ball joints).
        unused_actuators: Actuators that drive none of the joints, with why.
        sites: Site names (pose-track candidates).
        free_joint: The name of the free joint that carries the robot's joints (its floating base), else None.
        home_source: ``keyframe home`` or ``qpos0``.
        scenery: Free joints of bodies that carry none of the robot's joints (loose objects, left to physics).
        tool_bodies: The named leaf bodies moved by a driven joint (the ends of the chains): where a tool is,
            for pose tracks keyed on a body.
    """

    name: str
    model_path: Path
    rules: DraftRules
    joints: tuple[JointDraft, ...]
    undriven: tuple[UndrivenJoint, ...]
    unused_actuators: tuple[UndrivenJoint, ...]
    sites: tuple[str, ...]
    free_joint: str | None
    home_source: str
    scenery: tuple[str, ...] = ()
    tool_bodies: tuple[str, ...] = ()


class _HomeState(NamedTuple):
    """The model at rest at its home pose."""

    data: mujoco.MjData
    inertia: np.ndarray  # mj_fullM: the diagonal includes dof_armature
    gravity: np.ndarray  # at rest (qvel = 0) the bias force is gravity alone
    from_keyframe: bool  # the model has a ``home`` keyframe (else qpos0)


def draft_robot(model_path: str | os.PathLike[str], rules: DraftRules | None = None) -> RobotDraft:
    """Draft a robot file's content from an MJCF model (see :mod:`player.kinematics.joint_draft` for the rules).

    Raises:
        RobotConfigError: The model does not load, or has no joint the player can drive.
    """
    rules = rules or DraftRules()
    if not rules.margin_deg >= 0.0:
        raise RobotConfigError(
            f"expected a margin of 0 or more degrees, found {rules.margin_deg}", field="margin"
        )
    path = Path(model_path).resolve()
    model = load_mjcf(path)
    home = _home_state(model)
    actuations, unused, refused = _actuations(model)
    followers = _equality_followers(model, set(actuations))
    joints: list[JointDraft] = []
    undriven: list[UndrivenJoint] = []
    free_joints: list[int] = []
    for joint in range(model.njnt):
        name = _name(model, mujoco.mjtObj.mjOBJ_JOINT, joint) or f"(unnamed joint #{joint})"
        jtype = int(model.jnt_type[joint])
        if jtype == int(mujoco.mjtJoint.mjJNT_FREE):
            free_joints.append(joint)
            continue
        if jtype == int(mujoco.mjtJoint.mjJNT_BALL):
            undriven.append(
                UndrivenJoint(name, "a ball joint (3 degrees of freedom): the player drives 1-dof joints")
            )
            continue
        if joint in followers:
            undriven.append(UndrivenJoint(name, followers[joint]))
            unused.extend(
                UndrivenJoint(
                    _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a.actuator), f"drives {name}, which is tied"
                )
                for a in actuations.get(joint, [])
            )
            continue
        found = actuations.get(joint)
        drafted = _joint_or_reason(
            model, joint, name, found, refused, home, rules, rules.first_id + len(joints)
        )
        if isinstance(drafted, str):
            undriven.append(UndrivenJoint(name, drafted))
            continue
        joints.append(drafted)
        unused.extend(
            UndrivenJoint(
                _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a.actuator), f"a second actuator on {name}"
            )
            for a in (found or [])[1:]
        )
    if not joints:
        reasons = "; ".join(f"{u.name}: {u.reason}" for u in (undriven or unused)[:4])
        raise RobotConfigError(
            "the model has no hinge or slide joint driven by a position, motor or general actuator"
            + (f" ({reasons})" if reasons else ""),
            source=str(path),
        )
    return _robot_draft(model, path, rules, joints, undriven, unused, free_joints, home.from_keyframe)


def _home_state(model: mujoco.MjModel) -> _HomeState:
    """The model at rest at its ``home`` keyframe (else ``qpos0``): the inertia and gravity the rules use."""
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    return _HomeState(data, inertia, data.qfrc_bias.copy(), key >= 0)


def _joint_or_reason(
    model: mujoco.MjModel,
    joint: int,
    name: str,
    found: list[Actuation] | None,
    refused: dict[int, str],
    home: _HomeState,
    rules: DraftRules,
    servo_id: int,
) -> JointDraft | str:
    """A hinge or slide joint drafted with its first actuator, or the sentence saying why it is left out."""
    if found is None:
        return refused.get(joint, "no actuator drives it (it moves only with the physics)")
    # A robot file names its joints and actuators: an unnamed one cannot be driven.
    if not _name(model, mujoco.mjtObj.mjOBJ_JOINT, joint):
        return "has no name in the model: name it to drive it"
    if not _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, found[0].actuator):
        return f"its actuator #{found[0].actuator} has no name: name it"
    dof = int(model.jnt_dofadr[joint])
    try:
        return draft_joint(
            model,
            joint,
            name,
            found[0],
            float(home.data.qpos[model.jnt_qposadr[joint]]),
            float(home.inertia[dof, dof]),
            float(home.gravity[dof]),
            rules,
            servo_id,
        )
    except NotDrivable as why:
        return str(why)


def _robot_draft(
    model: mujoco.MjModel,
    path: Path,
    rules: DraftRules,
    joints: list[JointDraft],
    undriven: list[UndrivenJoint],
    unused: list[UndrivenJoint],
    free_joints: list[int],
    home_from_keyframe: bool,
) -> RobotDraft:
    """The draft, with its free joints sorted into the floating base and scenery."""
    # The base is the free joint that carries the robot's joints; other free bodies are scenery (a table box).
    bases = floating_bases(model, [j.name for j in joints])
    free_names = {
        j: _name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"(unnamed joint #{j})" for j in free_joints
    }
    return RobotDraft(
        name=_model_name(model) or path.stem,
        model_path=path,
        rules=rules,
        joints=tuple(joints),
        undriven=tuple(undriven),
        unused_actuators=tuple(unused),
        sites=site_names(model),
        free_joint=free_names[bases[0]] if bases else None,
        scenery=tuple(free_names[j] for j in free_joints if j not in bases),
        tool_bodies=_chain_ends(model, [j.name for j in joints]),
        home_source="keyframe home" if home_from_keyframe else "qpos0",
    )


def _chain_ends(model: mujoco.MjModel, joint_names: list[str]) -> tuple[str, ...]:
    """Named bodies with no child body that a driven joint moves, in model order."""
    driven = {
        int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]) for n in joint_names
    }
    parents = {int(p) for p in model.body_parentid[1:]}
    ends = []
    for body in range(1, model.nbody):
        name = _name(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body in parents or not name:
            continue
        ancestor = body
        while ancestor > 0 and ancestor not in driven:
            ancestor = int(model.body_parentid[ancestor])
        if ancestor > 0:
            ends.append(name)
    return tuple(ends)


def _model_name(model: mujoco.MjModel) -> str:
    # <mujoco model="..."> is the first name in the model's name buffer.
    names = bytes(model.names)
    return names[: names.find(b"\0")].decode("utf-8", "replace") if names else ""


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, index: int) -> str:
    return mujoco.mj_id2name(model, kind, index) or ""


def _actuations(
    model: mujoco.MjModel,
) -> tuple[dict[int, list[Actuation]], list[UndrivenJoint], dict[int, str]]:
    """Each joint's usable actuators, and the actuators the player cannot use, with why.

    Also, per joint, why its own actuator cannot drive it (the reason a joint left with none is not driven).
    """
    by_joint: dict[int, list[Actuation]] = {}
    unused: list[UndrivenJoint] = []
    refused: dict[int, str] = {}
    for actuator in range(model.nu):
        name = _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator) or f"#{actuator}"
        if int(model.actuator_trntype[actuator]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            unused.append(UndrivenJoint(name, "drives a tendon, site or body, not a joint"))
            continue
        joint = int(model.actuator_trnid[actuator, 0])
        how = _drive_of(model, actuator)
        if isinstance(how, str):  # why the player cannot use it
            unused.append(UndrivenJoint(name, how))
            refused.setdefault(joint, f"its actuator {name!r} cannot drive it: {how}")
            continue
        by_joint.setdefault(joint, []).append(how)
    return by_joint, unused, refused


def _drive_of(model: mujoco.MjModel, actuator: int) -> Actuation | str:
    """How a joint actuator drives its joint, or why the player cannot use it."""
    gear = float(model.actuator_gear[actuator, 0])
    gain = float(model.actuator_gainprm[actuator, 0])
    bias = model.actuator_biasprm[actuator]
    fixed_gain = int(model.actuator_gaintype[actuator]) == int(mujoco.mjtGain.mjGAIN_FIXED)
    biastype = int(model.actuator_biastype[actuator])
    if not fixed_gain or gain == 0.0:
        return "its gain is not a fixed number (a muscle or user actuator)"
    if biastype == int(mujoco.mjtBias.mjBIAS_AFFINE) and bias[0] == 0.0 and bias[1] == -gain and gear == 1.0:
        if gain < 0.0:
            return f"its kp is negative ({gain:g}): it would push the joint away from its goal"
        return Actuation(actuator, "position", gain * gear)
    if biastype == int(mujoco.mjtBias.mjBIAS_NONE) or (
        biastype == int(mujoco.mjtBias.mjBIAS_AFFINE) and not bias.any()
    ):
        return Actuation(actuator, "torque", gain * gear)
    return "neither a position servo (biasprm = 0 -kp -kv, gear 1) nor a torque input"


def _equality_followers(model: mujoco.MjModel, actuated: set[int]) -> dict[int, str]:
    """Joints an ``<equality><joint>`` ties to another (or locks), with a sentence saying so.

    MuJoCo couples the pair both ways, so the order of ``joint1`` and ``joint2`` does not say which is driven: the
    one an actuator drives is the leader (a gripper's servo), the other its mimic. When both or neither are
    actuated, ``joint1`` follows ``joint2`` (the polynomial's own direction).
    """
    followers: dict[int, str] = {}
    for eq in range(model.neq):
        if int(model.eq_type[eq]) != int(mujoco.mjtEq.mjEQ_JOINT) or not model.eq_active0[eq]:
            continue
        follower, leader = int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq])
        if leader >= 0 and follower in actuated and leader not in actuated:
            follower, leader = leader, follower
        label = _name(model, mujoco.mjtObj.mjOBJ_EQUALITY, eq)
        label = f"equality {label}" if label else "an <equality><joint>"
        if leader < 0:
            followers[follower] = f"locked by {label}"
        else:
            leader_name = _name(model, mujoco.mjtObj.mjOBJ_JOINT, leader)
            followers[follower] = (
                f"tied to {leader_name} by {label} (a mimic joint: it follows, it is not driven)"
            )
    return followers
