"""Editing a robot file in place: one per-joint field set to new values, every comment and the layout kept.

``player calibrate`` writes each joint's measured ``lag_s`` back into the file a person wrote. A YAML dump would
lose the comments, the key order and the flow mappings (``{lower: -170, upper: 170}``), so this is a text edit
guided by the YAML node tree's marks: an existing value is replaced where it stands; a missing field is added as
the joint's first key, in the joint's own style (a line of its own in a block mapping, ``lag_s: 0.0441, `` inside a
flow mapping). The edited text is parsed again and must equal the original document with exactly those values
changed before it replaces the file, atomically (:func:`player.files.write_text_atomic`).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from typing import Any, NamedTuple

import yaml

from player.animation.schema import parse_yaml_node, read_text
from player.errors import RobotConfigError
from player.files import write_text_atomic

__all__ = ["set_joint_field", "with_joint_field"]


class _Edit(NamedTuple):
    start: int
    end: int
    text: str


def set_joint_field(path: str | os.PathLike[str], field: str, values: Mapping[str, str]) -> None:
    """Set ``joints.<name>.<field>`` to ``values[name]`` (YAML text, e.g. ``"0.0441"``) in a robot file, atomically.

    Raises:
        RobotConfigError: The file cannot be read or parsed, has no such joint, or could not be edited safely
            (the file is then left as it was).
        OSError: The file cannot be written.
    """
    source = str(path)
    text = read_text(path, RobotConfigError)
    write_text_atomic(path, with_joint_field(text, field, values, source))


def with_joint_field(text: str, field: str, values: Mapping[str, str], source: str = "<robot file>") -> str:
    """The robot file ``text`` with ``joints.<name>.<field>`` set to ``values[name]`` (see :func:`set_joint_field`).

    Raises:
        RobotConfigError: As :func:`set_joint_field`.
    """
    node, data = parse_yaml_node(text, source, RobotConfigError)
    joints = _value_of(node, "joints")
    if not isinstance(joints, yaml.MappingNode):
        raise RobotConfigError("expected a `joints` mapping", source=source, field="joints")
    by_name = {key.value: value for key, value in joints.value if isinstance(key, yaml.ScalarNode)}
    edits = []
    for name, new in values.items():
        joint = by_name.get(name)
        if not isinstance(joint, yaml.MappingNode) or not joint.value:
            raise RobotConfigError(
                f"no joint {name!r} to set {field} on", source=source, field=f"joints.{name}"
            )
        edits.append(_edit(text, joint, field, new))
    for edit in sorted(edits, reverse=True):  # from the end, so earlier marks stay valid
        text = text[: edit.start] + edit.text + text[edit.end :]
    _verify(text, data, field, values, source)
    return text


def _value_of(node: yaml.Node | None, key: str) -> yaml.Node | None:
    if not isinstance(node, yaml.MappingNode):
        return None
    for k, v in node.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            found: yaml.Node = v
            return found
    return None


def _edit(text: str, joint: yaml.MappingNode, field: str, new: str) -> _Edit:
    existing = _value_of(joint, field)
    if existing is not None:
        start, end = existing.start_mark.index, existing.end_mark.index
        return _Edit(start, end, new if end > start else f" {new}")  # `lag_s:` (null) has an empty span
    first_key = joint.value[0][0]
    at = first_key.start_mark.index
    if joint.flow_style:
        return _Edit(at, at, f"{field}: {new}, ")
    line_start = text.rfind("\n", 0, at) + 1
    indent = text[line_start:at]
    if indent.strip():  # the key does not start its line (e.g. `- key:`): no safe place for a line of its own
        raise RobotConfigError(
            f"cannot add {field} to this layout; add `{field}: {new}` by hand",
            field=f"joints.{first_key.value}",
        )
    return _Edit(line_start, line_start, f"{indent}{field}: {new}\n")


def _verify(text: str, original: Any, field: str, values: Mapping[str, str], source: str) -> None:
    """The edited text must parse to the original document with only those fields changed."""
    expected = copy.deepcopy(original)
    try:
        for name, new in values.items():
            expected["joints"][name][field] = yaml.safe_load(new)
        _, edited = parse_yaml_node(text, source, RobotConfigError)
    except (RobotConfigError, yaml.YAMLError) as exc:
        raise RobotConfigError(
            f"editing {field} would break the file ({exc}); left unchanged", source=source
        ) from None
    if edited != expected:
        raise RobotConfigError(
            f"editing {field} would change more than {field}; left unchanged (set it by hand)", source=source
        )
