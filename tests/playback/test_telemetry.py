"""The telemetry log streams in constant memory; its summary statistics match the whole-array computation."""

from __future__ import annotations

import math
import os
import stat
import tracemalloc

import numpy as np
import pytest

from player.playback import PlaybackOptions, SafetyFilter
from player.playback.schedule import Schedule, loop_times
from player.playback.telemetry import Telemetry


def _record(telemetry: Telemetry, ticks: int, dt: float = 0.01) -> None:
    telemetry.begin(dt, 0.0)
    for k in range(ticks):
        c = math.sin(0.7 * k * dt)
        telemetry.record(k * dt, 0.0, (c, -c), (math.sin(0.7 * (k * dt - 0.04)), -c + 0.01))


def _peak_bytes(ticks: int, path) -> int:
    telemetry = Telemetry(["a", "b"], path)
    tracemalloc.start()
    _record(telemetry, ticks)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    telemetry.close()
    return peak


def test_memory_does_not_grow_with_the_length_of_a_run(tmp_path, monkeypatch):
    from player.playback import telemetry

    monkeypatch.setattr(telemetry, "STATISTICS_CHUNK", 256)  # both runs fold their statistics many times
    short = _peak_bytes(1_000, tmp_path / "short.csv")
    long = _peak_bytes(8_000, tmp_path / "long.csv")
    assert long < 1.2 * short + 16 * 1024, (short, long)  # 8x the ticks, the same memory
    assert len((tmp_path / "long.csv").read_text().splitlines()) == 8_001


def test_running_statistics_match_the_whole_arrays():
    telemetry = Telemetry(["a", "b"])
    _record(telemetry, 3000)
    k = np.arange(3000) * 0.01
    err_a = np.sin(0.7 * (k - 0.04)) - np.sin(0.7 * k)
    a, b = telemetry.tracking()
    assert a.rms_error == pytest.approx(float(np.sqrt(np.mean(err_a**2))), rel=1e-9)
    assert a.max_error == pytest.approx(float(np.max(np.abs(err_a))), rel=1e-9)
    assert a.lag_s == pytest.approx(0.04, abs=0.002)
    assert b.rms_error == pytest.approx(0.01, rel=1e-9) and b.lag_s == pytest.approx(0.0, abs=1e-9)


def test_log_times_are_written_to_the_microsecond(tmp_path):
    telemetry = Telemetry(["a"], tmp_path / "run.csv")
    telemetry.record(0.1 + 0.2, 0.0, (1.0,), (1.0,))  # 0.30000000000000004
    telemetry.record(2.9299999999999997, 0.0, (1.0,), (1.0,))
    telemetry.close()
    assert [line.split(",")[0] for line in (tmp_path / "run.csv").read_text().splitlines()[1:]] == [
        "0.3",
        "2.93",
    ]


def test_outputs_respect_the_umask(tmp_path):
    from player.files import write_text_atomic

    old = os.umask(0o022)
    try:
        Telemetry(["a"], tmp_path / "run.csv").close()
        write_text_atomic(tmp_path / "take.yaml", "version: 1\n")
    finally:
        os.umask(old)
    for name in ("run.csv", "take.yaml"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


def test_a_show_that_loops_forever_keeps_cycling_until_stopped(robot3):
    class Cycle:
        joint_names = robot3.joint_names
        duration = 1.0

        def positions(self, t):
            return [0.3 * math.sin(2 * math.pi * min(max(t, 0.0), 1.0))] * 3

    options = PlaybackOptions(rate=100.0, loops=math.inf)
    schedule = Schedule(Cycle(), robot3, [0.0] * 3, options)
    safety = SafetyFilter(robot3.joints, options.dt, [0.0] * 3)
    one_loop = loop_times(options, 1.0)
    times = []
    k = 0
    while True:
        step = schedule.step(k, safety, stop_requested=k >= 2000)
        if step is None:
            break
        safety.apply(step.target)
        if step.phase == "animation":
            times.append(step.t)
        k += 1
    assert schedule.stopped and len(times) > 10 * len(one_loop)  # ten loops and more, then the stop
    assert times[: len(one_loop)] == one_loop
    assert (
        times[len(one_loop) : 2 * len(one_loop) - 1] == one_loop[1:]
    )  # each loop after the first: no repeat
    assert len(schedule.times) == len(one_loop)  # one loop kept, whatever the length of the show
