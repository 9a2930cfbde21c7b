"""Control rate of the Dynamixel backend over the emulated bus, beside the wire-time limit.

For 6 servos at 1 Mbps and 4 Mbps (wire time emulated by the bus emulator: 10 bits per byte, Return Delay Time
0 as the backend configures it), one cycle = ``send()`` (one Sync Write of goal positions) + ``read()`` (one
Sync Read, or one Fast Sync Read, of present velocity + position, 8 bytes per servo). Reported per mode:
achieved cycles per second, host CPU per cycle (``time.process_time``: this process only, the emulator runs in
its own), the wire-time limit computed from the packet sizes (SW 14+5N, SR 14+N, SR replies N*(11+8), FSR
reply 8+N*(8+4) bytes), and the ratio. Beside it, the stock SDK path measured in the same run on the same bus:
``PortHandler`` (busy-wait) + ``GroupSyncWrite.txPacket`` + ``GroupSyncRead.txRxPacket`` / ``fastSyncRead``.

Many servos (``--many N``, default 20; 0 skips it): ``play`` and ``teach --continuous`` at 100 Hz over the emulated
bus at 1 Mbps with a chain robot of N servos (``tests/backends/chain_robot.py``), through the player's own loops
(``player.playback.session.play``, ``player.teach.session.TeachSession``): ticks, late ticks (a tick starting more
than 10 % of a period late, the play loop's own definition), missed ticks, p50/p99 tick time (send + read, or
read alone for teach), and the CPU time per tick of this process and of the emulator's. Beside it, the same paced 100 Hz loop on the stock SDK path (a Sync Write + Fast Sync
Read per tick for play, in the player's order: read, then send; the Fast Sync Read alone for teach) with nothing else per tick: the reference for what
the bus and SDK take.

Targets: the rate at 1 Mbps with Fast Sync Read >= 95 % of the wire-time limit at <= 0.1 ms host CPU a cycle
(issue 25; the limit does not yet leave out the emulator's own reply time); >= 90 % in the other three modes; no
missed tick in the many-servo case.

``--quick`` runs the same loops on the same emulator with 50 cycles per mode and the many-servo motion 0.2 times
as long (its swing shrunk so that velocities and accelerations stay within the limits).

Run: ``.venv/bin/python tests/benchmarks/dynamixel_rate.py [--cycles N] [--many N] [--many-only] [--quick]
[--json FILE]``. The machine is shared: the emulator
is a Python process that the OS may schedule late, so figures vary; ratios printed in one run are comparable. The
load average is printed before and after: figures taken with a load above the core count say little about the
wire-time ratio (both loops then wait for the CPU, not for the wire).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler
from figures import Report, Target, add_options, print_figures

from player.backends.dynamixel.backend import DynamixelBackend
from player.backends.dynamixel.control_table import GOAL_POSITION, PRESENT_VELOCITY_POSITION, encode_unsigned
from player.backends.dynamixel.wire_time import cycle_bytes, cycle_wire_time_s
from player.robot import Robot, load_robot
from sim.bus.testing import start_emulator

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from tests.backends.chain_robot import animation_yaml, hand_yaml, write_chain_robot  # noqa: E402

#: The play loop's definition of a late tick (player.playback.loop.LATE_FRACTION).
LATE_FRACTION = 0.1
RATE_HZ = 100.0
#: How much shorter the many-servo motion is with --quick.
QUICK_TIME_SCALE = 0.2


def rate_targets(baud: int, fast: bool) -> tuple[Target, Target | None]:
    """The targets of one mode: (achieved rate / wire-time limit, host CPU ms per cycle or None)."""
    if baud == 1_000_000 and fast:
        return Target(">=", 0.95, of="ratio"), Target("<=", 0.1)
    return Target(">=", 0.90, of="ratio"), None


def many_animation(n: int, time_scale: float) -> str:
    """The chain animation of :func:`animation_yaml`, its key times scaled by ``time_scale``.

    The values are scaled by ``time_scale ** 2``, so that the accelerations stay as they are and the velocities
    shrink: a shorter motion stays within the joints' limits.
    """
    text = animation_yaml(n)
    if time_scale == 1.0:
        return text
    document = yaml.safe_load(text)
    for track in document["tracks"].values():
        track["keys"] = [[t * time_scale, v * time_scale**2] for t, v in track["keys"]]
    return str(yaml.safe_dump(document, sort_keys=False))


@dataclasses.dataclass
class Measured:
    rate_hz: float
    cpu_ms: float
    failures: int


def measure(cycle: Callable[[], bool], cycles: int) -> Measured:
    for _ in range(20):  # warm up
        cycle()
    failures = 0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(cycles):
        failures += not cycle()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return Measured(cycles / wall, cpu / cycles * 1000, failures)


def ours(robot: Robot, port: str, baud: int, fast: bool, cycles: int) -> Measured:
    robot = dataclasses.replace(robot, bus=dataclasses.replace(robot.bus, fast_sync_read=fast))
    with DynamixelBackend(robot, port=port, baud=baud, dt=0.01) as backend:
        assert backend.fast_sync_read is fast
        goal = list(backend.read().positions)

        def cycle() -> bool:
            backend.send(goal)
            backend.read()
            return True

        result = measure(cycle, cycles)
        stats = backend.stats()
        result.failures = int(stats["failed_ticks"] + stats["read_retries"])
        return result


def stock_sdk(robot: Robot, port_name: str, baud: int, fast: bool, cycles: int) -> Measured:
    port = PortHandler(port_name)
    port.setBaudRate(baud)
    handler = PacketHandler(2.0)
    ids = [j.servo.id for j in robot.joints]
    writer = GroupSyncWrite(port, handler, GOAL_POSITION.address, GOAL_POSITION.size)
    reader = GroupSyncRead(port, handler, PRESENT_VELOCITY_POSITION.address, PRESENT_VELOCITY_POSITION.size)
    for servo_id in ids:
        writer.addParam(servo_id, encode_unsigned(2048, 4))
        reader.addParam(servo_id)
    goals = {}
    reader.txRxPacket()
    for servo_id in ids:
        goals[servo_id] = encode_unsigned(reader.getData(servo_id, 132, 4), 4)

    def cycle() -> bool:
        for servo_id in ids:
            writer.changeParam(servo_id, goals[servo_id])
        writer.txPacket()
        try:
            result = reader.fastSyncRead() if fast else reader.txRxPacket()
            for servo_id in ids:
                reader.getData(servo_id, 128, 4)
                reader.getData(servo_id, 132, 4)
        except IndexError:
            port.is_using = False
            return False
        return bool(result == COMM_SUCCESS)

    try:
        return measure(cycle, cycles)
    finally:
        port.closePort()


@dataclasses.dataclass
class Paced:
    """A paced 100 Hz run: what the loop kept and how long each tick's bus work took."""

    ticks: int
    late: int
    missed: int
    p50_ms: float
    p99_ms: float
    failures: int
    host_cpu_ms: float = math.nan
    emulator_cpu_ms: float = math.nan


class CpuMeter:
    """CPU time per tick of this process and of the emulator process over a block of ticks."""

    def __init__(self, emulator_pid: int) -> None:
        self.pid = emulator_pid
        self.host = self.emulator = 0.0

    def _emulator_s(self) -> float:
        fields = Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def __enter__(self) -> CpuMeter:
        self._host0, self._emulator0 = time.process_time(), self._emulator_s()
        return self

    def __exit__(self, *_: object) -> None:
        self.host = time.process_time() - self._host0
        self.emulator = self._emulator_s() - self._emulator0

    def per_tick(self, paced: Paced) -> Paced:
        """``paced`` with the CPU columns filled in (ms per tick)."""
        ticks = max(1, paced.ticks)
        return dataclasses.replace(
            paced, host_cpu_ms=self.host / ticks * 1000, emulator_cpu_ms=self.emulator / ticks * 1000
        )


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(q * len(ordered)) - 1)] * 1000 if ordered else math.nan


def _paced(durations: list[float], starts: list[float], failures: int, dt: float) -> Paced:
    """Late and missed ticks from the measured start times of each tick's bus work, deadlines k * dt apart.

    Deadline indices follow the player's loops: the next deadline, or the last one passed when a tick overran by
    more than a period (the skipped ones are missed).
    """
    late = missed = 0
    k = 0
    for i, start in enumerate(starts):
        if i:
            due = max(k + 1, math.floor((start - starts[0]) / dt))
            missed += due - k - 1
            k = due
        if start - (starts[0] + k * dt) > LATE_FRACTION * dt:
            late += 1
    return Paced(
        len(starts), late, missed, _percentile(durations, 0.5), _percentile(durations, 0.99), failures
    )


def _timed(
    backend: DynamixelBackend, starts: list[float], durations: list[float], *, with_send: bool
) -> None:
    """Record when each tick's bus work starts and how long it takes (its read, plus its send when it sends).

    The play loop reads first, then sends the new goals: a tick's bus time is its read plus the send after it.
    """
    send, read = backend.send, backend.read

    def timed_send(positions):  # type: ignore[no-untyped-def]
        start = time.perf_counter()
        send(positions)
        if durations:
            durations[-1] += time.perf_counter() - start

    def timed_read():  # type: ignore[no-untyped-def]
        start = time.perf_counter()
        state = read()
        starts.append(start)
        durations.append(time.perf_counter() - start)
        return state

    if with_send:
        backend.send = timed_send  # type: ignore[method-assign]
    backend.read = timed_read  # type: ignore[method-assign]


def ours_play(robot: Robot, port: str, animation: Path, emulator_pid: int) -> Paced:
    from player.animation import load_animation
    from player.playback.session import plan, play

    the_plan = plan(load_animation(animation), robot)
    starts: list[float] = []
    durations: list[float] = []
    with DynamixelBackend(robot, port=port, dt=1 / RATE_HZ) as backend:
        _timed(backend, starts, durations, with_send=True)
        with CpuMeter(emulator_pid) as cpu:
            summary = play(the_plan, backend)
        stats = backend.stats()
    measured = _paced(durations, starts, int(stats["failed_ticks"]), 1 / RATE_HZ)
    # The loop's own count is the authority for late and missed ticks; the durations are ours.
    measured = dataclasses.replace(
        measured, ticks=summary.ticks, late=summary.late_ticks, missed=summary.missed_ticks
    )
    return cpu.per_tick(measured)


def ours_teach(robot: Robot, port: str, seconds: float, out: Path, emulator_pid: int) -> Paced:
    from player.teach.session import TeachSession

    starts: list[float] = []
    durations: list[float] = []
    first: list[int] = []  # the index of the capture loop's first read (run() reads once before it)

    def on_status(_status: object) -> None:
        if not first:
            first.append(len(starts) - 1)

    with DynamixelBackend(robot, port=port, dt=1 / RATE_HZ) as backend:
        session = TeachSession(
            backend,
            robot,
            None,
            out,
            mode="continuous",
            rate_hz=RATE_HZ,
            duration_s=seconds,
            on_status=on_status,
        )
        _timed(backend, starts, durations, with_send=False)
        with CpuMeter(emulator_pid) as cpu:
            result = session.run()
        stats = backend.stats()
    if result.stop_reason != "duration":
        print(f"  teach stopped early: {result.stop_reason}")
    k = first[0] if first else 0
    return cpu.per_tick(_paced(durations[k:], starts[k:], int(stats["failed_ticks"]), 1 / RATE_HZ))


def stock_paced(robot: Robot, port_name: str, seconds: float, emulator_pid: int, *, with_send: bool) -> Paced:
    """The stock SDK path paced at 100 Hz: Sync Write (play) + Fast Sync Read per tick, nothing else."""
    port = PortHandler(port_name)
    port.setBaudRate(robot.bus.baud)
    handler = PacketHandler(2.0)
    ids = [j.require_servo().id for j in robot.joints]
    writer = GroupSyncWrite(port, handler, GOAL_POSITION.address, GOAL_POSITION.size)
    reader = GroupSyncRead(port, handler, PRESENT_VELOCITY_POSITION.address, PRESENT_VELOCITY_POSITION.size)
    for servo_id in ids:
        reader.addParam(servo_id)
    reader.fastSyncRead()
    for servo_id in ids:
        writer.addParam(servo_id, encode_unsigned(reader.getData(servo_id, 132, 4), 4))
    dt = 1 / RATE_HZ
    starts: list[float] = []
    durations: list[float] = []
    failures = 0
    t0 = time.perf_counter()
    k = 0
    cpu = CpuMeter(emulator_pid).__enter__()
    try:
        while time.perf_counter() - t0 < seconds:
            deadline = t0 + k * dt
            time.sleep(max(0.0, deadline - time.perf_counter()))
            start = time.perf_counter()
            try:  # the player's order: read the present state, then send the new goals
                ok = reader.fastSyncRead() == COMM_SUCCESS
                for servo_id in ids:
                    reader.getData(servo_id, 132, 4)
            except IndexError:
                port.is_using = False
                ok = False
            if with_send:
                writer.txPacket()
            failures += not ok
            starts.append(start)
            durations.append(time.perf_counter() - start)
            k = max(k + 1, math.floor((time.perf_counter() - t0) / dt))
    finally:
        cpu.__exit__()
        port.closePort()
    return cpu.per_tick(_paced(durations, starts, failures, dt))


def many_servos(n: int, report: Report, time_scale: float = 1.0) -> None:
    """Play and teach with ``n`` servos at 100 Hz, 1 Mbps: ours (the player's loops) beside the stock SDK."""
    baud = 1_000_000
    wire_ms = cycle_wire_time_s(n, baud, fast=True) * 1000
    read_wire_ms = (cycle_bytes(n, fast=True).read_request + cycle_bytes(n, fast=True).read_replies) * 0.01
    print(
        f"\n{n} servos at {baud} bit/s, {RATE_HZ:g} Hz (chain robot, Fast Sync Read of velocity+position): "
        f"wire time per tick {wire_ms:.2f} ms with the Sync Write, {read_wire_ms:.2f} ms for the read alone"
    )
    header = (
        f"{'':>6} {'who':>9} {'ticks':>6} {'late':>5} {'missed':>6} {'p50 ms':>7} {'p99 ms':>7} {'fail':>4} "
        f"{'cpu host':>8} {'cpu emu':>7} | {'p50 ratio':>9} {'p99 ratio':>9}  (ours / stock)"
    )
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory(prefix="rate-many-") as tmp:
        folder = Path(tmp)
        robot_path = write_chain_robot(folder, n)
        robot = load_robot(robot_path)
        animation = folder / "swing.yaml"
        animation.write_text(many_animation(n, time_scale))
        hand = folder / "hand.yaml"
        hand.write_text(hand_yaml(n))
        with start_emulator(robot_path, baud=baud, hand=hand) as emu:
            pid = emu.process.pid
            mine = ours_play(robot, emu.port, animation, pid)
            seconds = mine.ticks / RATE_HZ
            stock = stock_paced(robot, emu.port, seconds, pid, with_send=True)
            _row("play", mine, stock)
            _many_figures(report, f"{n} servos {RATE_HZ:g} Hz play", mine, stock)
            mine = ours_teach(robot, emu.port, seconds, folder / "take.yaml", pid)
        with start_emulator(
            robot_path, baud=baud, hand=hand
        ) as emu:  # torque is off after teach: a fresh bus
            stock = stock_paced(robot, emu.port, seconds, emu.process.pid, with_send=False)
            _row("teach", mine, stock)
            _many_figures(report, f"{n} servos {RATE_HZ:g} Hz teach", mine, stock)
            print(f"{'':>6} emulator: {emu.stats()}")


def _row(what: str, mine: Paced, stock: Paced) -> None:
    for who, m in (("ours", mine), ("stock SDK", stock)):
        ratios = ""
        if who == "ours":
            ratios = f"{mine.p50_ms / stock.p50_ms:>9.2f} {mine.p99_ms / stock.p99_ms:>9.2f}"
        print(
            f"{what if who == 'ours' else '':>6} {who:>9} {m.ticks:>6} {m.late:>5} {m.missed:>6} {m.p50_ms:>7.2f} "
            f"{m.p99_ms:>7.2f} {m.failures:>4} {m.host_cpu_ms:>8.2f} {m.emulator_cpu_ms:>7.2f} | {ratios}",
            flush=True,
        )


def _many_figures(report: Report, what: str, mine: Paced, stock: Paced) -> None:
    """The figures of one many-servo row, each beside the stock SDK's paced loop."""
    stock_sdk = "stock SDK"
    report.add(
        f"{what}: missed ticks",
        mine.missed,
        "ticks",
        reference=(stock_sdk, stock.missed),
        target=Target("<=", 0.0),
    )
    report.add(f"{what}: late ticks", mine.late, "ticks", reference=(stock_sdk, stock.late))
    report.add(f"{what}: p50 bus time a tick", mine.p50_ms, "ms", reference=(stock_sdk, stock.p50_ms))
    report.add(f"{what}: p99 bus time a tick", mine.p99_ms, "ms", reference=(stock_sdk, stock.p99_ms))
    report.add(f"{what}: host CPU a tick", mine.host_cpu_ms, "ms", reference=(stock_sdk, stock.host_cpu_ms))


def _load() -> str:
    try:
        return " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--cycles", type=int, default=None, help="cycles per measurement (default: 1500, 50 with --quick)"
    )
    parser.add_argument(
        "--many",
        type=int,
        default=20,
        help="servos of the many-servo case (default: %(default)s; 0 skips it)",
    )
    parser.add_argument("--many-only", action="store_true", help="run only the many-servo case")
    add_options(parser)
    args = parser.parse_args()
    cycles = args.cycles if args.cycles is not None else (50 if args.quick else 1500)
    time_scale = QUICK_TIME_SCALE if args.quick else 1.0
    report = Report("dynamixel_rate", quick=args.quick)
    robot = load_robot()
    n = len(robot.joints)
    print(f"load average before: {_load()} on {os.cpu_count()} cores")
    if args.many_only:
        many_servos(args.many, report, time_scale)
        print(f"load average after: {_load()}")
        _finish(report, args.json)
        return
    print(f"{n} servos, goal 4 B, present velocity+position 8 B, return delay 0, {cycles} cycles each\n")
    header = (
        f"{'baud':>9} {'read':>5} {'bytes':>6} {'wire limit':>11} | {'ours Hz':>8} {'ratio':>6} {'cpu ms':>7} "
        f"{'fail':>4} | {'stock SDK Hz':>12} {'ratio':>6} {'cpu ms':>7} {'fail':>4}"
    )
    print(header)
    print("-" * len(header))
    for baud in (1_000_000, 4_000_000):
        with start_emulator(baud=baud) as emu:
            for fast in (False, True):
                limit_hz = 1.0 / cycle_wire_time_s(n, baud, fast=fast)
                total = cycle_bytes(n, fast=fast).total
                mine = ours(robot, emu.port, baud, fast, cycles)
                stock = stock_sdk(robot, emu.port, baud, fast, cycles)
                print(
                    f"{baud:>9} {'FSR' if fast else 'SR':>5} {total:>6} {limit_hz:>8.0f} Hz | "
                    f"{mine.rate_hz:>8.0f} {mine.rate_hz / limit_hz:>6.1%} {mine.cpu_ms:>7.3f} {mine.failures:>4} | "
                    f"{stock.rate_hz:>12.0f} {stock.rate_hz / limit_hz:>6.1%} {stock.cpu_ms:>7.3f} {stock.failures:>4}",
                    flush=True,
                )
                mode = f"{n} servos {baud / 1e6:g} Mbps {'FSR' if fast else 'SR'}"
                rate_target, cpu_target = rate_targets(baud, fast)
                report.add(
                    f"{mode}: rate",
                    mine.rate_hz,
                    "Hz",
                    better="higher",
                    reference=("wire-time limit", limit_hz),
                    target=rate_target,
                )
                report.add(
                    f"{mode}: host CPU a cycle",
                    mine.cpu_ms,
                    "ms",
                    reference=("stock SDK", stock.cpu_ms),
                    target=cpu_target,
                )
            late = emu.stats().get("late_replies", 0)
            print(f"{'':>9} emulator replies written > 1 ms late (host CPU busy): {late}")
    if args.many:
        many_servos(args.many, report, time_scale)
    print(f"load average after: {_load()}")
    print(
        "\nratio = achieved rate / wire-time limit (target >= 95% and cpu <= 0.1 ms at 1 Mbps FSR, >= 90% otherwise);"
        "\ncpu ms = host CPU per cycle in this process; fail = failed or retried reads."
        "\nStock SDK = PortHandler busy-wait + Group* classes, same bus, same run."
    )
    _finish(report, args.json)


def _finish(report: Report, path: Path | None) -> None:
    print()
    print_figures(report)
    report.write(path)


if __name__ == "__main__":
    main()
