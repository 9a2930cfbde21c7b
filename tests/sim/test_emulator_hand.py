"""The scripted hand: which joints it moves, and when its clock starts."""

from __future__ import annotations

import math

import pytest

from player.animation import parse_animation
from player.robot import load_robot
from sim.bus.hand import ScriptedHand

DOC = {
    "version": 1,
    "units": "deg",
    "tracks": {"elbow": {"keys": [[0, 60], [1, 80]]}, "nose": {"keys": [[0, 5]]}},
}
JOINTS = tuple(load_robot().joint(name) for name in ("shoulder", "elbow"))


def test_clock_starts_at_the_first_torque_off_of_a_tracked_joint() -> None:
    hand = ScriptedHand(parse_animation(DOC, "hand.yaml"), JOINTS)
    assert hand.tracked == (1,)  # "nose" is no joint; "shoulder" has no track
    assert hand.positions(10.0, [True, True]) == {1: pytest.approx(math.radians(60))}  # held at t = 0
    assert hand.positions(11.0, [True, True]) == {
        1: pytest.approx(math.radians(60))
    }  # limp since boot: no start
    assert hand.positions(12.0, [True, False]) == {}  # torque on: the servo holds it
    assert hand.positions(12.0, [False, True]) == {
        1: pytest.approx(math.radians(60))
    }  # off again: clock starts
    assert hand.start == 12.0
    assert hand.positions(12.5, [True, True])[1] == pytest.approx(
        parse_animation(DOC, "x").tracks["elbow"].position_rad(0.5)
    )
    assert hand.positions(20.0, [True, True])[1] == pytest.approx(math.radians(80))  # holds the end


def test_untracked_joint_going_limp_does_not_start_the_clock() -> None:
    hand = ScriptedHand(parse_animation(DOC, "hand.yaml"), JOINTS)
    hand.positions(0.0, [False, False])
    hand.positions(1.0, [True, False])
    assert hand.start is None


def test_a_slide_joints_hand_track_is_read_in_the_robot_files_unit_for_it():
    from player.robot import JointSpec

    gripper = JointSpec("gripper", 0.0, 0.04, 0.05, 0.5, 0.01, None, None, kind="slide", unit="mm")
    doc = {"version": 1, "units": "deg", "tracks": {"gripper": {"keys": [[0, 10], [1, 30]]}}}
    hand = ScriptedHand(parse_animation(doc, "hand.yaml"), (gripper,))
    hand.positions(0.0, [False])
    moved = hand.positions(5.0, [True])  # the clock starts at the torque-off
    assert hand.positions(6.0, [True])[0] == pytest.approx(0.030)  # 30 mm, not 30 degrees
    assert moved[0] == pytest.approx(0.010)
