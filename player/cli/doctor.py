"""``player doctor``: check a Dynamixel bus for what limits the control rate, and measure the rate it achieves."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from player.cli import common_options

if TYPE_CHECKING:
    from player.backends.dynamixel import DoctorReport, Finding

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


def run(args: argparse.Namespace) -> int:
    """Run every check, printing each finding as it comes; exit 1 if any failed."""
    from player.backends.dynamixel import diagnose
    from player.robot import load_robot

    robot = load_robot(args.robot)
    baud = args.baud or robot.bus.baud
    header = f"robot {robot.name} ({robot.source}), {len(robot.joints)} servos, port {args.port}, {baud} baud"
    printed: list[Finding] = []

    def show(finding: Finding) -> None:
        if not printed:  # the port and the baud were accepted: a refusal of them comes alone
            print(header)
        printed.append(finding)
        print(f"[{finding.status:>4}] {finding.check:<14} {_text(finding, args.port)}", flush=True)

    report = diagnose(
        robot, args.port, baud, reboot=args.reboot, rate=args.rate, cycles=args.cycles, on_finding=show
    )
    print(_result(report))
    return 1 if report.failed else 0


def _text(finding: Finding, port: str) -> str:
    """The finding's text, with its remedy as the command that applies it."""
    if finding.remedy == "scan_every_baud":
        return f"{finding.text} (try `player scan --all-bauds`)"
    if finding.remedy == "reboot":
        return f"{finding.text}; power-cycle it, or run `player doctor --port {port} --reboot {finding.servo_id}`"
    if finding.remedy == "lower_rate":
        return f"{finding.text}: lower --rate or raise the baud"
    return finding.text


def _result(report: DoctorReport) -> str:
    """The closing line."""
    if report.failed:
        return "result: FAILED"
    if report.warnings:
        return f"result: passed with {report.warnings} warning(s)"
    return "result: all checks passed"
