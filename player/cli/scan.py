"""``player scan``: list every Dynamixel servo on a port (ID, model, firmware), at one baud rate or all."""

from __future__ import annotations

import argparse
import math

from player.cli import common_options
from player.errors import InputError

EPILOG = """\
The scan pings every ID in --ids one by one (a missing ID costs one reply timeout: about 4 ms with the
adapter's latency timer at 1 ms, 34 ms at the 16 ms default). The SDK's broadcast ping is not used: it always
waits its full window (~0.8 s at 1 Mbps, 1.4 s at 57600) and parses replies without un-stuffing them.
X-series servos leave the factory at ID 1, 57600 baud. Nothing is written to the servos. 4.5 Mbps is
skipped: dynamixel-sdk cannot open a port at that rate.

examples:
  player scan --port /dev/ttyUSB0                     IDs 0-252 at 1 Mbps
  player scan --port /dev/ttyUSB0 --baud 57600        a new servo straight from the box
  player scan --port /dev/ttyUSB0 --all-bauds --ids 1-20
"""

DEFAULT_BAUD = 1_000_000


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``scan`` subcommand."""
    parser = subparsers.add_parser(
        "scan",
        parents=[common_options()],
        help="list the Dynamixel servos on a port: ID, model, firmware",
        description="Ping every ID on a serial port and print ID, model name and firmware version of each "
        "servo that answers (Protocol 2.0).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    rates = parser.add_mutually_exclusive_group()
    rates.add_argument(
        "--baud", type=int, default=DEFAULT_BAUD, help="baud rate in bit/s (default: %(default)s)"
    )
    rates.add_argument(
        "--all-bauds", action="store_true", help="try every X-series baud rate, 9600 to 4 Mbps"
    )
    parser.add_argument(
        "--ids",
        default="0-252",
        type=parse_ids,
        help="IDs to ping: a range and/or list like 1-6,10 (default: %(default)s)",
    )
    parser.add_argument(
        "--latency-ms",
        type=parse_latency_ms,
        default=None,
        help="reply latency allowed per ping (default: the adapter's latency timer; 10 ms on a pseudo-terminal, 2 ms on a native UART)",
    )
    parser.set_defaults(run=run)


def parse_ids(text: str) -> tuple[int, ...]:
    """Parse ``1-6,10`` into IDs (0-252)."""
    ids: list[int] = []
    try:
        for part in text.split(","):
            low, _, high = part.strip().partition("-")
            first, last = int(low), int(high) if high else int(low)
            if last < first:
                raise argparse.ArgumentTypeError(
                    f"the range {part.strip()!r} is reversed; expected low-high, e.g. {last}-{first}"
                )
            ids.extend(range(first, last + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected IDs like 1-6,10, found {text!r}") from None
    if not ids or min(ids) < 0 or max(ids) > 252:
        raise argparse.ArgumentTypeError(f"expected IDs within 0-252, found {text!r}")
    return tuple(dict.fromkeys(ids))


def parse_latency_ms(text: str) -> float:
    """Parse ``--latency-ms``: a finite number of milliseconds, at least 0 (NaN would make every wait endless)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"expected a number of milliseconds >= 0, found {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    """Scan and print; exit 1 when no servo answered."""
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import X_SERIES_BAUDS, model_name
    from player.backends.dynamixel.lock import PortLock

    bauds = X_SERIES_BAUDS if args.all_bauds else (args.baud,)
    lock = PortLock(args.port)
    lock.acquire()
    found = 0
    try:
        bus: ServoBus | None = None
        for baud in bauds:
            try:
                if bus is None:
                    bus = ServoBus(args.port, baud, latency_ms=args.latency_ms)
                    bus.open()
                elif not bus.set_baud(baud):
                    raise InputError(f"baud {baud} is not supported by dynamixel-sdk")
            except InputError:
                if not args.all_bauds:
                    raise  # the one rate asked for cannot be used: bad input, not "nothing found"
                print(f"{baud:>8} baud: skipped (dynamixel-sdk cannot open a port at this rate)")
                continue
            print(f"{baud:>8} baud: pinging {len(args.ids)} ID(s) ...", flush=True)
            for servo_id in args.ids:
                ping = bus.ping(servo_id, attempts=1, late_wait_ms=0.0)  # an absent ID costs one timeout only
                if ping is not None:
                    found += 1
                    print(
                        f"{baud:>8} baud: ID {servo_id:>3}  {model_name(ping.model_number):<14} "
                        f"model {ping.model_number:<5} firmware {ping.firmware}",
                        flush=True,
                    )
        if bus is not None:
            bus.close()
    finally:
        lock.release()
    print(f"{found} servo(s) found")
    return 0 if found else 1
