"""The actuators the sim can drive: position servos, and torque actuators closed by the robot file's PD.

Every joint the sim drives ends up as one *position servo* that MuJoCo computes in C at every physics step; no
Python runs per tick. A ``<position>`` actuator (or a ``<general>`` with ``biasprm1 = -gainprm0``) already is one.
A ``<motor>`` or a ``<general>`` without activation dynamics (and a ``<velocity>``, a ``<position>`` too) whose
joint has ``gains: {kp, kd}`` in the robot file is rewritten once, at load, so that its force is the stated PD::

    tau = g * clamp((kp * (target - q) - kd * qdot) / g, F_lo, F_hi)

with ``q``, ``qdot`` and ``target`` at the joint (rad or m), ``kp`` (N m/rad; N/m for a slide) and ``kd``
(N m s/rad; N s/m), ``g`` the actuator's gear, ``tau`` the joint torque (force) and ``[F_lo, F_hi]`` the actuator
force range: its ``forcerange`` intersected, for a torque actuator (no bias: a ``<motor>``), with its
``ctrlrange`` times its gain, since a motor's control is its force. MuJoCo's affine actuator gives exactly this
with ``gainprm0 = kp / g^2``, ``biasprm = (0, -kp / g^2, -kd / g^2)`` and the control in actuator length units
(``ctrl = g * target``, as for a ``<position>``); the control range becomes the joint range times ``g``.

Anything else (muscles, activation dynamics, tendon or site transmissions, a torque or velocity actuator without
gains) is refused by :func:`refusal`, naming the actuator, the joint and what to add.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco

from player.robot import PdGains

__all__ = ["drive_with_gains", "is_position_servo", "joint_stiffness", "refusal"]

_JOINT_TRN = int(mujoco.mjtTrn.mjTRN_JOINT)
_DYN_NONE = int(mujoco.mjtDyn.mjDYN_NONE)
_GAIN_FIXED = int(mujoco.mjtGain.mjGAIN_FIXED)
_BIAS_NONE = int(mujoco.mjtBias.mjBIAS_NONE)
_BIAS_AFFINE = int(mujoco.mjtBias.mjBIAS_AFFINE)


def _structural_refusal(model: mujoco.MjModel, actuator: int, joint: int) -> str | None:
    """Why no gains can make ``actuator`` a PD on ``joint`` (None when they can)."""
    if int(model.actuator_trntype[actuator]) != _JOINT_TRN or int(model.actuator_trnid[actuator, 0]) != joint:
        return "does not drive the joint directly (a tendon, site or other transmission, or another joint)"
    if int(model.actuator_dyntype[actuator]) != _DYN_NONE:
        kind = mujoco.mjtDyn(int(model.actuator_dyntype[actuator])).name.removeprefix("mjDYN_").lower()
        return f"has activation dynamics (dyntype {kind}: a muscle, a filter or an integrator)"
    if int(model.actuator_gaintype[actuator]) != _GAIN_FIXED:
        return "is a muscle or has a non-fixed gain"
    if int(model.actuator_biastype[actuator]) not in (_BIAS_NONE, _BIAS_AFFINE):
        return "has a non-affine bias (a muscle or a user bias)"
    return None


def is_position_servo(model: mujoco.MjModel, actuator: int) -> bool:
    """Whether ``actuator`` is a position servo: affine with ``biasprm1 = -gainprm0 < 0`` and no constant bias."""
    gain = float(model.actuator_gainprm[actuator, 0])
    return (
        int(model.actuator_biastype[actuator]) == _BIAS_AFFINE
        and gain > 0.0
        and float(model.actuator_biasprm[actuator, 1]) == -gain
        and float(model.actuator_biasprm[actuator, 0]) == 0.0
    )


def refusal(model: mujoco.MjModel, actuator: int, joint: int, has_gains: bool) -> str | None:
    """Why the sim cannot drive ``joint`` through ``actuator`` (None when it can), as the end of a sentence.

    Args:
        model: The compiled model (after :func:`drive_with_gains`, a rewritten actuator is a position servo).
        actuator: The actuator id.
        joint: The joint id it should drive.
        has_gains: Whether the robot file gives the joint ``gains``.
    """
    structural = _structural_refusal(model, actuator, joint)
    if structural is not None:
        return structural
    if has_gains or is_position_servo(model, actuator):
        return None
    gain = float(model.actuator_gainprm[actuator, 0])
    bias = model.actuator_biasprm[actuator, :3]
    if int(model.actuator_biastype[actuator]) == _BIAS_NONE or not bias.any():
        return "is a torque actuator (a <motor>, or a <general> without bias) and the joint has no `gains`"
    if float(bias[1]) == 0.0 and float(bias[2]) == -gain:
        return "is a velocity actuator and the joint has no `gains`"
    return "is a <general> actuator that is not a position servo (biasprm1 != -gainprm0) and the joint has no `gains`"


def drive_with_gains(
    model: mujoco.MjModel,
    joint_names: Sequence[str],
    actuator_names: Sequence[str],
    gains: Sequence[PdGains | None],
) -> None:
    """Rewrite, in place, each actuator whose joint has gains into the PD position servo of the module docstring.

    Lenient: a joint or actuator that is missing, or an actuator no gains can fix, is left alone (the one strict
    check, :func:`player.kinematics.robot_model.resolve_joints`, names it). Call it once per freshly loaded model.
    """
    for name, actuator_name, pd in zip(joint_names, actuator_names, gains, strict=True):
        if pd is None:
            continue
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator_name)
        if joint < 0 or actuator < 0 or _structural_refusal(model, actuator, joint) is not None:
            continue
        _rewrite(model, actuator, joint, pd)


def _rewrite(model: mujoco.MjModel, actuator: int, joint: int, pd: PdGains) -> None:
    gear = float(model.actuator_gear[actuator, 0])
    lo, hi = -float("inf"), float("inf")
    if model.actuator_forcelimited[actuator]:
        lo, hi = (float(v) for v in model.actuator_forcerange[actuator])
    torque_input = (
        int(model.actuator_biastype[actuator]) == _BIAS_NONE or not model.actuator_biasprm[actuator, :3].any()
    )
    if torque_input and model.actuator_ctrllimited[actuator]:
        # A motor's control is its force (times its gain): its control range bounds the force.
        gain = float(model.actuator_gainprm[actuator, 0])
        a, b = sorted(gain * float(v) for v in model.actuator_ctrlrange[actuator])
        lo, hi = max(lo, a), min(hi, b)
    limited = lo > -float("inf") or hi < float("inf")
    model.actuator_forcelimited[actuator] = limited
    if limited:
        model.actuator_forcerange[actuator] = (lo, hi)
    model.actuator_gaintype[actuator] = _GAIN_FIXED
    model.actuator_biastype[actuator] = _BIAS_AFFINE
    model.actuator_gainprm[actuator, :] = 0.0
    model.actuator_biasprm[actuator, :] = 0.0
    model.actuator_gainprm[actuator, 0] = pd.kp / gear**2
    model.actuator_biasprm[actuator, 1] = -pd.kp / gear**2
    model.actuator_biasprm[actuator, 2] = -pd.kd / gear**2
    if model.jnt_limited[joint]:
        model.actuator_ctrllimited[actuator] = True
        model.actuator_ctrlrange[actuator] = sorted(gear * float(v) for v in model.jnt_range[joint])
    else:
        model.actuator_ctrllimited[actuator] = False


def joint_stiffness(model: mujoco.MjModel, actuator: int) -> float:
    """The stiffness a position servo ``actuator`` gives its joint: ``-biasprm1 * gear^2`` (N m/rad; N/m)."""
    return -float(model.actuator_biasprm[actuator, 1]) * float(model.actuator_gear[actuator, 0]) ** 2
