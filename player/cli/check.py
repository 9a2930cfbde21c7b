"""`player check`: the pre-flight report, without moving anything."""

from __future__ import annotations

import argparse

from player.cli import common_options, printable
from player.cli.playing import add_timing_arguments, check_bus, prepare
from player.errors import InputError

EPILOG = """\
examples:
  player check wave
  player check my_anim.yaml --robot my_robot.yaml --rate 500 --speed 1.5
  player check my_anim.yaml --robot my_robot.yaml --backend dynamixel    also what a servo bus refuses

The animation is sampled at the control rate exactly as `play` would send it (same --speed, --loop,
--start, --end, --lead) and every stretch that breaks a position, velocity or acceleration limit is listed
with the joint, the time, the worst value and the limit (degrees). Pose tracks are solved by inverse
kinematics first; unreachable targets and branch flips are listed too. The robot file is checked against
its MJCF model (joints, actuators, meshes) for every animation; with --backend dynamixel also every joint's
servo, its position mapping and whether the rate fits on the bus at --baud (default: the robot file's): every
refusal `play` can give before anything moves, in the same words.
exit status: 0 when clean, 1 when anything is listed, 2 for bad input.
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `check` subcommand."""
    parser = subparsers.add_parser(
        "check",
        parents=[common_options()],
        help="list every limit violation before anything moves",
        description="Pre-flight check of an animation against a robot's limits.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("animation", metavar="ANIM", help="animation file (YAML or JSON, version 1)")
    add_timing_arguments(parser)
    parser.add_argument(
        "--backend",
        choices=("sim", "dynamixel"),
        default="sim",
        help="check for this backend as well: dynamixel adds the servo bus's refusals (default: %(default)s)",
    )
    parser.add_argument(
        "--baud",
        metavar="B",
        type=int,
        help="with --backend dynamixel: bus baud rate, bit/s (default: the robot file's)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player check`."""
    if args.baud is not None and args.backend != "dynamixel":
        raise InputError("--baud is for --backend dynamixel", field="--baud")
    prepared = prepare(args, args.animation)
    if args.backend == "dynamixel":
        check_bus(prepared.robot, prepared.options.rate, args.baud)
    lines = [v.describe() for v in prepared.violations] + list(prepared.ik_problems)
    robot = prepared.robot
    print(f"{args.animation} on {robot.name} at {prepared.options.rate:g} Hz: ", end="")
    notes = [f"  note: {m.describe()}" for m in prepared.moving_at_end]
    if not lines:
        print(f"clean ({len(robot.joints)} joints within position, velocity and acceleration limits)")
        if prepared.ik_report is not None:
            print(prepared.ik_report.format())
        for note in notes:
            print(note)
        return 0
    print(f"{len(lines)} problem(s)")
    for line in [*(f"  {line}" for line in lines), *notes]:
        print(printable(line))
    return 1
