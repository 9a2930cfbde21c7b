"""``player osc-send ADDRESS --sine HZ``: a test signal for a rig, so a newcomer can drive it without an OSC app."""

from __future__ import annotations

import argparse
import signal
import sys

from player.cli import common_options

DESCRIPTION = """\
Send one float OSC message to ADDRESS --rate times a second for --seconds, its value a sine of --sine Hz
between LOW and HIGH (--range). It starts at the middle of the range, going up. The shipped rig osc_arm
listens on UDP 127.0.0.1:9000 and maps /arm/base and /arm/nod from -1..1 and /arm/elbow from 0..1.
"""

EPILOG = """\
examples (start `player puppet osc_arm` in another terminal first):
  player osc-send /arm/base --sine 0.2                    swing the base -90..90 deg, one swing in 5 s, for 30 s
  player osc-send /arm/elbow --sine 0.5 --range 0 1       the elbow fader, 30..120 deg
  player osc-send /arm/nod --sine 1 --seconds 5           nod the wrist over the clip, +-20 deg
  player osc-send /arm/base --sine 0.1 --host 192.168.1.20 --port 8000   a rig on another machine

Messages go at absolute deadlines (t0 + k/rate), each carrying the sine at its scheduled time. Ctrl-C stops
(exit 130). No extra is needed: the messages are encoded here (OSC 1.0, type tag ,f).
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``osc-send`` subcommand."""
    parser = subparsers.add_parser(
        "osc-send",
        parents=[common_options()],
        help="send a test signal (a sine) to an OSC address, to drive a puppet rig without an app",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("address", metavar="ADDRESS", help="OSC address, e.g. /arm/base")
    parser.add_argument(
        "--sine", metavar="HZ", type=float, required=True, help="frequency of the sine (Hz, below --rate/2)"
    )
    parser.add_argument(
        "--range",
        metavar=("LOW", "HIGH"),
        nargs=2,
        type=float,
        default=(-1.0, 1.0),
        help="the values it swings between (default: -1 1, the range osc_arm maps for /arm/base and /arm/nod)",
    )
    parser.add_argument(
        "--rate", metavar="HZ", type=float, default=50.0, help="messages per second (default: %(default)g)"
    )
    parser.add_argument(
        "--seconds", metavar="S", type=float, default=30.0, help="how long to send (default: %(default)g)"
    )
    parser.add_argument("--host", default="127.0.0.1", help="where the rig listens (default: %(default)s)")
    parser.add_argument(
        "--port", metavar="P", type=int, default=9000, help="its UDP port (default: %(default)s, as osc_arm)"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``player osc-send``."""
    from player.puppet.sine_sender import SineSender
    from player.signals import handled

    low, high = args.range
    with SineSender(
        args.address,
        args.sine,
        (low, high),
        rate_hz=args.rate,
        seconds=args.seconds,
        host=args.host,
        port=args.port,
    ) as sender:
        print(
            f"sending {args.address}: a {args.sine:g} Hz sine between {low:g} and {high:g}, "
            f"{args.rate:g} messages/s for {args.seconds:g} s to {args.host}:{args.port} (Ctrl-C stops)",
            flush=True,
        )
        received: list[int] = []

        def interrupt(signum: int) -> None:
            received.append(signum)
            raise KeyboardInterrupt

        try:
            # Its own handlers: a sender started as a background job (SIGINT ignored) still stops when asked.
            with handled(interrupt):
                sent = sender.run()
        except KeyboardInterrupt:
            print(f"player osc-send: interrupted after {sender.sent} messages", file=sys.stderr)
            return 128 + (received[0] if received else signal.SIGINT)
    print(f"sent {sent} messages")
    return 0
