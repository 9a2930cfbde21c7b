"""`player demo`: the shipped demo animation on the simulated arm, in real time."""

from __future__ import annotations

import argparse

from player.cli import common_options
from player.cli.playing import add_play_arguments, add_timing_arguments, prepare, run_playback
from player.robot import configs_dir

EPILOG = """\
examples:
  player demo              play the shipped demo animation on the simulated arm with a live status line
  player demo --view       the same in MuJoCo's viewer (needs a display)
  player demo --fast --log demo.csv
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `demo` subcommand."""
    parser = subparsers.add_parser(
        "demo",
        parents=[common_options()],
        help="play the demo animation on the simulated arm (start here)",
        description="Play the shipped demo animation on the simulated arm in real time.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_timing_arguments(parser)
    add_play_arguments(parser, backend_choice=False)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player demo`."""
    path = str(configs_dir() / "animations" / "demo.yaml")
    announce = None if args.quiet else f"playing {path} on the simulated arm (Ctrl-C stops smoothly)"
    return run_playback(args, prepare(args, path), path, announce=announce)
