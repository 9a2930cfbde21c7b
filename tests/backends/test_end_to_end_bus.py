"""The demo over the emulated Dynamixel bus, through the real SDK, tracks like it does on the sim backend."""

import csv
import math

import numpy as np
import pytest

from player.cli import main
from player.robot import configs_dir, load_robot
from sim.bus.testing import start_emulator

DEMO = configs_dir() / "animations" / "demo.yaml"


#: A tick is "punctual" when neither it nor any tick in the preceding window started more than this late: the
#: servo's error is then the one of a schedule kept, comparable with the sim run's.
LATE_S = 0.001
#: The window: a late setpoint disturbs the tracking for about the servo's settling time (lag_s is 0.03-0.05 s).
SETTLE_S = 0.1


def _read(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def _punctual_times(header, data):
    """Tick times (rounded to the us) of the ticks with no late tick or stale read within SETTLE_S either side.

    A tick after a late one is disturbed (the servo catches up), and so is a tick before one (its read was what
    made the next tick late, so the state it logged is older than its time says).
    """
    t, late = data[:, 0], data[:, header.index("lateness_s")] > LATE_S
    # A failed read (a reply lost or late on a busy host) logs the last good state again: a row whose measured
    # positions all repeat the previous row's, while the commands moved, is such a stale read, as disturbing.
    measured = data[:, [i for i, name in enumerate(header) if name.endswith(".measured")]]
    command = data[:, [i for i, name in enumerate(header) if name.endswith(".command")]]
    repeated = np.zeros(len(t), dtype=bool)
    repeated[1:] = np.all(measured[1:] == measured[:-1], axis=1) & np.any(command[1:] != command[:-1], axis=1)
    late_times = t[late | repeated]
    disturbed = np.array([np.any(np.abs(late_times - x) < SETTLE_S) for x in t], dtype=bool)
    return set(np.round(t[(t >= 0) & ~disturbed], 6))


def _tracking(header, data, times):
    """RMS and worst |measured - command| per joint over the ticks at ``times``."""
    keep = np.isin(np.round(data[:, 0], 6), list(times))
    out = {}
    for name in load_robot().joint_names:
        cmd = data[keep, header.index(f"{name}.command")]
        meas = data[keep, header.index(f"{name}.measured")]
        out[name] = (float(np.sqrt(np.mean((meas - cmd) ** 2))), float(np.max(np.abs(meas - cmd))))
    return out


def test_demo_over_the_emulated_bus_tracks_like_the_sim_backend(tmp_path, capsys):
    sim_log, bus_log = tmp_path / "sim.csv", tmp_path / "bus.csv"
    assert main(["play", str(DEMO), "--fast", "--quiet", "--log", str(sim_log)]) == 0
    with start_emulator() as emu:
        code = main(["play", str(DEMO), "--backend", "dynamixel", "--port", emu.port, "--log", str(bus_log)])
        torque = [emu.register(j.servo.id, "torque_enable") for j in load_robot().joints]
        watchdog = [emu.register(j.servo.id, "bus_watchdog") for j in load_robot().joints]
    out = capsys.readouterr().out
    # A fault-free play over the emulated bus finishes, however loaded the machine (failed or late ticks are
    # reported, not fatal).
    assert code == 0, out
    assert torque == [1] * 6, "a normal exit leaves the servos holding (torque_off_on_close: false)"
    assert watchdog == [0] * 6, "the watchdog is disarmed on close"
    sim_header, sim_data = _read(sim_log)
    bus_header, bus_data = _read(bus_log)
    assert np.all(np.isfinite(bus_data))
    # Compared on the same ticks: those the bus run kept on schedule (its log's measured lateness).
    times = _punctual_times(bus_header, bus_data) & set(np.round(sim_data[:, 0], 6))
    punctual = len(times)
    if punctual < 50:  # a machine so loaded that no stretch of the run kept its schedule: nothing to compare
        why = f"only {punctual} of {len(bus_data)} ticks were punctual (lateness <= {LATE_S * 1000:g} ms)"
        pytest.skip(reason=why)
    sim = _tracking(sim_header, sim_data, times)
    bus = _tracking(bus_header, bus_data, times)
    # Tolerance from measurement: the emulated servos are the same MuJoCo arm stepped on the wall clock, read
    # through 4096-count encoders; on the ticks that kept their schedule (the log's measured lateness), RMS
    # agrees within 0.3 deg and the worst error within 1 deg of the sim run.
    for name in sim:
        assert abs(bus[name][0] - sim[name][0]) < math.radians(0.3), (name, punctual)
        assert abs(bus[name][1] - sim[name][1]) < math.radians(1.0), (name, punctual)


@pytest.mark.parametrize("seed", [3, pytest.param(1, marks=pytest.mark.slow)])
def test_the_readmes_lossy_bus_example_plays_through(seed, capsys):
    """Issue 22.4: `player emulate --faults drop=0.05` (README) stopped play in 2.5 s, "bus watchdog expired".

    Seeds 1 and 3 did so every time: a lost reply during connecting or re-arming was waited for as long as the
    watchdog period. Now the play finishes, and what was lost is counted as failed ticks, not a fault.
    """
    wave = configs_dir() / "animations" / "wave.yaml"
    with start_emulator(faults=f"drop=0.05,seed={seed}") as emu:
        code = main(["play", str(wave), "--backend", "dynamixel", "--port", emu.port])
        stats = emu.stats()
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "watchdog expired" not in err
    assert stats["dropped"] > 0 and "failed_ticks" in out
