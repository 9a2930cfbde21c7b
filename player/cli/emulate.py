"""`player emulate`: serve an emulated Dynamixel Protocol 2.0 bus (the simulated arm) on a pseudo-terminal."""

from __future__ import annotations

import argparse
import sys

from player.cli import common_options

EPILOG = """\
examples:
  player emulate                                   the default sim arm at 1 Mbps; prints `port: /dev/pts/N`
  player emulate --baud 4000000 --faults drop=0.01,latency_ms=1
  player emulate --faults remove=3,hw_error=2:overload,seed=1
  player emulate --hand wave                             limp joints follow the animation (teach tests)
  player emulate --control /tmp/emu.sock           accept run-time fault changes and state queries (JSON lines)

then, in another shell:  player play ANIM --backend dynamixel --port /dev/pts/N

fault spec (comma-separated key=value):
  drop=P, corrupt=P          probability (0..1) that each status packet is lost / gets a bad CRC
  drop_next=N, corrupt_next=N  lose / corrupt the next N status packets
  latency_ms=MS              extra delay before every reply
  remove=ID[+ID...]          servos that neither hear nor answer
  hw_error=ID:BIT[+BIT...]   latch hardware error bits (input_voltage, overheating, motor_encoder,
                             electrical_shock, overload); bits in the Shutdown mask switch torque off
  seed=N                     random seed for drop/corrupt

Wire time is emulated at --baud (10 bits per byte plus each servo's Return Delay Time, factory default
500 us). A pty has no baud rate: a host opening the port at another speed still works (not emulated).
Serves until SIGINT or SIGTERM, then exits 0.
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `emulate` subcommand."""
    parser = subparsers.add_parser(
        "emulate",
        parents=[common_options()],
        help="serve an emulated Dynamixel bus (the simulated arm) on a pseudo-terminal",
        description=(
            "Emulate the robot's Dynamixel X-series servos on a Linux pseudo-terminal, backed by the MuJoCo arm "
            "running in real time. Prints `port: /dev/pts/N` as its first line."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--robot", metavar="R", help="robot description (default: the shipped sim arm)")
    parser.add_argument(
        "--baud",
        type=int,
        default=None,
        metavar="B",
        help="emulated baud rate, bit/s (default: the robot file's)",
    )
    parser.add_argument("--faults", metavar="SPEC", default="", help="faults to inject (grammar below)")
    parser.add_argument("--hand", metavar="ANIM", help="animation moving every joint whose torque is off")
    parser.add_argument(
        "--control", metavar="PATH", help="UNIX socket for run-time control and state queries (JSON lines)"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player emulate`."""
    from player.errors import InputError
    from player.robot import load_robot
    from sim.bus.emulator import serve
    from sim.bus.faults import parse_fault_spec

    robot = load_robot(args.robot)
    faults = parse_fault_spec(args.faults)
    baud = args.baud if args.baud is not None else robot.bus.baud
    if not 9600 <= baud <= 10_000_000:
        raise InputError(f"expected a baud rate in [9600, 10000000] bit/s, found {baud}", source="--baud")
    hand = None
    if args.hand:
        from player.animation import load_animation

        hand = load_animation(args.hand)
        unknown = sorted(set(hand.tracks) - set(robot.joint_names))
        if unknown:
            import warnings

            from player.errors import PlayerWarning

            warnings.warn(
                f"--hand: tracks {', '.join(unknown)} match no joint of {robot.name} and are ignored",
                PlayerWarning,
                stacklevel=1,
            )

    def announce(port: str) -> None:
        print(f"port: {port}", flush=True)
        ids = ", ".join(str(j.require_servo().id) for j in robot.joints)
        print(
            f"player emulate: {len(robot.joints)} servos (IDs {ids}) at {baud} bit/s"
            + (f", control {args.control}" if args.control else ""),
            file=sys.stderr,
            flush=True,
        )

    serve(robot, baud=baud, faults=faults, hand=hand, control=args.control, on_ready=announce)
    return 0
