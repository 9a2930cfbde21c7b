"""A live run is the one loop: the tracking watch catches a joint held by a wall while puppeteering, as in play."""

from __future__ import annotations

import math
import warnings

import pytest

from player.backends.registry import open_backend
from player.playback.clock import FakeClock
from player.playback.tracking import TrackingWarning, default_tolerance
from player.puppet import PuppetOptions, PuppetRun, ScriptedInput, parse_rig
from player.robot import load_robot
from tests.playback.test_tracking import WALL_MODEL, WALL_ROBOT

RATE = 100.0


def _rig():
    channels = {
        "swing": {"source": "osc:/swing", "to": [-90, 90], "filter": "none", "on_loss": "hold"},
        "free_turn": {"source": "osc:/turn", "to": [-90, 90], "filter": "none", "on_loss": "hold"},
    }
    return parse_rig({"version": 1, "fade_s": 0.3, "inputs": {"osc": {}}, "channels": channels}, "<test>")


def _perform(tmp_path, policy):
    """Both channels are pushed from 0 to 90 deg over 1.5 s; the wall stops the swing at about 33 deg."""
    (tmp_path / "wall.xml").write_text(WALL_MODEL)
    (tmp_path / "wall.yaml").write_text(WALL_ROBOT.format(policy=policy))
    robot = load_robot(tmp_path / "wall.yaml")
    clock = FakeClock()
    # Raw input in [0, 1] maps to [-90, 90] deg: 0.5 + k / 300 climbs from 0 deg to 90 deg in 1.5 s.
    events = []
    for k in range(151):
        value = 0.5 + 0.5 * k / 150
        events += [(0.5 + k / RATE, "osc:/swing", (value,)), (0.5 + k / RATE, "osc:/turn", (value,))]
    source = ScriptedInput(events, clock.now, name="osc")
    with open_backend(robot, "sim", dt=1.0 / RATE) as backend:
        run = PuppetRun(_rig(), robot, backend, clock, [source], PuppetOptions(rate=RATE, duration=3.5))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            summary = run.run()
    reports = [w.message for w in caught if isinstance(w.message, TrackingWarning)]
    return robot, run, summary, reports


def test_a_joint_held_by_a_wall_trips_the_tracking_watch_while_puppeteering(tmp_path):
    robot, run, summary, reports = _perform(tmp_path, "warn")
    assert [event.joint for event in summary.tracking_events] == ["swing"]
    assert len(reports) == 1 and reports[0].event.joint == "swing"
    assert not summary.tracking_stop and not summary.stopped
    # What the watch saw is in the log: the swing trailed its command by more than its tolerance, measured.
    tel = run.telemetry
    swing = robot.joint_names.index("swing")
    trail = [c[swing] - m[swing] for c, m in zip(tel.commands, tel.measured, strict=True)]
    assert max(trail) > default_tolerance(robot.joint("swing"))
    assert math.degrees(max(m[swing] for m in tel.measured)) < 40  # the wall held it
    # The free joint followed its input to 90 deg: the run went on to its duration.
    turn = robot.joint_names.index("free_turn")
    assert math.degrees(tel.measured[-1][turn]) == pytest.approx(90, abs=2)
    assert tel.times[-1] >= 3.5


def test_on_tracking_error_stop_ends_a_live_run_with_the_smooth_stop(tmp_path):
    robot, run, summary, reports = _perform(tmp_path, "stop")
    assert summary.tracking_stop and len(reports) == 1
    tel = run.telemetry
    assert tel.times[-1] < 3.0  # stopped well before the duration
    turn = robot.joint_names.index("free_turn")
    command = [c[turn] for c in tel.commands]
    dt = 1.0 / RATE
    accel = [(a - 2 * b + c) / dt**2 for a, b, c in zip(command, command[1:], command[2:], strict=False)]
    assert max(map(abs, accel)) <= robot.joint("free_turn").acceleration_limit * (1 + 1e-6)
    assert abs(command[-1] - command[-2]) < 1e-9  # at rest at the end
