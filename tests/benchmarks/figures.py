"""The figures every benchmark reports, in one schema, and the two options every benchmark takes.

Each benchmark script prints its own table for a person and, with ``--json FILE``, writes the same figures as
data: a JSON object ``{"benchmark", "quick", "date", "load_avg", "figures": [...]}``, each figure a record of

    benchmark, case, unit, ours, reference {name, value} or null, better ("lower" or "higher"),
    ratio (how many times better ours is than the reference: > 1 is better), target {text, met} or null,
    met (true, false, or null when there is no target), load_avg (1, 5, 15 min, at the benchmark's start)

``--quick`` runs the same code path for seconds instead of minutes; `.ci/run` runs every benchmark that way, so
an API change that breaks one fails CI. Quick figures are too short to judge a target by; they are printed and
written all the same, marked ``"quick": true``. No target is asserted anywhere: a shared machine is noisy.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

Better = Literal["lower", "higher"]


@dataclass(frozen=True)
class Target:
    """A goal for one figure: ``ours`` (or the ratio, with ``of="ratio"``) compared with ``value``.

    Attributes:
        op: ``"<="`` or ``">="``.
        value: The bound, in the figure's unit (or a plain factor for the ratio).
        of: Which number the bound applies to: ``"ours"`` or ``"ratio"``.
    """

    op: Literal["<=", ">="]
    value: float
    of: Literal["ours", "ratio"] = "ours"

    def text(self, unit: str) -> str:
        """The target as a person reads it, e.g. ``<= 1 us`` or ``ratio >= 100x``."""
        if self.of == "ratio":
            return f"ratio {self.op} {self.value:g}x"
        return f"{self.op} {self.value:g} {unit}".rstrip()

    def met(self, ours: float, ratio: float | None) -> bool | None:
        """Whether the figure meets it (None when the number it needs is missing or not finite)."""
        x = ratio if self.of == "ratio" else ours
        if x is None or not math.isfinite(x):
            return None
        return bool(x <= self.value) if self.op == "<=" else bool(x >= self.value)


@dataclass(frozen=True)
class Figure:
    """One measured number beside its reference."""

    benchmark: str
    case: str
    unit: str
    ours: float
    reference: dict[str, object] | None
    better: Better
    ratio: float | None
    target: dict[str, object] | None
    met: bool | None
    load_avg: tuple[float, float, float]


def load_average() -> tuple[float, float, float]:
    """The machine's 1, 5 and 15 minute load averages (zeros where the platform has none)."""
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:
        return (0.0, 0.0, 0.0)
    return (round(one, 2), round(five, 2), round(fifteen, 2))


class Report:
    """Collects a benchmark's figures and writes them as JSON.

    Args:
        benchmark: The script's name (``interpolation``, ``ik``, ...).
        quick: Whether this is a quick run.
    """

    def __init__(self, benchmark: str, quick: bool) -> None:
        self.benchmark = benchmark
        self.quick = quick
        self.load_avg = load_average()
        self.figures: list[Figure] = []

    def add(
        self,
        case: str,
        ours: float,
        unit: str,
        *,
        better: Better = "lower",
        reference: tuple[str, float] | None = None,
        target: Target | None = None,
    ) -> Figure:
        """Record one figure; the ratio is worked out from the reference (> 1 means ours is better)."""
        ratio = None
        ref = None
        if reference is not None:
            name, value = reference
            ref = {"name": name, "value": float(value)}
            # No ratio against a reference of 0 (0 missed ticks beside 1 would read as "0.00x"), nor of nothing.
            if better == "lower" and ours > 0 and value > 0:
                ratio = float(value) / ours
            elif better == "higher" and value > 0:
                ratio = ours / float(value)
        met = target.met(ours, ratio) if target is not None else None
        figure = Figure(
            benchmark=self.benchmark,
            case=case,
            unit=unit,
            ours=float(ours),
            reference=ref,
            better=better,
            ratio=None if ratio is None else float(ratio),
            target=None if target is None else {"text": target.text(unit), "met": met},
            met=met,
            load_avg=self.load_avg,
        )
        self.figures.append(figure)
        return figure

    def write(self, path: Path | None) -> None:
        """Write the figures to ``path`` (nothing when None); '-' is standard output."""
        if path is None:
            return
        document = {
            "benchmark": self.benchmark,
            "quick": self.quick,
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "load_avg": self.load_avg,
            "figures": [_finite(asdict(f)) for f in self.figures],
        }
        text = json.dumps(document, indent=2) + "\n"
        if str(path) == "-":
            sys.stdout.write(text)
        else:
            path.write_text(text, encoding="utf-8")


def _finite(record: dict[str, object]) -> dict[str, object]:
    """JSON has no NaN or infinity: such a number is written as null."""
    out: dict[str, object] = {}
    for key, value in record.items():
        if isinstance(value, float) and not math.isfinite(value):
            out[key] = None
        elif isinstance(value, dict):
            out[key] = _finite(value)
        else:
            out[key] = value
    return out


def add_options(parser: argparse.ArgumentParser) -> None:
    """The options every benchmark takes: ``--quick`` and ``--json FILE``."""
    parser.add_argument(
        "--quick",
        action="store_true",
        help="the same code path in seconds instead of minutes (CI runs this; too short to judge a target)",
    )
    parser.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help="also write the figures as JSON to FILE"
    )


def print_figures(report: Report) -> None:
    """A compact table of the report's figures: case, ours, reference, ratio, target and whether it is met."""
    print(format_table(report.figures))


def format_table(figures: list[Figure] | list[dict[str, object]]) -> str:
    """Figures (or their JSON records) as an aligned text table, one line each."""
    rows = [("benchmark", "case", "ours", "reference", "ratio", "target", "met")]
    for f in figures:
        r = asdict(f) if isinstance(f, Figure) else f
        ref = r["reference"]
        ref_text = "" if not ref else f"{ref['name']} {_num(ref['value'])}"  # type: ignore[index]
        ratio = r["ratio"]
        target = r["target"]
        met = r["met"]
        rows.append(
            (
                str(r["benchmark"]),
                str(r["case"]),
                f"{_num(r['ours'])} {r['unit']}".rstrip(),
                ref_text,
                "" if ratio is None else f"{ratio:.2f}x",
                "" if not target else str(target["text"]),  # type: ignore[index]
                {True: "yes", False: "NO", None: ""}[met],  # type: ignore[index]
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows
    )


def _num(x: object) -> str:
    if x is None:
        return "n/a"
    value = float(x)  # type: ignore[arg-type]
    if value == 0 or 1e-3 <= abs(value) < 1e6:
        return f"{value:.4g}"
    return f"{value:.3e}"
