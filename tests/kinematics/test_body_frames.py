"""Pose tracks keyed on a body (its frame, moved by an offset), for models with no site at the tool."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from player.animation import parse_animation
from player.animation.writer import animation_document
from player.errors import AnimationError, UnknownNameError
from player.kinematics import compile_pose_tracks
from player.robot import configs_dir, load_robot

ROBOT = load_robot()


def pose_demo_on(name: str, offset: list[float] | None, seconds: float = 2.0) -> dict:
    doc = yaml.safe_load((configs_dir() / "animations" / "pose_demo.yaml").read_text())
    track = doc["poses"].pop("tool")
    track["keys"] = [k for k in track["keys"] if k["t"] <= seconds]
    if offset is not None:
        track["offset"] = offset
    doc["poses"][name] = track
    return doc


def test_a_body_with_an_offset_solves_as_the_site_at_that_point():
    # The shipped arm's `tool` site sits 5 cm along z of wrist_yaw_link, with the link's orientation.
    on_site = compile_pose_tracks(parse_animation(pose_demo_on("tool", None), "site.yaml"), ROBOT, 50.0)
    on_body = compile_pose_tracks(
        parse_animation(pose_demo_on("wrist_yaw_link", [0.0, 0.0, 0.05]), "body.yaml"), ROBOT, 50.0
    )
    assert on_body.joint_names == on_site.joint_names
    assert on_body.report.is_clean and on_site.report.is_clean
    assert np.max(np.abs(np.asarray(on_body.table) - np.asarray(on_site.table))) < 1e-9
    # Without the offset, the body's own origin follows the keys: a different, also reached, solution.
    origin = compile_pose_tracks(parse_animation(pose_demo_on("wrist_yaw_link", None), "o.yaml"), ROBOT, 50.0)
    assert origin.report.is_clean
    assert np.max(np.abs(np.asarray(origin.table) - np.asarray(on_site.table))) > 1e-3


def test_an_unknown_name_lists_sites_and_bodies():
    animation = parse_animation(pose_demo_on("gripper", None, 0.5), "a.yaml")
    with pytest.raises(
        UnknownNameError, match=r"poses\.gripper: unknown site or body 'gripper'.*tool.*wrist_yaw_link"
    ):
        compile_pose_tracks(animation, ROBOT, 50.0)


def test_an_offset_on_a_site_is_refused_naming_the_field():
    animation = parse_animation(pose_demo_on("tool", [0.0, 0.0, 0.01], 0.5), "a.yaml")
    with pytest.raises(
        AnimationError, match=r"poses\.tool\.offset: offset applies to a pose track keyed on a body"
    ):
        compile_pose_tracks(animation, ROBOT, 50.0)


@pytest.mark.parametrize("bad", [[0, 0], "up", [0, 0, float("nan")]])
def test_a_bad_offset_is_an_input_error(bad):
    with pytest.raises(AnimationError, match=r"poses\.wrist_yaw_link\.offset"):
        parse_animation(pose_demo_on("wrist_yaw_link", bad, 0.5), "a.yaml")


def test_the_offset_survives_a_write_and_read():
    animation = parse_animation(pose_demo_on("wrist_yaw_link", [0.0, 0.01, 0.05], 0.5), "a.yaml")
    again = parse_animation(animation_document(animation), "b.yaml")
    assert again.poses["wrist_yaw_link"].offset == (0.0, 0.01, 0.05)
