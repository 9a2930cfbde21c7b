"""A floating base held fixed: the model edited so that its free joint is gone and its body sits at the home pose.

``base: fixed`` in the robot file. Exact, not a stiff spring: :func:`hold_floating_base` edits the model spec
(``mujoco.MjSpec``), removes every free joint that carries one of the robot's joints and welds its body to the
world at that joint's home pose (the ``home`` keyframe's free-joint qpos, else the model's qpos0); every keyframe
loses the free joint's 7 qpos and 6 qvel values. IK, gravity, the sim and ``check`` all load the model through
:func:`player.kinematics.mjcf.load_model`, so they all see the same held base.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

__all__ = ["HOME_KEYFRAME", "floating_bases", "hold_floating_base", "home_qpos"]

#: The keyframe that is the robot's home pose (its free joints' qpos is where a held base sits).
HOME_KEYFRAME = "home"

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)


def home_qpos(model: mujoco.MjModel) -> np.ndarray:
    """The whole ``qpos`` of the ``home`` keyframe, else the model's ``qpos0`` (a new array)."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEYFRAME)
    return np.array(model.key_qpos[key] if key >= 0 else model.qpos0, dtype=float)


def floating_bases(model: mujoco.MjModel, joint_names: Sequence[str]) -> list[int]:
    """Ids of the free joints that carry at least one of ``joint_names`` (their body is an ancestor)."""
    carried: set[int] = set()
    for name in joint_names:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0:
            continue
        body = int(model.jnt_bodyid[joint])
        while body > 0:
            carried.add(body)
            body = int(model.body_parentid[body])
    return [
        j
        for j in range(model.njnt)
        if int(model.jnt_type[j]) == _FREE and int(model.jnt_bodyid[j]) in carried
    ]


def hold_floating_base(spec: mujoco.MjSpec, model: mujoco.MjModel, joint_names: Sequence[str]) -> bool:
    """Edit ``spec`` (the one ``model`` was compiled from) so the robot's floating bases are welded at home.

    Args:
        spec: The parsed model, compiled into ``model``; edited in place (compile it again afterwards).
        model: The compiled model: joint addresses and the home pose come from it.
        joint_names: The robot's joints (a free joint that carries none of them, a loose object, stays free).

    Returns:
        Whether anything changed (False when the robot has no floating base).
    """
    free = floating_bases(model, joint_names)
    if not free:
        return False
    home = home_qpos(model)
    qpos_drop: list[int] = []
    qvel_drop: list[int] = []
    by_id = {int(j.id): j for j in spec.joints}
    for joint in free:
        qadr, vadr = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])
        element = by_id[joint]
        body = element.parent
        # A free joint's body is a child of the world: its pos/quat in the spec are its world pose.
        body.pos = home[qadr : qadr + 3]
        quat = home[qadr + 3 : qadr + 7]
        body.quat = quat / np.linalg.norm(quat)
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT  # euler/axisangle would override quat
        spec.delete(element)
        qpos_drop += range(qadr, qadr + 7)
        qvel_drop += range(vadr, vadr + 6)
    for key in spec.keys:
        # A keyframe's vectors are empty when the file does not give them (the compiler fills in qpos0).
        if len(key.qpos) == model.nq:
            key.qpos = np.delete(np.asarray(key.qpos), qpos_drop)
        if len(key.qvel) == model.nv:
            key.qvel = np.delete(np.asarray(key.qvel), qvel_drop)
    return True
