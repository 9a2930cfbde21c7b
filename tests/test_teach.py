"""Teach sessions with a scripted test double (fake clock), the CLI, recovery, and end to end through the emulator."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from player.animation import load_animation
from player.backends.base import Backend, JointState
from player.errors import BackendError, InputError, NotSupportedError, UnknownNameError
from player.robot import load_robot
from player.take_journal import journal_path_for, read_journal
from player.teach import TeachSession, raw_path_for, recover

ROBOT = load_robot()


class FakeClock:
    """Monotonic time that only moves when someone sleeps or reads."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(seconds, 0.0)


class HandBackend(Backend):
    """Joint i follows ``motion(t)[i]`` (rad) while its torque is off; reads take ``read_s`` of fake time."""

    def __init__(self, clock, motion, read_s=0.001, fail_at=(), slow_at=()):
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
        half = 0.5 * (self.read_s + self.slow_at.get(index, 0.0))
        self.clock.sleep(half)  # the servo samples its position in the middle of the transaction
        t = self.clock() - (self.t0 if self.t0 is not None else self.clock())
        self.clock.sleep(half)
        if index in self.fail_at:
            raise BackendError("no reply")
        target = self.motion(t)
        positions = tuple(
            target[i] if name in self.limp else ROBOT.home[i] for i, name in enumerate(self.joint_names)
        )
        return JointState(positions, (0.0,) * len(positions))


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
        sleep=clock.sleep,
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
    # Times are measured (mid-read), not scheduled: every read took 1 ms, so each sample sits 0.5 ms after its tick.
    assert raw["t_s"][1] == pytest.approx(0.0105, abs=1e-9)
    ok = np.isfinite(raw["elbow_deg"])
    truth = np.degrees([_motion(t)[2] for t in raw["t_s"][ok]])
    np.testing.assert_allclose(raw["elbow_deg"][ok], truth, atol=1e-9)  # the hand's path at the measured time
    track = animation.tracks["elbow"]
    replay = np.array([track.position_rad(t) for t in raw["t_s"][ok]])
    assert np.abs(np.degrees(replay) - truth).max() <= 0.3 + 1e-9
    assert len(track.curve.keys) < 0.2 * ok.sum()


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


def test_keyframes_enter_undo_quit(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    script = {0.30: "\n", 0.70: "\r", 1.00: "u", 1.20: "\n", 1.21: "\n", 1.50: "x", 1.80: "q"}
    pending = sorted(script.items())

    def poll(timeout_s: float) -> str | None:
        elapsed = clock() - 100.0
        if pending and pending[0][0] <= elapsed + timeout_s:
            at, key = pending.pop(0)
            clock.now = max(clock.now, 100.0 + at)
            return key
        clock.sleep(timeout_s)
        return None

    result = _session(backend, clock, tmp_path, mode="keyframes").run(poll)
    assert result.stop_reason == "q"
    keys = load_animation(tmp_path / "take.yaml").tracks["base"].curve.keys
    times = [k.t for k in keys]
    assert len(times) == 3 and np.all(np.diff(times) > 0)
    assert times[0] == pytest.approx(0.30, abs=0.012) and times[1] == pytest.approx(1.20, abs=0.012)
    assert times[2] == pytest.approx(1.21, abs=0.012)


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
    with pytest.raises(InputError, match="--spacing"):
        session.run()
    with pytest.raises(InputError, match="--duration"):
        TeachSession(backend, ROBOT, None, "x.yaml", mode="continuous").run()
    with pytest.raises(InputError, match="rate"):
        TeachSession(backend, ROBOT, None, "x.yaml", rate_hz=0.0)


def test_sim_backend_is_stepped_while_teaching(tmp_path):
    clock = FakeClock()
    backend = HandBackend(clock, _motion)
    _session(backend, clock, tmp_path, duration_s=0.5, advance_simulation=True).run()
    assert backend.sent == backend.reads - 1  # every tick after the first read of the hold pose
