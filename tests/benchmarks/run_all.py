"""Run every benchmark script in this folder, one after another, and print all their figures in one table.

Run: ``python tests/benchmarks/run_all.py [--quick] [--only NAME ...] [--json FILE] [--logs DIR]``

Each script runs as its own process (``python tests/benchmarks/NAME.py [--quick] --json ...``), so one that
crashes cannot take the others down, and its own table is kept in ``--logs DIR`` (or shown with ``--verbose``).
The combined table lists, per figure: ours, the reference beside it, their ratio (> 1: ours is better), the
target and whether it is met. ``--json FILE`` writes every figure in the schema of ``figures.py``.

Exit status: 0 when every script exited 0 and reported at least one figure; 1 otherwise (the scripts that failed
are named, with the end of their output). Targets are never part of the exit status: timings on a shared machine
are noisy, and quick figures too short to judge by. `.ci/run` runs this with ``--quick``, so an API change that
breaks a benchmark fails CI.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from figures import format_table, load_average

HERE = Path(__file__).resolve().parent
#: Scripts that are not benchmarks.
NOT_BENCHMARKS = {"figures.py", "run_all.py"}


def benchmarks() -> list[str]:
    """The benchmark scripts here, by name, in alphabetical order."""
    return sorted(
        p.stem for p in HERE.glob("*.py") if p.name not in NOT_BENCHMARKS and not p.name.startswith("_")
    )


def run_one(
    name: str, quick: bool, folder: Path, verbose: bool
) -> tuple[int, float, list[dict[str, object]], str]:
    """Run one script; return its exit code, wall seconds, figures and combined output."""
    out_json = folder / f"{name}.json"
    command = [sys.executable, str(HERE / f"{name}.py"), "--json", str(out_json)]
    if quick:
        command.append("--quick")
    started = time.perf_counter()
    completed = subprocess.run(command, capture_output=True, text=True, cwd=HERE.parents[1], check=False)
    wall = time.perf_counter() - started
    output = completed.stdout + completed.stderr
    if verbose:
        print(output, end="" if output.endswith("\n") else "\n", flush=True)
    figures: list[dict[str, object]] = []
    if completed.returncode == 0 and out_json.exists():
        figures = list(json.loads(out_json.read_text(encoding="utf-8"))["figures"])
    return completed.returncode, wall, figures, output


def main() -> int:
    """Run the benchmarks and print one table."""
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--quick", action="store_true", help="each script's quick mode (seconds, not minutes)"
    )
    parser.add_argument(
        "--only", nargs="+", metavar="NAME", choices=benchmarks(), help="run only these scripts"
    )
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every figure to FILE as JSON")
    parser.add_argument(
        "--logs", type=Path, metavar="DIR", help="keep each script's own output in DIR/NAME.txt"
    )
    parser.add_argument("--verbose", action="store_true", help="show each script's own output as it ends")
    args = parser.parse_args()

    names = args.only or benchmarks()
    load_start = load_average()
    mode = "quick" if args.quick else "full"
    print(
        f"{len(names)} benchmarks, {mode} mode; load average at the start {load_start[0]:.2f} (1 min)",
        flush=True,
    )
    every: list[dict[str, object]] = []
    failed: list[tuple[str, int, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            code, wall, figures, output = run_one(name, args.quick, Path(tmp), args.verbose)
            if args.logs is not None:
                args.logs.mkdir(parents=True, exist_ok=True)
                (args.logs / f"{name}.txt").write_text(output, encoding="utf-8")
            verdict = "ok" if code == 0 and figures else ("no figures" if code == 0 else f"exit {code}")
            print(f"  {name:<22} {verdict:<11} {wall:6.1f} s, {len(figures)} figures", flush=True)
            if verdict != "ok":
                failed.append((name, code, output))
            every.extend(figures)
    print()
    print(format_table(every))
    if args.json is not None:
        document = {
            "mode": mode,
            "load_avg_start": load_start,
            "load_avg_end": load_average(),
            "figures": every,
        }
        args.json.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    for name, code, output in failed:
        tail = "\n".join(output.strip().splitlines()[-15:])
        print(f"\n{name} failed (exit {code}); the end of its output:\n{tail}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
