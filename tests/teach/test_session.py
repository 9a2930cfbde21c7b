"""Teach sessions with a scripted test double (fake clock), the CLI, recovery, and end to end through the emulator."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from player.animation import load_animation
from player.backends.base import Backend, Capabilities, JointState
from player.errors import BackendError, InputError, NotSupportedError, UnknownNameError
from player.robot import load_robot
from player.teach.journal import journal_path_for, read_journal
from player.teach.session import BUS_LOST_S, TeachSession, raw_path_for, recover

ROBOT = load_robot()


class FakeClock:
    """Monotonic time that only moves when someone sleeps or reads (a ``player.playback.Clock``)."""

    def __init__(self) -> None:
        self.t = 100.0

    def now(self) -> float:
        return self.t

    __call__ = now

    def sleep(self, seconds: float) -> None:
        self.t += max(seconds, 0.0)

    def sleep_until(self, deadline: float) -> None:
        self.t = max(self.t, deadline)


class HandBackend(Backend):
    """Joint i follows ``motion(t)[i]`` (rad) while its torque is off; reads take ``read_s`` of fake time."""

    capabilities = Capabilities(can_go_limp=True)

    def __init__(
        self, clock, motion, read_s=0.001, fail_at=(), slow_at=(), stale_at=(), stall_after_sample=False
    ):
        self.stale_at = set(stale_at)
        self.stall_after_sample = (
            stall_after_sample  # a slow read stalls after the servo sampled (host wake-up)
        )
        self.failed_ticks = 0
        self.last: JointState | None = None
        self.joint_names = ROBOT.joint_names
        self.clock = clock
        self.motion = motion
        self.read_s = read_s
        self.fail_at = set(fail_at)
        self.slow_at = dict(slow_at)
        self.reads = 0
        self.limp: set[str] = set()
        self.t0: float | None = None
        self.sent = 0
        self.compliant: list[str] = []

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def send(self, positions: Sequence[float]) -> None:
        self.sent += 1

    def set_torque(self, enabled: bool, joints: Sequence[str] | None = None) -> None:
        names = set(joints or self.joint_names)
        self.limp = self.limp - names if enabled else self.limp | names
        if self.t0 is None and not enabled:
            self.t0 = self.clock()

    def read(self) -> JointState:
        index = self.reads
        self.reads += 1
        stall = self.slow_at.get(index, 0.0)
        half = 0.5 * (self.read_s + stall)
        before, after = (0.5 * self.read_s, half + 0.5 * stall) if self.stall_after_sample else (half, half)
        self.clock.sleep(before)  # the servo samples its position in the middle of the transaction (or early)
        t = self.clock() - (self.t0 if self.t0 is not None else self.clock())
        self.clock.sleep(after)
        if index in self.fail_at:
            raise BackendError("no reply")
        if index in self.stale_at and self.last is not None:  # like the Dynamixel backend: last good state
            self.failed_ticks += 1
            return self.last._replace(stale=True)
        target = self.motion(t)
        positions = tuple(
            target[i] if name in self.limp else ROBOT.home[i] for i, name in enumerate(self.joint_names)
        )
        self.last = JointState(positions, (0.0,) * len(positions))
        return self.last

    def stats(self) -> dict[str, float]:
        return {"failed_ticks": float(self.failed_ticks)}


def _motion(t: float) -> list[float]:
    return [h + 0.4 * math.sin(1.3 * t + i) for i, h in enumerate(ROBOT.home)]


def _session(backend, clock, tmp_path, **options):
    options.setdefault("mode", "continuous")
    return TeachSession(
        backend,
        ROBOT,
        options.pop("joints", None),
        tmp_path / "take.yaml",
        clock=clock,
        **options,
    )


def test_continuous_take_measured_times_reduced_within_tolerance(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion, fail_at={51}, slow_at={121: 0.03})  # read 0: the hold pose
    statuses = []
    session = _session(
        backend, clock, tmp_path, joints=["elbow", "shoulder"], duration_s=3.0, on_status=statuses.append
    )
    result = session.run()
    assert result.stop_reason == "duration"
    assert backend.limp == {"shoulder", "elbow"}  # torque stays off on the taught joints, only those
    files = result.files
    assert files is not None and files.raw_path == raw_path_for(tmp_path / "take.yaml")
    assert not journal_path_for(tmp_path / "take.yaml").exists()  # removed once the take is written
    assert files.samples == len(statuses) and 295 <= files.samples <= 302
    # Flagged: the failed read (50); the stalled read (120, its mid-read time lands 25.5 ms after the previous
    # sample) and the next one (121: the missed deadlines are skipped, a 16 ms gap > 1.5 periods).
    assert files.dropped == 3
    assert files.worst_deviation_deg <= 0.3
    animation = load_animation(tmp_path / "take.yaml")
    assert animation.units == "deg" and set(animation.tracks) == {"shoulder", "elbow"}
    raw = np.genfromtxt(files.raw_path, delimiter=",", names=True)
    assert raw.dtype.names == ("t_s", "shoulder_deg", "elbow_deg", "dropped")
    assert np.isnan(raw["shoulder_deg"][50]) and raw["dropped"][50] == 1
    assert np.flatnonzero(raw["dropped"]).tolist() == [50, 120, 121]
    assert (
        raw["dropped"][120] == 1 | 2 and files.uncertain == 1
    )  # the stalled read (late, and its time unsure)
    # Times are measured (mid-read), not scheduled: every read took 1 ms, so each sample sits 0.5 ms after its tick.
    assert raw["t_s"][1] == pytest.approx(0.0105, abs=1e-9)
    ok = np.isfinite(raw["elbow_deg"])
    truth = np.degrees([_motion(t)[2] for t in raw["t_s"][ok]])
    np.testing.assert_allclose(raw["elbow_deg"][ok], truth, atol=1e-9)  # the hand's path at the measured time
    track = animation.tracks["elbow"]
    replay = np.array([track.position_rad(t) for t in raw["t_s"][ok]])
    assert np.abs(np.degrees(replay) - truth).max() <= 0.3 + 1e-9
    assert len(track.curve.keys) < 0.2 * ok.sum()


def test_a_read_that_stalled_is_kept_raw_but_not_fitted(tmp_path):
    """A host that wakes late after the servo answered stamps the sample late: fitted, it would read as a jerk."""
    clock = FakeClock()
    stalls = {k: 0.03 for k in range(40, 260, 20)}  # 30 ms stalls after the sample, on 11 reads
    backend = HandBackend(clock, _motion, slow_at=stalls, stall_after_sample=True)
    files = _session(backend, clock, tmp_path, joints=["elbow"], duration_s=3.0).run().files
    raw = np.genfromtxt(files.raw_path, delimiter=",", names=True)
    stalled = (raw["dropped"].astype(int) & 2) == 2
    assert files.uncertain == stalled.sum() == len(stalls)
    truth = np.degrees([_motion(t)[2] for t in raw["t_s"]])
    # The stalled samples are kept as read: their stamps are late by half the stall, 15 ms (0.45 deg at speed).
    late_by = np.abs(raw["elbow_deg"] - truth)[stalled]
    assert late_by.max() > 0.35
    track = load_animation(tmp_path / "take.yaml").tracks["elbow"]
    replay = np.degrees([track.position_rad(t) for t in raw["t_s"]])
    assert np.abs(replay - raw["elbow_deg"])[~stalled].max() <= 0.3 + 1e-9
    assert np.abs(replay - truth).max() <= 0.3 + 1e-9
    # ...and as smooth as the hand: fitting the late stamps within 0.3 deg would bend it hard around each.
    fine = np.arange(0.0, raw["t_s"][-1], 0.002)
    accel = np.gradient(np.gradient(np.degrees([track.position_rad(t) for t in fine]), fine), fine)
    hand = np.degrees(0.4 * 1.3**2)  # the hand's peak acceleration, deg/s^2
    assert np.abs(accel).max() < 5 * hand, (np.abs(accel).max(), hand)


def test_stale_answers_count_as_dropped_and_a_lost_bus_ends_the_take(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion, stale_at={31, 32}, fail_at=set(range(101, 100_000)))
    result = _session(backend, clock, tmp_path, duration_s=10.0).run()
    assert result.stop_reason == "bus lost"
    raw = np.genfromtxt(result.files.raw_path, delimiter=",", names=True)
    assert np.flatnonzero(np.isnan(raw["base_deg"]))[:2].tolist() == [30, 31]
    assert raw["t_s"][-1] == pytest.approx(0.99 + 1.0, abs=0.02)  # one second of failed reads, then stop
    assert load_animation(tmp_path / "take.yaml").duration == pytest.approx(0.99, abs=0.011)


def test_absolute_deadlines_do_not_drift(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion, read_s=0.004)  # a slow read must not stretch the period
    result = _session(backend, clock, tmp_path, rate_hz=50.0, duration_s=2.0).run()
    contents = np.genfromtxt(result.files.raw_path, delimiter=",", names=True)
    np.testing.assert_allclose(np.diff(contents["t_s"]), 0.02, atol=1e-9)
    assert result.files.dropped == 0


def test_keyframes_with_spacing_headless(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    statuses = []
    session = _session(
        backend, clock, tmp_path, mode="keyframes", spacing_s=0.5, duration_s=2.0, on_status=statuses.append
    )
    result = session.run()
    animation = load_animation(tmp_path / "take.yaml")
    assert set(animation.tracks) == set(ROBOT.joint_names)
    for i, name in enumerate(ROBOT.joint_names):
        keys = animation.tracks[name].curve.keys
        assert [k.t for k in keys] == [0.0, 0.5, 1.0, 1.5, 2.0]
        for key in keys:  # the captured pose is the hand's pose at the capture (within one tick, 10 ms)
            assert math.radians(key.value) == pytest.approx(_motion(key.t)[i], abs=0.4 * 1.3 * 0.011 + 1e-4)
    assert sum(s.event == "key" for s in statuses) == 5 and result.files.raw_path is None


def _scripted_keys(clock, script):
    pending = sorted(script.items())

    def poll(timeout_s: float) -> str | None:
        elapsed = clock() - 100.0
        if pending and pending[0][0] <= elapsed + timeout_s:
            at, key = pending.pop(0)
            clock.t = max(clock.t, 100.0 + at)
            return key
        clock.sleep(timeout_s)
        return None

    return poll


ENTER_UNDO_QUIT = {0.30: "\n", 0.70: "\r", 1.00: "u", 1.20: "\n", 1.21: "\n", 1.50: "x", 1.80: "q"}


def test_keyframes_enter_undo_quit(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    statuses = []
    session = _session(backend, clock, tmp_path, mode="keyframes", on_status=statuses.append)
    result = session.run(_scripted_keys(clock, ENTER_UNDO_QUIT))
    assert result.stop_reason == "q"
    animation = load_animation(tmp_path / "take.yaml")
    captured = [s.elapsed_s for s in statuses if s.event == "key"]
    assert captured[0] == pytest.approx(0.30, abs=0.012) and len(captured) == 4  # one was undone
    for name in ROBOT.joint_names:
        times = animation.tracks[name].curve.times
        # The take starts at its first key (the 0.3 s before the first Enter would replay as stillness), and
        # the keys keep their spacing: 1.2 - 0.3 and 1.21 - 0.3.
        assert times[0] == 0.0 and len(times) == 3
        assert np.diff(times) == pytest.approx([0.90, 0.01], abs=0.012)
        assert times.tolist() == pytest.approx(
            [t - captured[0] for t in (captured[0], *captured[2:])], abs=1e-4
        )
    assert result.files.duration_s == pytest.approx(0.91, abs=0.012)


def test_keep_lead_in_keeps_the_captured_times(tmp_path):
    clock = FakeClock()
    session = _session(HandBackend(clock, _motion), clock, tmp_path, mode="keyframes", keep_lead_in=True)
    session.run(_scripted_keys(clock, ENTER_UNDO_QUIT))
    times = load_animation(tmp_path / "take.yaml").tracks["base"].curve.times
    assert times.tolist() == pytest.approx([0.30, 1.20, 1.21], abs=0.012)


def test_ctrl_c_finishes_the_take(tmp_path):
    clock = FakeClock()
    calls = {"n": 0}

    def motion(t):
        calls["n"] += 1
        if calls["n"] == 80:
            raise KeyboardInterrupt
        return _motion(t)

    result = _session(HandBackend(clock, motion), clock, tmp_path, duration_s=5.0).run()
    assert result.stop_reason == "Ctrl-C"
    assert load_animation(tmp_path / "take.yaml").duration == pytest.approx(0.78, abs=0.02)


def test_crash_keeps_the_journal_and_recover_makes_the_take(tmp_path):
    clock = FakeClock()
    calls = {"n": 0}

    def motion(t):
        calls["n"] += 1
        if calls["n"] == 150:
            raise RuntimeError("the process dies")
        return _motion(t)

    with pytest.raises(RuntimeError):
        _session(HandBackend(clock, motion), clock, tmp_path, duration_s=5.0).run()
    journal = journal_path_for(tmp_path / "take.yaml")
    assert journal.exists() and not (tmp_path / "take.yaml").exists()
    assert len(read_journal(journal).samples) == 148
    files = recover(journal, tmp_path / "take.yaml")
    assert not journal.exists()
    assert files.samples == 148 and files.worst_deviation_deg <= 0.3
    assert load_animation(tmp_path / "take.yaml").duration == pytest.approx(1.47, abs=0.01)


def test_a_journal_in_the_way_is_not_overwritten(tmp_path):
    clock = FakeClock()
    journal = journal_path_for(tmp_path / "take.yaml")
    journal.write_text("precious\n")
    with pytest.raises(InputError, match="recover"):
        _session(HandBackend(clock, _motion), clock, tmp_path, duration_s=1.0).run()
    assert journal.read_text() == "precious\n"


def test_failure_before_capture_leaves_no_journal(tmp_path):
    class NoTorque(HandBackend):
        def set_torque(self, enabled, joints=None):
            raise NotSupportedError("cannot")

    clock = FakeClock()
    with pytest.raises(NotSupportedError):
        _session(NoTorque(clock, _motion), clock, tmp_path, duration_s=1.0).run()
    assert not journal_path_for(tmp_path / "take.yaml").exists()
    with pytest.raises(NotSupportedError, match="compliant"):
        _session(HandBackend(clock, _motion), clock, tmp_path, duration_s=1.0, compliant=True).run()


def test_compliant_uses_the_backend_mode(tmp_path):
    class Compliant(HandBackend):
        capabilities = Capabilities(can_go_limp=True, compliant=True)

        def set_compliant(self, enabled, joints):
            self.compliant = list(joints)
            self.set_torque(False, joints)

    clock = FakeClock()
    backend = Compliant(clock, _motion)
    _session(backend, clock, tmp_path, duration_s=0.5, compliant=True, joints=["base"]).run()
    assert backend.compliant == ["base"]


def test_bad_options():
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    with pytest.raises(UnknownNameError, match="wrist_pitch"):
        TeachSession(backend, ROBOT, ["elbow", "knee"], "x.yaml")
    session = TeachSession(backend, ROBOT, None, "x.yaml", mode="keyframes", duration_s=1.0)
    # The library names its parameters (the CLI maps them to its flags); they are ValueErrors, as in scipy.
    with pytest.raises(ValueError, match="^spacing_s: "):
        session.run()
    with pytest.raises(InputError, match="^duration_s: "):
        TeachSession(backend, ROBOT, None, "x.yaml", mode="continuous").run()
    with pytest.raises(InputError, match="^rate_hz: "):
        TeachSession(backend, ROBOT, None, "x.yaml", rate_hz=0.0)


def test_sim_backend_is_stepped_while_teaching(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    backend.steps_when_sent = True  # as the sim backend says of itself
    _session(backend, clock, tmp_path, duration_s=0.5).run()
    assert backend.sent == backend.reads - 1  # every tick after the first read of the hold pose


# --- the command line ---------------------------------------------------------------------------------------


def test_cli_continuous_on_the_sim_arm(tmp_path, capsys):
    from player.cli import main

    out = tmp_path / "take.yaml"
    code = main(
        [
            "teach",
            "--backend",
            "sim",
            "--continuous",
            "--duration",
            "0.6",
            "--joints",
            "elbow",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "keys kept:" in printed and "worst deviation:" in printed
    assert "torque stays OFF on elbow" in printed
    animation = load_animation(out)
    assert set(animation.tracks) == {"elbow"}
    raw = np.genfromtxt(raw_path_for(out), delimiter=",", names=True)
    # The limp elbow falls under gravity while the others hold: the take shows it moving.
    assert np.ptp(raw["elbow_deg"]) > 1.0


def test_cli_keyframes_on_the_sim_arm_start_at_the_first_key(tmp_path, capsys, monkeypatch):
    import re
    import time
    from contextlib import contextmanager

    import player.cli.teach
    from player.cli import main

    script = [(0.4, "\n"), (0.6, "\n"), (0.9, "\n"), (1.0, "q")]  # seconds after the first poll

    @contextmanager
    def keyboard(enabled):
        start = None

        def poll(timeout_s):
            nonlocal start
            now = time.monotonic()
            start = now if start is None else start
            if script and now - start >= script[0][0]:
                return script.pop(0)[1]
            time.sleep(timeout_s)
            return None

        yield poll

    monkeypatch.setattr("sys.stdin.isatty", lambda: True)
    monkeypatch.setattr(player.cli.teach, "_keyboard", keyboard)
    out = tmp_path / "take.yaml"
    code = main(["teach", "--backend", "sim", "--joints", "elbow", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    captured = [float(t) for t in re.findall(r"^key at ([0-9.]+) s", printed, re.MULTILINE)]
    assert len(captured) == 3 and captured[0] >= 0.35, printed  # the first Enter came 0.4 s in
    times = load_animation(out).tracks["elbow"].curve.times
    assert times[0] == 0.0
    assert times.tolist() == pytest.approx([t - captured[0] for t in captured], abs=2e-3)  # printed to 1 ms
    assert f"last at {times[-1]:.3f} s" in printed


def test_cli_keep_lead_in_is_for_keyframes(tmp_path, capsys):
    from player.cli import main

    argv = ["teach", "--backend", "sim", "--continuous", "--keep-lead-in", "--duration", "1"]
    assert main([*argv, "--out", str(tmp_path / "t.yaml")]) == 2
    err = capsys.readouterr().err
    assert "--keep-lead-in" in err and len(err.strip().splitlines()) == 1


def test_cli_needs_a_terminal_or_a_duration(tmp_path, capsys, monkeypatch):
    import io

    from player.cli import main

    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    assert main(["teach", "--backend", "sim", "--out", str(tmp_path / "t.yaml")]) == 2
    assert "--duration" in capsys.readouterr().err


def test_cli_unknown_joint_lists_the_robots_joints(tmp_path, capsys):
    from player.cli import main

    code = main(
        [
            "teach",
            "--backend",
            "sim",
            "--duration",
            "1",
            "--joints",
            "knee",
            "--out",
            str(tmp_path / "t.yaml"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "unknown joint 'knee'" in err and "wrist_pitch" in err


def test_cli_recover(tmp_path, capsys):
    from player.cli import main
    from player.teach.journal import TakeJournal

    journal_path = tmp_path / "take.yaml.journal"
    with TakeJournal(journal_path, robot="sim_arm", joints=("base",), rate_hz=100.0) as journal:
        for i in range(200):
            journal.append(i / 100, [math.sin(i / 50)])
    with journal_path.open("a") as handle:
        handle.write("[2.0, 0.9")  # torn
    assert main(["teach", "--recover", str(journal_path), "--out", str(tmp_path / "take.yaml")]) == 0
    printed = capsys.readouterr().out
    assert "200 samples" in printed and "keys kept" in printed
    assert not journal_path.exists()
    assert load_animation(tmp_path / "take.yaml").duration == pytest.approx(1.99)


# --- durability: SIGKILL in the middle of a take ------------------------------------------------------------


def test_sigkill_during_a_continuous_take_loses_at_most_half_a_second(tmp_path):
    import json
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "take.yaml"
    journal = journal_path_for(out)
    command = [sys.executable, "-m", "player", "teach", "--backend", "sim", "--continuous", "--rate", "100"]
    command += ["--duration", "30", "--out", str(out)]
    process = subprocess.Popen(
        command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # wait until ~1.5 s of samples are on disk
            if journal.exists() and journal.read_bytes().count(b"\n") > 150:
                break
            assert process.poll() is None, process.communicate()
            time.sleep(0.05)
        time.sleep(0.37)  # land the kill at some arbitrary point between two syncs
        killed_at_unix = time.time()
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
        process.communicate()
    assert process.returncode == -signal.SIGKILL
    assert journal.exists() and not out.exists()
    header = json.loads(journal.read_text().splitlines()[0])
    # The journal's start time is taken just before the take's t0, so this over-estimates the take's length.
    recorded_s = killed_at_unix - header["start_unix_s"]
    files = recover(journal, out)
    lost_s = recorded_s - files.duration_s
    print(f"lost {lost_s:.3f} s of {recorded_s:.3f} s")
    assert 0.0 <= lost_s <= 0.5, lost_s
    animation = load_animation(out)
    assert set(animation.tracks) == set(ROBOT.joint_names)
    assert animation.duration == pytest.approx(files.duration_s, abs=1e-3)
    assert not journal.exists() and raw_path_for(out).exists()


# --- end to end: scripted hand on the emulated bus, teach through the real SDK, replay on the sim arm -------

HAND = """\
version: 1
units: deg
tracks:
  shoulder:
    keys: [[0, 15], [0.8, 45], [1.8, 0], [2.6, 20], [3.5, 20]]
  elbow:
    keys: [[0, 75], [1.0, 40], [2.2, 95], [3.5, 95]]
  wrist_pitch:
    keys: [[0, 90], [0.6, 90], [1.5, 55], [2.5, 80], [3.5, 80]]
"""
TAUGHT = ("shoulder", "elbow", "wrist_pitch")


def _read_log(path):
    import csv

    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def _teach_through_emulator(tmp_path, *options):
    from player.cli import main
    from sim.bus.testing import start_emulator

    hand_path = tmp_path / "hand.yaml"
    hand_path.write_text(HAND)
    out = tmp_path / "take.yaml"
    with start_emulator(hand=hand_path) as emulator:
        argv = ["teach", "--backend", "dynamixel", "--port", emulator.port, "--joints", ",".join(TAUGHT)]
        code = main([*argv, *options, "--out", str(out)])
        assert code == 0
        # Torque stays off on the taught joints after teach has closed the bus; the others still hold.
        torque = {j.name: emulator.register(j.servo.id, "torque_enable") for j in ROBOT.joints}
    assert torque == {name: 0 if name in TAUGHT else 1 for name in ROBOT.joint_names}
    return load_animation(hand_path), out


def _replay(out, tmp_path, *options):
    from player.cli import main

    log = tmp_path / "run.csv"
    assert main(["play", str(out), "--backend", "sim", "--fast", "--quiet", "--log", str(log), *options]) == 0
    return _read_log(log)


def _lag_bounds(name, taught_t, taught_deg):
    """Replay error bounds: the servo follows its setpoint ``lag_s`` late, so the error is about speed x lag.

    lag_s (robot file) is measured on a slow 0.5 Hz sine; a second-order servo lags more through the sharper
    accelerations of a hand motion, so allow twice that, plus 1 degree for gravity sag at the loaded joints, the
    0.3 degree reduction tolerance and the 0.088 degree encoder step.
    """
    lag = ROBOT.joint(name).lag_s
    speed = np.abs(np.gradient(taught_deg, taught_t))
    return 2.0 * lag * speed.max() + 1.0, 2.0 * lag * np.sqrt(np.mean(speed**2)) + 0.5


#: One encoder count of an X-series servo (360 / 4096 degrees).
ENCODER_STEP_DEG = 360 / 4096


def _hand_alignment(hand, raw, t):
    """How well the raw take follows the hand: ``(clock offset s, worst excess deg)``.

    Sample i was read at some moment between the reads of samples i-1 and i+1 (measured stamps, the midpoints of
    each read), so its stamp is off by at most the larger gap to a neighbour, u_i; over that the hand moves at
    most u_i times its peak speed nearby. The hand's clock and the take's start apart by one constant (the hand
    starts at the first torque-off, the take a few ms later, more on a loaded machine): the offset that fits
    best is found, and the excess over the per-sample bound is returned (it is at most the encoder step when the
    take holds the hand's positions at their measured times).
    """
    gaps = np.diff(t)
    u = np.maximum(np.r_[gaps[:1], gaps], np.r_[gaps, gaps[-1:]])
    fine = np.arange(-0.1, t[-1] + 1.0, 0.0005)
    best = (math.inf, 0.0)
    curves = {}
    for name in TAUGHT:
        deg = np.degrees([hand.tracks[name].position_rad(x) for x in fine])
        speed = np.abs(np.gradient(deg, fine))
        # Peak speed within the widest bracket of any sample (at least 50 ms) of each instant: conservative for
        # most samples, never too tight for the one a stall delayed.
        window = int(round(max(0.05, float(u.max())) / 0.0005))
        peak = np.array([speed[max(0, k - window) : k + window + 1].max() for k in range(fine.size)])
        curves[name] = (deg, peak)
    for offset in np.arange(-0.2, 0.5, 0.001):
        excess = 0.0
        for name, (deg, peak) in curves.items():
            ok = np.isfinite(raw[f"{name}_deg"])  # NaN: a failed read
            at = t[ok] + offset
            error = np.abs(raw[f"{name}_deg"][ok] - np.interp(at, fine, deg))
            excess = max(excess, float(np.max(error - np.interp(at, fine, peak) * u[ok])))
        if excess < best[0]:
            best = (excess, float(offset))
    return best[1], best[0]


def test_continuous_teach_through_the_emulator_then_replay(tmp_path, capsys):
    hand, out = _teach_through_emulator(tmp_path, "--continuous", "--duration", "3")
    printed = capsys.readouterr().out
    assert "keys kept:" in printed and "torque stays OFF" in printed
    take = load_animation(out)
    raw = np.genfromtxt(raw_path_for(out), delimiter=",", names=True)
    t = raw["t_s"]
    assert t[-1] >= 3.0 and np.all(np.diff(t) > 0)  # the measured duration; late ticks are flagged, not lost
    # 1. The take is the hand's motion, at the times the take says (checked against measured timestamps only).
    offset, excess = _hand_alignment(hand, raw, t)
    # The hand starts at the first torque-off, the take a few ms later; either process may be descheduled then.
    assert -0.2 <= offset <= 0.5, offset
    assert excess <= ENCODER_STEP_DEG + 0.01, (offset, excess)
    for name in TAUGHT:
        # 2. The reduced curve stays within the tolerance of the raw take, with far fewer keys (key times
        #    count from the first sample).
        #    Samples whose read stalled (flag bit 2: their time is uncertain) are kept raw but not fitted.
        curve_deg = np.degrees([take.tracks[name].position_rad(x - t[0]) for x in t])
        known = (raw["dropped"].astype(int) & 2) == 0
        assert known.mean() > 0.5  # a stalled read is the exception even on a loaded machine
        assert np.nanmax(np.abs(curve_deg - raw[f"{name}_deg"])[known]) <= 0.3 + 1e-9
        assert len(take.tracks[name].curve.keys) < 0.25 * t.size
    # 3. Replay on the sim arm (soft start, limits, telemetry): the measured path follows the taught one.
    plain = _replay(out, tmp_path)
    lead = _replay(out, tmp_path, "--lead", "auto")
    for name in TAUGHT:
        errors = {}
        for label, log in (("plain", plain), ("lead", lead)):
            window = (log["t"] >= 0) & (log["t"] <= t[-1])
            ok = np.isfinite(raw[f"{name}_deg"])
            taught = np.interp(log["t"][window], t[ok] - t[0], raw[f"{name}_deg"][ok])
            errors[label] = np.degrees(log[f"{name}.measured"][window]) - taught
        ok = np.isfinite(raw[f"{name}_deg"])
        max_bound, rms_bound = _lag_bounds(name, t[ok], raw[f"{name}_deg"][ok])
        rms = {k: float(np.sqrt(np.mean(e**2))) for k, e in errors.items()}
        assert np.abs(errors["plain"]).max() <= max_bound, (name, np.abs(errors["plain"]).max(), max_bound)
        assert rms["plain"] <= rms_bound, (name, rms, rms_bound)
        assert rms["lead"] < rms["plain"], (name, rms)  # the error is the servo's lag: leading cancels it


def test_keyframe_spacing_teach_through_the_emulator_then_replay(tmp_path):
    hand, out = _teach_through_emulator(tmp_path, "--spacing", "0.5", "--duration", "3")
    take = load_animation(out)
    assert not raw_path_for(out).exists()
    for name in TAUGHT:
        keys = take.tracks[name].curve.keys
        assert [k.t for k in keys] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
        for key in keys:  # captured within a tick (10 ms) of i*S: <= 90 deg/s x 12 ms + the encoder step
            assert key.value == pytest.approx(math.degrees(hand.tracks[name].position_rad(key.t)), abs=1.2)
    log = _replay(out, tmp_path)
    window = (log["t"] >= 0) & (log["t"] <= 3.0)
    for name in TAUGHT:
        track = take.tracks[name]
        taught_t = log["t"][window]
        taught = np.degrees([track.position_rad(x) for x in taught_t])
        error = np.degrees(log[f"{name}.measured"][window]) - taught
        max_bound, rms_bound = _lag_bounds(name, taught_t, taught)
        assert np.abs(error).max() <= max_bound and np.sqrt(np.mean(error**2)) <= rms_bound, name


# --- the keyboard on a real terminal (a pty) ------------------------------------------------------------------


def test_keys_on_a_terminal_and_the_terminal_is_restored(tmp_path):
    import os
    import pty
    import select
    import subprocess
    import sys
    import termios
    import time

    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    out = tmp_path / "take.yaml"
    command = [sys.executable, "-m", "player", "teach", "--backend", "sim", "--joints", "wrist_roll"]
    process = subprocess.Popen(
        [*command, "--spacing", "0.25", "--out", str(out)], stdin=slave, stdout=slave, stderr=slave
    )
    output = b""

    def read_until(marker: bytes, timeout: float = 60.0) -> None:
        nonlocal output
        deadline = time.monotonic() + timeout
        while marker not in output:
            assert time.monotonic() < deadline and process.poll() is None, output
            if select.select([master], [], [], 0.1)[0]:
                output += os.read(master, 4096)

    try:
        read_until(b"Enter: capture")
        for key in (b"\n", b"\r", b"u", b"\n", b"\n"):
            os.write(master, key)
            time.sleep(0.15)
        os.write(master, b"q")
        read_until(b"torque stays OFF")
        assert process.wait(timeout=30) == 0
        assert termios.tcgetattr(slave) == before  # cbreak mode was undone on the way out
    finally:
        if process.poll() is None:
            process.kill()
        os.close(slave)
        os.close(master)
    keys = load_animation(out).tracks["wrist_roll"].curve.keys
    assert [k.t for k in keys] == [0.0, 0.25, 0.5]  # 4 captures, 1 undo; --spacing: key i at i*S
    assert b"deg" in output  # the live status line


def test_pulled_cable_through_the_emulator_keeps_the_take(tmp_path, capsys):
    import json
    import threading

    from player.cli import main
    from sim.bus.testing import start_emulator

    hand_path = tmp_path / "hand.yaml"
    hand_path.write_text(HAND)
    out = tmp_path / "take.yaml"
    journal = journal_path_for(out)
    seen: list[list] = []  # the journal's samples when the cable was pulled
    stop = threading.Event()

    def pull_after_one_second_of_take(emulator, ids):
        # Decided on what the take measured (its journal on disk), not on a timer: on a loaded machine opening
        # the bus alone may take longer than any fixed delay.
        while not stop.wait(0.01):
            try:
                lines = journal.read_bytes().splitlines()[1:]
                last = json.loads(lines[-2 if len(lines) > 1 else -1])  # the last line may be torn
            except (OSError, ValueError, IndexError):
                continue
            if isinstance(last, list) and last[0] >= 1.0:
                seen.extend(json.loads(line) for line in lines[:-1])  # every complete line
                emulator.remove_servo(*ids)  # every servo goes silent: the cable is out
                return

    with start_emulator(hand=hand_path) as emulator:
        ids = [j.servo.id for j in ROBOT.joints]
        puller = threading.Thread(target=pull_after_one_second_of_take, args=(emulator, ids))
        argv = [
            "teach",
            "--backend",
            "dynamixel",
            "--port",
            emulator.port,
            "--continuous",
            "--duration",
            "20",
        ]
        puller.start()
        try:
            code = main([*argv, "--joints", ",".join(TAUGHT), "--out", str(out)])
        finally:
            stop.set()
            puller.join()
    captured = capsys.readouterr()
    assert seen, "the take never reached 1 s"
    assert code == 1 and "stopped answering" in captured.err
    assert "stopped: bus lost" in captured.out
    take = load_animation(out)
    raw = np.genfromtxt(raw_path_for(out), delimiter=",", names=True)
    t = raw["t_s"]
    good = np.isfinite(raw[f"{TAUGHT[0]}_deg"])
    last_good = t[good][-1]
    # Everything the take had journaled before the pull is kept (a loaded machine may have failed some reads
    # before it: those were journaled as failed); the take ends on its last good sample.
    assert take.duration == pytest.approx(last_good - t[0], abs=1e-3)
    kept = {round(float(x), 9): row for x, row in zip(t, raw, strict=True)}
    for sample in seen:
        row = kept[round(sample[0], 9)]
        values = [row[f"{name}_deg"] for name in TAUGHT]
        journaled = [math.degrees(p) if p is not None else math.nan for p in sample[1 : 1 + len(TAUGHT)]]
        assert np.allclose(values, journaled, equal_nan=True), (sample, values)
    # After it, only failed reads, until the one that completed the bus-lost time (1 s; that one ends the take
    # and is not recorded). How many failed reads fit in that second is the host's business (a loaded one
    # stalls them): only that none is recorded past it is the take's.
    assert not np.any(good[t > last_good])
    assert 0.0 <= t[-1] - last_good < BUS_LOST_S
    assert not journal.exists()


def _journal_with(tmp_path, mode, rows):
    from player.teach.journal import TakeJournal

    path = tmp_path / "take.yaml.journal"
    with TakeJournal(path, robot="sim_arm", joints=("base", "elbow"), rate_hz=100.0, mode=mode) as journal:
        for t, positions in rows:
            journal.append(t, positions)
    return path


def test_recover_leaves_a_key_without_a_position_out_of_that_joint_only(tmp_path):
    # A key journaled with a failed read of one joint was written as `.nan`: a take that never loads.
    path = _journal_with(
        tmp_path, "keyframes", [(0.5, [0.1, 0.2]), (1.0, [math.nan, 0.3]), (1.5, [0.3, 0.1])]
    )
    recover(path, tmp_path / "take.yaml", keep_journal=True)
    animation = load_animation(tmp_path / "take.yaml")
    assert animation.tracks["base"].curve.times.tolist() == [0.0, 1.0]
    assert animation.tracks["elbow"].curve.times.tolist() == [0.0, 0.5, 1.0]
    recover(path, tmp_path / "kept.yaml", keep_lead_in=True)
    assert load_animation(tmp_path / "kept.yaml").tracks["elbow"].curve.times.tolist() == [0.5, 1.0, 1.5]


def test_one_shift_for_every_joint_when_a_joints_first_key_has_no_position(tmp_path):
    path = _journal_with(
        tmp_path, "keyframes", [(2.4, [math.nan, 0.2]), (3.0, [0.1, 0.3]), (3.5, [0.3, 0.1])]
    )
    recover(path, tmp_path / "take.yaml")
    animation = load_animation(tmp_path / "take.yaml")
    assert animation.tracks["elbow"].curve.times.tolist() == [0.0, 0.6, 1.1]
    assert animation.tracks["base"].curve.times.tolist() == [0.6, 1.1]  # in step with elbow


@pytest.mark.parametrize(
    ("rows", "keep_lead_in", "message"),
    [
        ([(0.5, [0.1, 0.2]), (0.50001, [0.2, 0.3])], False, r"expected a time greater than 0\b"),
        ([(0.5, [0.1, 0.2]), (0.50001, [0.2, 0.3])], True, "expected a time greater than 0.5"),
        # Without --keep-lead-in a negative first key is shifted to 0 like any other (a valid take).
        ([(-1.0, [0.1, 0.2]), (0.5, [0.2, 0.3])], True, "expected a time >= 0 s"),
    ],
)
def test_recover_refuses_a_journal_that_would_give_an_unloadable_take(tmp_path, rows, keep_lead_in, message):
    path = _journal_with(tmp_path, "keyframes", rows)
    with pytest.raises(InputError, match="the take would not be a valid animation .*" + message):
        recover(path, tmp_path / "take.yaml", keep_lead_in=keep_lead_in)
    assert path.exists() and not (tmp_path / "take.yaml").exists()


def test_a_continuous_take_starts_at_its_first_sample(tmp_path):
    # Key times count from the first sample, wherever the session clock stood when it was read.
    path = _journal_with(tmp_path, "continuous", [(-1.0 + i / 100, [0.1, 0.1 * i]) for i in range(20)])
    recover(path, tmp_path / "take.yaml")
    curve = load_animation(tmp_path / "take.yaml").tracks["elbow"].curve
    assert curve.times[0] == 0.0 and curve.times[-1] == pytest.approx(0.19)
    assert curve.position(0.1) == pytest.approx(math.degrees(1.0), abs=0.3)


@pytest.mark.parametrize("spacing", [math.inf, 1e-5, 0.0])
def test_a_spacing_the_take_cannot_hold_is_refused_before_teaching(spacing):
    # --spacing 1e-5 recorded a whole take whose key times repeat at 4 decimals (the take was refused at the
    # end); --spacing inf captured nothing.
    backend = HandBackend(FakeClock(), _motion)
    with pytest.raises(InputError, match=r"expected a finite spacing of at least 0\.0001 s") as info:
        TeachSession(backend, ROBOT, None, "x.yaml", mode="keyframes", spacing_s=spacing, duration_s=1.0)
    assert info.value.field == "spacing_s"


def test_a_key_reaches_the_disk_within_half_a_second_even_when_no_other_key_follows(tmp_path):
    # The journal synced only when something was appended: a key captured 0.05 s after a sync stayed in
    # Python's buffer until the next key, however long that took, and a kill lost it.
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    pending = [(0.30, "\n"), (0.35, "\n"), (3.0, "q")]

    def poll(timeout_s: float) -> str | None:
        elapsed = clock() - 100.0
        if pending and pending[0][0] <= elapsed + timeout_s:
            at, key = pending.pop(0)
            clock.t = max(clock.t, 100.0 + at)
            return key
        clock.sleep(timeout_s)
        return None

    journal = journal_path_for(tmp_path / "take.yaml")
    late = []

    def on_status(status):
        on_disk = journal.read_bytes().count(b"\n") - 1  # lines after the header, as a kill would leave them
        if status.elapsed_s > 0.35 + 0.5 + 0.02 and on_disk < 2:
            late.append((status.elapsed_s, on_disk))

    result = _session(backend, clock, tmp_path, mode="keyframes", on_status=on_status).run(poll)
    assert result.stop_reason == "q"
    assert late == []
    assert len(load_animation(tmp_path / "take.yaml").tracks["base"].curve.keys) == 2


def _continuous_journal(tmp_path, name="take.yaml.journal"):
    from player.teach.journal import TakeJournal

    path = tmp_path / name
    with TakeJournal(path, robot="sim_arm", joints=("base",), rate_hz=100.0) as journal:
        for i in range(100):
            journal.append(i / 100, [math.sin(i / 30)])
    return path


@pytest.mark.parametrize("out", ["take.yaml.journal", "./take.yaml.journal"])
def test_recover_refuses_to_write_the_take_over_its_journal(tmp_path, out, monkeypatch):
    # The take was written over the journal, which was then deleted: both lost.
    monkeypatch.chdir(tmp_path)
    journal = _continuous_journal(tmp_path)
    before = journal.read_bytes()
    with pytest.raises(InputError, match="would overwrite the journal being recovered"):
        recover(journal, out)
    assert journal.read_bytes() == before


@pytest.mark.parametrize("out", ["missing/take.yaml", "folder"])
def test_recover_into_a_missing_folder_or_onto_a_folder_is_one_line_exit_2(tmp_path, capsys, out):
    from player.cli import main

    (tmp_path / "folder").mkdir()
    journal = _continuous_journal(tmp_path)
    code = main(["teach", "--recover", str(journal), "--out", str(tmp_path / out)])  # tracebacks before
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert ("cannot write" if out.startswith("missing") else "is a folder") in err
    assert journal.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "take.yaml.journal"]


def test_teach_says_when_play_would_refuse_the_take(tmp_path, capsys):
    """A hand can move faster than the servos may: teach says so, with the check to run and the ways out."""
    from player.cli.teach import _note_limits

    fast = tmp_path / "fast.yaml"
    fast.write_text("version: 1\ntracks:\n  elbow: {keys: [[0, 75], [0.2, 120], [0.6, 120]]}\n")  # 225 deg/s
    _note_limits(str(fast), ROBOT, None)
    note = capsys.readouterr().out
    assert note.startswith("note: the take breaks sim_arm's limits at 100 Hz"), note
    assert "first: elbow: " in note and f"`player check {fast}` lists them" in note and "--clamp" in note
    calm = tmp_path / "calm.yaml"
    calm.write_text("version: 1\ntracks:\n  elbow: {keys: [[0, 75], [2, 90], [3, 90]]}\n")
    _note_limits(str(calm), ROBOT, None)
    assert capsys.readouterr().out == ""


def test_a_take_starts_and_ends_where_it_did_even_when_those_reads_stalled(tmp_path):
    from player.teach.journal import JournalHeader, Sample
    from player.teach.session import write_take

    header = JournalHeader("continuous", "sim_arm", ("elbow",), "", 0.0, 100.0, ("deg",))
    samples = [
        Sample(k * 0.01, (math.radians(75 + 10 * k / 100),), False, k in (0, 100, 50)) for k in range(101)
    ]
    files = write_take(header, samples, tmp_path / "take.yaml", 0.3)
    take = load_animation(tmp_path / "take.yaml")
    assert files.uncertain == 3 and take.duration == pytest.approx(1.0)
    track = take.tracks["elbow"]
    assert math.degrees(track.position_rad(0.0)) == pytest.approx(75, abs=1e-3)
    assert math.degrees(track.position_rad(1.0)) == pytest.approx(85, abs=1e-3)


def test_a_backend_that_cannot_measure_or_go_limp_is_refused_before_anything_is_released(tmp_path):
    class EchoBoard(HandBackend):  # a PWM board: it only echoes the commands it was sent
        capabilities = Capabilities(measures_position=False, can_go_limp=True)
        description = "the PWM board"

    class Stiff(HandBackend):
        capabilities = Capabilities(can_go_limp=False)
        description = "the stiff bus"

    clock = FakeClock()
    for backend, words in (
        (EchoBoard(clock, _motion), "cannot measure"),
        (Stiff(clock, _motion), "torque off"),
    ):
        session = _session(backend, clock, tmp_path, duration_s=1.0)
        with pytest.raises(NotSupportedError, match=words):
            session.check_ready(headless=True)
        assert backend.limp == set()  # nothing was released
        assert not journal_path_for(tmp_path / "take.yaml").exists()
