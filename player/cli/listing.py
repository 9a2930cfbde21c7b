"""`player list` (this module is not `list.py`: a submodule named `list` would shadow the builtin in player.cli)."""

from __future__ import annotations

import argparse

from player.cli import common_options

EPILOG = """\
A shipped file is named without a path from any folder: `player play wave`, `player check nod --robot sim_arm`,
`player puppet osc_arm`. A file of that name in the current folder comes first. To change one, copy it (the
path is printed) and give the copy's path.
"""

#: What each kind is for, in the listing.
USES = {"animation": "player play NAME", "robot": "--robot NAME", "rig": "player puppet NAME"}


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `list` subcommand."""
    parser = subparsers.add_parser(
        "list",
        parents=[common_options()],
        help="list the shipped robots, animations and rigs, with their paths",
        description="The robots, animations and rigs that ship with the player.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player list`."""
    from player.shipped import KINDS, shipped_files

    for kind, folder in KINDS.items():
        files = shipped_files(kind)
        print(f"{folder} ({USES[kind]}):")
        width = max(map(len, files), default=0) + 2
        for name, path in files.items():
            print(f"  {name:<{width}}{path}")
    return 0
