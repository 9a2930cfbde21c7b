"""``player plot``: draw an animation's tracks, a comparison of rotation methods, or a recorded run, to a PNG."""

from __future__ import annotations

import argparse
from types import ModuleType

from player.animation import load_animation
from player.cli import common_options
from player.errors import InputError, MissingDependencyError

EPILOG = """\
The default figure has one row per joint track (two per pose track): position on the left, velocity on the
right, keys marked as dots and grey lines. --compare-rotations draws, for each pose track, the angle travelled
and the angular speed under slerp, squad, nlerp, Euler-angle lerp and axis-angle lerp, and how far entry-wise
matrix lerp strays from a rotation (max |R^T R - I|).

--log RUN.csv draws a run from its telemetry log instead (`player play --log`, on servos or in sim; teach
replays and puppet runs write the same columns): per joint the command and the measured position and the
tracking error, in the joint's unit (deg, or mm for a slide joint of --robot), then the tick lateness (ms). The soft start (t < 0) and the part after the motion are
shaded; given ANIM too, its keys are marked and its end bounds the motion.

examples:
  player plot demo --out demo.png
  player plot pose_demo --compare-rotations --out rotations.png
  player play demo --fast --log run.csv && player plot --log run.csv --out run.png
  player plot demo --log run.csv --out run.png
  player plot --log lift_run.csv --robot my_robot.yaml --out lift.png
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``plot`` subcommand."""
    parser = subparsers.add_parser(
        "plot",
        parents=[common_options()],
        help="draw an animation's tracks to a PNG file",
        description="Plot position and velocity of every track over time, with the keys marked.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "animation", metavar="ANIM", nargs="?", help="animation file (YAML or JSON, format version 1)"
    )
    parser.add_argument("--out", metavar="FILE.png", required=True, help="image file to write (PNG)")
    parser.add_argument(
        "--compare-rotations",
        action="store_true",
        help="compare rotation interpolation methods on each pose track instead",
    )
    parser.add_argument(
        "--log",
        metavar="RUN.csv",
        help="plot a recorded run (a telemetry log from `player play --log`) instead",
    )
    parser.add_argument(
        "--robot",
        metavar="FILE",
        help="with --log: the robot that ran it, for each joint's unit (deg, mm for a slide); default: sim_arm",
    )
    parser.set_defaults(run=run)


def require_plotting() -> ModuleType:
    """Import :mod:`player.plotting` (matplotlib is heavy, and optional: the ``plot`` extra).

    Raises:
        NotSupportedError: matplotlib is not installed; the message says how to install it.
    """
    try:
        import matplotlib  # noqa: F401
    except ModuleNotFoundError:
        raise MissingDependencyError("plotting", "matplotlib", "plot") from None
    from player import plotting

    return plotting


def run(args: argparse.Namespace) -> int:
    """Load the animation (or the log) and draw the figure."""
    from player.cli.sample import refuse_overwriting_input

    if args.log is not None:
        return _run_log(args)
    if args.animation is None:
        raise InputError("expected an animation file (ANIM), or --log RUN.csv to plot a recorded run")
    refuse_overwriting_input(args.out, args.animation)
    animation = load_animation(args.animation)
    plotting = require_plotting()

    if args.compare_rotations and not animation.poses:
        raise InputError(
            "--compare-rotations needs a pose track (poses:), found joint tracks only",
            source=animation.source,
        )
    plotting.image_format(args.out)  # an unknown suffix fails before the drawing
    try:
        if args.compare_rotations:
            plotting.plot_rotation_comparison(animation, args.out)
        else:
            plotting.plot_tracks(animation, args.out)
    except OSError as exc:
        raise InputError(f"cannot write: {exc}", source=args.out) from None
    print(f"wrote {args.out}")
    return 0


def _run_log(args: argparse.Namespace) -> int:
    from player.cli.sample import refuse_overwriting_input
    from player.render.run_log import read_run_log

    if args.compare_rotations:
        raise InputError("--compare-rotations compares an animation's rotations; it does not apply to --log")
    for given in (args.log, args.animation):
        if given is not None:
            refuse_overwriting_input(args.out, given)
    from player.errors import UnknownNameError
    from player.robot import load_robot

    log = read_run_log(args.log)
    robot = load_robot(args.robot)
    for name in log.joint_names:
        if name not in robot.joint_names:
            raise UnknownNameError(
                "joint", name, robot.joint_names, source=args.log, field=f"{name}.command (give --robot)"
            )
    units = {name: robot.joint(name).readable for name in log.joint_names}
    animation = load_animation(args.animation) if args.animation is not None else None
    plotting = require_plotting()
    plotting.image_format(args.out)
    try:
        plotting.plot_run(log, args.out, animation, units)
    except OSError as exc:
        raise InputError(f"cannot write: {exc}", source=args.out) from None
    print(f"wrote {args.out}")
    return 0
