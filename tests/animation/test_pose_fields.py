"""The pose-track fields beyond version 1's first form: orientation default and none, weights, align, seed.

Old files (no such field) must load exactly as before except for the documented default (squad, C1); every
new field round-trips through the writer; bad values are one-line errors naming the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from player.animation import (
    DEFAULT_ORIENTATION,
    PoseConstraint,
    animation_document,
    load_animation,
    parse_animation,
    save_animation,
)
from player.errors import AnimationError

KEYS = """
    keys:
      - {t: 0, position: [0.20, 0.00, 0.15], quat: [1, 0, 0, 0]}
      - {t: 1, position: [0.20, 0.05, 0.15], quat: [0.7071068, 0, 0, 0.7071068]}
      - {t: 3, position: [0.15, 0.05, 0.10], quat: [0, 0, 0, 1]}
"""


def parse(track_fields: str, units: str = "deg", keys: str = KEYS, source: str = "p.yaml"):
    text = f"version: 1\nunits: {units}\nposes:\n  tool:\n{track_fields}{keys}"
    return parse_animation(yaml.safe_load(text), source)


def angular_speed(curve, times):
    return np.linalg.norm(curve.angular_velocity(times), axis=-1)


def test_a_track_that_does_not_choose_gets_squad_and_is_c1_at_keys():
    pose = parse("").poses["tool"]
    assert pose.orientation_method == DEFAULT_ORIENTATION == "squad"
    assert pose.constraint == PoseConstraint() and pose.seed is None and pose.quats_given
    # C1: the angular velocity just before and just after the key at t = 1 agree (slerp would step).
    eps = 1e-6
    before, after = pose.orientation.angular_velocity(np.array([1 - eps, 1 + eps]))
    assert np.linalg.norm(before - after) < 1e-3 * np.linalg.norm(before)
    slerp = parse("    orientation: slerp\n").poses["tool"]
    before, after = slerp.orientation.angular_velocity(np.array([1 - eps, 1 + eps]))
    assert np.linalg.norm(before - after) > 0.1 * np.linalg.norm(before)


def test_orientation_none_is_position_only_and_quats_may_be_left_out():
    keys = """
    keys:
      - {t: 0, position: [0.20, 0.00, 0.15]}
      - {t: 1, position: [0.20, 0.05, 0.15]}
"""
    pose = parse("    orientation: none\n", keys=keys).poses["tool"]
    assert pose.orientation_method == "none" and not pose.quats_given
    assert pose.constraint.mode == "position" and not pose.constraint.constrains_orientation
    assert pose.sample(0.5)[0] == pytest.approx((0.2, 0.025, 0.15))
    doc = animation_document(parse("    orientation: none\n", keys=keys))
    assert all("quat" not in key for key in doc["poses"]["tool"]["keys"])
    assert parse_animation(doc, "again").poses["tool"].quats_given is False


def test_orientation_none_with_quats_on_some_keys_only_is_refused():
    keys = """
    keys:
      - {t: 0, position: [0.20, 0.00, 0.15], quat: [1, 0, 0, 0]}
      - {t: 1, position: [0.20, 0.05, 0.15]}
"""
    with pytest.raises(AnimationError, match=r"poses\.tool\.keys\[1\]\.quat: .*every key or on none"):
        parse("    orientation: none\n", keys=keys)


def test_quat_is_still_required_when_orientation_is_constrained():
    keys = "    keys:\n      - {t: 0, position: [0.2, 0, 0.1]}\n"
    with pytest.raises(AnimationError, match=r"poses\.tool\.keys\[0\]\.quat: missing"):
        parse("", keys=keys)


def test_weights_and_align_are_read_and_normalised():
    pose = parse("    weights: {position: 2, orientation: 0.5}\n    align: {axis: [0, 0, 2]}\n").poses["tool"]
    assert pose.constraint == PoseConstraint("align", (0.0, 0.0, 1.0), 2.0, 0.5)
    assert pose.constraint.describe() == "position + tool axis [0, 0, 1]"


def test_orientation_weight_zero_is_position_only():
    pose = parse("    weights: {orientation: 0}\n").poses["tool"]
    assert pose.constraint.mode == "position" and pose.orientation_method == "squad"
    again = parse_animation(animation_document(parse("    weights: {orientation: 0}\n")), "again")
    assert again.poses["tool"].constraint.mode == "position"


def test_seed_is_in_the_file_units_and_stored_in_radians():
    pose = parse("    seed: {base: 90, elbow: -45}\n").poses["tool"]
    assert dict(pose.seed) == pytest.approx({"base": math.pi / 2, "elbow": -math.pi / 4})
    pose = parse("    seed: {base: 1.5}\n", units="rad").poses["tool"]
    assert dict(pose.seed) == {"base": 1.5}
    with pytest.raises(TypeError):
        pose.seed["base"] = 0.0  # type: ignore[index]


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ("    weights: {position: 0}\n", r"poses\.tool\.weights\.position: expected a positive number"),
        ("    weights: {orientation: -1}\n", r"poses\.tool\.weights\.orientation: expected a number >= 0"),
        ("    weights: {rotation: 1}\n", r"poses\.tool\.weights: unknown field 'rotation'"),
        ("    weights: 3\n", r"poses\.tool\.weights: expected a mapping"),
        ("    align: {axis: [0, 0]}\n", r"poses\.tool\.align\.axis: expected 3 numbers"),
        ("    align: {axis: [0, 0, 0]}\n", r"poses\.tool\.align\.axis: expected a non-zero tool axis"),
        ("    align: {}\n", r"poses\.tool\.align\.axis: missing"),
        ("    orientation: none\n    align: {axis: [0, 0, 1]}\n", r"poses\.tool\.align: orientation: none"),
        (
            "    orientation: none\n    weights: {orientation: 1}\n",
            r"weights\.orientation: orientation: none",
        ),
        ("    orientation: spin\n", r"poses\.tool\.orientation: unknown orientation method 'spin'"),
        ("    seed: {}\n", r"poses\.tool\.seed: expected joint positions"),
        ("    seed: {base: fast}\n", r"poses\.tool\.seed\.base: expected a number"),
    ],
)
def test_bad_constraint_fields_name_the_field(fields, match):
    with pytest.raises(AnimationError, match=match):
        parse(fields)


def test_new_fields_round_trip_through_the_writer(tmp_path):
    animation = parse(
        "    orientation: nlerp\n    weights: {position: 1.5, orientation: 0.25}\n"
        "    align: {axis: [1, 0, 0]}\n    seed: {base: 30, shoulder: 10}\n"
    )
    path = tmp_path / "a.yaml"
    save_animation(animation, path)
    again = load_animation(path).poses["tool"]
    pose = animation.poses["tool"]
    assert again.constraint == pose.constraint
    assert again.orientation_method == "nlerp"
    assert dict(again.seed) == pytest.approx(dict(pose.seed), rel=1e-15)
    times = np.linspace(0, 3, 61)
    assert np.array_equal(again.orientation(times), pose.orientation(times))


def test_a_default_track_is_saved_with_its_orientation_said():
    doc = animation_document(parse(""))
    track = doc["poses"]["tool"]
    assert track["orientation"] == "squad"
    assert not {"weights", "align", "seed"} & set(track)
