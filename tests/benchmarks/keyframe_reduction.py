"""Keyframe reduction benchmark: keys kept and time, ours vs uniform key spacing and vs scipy's PCHIP evaluation.

Run: ``python tests/benchmarks/keyframe_reduction.py [--quick] [--json FILE]``. A 60 s take at 100 Hz of 6 joints (smooth random
motion, 0.05 degree noise, quantised to the XM430 encoder step) is reduced at 0.3 degree tolerance. The baseline
is the coarsest UNIFORM key spacing (every n-th sample, per joint) whose monotone Hermite curve meets the same
tolerance; the evaluation baseline is scipy.interpolate.PchipInterpolator on the same keys. ``--quick``: a 10 s
take, 3 evaluation repeats.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from figures import Report, Target, add_options, print_figures
from scipy.interpolate import PchipInterpolator

from player.teach.reduction import curve_values, reduce_take, smooth

TOLERANCE_DEG = 0.3
STEP_DEG = 360.0 / 4096


def take(seed: int = 0, seconds: float = 60.0, rate: float = 100.0, joints: int = 6):
    rng = np.random.default_rng(seed)
    n = int(seconds * rate)
    t = np.arange(n) / rate + rng.uniform(0, 2e-3, n)
    out = {}
    for j in range(joints):
        f, a, p = rng.uniform(0.05, 0.8, 3), rng.uniform(2, 40, 3), rng.uniform(0, 6.3, 3)
        clean = sum(a[i] * np.sin(2 * np.pi * f[i] * t + p[i]) for i in range(3))
        out[f"j{j}"] = np.round((clean + rng.normal(0, 0.05, n)) / STEP_DEG) * STEP_DEG
    return np.round(t, 4), out


def uniform_keys(t, raw):
    """Fewest keys at a uniform sample stride that meet the tolerance (stride searched downwards)."""
    filtered = smooth(raw)
    for stride in range(200, 0, -1):
        index = np.unique(np.r_[np.arange(0, t.size, stride), t.size - 1])
        values = filtered if stride > 1 else raw
        if np.abs(curve_values(t[index], values[index], t) - raw).max() <= TOLERANCE_DEG:
            return index.size
    return t.size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_options(parser)
    args = parser.parse_args()
    report = Report("keyframe_reduction", args.quick)
    seconds = 10.0 if args.quick else 60.0
    t, positions = take(seconds=seconds)
    start = time.perf_counter()
    result = reduce_take(t, positions, TOLERANCE_DEG)
    ours_s = time.perf_counter() - start
    uniform = sum(uniform_keys(t, raw) for raw in positions.values())
    samples = t.size * len(positions)
    print(
        f"take: {len(positions)} joints x {t.size} samples ({seconds:g} s at 100 Hz), tolerance {TOLERANCE_DEG} deg"
    )
    print(f"{'':28s}{'ours (greedy+prune)':>22s}{'uniform spacing':>18s}{'ratio':>8s}")
    print(f"{'keys kept':28s}{result.keys_kept:>22d}{uniform:>18d}{uniform / result.keys_kept:>7.2f}x")
    print(f"{'keys / samples':28s}{result.keys_kept / samples:>22.3%}{uniform / samples:>18.3%}")
    print(f"worst deviation: {result.worst_deviation:.4f} deg;   reduction time: {ours_s:.3f} s")

    joint = result.joints["j0"]
    dense = np.linspace(t[0], t[-1], 100_000)
    repeats = 3 if args.quick else 20
    start = time.perf_counter()
    for _ in range(repeats):
        curve_values(joint.times, joint.values, dense)
    ours_eval = (time.perf_counter() - start) / repeats
    start = time.perf_counter()
    for _ in range(repeats):
        PchipInterpolator(joint.times, joint.values)(dense)
    scipy_eval = (time.perf_counter() - start) / repeats
    print(f"{'build + evaluate 100k':28s}{ours_eval * 1e3:>19.2f} ms{scipy_eval * 1e3:>15.2f} ms (scipy)"
          f"{scipy_eval / ours_eval:>7.2f}x")  # fmt: skip
    report.add("keys kept", result.keys_kept, "keys", reference=("uniform spacing", uniform))
    report.add("worst deviation", result.worst_deviation, "deg", target=Target("<=", TOLERANCE_DEG))
    report.add(f"reduction time, 6 x {t.size} samples", ours_s, "s")
    report.add(
        "build + evaluate 100k",
        ours_eval * 1e3,
        "ms",
        reference=("scipy PchipInterpolator", scipy_eval * 1e3),
    )
    print()
    print_figures(report)
    report.write(args.json)


if __name__ == "__main__":
    main()
