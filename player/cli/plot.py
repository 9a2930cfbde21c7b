"""``player plot``: draw an animation's tracks (or compare rotation interpolation methods) to a PNG file."""

from __future__ import annotations

import argparse
from types import ModuleType

from player.animation import load_animation
from player.cli import common_options
from player.errors import InputError, NotSupportedError

EPILOG = """\
The default figure has one row per joint track (two per pose track): position on the left, velocity on the
right, keys marked as dots and grey lines. --compare-rotations draws, for each pose track, the angle travelled
and the angular speed under slerp, squad, nlerp, Euler-angle lerp and axis-angle lerp, and how far entry-wise
matrix lerp strays from a rotation (max |R^T R - I|).

examples:
  player plot configs/animations/demo.yaml --out demo.png
  player plot configs/animations/pose_demo.yaml --compare-rotations --out rotations.png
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
    parser.add_argument("animation", metavar="ANIM", help="animation file (YAML or JSON, format version 1)")
    parser.add_argument("--out", metavar="FILE.png", required=True, help="image file to write (PNG)")
    parser.add_argument(
        "--compare-rotations",
        action="store_true",
        help="compare rotation interpolation methods on each pose track instead",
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
        raise NotSupportedError(
            "plotting needs matplotlib, which is not installed: pip install 'servo-player[plot]'"
        ) from None
    from player import plotting

    return plotting


def run(args: argparse.Namespace) -> int:
    """Load the animation and draw the figure."""
    from player.cli.sample import refuse_overwriting_input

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
