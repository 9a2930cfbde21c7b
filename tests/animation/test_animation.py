"""The animation file format: parsing, validation messages (the bad-file corpus), round trips, examples."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from player.animation import (
    Animation,
    JointTrack,
    animation_document,
    load_animation,
    parse_animation,
    sample_times,
    save_animation,
)
from player.errors import AnimationError, PlayerWarning
from player.interpolation.joint_curve import JointCurve, Key

BAD_FILES = Path(__file__).resolve().parents[1] / "bad_files"
ANIMATIONS = Path(__file__).resolve().parents[2] / "configs" / "animations"

#: One bad file per error kind, and a fragment of the message it must give (field path included).
EXPECTED_ERRORS = {
    "yaml_syntax.yaml": "line 5, column 3: YAML syntax error",
    "json_syntax.json": "line 3, column 2: YAML syntax error",
    "empty_file.yaml": "the file is empty; expected an animation document starting with 'version: 1'",
    "not_a_mapping.yaml": "expected a mapping, found a list",
    "missing_version.yaml": "version: missing (required)",
    "unknown_version.yaml": "version: unsupported version 2; expected 1",
    "unknown_top_field.yaml": "unknown field 'trakcs'; expected one of: version, units, tracks, poses",
    "unknown_units.yaml": "units: unknown unit 'grad'; expected one of: deg, rad",
    "no_tracks.yaml": "expected at least one joint track (tracks:) or pose track (poses:)",
    "tracks_not_mapping.yaml": "tracks: expected a mapping, found a list",
    "duplicate_track.yaml": "tracks.elbow: duplicate name 'elbow' (line 7; first given at line 3)",
    "missing_keys.yaml": "tracks.elbow.keys: missing (required)",
    "empty_track.yaml": "tracks.elbow.keys: expected at least one key, found an empty list",
    "unknown_track_field.yaml": "tracks.elbow: unknown field 'tangnets'; expected one of: interpolation, tangents,",
    "unknown_interpolation.yaml": "tracks.elbow.interpolation: unknown interpolation 'cubic'; expected one of: "
    "step, linear, polynomial, hermite",
    "unknown_tangent_rule.yaml": "tracks.elbow.tangents: unknown tangent rule 'catmull'; expected one of: "
    "monotone, catmull-rom, cardinal, kochanek-bartels, zero, explicit",
    "tangents_without_hermite.yaml": "tracks.elbow.tangents: applies only to interpolation: hermite, found "
    "interpolation: linear",
    "non_increasing_time.yaml": "tracks.elbow.keys[2].t: expected a time greater than 1.0 (keys[1].t), found 0.5",
    "repeated_time.yaml": "tracks.elbow.keys[2].t: expected a time greater than 1.0 (keys[1].t), found 1.0",
    "nan_time.yaml": "tracks.elbow.keys[1].t: expected a finite time in seconds, found nan",
    "negative_time.yaml": "tracks.elbow.keys[0].t: expected a time >= 0 s (animations start at t = 0), found -0.5",
    "quoted_number.yaml": "tracks.elbow.keys[1].t: expected a number, found a string ('1.5'); write numbers "
    "without quotes",
    "time_not_number.yaml": "tracks.elbow.keys[1].t: expected a time in seconds, found a string ('1.5s')",
    "infinite_value.yaml": "tracks.elbow.keys[1].value: expected a finite number, found inf",
    "nan_value.yaml": "tracks.elbow.keys[1].value: expected a finite number, found nan",
    "value_not_number.yaml": "tracks.elbow.keys[1].value: expected a number, found a string ('45deg')",
    "wrong_arity.yaml": "tracks.elbow.keys[1]: expected [time_s, value] (2 numbers), found a list of 3 items",
    "key_not_list.yaml": "tracks.elbow.keys[1]: expected [time_s, value] or a mapping {t: ..., value: ...}, found "
    "a number (45)",
    "missing_value.yaml": "tracks.elbow.keys[1].value: missing (required)",
    "unknown_key_field.yaml": "tracks.elbow.keys[1]: unknown field 'tangnet'; expected one of: t, value, tangent,",
    "explicit_missing_tangent.yaml": "tracks.elbow.keys[2]: tangents: explicit needs 'tangent' (or 'tangent_in' "
    "and 'tangent_out') on every key",
    "tangent_and_tangent_in.yaml": "tracks.elbow.keys[1].tangent_in: give either 'tangent' or "
    "'tangent_in'/'tangent_out', not both",
    "tangent_on_step.yaml": "tracks.elbow.keys[1].tangent: applies only to interpolation: hermite, found "
    "interpolation: step",
    "tension_out_of_range.yaml": "tracks.elbow.tension: expected a number in [-1, 1], found 1.5",
    "continuity_without_kb.yaml": "tracks.elbow.keys[1].continuity: applies only to tangents: kochanek-bartels, "
    "found tangents: cardinal",
    "zero_quaternion.yaml": "poses.tool.keys[1].quat: expected a non-zero quaternion [w, x, y, z], found "
    "[0, 0, 0, 0]",
    "quaternion_arity.yaml": "poses.tool.keys[0].quat: expected 4 numbers [w, x, y, z], found a list of 3 items",
    "position_arity.yaml": "poses.tool.keys[0].position: expected 3 numbers [x, y, z], found a list of 2 items",
    "missing_quat.yaml": "poses.tool.keys[0].quat: missing (required)",
    "unknown_orientation.yaml": "poses.tool.orientation: unknown orientation method 'lerp'; expected one of: "
    "slerp, squad, nlerp, none",
    "align_with_orientation_none.yaml": "poses.tool.align: orientation: none constrains no orientation",
    "zero_align_axis.yaml": "poses.tool.align.axis: expected a non-zero tool axis [x, y, z]",
    "negative_orientation_weight.yaml": "poses.tool.weights.orientation: expected a number >= 0, found -0.5",
    "pose_non_increasing_time.yaml": "poses.tool.keys[2].t: expected a time greater than 2.0 (keys[1].t), "
    "found 1.5",
}


def parse(text: str, source: str = "test.yaml") -> Animation:
    return parse_animation(yaml.safe_load(text), source)


# -- the bad-file corpus ---------------------------------------------------------------------------------------


def test_corpus_and_table_list_the_same_files():
    assert sorted(p.name for p in BAD_FILES.iterdir()) == sorted(EXPECTED_ERRORS)
    assert len(EXPECTED_ERRORS) >= 15


@pytest.mark.parametrize("name", sorted(EXPECTED_ERRORS))
def test_bad_file_gives_one_line_naming_file_field_and_expectation(name):
    path = BAD_FILES / name
    with pytest.raises(AnimationError) as caught:
        load_animation(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: "), message
    assert EXPECTED_ERRORS[name] in message, message
    assert "\n" not in message
    assert caught.value.source == str(path)


def test_curve_errors_are_re_raised_with_file_and_track(monkeypatch):
    """An error the curve finds (and the loader does not) still names the file and the track."""
    import player.animation.reader as animation_module
    from player.errors import InputError

    class Refusing(JointCurve):
        def __init__(self, keys, **options):
            raise InputError("refused by the curve", field="keys[1].value")

    monkeypatch.setattr(animation_module, "JointCurve", Refusing)
    with pytest.raises(
        AnimationError, match=r"^f\.yaml: tracks\.elbow\.keys\[1\]\.value: refused by the curve$"
    ):
        parse("version: 1\ntracks: {elbow: {keys: [[0, 0], [1, 2]]}}", "f.yaml")


# -- parsing --------------------------------------------------------------------------------------------------

SPEC_EXAMPLE = """
version: 1
units: deg
tracks:
  elbow:
    interpolation: hermite
    tangents: monotone
    keys:
      - [0.0, 0]
      - {t: 1.0, value: 45, tangent: 30}
  jaw:
    tangents: cardinal
    tension: 0.5
    keys: [[0, 0], [0.4, 20], [0.9, 5]]
  brow:
    tangents: kochanek-bartels
    keys: [[0, 0], {t: 0.5, value: 10, tension: 0.2, continuity: -0.3, bias: 0.1}, [1.0, 0]]
poses:
  tool:
    orientation: slerp
    tangents: monotone
    keys:
      - {t: 0.0, position: [0.20, 0.00, 0.15], quat: [1, 0, 0, 0]}
      - {t: 1.5, position: [0.20, 0.05, 0.15], quat: [0, 0, 0, 1]}
"""


def test_the_issue_example_parses_with_its_fields():
    animation = parse(SPEC_EXAMPLE)
    assert animation.units == "deg" and animation.scale == math.pi / 180
    assert list(animation.tracks) == ["elbow", "jaw", "brow"]
    elbow = animation.tracks["elbow"]
    assert elbow.curve.interpolation == "hermite" and elbow.curve.tangents == "monotone"
    assert elbow.curve.keys[1] == Key(t=1.0, value=45.0, tangent_in=30.0, tangent_out=30.0)
    assert animation.tracks["jaw"].curve.tension == 0.5
    brow_key = animation.tracks["brow"].curve.keys[1]
    assert (brow_key.tension, brow_key.continuity, brow_key.bias) == (0.2, -0.3, 0.1)
    pose = animation.poses["tool"]
    assert pose.site == "tool" and pose.orientation_method == "slerp" and pose.tangents == "monotone"
    assert animation.duration == 1.5  # the pose's last key is the latest


def test_defaults_units_deg_hermite_monotone_and_joint_values_in_file_units():
    animation = parse("version: 1\ntracks: {elbow: {keys: [[0, 10], [2, 40], [3, 20]]}}")
    track = animation.tracks["elbow"]
    assert animation.units == "deg"
    assert (track.curve.interpolation, track.curve.tangents) == ("hermite", "monotone")
    assert track.curve.position(2.0) == 40.0  # exact key value, file units
    assert track.position_rad(2.0) == pytest.approx(math.radians(40.0), abs=1e-15)
    oracle = PchipInterpolator([0, 2, 3], [10, 40, 20])  # independent: the default equals scipy's PCHIP
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(track.curve(t), oracle(t), atol=1e-12)


def test_rad_units_scale_one():
    animation = parse("version: 1\nunits: rad\ntracks: {a: {keys: [[0, 0.5]]}}")
    assert animation.tracks["a"].scale == 1.0 and animation.tracks["a"].position_rad(3.0) == 0.5


def test_holds_first_value_before_first_key_and_last_after_last():
    animation = parse("version: 1\ntracks: {a: {keys: [[1, 5], [2, 7]]}, b: {keys: [[0, 1], [4, 3]]}}")
    a = animation.tracks["a"]
    assert a.curve.position(0.0) == 5.0 and a.curve.position(3.5) == 7.0
    assert a.curve.velocity(0.5) == 0.0
    assert animation.duration == 4.0


def test_explicit_tangents_match_cubic_hermite_spline():
    animation = parse(
        "version: 1\ntracks: {a: {tangents: explicit, keys: ["
        "{t: 0, value: 0, tangent: 10}, {t: 1, value: 45, tangent: 30}, {t: 2.5, value: 5, tangent: -4}]}}"
    )
    oracle = CubicHermiteSpline([0, 1, 2.5], [0, 45, 5], [10, 30, -4])
    t = np.linspace(0, 2.5, 251)
    np.testing.assert_allclose(animation.tracks["a"].curve(t), oracle(t), atol=1e-12)


def test_single_tangent_side_is_kept_as_given():
    animation = parse("version: 1\ntracks: {a: {keys: [[0, 0], {t: 1, value: 1, tangent_in: 2}, [2, 0]]}}")
    key = animation.tracks["a"].curve.keys[1]
    assert (key.tangent_in, key.tangent_out) == (2.0, None)


def test_json_is_accepted(tmp_path):
    path = tmp_path / "a.json"
    path.write_text(json.dumps({"version": 1, "units": "rad", "tracks": {"a": {"keys": [[0, 0], [1, 0.5]]}}}))
    assert load_animation(path).tracks["a"].curve.position(1.0) == 0.5


def test_non_unit_quaternion_is_normalised_with_a_warning_naming_the_field():
    text = "version: 1\nposes: {tool: {keys: [{t: 0, position: [0.2, 0, 0.1], quat: [2, 0, 0, 0]}]}}"
    with pytest.warns(
        PlayerWarning, match=r"^q\.yaml: poses\.tool\.keys\[0\]\.quat: quaternion \[2, 0, 0, 0\]"
    ):
        animation = parse(text, "q.yaml")
    assert animation.poses["tool"].sample(0.0)[1] == (1.0, 0.0, 0.0, 0.0)


def test_huge_quaternion_components_are_normalised_not_rejected():
    # |q| overflowed to inf, and the "non-unit" key was then rejected as a NaN quaternion.
    text = "version: 1\nposes: {tool: {keys: [{t: 0, position: [0.2, 0, 0.1], quat: [1.0e+200, 1.0e+200, 0, 0]}]}}"
    with pytest.warns(PlayerWarning, match=r"has norm 1\.41421e\+200; normalised"):
        animation = parse(text, "q.yaml")
    h = math.sqrt(0.5)
    assert animation.poses["tool"].sample(0.0)[1] == pytest.approx((h, h, 0.0, 0.0), abs=1e-15)


@pytest.mark.parametrize(
    ("keys", "field"),
    [
        ("[[0, 1], [1.0e-320, 2]]", "tracks.a.keys[1]"),  # ZeroDivisionError traceback before
        ("[[0, 1], [1, 1.0e+308], [2, -1.0e+308]]", "tracks.a.keys[1]"),  # every sample NaN before
    ],
)
def test_finite_keys_whose_curve_overflows_are_an_error_naming_the_segment(keys, field):
    with pytest.raises(AnimationError, match=rf"^o\.yaml: {re.escape(field)}: the curve from t=.* overflows"):
        parse(f"version: 1\ntracks: {{a: {{keys: {keys}}}}}", "o.yaml")


def test_key_shape_parameter_on_a_non_hermite_track_names_the_interpolation():
    # The message read "applies only to tangents: cardinal or kochanek-bartels, found tangents: None".
    text = "version: 1\ntracks: {a: {interpolation: step, keys: [[0, 1], {t: 1, value: 2, tension: 0.5}]}}"
    with pytest.raises(
        AnimationError,
        match=r"^s\.yaml: tracks\.a\.keys\[1\]\.tension: applies only to interpolation: hermite, "
        r"found interpolation: step$",
    ):
        parse(text, "s.yaml")


def test_pose_keys_too_close_for_the_orientation_are_an_error():
    text = (
        "version: 1\nposes: {tool: {keys: [{t: 0, position: [0, 0, 0], quat: [1, 0, 0, 0]},"
        " {t: 1.0e-320, position: [0, 0, 0], quat: [0, 1, 0, 0]}]}}"
    )
    with pytest.raises(
        AnimationError, match=r"^o\.yaml: poses\.tool\.keys\[1\]\.t: key time 1e-320 is too close"
    ):
        parse(text, "o.yaml")


def test_polynomial_warning_names_file_and_track():
    keys = ", ".join(f"[{i}, {i % 2}]" for i in range(8))
    with pytest.warns(PlayerWarning, match=r"^p\.yaml: tracks\.a: polynomial"):
        parse(f"version: 1\ntracks: {{a: {{interpolation: polynomial, keys: [{keys}]}}}}", "p.yaml")


def test_pose_track_samples_hermite_positions_and_slerp_orientation():
    animation = parse(SPEC_EXAMPLE)
    pose = animation.poses["tool"]
    position, quat = pose.sample(0.75)
    assert position == pytest.approx((0.2, 0.025, 0.15), abs=1e-12)  # 2 keys: monotone is linear
    half = math.sqrt(0.5)
    assert quat == pytest.approx((half, 0.0, 0.0, half), abs=1e-12)  # halfway about z
    assert pose.sample(9.0) == ((0.2, 0.05, 0.15), pytest.approx((0.0, 0.0, 0.0, 1.0)))


def test_pose_explicit_tangents_are_vectors():
    animation = parse(
        "version: 1\nposes: {tool: {tangents: explicit, keys: ["
        "{t: 0, position: [0, 0, 0], quat: [1, 0, 0, 0], tangent: [0.1, 0, -0.1]},"
        "{t: 1, position: [0.1, 0, 0], quat: [1, 0, 0, 0], tangent_in: [0, 0, 0], tangent_out: [0, 0.2, 0]}]}}"
    )
    x, y, z = animation.poses["tool"].position
    assert x.keys[0].tangent_in == 0.1 and z.keys[0].tangent_out == -0.1
    assert y.keys[1].tangent_in == 0.0 and y.keys[1].tangent_out == 0.2


def test_values_are_frozen():
    animation = parse(SPEC_EXAMPLE)
    with pytest.raises(TypeError):
        animation.tracks["x"] = animation.tracks["elbow"]  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        animation.duration = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        animation.poses["tool"].times[0] = 1.0


def test_create_computes_duration_and_rejects_duplicates():
    curve = JointCurve([Key(0.0, 0.0), Key(2.5, 1.0)])
    animation = Animation.create([JointTrack("a", curve, 1.0)], units="rad")
    assert animation.duration == 2.5
    with pytest.raises(AnimationError, match="tracks.a: duplicate"):
        Animation.create([JointTrack("a", curve, 1.0), JointTrack("a", curve, 1.0)])
    with pytest.raises(AnimationError, match="at least one"):
        Animation.create([])


def test_sample_times_rule():
    times = sample_times(1.234, 100.0)
    assert len(times) == round(1.234 * 100) + 1 == 124
    assert times[0] == 0.0 and times[7] == 7 / 100
    assert len(sample_times(0.0, 50.0)) == 1


# -- saving ---------------------------------------------------------------------------------------------------

ROUND_TRIP = """
version: 1
units: rad
tracks:
  a: {interpolation: step, keys: [[0, 0.1], [0.3, -0.2], [1.1, 0.4]]}
  b: {interpolation: linear, keys: [[0, 0], [1.0, 0.5]]}
  c: {interpolation: polynomial, keys: [[0, 0], [0.5, 0.3], [1.2, -0.1]]}
  d: {tangents: catmull-rom, keys: [[0, 0], {t: 0.4, value: 0.2, tangent: 1.5}, [1.0, -0.3], [1.3, 0.1]]}
  e: {tangents: cardinal, tension: 0.3, keys: [[0, 0], {t: 0.5, value: 0.7, tension: -0.2}, [1.0, 0]]}
  f: {tangents: kochanek-bartels, continuity: 0.2,
      keys: [[0, 0], {t: 0.5, value: 0.7, tension: 0.1, continuity: -0.4, bias: 0.3}, [1.0, 0]]}
  g: {tangents: zero, keys: [[0, 0], [0.7, 0.4], [1.4, 0]]}
  h: {tangents: explicit, keys: [{t: 0, value: 0, tangent: 0},
      {t: 0.6, value: 0.5, tangent_in: 1.0, tangent_out: -0.5}, {t: 1.5, value: 0, tangent_out: 0.25}]}
poses:
  tool:
    orientation: squad
    tangents: catmull-rom
    keys:
      - {t: 0, position: [0.2, 0.0, 0.15], quat: [1, 0, 0, 0]}
      - {t: 0.7, position: [0.15, 0.1, 0.2], quat: [0.9238795325112867, 0, 0.3826834323650898, 0],
         tangent: [0.0, 0.1, 0.0]}
      - {t: 1.6, position: [0.2, 0.05, 0.1], quat: [-0.5, 0.5, -0.5, 0.5]}
"""


def test_save_then_load_samples_identically(tmp_path):
    original = parse(ROUND_TRIP, "original.yaml")
    path = tmp_path / "copy.yaml"
    save_animation(original, path)
    copy = load_animation(path)
    assert animation_document(copy) == animation_document(original)
    t = np.linspace(-0.1, 1.8, 777)
    assert list(copy.tracks) == list(original.tracks)
    for name, track in original.tracks.items():
        np.testing.assert_array_equal(copy.tracks[name].curve(t), track.curve(t), err_msg=name)
        assert copy.tracks[name].curve.keys == track.curve.keys
    for axis in range(3):
        np.testing.assert_array_equal(
            copy.poses["tool"].position[axis](t), original.poses["tool"].position[axis](t)
        )
    np.testing.assert_array_equal(copy.poses["tool"].orientation(t), original.poses["tool"].orientation(t))
    assert copy.poses["tool"].orientation_method == "squad" and copy.poses["tool"].tangents == "catmull-rom"


def test_round_trip_is_bit_identical_for_typed_non_unit_quaternions(tmp_path):
    rng = np.random.default_rng(7)
    quats = np.round(rng.normal(size=(200, 4)), 8)  # as a person or a script with 8 digits would type them
    keys = ", ".join(
        f"{{t: {i * 0.1:.1f}, position: [0.2, 0, 0.1], quat: [{', '.join(map(repr, q.tolist()))}]}}"
        for i, q in enumerate(quats)
    )
    with pytest.warns(PlayerWarning):
        original = parse(f"version: 1\nposes: {{tool: {{orientation: squad, keys: [{keys}]}}}}")
    save_animation(original, tmp_path / "q.yaml")
    copy = load_animation(tmp_path / "q.yaml")
    np.testing.assert_array_equal(
        copy.poses["tool"].orientation.quats_wxyz, original.poses["tool"].orientation.quats_wxyz
    )
    t = np.linspace(0, 20, 2001)
    np.testing.assert_array_equal(copy.poses["tool"].orientation(t), original.poses["tool"].orientation(t))


def test_save_is_atomic_and_replaces(tmp_path):
    path = tmp_path / "take.yaml"
    path.write_text("old contents")
    save_animation(parse(ROUND_TRIP), path)
    assert load_animation(path).duration == 1.6
    assert sorted(os.listdir(tmp_path)) == ["take.yaml"]  # no temporary file left behind


def test_save_failure_is_an_animation_error_and_leaves_nothing(tmp_path):
    with pytest.raises(AnimationError, match="cannot write"):
        save_animation(parse(ROUND_TRIP), tmp_path / "missing" / "x.yaml")
    assert os.listdir(tmp_path) == []


# -- the shipped examples -------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(ANIMATIONS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_animations_are_valid_and_round_trip(path, tmp_path):
    animation = load_animation(path)
    assert animation.duration > 0
    copy_path = tmp_path / path.name
    save_animation(animation, copy_path)
    assert animation_document(load_animation(copy_path)) == animation_document(animation)


@pytest.mark.parametrize("name", ["demo", "wave", "nod", "showcase", "showcase_tangents"])
def test_joint_examples_fit_the_sim_arm(name):
    from player.robot import load_robot

    robot = load_robot()
    animation = load_animation(ANIMATIONS / f"{name}.yaml")
    assert set(animation.tracks) <= set(robot.joint_names)
    t = sample_times(animation.duration, 200.0)
    for joint, track in animation.tracks.items():
        spec = robot.joint(joint)
        values = track.curve(t) * track.scale
        margin = math.radians(15)
        assert spec.lower + margin <= values.min() and values.max() <= spec.upper - margin, joint
        assert track.curve.peak_velocity * track.scale <= math.radians(60) + 1e-9, joint
        assert track.position_rad(0.0) == pytest.approx(spec.home, abs=1e-12), joint  # starts at home
        assert track.position_rad(animation.duration) == pytest.approx(spec.home, abs=1e-12), joint


@pytest.mark.parametrize("name", ["demo", "wave", "nod"])
def test_performance_examples_start_and_end_at_rest(name):
    animation = load_animation(ANIMATIONS / f"{name}.yaml")
    for joint, track in animation.tracks.items():
        assert track.curve.velocity(0.0) == 0.0, joint
        assert float(track.curve(animation.duration - 1e-9, 1)) == pytest.approx(0.0, abs=1e-6), joint
    assert 6.0 <= animation.duration <= 12.5


def test_showcases_cover_every_mode_and_tangent_rule():
    from player.interpolation.joint_curve import INTERPOLATIONS, TANGENT_RULES

    seen = set()
    for name in ("showcase", "showcase_tangents"):
        for track in load_animation(ANIMATIONS / f"{name}.yaml").tracks.values():
            curve = track.curve
            seen.add(curve.tangents if curve.interpolation == "hermite" else curve.interpolation)
    assert seen >= set(INTERPOLATIONS) - {"hermite"} | set(TANGENT_RULES)


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@st.composite
def track_documents(draw):
    n = draw(st.integers(1, 6))
    gaps = draw(st.lists(st.floats(0.01, 3.0), min_size=n, max_size=n))
    times = np.cumsum(gaps) - gaps[0]
    interpolation = draw(st.sampled_from(["step", "linear", "polynomial", "hermite"]))
    doc: dict = {"interpolation": interpolation}
    rule = None
    if interpolation == "hermite":
        rule = draw(
            st.sampled_from(["monotone", "catmull-rom", "cardinal", "kochanek-bartels", "zero", "explicit"])
        )
        doc["tangents"] = rule
        if rule in ("cardinal", "kochanek-bartels"):
            doc["tension"] = draw(st.floats(-1, 1))
    keys = []
    for t in times.tolist():
        value = draw(finite)
        if rule == "explicit" or (rule is not None and draw(st.booleans())):
            if draw(st.booleans()):
                keys.append({"t": t, "value": value, "tangent": draw(finite)})
            else:
                keys.append({"t": t, "value": value, "tangent_in": draw(finite), "tangent_out": draw(finite)})
        elif rule == "kochanek-bartels" and draw(st.booleans()):
            keys.append(
                {"t": t, "value": value, "continuity": draw(st.floats(-1, 1)), "bias": draw(st.floats(-1, 1))}
            )
        else:
            keys.append([t, value])
    doc["keys"] = keys
    return doc


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tracks=st.lists(track_documents(), min_size=1, max_size=3), units=st.sampled_from(["deg", "rad"]))
def test_property_any_valid_document_round_trips_bit_identically(tmp_path, tracks, units):
    doc = {"version": 1, "units": units, "tracks": {f"j{i}": track for i, track in enumerate(tracks)}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlayerWarning)
        original = parse_animation(doc, "generated.yaml")
        save_animation(original, tmp_path / "g.yaml")
        copy = load_animation(tmp_path / "g.yaml")
    assert animation_document(copy) == animation_document(original)
    assert copy.duration == original.duration
    t = np.linspace(-0.5, original.duration + 0.5, 301)
    for name, track in original.tracks.items():
        np.testing.assert_array_equal(copy.tracks[name].curve(t), track.curve(t))
        for k in track.curve.keys:  # passes through every key, in the file's units
            assert track.curve.position(k.t) == pytest.approx(k.value, abs=1e-6 * (1 + abs(k.value)))
