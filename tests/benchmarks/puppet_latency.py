"""Input-to-command latency of `player puppet`: an OSC sender process -> player -> simulated arm.

The sender (``tests/puppet/osc_sender.py``) sends ``/arm/elbow`` at 97 Hz (not a multiple of the control rate,
so messages arrive at every phase of the tick), each value different, stamping ``time.time()`` just before
each send. The player logs ``wall_s`` (Unix time just before each command is sent) and ``elbow.input`` (the
mapped value the tick used, before the filter; the rig has no filter, so each input is one message's value).
A message's latency is the first command that used it minus its send time; messages overtaken by a newer one
within the same tick are never commanded and are counted as superseded.

Runs idle and with the other core loaded (busy-loop processes, one fewer than the cores), at 100 Hz (as the
reference prototype) and at 250 Hz (the tick phase, uniform over one period, dominates: the lever is the rate),
and at 250 Hz with ``--rt-priority 50`` (SCHED_FIFO; needs root or CAP_SYS_NICE, else it runs as normal).
Reference: the prototype measured in reference/puppeteering.md (same path, 100 Hz): idle p50 4.1 ms, p99 8.1
ms; loaded p99 12 ms. Target (issue 25): p50 <= 1 ms and p99 <= 3 ms, loaded, at any rate (every row is judged).

``--quick`` runs every condition the same way for 0.5 s of sending each, the player outlasting the sender by
0.5 s instead of 2 s (its start ramp adds to that; messages it missed would count as superseded).

Run: ``.venv/bin/python tests/benchmarks/puppet_latency.py [--seconds S] [--quick] [--json FILE]``. The machine
is shared: figures vary between runs; the ones printed together come from one run.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import selectors
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from figures import Report, Target, add_options, print_figures

ROOT = Path(__file__).resolve().parents[2]
SENDER = ROOT / "tests" / "puppet" / "osc_sender.py"
REFERENCE = {"idle": (4.1, 8.1), "loaded": (None, 12.0)}
TARGET_P50_MS, TARGET_P99_MS = 1.0, 3.0

RIG = """\
version: 1
inputs:
  osc: {{port: {port}, host: 127.0.0.1}}
channels:
  elbow: {{source: osc:/arm/elbow, range: [0, 1], to: [30, 120], filter: none, on_loss: hold}}
"""


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run_once(
    rate: float, seconds: float, folder: Path, rt: bool = False, margin: float = 2.0
) -> tuple[np.ndarray, int]:
    """One player run with one sender; returns the latencies (s) and the number of superseded messages.

    The player runs ``margin`` seconds longer than the sender sends.
    """
    port = free_udp_port()
    rig = folder / f"rig_{port}.yaml"
    rig.write_text(RIG.format(port=port))
    log = folder / f"live_{port}.csv"
    player = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "player",
            "puppet",
            str(rig),
            "--rate",
            str(rate),
            "--duration",
            str(seconds + margin),
        ]
        + ["--log", str(log)]
        + (["--rt-priority", "50"] if rt else []),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    sel = selectors.DefaultSelector()
    assert player.stderr is not None
    sel.register(player.stderr, selectors.EVENT_READ)
    while True:
        line = player.stderr.readline() if sel.select(60) else ""
        if "listening" in line:
            break
        if not line:
            player.kill()
            raise RuntimeError(f"player puppet did not start (exit {player.wait()})")
    sent = subprocess.run(
        [sys.executable, str(SENDER), str(port), str(seconds), "97", "distinct"],
        capture_output=True,
        text=True,
        check=True,
    )
    _, errors = player.communicate(timeout=120)
    if player.returncode != 0:
        raise RuntimeError(f"player puppet failed (exit {player.returncode}): {errors.strip()}")
    by_value = {}
    for line in sent.stdout.split():
        stamp, value = line.split(",")
        by_value[round(math.radians(30 + 90 * float(value)), 10)] = float(stamp)
    first_use: dict[float, float] = {}
    with log.open() as f:
        for row in csv.DictReader(f):
            if row["elbow.input"]:
                key = round(float(row["elbow.input"]), 10)
                first_use.setdefault(key, float(row["wall_s"]))
    latencies = np.array([first_use[k] - t for k, t in by_value.items() if k in first_use])
    return latencies, len(by_value) - len(latencies)


def burners(n: int) -> list[subprocess.Popen[bytes]]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds", type=float, default=None, help="sending time per run (default 8 s, 0.5 s with --quick)"
    )
    add_options(parser)
    args = parser.parse_args()
    seconds = args.seconds if args.seconds is not None else (0.5 if args.quick else 8.0)
    margin = 0.5 if args.quick else 2.0
    report = Report("puppet_latency", quick=args.quick)
    cores = os.cpu_count() or 2
    print(
        f"{'condition':<10}{'rate':>7}{'msgs':>7}{'super':>7}{'p50 ms':>8}{'p99 ms':>8}{'max ms':>8}"
        f"{'ref p50':>9}{'ref p99':>9}{'p50/ref':>9}{'p99/ref':>9}"
        f"  target (p50<={TARGET_P50_MS:g}, p99<={TARGET_P99_MS:g} loaded)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for condition in ("idle", "loaded"):
            for rate, rt in ((100.0, False), (250.0, False), (250.0, True)):
                load = burners(max(1, cores - 1)) if condition == "loaded" else []
                try:
                    lat, superseded = run_once(rate, seconds, Path(tmp), rt, margin)
                finally:
                    for p in load:
                        p.kill()
                        p.wait()
                p50, p99, worst = (float(np.percentile(lat, q)) * 1e3 for q in (50, 99, 100))
                ref50, ref99 = REFERENCE[condition]
                r50 = f"{p50 / ref50:9.2f}" if ref50 and rate == 100 else f"{'-':>9}"
                r99 = f"{p99 / ref99:9.2f}" if rate == 100 else f"{'-':>9}"
                met = "met" if p50 <= TARGET_P50_MS and p99 <= TARGET_P99_MS else "NOT met"
                label = condition + (" rt" if rt else "")
                print(
                    f"{label:<10}{rate:>7.0f}{lat.size:>7}{superseded:>7}{p50:>8.2f}{p99:>8.2f}{worst:>8.2f}"
                    f"{(ref50 or float('nan')):>9.1f}{ref99:>9.1f}{r50}{r99}  {met}"
                )
                # The prototype was measured at 100 Hz only: the faster rates have no reference.
                case = f"{condition} {rate:g} Hz{' rt' if rt else ''}"
                report.add(
                    f"{case}: p50",
                    p50,
                    "ms",
                    reference=("prototype", ref50) if ref50 and rate == 100 else None,
                    target=Target("<=", TARGET_P50_MS),
                )
                report.add(
                    f"{case}: p99",
                    p99,
                    "ms",
                    reference=("prototype", ref99) if rate == 100 else None,
                    target=Target("<=", TARGET_P99_MS),
                )
    print()
    print_figures(report)
    report.write(args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
