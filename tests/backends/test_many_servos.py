"""Many servos on one emulated bus (9, 12, 20): connect, teach and play through the real SDK.

The robots are vertical chains of yaw joints (``tests/backends/chain_robot.py``): XM430-W350 and XL330-M288
servos, IDs 1..N, actuators named ``<joint>_act``. The emulator adds ``latency_ms`` to every reply, as a slow
adapter or a loaded host would: it makes each acknowledged request take a few milliseconds, so a sequence of them
lasts long enough to starve an armed Bus Watchdog of the servos it does not address (the bug these tests guard
against: teach lost the bus from 9 servos on, because the first servos' watchdogs expired while open() switched
the later ones on one by one).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from player.animation import load_animation
from player.backends.dynamixel.backend import DynamixelBackend
from player.cli import main
from player.robot import load_robot
from player.teach.session import raw_path_for
from sim.bus.testing import start_emulator
from tests.backends.chain_robot import amplitude_deg, animation_yaml, hand_yaml, joint_name, write_chain_robot

#: Added to every reply by the emulator (ms): acknowledged requests take 3+ ms each, as through a slow adapter.
LATENCY_MS = 3
#: One encoder count (deg).
ENCODER_STEP_DEG = 360 / 4096


@pytest.mark.parametrize("n", [9, 20])
def test_connecting_keeps_every_watchdog_fed(tmp_path: Path, n: int) -> None:
    """No watchdog expires while open() configures and switches on N servos one by one.

    A watchdog may expire only when the host itself was silent for its period; the backend measures the longest
    gap between the broadcast packets it sent, and that measurement is the oracle here.
    """
    robot_path = write_chain_robot(tmp_path, n)
    robot = load_robot(robot_path)
    with start_emulator(robot_path, faults=f"latency_ms={LATENCY_MS}") as emu:
        with DynamixelBackend(robot, port=emu.port) as backend:
            port = backend._require_bus().port
            gap_ms = port.longest_broadcast_gap_ms
            tripped = [i for i in range(1, n + 1) if emu.servo_state(i)["watchdog_tripped"]]
            if gap_ms < robot.bus.watchdog_s * 1000:  # the host never fell silent for a watchdog period
                assert tripped == [], (tripped, gap_ms)
            state = backend.read()
            assert not state.stale and len(state.positions) == n


def _teach(tmp_path: Path, n: int, joints: list[str] | None, latency_ms: float) -> tuple[int, Path, Path]:
    robot_path = write_chain_robot(tmp_path, n)
    hand = tmp_path / "hand.yaml"
    hand.write_text(hand_yaml(n))
    out = tmp_path / "take.yaml"
    with start_emulator(robot_path, hand=hand, faults=f"latency_ms={latency_ms}") as emu:
        argv = ["teach", "--robot", str(robot_path), "--backend", "dynamixel", "--port", emu.port]
        argv += ["--continuous", "--duration", "3"]
        if joints is not None:
            argv += ["--joints", ",".join(joints)]
        code = main([*argv, "--out", str(out)])
    return code, hand, out


@pytest.mark.parametrize(
    ("n", "taught", "latency_ms"),
    [(9, ["j01", "j05", "j09"], LATENCY_MS), (20, None, 1)],
    ids=["9-servos-3-taught-6-holding", "20-servos-all-taught"],
)
def test_teach_continuous_with_many_servos_keeps_the_bus(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], n: int, taught: list[str] | None, latency_ms: float
) -> None:
    """Teach runs its whole take; every taught joint is in it.

    With 20 servos at 1 ms latency, connecting outlasts the watchdog period while switching the taught joints
    off afterwards does not: a watchdog that expired while connecting looked like lost packets.
    """
    code, hand_path, out = _teach(tmp_path, n, taught, latency_ms)
    printed = capsys.readouterr()
    assert code == 0, printed.out + printed.err
    assert "stopped: duration" in printed.out
    names = taught or [joint_name(i) for i in range(n)]
    hand = load_animation(hand_path)
    raw = np.genfromtxt(raw_path_for(out), delimiter=",", names=True)
    assert raw["t_s"][-1] >= 3.0
    take = load_animation(out)
    assert sorted(take.tracks) == sorted(names)
    t = raw["t_s"]
    for name in names:
        # Every joint was captured: the take swings as far as the hand moved it, both ways. The hand's extremes
        # are its keys (+A at 0.8 s, -A at 1.8 s, zero slope there); a sample lands within the widest measured
        # gap between good samples of each, where the hand is at most `slack` short of the extreme.
        ok = np.isfinite(raw[f"{name}_deg"])
        values = raw[f"{name}_deg"][ok]
        gap = float(np.diff(t[ok]).max())
        a = amplitude_deg(int(name[1:]) - 1)
        track = hand.tracks[name]
        for key_t, extreme in ((0.8, a), (1.8, -a)):
            near = np.arange(key_t - gap, key_t + gap, 0.0005)
            slack = max(abs(extreme - math.degrees(track.position_rad(x))) for x in near) + ENCODER_STEP_DEG
            reached = values.max() if extreme > 0 else values.min()
            assert reached == pytest.approx(extreme, abs=slack + 1e-6), (name, reached, extreme, gap)


def test_twenty_servos_play_and_every_one_reaches_its_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    n = 20
    robot_path = write_chain_robot(tmp_path, n)
    animation = tmp_path / "swing.yaml"
    animation.write_text(animation_yaml(n))
    log = tmp_path / "play.csv"
    with start_emulator(robot_path) as emu:
        argv = [
            "play",
            str(animation),
            "--robot",
            str(robot_path),
            "--backend",
            "dynamixel",
            "--port",
            emu.port,
        ]
        code = main([*argv, "--log", str(log)])
        goals = [emu.register(i, "goal_position") for i in range(1, n + 1)]
    printed = capsys.readouterr()
    assert code == 0, printed.out + printed.err
    with open(log, newline="") as handle:
        rows = list(csv.reader(handle))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    t = data[:, header.index("t")]
    for i in range(n):
        name = joint_name(i)
        command = np.degrees(data[:, header.index(f"{name}.command")])
        measured = np.degrees(data[:, header.index(f"{name}.measured")])
        a = amplitude_deg(i)
        # The hold at +A (1.0-1.6 s): commanded, then reached by the servo (within a degree: lag settles).
        hold = (t >= 1.3) & (t <= 1.6)
        assert np.allclose(command[hold], a, atol=1e-6), name
        assert np.abs(measured[hold] - a).max() <= 1.0, (name, measured[hold])
        # The end, at rest at 0: reached to within two encoder counts.
        assert abs(command[-1]) < 1e-6 and abs(measured[-1]) <= 2 * ENCODER_STEP_DEG, (name, measured[-1])
        # The servo's own Goal Position register holds the last command (2048 = 0 deg, direction 1).
        assert goals[i] == 2048, (name, goals[i])


def test_teach_compliant_with_twenty_servos_keeps_the_bus(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Compliant teach switches each servo to current-based position mode one by one, torque on: the servos
    switched first hold with their watchdogs armed while the others are reconfigured (six exchanges each)."""
    n = 20
    robot_path = write_chain_robot(tmp_path, n)
    out = tmp_path / "take.yaml"
    with start_emulator(robot_path, faults="latency_ms=1") as emu:
        argv = ["teach", "--robot", str(robot_path), "--backend", "dynamixel", "--port", emu.port]
        code = main([*argv, "--compliant", "--continuous", "--duration", "1", "--out", str(out)])
        modes = [emu.register(i, "operating_mode") for i in range(1, n + 1)]
    printed = capsys.readouterr()
    assert code == 0, printed.out + printed.err
    assert "stopped: duration" in printed.out
    assert modes == [5] * n  # current-based position: each servo really was switched
    assert sorted(load_animation(out).tracks) == [joint_name(i) for i in range(n)]


def test_keep_alive_broadcast_before_unicasts_only_when_due(tmp_path: Path) -> None:
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import BUS_WATCHDOG, PRESENT_POSITION

    robot_path = write_chain_robot(tmp_path, 3)
    with start_emulator(robot_path) as emu:
        bus = ServoBus(emu.port, 1_000_000)
        bus.open()
        try:
            poll = bus.sync_reader(BUS_WATCHDOG, [1, 2, 3], fast=True)
            fed: list[float] = []

            def feed() -> None:
                fed.append(bus.port.getCurrentTime())
                poll.read()  # a broadcast: resets the time since the last one

            bus.keep_watchdogs_fed(60.0, feed)
            for servo_id in (1, 2, 3, 1, 2):
                bus.read(servo_id, PRESENT_POSITION)
            assert len(fed) == 1  # none sent yet before the first request; then one per minute at most
            bus.keep_watchdogs_fed(0.0, feed)
            for servo_id in (1, 2, 3):
                bus.write(servo_id, BUS_WATCHDOG, 0)
            assert len(fed) == 4  # due before every request
            with bus.watchdogs_not_fed():
                bus.ping(1)
            bus.keep_watchdogs_fed(0.0, None)
            bus.read(2, PRESENT_POSITION)
            assert len(fed) == 4 and bus.keep_alives == 4
        finally:
            bus.close()
