"""Reading the animation file (format version 1): validation with field-path errors, and building the curves.

Every rule of the format lives here; every error names the file, the field path (``tracks.elbow.keys[2].t``) and
what was expected. :func:`player.animation.load_animation` is the public entry point.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from player.animation.model import (
    DEFAULT_ORIENTATION,
    FORMAT_VERSION,
    POSE_ORIENTATIONS,
    TRACK_UNITS,
    UNITS,
    Animation,
    JointTrack,
    PoseTrack,
)
from player.animation.pose_constraint import PoseConstraint
from player.animation.quaternion_keys import unit_quaternions
from player.animation.schema import FieldReader, parse_yaml_node, read_text
from player.animation.schema import _kind as _kind  # the same wording as every other file reader
from player.errors import AnimationError, InputError, PlayerWarning, UnknownNameError
from player.interpolation.joint_curve import INTERPOLATIONS, TANGENT_RULES, JointCurve, Key
from player.interpolation.orientation_curve import OrientationCurve

__all__ = ["SHAPE_RULES", "load_animation", "parse_animation"]

_TOP_FIELDS = ("version", "units", "tracks", "poses")
#: The most joint and pose tracks a file may hold: far more than any robot has joints or tools, and a bound on
#: the work a hostile file can ask for before it is refused.
MAX_TRACKS = 1024
MAX_POSE_TRACKS = 64
_TRACK_FIELDS = ("interpolation", "tangents", "tension", "continuity", "bias", "keys", "units")
_POSE_FIELDS = (
    "offset",
    "orientation",
    "weights",
    "align",
    "seed",
    "tangents",
    "tension",
    "continuity",
    "bias",
    "keys",
)
_WEIGHT_FIELDS = ("position", "orientation")
_ALIGN_FIELDS = ("axis",)
_TANGENT_FIELDS = ("tangent", "tangent_in", "tangent_out")
_SHAPE_FIELDS = ("tension", "continuity", "bias")
_KEY_FIELDS = ("t", "value", *_TANGENT_FIELDS, *_SHAPE_FIELDS)
_POSE_KEY_FIELDS = ("t", "position", "quat", *_TANGENT_FIELDS, *_SHAPE_FIELDS)
#: Which tangent rules read which shape parameters (others reject them: a typo-level mistake).
SHAPE_RULES = {
    "tension": ("cardinal", "kochanek-bartels"),
    "continuity": ("kochanek-bartels",),
    "bias": ("kochanek-bartels",),
}
#: Quaternions whose norm differs from 1 by more than this are normalised with a warning.
_QUAT_NORM_TOLERANCE = 1e-6
_QUAT_ZERO = 1e-9


def load_animation(path: str | os.PathLike[str]) -> Animation:
    """Load and validate an animation file (YAML, or JSON, which is YAML).

    Raises:
        AnimationError: Naming the file, the field (track, key index) and what was expected.
    """
    source = str(path)
    # parse_yaml_node refuses repeated keys, as for every file read (YAML would keep the last silently).
    _, data = parse_yaml_node(read_text(path, AnimationError), source, AnimationError)
    return parse_animation(data, source)


def parse_animation(doc: Any, source: str) -> Animation:
    """Validate a parsed version-1 document (see :func:`load_animation`) and build its curves.

    Raises:
        AnimationError: Naming ``source``, the field and what was expected.
    """
    try:
        return _parse_document(doc, source)
    except (
        UnknownNameError
    ) as exc:  # FieldReader.choice raises the generic kind; callers catch AnimationError
        raise AnimationError(exc.problem, source=exc.source, field=exc.field) from None


def _parse_document(doc: Any, source: str) -> Animation:
    r = FieldReader(source, AnimationError)
    if doc is None:
        raise r.fail(None, "the file is empty; expected an animation document starting with 'version: 1'")
    top = r.mapping(doc, None)
    r.unknown_keys(top, _TOP_FIELDS, None)
    version = r.required(top, "version", None)
    if isinstance(version, bool) or not isinstance(version, int) or version != FORMAT_VERSION:
        raise r.fail("version", f"unsupported version {version!r}; expected {FORMAT_VERSION}")
    units = r.choice(top.get("units", "deg"), "units", UNITS, "unit")
    tracks_doc = r.mapping(_or_empty(top, "tracks"), "tracks")
    poses_doc = r.mapping(_or_empty(top, "poses"), "poses")
    for field, found, most in (("tracks", tracks_doc, MAX_TRACKS), ("poses", poses_doc, MAX_POSE_TRACKS)):
        if len(found) > most:
            raise r.fail(field, f"{len(found):,} tracks; expected at most {most:,} (one per joint or site)")
    tracks = [_parse_track(r, name, spec, UNITS[units]) for name, spec in tracks_doc.items()]
    poses = [_parse_pose(r, site, spec, UNITS[units]) for site, spec in poses_doc.items()]
    if not tracks and not poses:
        raise r.fail(None, "expected at least one joint track (tracks:) or pose track (poses:)")
    return Animation.create(tracks, poses, units=units, source=source)


def _or_empty(doc: Mapping[str, Any], key: str) -> Any:
    value = doc.get(key)
    return {} if value is None else value


def _parse_track(r: FieldReader, name: str, spec: Any, scale: float) -> JointTrack:
    field = f"tracks.{name}"
    doc = r.mapping(spec, field)
    r.unknown_keys(doc, _TRACK_FIELDS, field)
    units = r.choice(doc["units"], f"{field}.units", TRACK_UNITS, "unit") if "units" in doc else None
    if units is not None:
        scale = TRACK_UNITS[units]
    interpolation = r.choice(
        doc.get("interpolation", "hermite"), f"{field}.interpolation", INTERPOLATIONS, "interpolation"
    )
    hermite = interpolation == "hermite"
    if not hermite:
        for extra in ("tangents", *_SHAPE_FIELDS):
            if extra in doc:
                raise r.fail(
                    f"{field}.{extra}",
                    f"applies only to interpolation: hermite, found interpolation: {interpolation}",
                )
    rule, shape = _parse_rule(r, doc, field)
    items = _key_list(r, doc, field)
    keys = []
    previous: float | None = None
    for index, item in enumerate(items):
        key_field = f"{field}.keys[{index}]"
        key = _parse_key(r, item, key_field, rule if hermite else None, interpolation)
        _check_time_order(r, key.t, previous, field, index)
        previous = key.t
        keys.append(key)
    if rule == "explicit":
        for index, key in enumerate(keys):
            if key.tangent_in is None and key.tangent_out is None:
                raise r.fail(
                    f"{field}.keys[{index}]",
                    "tangents: explicit needs 'tangent' (or 'tangent_in' and 'tangent_out') on every key",
                )
    curve = _joint_curve(r, field, keys, interpolation=interpolation, tangents=rule, **shape)
    return JointTrack(name=name, curve=curve, scale=scale, units=units)


def _parse_rule(r: FieldReader, doc: Mapping[str, Any], field: str) -> tuple[str, dict[str, float]]:
    rule = r.choice(doc.get("tangents", "monotone"), f"{field}.tangents", TANGENT_RULES, "tangent rule")
    shape = {}
    for name in _SHAPE_FIELDS:
        if name in doc:
            _check_shape_allowed(r, name, rule, f"{field}.{name}")
            shape[name] = _shape_number(r, doc[name], f"{field}.{name}")
    return rule, shape


def _check_shape_allowed(r: FieldReader, name: str, rule: str | None, field: str) -> None:
    if rule not in SHAPE_RULES[name]:
        allowed = " or ".join(SHAPE_RULES[name])
        raise r.fail(field, f"applies only to tangents: {allowed}, found tangents: {rule}")


def _shape_number(r: FieldReader, value: Any, field: str) -> float:
    number = _number(r, value, field)
    if not -1.0 <= number <= 1.0:
        raise r.fail(field, f"expected a number in [-1, 1], found {value!r}")
    return number


def _key_list(r: FieldReader, doc: Mapping[str, Any], field: str) -> list[Any]:
    items = r.sequence(r.required(doc, "keys", field), f"{field}.keys")
    if not items:
        raise r.fail(f"{field}.keys", "expected at least one key, found an empty list")
    return items


def _parse_key(r: FieldReader, item: Any, field: str, rule: str | None, interpolation: str) -> Key:
    if isinstance(item, list):
        if len(item) != 2:
            raise r.fail(field, f"expected [time_s, value] (2 numbers), found a list of {len(item)} items")
        return Key(t=_time(r, item[0], f"{field}.t"), value=_number(r, item[1], f"{field}.value"))
    if not isinstance(item, Mapping):
        raise r.fail(
            field, f"expected [time_s, value] or a mapping {{t: ..., value: ...}}, found {_kind(item)}"
        )
    doc = r.mapping(item, field)
    r.unknown_keys(doc, _KEY_FIELDS, field)
    t = _time(r, r.required(doc, "t", field), f"{field}.t")
    value = _number(r, r.required(doc, "value", field), f"{field}.value")
    tangent_in, tangent_out = _tangents(r, doc, field, interpolation, lambda v, f: _number(r, v, f))
    if interpolation != "hermite":
        for name in _SHAPE_FIELDS:
            if name in doc:  # said as for tangents (it read "found tangents: None")
                raise r.fail(
                    f"{field}.{name}",
                    f"applies only to interpolation: hermite, found interpolation: {interpolation}",
                )
    shape = _key_shape(r, doc, field, rule)
    return Key(t=t, value=value, tangent_in=tangent_in, tangent_out=tangent_out, **shape)


def _tangents(
    r: FieldReader, doc: Mapping[str, Any], field: str, interpolation: str, read: Any
) -> tuple[Any, Any]:
    given = [name for name in _TANGENT_FIELDS if name in doc]
    if not given:
        return None, None
    if interpolation != "hermite":
        raise r.fail(
            f"{field}.{given[0]}",
            f"applies only to interpolation: hermite, found interpolation: {interpolation}",
        )
    if "tangent" in doc:
        if len(given) > 1:
            raise r.fail(
                f"{field}.{given[1]}", "give either 'tangent' or 'tangent_in'/'tangent_out', not both"
            )
        tangent = read(doc["tangent"], f"{field}.tangent")
        return tangent, tangent
    tangent_in = read(doc["tangent_in"], f"{field}.tangent_in") if "tangent_in" in doc else None
    tangent_out = read(doc["tangent_out"], f"{field}.tangent_out") if "tangent_out" in doc else None
    return tangent_in, tangent_out


def _key_shape(r: FieldReader, doc: Mapping[str, Any], field: str, rule: str | None) -> dict[str, float]:
    shape = {}
    for name in _SHAPE_FIELDS:
        if name in doc:
            _check_shape_allowed(r, name, rule, f"{field}.{name}")
            shape[name] = _shape_number(r, doc[name], f"{field}.{name}")
    return shape


def _time(r: FieldReader, value: Any, field: str) -> float:
    _check_numeric_text(r, value, field)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise r.fail(field, f"expected a time in seconds, found {_kind(value)}")
    t = float(value)
    if not math.isfinite(t):
        raise r.fail(field, f"expected a finite time in seconds, found {value!r}")
    if t < 0.0:
        raise r.fail(field, f"expected a time >= 0 s (animations start at t = 0), found {value!r}")
    return t


def _number(r: FieldReader, value: Any, field: str) -> float:
    """A finite number; a quoted number gets a hint."""
    _check_numeric_text(r, value, field)
    return r.number(value, field)


def _check_numeric_text(r: FieldReader, value: Any, field: str) -> None:
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return
        raise r.fail(
            field,
            f"expected a number, found a string ({value!r}); write numbers without quotes",
        )


def _check_time_order(r: FieldReader, t: float, previous: float | None, field: str, index: int) -> None:
    """Key times must increase strictly: two keys at one time would make the curve jump."""
    if previous is not None and not t > previous:
        raise r.fail(
            f"{field}.keys[{index}].t",
            f"expected a time greater than {previous!r} (keys[{index - 1}].t), found {t!r}",
        )


def _joint_curve(r: FieldReader, field: str, keys: Sequence[Key], **options: Any) -> JointCurve:
    """Build a curve, re-raising its errors and warnings with the file name and the track's field path."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            curve = JointCurve(keys, **options)
        except InputError as exc:
            raise r.fail(_join(field, exc.field), exc.problem) from None
    for warning in caught:
        message = str(warning.message)
        if issubclass(warning.category, PlayerWarning):
            message = f"{r.source}: {field}: {message}"
        warnings.warn(message, warning.category, stacklevel=4)
    return curve


def _parse_pose(r: FieldReader, site: str, spec: Any, scale: float) -> PoseTrack:
    field = f"poses.{site}"
    doc = r.mapping(spec, field)
    r.unknown_keys(doc, _POSE_FIELDS, field)
    method = r.choice(
        doc.get("orientation", DEFAULT_ORIENTATION),
        f"{field}.orientation",
        POSE_ORIENTATIONS,
        "orientation method",
    )
    constraint = _parse_constraint(r, doc, field, method)
    seed = _parse_seed(r, doc, field, scale)
    offset = None
    if "offset" in doc:
        x, y, z = _vector(r, doc["offset"], f"{field}.offset", 3, "[x, y, z] (m, in the body's frame)")
        offset = (x, y, z)
    rule, shape = _parse_rule(r, doc, field)
    axis_keys, quats, times = _parse_pose_keys(r, doc, field, method, rule)
    curves = tuple(
        _joint_curve(
            r,
            f"{field}.position.{'xyz'[axis]}",
            axis_keys[axis],
            interpolation="hermite",
            tangents=rule,
            **shape,
        )
        for axis in range(3)
    )
    return PoseTrack(
        site=site,
        position=(curves[0], curves[1], curves[2]),
        orientation=_pose_orientation(r, field, times, quats, method),
        tangents=rule,
        orientation_method=method,
        constraint=constraint,
        seed=seed,
        quats_given=bool(quats),
        offset=offset,
    )


def _parse_pose_keys(
    r: FieldReader, doc: Mapping[str, Any], field: str, method: str, rule: str | None
) -> tuple[list[list[Key]], list[tuple[float, float, float, float]], list[float]]:
    """A pose track's keys: per position axis its joint-curve keys, the quaternions given (if any), the times."""
    axis_keys: list[list[Key]] = [[], [], []]
    quats = []
    times = []
    previous: float | None = None
    for index, item in enumerate(_key_list(r, doc, field)):
        key_field = f"{field}.keys[{index}]"
        doc_key = r.mapping(item, key_field)
        r.unknown_keys(doc_key, _POSE_KEY_FIELDS, key_field)
        t = _time(r, r.required(doc_key, "t", key_field), f"{key_field}.t")
        _check_time_order(r, t, previous, field, index)
        previous = t
        position = _vector(
            r, r.required(doc_key, "position", key_field), f"{key_field}.position", 3, "[x, y, z]"
        )
        if method != "none" or "quat" in doc_key:
            quats.append(_quaternion(r, r.required(doc_key, "quat", key_field), f"{key_field}.quat"))
        if quats and len(quats) != index + 1:
            raise r.fail(
                f"{key_field}.quat", "missing: with orientation: none give 'quat' on every key or on none"
            )
        times.append(t)
        t_in, t_out = _tangents(
            r, doc_key, key_field, "hermite", lambda v, f: _vector(r, v, f, 3, "[vx, vy, vz] (m/s)")
        )
        if rule == "explicit" and t_in is None and t_out is None:
            raise r.fail(
                key_field,
                "tangents: explicit needs 'tangent' (or 'tangent_in' and 'tangent_out') on every key",
            )
        key_shape = _key_shape(r, doc_key, key_field, rule)
        for axis in range(3):
            axis_keys[axis].append(
                Key(
                    t=t,
                    value=position[axis],
                    tangent_in=None if t_in is None else t_in[axis],
                    tangent_out=None if t_out is None else t_out[axis],
                    **key_shape,
                )
            )
    return axis_keys, quats, times


def _pose_orientation(
    r: FieldReader,
    field: str,
    times: list[float],
    quats: list[tuple[float, float, float, float]],
    method: str,
) -> OrientationCurve:
    """The orientation curve through the keys' quaternions (the identity throughout when none are given)."""
    if not quats:
        quats = [(1.0, 0.0, 0.0, 0.0)] * len(times)
    curve_method = DEFAULT_ORIENTATION if method == "none" else method
    try:
        with np.errstate(divide="ignore", invalid="ignore"):  # rotations masks w = 0 (180 degree) divisions
            return OrientationCurve(times, unit_quaternions(quats), curve_method)
    except InputError as exc:
        raise r.fail(_join(field, exc.field), exc.problem) from None


def _parse_constraint(r: FieldReader, doc: Mapping[str, Any], field: str, method: str) -> PoseConstraint:
    """``weights:`` and ``align:``; ``orientation: none`` is position only (and rules out both orientation fields)."""
    position_weight = orientation_weight = 1.0
    if "weights" in doc:
        weights = r.mapping(doc["weights"], f"{field}.weights")
        r.unknown_keys(weights, _WEIGHT_FIELDS, f"{field}.weights")
        if "position" in weights:
            position_weight = r.number(weights["position"], f"{field}.weights.position", positive=True)
        if "orientation" in weights:
            orientation_weight = r.number(
                weights["orientation"], f"{field}.weights.orientation", non_negative=True
            )
            if method == "none":
                raise r.fail(
                    f"{field}.weights.orientation",
                    "orientation: none constrains no orientation; remove the weight or choose an orientation",
                )
    axis = None
    if "align" in doc:
        align = r.mapping(doc["align"], f"{field}.align")
        r.unknown_keys(align, _ALIGN_FIELDS, f"{field}.align")
        x, y, z = _vector(
            r, r.required(align, "axis", f"{field}.align"), f"{field}.align.axis", 3, "[x, y, z]"
        )
        if math.hypot(x, y, z) < 1e-9:
            raise r.fail(f"{field}.align.axis", "expected a non-zero tool axis [x, y, z] in the site's frame")
        if method == "none":
            raise r.fail(
                f"{field}.align", "orientation: none constrains no orientation, so no axis can be aligned"
            )
        axis = (x, y, z)
    if method == "none" or orientation_weight == 0.0:
        return PoseConstraint("position", None, position_weight)
    mode = "pose" if axis is None else "align"
    return PoseConstraint(mode, axis, position_weight, orientation_weight)


def _parse_seed(
    r: FieldReader, doc: Mapping[str, Any], field: str, scale: float
) -> Mapping[str, float] | None:
    """``seed: {joint: value}`` in the file's units, to radians (the joint names are checked against the robot later)."""
    if "seed" not in doc:
        return None
    seed = r.mapping(doc["seed"], f"{field}.seed")
    if not seed:
        raise r.fail(f"{field}.seed", "expected joint positions {joint: value}, found an empty mapping")
    return MappingProxyType(
        {name: _number(r, value, f"{field}.seed.{name}") * scale for name, value in seed.items()}
    )


def _vector(r: FieldReader, value: Any, field: str, size: int, shape: str) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != size:
        found = f"a list of {len(value)} items" if isinstance(value, list) else _kind(value)
        raise r.fail(field, f"expected {size} numbers {shape}, found {found}")
    return tuple(_number(r, v, f"{field}[{i}]") for i, v in enumerate(value))


def _quaternion(r: FieldReader, value: Any, field: str) -> tuple[float, float, float, float]:
    w, x, y, z = _vector(r, value, field, 4, "[w, x, y, z]")
    norm = math.hypot(w, x, y, z)  # no overflow for components near 1e200
    if norm < _QUAT_ZERO:
        raise r.fail(field, f"expected a non-zero quaternion [w, x, y, z], found {value!r}")
    if abs(norm - 1.0) > _QUAT_NORM_TOLERANCE:
        warnings.warn(
            f"{r.source}: {field}: quaternion {value!r} has norm {norm:.6g}; normalised to unit length",
            PlayerWarning,
            stacklevel=6,  # up through _parse_pose_keys and _parse_pose to parse_animation
        )
    return (w, x, y, z)


def _join(field: str | None, key: str | None) -> str | None:
    if not key:
        return field
    if not field:
        return key
    return f"{field}{key}" if key.startswith("[") else f"{field}.{key}"
