"""The robot description as values: joints, limits, servo mapping, bus settings (read by :mod:`.reader`).

One file describes both the simulated arm and the real one. Humans write degrees (``units: deg``, the default)
for hinge joints and metres or millimetres for slide joints; everything here is SI: radians (or metres for a
slide joint), rad/s (m/s), rad/s^2 (m/s^2), seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from player.errors import RobotConfigError

#: Servo models the Dynamixel backend knows (see ``player.backends.dynamixel.control_table``).
SERVO_MODELS = ("XM430-W350", "XL430-W250", "XL330-M288", "XM540-W270", "XH430-W350")
FAULT_POLICIES = ("hold", "torque_off")
#: What a joint that stays too far from its command does during play (the tracking watch).
TRACKING_POLICIES = ("warn", "stop")
#: How a model's free joint (a floating base) is simulated: it floats, or is held at its home pose.
BASE_MODES = ("floating", "fixed")
UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
#: Units of a slide (prismatic) joint: an angle unit never applies to one.
SLIDE_UNITS = {"m": 1.0, "mm": 1e-3}
JOINT_TYPES = ("hinge", "slide")


@dataclass(frozen=True)
class ServoSpec:
    """How one joint maps to one Dynamixel servo.

    Attributes:
        id: Bus ID (0-252).
        model: Model name, one of :data:`SERVO_MODELS`.
        offset_rad: Joint position where the servo stands at its centre (position 2048 pulses), in the joint's SI
            unit (rad, or m for a slide joint), despite the name.
        direction: +1, or -1 when the servo turns the opposite way to the joint.
        scale: Servo radians per joint radian (a belt or gear ratio), or per metre for a slide joint (a lead
            screw, a linear gripper). 1 for a servo on a hinge's axis.
    """

    id: int
    model: str
    offset_rad: float = 0.0
    direction: int = 1
    scale: float = 1.0


@dataclass(frozen=True)
class PdGains:
    """The PD the simulator closes around a ``<motor>`` or ``<general>`` actuator (a torque or force input).

    force = kp * (target - position) - kd * velocity, clamped by the actuator's ``ctrlrange``/``forcerange``.

    Attributes:
        kp: Stiffness (N m/rad for a hinge, N/m for a slide).
        kd: Damping (N m s/rad, N s/m).
    """

    kp: float
    kd: float


@dataclass(frozen=True)
class JointSpec:
    """One joint of the robot.

    Attributes:
        name: Joint name (the MJCF joint's).
        lower: Lower position limit (rad; m for a slide joint).
        upper: Upper position limit (rad; m).
        velocity_limit: Largest speed (rad/s; m/s).
        acceleration_limit: Largest acceleration (rad/s^2; m/s^2).
        home: Home position (rad; m).
        lag_s: The measured lag of the servo behind its setpoint (s), used by the lead ``auto``; None until
            measured (``player calibrate``).
        servo: The servo that drives it; None for a joint that is only simulated.
        kind: ``hinge`` (angles) or ``slide`` (lengths): the MJCF joint's type.
        actuator: The MJCF actuator that drives it (by default the actuator named like the joint).
        unit: The unit people read this joint in (``deg``, ``rad``, ``m`` or ``mm``).
        gains: The PD the sim closes around a ``<motor>``/``<general>`` actuator; None for a position actuator
            (given for one, it replaces the model's gains).
        tracking_tolerance: How far (rad; m) the measured position may stay from the command before the tracking
            watch reports it; None: a default from ``lag_s`` times the joint's speed plus a margin.
    """

    name: str
    lower: float
    upper: float
    velocity_limit: float
    acceleration_limit: float
    home: float
    lag_s: float | None
    servo: ServoSpec | None
    kind: str = "hinge"
    actuator: str = ""
    unit: str = "deg"
    gains: PdGains | None = None
    tracking_tolerance: float | None = None

    def __post_init__(self) -> None:
        if not self.actuator:
            object.__setattr__(self, "actuator", self.name)

    @property
    def scale(self) -> float:
        """SI units per display unit (``math.degrees`` is ``value / scale`` for a hinge in degrees)."""
        return SLIDE_UNITS[self.unit] if self.kind == "slide" else UNITS[self.unit]

    @property
    def readable(self) -> tuple[str, float]:
        """The unit messages use for this joint, and its SI size.

        ``("deg", pi/180)`` for a hinge (even one keyed in radians: errors and excesses read best in degrees),
        ``("mm", 0.001)`` for a slide.
        """
        return ("mm", 1e-3) if self.kind == "slide" else ("deg", math.pi / 180.0)

    def display(self, value: float) -> float:
        """``value`` (SI) in this joint's display unit."""
        return value / self.scale

    def require_servo(self) -> ServoSpec:
        """The servo that drives this joint.

        Raises:
            RobotConfigError: The joint has none (it is only simulated), naming it.
        """
        if self.servo is None:
            raise RobotConfigError(
                f"joint {self.name} has no servo (add `servo: {{id: ..., model: ...}}` to drive it on a bus)",
                field=f"joints.{self.name}.servo",
            )
        return self.servo


@dataclass(frozen=True)
class BusConfig:
    """Dynamixel bus settings.

    Attributes:
        port: Serial device, e.g. ``/dev/ttyUSB0``.
        baud: Baud rate (bit/s).
        watchdog_s: Bus watchdog period (s); servos stop when no packet arrives for this long. 0 disables it.
        on_fault: What a persistent fault does: ``hold`` (torque stays on, servos hold) or ``torque_off``.
        max_consecutive_failures: Failed ticks in a row before a safe stop (and :attr:`give_up_s` must have
            passed too).
        give_up_s: Time without a good reply (s) before a safe stop: a briefly descheduled host misses ticks
            without losing the bus.
        return_delay_us: Return Delay Time to configure (microseconds, multiple of 2).
        fast_sync_read: Use Fast Sync Read when every servo's firmware supports it.
        torque_off_on_close: Switch torque off when the player exits normally (otherwise servos hold).
    """

    port: str = "/dev/ttyUSB0"
    baud: int = 1_000_000
    watchdog_s: float = 0.1
    on_fault: str = "hold"
    max_consecutive_failures: int = 3
    give_up_s: float = 0.5  # see player.backends.dynamixel.backend.DEFAULT_GIVE_UP_S
    return_delay_us: int = 0
    fast_sync_read: bool = True
    torque_off_on_close: bool = False


@dataclass(frozen=True)
class Robot:
    """A robot description.

    Attributes:
        name: Human-readable name.
        source: The file it came from.
        model_path: Absolute path of the MJCF scene (resolved relative to the robot file).
        joints: Joints in bus and column order.
        bus: Dynamixel bus settings.
        base: ``floating`` (a free joint moves with the physics) or ``fixed`` (the sim holds the floating base at
            its home pose); models without a free joint ignore it.
        on_tracking_error: What a joint that stays beyond its ``tracking_tolerance`` does: ``warn`` (report it and
            go on) or ``stop`` (report it, the usual smooth stop, exit 1).
        tracking_time_s: How long (s) a joint must stay beyond its tolerance before it is reported.
    """

    name: str
    source: str
    model_path: Path
    joints: tuple[JointSpec, ...]
    bus: BusConfig
    base: str = "floating"
    on_tracking_error: str = "warn"
    tracking_time_s: float = 0.25

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in order."""
        return tuple(j.name for j in self.joints)

    def joint(self, name: str) -> JointSpec:
        """Return the joint called ``name``."""
        for spec in self.joints:
            if spec.name == name:
                return spec
        raise KeyError(name)

    @property
    def home(self) -> tuple[float, ...]:
        """Home pose (rad; m for slide joints) in joint order."""
        return tuple(j.home for j in self.joints)

    def require_servos(self) -> None:
        """Check that every joint has a servo, as a servo bus needs.

        Raises:
            RobotConfigError: Naming every joint without one.
        """
        missing = [j.name for j in self.joints if j.servo is None]
        if missing:
            raise RobotConfigError(
                f"joints without a servo cannot be driven on a bus: {', '.join(missing)} (add `servo: {{id: ..., "
                "model: ...}` to each, or play them on the simulated arm)",
                source=self.source,
            )

    @property
    def uncalibrated(self) -> tuple[str, ...]:
        """The joints without a measured ``lag_s`` (``player calibrate`` measures it)."""
        return tuple(j.name for j in self.joints if j.lag_s is None)
