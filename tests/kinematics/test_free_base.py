"""Pose tracks on a free-floating humanoid: IK holds the base at its home pose, the one base: fixed welds it at.

Oracle: forward kinematics of the file's model on its own MjData (``SiteFK``) with the torso at the ``home``
keyframe's free-joint pose (0.95 m up, tilted 0.1 rad; qpos0 would be 1 m up and upright).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from player.animation import parse_animation
from player.kinematics import compile_pose_tracks, load_model
from player.kinematics.floating_base import home_qpos
from player.playback.clock import FakeClock
from player.playback.options import PlaybackOptions
from player.playback.session import plan, play
from player.robot import load_robot
from sim.backend import SimBackend
from tests.kinematics.conftest import SiteFK, pose_keys

DATA = Path(__file__).parents[1] / "sim" / "data"
FLOATING = load_robot(DATA / "humanoid20_floating.yaml")
FIXED = load_robot(DATA / "humanoid20_fixed.yaml")
RATE = 50.0
ARM = ("left_shoulder_pitch", "left_shoulder_roll", "left_shoulder_yaw", "left_elbow")


def hand_animation():
    """Hand poses made by FK of the file's model with the torso at home and the left arm at three poses."""
    model = mujoco.MjModel.from_xml_path(str(FLOATING.model_path))
    fk = SiteFK(model, FLOATING, "left_hand", qpos=home_qpos(model))
    home = np.array(FLOATING.home)
    arm = [FLOATING.joint_names.index(n) for n in ARM]
    joint_keys = []
    for offset in ([0.0, 0.0, 0.0, 0.0], [-0.5, 0.3, 0.2, -0.4], [-0.9, 0.5, -0.2, -0.8]):
        q = home.copy()
        q[arm] += offset
        joint_keys.append(q)
    joint_keys.append(joint_keys[-1])  # the hand comes to rest: the plan wants no motion at the end
    keys = pose_keys(fk, joint_keys, [0.0, 2.0, 4.0, 5.0])
    # Position only: a 4-joint arm cannot hold the full 6-D pose along the path between the keys.
    doc = {"version": 1, "poses": {"left_hand": {"keys": keys, "orientation": "none"}}}
    return parse_animation(doc, "<hand>"), fk, keys


def test_a_pose_track_solves_with_a_floating_base_held_at_home() -> None:
    animation, fk, _ = hand_animation()
    compiled = compile_pose_tracks(animation, FLOATING, RATE)
    assert compiled.report.is_clean, compiled.report.format()
    assert compiled.joint_names == ARM
    track = animation.poses["left_hand"]
    full = np.array(FLOATING.home)
    arm = [FLOATING.joint_names.index(n) for n in ARM]
    for t, row in zip(compiled.times[::5], compiled.table[::5], strict=True):
        full[arm] = row
        pos, _ = track.sample(t)
        got_pos, _ = fk(full)
        assert np.linalg.norm(got_pos - pos) <= 5e-4


def test_base_fixed_solves_the_same_as_a_floating_base_held_at_home() -> None:
    animation, _, _ = hand_animation()
    floating = compile_pose_tracks(animation, FLOATING, RATE)
    fixed = compile_pose_tracks(animation, FIXED, RATE)
    assert fixed.report.is_clean, fixed.report.format()
    assert load_model(FIXED).nq == 20
    np.testing.assert_allclose(fixed.table, floating.table, atol=1e-6)


def test_a_pose_track_plays_on_the_held_humanoid_and_the_hand_gets_there() -> None:
    animation, _, keys = hand_animation()
    # Gravity feedforward through the gains' kp (40 N m/rad) cancels the static sag (7 mm at the hand without).
    the_plan = plan(animation, FIXED, PlaybackOptions(rate=100.0, gravity_feedforward=True))
    assert the_plan.clean, (
        the_plan.violations,
        the_plan.moving_at_end if hasattr(the_plan, "moving_at_end") else "",
    )
    with SimBackend(FIXED) as backend:
        play(the_plan, backend, clock=FakeClock())
        got, _ = backend.simulation.site_pose("left_hand")
    error = np.linalg.norm(np.asarray(got) - keys[-1]["position"])
    print(f"hand after play on the held humanoid: {error * 1e3:.3f} mm from the last key")
    assert error < 1e-4
