"""The leader arm: the start gate (deterministic) and a leader on a second emulated bus moved by a scripted hand."""

import math

import pytest

from player.playback.clock import FakeClock
from player.puppet import PuppetOptions, PuppetRun, ScriptedInput, parse_rig
from tests.conftest import LagServo, make_robot

DT = 0.01


def leader_rig(**settings):
    return parse_rig(
        {
            "version": 1,
            "inputs": {"leader": {"robot": "leader.yaml", "port": "/dev/null", **settings}},
            "channels": {"j0": {"source": "leader:j0", "filter": "none"}},
        },
        "<test>",
    )


def run_gate(leader_deg, controls=(), duration=3.5, **settings):
    robot = make_robot(3)
    clock = FakeClock()
    events = [(k * DT, "leader:j0", (leader_deg,)) for k in range(int(duration / DT) + 100)]
    events += [(t, "osc:/player/live", values) for t, values in controls]
    loop = PuppetRun(
        leader_rig(**settings),
        robot,
        LagServo(robot, DT),
        clock,
        [ScriptedInput(events, clock.now, name="leader")],
        PuppetOptions(duration=duration),
    )
    return loop, loop.run()


def test_live_on_does_not_bypass_a_closed_gate():
    """Issue 22.3: `/player/live j0 1` with the gate closed jumped the follower 85 deg; the summary said
    "never coupled"."""
    loop, summary = run_gate(50.0, controls=[(1.0, ("j0", 1)), (1.5, ("j0", 1.0))])
    assert summary.controls == 2
    assert summary.leader_coupled is False
    assert max(abs(c[0]) for c in loop.telemetry.commands) == 0.0


def test_every_way_into_live_for_a_leader_channel_is_at_the_coupling_speed():
    """Coupled, switched off (back to the clip's pose), switched on again: it comes back at the coupling speed."""
    loop, summary = run_gate(40.0, controls=[(3.0, ("j0", 0)), (5.0, ("j0", 1))], duration=8.0)
    assert summary.leader_coupled is True and summary.controls == 2
    times = loop.telemetry.times
    q = [c[0] for c in loop.telemetry.commands]
    back_on = next(i for i, t in enumerate(times) if t >= 5.0 - 1e-9)
    assert abs(q[back_on]) < math.radians(1.0)  # it had gone back to where the follower started
    again = q[back_on:]
    speed = max(abs(b - a) / DT for a, b in zip(again, again[1:], strict=False))
    assert speed <= 0.5 * 1.01
    assert math.degrees(q[-1]) == pytest.approx(40.0, abs=1e-6)


def test_gate_refuses_a_far_leader():
    loop, summary = run_gate(50.0)  # 0.87 rad from the follower at 0
    assert summary.leader_coupled is False
    assert summary.leader_gap_rad == ("j0", pytest.approx(math.radians(50.0), abs=1e-6))
    assert max(abs(c[0]) for c in loop.telemetry.commands) == 0.0


def test_gate_couples_at_the_coupling_speed():
    loop, summary = run_gate(40.0)
    assert summary.leader_coupled is True
    q = [c[0] for c in loop.telemetry.commands]
    assert math.degrees(q[-1]) == pytest.approx(40.0, abs=1e-6)
    speed = max(abs(b - a) / DT for a, b in zip(q, q[1:], strict=False))
    assert speed <= 0.5 * 1.01  # the default coupling speed, rad/s
    assert speed > 0.4


def test_gate_setting_in_degrees():
    _, summary = run_gate(50.0, gate_deg=60)
    assert summary.leader_coupled is True


def test_leader_on_an_emulated_bus_moved_by_hand(tmp_path):
    from player.backends.registry import create_backend
    from player.playback.clock import MonotonicClock
    from player.puppet.leader_input import LeaderInput
    from player.robot import load_robot
    from sim.bus.testing import start_emulator

    hand = tmp_path / "hand.yaml"
    hand.write_text("version: 1\nunits: deg\ntracks:\n  elbow:\n    keys: [[0, 70], [1.0, 95], [20, 95]]\n")
    rig = parse_rig(
        {
            "version": 1,
            "inputs": {"leader": {"robot": "sim_arm.yaml", "port": "emulated"}},
            "channels": {"elbow": {"source": "leader:elbow", "filter": "none"}},
        },
        "<test>",
    )
    robot = load_robot()
    with start_emulator(hand=hand) as emu:
        leader = LeaderInput(create_backend("dynamixel", robot, port=emu.port), ["elbow"], math.pi / 180)
        try:
            with create_backend("sim", robot, dt=DT) as follower:
                loop = PuppetRun(
                    rig, robot, follower, MonotonicClock(), [leader], PuppetOptions(duration=3.0)
                )
                summary = loop.run()
        finally:
            leader.close()
    assert summary.leader_coupled is True
    elbow = robot.joint_names.index("elbow")
    inputs = [row[elbow] for row in loop.telemetry.inputs if row[elbow] is not None]
    # The leader was read as the hand moved it (70 -> 95 deg), and the follower ends where the leader is.
    assert math.degrees(max(inputs)) == pytest.approx(95.0, abs=1.0)
    assert math.degrees(loop.telemetry.commands[-1][elbow]) == pytest.approx(
        math.degrees(inputs[-1]), abs=0.5
    )
