"""Writing the animation file (format version 1): an animation's document, saved atomically.

Loading the saved file back samples identically (same keys, modes and parameters).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from player.errors import AnimationError
from player.files import write_text_atomic

if TYPE_CHECKING:
    from player.animation.model import Animation, JointTrack, PoseTrack
    from player.interpolation.joint_curve import JointCurve, Key

__all__ = ["animation_document", "animation_text", "save_animation"]

FORMAT_VERSION = 1
_TANGENT_FIELDS = ("tangent", "tangent_in", "tangent_out")
_SHAPE_FIELDS = ("tension", "continuity", "bias")
#: Which tangent rules read which shape parameters (the same table as the reader's).
_SHAPE_RULES = {
    "tension": ("cardinal", "kochanek-bartels"),
    "continuity": ("kochanek-bartels",),
    "bias": ("kochanek-bartels",),
}


def animation_document(animation: Animation) -> dict[str, Any]:
    """Return the version-1 document of ``animation`` (plain dicts, lists and floats; loads back identically)."""
    doc: dict[str, Any] = {"version": FORMAT_VERSION, "units": animation.units}
    if animation.tracks:
        doc["tracks"] = {name: _track_document(track) for name, track in animation.tracks.items()}
    if animation.poses:
        doc["poses"] = {site: _pose_document(pose, animation.scale) for site, pose in animation.poses.items()}
    return doc


def _track_document(track: JointTrack) -> dict[str, Any]:
    curve = track.curve
    doc: dict[str, Any] = {} if track.units is None else {"units": track.units}
    doc["interpolation"] = curve.interpolation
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


def _pose_document(pose: PoseTrack, scale: float) -> dict[str, Any]:
    x, y, z = pose.position
    # ``orientation`` is always written: a file that says it samples the same under any later default.
    doc: dict[str, Any] = {"orientation": pose.orientation_method}
    constraint = pose.constraint
    weights = {}
    if constraint.position_weight != 1.0:
        weights["position"] = float(constraint.position_weight)
    if constraint.orientation_weight != 1.0 and constraint.constrains_orientation:
        weights["orientation"] = float(constraint.orientation_weight)
    if constraint.mode == "position" and pose.orientation_method != "none":
        weights["orientation"] = 0.0
    if weights:
        doc["weights"] = weights
    if constraint.axis is not None:
        doc["align"] = {"axis": [float(c) for c in constraint.axis]}
    if pose.seed is not None:
        doc["seed"] = {name: float(value) / scale for name, value in pose.seed.items()}
    if pose.offset is not None:
        doc["offset"] = [float(c) for c in pose.offset]
    doc.update(_rule_document(x))
    keys = []
    for index, t in enumerate(x.times.tolist()):
        axis_keys = (x.keys[index], y.keys[index], z.keys[index])
        key_doc: dict[str, Any] = {"t": float(t), "position": [float(k.value) for k in axis_keys]}
        if pose.quats_given:
            key_doc["quat"] = [float(c) for c in pose.orientation.quats_wxyz[index]]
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


def animation_text(animation: Animation, comment: Sequence[str] = ()) -> str:
    """The version-1 YAML text of ``animation``: ``comment`` lines first (as ``#`` comments), then one key a line."""
    lines = comment or ("servo-player animation (format version 1)",)
    body = yaml.safe_dump(animation_document(animation), sort_keys=False, default_flow_style=None, width=200)
    return "".join(f"# {line}\n" for line in lines) + body


def save_animation(animation: Animation, path: str | os.PathLike[str], comment: Sequence[str] = ()) -> None:
    """Write ``animation`` as a version-1 YAML file, atomically (a crash leaves the old file or the new one).

    The text (see :func:`animation_text`) goes to a temporary file in the same folder, which is flushed, fsynced
    and renamed over ``path``.

    Raises:
        AnimationError: When the file cannot be written.
    """
    path = Path(path)
    text = animation_text(animation, comment)
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise AnimationError(f"cannot write: {exc}", source=str(path)) from None
