"""``player calibrate``: measure each joint's lag and gravity offset, and write ``lag_s`` into the robot file."""

from __future__ import annotations

import argparse
import math
import sys
import threading
from typing import TYPE_CHECKING, Any

from player.errors import InputError, UnknownNameError

if TYPE_CHECKING:
    from player.playback.loop import PlaybackSummary

DESCRIPTION = """\
Measure each joint's servo lag (what `play --lead auto` sends ahead by) and its static gravity offset, one joint
at a time while the others hold, and write lag_s into the robot file.

Each joint in turn: held at a safe centre (where it stands, moved inside its limits) for --hold seconds, then a
small sine around it (8 deg for a hinge, 5 mm for a slide, smaller where the joint's range or speed and
acceleration limits need it) that fades in over one period, runs --cycles full periods at --frequency Hz, and
fades out. Everything goes through the same safety filter as `player play`: a soft start from the present pose,
limits on every tick, and Ctrl-C decelerates to a stop (a second Ctrl-C aborts); nothing is written then.

lag: the phase of the measured position behind the command over the full periods (a least-squares sine fit),
  without the half tick a controller's hold adds (dt / 2), as the robot file's lag_s is defined: the servo's
  own lag, the same at every control rate.
gravity offset: the mean of measured minus commanded position over the second half of the hold, in the joint's
  unit (deg, or mm for a slide): the sag `play --gravity-feedforward` compensates.

The robot file is edited in place, atomically, keeping its comments and layout: an existing lag_s is replaced
where it stands, a missing one is added as the joint's first field. The shipped robot file is never rewritten:
copy it and pass --robot COPY.
"""

EPILOG = """\
examples:
  player calibrate --robot my_arm.yaml                          every joint on the simulated arm, lag_s written
  player calibrate --robot my_arm.yaml --dry-run                measure and print only
  player calibrate --robot my_arm.yaml --backend dynamixel --port /dev/ttyUSB0 --joints shoulder,elbow
  player calibrate --robot my_arm.yaml --frequency 1 --cycles 6 --amplitude 5

The simulated arm runs as fast as it computes; servos on a bus run in real time (about 13 s per joint with the
defaults). Exit codes: 0 measured (and written), 1 stopped early (nothing written), 2 bad input.
"""


def register(subparsers: Any) -> None:
    """Add the ``calibrate`` subcommand."""
    from player.cli import common_options
    from player.cli.playing import add_robot_argument, add_rt_priority_argument

    parser = subparsers.add_parser(
        "calibrate",
        parents=[common_options()],
        help="measure each joint's lag and gravity offset; write lag_s into the robot file",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_robot_argument(parser)
    parser.add_argument(
        "--backend",
        choices=("sim", "dynamixel"),
        default="sim",
        help="the simulated arm (default) or Dynamixel servos",
    )
    parser.add_argument("--port", help="serial port for --backend dynamixel (default: from the robot file)")
    parser.add_argument(
        "--baud", type=int, help="baud rate for --backend dynamixel (default: from the robot file)"
    )
    parser.add_argument(
        "--joints", metavar="a,b,...", help="comma-separated joints to measure, in that order (default: all)"
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="measure and print; do not write the robot file"
    )
    parser.add_argument(
        "--rate", type=float, default=100.0, metavar="HZ", help="control rate, Hz (default: %(default)s)"
    )
    parser.add_argument(
        "--frequency",
        type=float,
        default=0.5,
        metavar="HZ",
        help="the sine's frequency, Hz (default: %(default)s)",
    )
    parser.add_argument(
        "--cycles",
        type=int,
        default=4,
        metavar="N",
        help="full-amplitude periods measured (default: %(default)s)",
    )
    parser.add_argument(
        "--amplitude",
        type=float,
        default=None,
        metavar="A",
        help="the sine's amplitude: degrees for a hinge, millimetres for a slide joint (default: 8 deg, 5 mm; "
        "less where the limits need it)",
    )
    parser.add_argument(
        "--hold", type=float, default=1.0, metavar="S", help="hold before each sine, s (default: %(default)s)"
    )
    add_rt_priority_argument(parser)
    parser.add_argument("--quiet", action="store_true", help="print only the table")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``player calibrate``."""
    from player.backends.registry import open_backend
    from player.cli.playing import check_bus, set_realtime_priority
    from player.playback.calibration import ExcitationSettings, calibrate
    from player.playback.clock import FakeClock, MonotonicClock
    from player.robot import default_robot_path, load_robot
    from player.robot.edit import set_joint_field, with_joint_field
    from player.signals import smooth_stop

    robot = load_robot(args.robot)
    joints = [j.strip() for j in args.joints.split(",") if j.strip()] if args.joints else None
    if args.joints is not None and not joints:
        raise InputError("expected joint names separated by commas", field="--joints")
    for name in joints or ():  # before anything else names a field of the robot file for it
        if name not in robot.joint_names:
            raise UnknownNameError("joint", name, robot.joint_names, field="--joints")
    settings = ExcitationSettings(
        frequency_hz=args.frequency,
        cycles=args.cycles,
        amplitude_rad=None if args.amplitude is None else math.radians(args.amplitude),
        amplitude_m=None if args.amplitude is None else args.amplitude / 1000.0,
        hold_s=args.hold,
        rate=args.rate,
    )
    settings.validate()
    shipped = args.robot is None or _same(robot.source, default_robot_path())
    write = not args.dry_run and not shipped
    if write:
        # Check that the edit can be made before anything moves (with placeholder values).
        from player.animation.schema import read_text
        from player.errors import RobotConfigError

        text = read_text(robot.source, RobotConfigError)
        with_joint_field(text, "lag_s", {n: "0.0" for n in (joints or robot.joint_names)}, robot.source)
    if args.backend == "sim" and (args.port is not None or args.baud is not None):
        raise InputError("--port and --baud are for --backend dynamixel", field="--port")
    if args.backend == "dynamixel":
        check_bus(robot, args.rate, args.baud)  # as play: before the port is touched
    clock = FakeClock() if args.backend == "sim" else MonotonicClock()
    stop = threading.Event()
    if not args.quiet:
        names = ", ".join(joints or robot.joint_names)
        print(f"calibrating {names} of {robot.name} on the {args.backend} backend", flush=True)
    with open_backend(robot, args.backend, args.port, args.baud, dt=1.0 / args.rate) as backend:
        if args.backend != "sim":
            set_realtime_priority(args.rt_priority)
        with smooth_stop(stop.set) as stop_request:
            result = calibrate(robot, backend, clock, joints, settings, stop=stop)
    signals = stop_request.signals
    _print_table(robot, result)
    _print_disturbances(result.summary)
    if signals or not result.complete:
        print("player calibrate: stopped early; the robot file was not changed", file=sys.stderr)
        return 128 + signals[0] if signals else 1
    if write:
        values = {j.name: f"{j.lag_s:.4f}" for j in result.joints}
        set_joint_field(robot.source, "lag_s", values)
        if not args.quiet:
            print(f"lag_s written to {robot.source} for {', '.join(values)}")
    elif not args.quiet:
        why = (
            "--dry-run" if args.dry_run else "the shipped robot file is not rewritten; pass --robot COPY.yaml"
        )
        print(f"robot file not changed ({why})")
    return 0


def _print_disturbances(summary: PlaybackSummary) -> None:
    """Say when the run was disturbed (late or missed ticks, failed or late reads): the lag may be overstated."""
    stats = summary.backend_stats
    counts = {
        "late ticks": summary.late_ticks,
        "missed ticks": summary.missed_ticks,
        "failed reads": int(stats.get("failed_ticks", 0)),
        "late replies": int(stats.get("late_replies", 0)),
    }
    seen = [f"{n} {what}" for what, n in counts.items() if n]
    if seen:
        print(
            f"note: the measurement was disturbed ({', '.join(seen)}): a busy host or bus adds to the lag "
            "measured; measure again on a quiet machine if it looks high"
        )


def _same(a: str, b: object) -> bool:
    from pathlib import Path

    try:
        return Path(a).resolve() == Path(str(b)).resolve()
    except OSError:
        return False


def _print_table(robot: Any, result: Any) -> None:
    print(f"{'joint':<14}{'lag ms':>8}{'file ms':>9}{'gravity offset':>16}{'amplitude':>11}{'cycles':>8}")
    for j in result.joints:
        spec = robot.joint(j.name)
        stored = "-" if spec.lag_s is None else f"{spec.lag_s * 1e3:.1f}"
        offset = f"{spec.display(j.gravity_offset):+.3f} {spec.unit}"
        amplitude = f"{spec.display(j.amplitude):.2f} {spec.unit}"
        print(f"{j.name:<14}{j.lag_s * 1e3:>8.1f}{stored:>9}{offset:>16}{amplitude:>11}{j.cycles:>8}")
