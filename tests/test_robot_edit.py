"""Editing one per-joint field of a robot file: comments, layout and flow mappings kept, nothing else changed."""

from __future__ import annotations

import pytest
import yaml

from player.errors import RobotConfigError
from player.robot import configs_dir
from player.robot.edit import set_joint_field, with_joint_field

SHIPPED = (configs_dir() / "robots" / "sim_arm.yaml").read_text()

TEXT = """\
# my arm: comments stay
version: 1
model: arm.xml   # beside this file
joints:
  a:   # block mapping with lag_s
    limits: {lower: -10, upper: 10, velocity: 90, acceleration: 500}
    lag_s: 0.05   # old value
    home: 0
  b:
    limits: {lower: -10, upper: 10, velocity: 90, acceleration: 500}
    home: 0
  c: {limits: {lower: -10, upper: 10, velocity: 90, acceleration: 500}, home: 0}
  d: {lag_s: 0.1, limits: {lower: -10, upper: 10, velocity: 90, acceleration: 500}}
  e:
    lag_s:
    limits: {lower: -10, upper: 10, velocity: 90, acceleration: 500}
"""


def test_every_layout_gets_its_value_and_nothing_else_changes():
    values = {"a": "0.0441", "b": "0.0452", "c": "0.0438", "d": "0.02", "e": "0.03"}
    edited = with_joint_field(TEXT, "lag_s", values)
    before, after = yaml.safe_load(TEXT), yaml.safe_load(edited)
    for name, value in values.items():
        before["joints"][name]["lag_s"] = float(value)
    assert after == before
    assert "    lag_s: 0.0441   # old value\n" in edited  # replaced where it stood, comment kept
    assert "  b:\n    lag_s: 0.0452\n    limits:" in edited  # added as the first key, same indent
    assert "  c: {lag_s: 0.0438, limits:" in edited  # flow mapping stays a flow mapping
    assert "  d: {lag_s: 0.02, limits:" in edited
    assert "    lag_s: 0.03\n" in edited
    # Every line of the original is still there, in order, except the ones that held a value now replaced.
    kept = [line for line in TEXT.splitlines() if "lag_s" not in line and not line.startswith("  c:")]
    remaining = iter(edited.splitlines())
    assert all(any(line == other for other in remaining) for line in kept)  # a subsequence


def test_the_shipped_file_keeps_its_comments_and_only_lag_s_changes():
    names = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "wrist_yaw"]
    edited = with_joint_field(SHIPPED, "lag_s", dict.fromkeys(names, "0.05"))
    changed = [(a, b) for a, b in zip(SHIPPED.splitlines(), edited.splitlines(), strict=True) if a != b]
    assert len(changed) == 6 and all(b.strip() == "lag_s: 0.05" for _, b in changed)


def test_an_unknown_joint_is_refused_and_the_file_is_untouched(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text(TEXT)
    with pytest.raises(RobotConfigError, match="no joint 'zz'"):
        set_joint_field(path, "lag_s", {"a": "0.01", "zz": "0.02"})
    assert path.read_text() == TEXT


def test_a_value_that_would_not_parse_back_is_refused():
    with pytest.raises(RobotConfigError, match="left unchanged"):
        with_joint_field(TEXT, "lag_s", {"a": "0.01 # x\n  z: 1"})


def test_the_file_is_replaced_atomically(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text(TEXT)
    set_joint_field(path, "lag_s", {"b": "0.0123"})
    assert yaml.safe_load(path.read_text())["joints"]["b"]["lag_s"] == 0.0123
    assert [p.name for p in tmp_path.iterdir()] == ["r.yaml"]  # no temporary file left behind
