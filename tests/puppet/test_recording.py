"""Recording a live pass: journaled, reduced, replayable with `player play`, recoverable after a crash."""

import math
from pathlib import Path

import pytest

from player.animation import load_animation
from player.cli import main
from player.playback.clock import FakeClock
from player.puppet import PuppetOptions, PuppetRun, ScriptedInput, parse_rig
from player.puppet.recorder import TakeRecorder
from player.robot import load_robot
from player.teach.journal import journal_path_for

DT = 0.01


def performance(clock, hz=0.4):
    def value(t):  # a performer's gesture: from rest, swinging, in [0.1, 0.9]
        return 0.5 - 0.4 * math.cos(2 * math.pi * hz * t)

    return ScriptedInput(
        [(k * DT, "osc:/arm/elbow", (value(k * DT),)) for k in range(500)], clock.now, name="osc"
    )


RIG = {
    "version": 1,
    "inputs": {"osc": {}},
    "channels": {
        "elbow": {
            "source": "osc:/arm/elbow",
            "range": [0, 1],
            "to": [30, 120],
            "filter": {"type": "one-euro", "spring_ms": 20},
        }
    },
}


def record(tmp_path, duration=4.0, rig=RIG, hz=0.4):
    from player.backends.registry import create_backend

    robot = load_robot()
    clock = FakeClock()
    out = tmp_path / "take.yaml"
    recorder = TakeRecorder(out, robot, ["elbow"], 100.0, clock=clock)
    with create_backend("sim", robot, dt=DT) as backend:
        loop = PuppetRun(
            parse_rig(rig, "<test>"),
            robot,
            backend,
            clock,
            [performance(clock, hz)],
            PuppetOptions(duration=duration),
            recorder=recorder,
        )
        summary = loop.run()
    return loop, summary, recorder, out


def test_recorded_pass_replays_with_player_play(tmp_path):
    loop, summary, recorder, out = record(tmp_path)
    assert journal_path_for(out).exists()  # crash-safe until the take is written
    take = recorder.finish()
    assert take is not None and take.violations == 0
    assert not journal_path_for(out).exists()
    assert (tmp_path / "take.raw.csv").exists()
    animation = load_animation(out)
    assert list(animation.tracks) == ["elbow"]
    # The keys stay within the tolerance of what was commanded on every live tick.
    tel = loop.telemetry
    track = animation.tracks["elbow"]
    live = [(t, c[2]) for t, c in zip(tel.times, tel.commands, strict=True) if 0 <= t <= 4.0]
    worst = max(abs(math.degrees(track.position_rad(t) - q)) for t, q in live)
    assert worst <= take.tolerance_deg + 1e-6
    # And `player play` takes it as it is: no limit violation, no --clamp.
    log = tmp_path / "replay.csv"
    assert main(["play", str(out), "--fast", "--quiet", "--log", str(log)]) == 0
    assert len(log.read_text().splitlines()) > 400


def test_interrupted_recording_is_recovered(tmp_path, capsys):
    _, _, recorder, out = record(tmp_path, duration=1.0)
    recorder.journal.close()  # as a crash would leave it: journal on disk, no take
    assert not out.exists()
    assert main(["puppet", "--recover", str(journal_path_for(out)), "--record", str(out)]) == 0
    assert "take written" in capsys.readouterr().out
    assert load_animation(out).duration == pytest.approx(1.0, abs=0.02)


def test_journal_in_the_way_is_bad_input(tmp_path):
    out = tmp_path / "take.yaml"
    journal_path_for(out).write_text("{}\n")
    from player.errors import InputError

    with pytest.raises(InputError, match="unfinished take"):
        TakeRecorder(out, load_robot(), ["elbow"], 100.0)


def test_layered_recording_keeps_the_clips_other_tracks(tmp_path):
    from pathlib import Path

    from player.puppet.recorder import merge_clip

    _, _, recorder, out = record(tmp_path, duration=1.0)
    recorder.finish()
    wave = load_animation(Path(__file__).resolve().parents[2] / "configs" / "animations" / "wave.yaml")
    recorded = load_animation(out).tracks["elbow"]
    merge_clip(out, wave, ["elbow"])
    merged = load_animation(out)
    assert set(merged.tracks) == set(wave.tracks)
    assert merged.tracks["shoulder"].position_rad(2.0) == pytest.approx(
        wave.tracks["shoulder"].position_rad(2.0)
    )
    assert merged.tracks["elbow"].position_rad(0.5) == pytest.approx(recorded.position_rad(0.5))


def test_a_journal_and_a_log_that_fill_the_disk_end_themselves_not_the_pass(
    tmp_path, monkeypatch, full_disk_logs
):
    """Issue 22.5: the run goes on (every tick of the duration), each failure is reported once."""
    import builtins
    import warnings

    from player.backends.registry import create_backend
    from player.errors import PlayerWarning
    from player.playback.telemetry import Telemetry
    from player.teach import journal as journal_module
    from player.teach.journal import read_journal
    from tests.conftest import FullDisk

    monkeypatch.setattr(
        journal_module,
        "open",
        lambda path, mode, **kw: FullDisk(builtins.open(path, mode, **kw), 40),
        raising=False,
    )
    made = full_disk_logs(writes=2)
    robot = load_robot()
    clock = FakeClock()
    out = tmp_path / "take.yaml"
    recorder = TakeRecorder(out, robot, ["elbow"], 100.0, clock=clock)
    log = Telemetry(robot.joint_names, tmp_path / "live.csv", live=True)
    with warnings.catch_warnings(record=True) as caught, create_backend("sim", robot, dt=DT) as backend:
        warnings.simplefilter("always")
        loop = PuppetRun(
            parse_rig(RIG, "<test>"),
            robot,
            backend,
            clock,
            [performance(clock)],
            PuppetOptions(duration=3.0),
            log=log,
            recorder=recorder,
        )
        summary = loop.run()
    told = [
        str(w.message)
        for w in caught
        if issubclass(w.category, PlayerWarning) and "No space" in str(w.message)
    ]
    assert len(told) == 2, told  # one for the journal, one for the log
    assert summary.ticks >= 300 and not summary.stopped  # the pass went on to its end
    assert recorder.failure == "No space left on device" and log.log_failure == "No space left on device"
    assert made[0].failures == 1
    assert recorder.finish() is None and not out.exists()
    assert 0 < len(read_journal(journal_path_for(out)).samples) < 40  # kept for --recover


def test_a_recovered_take_gets_the_normal_ends_limit_check_and_tightening(tmp_path, capsys):
    """Issue 22.8: a take recovered with --recover failed `check` where the normal end of the same pass passed."""
    import shutil

    unfiltered = {**RIG, "channels": {"elbow": {**RIG["channels"]["elbow"], "filter": "none"}}}
    _, _, recorder, out = record(tmp_path, rig=unfiltered, hz=0.6)
    recorder.journal.close()  # a crash: the journal is on disk
    crashed = tmp_path / "crashed.journal"
    shutil.copy(journal_path_for(out), crashed)
    normal = recorder.finish()  # the oracle: what the normal end of this very pass writes
    assert normal is not None and normal.violations == 0
    recovered = tmp_path / "recovered.yaml"
    assert main(["puppet", "--recover", str(crashed), "--record", str(recovered)]) == 0
    said = capsys.readouterr().out
    # It says what the normal end did: tightened only if that had to (keys now keep the rates, so it seldom does).
    assert ("tightened from 0.3 deg to pass the limit check" in said) == (normal.tolerance_deg < 0.3)
    assert "still breaks" not in said
    assert not crashed.exists()
    # The same keys as the normal end's take (the header comment names each one's own raw file).
    assert recovered.read_text().replace("recovered.raw.csv", "take.raw.csv") == out.read_text()
    assert main(["check", str(recovered)]) == 0


def test_recovering_for_another_robot_is_bad_input(tmp_path, capsys):
    _, _, recorder, out = record(tmp_path, duration=0.5)
    recorder.journal.close()
    robot = tmp_path / "other.yaml"
    robot.write_text(Path(load_robot().source).read_text().replace("elbow", "knee"))
    journal = str(journal_path_for(out))
    assert (
        main(["puppet", "--recover", journal, "--record", str(tmp_path / "t.yaml"), "--robot", str(robot)])
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--robot: recorded for robot" in err and "lacks elbow" in err


class BusyClock(FakeClock):
    """A fake clock on a busy machine: some ticks start late (a third by up to 0.6 of a tick, now and then a
    stall of 2.5 ticks, so ticks are missed), deterministically."""

    def __init__(self, seed: int = 0) -> None:
        import random

        super().__init__()
        self._random = random.Random(seed)

    def sleep_until(self, deadline: float) -> None:
        super().sleep_until(deadline)
        roll = self._random.random()
        if roll < 0.02:
            self.advance(2.5 * DT)
        elif roll < 0.33:
            self.advance(self._random.uniform(0.0, 0.6) * DT)


#: A performer who slams the fader end to end: the safety filter holds the elbow at its speed and acceleration
#: limits, so the commands are bang-bang at the limits, the hardest case for a reduced curve.
SLAM = {
    **RIG,
    "channels": {"elbow": {"source": "osc:/arm/elbow", "range": [0, 1], "to": [30, 120], "filter": "none"}},
}


def slams(clock, seconds=4.0):
    return ScriptedInput(
        [(k * DT, "osc:/arm/elbow", (1.0 if (k // 100) % 2 else 0.0,)) for k in range(int(seconds / DT))],
        clock.now,
        name="osc",
    )


@pytest.mark.parametrize("clock_kind", ["idle", "busy"])
def test_a_pass_at_the_limits_replays_without_clamp_also_from_a_busy_machine(tmp_path, capsys, clock_kind):
    from player.backends.registry import create_backend
    from player.teach.journal import read_journal

    robot = load_robot()
    clock = FakeClock() if clock_kind == "idle" else BusyClock(seed=3)
    out = tmp_path / "take.yaml"
    recorder = TakeRecorder(out, robot, ["elbow"], 100.0, clock=clock)
    with create_backend("sim", robot, dt=DT) as backend:
        loop = PuppetRun(
            parse_rig(SLAM, "<test>"), robot, backend, clock, [slams(clock)], PuppetOptions(duration=4.0),
            recorder=recorder,
        )  # fmt: skip
        summary = loop.run()
    if clock_kind == "busy":
        assert summary.missed_ticks > 0 and summary.late_ticks > 0  # the machine really was busy
    assert sum(summary.clamps.values()) > 20  # and the commands really ran into the limits
    recorder.journal.close()
    times = [s.t for s in read_journal(recorder.journal.path).samples]
    steps = {round((b - a) / DT, 9) for a, b in zip(times, times[1:], strict=False)}
    assert steps == {1.0}  # one command a tick, one tick apart: not when ticks ran, nor with the missed ones
    take = recorder.finish()
    assert take is not None and take.violations == 0
    capsys.readouterr()
    assert main(["play", str(out), "--fast", "--quiet"]) == 0, capsys.readouterr().err  # no --clamp
    assert main(["check", str(out)]) == 0
