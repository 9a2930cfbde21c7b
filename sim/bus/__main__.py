"""``python -m sim.bus``: serve an emulated bus without the player's command line (the test harness uses it).

Arguments: ``[--robot FILE] [--baud B] [--faults SPEC] [--hand ANIM] [--control PATH]``, as ``player emulate``
takes them; the first line on stdout is ``port: <pty path>``. Bad input is one line on stderr, exit 2.
"""

from __future__ import annotations

import argparse
import sys

from player.animation import load_animation
from player.errors import InputError
from player.robot import load_robot
from sim.bus.emulator import serve
from sim.bus.faults import parse_fault_spec


def main(argv: list[str] | None = None) -> int:
    """Serve until SIGINT or SIGTERM; return the exit code."""
    parser = argparse.ArgumentParser(prog="python -m sim.bus", description=__doc__)
    parser.add_argument("--robot")
    parser.add_argument("--baud", type=int)
    parser.add_argument("--faults", default="")
    parser.add_argument("--hand")
    parser.add_argument("--control")
    args = parser.parse_args(argv)
    try:
        robot = load_robot(args.robot)
        serve(
            robot,
            baud=args.baud if args.baud is not None else robot.bus.baud,
            faults=parse_fault_spec(args.faults),
            hand=load_animation(args.hand) if args.hand else None,
            control=args.control,
            on_ready=lambda port: print(f"port: {port}", flush=True),
        )
    except InputError as exc:
        print(f"sim.bus: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
