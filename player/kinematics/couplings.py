"""Joints that follow a driven joint through an ``<equality><joint>``: what IK moves with the joints it solves for.

A telescoping arm (Hello Robot Stretch) or a linked gripper ties joints together in the MJCF: MuJoCo holds
``q1 - q1_0 = c0 + c1 d + c2 d^2 + c3 d^3 + c4 d^4`` with ``d = q2 - q2_0`` (``polycoef``, positions relative to
``qpos0``). The robot file names only the servo's joint; the others are followers. :func:`joint_couplings` finds,
for each follower, the robot joint it follows and the polynomial in that joint, so that inverse kinematics can set
the follower from the leader and add the follower's Jacobian column, times the polynomial's slope, to the
leader's. Where the robot drives ``joint1`` of the pair, the relation is inverted; only a linear one can be.

A fixed tendon over two joints held at its length by an ``<equality><tendon>`` (``c_a q_a + c_b q_b`` constant,
another way to tie a telescoping arm's segments) is the linear coupling ``q_b - q_b0 = (d0 - c_a (q_a - q_a0)) /
c_b``, with ``d0`` the equality's first coefficient.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco

from player.errors import KinematicsError

__all__ = ["JointCoupling", "joint_couplings"]

_EQ_JOINT = int(mujoco.mjtEq.mjEQ_JOINT)
_EQ_TENDON = int(mujoco.mjtEq.mjEQ_TENDON)
_WRAP_JOINT = int(mujoco.mjtWrap.mjWRAP_JOINT)


class JointCoupling(NamedTuple):
    """One follower joint, set from a robot joint: ``follower = follower_q0 + poly(leader - leader_q0)``.

    Attributes:
        follower: The follower's joint id in the model.
        leader: The robot joint it follows.
        follower_q0: The follower's ``qpos0``.
        leader_q0: The leader's ``qpos0``.
        coefficients: ``(a0, a1, a2, a3, a4)`` of the polynomial in the leader's offset from its ``qpos0``.
    """

    follower: int
    leader: str
    follower_q0: float
    leader_q0: float
    coefficients: tuple[float, float, float, float, float]

    def value(self, leader: float) -> float:
        """The follower's position for the leader at ``leader``."""
        a0, a1, a2, a3, a4 = self.coefficients
        d = leader - self.leader_q0
        return self.follower_q0 + a0 + d * (a1 + d * (a2 + d * (a3 + d * a4)))

    def slope(self, leader: float) -> float:
        """The follower's rate per unit of the leader (its slope) at ``leader``."""
        _, a1, a2, a3, a4 = self.coefficients
        d = leader - self.leader_q0
        return a1 + d * (2.0 * a2 + d * (3.0 * a3 + d * 4.0 * a4))


def joint_couplings(model: mujoco.MjModel, robot_joints: Sequence[str]) -> dict[int, JointCoupling]:
    """Each joint an active ``<equality><joint>`` ties to one of ``robot_joints``, by joint id.

    Chains of couplings (``l0`` follows ``l1``, which follows the driven ``l2``) are followed to the robot joint.
    A robot joint's ``joint1`` side ties its ``joint2`` only by a linear polynomial (the only kind that inverts);
    a follower tied otherwise is left out, and IK refuses a chain it sits on.

    Raises:
        KinematicsError: A chain of couplings with a non-linear step.
    """
    names = set(robot_joints)
    edges: dict[int, tuple[int, tuple[float, ...], int]] = {}  # follower -> (leader id, coefficients, eq)
    for eq in range(model.neq):
        if int(model.eq_type[eq]) != _EQ_JOINT or not model.eq_active0[eq] or model.eq_obj2id[eq] < 0:
            continue
        j1, j2 = int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq])
        polycoef = tuple(float(c) for c in model.eq_data[eq, :5])
        name1 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j1) or ""
        if name1 in names and (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j2) or "") not in names:
            c0, c1, *higher = polycoef
            if c1 != 0.0 and not any(
                higher
            ):  # a non-linear one cannot be inverted: its follower stays untied
                edges[j2] = (j1, (-c0 / c1, 1.0 / c1, 0.0, 0.0, 0.0), eq)
        else:
            edges[j1] = (j2, polycoef, eq)
    for eq in range(model.neq):
        pinned = _pinned_tendon(model, eq)
        if pinned is None:
            continue
        (ja, ca), (jb, cb) = pinned
        name_b = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, jb) or ""
        if name_b in names:  # the robot drives b: a follows it
            (ja, ca), (jb, cb) = (jb, cb), (ja, ca)
        d0 = float(model.eq_data[eq, 0])
        edges.setdefault(jb, (ja, (d0 / cb, -ca / cb, 0.0, 0.0, 0.0), eq))
    couplings: dict[int, JointCoupling] = {}
    for follower in edges:
        # follower offset = coefficients(offset of `current`), walked back until `current` is a robot joint.
        coefficients: tuple[float, ...] = (0.0, 1.0, 0.0, 0.0, 0.0)
        current, seen = follower, {follower}
        while current in edges:
            leader, step, _ = edges[current]
            coefficients = _compose(step, coefficients)
            current = leader
            if (
                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, current) or ""
            ) in names or current in seen:
                break
            seen.add(current)
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, current) or ""
        if name in names:
            couplings[follower] = JointCoupling(
                follower,
                name,
                float(model.qpos0[model.jnt_qposadr[follower]]),
                float(model.qpos0[model.jnt_qposadr[current]]),
                (coefficients[0], coefficients[1], coefficients[2], coefficients[3], coefficients[4]),
            )
    return couplings


def _pinned_tendon(model: mujoco.MjModel, eq: int) -> tuple[tuple[int, float], tuple[int, float]] | None:
    """The two (joint, coefficient) of an active ``<equality><tendon>`` pinning a fixed two-joint tendon, or None."""
    if int(model.eq_type[eq]) != _EQ_TENDON or not model.eq_active0[eq] or model.eq_obj2id[eq] >= 0:
        return None
    tendon = int(model.eq_obj1id[eq])
    first, count = int(model.tendon_adr[tendon]), int(model.tendon_num[tendon])
    wraps = range(first, first + count)
    if count != 2 or any(int(model.wrap_type[w]) != _WRAP_JOINT or model.wrap_prm[w] == 0.0 for w in wraps):
        return None
    (a, b) = ((int(model.wrap_objid[w]), float(model.wrap_prm[w])) for w in wraps)
    return a, b


def _compose(inner: tuple[float, ...], outer: tuple[float, ...]) -> tuple[float, ...]:
    """Coefficients of ``outer(inner(d))`` in ``d``.

    Exact when either is the identity (a single coupling keeps its polynomial) or both are linear (a telescoping
    arm's chain); a chain with a non-linear step is refused.
    """
    identity = (0.0, 1.0, 0.0, 0.0, 0.0)
    if tuple(outer) == identity:
        return tuple(inner)
    if tuple(inner) == identity:
        return tuple(outer)
    if any(inner[2:]) or any(outer[2:]):
        raise KinematicsError(
            "a chain of <equality><joint> couplings with a non-linear step: IK cannot follow it"
        )
    a0, a1 = inner[0], inner[1]
    b0, b1 = outer[0], outer[1]
    return (b0 + b1 * a0, b1 * a1, 0.0, 0.0, 0.0)
