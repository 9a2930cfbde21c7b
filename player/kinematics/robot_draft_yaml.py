"""A :class:`~player.kinematics.robot_draft.RobotDraft` as a commented version-1 robot file (YAML text).

The numbers are rounded towards safety: limits inwards to 0.1 deg (0.1 mm), velocity and acceleration limits
down to two significant digits. Every rule that produced a number is said in a comment, so the file can be read
and edited by a person before it drives a real servo.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from player.kinematics.robot_draft import SERVO_TABLE, JointDraft, RobotDraft

__all__ = ["format_robot_draft"]


def format_robot_draft(draft: RobotDraft, out_path: str | os.PathLike[str], command: str = "") -> str:
    """The robot file text for ``draft``, to be written at ``out_path`` (its ``model`` is relative to it).

    Args:
        draft: What :func:`~player.kinematics.robot_draft.draft_robot` found.
        out_path: Where the file will be written (for the relative model path).
        command: The command line that produced it, quoted in the header.
    """
    out_dir = Path(out_path).resolve().parent
    # Relative to the robot file (as `model` is read) when they share a folder above the root, else absolute.
    shared = os.path.commonpath([draft.model_path, out_dir]) != os.path.sep
    model = Path(os.path.relpath(draft.model_path, out_dir) if shared else draft.model_path).as_posix()
    lines = [*_rule_lines(draft, command), *_inventory_lines(draft)]
    lines += ["version: 1", f"name: {_scalar(draft.name)}", f"model: {_scalar(model)}", "units: deg"]
    if draft.free_joint is not None:
        lines += [
            f"# The model floats on a free joint ({draft.free_joint}). `base: fixed` holds it at its home pose in "
            "the sim",
            "# (a robot on a stand); floating lets the physics move it.",
            "base: floating",
        ]
    lines += ["", "bus:", "  port: /dev/ttyUSB0", "  baud: 1000000", "", "joints:"]
    for joint in draft.joints:
        lines += _joint_lines(joint)
    return "\n".join(lines) + "\n"


def _rule_lines(draft: RobotDraft, command: str) -> list[str]:
    """The header: where the file came from, and the rule behind each number."""
    rules = draft.rules
    ids = [j.servo_id for j in draft.joints]
    lines = [
        f"# Robot file drafted by `player robot init` from the MJCF model {draft.name!r} ({draft.model_path.name}).",
        *([f"# Command: {command}"] if command else []),
        "# A draft: read it and edit what you know better before it drives real servos. Angles in degrees,",
        "# slide joints in millimetres; forces in N m (N for a slide joint).",
        "#",
        "# lag_s (each servo's lag, which `player play` needs to lead by it) is not here: `player calibrate` measures it and",
        "# writes it into this file.",
        "#",
        "# How each number was chosen (player/kinematics/joint_draft.py):",
        f"#   limits        the joint's range, {rules.margin_deg:g} deg inside at each end ({rules.margin_deg:g} mm "
        "for a slide joint),",
        f"#                 at most {rules.margin_fraction:.0%} of the range at one end; a position actuator's "
        "ctrlrange narrows it",
        f"#   velocity      {rules.velocity_fraction:g} x the no-load speed = force range / joint damping (else "
        "the servo's",
        "#                 datasheet no-load speed)",
        f"#   acceleration  {rules.acceleration_fraction:g} x (force range - gravity at home) / effective inertia "
        "at home (the",
        f"#                 mj_fullM diagonal, armature included), at most velocity / {rules.ramp_s:g} s",
        "#   servo model   the smallest whose stall torque covers the force range:",
        "#                 " + ", ".join(f"{r.model} {r.stall_torque:g}" for r in SERVO_TABLE) + " N m;",
        f"#                 a slide joint is taken as a rack on a {rules.pinion_radius_m * 1000:g} mm pinion "
        f"(scale {1 / (rules.pinion_radius_m * 1000):g} servo rad/mm,",
        "#                 offset at mid-travel)",
        f"#   servo IDs     {_id_range(ids)} in joint order from the first ID given; the bus settings are the defaults",
    ]
    if any(j.gains is not None for j in draft.joints):
        lines += [
            f"#   gains         torque actuators only (the sim's PD): kp = force range / {rules.gain_error_rad:g} rad "
            f"({rules.gain_error_m * 1000:g} mm),",
            "#                 kd = 2 sqrt(kp x effective inertia) (SI: N m/rad, N m s/rad; N/m, N s/m)",
        ]
    lines.append(f"#   home          the model's {draft.home_source}")
    lines.append("#")
    return lines


def _inventory_lines(draft: RobotDraft) -> list[str]:
    """What the model offers beyond the driven joints: sites, tool bodies, and what was left out, with why."""
    lines = []
    if draft.sites:
        lines.append(
            "# Sites (pose-track candidates: name one under an animation's `poses:`): "
            + ", ".join(draft.sites)
        )
    else:
        lines.append("# Sites: none (add a <site> at the tool, or key a pose track on a tool body below)")
    if draft.tool_bodies:
        lines.append(
            "# Tool bodies (the ends of the chains: a pose track may name one, with `offset: [x, y, z]` in metres "
            "in its frame): " + ", ".join(draft.tool_bodies)
        )
    if draft.undriven:
        lines.append("# Joints not driven (left out of `joints:`):")
        lines += [f"#   {u.name}: {u.reason}" for u in draft.undriven]
    if draft.unused_actuators:
        lines.append("# Actuators not used:")
        lines += [f"#   {u.name}: {u.reason}" for u in draft.unused_actuators]
    if draft.scenery:
        lines.append(
            "# Free bodies that carry none of the robot's joints (scenery, left to the physics, never the base): "
            + ", ".join(draft.scenery)
        )
    return lines


def _joint_lines(joint: JointDraft) -> list[str]:
    slide = joint.kind == "slide"
    per_unit = 1000.0 if slide else 180.0 / math.pi  # SI -> display unit
    force_unit, inertia_unit = ("N", "kg") if slide else ("N m", "kg m^2")
    lower = math.ceil(joint.lower * per_unit * 10.0 - 1e-9) / 10.0
    upper = math.floor(joint.upper * per_unit * 10.0 + 1e-9) / 10.0
    home = min(max(round(joint.home * per_unit, 2), lower), upper)
    kind = "position servo" if joint.drive == "position" else "torque input (the sim's PD: gains)"
    force = (
        f"force range {joint.force_range:.3g} {force_unit}"
        if joint.force_range is not None
        else "no force range"
    )
    lines = [
        f"  {_scalar(joint.name)}:",
        f"    # actuator {joint.actuator!r}: {kind}; {force}, effective inertia {joint.inertia:.3g} "
        f"{inertia_unit},",
        f"    # gravity at home {abs(joint.gravity):.2g} {force_unit} -> {joint.servo_model}",
    ]
    lines += [f"    # note: {note}" for note in joint.notes]
    if slide:
        lines += ["    type: slide", "    units: mm"]
    if joint.actuator != joint.name:
        lines.append(f"    actuator: {_scalar(joint.actuator)}")
    lines.append(
        f"    limits: {{lower: {_number(lower)}, upper: {_number(upper)}, "
        f"velocity: {_number(_floor_significant(joint.velocity_limit * per_unit))}, "
        f"acceleration: {_number(_floor_significant(joint.acceleration_limit * per_unit))}}}"
    )
    lines.append(f"    home: {_number(home)}")
    if joint.gains is not None:
        lines.append(f"    gains: {{kp: {joint.gains.kp:.3g}, kd: {joint.gains.kd:.3g}}}")
    servo = f"    servo: {{id: {joint.servo_id}, model: {joint.servo_model}"
    if slide:
        offset = round(joint.servo_offset * per_unit, 2)
        servo += f", offset: {_number(offset)}, scale: {_number(round(joint.servo_scale / per_unit, 6))}"
        lines.append(servo + "}  # scale: servo radians per mm")
    else:
        offset = round(joint.servo_offset * per_unit, 1)
        lines.append(servo + f", offset: {_number(offset)}, direction: 1}}")
    return lines


def _floor_significant(value: float, digits: int = 2) -> float:
    """``value`` rounded down to ``digits`` significant digits (a limit rounded towards safety)."""
    if value <= 0.0:
        return value
    step = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return math.floor(value / step + 1e-9) * step


def _number(value: float) -> str:
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.6g}"


def _id_range(ids: list[int]) -> str:
    return f"{ids[0]}" if len(ids) == 1 else f"{ids[0]}..{ids[-1]}"


_YAML_WORDS = ("true", "false", "null", "yes", "no", "on", "off", "y", "n")
_PLAIN = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./")


def _scalar(text: str) -> str:
    """``text`` as a YAML scalar: plain when it is a safe name, else double-quoted (a JSON string is valid YAML)."""
    if text and set(text) <= _PLAIN and text[0] not in "0123456789-." and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text)
