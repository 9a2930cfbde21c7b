"""The rules that draft one joint of a robot file from an MJCF model: its limits from the model's physics.

:func:`player.kinematics.robot_draft.draft_robot` applies them to each drivable joint. Every number comes from a rule stated here and
repeated in the file's comments, so that a person can read where it came from and change it:

* **limits**: the joint's range (narrowed by a position actuator's ``ctrlrange``), ``margin`` inside at each
  end (degrees for a hinge; the same number in millimetres for a slide), but never more than 10 % of the range
  at one end, so a short stroke keeps 80 % of its travel.
* **velocity**: half the no-load speed. The no-load speed is the actuator's force range over the joint's
  damping (a Dynamixel's back-EMF: stall torque / no-load speed is what the models in ``tests/robots`` and
  ``sim/`` put in ``damping``), but never more than the chosen servo's datasheet no-load speed (through the
  pinion for a slide); without damping, that datasheet speed. Half leaves half
  of the torque for acceleration and gravity (following at speed v costs a position servo ``damping * v``).
* **acceleration**: a quarter of what is left of the force range after gravity at home, over the effective
  inertia at home (the diagonal of ``mj_fullM``, which already holds the joint's ``armature``), and at most
  ten times the velocity limit (full speed in no less than 0.1 s).
* **servo model**: the smallest :data:`SERVO_TABLE` model whose stall torque covers the force range (2 %
  slack); a slide joint is taken as a rack on a 10 mm pinion (servo torque = force x 0.01 m, ``scale``
  100 rad/m), larger where the stroke would not fit one servo turn.
* **gains** (``<motor>`` and torque ``<general>`` actuators only, for the sim's PD): kp = force range /
  0.2 rad (full force at 0.2 rad of error; 5 mm for a slide), kd = 2 sqrt(kp x effective inertia), critical
  damping of the PD alone (the joint's own damping comes on top).

Where the model gives no force range the joint gets conservative defaults, said so in its notes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from player.robot import PdGains

__all__ = [
    "SERVO_TABLE",
    "Actuation",
    "DraftRules",
    "JointDraft",
    "NotDrivable",
    "ServoRating",
    "draft_joint",
]


class ServoRating(NamedTuple):
    """A servo's datasheet rating, for choosing a model from a force range.

    Attributes:
        model: Model name (one of :data:`player.robot.SERVO_MODELS`).
        stall_torque: Stall torque (N m) at its nominal voltage.
        no_load_speed: No-load speed (rad/s) at that voltage.
    """

    model: str
    stall_torque: float
    no_load_speed: float


_RPM = 2.0 * math.pi / 60.0

#: The servos the Dynamixel backend knows, weakest first (ROBOTIS e-manual datasheets, nominal voltage).
SERVO_TABLE = (
    ServoRating("XL330-M288", 0.52, 103 * _RPM),  # 5 V
    ServoRating("XL430-W250", 1.4, 57 * _RPM),  # 11.1 V
    ServoRating("XH430-W350", 3.4, 46 * _RPM),  # 12 V
    ServoRating("XM430-W350", 4.1, 46 * _RPM),  # 12 V
    ServoRating("XM540-W270", 10.6, 30 * _RPM),  # 12 V
)


@dataclass(frozen=True)
class DraftRules:
    """The numbers behind the rules (see the module docstring); defaults are what ``player robot init`` uses.

    Attributes:
        margin_deg: How far inside the joint range the limits sit (degrees; the same number in mm for a
            slide).
        margin_fraction: The most of a range the margin takes at one end.
        first_id: The first servo ID; the others follow in joint order.
        velocity_fraction: The share of the no-load speed the velocity limit takes.
        acceleration_fraction: The share of (force range - gravity) the acceleration limit spends.
        ramp_s: The shortest time to full speed (the acceleration limit is at most velocity / ramp_s).
        pinion_radius_m: The pinion a slide joint's servo is taken to drive (m).
        gain_error_rad: The error at which a torque actuator's PD gives full force (rad).
        gain_error_m: The same for a slide joint (m).
        torque_slack: How much short of the force range a servo's stall torque may fall and still be chosen.
    """

    margin_deg: float = 5.0
    margin_fraction: float = 0.1
    first_id: int = 1
    velocity_fraction: float = 0.5
    acceleration_fraction: float = 0.25
    ramp_s: float = 0.1
    pinion_radius_m: float = 0.01
    gain_error_rad: float = 0.2
    gain_error_m: float = 0.005
    torque_slack: float = 0.02


#: Conservative limits for a joint whose model gives no force range, (velocity, acceleration) SI per kind.
DEFAULT_LIMITS = {"hinge": (math.radians(90.0), math.radians(360.0)), "slide": (0.05, 0.2)}
#: The servo travel a joint's limits may span in position mode (one turn, 4096 pulses, less a 10 % margin).
SERVO_TRAVEL_RAD = 0.9 * 2.0 * math.pi
#: Half of the servo's one-turn position range either side of its centre (2048 pulses), less one pulse.
SERVO_HALF_TURN_RAD = math.pi * (1.0 - 1.0 / 2048)
#: The widest range drafted, per kind (rad; m): more is a broken model, not a joint (a servo turns a few turns).
MAX_RANGE = {"hinge": 100.0, "slide": 100.0}
#: The narrowest span left inside the margins that is worth a joint (1 deg; 1 mm): the file keeps 0.1 deg.
MIN_SPAN = {"hinge": math.radians(1.0), "slide": 1e-3}
#: The servo assumed when nothing in the model says which (stated in the joint's notes).
DEFAULT_SERVO = "XM430-W350"


@dataclass(frozen=True)
class JointDraft:
    """One driven joint of the draft, SI (rad, or m for a slide joint).

    Attributes:
        name: The MJCF joint.
        kind: ``hinge`` or ``slide``.
        actuator: The MJCF actuator that drives it.
        drive: ``position`` (a position servo) or ``torque`` (a ``<motor>``/torque ``<general>``: needs
            gains).
        lower: Lower limit.
        upper: Upper limit.
        velocity_limit: Velocity limit (rad/s; m/s).
        acceleration_limit: Acceleration limit (rad/s^2; m/s^2).
        home: Home position.
        force_range: The actuator's largest force (N m; N), or None when the model gives none.
        inertia: Effective inertia at home (kg m^2; kg), armature included.
        gravity: Gravity force at home (N m; N).
        servo_id: Bus ID.
        servo_model: Servo model name.
        servo_scale: Servo radians per joint SI unit (1 for a hinge, 1/pinion radius for a slide).
        servo_offset: Joint position at the servo's centre (the middle of a slide's travel, or of a hinge range
            lopsided past half a turn; else 0).
        gains: The sim's PD for a torque actuator, else None.
        notes: Why a number is what it is, where it departs from the rules (defaults, clamps).
    """

    name: str
    kind: str
    actuator: str
    drive: str
    lower: float
    upper: float
    velocity_limit: float
    acceleration_limit: float
    home: float
    force_range: float | None
    inertia: float
    gravity: float
    servo_id: int
    servo_model: str
    servo_scale: float
    servo_offset: float
    gains: PdGains | None
    notes: tuple[str, ...]


class NotDrivable(Exception):
    """A joint the draft must leave out, with the sentence saying why (it goes to the file's comments)."""


class Actuation(NamedTuple):
    """How an actuator drives its joint."""

    actuator: int
    drive: str  # position | torque
    gain: float  # kp for a position servo, force per ctrl for a torque actuator


def draft_joint(
    model: mujoco.MjModel,
    joint: int,
    name: str,
    actuation: Actuation,
    home: float,
    inertia: float,
    gravity: float,
    rules: DraftRules,
    servo_id: int,
) -> JointDraft:
    """Draft one driven joint by the rules of the module docstring, at its home state.

    Args:
        model: The model.
        joint: The joint's index.
        name: Its name.
        actuation: The actuator that drives it.
        home: Its home position (rad; m).
        inertia: Effective inertia at home (kg m^2; kg), armature included.
        gravity: Gravity force at home (N m; N).
        rules: The numbers behind the rules.
        servo_id: Its bus ID.

    Raises:
        NotDrivable: The joint cannot be driven (the message says why, for the file's comments).
    """
    kind = "slide" if int(model.jnt_type[joint]) == int(mujoco.mjtJoint.mjJNT_SLIDE) else "hinge"
    notes: list[str] = []
    if not (math.isfinite(inertia) and inertia > 0.0 and math.isfinite(gravity)):
        raise NotDrivable(
            f"the model gives it no finite mass to move (effective inertia {inertia:g}, gravity {gravity:g}): "
            "check its bodies' mass, inertia and armature"
        )
    lower, upper = _limits(model, joint, actuation, kind, rules, notes)
    if not lower <= home <= upper:
        clamped = min(max(home, lower), upper)
        notes.append(f"home moved inside the limits (the model's home is {_show(home, kind)})")
        home = clamped
    force = _force_range(model, joint, actuation)
    servo_torque_arm = _servo_torque_arm(kind, lower, upper, rules, notes)
    rating = _servo_for(force * servo_torque_arm if force is not None else None, rules)
    if force is None:
        velocity, acceleration = DEFAULT_LIMITS[kind]
        notes.append(
            "the model gives no force range (forcerange, or ctrlrange of a motor): conservative velocity and "
            f"acceleration, and {DEFAULT_SERVO} assumed"
        )
    else:
        damping = float(model.dof_damping[model.jnt_dofadr[joint]])
        velocity = _velocity_limit(kind, force, damping, rating, servo_torque_arm, rules, notes)
        acceleration = _acceleration_limit(kind, force, gravity, inertia, velocity, rules, notes)
        if rating.stall_torque * (1.0 + rules.torque_slack) < force * servo_torque_arm:
            notes.append(f"the force range exceeds every known servo's stall torque: {rating.model} chosen")
    gains = None
    if actuation.drive == "torque":
        full = force if force is not None else rating.stall_torque / servo_torque_arm
        kp = full / (rules.gain_error_m if kind == "slide" else rules.gain_error_rad)
        gains = PdGains(kp=kp, kd=2.0 * math.sqrt(kp * inertia))
    return JointDraft(
        name=name,
        kind=kind,
        actuator=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuation.actuator) or "",
        drive=actuation.drive,
        lower=lower,
        upper=upper,
        velocity_limit=velocity,
        acceleration_limit=acceleration,
        home=home,
        force_range=force,
        inertia=inertia,
        gravity=gravity,
        servo_id=servo_id,
        servo_model=rating.model,
        servo_scale=1.0 / servo_torque_arm,
        servo_offset=_servo_offset(lower, upper, kind, notes),
        gains=gains,
        notes=tuple(notes),
    )


def _servo_torque_arm(kind: str, lower: float, upper: float, rules: DraftRules, notes: list[str]) -> float:
    """The servo's lever on the joint: 1 for a hinge, the pinion radius (m) for a slide."""
    servo_torque_arm = 1.0
    if kind == "slide":
        # A servo in position mode turns less than one turn: a long stroke needs a larger pinion.
        servo_torque_arm = max(rules.pinion_radius_m, (upper - lower) / SERVO_TRAVEL_RAD)
        if servo_torque_arm > rules.pinion_radius_m:
            notes.append(
                f"a {servo_torque_arm * 1000:.3g} mm pinion, not {rules.pinion_radius_m * 1000:g} mm, so that the "
                f"stroke fits in {math.degrees(SERVO_TRAVEL_RAD):.0f} deg of servo travel"
            )
    elif upper - lower > SERVO_TRAVEL_RAD:
        notes.append(
            f"the range is wider than {math.degrees(SERVO_TRAVEL_RAD):.0f} deg of servo travel (position mode is "
            "one turn): check the servo's mode or a gear (servo.scale)"
        )
    return servo_torque_arm


def _velocity_limit(
    kind: str,
    force: float,
    damping: float,
    rating: ServoRating,
    servo_torque_arm: float,
    rules: DraftRules,
    notes: list[str],
) -> float:
    """Half (``velocity_fraction``) of the no-load speed: force / damping, at most the servo's."""
    servo_no_load = rating.no_load_speed * servo_torque_arm  # the servo's speed at the joint (rad/s; m/s)
    if not math.isfinite(damping):
        notes.append(f"the joint's damping is not finite ({damping:g}): velocity from the servo's speed")
        damping = 0.0
    if damping > 0.0:
        no_load = force / damping
        if no_load > servo_no_load:
            notes.append(
                f"velocity capped by the {rating.model}'s no-load speed (the model's force / damping gives "
                f"{_show(no_load, kind)}/s)"
            )
            no_load = servo_no_load
    else:
        no_load = servo_no_load
        notes.append(f"no joint damping in the model: velocity from the {rating.model}'s no-load speed")
    return rules.velocity_fraction * no_load


def _acceleration_limit(
    kind: str,
    force: float,
    gravity: float,
    inertia: float,
    velocity: float,
    rules: DraftRules,
    notes: list[str],
) -> float:
    """A share of the force left after gravity at home, over the inertia; full speed in no less than ``ramp_s``."""
    spare = force - abs(gravity)
    if spare <= 0.0:
        notes.append("gravity at home takes the whole force range: conservative acceleration")
        return DEFAULT_LIMITS[kind][1]
    return min(rules.acceleration_fraction * spare / inertia, velocity / rules.ramp_s)


def _servo_offset(lower: float, upper: float, kind: str, notes: list[str]) -> float:
    """The joint position at the servo's centre (2048 pulses).

    A slide's travel is centred on the servo. A hinge keeps 0 (servo centre = joint zero, as servos are
    assembled) while its limits fit within half a turn either side; a lopsided range that does not (a wrist at
    -10..300 deg) gets the middle of its range, rounded to 0.1 deg, so that the bus accepts it.
    """
    if kind == "slide":
        return 0.5 * (lower + upper)
    if -SERVO_HALF_TURN_RAD <= lower and upper <= SERVO_HALF_TURN_RAD:
        return 0.0
    centre = math.radians(round(math.degrees(0.5 * (lower + upper)), 1))
    notes.append(
        f"servo offset {_show(centre, kind)}: the range is lopsided past half a servo turn from 0, so the servo's "
        "centre is put at its middle (mount the horn there, or measure the real offset)"
    )
    return centre


def _limits(
    model: mujoco.MjModel, joint: int, actuation: Actuation, kind: str, rules: DraftRules, notes: list[str]
) -> tuple[float, float]:
    if model.jnt_limited[joint]:
        lower, upper = (float(v) for v in model.jnt_range[joint])
    else:
        written = tuple(float(v) for v in model.jnt_range[joint])  # as in the file: MuJoCo converts no range
        if written != (0.0, 0.0) and written[0] >= written[1]:
            shape = "reversed" if written[0] > written[1] else "empty"
            raise NotDrivable(
                f'its range "{written[0]:g} {written[1]:g}" is {shape}, so MuJoCo leaves it unlimited: give '
                "lower < upper in the MJCF"
            )
        half = SERVO_TRAVEL_RAD / 2.0 if kind == "hinge" else 0.1
        lower, upper = -half, half
        notes.append(f"the model gives no range: {_show(lower, kind)} to {_show(upper, kind)} assumed")
    actuator = actuation.actuator
    if actuation.drive == "position" and model.actuator_ctrllimited[actuator]:
        ctrl_lower, ctrl_upper = (float(v) for v in model.actuator_ctrlrange[actuator])
        if ctrl_lower > lower + 1e-9 or ctrl_upper < upper - 1e-9:  # inheritrange copies the range
            if max(lower, ctrl_lower) >= min(upper, ctrl_upper):
                raise NotDrivable(
                    f"its actuator's ctrlrange [{_show(ctrl_lower, kind)}, {_show(ctrl_upper, kind)}] leaves none "
                    f"of the joint's range [{_show(lower, kind)}, {_show(upper, kind)}]"
                )
            notes.append("the actuator's ctrlrange narrows the joint range")
            lower, upper = max(lower, ctrl_lower), min(upper, ctrl_upper)
    if not (math.isfinite(lower) and math.isfinite(upper)) or max(abs(lower), abs(upper)) > MAX_RANGE[kind]:
        raise NotDrivable(
            f"its range [{_show(lower, kind)}, {_show(upper, kind)}] is not one a servo can cover (at most "
            f"{_show(MAX_RANGE[kind], kind)} from zero): give it a finite range in the MJCF"
        )
    margin_si = math.radians(rules.margin_deg) if kind == "hinge" else rules.margin_deg * 1e-3
    margin = min(margin_si, rules.margin_fraction * (upper - lower))
    if margin < margin_si:
        notes.append(f"margin cut to {_show(margin, kind)} ({rules.margin_fraction:.0%} of the range)")
    if (upper - lower) - 2 * margin < MIN_SPAN[kind]:
        raise NotDrivable(
            f"its range [{_show(lower, kind)}, {_show(upper, kind)}] is too small to drive: less than "
            f"{_show(MIN_SPAN[kind], kind)} is left inside the margins"
        )
    return lower + margin, upper - margin


def _force_range(model: mujoco.MjModel, joint: int, actuation: Actuation) -> float | None:
    """The largest force (N m; N) the actuator can put on the joint, or None when the model bounds none."""
    actuator = actuation.actuator
    bounds = []
    gear = abs(float(model.actuator_gear[actuator, 0]))  # joint force = gear x actuator force
    if model.actuator_forcelimited[actuator]:
        bounds.append(gear * float(np.max(np.abs(model.actuator_forcerange[actuator]))))
    if actuation.drive == "torque" and model.actuator_ctrllimited[actuator]:
        bounds.append(abs(actuation.gain) * float(np.max(np.abs(model.actuator_ctrlrange[actuator]))))
    if model.jnt_actfrclimited[joint]:
        bounds.append(float(np.max(np.abs(model.jnt_actfrcrange[joint]))))
    positive = [b for b in bounds if b > 0.0]
    return min(positive) if positive else None


def _servo_for(torque: float | None, rules: DraftRules) -> ServoRating:
    if torque is None:
        return next(r for r in SERVO_TABLE if r.model == DEFAULT_SERVO)
    for rating in SERVO_TABLE:
        if rating.stall_torque * (1.0 + rules.torque_slack) >= torque:
            return rating
    return SERVO_TABLE[-1]


def _show(value: float, kind: str) -> str:
    return f"{value * 1000:g} mm" if kind == "slide" else f"{math.degrees(value):.1f} deg"
