"""The animation file (format version 1): load, validate, save; the Animation, JointTrack and PoseTrack values.

A file holds joint tracks (``tracks:``, one curve per joint, in the file's ``units``) and end-effector pose tracks
(``poses:``, positions in metres and ``quat_wxyz`` orientations). Loading validates everything once and builds the
curves; every error names the file, the field path (``tracks.elbow.keys[2].t``) and what was expected. The joint
curves keep the file's units so that sampling reproduces the typed key values exactly; :attr:`JointTrack.scale`
converts to radians. The format is documented in README.md ("The animation file").
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from player.curves import INTERPOLATIONS, TANGENT_RULES, JointCurve, Key
from player.errors import AnimationError, InputError, PlayerWarning, UnknownNameError
from player.orientation_curve import ORIENTATION_METHODS, OrientationCurve
from player.schema import FieldReader, load_yaml
from player.schema import _kind as _kind  # the same wording as every other file reader

__all__ = [
    "FORMAT_VERSION",
    "UNITS",
    "Animation",
    "JointTrack",
    "PoseTrack",
    "animation_document",
    "load_animation",
    "parse_animation",
    "sample_times",
    "save_animation",
]

FORMAT_VERSION = 1
#: Joint value units a file may use, and the factor that turns them into radians.
UNITS = {"deg": math.pi / 180.0, "rad": 1.0}

_TOP_FIELDS = ("version", "units", "tracks", "poses")
_TRACK_FIELDS = ("interpolation", "tangents", "tension", "continuity", "bias", "keys")
_POSE_FIELDS = ("orientation", "tangents", "tension", "continuity", "bias", "keys")
_TANGENT_FIELDS = ("tangent", "tangent_in", "tangent_out")
_SHAPE_FIELDS = ("tension", "continuity", "bias")
_KEY_FIELDS = ("t", "value", *_TANGENT_FIELDS, *_SHAPE_FIELDS)
_POSE_KEY_FIELDS = ("t", "position", "quat", *_TANGENT_FIELDS, *_SHAPE_FIELDS)
#: Which tangent rules read which shape parameters (others reject them: a typo-level mistake).
_SHAPE_RULES = {
    "tension": ("cardinal", "kochanek-bartels"),
    "continuity": ("kochanek-bartels",),
    "bias": ("kochanek-bartels",),
}
#: Quaternions whose norm differs from 1 by more than this are normalised with a warning.
_QUAT_NORM_TOLERANCE = 1e-6
_QUAT_ZERO = 1e-9


@dataclass(frozen=True)
class JointTrack:
    """One joint's curve.

    Attributes:
        name: The joint name (a joint of the robot the animation is played on).
        curve: The curve in the file's units (degrees or radians; tangents in those units per second).
        scale: Multiply curve values by this to get radians.
    """

    name: str
    curve: JointCurve
    scale: float

    def position_rad(self, t: float) -> float:
        """Position at animation time ``t`` (s), in radians (held before the first and after the last key)."""
        return self.curve.position(t) * self.scale

    def velocity_rad(self, t: float) -> float:
        """Velocity at ``t`` (rad/s)."""
        return self.curve.velocity(t) * self.scale

    @property
    def start(self) -> float:
        """First key time (s)."""
        return self.curve.start

    @property
    def end(self) -> float:
        """Last key time (s)."""
        return self.curve.end


@dataclass(frozen=True)
class PoseTrack:
    """An end-effector pose track on one site of the robot model.

    Attributes:
        site: The MJCF site name (for example ``tool``).
        position: x, y and z curves (metres), Hermite with the track's tangent rule.
        orientation: The orientation curve (``quat_wxyz``).
        tangents: The tangent rule of the position curves.
        orientation_method: ``slerp``, ``squad`` or ``nlerp``.
    """

    site: str
    position: tuple[JointCurve, JointCurve, JointCurve]
    orientation: OrientationCurve
    tangents: str
    orientation_method: str

    def sample(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Return ``(position_m, quat_wxyz)`` at animation time ``t`` (s)."""
        x, y, z = self.position
        return (x.position(t), y.position(t), z.position(t)), self.orientation.quat(t)

    @property
    def times(self) -> np.ndarray:
        """Key times (s), read-only."""
        return self.position[0].times

    @property
    def start(self) -> float:
        """First key time (s)."""
        return self.position[0].start

    @property
    def end(self) -> float:
        """Last key time (s)."""
        return self.position[0].end


@dataclass(frozen=True)
class Animation:
    """A validated animation.

    Attributes:
        source: The file it came from (used in messages), or a description such as ``<teach take>``.
        units: Units of the joint tracks: ``deg`` or ``rad``.
        tracks: Joint tracks by joint name, in file order (read-only mapping).
        poses: Pose tracks by site name, in file order (read-only mapping).
        duration: The last key time over all tracks and poses (s).
    """

    source: str
    units: str
    tracks: Mapping[str, JointTrack]
    poses: Mapping[str, PoseTrack]
    duration: float

    @property
    def scale(self) -> float:
        """Factor from the joint tracks' units to radians."""
        return UNITS[self.units]

    @classmethod
    def create(
        cls,
        tracks: Iterable[JointTrack] = (),
        poses: Iterable[PoseTrack] = (),
        *,
        units: str = "deg",
        source: str = "<memory>",
    ) -> Animation:
        """Build an animation from tracks made in code (duration computed, mappings made read-only).

        Raises:
            AnimationError: When there is no track, a name repeats, or ``units`` is unknown.
        """
        if units not in UNITS:
            raise AnimationError(f"unknown units {units!r}; expected one of: deg, rad", source=source)
        joint_map: dict[str, JointTrack] = {}
        for track in tracks:
            if track.name in joint_map:
                raise AnimationError("duplicate track", source=source, field=f"tracks.{track.name}")
            joint_map[track.name] = track
        pose_map: dict[str, PoseTrack] = {}
        for pose in poses:
            if pose.site in pose_map:
                raise AnimationError("duplicate pose track", source=source, field=f"poses.{pose.site}")
            pose_map[pose.site] = pose
        if not joint_map and not pose_map:
            raise AnimationError(
                "expected at least one joint track (tracks:) or pose track (poses:)", source=source
            )
        ends = [t.end for t in joint_map.values()] + [p.end for p in pose_map.values()]
        return cls(source, units, MappingProxyType(joint_map), MappingProxyType(pose_map), float(max(ends)))


def sample_times(duration: float, rate: float) -> np.ndarray:
    """The sample times ``k / rate`` for ``k = 0 .. round(duration * rate)`` (s), as used by ``player sample``."""
    count = round(duration * rate) + 1
    return np.arange(count, dtype=float) / rate


# --------------------------------------------------------------------------------------------- loading


def load_animation(path: str | os.PathLike[str]) -> Animation:
    """Load and validate an animation file (YAML, or JSON, which is YAML).

    Raises:
        AnimationError: Naming the file, the field (track, key index) and what was expected.
    """
    source = str(path)
    data = load_yaml(path, AnimationError)
    _check_duplicate_names(Path(path).read_text(encoding="utf-8"), source)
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
    tracks = [_parse_track(r, name, spec, UNITS[units]) for name, spec in tracks_doc.items()]
    poses = [_parse_pose(r, site, spec) for site, spec in poses_doc.items()]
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
    return JointTrack(name=name, curve=curve, scale=scale)


def _parse_rule(r: FieldReader, doc: Mapping[str, Any], field: str) -> tuple[str, dict[str, float]]:
    rule = r.choice(doc.get("tangents", "monotone"), f"{field}.tangents", TANGENT_RULES, "tangent rule")
    shape = {}
    for name in _SHAPE_FIELDS:
        if name in doc:
            _check_shape_allowed(r, name, rule, f"{field}.{name}")
            shape[name] = _shape_number(r, doc[name], f"{field}.{name}")
    return rule, shape


def _check_shape_allowed(r: FieldReader, name: str, rule: str | None, field: str) -> None:
    if rule not in _SHAPE_RULES[name]:
        allowed = " or ".join(_SHAPE_RULES[name])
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
    """A finite number; a string that looks like one gets a hint (YAML 1.1 reads ``1e-3`` and ``1.0e3`` as text)."""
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
            f"expected a number, found a string ({value!r}); YAML needs a decimal point and a signed exponent "
            "to read a number in exponent form: write 1.0e-3 or 2.5e+2",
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


def _parse_pose(r: FieldReader, site: str, spec: Any) -> PoseTrack:
    field = f"poses.{site}"
    doc = r.mapping(spec, field)
    r.unknown_keys(doc, _POSE_FIELDS, field)
    method = r.choice(
        doc.get("orientation", "slerp"), f"{field}.orientation", ORIENTATION_METHODS, "orientation method"
    )
    rule, shape = _parse_rule(r, doc, field)
    items = _key_list(r, doc, field)
    axis_keys: list[list[Key]] = [[], [], []]
    quats = []
    times = []
    previous: float | None = None
    for index, item in enumerate(items):
        key_field = f"{field}.keys[{index}]"
        doc_key = r.mapping(item, key_field)
        r.unknown_keys(doc_key, _POSE_KEY_FIELDS, key_field)
        t = _time(r, r.required(doc_key, "t", key_field), f"{key_field}.t")
        _check_time_order(r, t, previous, field, index)
        previous = t
        position = _vector(
            r, r.required(doc_key, "position", key_field), f"{key_field}.position", 3, "[x, y, z]"
        )
        quats.append(_quaternion(r, r.required(doc_key, "quat", key_field), f"{key_field}.quat"))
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
    try:
        with np.errstate(divide="ignore", invalid="ignore"):  # rotations masks w = 0 (180 degree) divisions
            orientation = OrientationCurve(times, quats, method)
    except InputError as exc:
        raise r.fail(_join(field, exc.field), exc.problem) from None
    return PoseTrack(
        site=site,
        position=(curves[0], curves[1], curves[2]),
        orientation=orientation,
        tangents=rule,
        orientation_method=method,
    )


def _vector(r: FieldReader, value: Any, field: str, size: int, shape: str) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != size:
        found = f"a list of {len(value)} items" if isinstance(value, list) else _kind(value)
        raise r.fail(field, f"expected {size} numbers {shape}, found {found}")
    return tuple(_number(r, v, f"{field}[{i}]") for i, v in enumerate(value))


def _quaternion(r: FieldReader, value: Any, field: str) -> tuple[float, float, float, float]:
    w, x, y, z = _vector(r, value, field, 4, "[w, x, y, z]")
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if norm < _QUAT_ZERO:
        raise r.fail(field, f"expected a non-zero quaternion [w, x, y, z], found {value!r}")
    if abs(norm - 1.0) > _QUAT_NORM_TOLERANCE:
        warnings.warn(
            f"{r.source}: {field}: quaternion {value!r} has norm {norm:.6g}; normalised to unit length",
            PlayerWarning,
            stacklevel=5,
        )
    return (w / norm, x / norm, y / norm, z / norm)


def _check_duplicate_names(text: str, source: str) -> None:
    """Reject a mapping that repeats a name (YAML keeps the last silently: a whole track would vanish)."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:  # pragma: no cover - the text was parsed successfully just before
        return
    stack: list[tuple[yaml.Node, str | None]] = [(root, None)] if root is not None else []
    while stack:
        node, path = stack.pop()
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            for key_node, value_node in node.value:
                name = str(key_node.value)
                child = _join(path, name)
                line = key_node.start_mark.line + 1
                if name in seen and name != "<<":
                    raise AnimationError(
                        f"duplicate name {name!r} (line {line}; first given at line {seen[name]})",
                        source=source,
                        field=child,
                    )
                seen[name] = line
                stack.append((value_node, child))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, f"{path}[{i}]") for i, item in enumerate(node.value))


def _join(field: str | None, key: str | None) -> str | None:
    if not key:
        return field
    if not field:
        return key
    return f"{field}{key}" if key.startswith("[") else f"{field}.{key}"


# ---------------------------------------------------------------------------------------------- saving


def animation_document(animation: Animation) -> dict[str, Any]:
    """Return the version-1 document of ``animation`` (plain dicts, lists and floats; loads back identically)."""
    doc: dict[str, Any] = {"version": FORMAT_VERSION, "units": animation.units}
    if animation.tracks:
        doc["tracks"] = {name: _track_document(track.curve) for name, track in animation.tracks.items()}
    if animation.poses:
        doc["poses"] = {site: _pose_document(pose) for site, pose in animation.poses.items()}
    return doc


def _track_document(curve: JointCurve) -> dict[str, Any]:
    doc: dict[str, Any] = {"interpolation": curve.interpolation}
    if curve.interpolation == "hermite":
        doc.update(_rule_document(curve))
    keys: list[Any] = []
    for key in curve.keys:
        extras = _key_extras(key, lambda v: float(v))
        if extras:
            keys.append({"t": float(key.t), "value": float(key.value), **extras})
        else:
            keys.append([float(key.t), float(key.value)])
    doc["keys"] = keys
    return doc


def _rule_document(curve: JointCurve) -> dict[str, Any]:
    doc: dict[str, Any] = {"tangents": curve.tangents}
    for name in _SHAPE_FIELDS:
        value = float(getattr(curve, name))
        if value != 0.0 and curve.tangents in _SHAPE_RULES[name]:
            doc[name] = value
    return doc


def _key_extras(key: Key, convert: Any) -> dict[str, Any]:
    extras: dict[str, Any] = {}
    if key.tangent_in is not None and key.tangent_in == key.tangent_out:
        extras["tangent"] = convert(key.tangent_in)
    else:
        if key.tangent_in is not None:
            extras["tangent_in"] = convert(key.tangent_in)
        if key.tangent_out is not None:
            extras["tangent_out"] = convert(key.tangent_out)
    for name in _SHAPE_FIELDS:
        value = getattr(key, name)
        if value is not None:
            extras[name] = float(value)
    return extras


def _pose_document(pose: PoseTrack) -> dict[str, Any]:
    x, y, z = pose.position
    doc: dict[str, Any] = {"orientation": pose.orientation_method, **_rule_document(x)}
    keys = []
    for index, t in enumerate(x.times.tolist()):
        axis_keys = (x.keys[index], y.keys[index], z.keys[index])
        key_doc: dict[str, Any] = {
            "t": float(t),
            "position": [float(k.value) for k in axis_keys],
            "quat": [float(c) for c in pose.orientation.quats_wxyz[index]],
        }
        for name in _TANGENT_FIELDS[1:]:
            components = [getattr(k, name) for k in axis_keys]
            if components[0] is not None:
                key_doc[name] = [float(c) for c in components]
        if "tangent_in" in key_doc and key_doc["tangent_in"] == key_doc.get("tangent_out"):
            key_doc["tangent"] = key_doc.pop("tangent_in")
            del key_doc["tangent_out"]
        for name in _SHAPE_FIELDS:
            value = getattr(axis_keys[0], name)
            if value is not None:
                key_doc[name] = float(value)
        keys.append(key_doc)
    doc["keys"] = keys
    return doc


def save_animation(animation: Animation, path: str | os.PathLike[str]) -> None:
    """Write ``animation`` as a version-1 YAML file, atomically (a crash leaves the old file or the new one).

    The text goes to a temporary file in the same folder, which is flushed, fsynced and renamed over ``path``.

    Raises:
        AnimationError: When the file cannot be written.
    """
    path = Path(path)
    text = "# servo-player animation (format version 1)\n" + yaml.safe_dump(
        animation_document(animation), sort_keys=False, default_flow_style=None, width=110
    )
    folder = path.resolve().parent
    temp_name: str | None = None
    try:
        with tempfile.NamedTemporaryFile(
            "w", encoding="utf-8", dir=folder, prefix=f".{path.name}.", suffix=".tmp", delete=False
        ) as handle:
            temp_name = handle.name
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp_name, path)
        temp_name = None
        _fsync_directory(folder)
    except OSError as exc:
        raise AnimationError(f"cannot write: {exc}", source=str(path)) from None
    finally:
        if temp_name is not None:
            Path(temp_name).unlink(missing_ok=True)


def _fsync_directory(folder: Path) -> None:
    """Make the rename itself durable (POSIX; a no-op where directories cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
