"""Control rate of the Dynamixel backend over the emulated bus, beside the wire-time limit.

For 6 servos at 1 Mbps and 4 Mbps (wire time emulated by the bus emulator: 10 bits per byte, Return Delay Time
0 as the backend configures it), one cycle = ``send()`` (one Sync Write of goal positions) + ``read()`` (one
Sync Read, or one Fast Sync Read, of present velocity + position, 8 bytes per servo). Reported per mode:
achieved cycles per second, host CPU per cycle (``time.process_time``: this process only, the emulator runs in
its own), the wire-time limit computed from the packet sizes (SW 14+5N, SR 14+N, SR replies N*(11+8), FSR
reply 8+N*(8+4) bytes), and the ratio. Beside it, the stock SDK path measured in the same run on the same bus:
``PortHandler`` (busy-wait) + ``GroupSyncWrite.txPacket`` + ``GroupSyncRead.txRxPacket`` / ``fastSyncRead``.

Run: ``.venv/bin/python tests/benchmarks/dynamixel_rate.py [--cycles N]``. The machine is shared: the emulator
is a Python process that the OS may schedule late, so figures vary; ratios printed in one run are comparable. The
load average is printed before and after: figures taken with a load above the core count say little about the
wire-time ratio (both loops then wait for the CPU, not for the wire).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Callable

from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler

from player.backends.dynamixel.backend import DynamixelBackend
from player.backends.dynamixel.control_table import GOAL_POSITION, PRESENT_VELOCITY_POSITION, encode_unsigned
from player.backends.dynamixel.wire_time import cycle_bytes, cycle_wire_time_s
from player.robot import Robot, load_robot
from sim.bus.testing import start_emulator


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
        "--cycles", type=int, default=1500, help="cycles per measurement (default: %(default)s)"
    )
    args = parser.parse_args()
    robot = load_robot()
    n = len(robot.joints)
    print(f"load average before: {_load()} on {os.cpu_count()} cores")
    print(f"{n} servos, goal 4 B, present velocity+position 8 B, return delay 0, {args.cycles} cycles each\n")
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
                mine = ours(robot, emu.port, baud, fast, args.cycles)
                stock = stock_sdk(robot, emu.port, baud, fast, args.cycles)
                print(
                    f"{baud:>9} {'FSR' if fast else 'SR':>5} {total:>6} {limit_hz:>8.0f} Hz | "
                    f"{mine.rate_hz:>8.0f} {mine.rate_hz / limit_hz:>6.1%} {mine.cpu_ms:>7.3f} {mine.failures:>4} | "
                    f"{stock.rate_hz:>12.0f} {stock.rate_hz / limit_hz:>6.1%} {stock.cpu_ms:>7.3f} {stock.failures:>4}",
                    flush=True,
                )
            late = emu.stats().get("late_replies", 0)
            print(f"{'':>9} emulator replies written > 1 ms late (host CPU busy): {late}")
    print(f"load average after: {_load()}")
    print(
        "\nratio = achieved rate / wire-time limit (target >= 90%); cpu ms = host CPU per cycle in this process;"
        "\nfail = failed or retried reads. Stock SDK = PortHandler busy-wait + Group* classes, same bus, same run."
    )


if __name__ == "__main__":
    main()
