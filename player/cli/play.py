"""`player play`: play an animation on the simulated arm or on Dynamixel servos."""

from __future__ import annotations

import argparse

from player.cli import common_options
from player.cli.playing import add_play_arguments, add_timing_arguments, prepare, run_playback

EPILOG = """\
examples:
  player play wave                                            real time on the simulated arm
  player play wave --fast --log run.csv
  player play wave --lead auto        cancel the servos' lag (audio sync)
  player play take.yaml --backend dynamixel --port /dev/ttyUSB0

Before anything moves, the whole animation is checked against the robot's limits at the control rate; a
violation refuses to play (exit 2) unless --clamp is given. Playback starts with a smooth ramp from the
present pose to the first frame. Ctrl-C (or SIGTERM) decelerates to a stop within about 0.3 s; a second
Ctrl-C aborts at once (the servos are still left safe).
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `play` subcommand."""
    parser = subparsers.add_parser(
        "play",
        parents=[common_options()],
        help="play an animation (simulated arm by default)",
        description="Play an animation: soft start, limits enforced on every tick, telemetry.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("animation", metavar="ANIM", help="animation file (YAML or JSON, version 1)")
    add_timing_arguments(parser)
    add_play_arguments(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player play`."""
    return run_playback(args, prepare(args, args.animation), args.animation)
