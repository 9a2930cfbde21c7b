"""Benchmark: keyframe interpolation, ours vs scipy, measured side by side in one run.

Run: ``.venv/bin/python tests/benchmarks/interpolation.py [--repeats N] [--quick] [--json FILE]``

Data as in ``reference/interpolation.md`` §2.1: 20 keys at non-uniform times 0.3-0.9 s apart (about 12 s), 6 joints
(monotone Hermite; scipy gets a ``CubicHermiteSpline`` over the 6 columns with our resolved tangents, so both
evaluate the same curves, checked before timing) and 20 keyframe quaternions on a random-walk rotation path
(slerp; scipy ``Slerp``).

1. Per tick (one fresh, increasing float t per call, as the playback loop does): 6 ``JointCurve.position`` calls
   + 1 ``OrientationCurve.quat`` vs ``CubicHermiteSpline(t)`` + ``Slerp(t).as_quat()``. Target (issue 25): ours
   <= 1.0 us a tick and >= 100x faster than scipy.
2. Batch, 6 joints x 100k times inside the key range: ``JointCurveBundle(curves)(times)`` vs
   ``CubicHermiteSpline(times)``. Target (issue 25): ours >= 5x scipy's throughput sorted, >= 2x unsorted.

Each case runs ``--repeats`` times with gc disabled, alternating ours and scipy; the table shows medians and the
ratio of the medians (scipy time / our time). Timings on a shared machine are noisy: read the ratios.
``--quick`` runs every case the same way with 3 repeats and a tenth of the ticks (the batches keep their 100k).
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable

import numpy as np
from figures import Report, Target, add_options, print_figures
from scipy.interpolate import CubicHermiteSpline
from scipy.spatial.transform import Rotation, Slerp

from player.interpolation.joint_curve import JointCurve, Key
from player.interpolation.joint_curve_bundle import JointCurveBundle
from player.interpolation.orientation_curve import OrientationCurve
from player.interpolation.rotations import quat_xyzw_from_wxyz

KEYS = 20
JOINTS = 6
BATCH = 100_000


def make_data(seed: int = 0):
    """Key times, joint values (keys, joints) and unit quaternions wxyz (keys, 4)."""
    rng = np.random.default_rng(seed)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 0.9, KEYS - 1))])
    values = np.cumsum(rng.normal(0.0, 0.4, (KEYS, JOINTS)), axis=0)
    steps = Rotation.from_rotvec(rng.normal(0.0, 0.35, (KEYS, 3)))
    path = [steps[0]]
    for k in range(1, KEYS):
        path.append(path[-1] * steps[k])
    quats_xyzw = np.array([r.as_quat() for r in path])
    return times, values, quats_xyzw[:, [3, 0, 1, 2]]


def timed(function: Callable[[], object]) -> float:
    """Wall time of one call, s."""
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def compare(ours: Callable[[], object], theirs: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median times (s) of alternating runs, gc disabled."""
    ours_times, their_times = [], []
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            ours_times.append(timed(ours))
            their_times.append(timed(theirs))
    finally:
        gc.enable()
    return statistics.median(ours_times), statistics.median(their_times)


def main() -> None:
    """Build the curves, check ours against scipy, time both and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=None, help="runs per case (default 9, 3 with --quick)")
    add_options(parser)
    args = parser.parse_args()
    repeats = args.repeats or (3 if args.quick else 9)
    report = Report("interpolation", quick=args.quick)

    times, values, quats_wxyz = make_data()
    curves = [
        JointCurve([Key(t, v) for t, v in zip(times, values[:, j], strict=True)]) for j in range(JOINTS)
    ]
    bundle = JointCurveBundle(curves)
    orientation = OrientationCurve(times, quats_wxyz, "slerp")
    tangents = np.stack([c.tangents_out for c in curves], axis=1)
    scipy_joints = CubicHermiteSpline(times, values, tangents)
    scipy_slerp = Slerp(times, Rotation.from_quat(quat_xyzw_from_wxyz(quats_wxyz)))

    # Same numbers first (quaternions compared sign-free).
    rng = np.random.default_rng(1)
    check_t = np.sort(rng.uniform(times[0], times[-1], 500))
    joint_error = max(abs(np.array([c.position(t) for c in curves]) - scipy_joints(t)).max() for t in check_t)
    batch_error = abs(bundle(check_t) - scipy_joints(check_t)).max()
    ours_q = np.array([orientation.quat(t) for t in check_t])
    their_q = scipy_slerp(check_t).as_quat()[:, [3, 0, 1, 2]]
    quat_error = np.minimum(abs(ours_q - their_q).max(axis=1), abs(ours_q + their_q).max(axis=1)).max()

    tick_count, scipy_tick_count = (2_000, 100) if args.quick else (20_000, 1_000)
    span = times[-1] - times[0]
    tick_times = (times[0] + span * (np.arange(tick_count) + 0.5) / tick_count).tolist()
    scipy_tick_times = tick_times[:: tick_count // scipy_tick_count]
    c0, c1, c2, c3, c4, c5 = curves
    quat = orientation.quat

    def ours_tick() -> None:
        for t in tick_times:
            c0.position(t)
            c1.position(t)
            c2.position(t)
            c3.position(t)
            c4.position(t)
            c5.position(t)
            quat(t)

    def scipy_tick() -> None:
        for t in scipy_tick_times:
            scipy_joints(t)
            scipy_slerp(t).as_quat()

    def ours_joints_tick() -> None:
        for t in tick_times:
            c0.position(t)
            c1.position(t)
            c2.position(t)
            c3.position(t)
            c4.position(t)
            c5.position(t)

    def scipy_joints_tick() -> None:
        for t in scipy_tick_times:
            scipy_joints(t)

    def ours_quat_tick() -> None:
        for t in tick_times:
            quat(t)

    def scipy_quat_tick() -> None:
        for t in scipy_tick_times:
            scipy_slerp(t).as_quat()

    batch_times = np.linspace(times[0], times[-1], BATCH)
    shuffled = np.random.default_rng(2).permutation(batch_times)

    per_tick = (Target("<=", 1.0), Target(">=", 100.0, of="ratio"))
    rows = []
    for name, ours, theirs, n_ours, n_theirs, targets in (
        ("tick: 6 joints + slerp (us/tick)", ours_tick, scipy_tick, tick_count, scipy_tick_count, per_tick),
        (
            "tick: 6 joints only (us/tick)",
            ours_joints_tick,
            scipy_joints_tick,
            tick_count,
            scipy_tick_count,
            (),
        ),
        ("tick: slerp only (us/tick)", ours_quat_tick, scipy_quat_tick, tick_count, scipy_tick_count, ()),
        (
            "batch 6 x 100k sorted (ms)",
            lambda: bundle(batch_times),
            lambda: scipy_joints(batch_times),
            1,
            1,
            (Target(">=", 5.0, of="ratio"),),
        ),
        (
            "batch 6 x 100k unsorted (ms)",
            lambda: bundle(shuffled),
            lambda: scipy_joints(shuffled),
            1,
            1,
            (Target(">=", 2.0, of="ratio"),),
        ),
        (
            "batch 6 x 100k, 6 separate curves (ms)",
            lambda: [c(batch_times) for c in curves],
            lambda: scipy_joints(batch_times),
            1,
            1,
            (),
        ),
        (
            "batch slerp 100k sorted (ms)",
            lambda: orientation(batch_times),
            lambda: scipy_slerp(batch_times).as_quat(),
            1,
            1,
            (),
        ),
    ):
        ours_s, theirs_s = compare(ours, theirs, repeats)
        scale, unit = (1e6, "us") if n_ours > 1 else (1e3, "ms")
        ours_value, their_value = ours_s / n_ours * scale, theirs_s / n_theirs * scale
        case = name.rsplit(" (", 1)[0]
        # One figure per target (a figure holds one): the per-tick case has a time and a ratio target.
        figures = [
            report.add(
                case if k == 0 else f"{case}, ratio",
                ours_value,
                unit,
                better="lower",
                reference=("scipy", their_value),
                target=target,
            )
            for k, target in enumerate(targets or (None,))
        ]
        rows.append((name, ours_value, their_value, figures))

    print(
        f"interpolation benchmark: {KEYS} keys over {span:.1f} s, {JOINTS} joints, {repeats} repeats, medians"
    )
    print(
        f"agreement with scipy: joints scalar {joint_error:.1e}, joints batch {batch_error:.1e}, slerp {quat_error:.1e}"
    )
    print()
    print(f"{'case':<40} {'ours':>10} {'scipy':>10} {'scipy/ours':>11}  target")
    for name, ours_value, their_value, figures in rows:
        ratio = their_value / ours_value
        verdict = ", ".join(
            f"{f.target['text']}  {'met' if f.met else 'NOT MET'}" for f in figures if f.target is not None
        )
        print(f"{name:<40} {ours_value:>10.3f} {their_value:>10.3f} {ratio:>10.1f}x  {verdict}".rstrip())
    print()
    print_figures(report)
    report.write(args.json)


if __name__ == "__main__":
    main()
