"""The tracking watch: a joint blocked by a wall is reported (warn goes on, stop stops smoothly, exit 1); a fast
clean move that trails its command by lag x speed is not."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from player.cli import main
from player.playback.clock import FakeClock
from player.playback.loop import Playback
from player.playback.options import PlaybackOptions
from player.playback.telemetry import Telemetry
from player.playback.tracking import (
    DEFAULT_LAG_S,
    MARGIN_RAD,
    TrackingWarning,
    TrackingWatch,
    default_tolerance,
)
from player.robot import load_robot
from tests.conftest import LagServo, make_robot

# A link swinging about z (no gravity on it) towards a wall at 40 degrees; a second, free joint beside it.
WALL_X, WALL_Y = 0.15 * math.cos(math.radians(40)), 0.15 * math.sin(math.radians(40))
WALL_MODEL = f"""
<mujoco model="wall">
  <compiler angle="degree"/>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="wall" type="box" size="0.04 0.005 0.05" pos="{WALL_X} {WALL_Y} 0" euler="0 0 40"/>
    <body name="base" pos="0 0 0">
      <body name="link">
        <joint name="swing" type="hinge" axis="0 0 1" range="-170 170" damping="0.3" armature="0.002"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.01" mass="0.05"/>
      </body>
    </body>
    <body name="other" pos="1 0 0">
      <joint name="free_turn" type="hinge" axis="0 0 1" range="-170 170" damping="0.3" armature="0.002"/>
      <geom type="box" size="0.02 0.02 0.02" mass="0.05" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <position name="swing" joint="swing" kp="10" forcerange="-1.5 1.5"/>
    <position name="free_turn" joint="free_turn" kp="10" forcerange="-1.5 1.5"/>
  </actuator>
</mujoco>
"""

WALL_ROBOT = """\
version: 1
name: wall
model: wall.xml
units: deg
on_tracking_error: {policy}
tracking_time_ms: 250
joints:
  swing:
    limits: {{lower: -150, upper: 150, velocity: 180, acceleration: 1000}}
    lag_s: 0.03
  free_turn:
    limits: {{lower: -150, upper: 150, velocity: 180, acceleration: 1000}}
    lag_s: 0.03
"""

# Both joints swing 0 -> 90 deg: the first meets the wall at about 33 deg, the second goes all the way.
SWING = """\
version: 1
units: deg
tracks:
  swing:
    keys: [[0, 0], [1.5, 90], [3, 90]]
  free_turn:
    keys: [[0, 0], [1.5, 90], [3, 90]]
"""


def _wall(tmp_path, policy="warn"):
    (tmp_path / "wall.xml").write_text(WALL_MODEL)
    (tmp_path / "wall.yaml").write_text(WALL_ROBOT.format(policy=policy))
    (tmp_path / "swing.yaml").write_text(SWING)
    return str(tmp_path / "wall.yaml"), str(tmp_path / "swing.yaml")


def test_a_joint_blocked_by_a_wall_is_reported_once_and_warn_goes_on(tmp_path, capsys):
    robot, anim = _wall(tmp_path)
    log = str(tmp_path / "run.csv")
    assert main(["play", anim, "--robot", robot, "--fast", "--log", log]) == 0
    captured = capsys.readouterr()
    reports = [line for line in captured.err.splitlines() if "tracking:" in line]
    assert len(reports) == 1 and "swing is" in reports[0] and "behind its command" in reports[0], captured.err
    assert "going on" in reports[0]
    assert "finished" in captured.out and "tracking: swing" in captured.out  # the summary says it too
    data = np.genfromtxt(log, delimiter=",", names=True)
    # The run went on to the end: the free joint reached 90 deg; the blocked one trailed by tens of degrees.
    assert math.degrees(data["free_turnmeasured"][-1]) == pytest.approx(90, abs=1)
    trail = np.degrees(data["swingcommand"] - data["swingmeasured"])
    assert trail.max() > 40 and math.degrees(data["swingmeasured"].max()) < 40
    # Reported at the moment: the time it names is tracking_time after the joint first left its tolerance.
    reported_t = float(reports[0].split("at t = ")[1].split(" s")[0])
    tolerance = math.degrees(default_tolerance(load_robot(robot).joint("swing")))
    assert 0.25 <= reported_t - data["t"][np.argmax(trail > tolerance)] <= 0.25 + 0.1


def test_stop_stops_smoothly_and_exits_1(tmp_path, capsys):
    robot, anim = _wall(tmp_path, policy="stop")
    log = str(tmp_path / "run.csv")
    assert main(["play", anim, "--robot", robot, "--fast", "--log", log]) == 1
    captured = capsys.readouterr()
    assert "stopped early by the tracking watch" in captured.out
    assert "player play: error: tracking: swing" in captured.err
    data = np.genfromtxt(log, delimiter=",", names=True)
    assert data["t"][-1] < 1.5  # it did not play on to the end
    dt = 0.01
    command = data["free_turncommand"]
    accel = np.diff(command, n=2) / dt**2
    assert np.abs(accel).max() <= math.radians(1000) * (1 + 1e-6)  # decelerated within its limit: smooth
    assert abs(command[-1] - command[-2]) < 1e-9  # and ended at rest
    assert math.degrees(command[-1]) < 85  # short of where the animation was going


def test_the_flag_overrides_the_robot_file(tmp_path, capsys):
    robot, anim = _wall(tmp_path, policy="stop")
    assert main(["play", anim, "--robot", robot, "--fast", "--quiet", "--on-tracking-error", "warn"]) == 0
    robot, anim = _wall(tmp_path, policy="warn")
    assert main(["play", anim, "--robot", robot, "--fast", "--quiet", "--on-tracking-error", "stop"]) == 1


FAST = """\
version: 1
units: deg
tracks:
  base:
    tangents: zero
    keys: [[0, 0], [1.2, 150], [2.4, 0]]
  wrist_roll:
    tangents: zero
    keys: [[0, 0], [1.2, -170], [2.4, 0]]
  elbow:
    tangents: zero
    keys: [[0, 75], [1.2, -60], [2.4, 75]]
"""


def test_a_fast_clean_move_does_not_trip_although_it_trails_by_more_than_the_tolerance(tmp_path):
    """A tight tolerance (4 deg) below lag x speed (about 8 deg): only the delayed comparison keeps it quiet."""
    from player.animation import load_animation
    from player.backends.registry import open_backend
    from player.playback.session import plan, play

    (tmp_path / "fast.yaml").write_text(FAST)
    shipped = load_robot()
    joints = tuple(dataclasses.replace(j, tracking_tolerance=math.radians(4)) for j in shipped.joints)
    robot = dataclasses.replace(shipped, joints=joints, on_tracking_error="stop")
    the_plan = plan(load_animation(tmp_path / "fast.yaml"), robot, PlaybackOptions(rate=100))
    assert the_plan.clean
    telemetry = Telemetry(robot.joint_names, keep_rows=True)
    with open_backend(robot, "sim", dt=0.01) as backend, warnings.catch_warnings():
        warnings.simplefilter("error", TrackingWarning)
        summary = play(the_plan, backend, clock=FakeClock(), telemetry=telemetry)
    assert not summary.tracking_events and not summary.stopped
    command, measured = np.array(telemetry.commands), np.array(telemetry.measured)
    speed = np.abs(np.diff(command, axis=0)).max(axis=0) / 0.01
    naive = np.abs(measured - command).max(axis=0)
    for name in ("base", "wrist_roll", "elbow"):
        k = robot.joint_names.index(name)
        assert speed[k] > 0.8 * robot.joints[k].velocity_limit  # near its speed limit
        assert naive[k] > math.radians(6)  # the undelayed comparison would have tripped


def test_the_watch_on_a_servo_double_compares_with_the_delayed_command():
    """On a first-order servo with its own lag known, the delayed error is far below the undelayed one."""
    robot = make_robot(1, vel_deg=120)
    dt, tau = 0.01, 0.03
    backend = LagServo(robot, dt, tau=tau)
    # Behind a ramp, q[k+1] - q[k] = v dt = alpha (c[k] - q[k]): the reading trails by dt / alpha, of which dt/2
    # is the hold's; the rest is the servo's own lag, what calibrate writes as lag_s.
    lag = dt / backend.alpha - dt / 2
    robot = dataclasses.replace(robot, joints=(dataclasses.replace(robot.joints[0], lag_s=lag),))
    watch = TrackingWatch(robot, dt, [0.0])
    worst_undelayed = 0.0
    speed, ramp_up = math.radians(100), 0.3
    for k in range(200):  # accelerating evenly for 0.3 s, then a ramp at 100 deg/s
        t = k * dt
        command = [speed * (t * t / (2 * ramp_up) if t < ramp_up else t - ramp_up / 2)]
        measured = backend.read().positions
        backend.send(command)
        assert not watch.update(k * dt, command, measured)
        worst_undelayed = max(worst_undelayed, abs(command[0] - measured[0]))
    assert worst_undelayed > math.radians(3)
    assert watch.worst[0] < 0.1 * worst_undelayed


def test_a_stalled_servo_trips_after_tracking_time_and_once():
    robot = dataclasses.replace(make_robot(2), tracking_time_s=0.1)
    dt = 0.01
    watch = TrackingWatch(robot, dt, [0.0, 0.0])
    events = []
    for k in range(100):
        command = [math.radians(50) * min(k * dt, 0.5), 0.0]  # j0 ramps to 25 deg; it never moves
        events += watch.update(k * dt, command, [0.0, 0.0])
    assert len(events) == 1 and events[0].joint == "j0" and events[0].action == "warn"
    event = events[0]
    assert event.duration_s == pytest.approx(0.1)
    assert abs(event.error) > event.tolerance and event.error < 0
    # It left its tolerance when the delayed command passed it, and was reported 0.1 s (10 ticks) later.
    delay = robot.joints[0].lag_s + dt / 2
    crossing = event.tolerance / math.radians(50) + delay
    assert event.t == pytest.approx(crossing + 0.1, abs=dt + 1e-9)
    assert "j0 is" in event.describe() and "deg behind its command" in event.describe()


def test_the_default_tolerance_is_lag_times_speed_plus_a_margin():
    robot = load_robot()
    base = robot.joint("base")
    assert default_tolerance(base) == pytest.approx(0.0441 * base.velocity_limit + MARGIN_RAD)
    uncalibrated = dataclasses.replace(base, lag_s=None)
    assert default_tolerance(uncalibrated) == pytest.approx(DEFAULT_LAG_S * base.velocity_limit + MARGIN_RAD)


def test_a_loop_with_a_blocked_double_warns_through_the_warning_path():
    robot = make_robot(1)
    dt = 0.01

    class Stuck(LagServo):
        def send(self, positions):  # the joint never moves
            self.sent.append(list(positions))

    class Ramp:
        joint_names = ("j0",)
        duration = 1.0

        def positions(self, t):
            return [math.radians(30) * (1 - math.cos(math.pi * min(max(t, 0.0), 1.0)))]  # 0 -> 60 deg, smooth

    playback = Playback(Ramp(), robot, Stuck(robot, dt), FakeClock(), PlaybackOptions(rate=100))
    with pytest.warns(TrackingWarning, match="j0 is") as caught:
        summary = playback.run()
    assert len([w for w in caught if issubclass(w.category, TrackingWarning)]) == 1
    assert summary.tracking_events[0].joint == "j0" and not summary.tracking_stop and not summary.stopped
