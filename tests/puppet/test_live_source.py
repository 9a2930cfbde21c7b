"""The live loop, deterministic: a fake clock, a scripted input and a first-order servo double."""

import math

import pytest

from player.animation import load_animation
from player.errors import PlayerWarning
from player.playback.clock import FakeClock
from player.playback.motion import build_motion
from player.playback.telemetry import Telemetry
from player.puppet import ClipDeck, PuppetOptions, PuppetRun, ScriptedInput, parse_rig
from tests.conftest import LagServo, make_robot

DT = 0.01

CLIP = """\
version: 1
units: deg
tracks:
  j0: {keys: [[0, 10], [4, 10]]}
  j1: {keys: [[0, 0], [2, 20], [4, 0]]}
  j2: {keys: [[0, -5], [4, 5]]}
"""


def rig(**j0):
    channels = {
        "j0": {"source": "osc:/a", "to": [-45, 45], "filter": "none", "on_loss": "clip", **j0},
        "j1": {"source": "osc:/b", "to": [-10, 10], "mode": "add", "filter": "none"},
    }
    return parse_rig({"version": 1, "fade_s": 0.5, "inputs": {"osc": {}}, "channels": channels}, "<test>")


def run(
    events, *, duration=4.0, clip=True, fast_robot=False, tmp_path=None, live_joints=None, log=None, **j0
):
    robot = make_robot(3, vel_deg=1e5, acc_deg=1e7) if fast_robot else make_robot(3)
    clock = FakeClock()
    deck = None
    if clip:
        assert tmp_path is not None
        path = tmp_path / "clip.yaml"
        path.write_text(CLIP)
        other = tmp_path / "other.yaml"
        other.write_text(CLIP.replace("[[0, 10], [4, 10]]", "[[0, -30], [4, -30]]"))
        deck = ClipDeck(
            {
                "clip": build_motion(load_animation(path), robot, 100).motion,
                "other": build_motion(load_animation(other), robot, 100).motion,
            },
            robot,
            DT,
        )
        deck.play("clip", 0.0)
    backend = LagServo(robot, DT, initial=[0.0, 0.0, 0.0])
    source = ScriptedInput(events, clock.now, name="osc")
    loop = PuppetRun(
        rig(**j0),
        robot,
        backend,
        clock,
        [source],
        PuppetOptions(rate=100, duration=duration),
        deck=deck,
        log=log,
        live_joints=live_joints,
    )
    summary = loop.run()
    return loop, summary, backend


def live_start(loop):
    return loop.telemetry.times.index(0.0)


def commands(loop, j):
    return [c[j] for c in loop.telemetry.commands]


def stream(address, value, t0, t1, rate=100.0):
    """Messages every 1/rate s from t0 to t1 (clock time); value may be a function of time."""
    n = int(round((t1 - t0) * rate))
    return [
        (t0 + k / rate, address, (value(t0 + k / rate) if callable(value) else value,)) for k in range(n + 1)
    ]


def test_override_follows_input_and_add_offsets_the_clip(tmp_path):
    events = stream("osc:/a", 0.5, 0.0, 5.0) + stream("osc:/b", 1.0, 0.0, 5.0)
    loop, summary, _ = run(events, tmp_path=tmp_path)
    k = loop.telemetry.times.index(pytest.approx(2.0))
    q = loop.telemetry.commands[k]
    assert math.degrees(q[0]) == pytest.approx(22.5, abs=1e-6)  # override: 0.5 of [-45, 45]
    assert math.degrees(q[1]) == pytest.approx(20 + 10, abs=1e-6)  # add: clip 20 deg + 10 deg
    assert math.degrees(q[2]) == pytest.approx(0.0, abs=1e-6)  # no channel: the clip
    assert {c.joint: c.state for c in summary.channels} == {"j0": "live", "j1": "live"}
    assert summary.clamps == {}


def test_input_loss_goes_back_to_the_clip_and_return_comes_back(tmp_path):
    # Input from 0 to 1.5 s, then a gap, then again from 2.5 s.
    # (Clock time runs ahead of live time by the soft start, a few ticks here.)
    events = stream("osc:/a", 0.5, 0.0, 1.5) + stream("osc:/a", 0.5, 3.5, 6.0)
    loop, summary, _ = run(events, duration=5.0, tmp_path=tmp_path)
    times = loop.telemetry.times
    q0 = commands(loop, 0)
    at = {t: q0[times.index(pytest.approx(t))] for t in (1.2, 3.0, 4.9)}
    assert math.degrees(at[1.2]) == pytest.approx(22.5, abs=1e-6)
    assert math.degrees(at[3.0]) == pytest.approx(10.0, abs=1e-6)  # lost: back on the clip
    assert math.degrees(at[4.9]) == pytest.approx(22.5, abs=1e-6)  # returned
    (j0,) = [c for c in summary.channels if c.joint == "j0"]
    assert j0.losses == 1


@pytest.mark.parametrize("on_loss", ["hold", "home"])
def test_on_loss_hold_and_home(tmp_path, on_loss):
    events = stream("osc:/a", -0.5, 0.0, 1.0)
    loop, _, _ = run(events, tmp_path=tmp_path, on_loss=on_loss)
    q0 = commands(loop, 0)
    end = q0[loop.telemetry.times.index(pytest.approx(3.0))]
    assert math.degrees(end) == pytest.approx(-22.5 if on_loss == "hold" else 0.0, abs=1e-6)


def _velocity_jumps(values):
    v = [(b - a) / DT for a, b in zip(values, values[1:], strict=False)]
    return [abs(b - a) for a, b in zip(v, v[1:], strict=False)]


def test_velocity_is_continuous_at_every_switch(tmp_path):
    # A smooth live signal, switched in and out by loss, by /player/live and by clip switches.
    def wave(t):
        return 0.6 * math.sin(2 * math.pi * 0.3 * t)

    events = (
        stream("osc:/a", wave, 0.0, 1.0)
        + stream("osc:/a", wave, 1.6, 6.0)
        + [(2.5, "osc:/player/live", ("j0", 0)), (3.2, "osc:/player/live", ("j0", 1))]
        + [(4.0, "osc:/player/clip", ("other",)), (4.2, "osc:/player/clip", ("clip",))]
        + [(4.6, "osc:/player/clip", ("stop",))]
    )
    loop, summary, _ = run(events, duration=5.5, fast_robot=True, tmp_path=tmp_path)
    assert summary.clamps == {}
    assert summary.controls == 5
    start = live_start(loop)
    for j in range(3):
        q = commands(loop, j)[start:]
        jumps = _velocity_jumps(q)
        # A hard switch between these sources (up to 40 deg apart) jumps by 10-70 rad/s in one tick. A
        # transition only changes the acceleration at its start (to a0, |a0| <= (8 |v0| t1 + 20 |x0|) / t1^2,
        # about 110 rad/s^2 at most here), so velocity changes by at most about 1.1 rad/s per tick.
        assert max(jumps) < 1.5, (j, max(jumps))
    assert summary.transitions >= 3 + 6


def test_transition_does_not_overshoot_the_new_source(tmp_path):
    # Clip holds j0 at 10 deg; live jumps to 36 deg (0.8): the output rises monotonically to it.
    events = stream("osc:/a", 0.8, 1.0, 4.0)
    loop, _, _ = run(events, fast_robot=True, tmp_path=tmp_path)
    q = [math.degrees(x) for x in commands(loop, 0)[live_start(loop) :]]
    rising = q[int(1.0 / DT) : int(3.0 / DT)]
    assert all(b >= a - 1e-9 for a, b in zip(rising, rising[1:], strict=False))
    assert max(q) <= 36.0 + 1e-9
    assert rising[-1] == pytest.approx(36.0, abs=1e-9)


def test_unknown_addresses_and_controls_are_ignored_and_counted(tmp_path):
    events = [
        (0.5, "osc:/nobody", (1.0,)),
        (0.6, "osc:/player/clip", ("no_such_clip",)),
        (0.7, "osc:/player/jump", (1,)),
        (0.8, "osc:/a", ("not a number",)),
        (0.9, "osc:/player/fade", (0.2,)),
    ]
    with pytest.warns(PlayerWarning, match="unknown clip 'no_such_clip'"):
        loop, summary, _ = run(events, duration=1.0, tmp_path=tmp_path)
    assert summary.ignored == {"osc": 3}
    assert summary.controls == 1
    assert loop.layers.fade_s == pytest.approx(0.2)
    (j0,) = [c for c in summary.channels if c.joint == "j0"]
    assert (j0.received, j0.rejected) == (0, 1)


def test_duration_ends_with_a_smooth_stop_at_rest(tmp_path):
    events = stream("osc:/a", lambda t: math.sin(3 * t), 0.0, 10.0)
    loop, summary, backend = run(events, duration=2.0, tmp_path=tmp_path)
    times = loop.telemetry.times
    assert summary.live_ticks == int(round(2.0 / DT)) + 1
    assert times[-1] > 2.0
    last = backend.sent[-3:]
    assert all(a == pytest.approx(b, abs=1e-12) for a, b in zip(last[-1], last[-2], strict=True))
    assert not summary.stopped


def test_runs_are_deterministic(tmp_path):
    events = stream("osc:/a", lambda t: math.sin(5 * t), 0.0, 3.0) + stream("osc:/b", 0.3, 0.5, 2.0)
    a, _, _ = run(events, duration=3.0, tmp_path=tmp_path)
    b, _, _ = run(events, duration=3.0, tmp_path=tmp_path)
    assert a.telemetry.commands == b.telemetry.commands


def test_record_channels_leave_the_others_on_the_clip(tmp_path):
    events = stream("osc:/a", 0.5, 0.0, 3.0) + stream("osc:/b", 1.0, 0.0, 3.0)
    loop, summary, _ = run(events, duration=2.0, tmp_path=tmp_path, live_joints=["j0"])
    q = loop.telemetry.commands[loop.telemetry.times.index(pytest.approx(1.5))]
    assert math.degrees(q[0]) == pytest.approx(22.5, abs=1e-6)
    clip = load_animation(tmp_path / "clip.yaml").tracks["j1"]
    assert q[1] == pytest.approx(clip.position_rad(1.5), abs=1e-9)  # the clip alone (no +10 deg offset)
    assert {c.joint: c.state for c in summary.channels}["j1"] == "clip"


def test_log_csv_columns(tmp_path):
    path = tmp_path / "live.csv"
    events = stream("osc:/a", 0.5, 0.0, 2.0)
    robot_names = ("j0", "j1", "j2")
    loop, _, _ = run(
        events, duration=1.0, tmp_path=tmp_path, log=Telemetry(robot_names, path, keep_rows=True, live=True)
    )
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["t", "wall_s", "lateness_s"]
    assert header[3:6] == ["j0.input", "j0.command", "j0.measured"]
    row = dict(zip(header, lines[live_start(loop) + 50].split(","), strict=True))
    assert math.degrees(float(row["j0.input"])) == pytest.approx(22.5)
    assert row["j2.input"] == ""  # no channel
    assert row["j1.input"] == ""  # a channel without input yet
    assert float(row["wall_s"]) > 1.6e9
    assert len(lines) == 1 + len(loop.telemetry.times)


@pytest.mark.parametrize("value", [math.nan, True, False, 0.5, 2, "1", math.inf])
def test_live_switch_takes_0_or_1_only(tmp_path, value):
    """`/player/live j0 NaN` and `/player/live j0 T` (True) were taken as on."""
    events = [(0.5, "osc:/player/live", ("j0", 0)), (0.8, "osc:/player/live", ("j0", value))]
    loop, summary, _ = run(events + stream("osc:/a", 0.5, 0.0, 1.5), duration=1.5, tmp_path=tmp_path)
    assert summary.controls == 1 and summary.ignored == {"osc": 1}
    assert loop.channels[0].state == "clip"  # still off


@pytest.mark.parametrize("seconds", [9.2e18, math.inf, math.nan, 61.0, 0.0, -1.0, True])
def test_fade_out_of_bounds_is_refused(tmp_path, seconds):
    loop, summary, _ = run([(0.5, "osc:/player/fade", (seconds,))], duration=1.0, tmp_path=tmp_path)
    assert summary.controls == 0 and summary.ignored == {"osc": 1}
    assert loop.layers.fade_s == 0.5


def test_unknown_clip_is_counted_and_warned_once_per_name_with_the_clip_names(tmp_path):
    """Issue 20, defect 7: an unknown /player/clip NAME was silently ignored."""
    events = [(0.5 + 0.01 * k, "osc:/player/clip", ("nope" if k % 2 else "nada",)) for k in range(6)]
    with pytest.warns(PlayerWarning) as caught:
        _, summary, _ = run(events, duration=1.0, tmp_path=tmp_path)
    shown = [str(w.message) for w in caught if issubclass(w.category, PlayerWarning)]
    assert shown == [
        "/player/clip: unknown clip 'nada'; the clips are: clip, other, stop",
        "/player/clip: unknown clip 'nope'; the clips are: clip, other, stop",
    ]
    assert summary.unknown_clips == {"nada": 3, "nope": 3}
    assert summary.ignored == {"osc": 6} and summary.controls == 0


def test_unknown_clip_names_are_bounded(tmp_path):
    from player.puppet.live_source import MAX_CLIP_WARNINGS

    events = [(0.5 + 0.001 * k, "osc:/player/clip", (f"c{k}",)) for k in range(3 * MAX_CLIP_WARNINGS)]
    with pytest.warns(PlayerWarning) as caught:
        _, summary, _ = run(events, duration=1.0, tmp_path=tmp_path, clip=True)
    assert len(caught) == MAX_CLIP_WARNINGS
    assert len(summary.unknown_clips) == MAX_CLIP_WARNINGS + 1
    assert summary.unknown_clips["..."] == 2 * MAX_CLIP_WARNINGS


class SlowHost(FakeClock):
    """Every tick's work takes 1.6 periods: more than half the deadlines are missed (as in play's test)."""

    def sleep_until(self, deadline):
        super().sleep_until(deadline)
        self.advance(0.016)


def test_a_rate_the_host_cannot_keep_is_an_overrun_by_plays_rule(tmp_path):
    """Issue 22.7: puppet exited 0 with 58 % of its ticks missed, where play exits 1."""
    robot = make_robot(3)
    clock = SlowHost()
    loop = PuppetRun(
        rig(),
        robot,
        LagServo(robot, DT),
        clock,
        [ScriptedInput([], clock.now, name="osc")],
        PuppetOptions(duration=6),
    )
    with pytest.warns(PlayerWarning, match="falling behind"):
        summary = loop.run()
    assert summary.missed_ticks > 0.4 * (summary.ticks + summary.missed_ticks)
    # The oracle, by hand: every second of deadlines had more than 25 % missed, so each one judged from the
    # third on counts (play's rule: 3 s for the first overrun, then 1 s each).
    judged = (summary.ticks + summary.missed_ticks) // round(1 / DT)
    assert judged >= 5 and summary.overrun_s == judged
    _, kept, _ = run([], duration=2.0, tmp_path=tmp_path)
    assert kept.overrun_s == 0


def test_cli_puppet_exits_1_when_the_rate_is_not_kept(tmp_path, monkeypatch, capsys):
    import socket

    import player.playback.clock
    from player.cli import main

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = tmp_path / "rig.yaml"
    path.write_text(
        f"version: 1\ninputs: {{osc: {{port: {port}}}}}\nchannels:\n  elbow: {{source: osc:/a, to: [0, 90]}}\n"
    )
    monkeypatch.setattr(player.playback.clock, "MonotonicClock", SlowHost)
    assert main(["puppet", str(path), "--duration", "5", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "player puppet: error: the loop could not keep 100 Hz for" in err and "lower --rate" in err
