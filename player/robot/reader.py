"""Reading a robot file (YAML, version 1) into a :class:`~player.robot.model.Robot`, and where shipped files are.

Validation is strict: anything wrong is one line naming the file and the field.
"""

from __future__ import annotations

import importlib.resources
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from player.animation.schema import FieldReader, load_yaml
from player.errors import RobotConfigError
from player.robot.model import (
    BASE_MODES,
    FAULT_POLICIES,
    JOINT_TYPES,
    SERVO_MODELS,
    SLIDE_UNITS,
    TRACKING_POLICIES,
    UNITS,
    BusConfig,
    JointSpec,
    PdGains,
    Robot,
    ServoSpec,
)


def default_robot_path() -> Path:
    """The shipped simulated arm's description, used when no robot file is given."""
    return configs_dir() / "robots" / "sim_arm.yaml"


def configs_dir() -> Path:
    """The shipped robot and animation files (``configs/`` of the repository, the package ``player.configs``)."""
    return package_path("player.configs")


def package_path(package: str, relative: str = "") -> Path:
    """A file shipped inside an installed Python package (what a ``package://PACKAGE/PATH`` model names).

    Raises:
        ModuleNotFoundError: No such package is installed.
    """
    return Path(str(importlib.resources.files(package))) / relative


#: A model path in a robot file may name a file shipped in an installed package, as ROS's URDF does.
PACKAGE_SCHEME = "package://"


def resolve_model_path(value: str, base_dir: Path) -> Path:
    """The MJCF file a robot file's ``model`` names: ``package://PACKAGE/PATH``, or a path relative to the file.

    Raises:
        ValueError: When a ``package://`` path leaves its package (``package://sim/../../etc/passwd``): it names
            a file shipped in the package, or nothing.
    """
    if value.startswith(PACKAGE_SCHEME):
        package, _, relative = value[len(PACKAGE_SCHEME) :].partition("/")
        try:
            root = package_path(package).resolve()
            resolved = (root / relative).resolve()
        except (ModuleNotFoundError, TypeError, ValueError):
            return Path(value)  # reported as not found, naming what was asked for
        if not resolved.is_relative_to(root):
            raise ValueError(f"{value!r} leaves the package {package!r} ({root}); expected a file inside it")
        return resolved
    return (base_dir / value).resolve()


def load_robot(path: str | os.PathLike[str] | None = None) -> Robot:
    """Load and validate a robot description (the shipped sim arm when ``path`` is None).

    Raises:
        RobotConfigError: Naming the file and the field when anything is wrong.
    """
    path = Path(path) if path is not None else default_robot_path()
    data = load_yaml(path, RobotConfigError)
    return parse_robot(data, str(path), base_dir=path.resolve().parent)


_TOP_KEYS = (
    "version",
    "name",
    "model",
    "units",
    "base",
    "on_tracking_error",
    "tracking_time_ms",
    "bus",
    "joints",
)
_JOINT_KEYS = ("type", "units", "actuator", "limits", "home", "lag_s", "gains", "tracking_tolerance", "servo")
_GAIN_KEYS = ("kp", "kd")
_LIMIT_KEYS = ("lower", "upper", "velocity", "acceleration")
_SERVO_KEYS = ("id", "model", "offset", "direction", "scale")
_BUS_KEYS = (
    "port",
    "baud",
    "watchdog_ms",
    "on_fault",
    "max_consecutive_failures",
    "give_up_ms",
    "return_delay_us",
    "fast_sync_read",
    "torque_off_on_close",
)


def parse_robot(data: Any, source: str, base_dir: Path) -> Robot:
    """Validate a parsed robot document (see :func:`load_robot`)."""
    r = FieldReader(source, RobotConfigError)
    doc = r.mapping(data, None)
    r.unknown_keys(doc, _TOP_KEYS, None)
    version = r.integer(r.required(doc, "version", None), "version")
    if version != 1:
        raise r.fail("version", f"unsupported version {version}; expected 1")
    name = r.string(doc.get("name", Path(source).stem), "name")
    units = r.choice(doc.get("units", "deg"), "units", UNITS, "unit")
    model_rel = r.string(r.required(doc, "model", None), "model")
    try:
        model_path = resolve_model_path(model_rel, base_dir)
    except ValueError as exc:
        raise r.fail("model", str(exc)) from None
    if not model_path.is_file():
        raise r.fail("model", f"MJCF file not found: {model_path}")
    base = r.choice(doc.get("base", "floating"), "base", BASE_MODES, "base")
    on_tracking_error = r.choice(
        doc.get("on_tracking_error", "warn"), "on_tracking_error", TRACKING_POLICIES, "tracking policy"
    )
    tracking_time_s = (
        r.number(doc.get("tracking_time_ms", 250), "tracking_time_ms", non_negative=True) / 1000.0
    )
    bus = _parse_bus(r, doc.get("bus", {}))
    joints_doc = r.mapping(r.required(doc, "joints", None), "joints")
    if not joints_doc:
        raise r.fail("joints", "expected at least one joint")
    joints = tuple(_parse_joint(r, name, spec, units) for name, spec in joints_doc.items())
    ids = [j.servo.id for j in joints if j.servo is not None]
    for joint in joints:
        if joint.servo is not None and ids.count(joint.servo.id) > 1:
            raise r.fail(
                f"joints.{joint.name}.servo.id", f"servo ID {joint.servo.id} is used by more than one joint"
            )
    return Robot(
        name=name,
        source=source,
        model_path=model_path,
        joints=joints,
        bus=bus,
        base=base,
        on_tracking_error=on_tracking_error,
        tracking_time_s=tracking_time_s,
    )


def _parse_joint(r: FieldReader, name: str, spec: Any, file_units: str) -> JointSpec:
    field = f"joints.{name}"
    doc = r.mapping(spec, field)
    r.unknown_keys(doc, _JOINT_KEYS, field)
    kind = r.choice(doc.get("type", "hinge"), f"{field}.type", JOINT_TYPES, "joint type")
    # An angle unit never applies to a slide joint: the file's units are for hinges; a slide says m or mm.
    valid_units = SLIDE_UNITS if kind == "slide" else UNITS
    unit = r.choice(
        doc.get("units", "m" if kind == "slide" else file_units), f"{field}.units", valid_units, "unit"
    )
    scale = valid_units[unit]
    actuator = r.string(doc.get("actuator", name), f"{field}.actuator")
    limits = r.mapping(r.required(doc, "limits", field), f"{field}.limits")
    r.unknown_keys(limits, _LIMIT_KEYS, f"{field}.limits")
    lower = r.number(r.required(limits, "lower", f"{field}.limits"), f"{field}.limits.lower") * scale
    upper = r.number(r.required(limits, "upper", f"{field}.limits"), f"{field}.limits.upper") * scale
    if not lower < upper:
        raise r.fail(f"{field}.limits", f"expected lower < upper, found {lower / scale} >= {upper / scale}")
    velocity = r.number(
        r.required(limits, "velocity", f"{field}.limits"), f"{field}.limits.velocity", positive=True
    )
    accel = r.number(
        r.required(limits, "acceleration", f"{field}.limits"), f"{field}.limits.acceleration", positive=True
    )
    home = r.number(doc.get("home", 0.0), f"{field}.home") * scale
    if not lower <= home <= upper:
        raise r.fail(
            f"{field}.home", f"home {home / scale} is outside the limits [{lower / scale}, {upper / scale}]"
        )
    lag = (
        r.number(doc["lag_s"], f"{field}.lag_s", non_negative=True) if doc.get("lag_s") is not None else None
    )
    gains = _parse_gains(r, doc["gains"], f"{field}.gains") if doc.get("gains") is not None else None
    tolerance = (
        r.number(doc["tracking_tolerance"], f"{field}.tracking_tolerance", positive=True) * scale
        if doc.get("tracking_tolerance") is not None
        else None
    )
    servo = None
    if doc.get("servo") is not None:
        # A hinge's scale is a ratio (servo turns per joint turn); a slide's is servo radians per its length unit.
        per_unit = scale if kind == "slide" else 1.0
        servo = _parse_servo(r, doc["servo"], f"{field}.servo", scale, per_unit)
    return JointSpec(
        name=name,
        lower=lower,
        upper=upper,
        velocity_limit=velocity * scale,
        acceleration_limit=accel * scale,
        home=home,
        lag_s=lag,
        servo=servo,
        kind=kind,
        actuator=actuator,
        unit=unit,
        gains=gains,
        tracking_tolerance=tolerance,
    )


def _parse_gains(r: FieldReader, value: Any, field: str) -> PdGains:
    # SI whatever the file's units: kp in N m/rad (N/m), kd in N m s/rad (N s/m), as MuJoCo's own gains.
    doc = r.mapping(value, field)
    r.unknown_keys(doc, _GAIN_KEYS, field)
    return PdGains(
        kp=r.number(r.required(doc, "kp", field), f"{field}.kp", positive=True),
        kd=r.number(doc.get("kd", 0.0), f"{field}.kd", non_negative=True),
    )


def _parse_servo(r: FieldReader, value: Any, field: str, scale: float, per_unit: float) -> ServoSpec:
    doc = r.mapping(value, field)
    r.unknown_keys(doc, _SERVO_KEYS, field)
    # No silent default model: the wrong model means the wrong registers, units and limits on a real bus.
    model = r.choice(r.required(doc, "model", field), f"{field}.model", SERVO_MODELS, "servo model")
    return ServoSpec(
        id=r.integer(r.required(doc, "id", field), f"{field}.id", lower=0, upper=252),
        model=model,
        offset_rad=r.number(doc.get("offset", 0.0), f"{field}.offset") * scale,
        direction=_direction(r, doc.get("direction", 1), f"{field}.direction"),
        # Stored per SI unit of the joint: a ratio for a hinge, servo radians per metre for a slide.
        scale=r.number(doc.get("scale", 1.0), f"{field}.scale", positive=True) / per_unit,
    )


def _direction(r: FieldReader, value: Any, field: str) -> int:
    direction = r.integer(value, field)
    if direction not in (1, -1):
        raise r.fail(field, f"expected 1 or -1, found {direction}")
    return direction


def _parse_bus(r: FieldReader, value: Any) -> BusConfig:
    doc: Mapping[str, Any] = r.mapping(value, "bus")
    r.unknown_keys(doc, _BUS_KEYS, "bus")
    default = BusConfig()
    rdt = r.integer(
        doc.get("return_delay_us", default.return_delay_us), "bus.return_delay_us", lower=0, upper=508
    )
    return BusConfig(
        port=r.string(doc.get("port", default.port), "bus.port"),
        baud=_baud(r, doc.get("baud", default.baud)),
        watchdog_s=r.number(
            doc.get("watchdog_ms", default.watchdog_s * 1000), "bus.watchdog_ms", non_negative=True
        )
        / 1000.0,
        on_fault=r.choice(
            doc.get("on_fault", default.on_fault), "bus.on_fault", FAULT_POLICIES, "fault policy"
        ),
        max_consecutive_failures=r.integer(
            doc.get("max_consecutive_failures", default.max_consecutive_failures),
            "bus.max_consecutive_failures",
            lower=1,
            upper=1000,
        ),
        give_up_s=r.number(
            doc.get("give_up_ms", default.give_up_s * 1000), "bus.give_up_ms", non_negative=True
        )
        / 1000.0,
        return_delay_us=rdt,
        fast_sync_read=_boolean(r, doc.get("fast_sync_read", default.fast_sync_read), "bus.fast_sync_read"),
        torque_off_on_close=_boolean(
            r, doc.get("torque_off_on_close", default.torque_off_on_close), "bus.torque_off_on_close"
        ),
    )


#: The baud rates a Dynamixel X-series servo can be set to (its Baud Rate register, address 8; e-manual).
DYNAMIXEL_BAUDS = (9600, 57600, 115200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000)


def _baud(r: FieldReader, value: Any) -> int:
    baud = r.integer(value, "bus.baud")
    if baud not in DYNAMIXEL_BAUDS:
        raise r.fail(
            "bus.baud",
            f"{baud} is not a Dynamixel baud rate; expected one of {', '.join(map(str, DYNAMIXEL_BAUDS))} (bit/s)",
        )
    return baud


def _boolean(r: FieldReader, value: Any, field: str) -> bool:
    if not isinstance(value, bool):
        raise r.fail(field, f"expected true or false, found {value!r}")
    return value
