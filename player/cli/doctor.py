"""``player doctor``: check a Dynamixel bus for what limits the control rate, and measure the rate it achieves."""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from typing import TYPE_CHECKING

from player.cli import common_options
from player.errors import InputError

if TYPE_CHECKING:
    from player.backends.dynamixel.bus import ServoBus

EPILOG = """\
Checks, in order: the USB adapter's latency timer (Linux FTDI default 16 ms: every reply waits for it), that
every servo of the robot answers at the baud rate with the right model (and in time: a servo whose reply comes
after the allowance is reported as answering late, with the delay measured, and the allowance grows to cover it), the servos' Return Delay Time (factory
500 us, paid once per servo per sync read; the player sets it to bus.return_delay_us on connect), a tripped bus
watchdog (a player that was killed while torque was on: the servo stopped, safe, and ignores goals until the
watchdog is cleared; the next play or teach clears it on connect), the baud rate,
the firmware needed for Fast Sync Read (X430/X540 >= 45, X330 >= 46), and the measured round trip of one
control cycle (Sync Write + Sync Read, and + Fast Sync Read where supported) beside the wire-time limit.
A servo whose Hardware Error Status is set (overload, overheating, input voltage, electrical shock, motor
encoder) fails: the error latches, with torque off, until the servo reboots; power-cycle it, or give --reboot ID
to send it the Reboot instruction before the checks (its RAM returns to defaults; nothing moves).
The measurement writes each servo's own Profile Velocity back to it (same size as a goal): nothing moves.
Exit status 1 when a check fails (warnings do not fail), 2 for bad input (e.g. --port naming no serial device).

examples:
  player doctor --port /dev/ttyUSB0
  player doctor --port /dev/ttyUSB0 --robot my_arm.yaml --rate 200
  player doctor --port /dev/ttyUSB0 --reboot 2      reboot servo 2 (clears its hardware error), then check
"""

OK, WARN, FAIL, INFO = "ok", "warn", "FAIL", "info"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``doctor`` subcommand."""
    parser = subparsers.add_parser(
        "doctor",
        parents=[common_options()],
        help="check a Dynamixel bus (latency timer, return delay, baud, firmware) and measure its control rate",
        description="Diagnose a Dynamixel bus for the configured robot and measure the control rate it achieves.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    parser.add_argument(
        "--robot", help="robot description (default: the shipped simulated arm, sim_arm (`player list`))"
    )
    parser.add_argument("--baud", type=int, help="baud rate in bit/s (default: the robot file's bus.baud)")
    parser.add_argument(
        "--reboot",
        type=int,
        action="append",
        default=[],
        metavar="ID",
        help="send servo ID the Reboot instruction first: clears a latched hardware error (repeatable)",
    )
    parser.add_argument(
        "--rate",
        type=_positive_number,
        default=100.0,
        help="control rate the player must sustain, Hz (default: %(default)s)",
    )
    parser.add_argument(
        "--cycles",
        type=_positive_integer,
        default=200,
        help="cycles per round-trip measurement (default: %(default)s)",
    )
    parser.set_defaults(run=run)


def _positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, found {text!r}")
    return value


def _positive_integer(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, found {text!r}")
    return value


def percentile(values: list[float], fraction: float) -> float:
    """Nearest-rank percentile: the smallest value with at least ``fraction`` of ``values`` at or below it."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(fraction * len(ordered)) - 1)]


class Report:
    """Collects check lines; prints them as they come."""

    def __init__(self) -> None:
        self.failed = False
        self.warnings = 0

    def line(self, status: str, check: str, text: str) -> None:
        """Print one check result."""
        self.failed |= status == FAIL
        self.warnings += status == WARN
        print(f"[{status:>4}] {check:<14} {text}", flush=True)

    def result(self) -> str:
        """The closing line."""
        if self.failed:
            return "result: FAILED"
        if self.warnings:
            return f"result: passed with {self.warnings} warning(s)"
        return "result: all checks passed"


def run(args: argparse.Namespace) -> int:
    """Run every check; exit 1 if any failed."""
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import (
        BUS_WATCHDOG,
        HARDWARE_ERROR_STATUS,
        MODELS,
        RETURN_DELAY_TIME,
        RETURN_DELAY_UNIT_US,
        WATCHDOG_TRIPPED,
        decode_hardware_error,
        model_name,
    )
    from player.backends.dynamixel.lock import PortLock
    from player.errors import CommunicationError
    from player.robot import load_robot

    robot = load_robot(args.robot)
    baud = args.baud or robot.bus.baud
    names = {j.require_servo().id: j.name for j in robot.joints}
    unknown = [i for i in args.reboot if i not in names]
    if unknown:
        raise InputError(
            f"servo {unknown[0]} is not in {robot.source}; expected one of: {', '.join(map(str, sorted(names)))}",
            field="--reboot",
        )
    # Refuse a path that is no serial device (exit 2), and a bad baud, before printing anything.
    lock = PortLock(args.port)
    lock.acquire()
    try:
        bus = ServoBus(args.port, baud, names=names)
    except BaseException:
        lock.release()
        raise
    report = Report()
    try:
        print(
            f"robot {robot.name} ({robot.source}), {len(robot.joints)} servos, port {args.port}, {baud} baud"
        )
        _check_latency_timer(args.port, report)
        bus.open()
        for servo_id in args.reboot:
            _reboot(bus, servo_id, report)
        present: list[int] = []
        wanted = robot.bus.return_delay_us
        firmware_ok = True
        for joint in robot.joints:
            servo_id, model = joint.require_servo().id, MODELS[joint.require_servo().model]
            ping = bus.ping(servo_id)
            label = bus.describe(servo_id)
            if ping is None:
                report.line(
                    FAIL, "servo", f"{label} does not answer at {baud} baud (try `player scan --all-bauds`)"
                )
                continue
            if bus.late_reply_ms is not None:
                report.line(
                    WARN,
                    "servo",
                    f"{label} answers late: its reply came {bus.late_reply_ms:.1f} ms after the request, "
                    f"{bus.reply_allowance_ms:.1f} ms were allowed; allowing {bus.port.latency_ms:g} ms of latency "
                    "from now on (an adapter latency timer above 1 ms, a loaded host, or a long Return Delay Time)",
                )
            if ping.model_number != model.model_number:
                report.line(
                    FAIL, "servo", f"{label} is a {model_name(ping.model_number)}, expected {model.name}"
                )
                continue
            try:
                rdt_us = bus.read(servo_id, RETURN_DELAY_TIME) * RETURN_DELAY_UNIT_US
            except CommunicationError as exc:
                # Status Return Level 0 answers Ping only; the player sets it to 2 on connect (RAM).
                report.line(
                    WARN,
                    "servo",
                    f"{label} {model.name} firmware {ping.firmware} answers Ping but not Read ({exc}): "
                    "Status Return Level 0? the player sets it to 2 on connect; left out of the measurement",
                )
                continue
            present.append(servo_id)
            try:
                hardware_error = bus.read(servo_id, HARDWARE_ERROR_STATUS)
            except CommunicationError:
                hardware_error = 0
            if hardware_error:
                report.line(
                    FAIL,
                    "hardware",
                    f"{label}: hardware error {', '.join(decode_hardware_error(hardware_error))} (Hardware Error "
                    "Status 70): torque stays off until the servo reboots; power-cycle it, or run "
                    f"`player doctor --port {args.port} --reboot {servo_id}`",
                )
            try:
                tripped = bus.read(servo_id, BUS_WATCHDOG) == WATCHDOG_TRIPPED
            except CommunicationError:
                tripped = False
            if tripped:
                report.line(
                    WARN,
                    "watchdog",
                    f"{label}: bus watchdog tripped (reads 255): a player stopped talking while torque was on "
                    "(killed or crashed); the servo stopped where it was and ignores goals until 0 is written to "
                    "Bus Watchdog (98). `player play` and `player teach` clear it on connect",
                )
            fast = model.supports_fast_sync_read(ping.firmware)
            firmware_ok &= fast
            notes = []
            if not fast:
                notes.append(
                    f"Fast Sync Read needs firmware >= {model.fast_sync_read_firmware}: plain Sync Read"
                )
            if rdt_us != wanted:
                notes.append(f"the player sets return delay {wanted} us on connect")
            report.line(
                WARN if notes else OK,
                "servo",
                f"{label} {model.name} firmware {ping.firmware}, return delay {rdt_us} us"
                + (f" ({'; '.join(notes)})" if notes else ""),
            )
        if baud < 1_000_000:
            report.line(
                WARN, "baud", f"{baud} baud: wire time alone limits the loop; 1 Mbps or more is recommended"
            )
        else:
            report.line(OK, "baud", f"{baud} baud")
        fast = firmware_ok and robot.bus.fast_sync_read
        _check_rate(len(robot.joints), baud, fast, wanted, args.rate, report)
        if present:
            _measure(bus, present, baud, fast, wanted, args, report)
    finally:
        bus.close()
        lock.release()
    print(report.result())
    return 1 if report.failed else 0


def _check_latency_timer(port: str, report: Report) -> None:
    from player.backends.dynamixel.port import adapter_latency_ms, latency_timer_path

    latency = adapter_latency_ms(port)
    sysfs = latency_timer_path(port)
    if latency is None:
        if "/pts/" in os.path.realpath(port):  # a pty has no sysfs entry: naming a path would mislead
            report.line(INFO, "latency timer", "none: a pseudo-terminal (emulator?)")
        else:
            report.line(INFO, "latency timer", f"none: not a USB-serial adapter ({sysfs} does not exist)")
    elif latency <= 1:
        report.line(OK, "latency timer", f"{latency} ms ({sysfs})")
    else:
        report.line(
            FAIL,
            "latency timer",
            f"{latency} ms: every reply waits up to {latency} ms in the adapter. Fix now: "
            f'echo 1 | sudo tee {sysfs}; for good: a udev rule that sets ATTR{{device/latency_timer}}="1"',
        )


#: How long a rebooted servo may take to answer again (s); X-series servos boot in well under a second.
REBOOT_WAIT_S = 3.0


def _reboot(bus: ServoBus, servo_id: int, report: Report) -> None:
    from player.backends.dynamixel.control_table import HARDWARE_ERROR_STATUS, decode_hardware_error
    from player.errors import CommunicationError

    label = bus.describe(servo_id)
    try:
        before = bus.read(servo_id, HARDWARE_ERROR_STATUS)
        bus.reboot(servo_id)
    except CommunicationError as exc:
        report.line(FAIL, "reboot", f"{label}: {exc}")
        return
    deadline = time.monotonic() + REBOOT_WAIT_S
    while bus.ping(servo_id) is None:
        if time.monotonic() > deadline:
            report.line(FAIL, "reboot", f"{label} sent Reboot but does not answer after {REBOOT_WAIT_S:g} s")
            return
    cleared = f", hardware error {', '.join(decode_hardware_error(before))} cleared" if before else ""
    report.line(OK, "reboot", f"{label} rebooted (RAM back to defaults{cleared})")


def _check_rate(
    servos: int, baud: int, fast: bool, return_delay_us: int, rate: float, report: Report
) -> None:
    """The pre-flight's rate rule, as ``play`` applies it: FAIL exactly where ``play`` would refuse the rate."""
    from player.backends.dynamixel.wire_time import highest_rate_hz, rate_refusal

    mode = "Fast Sync Read" if fast else "Sync Read"
    why = rate_refusal(servos, baud, rate, fast=fast, return_delay_us=return_delay_us)
    if why is not None:
        report.line(
            FAIL, "rate", f"{rate:g} Hz: {why} ({mode}); play refuses it: lower --rate or raise the baud"
        )
        return
    highest = highest_rate_hz(servos, baud, fast=fast, return_delay_us=return_delay_us)
    report.line(OK, "rate", f"{rate:g} Hz fits: up to {highest:.0f} Hz for {servos} servos with {mode}")


def _measure(
    bus: ServoBus,
    ids: list[int],
    baud: int,
    fast_ok: bool,
    wanted_rdt_us: int,
    args: argparse.Namespace,
    report: Report,
) -> None:
    from player.backends.dynamixel.bus import SyncReadFailure
    from player.backends.dynamixel.control_table import (
        PRESENT_VELOCITY_POSITION,
        PROFILE_VELOCITY,
        RETURN_DELAY_TIME,
    )
    from player.backends.dynamixel.wire_time import cycle_wire_time_s

    # Write each servo's own Profile Velocity back (4 bytes like a goal, harmless): the real tick's byte count.
    values = [bus.read(i, PROFILE_VELOCITY) for i in ids]
    rdt_us = max(bus.read(i, RETURN_DELAY_TIME) for i in ids) * 2
    writer = bus.sync_writer(PROFILE_VELOCITY, ids)
    for fast in (False, True) if fast_ok else (False,):
        reader = bus.sync_reader(PRESENT_VELOCITY_POSITION, ids, fast=fast, return_delay_us=rdt_us)
        times: list[float] = []
        failures = 0
        for _ in range(args.cycles):
            start = time.perf_counter()
            writer.send(values)
            try:
                reader.read()
            except SyncReadFailure:
                failures += 1
                continue
            times.append(time.perf_counter() - start)
        name = "SW + FSR" if fast else "SW + SR"
        limit_s = cycle_wire_time_s(len(ids), baud, fast=fast, return_delay_us=rdt_us)
        if not times:
            report.line(FAIL, "round trip", f"{name}: every one of {args.cycles} cycles failed")
            continue
        mean = statistics.fmean(times)
        p99 = percentile(times, 0.99)
        achievable = 1.0 / mean
        failed_share = failures / args.cycles
        # The verdict on the rate is the pre-flight's rule (the "rate" line); a measurement only warns: it runs
        # at the servos' present return delay, and plain Sync Read is measured also where play uses Fast.
        played = fast_ok == fast
        slow = played and achievable < args.rate
        lossy = failed_share > 0.05 and failures > 2  # dropped or corrupt replies: cabling, termination, baud
        status = FAIL if lossy else WARN if failures or slow else OK
        note = "; slower than the rate: play may miss ticks" if slow else ""
        report.line(
            status,
            "round trip",
            f"{name}: mean {mean * 1000:.2f} ms, p99 {p99 * 1000:.2f} ms, {failures} failed of {args.cycles} -> "
            f"~{achievable:.0f} Hz achievable (wire-time limit {1 / limit_s:.0f} Hz = {achievable * limit_s:.0%}; "
            f"needed {args.rate:g} Hz){note}",
        )
        if rdt_us != wanted_rdt_us:
            projected = cycle_wire_time_s(len(ids), baud, fast=fast, return_delay_us=wanted_rdt_us)
            report.line(
                INFO,
                "round trip",
                f"{name}: with return delay {wanted_rdt_us} us (set on connect) the wire-time limit is {1 / projected:.0f} Hz",
            )
