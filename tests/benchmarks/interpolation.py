"""Benchmark: keyframe interpolation, ours vs scipy, measured side by side in one run.

Run: ``.venv/bin/python tests/benchmarks/interpolation.py [--repeats N]``

Data as in ``reference/interpolation.md`` §2.1: 20 keys at non-uniform times 0.3-0.9 s apart (about 12 s), 6 joints
(monotone Hermite; scipy gets a ``CubicHermiteSpline`` over the 6 columns with our resolved tangents, so both
evaluate the same curves, checked before timing) and 20 keyframe quaternions on a random-walk rotation path
(slerp; scipy ``Slerp``).

1. Per tick (one fresh, increasing float t per call, as the playback loop does): 6 ``JointCurve.position`` calls
   + 1 ``OrientationCurve.quat`` vs ``CubicHermiteSpline(t)`` + ``Slerp(t).as_quat()``. Target: ours >= 30x faster.
2. Batch, 6 joints x 100k sorted times inside the key range: ``JointCurveBundle(curves)(times)`` vs
   ``CubicHermiteSpline(times)``. Target: ours >= 1.0x scipy's throughput.

Each case runs ``--repeats`` times with gc disabled, alternating ours and scipy; the table shows medians and the
ratio of the medians (scipy time / our time). Timings on a shared machine are noisy: read the ratios.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable

import numpy as np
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
    parser.add_argument("--repeats", type=int, default=9, help="runs per case (default %(default)s)")
    args = parser.parse_args()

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

    tick_count, scipy_tick_count = 20_000, 1_000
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

    rows = []
    for name, ours, theirs, n_ours, n_theirs, target in (
        ("tick: 6 joints + slerp (us/tick)", ours_tick, scipy_tick, tick_count, scipy_tick_count, 30.0),
        (
            "tick: 6 joints only (us/tick)",
            ours_joints_tick,
            scipy_joints_tick,
            tick_count,
            scipy_tick_count,
            None,
        ),
        ("tick: slerp only (us/tick)", ours_quat_tick, scipy_quat_tick, tick_count, scipy_tick_count, None),
        (
            "batch 6 x 100k sorted (ms)",
            lambda: bundle(batch_times),
            lambda: scipy_joints(batch_times),
            1,
            1,
            1.0,
        ),
        (
            "batch 6 x 100k unsorted (ms)",
            lambda: bundle(shuffled),
            lambda: scipy_joints(shuffled),
            1,
            1,
            None,
        ),
        (
            "batch 6 x 100k, 6 separate curves (ms)",
            lambda: [c(batch_times) for c in curves],
            lambda: scipy_joints(batch_times),
            1,
            1,
            None,
        ),
        (
            "batch slerp 100k sorted (ms)",
            lambda: orientation(batch_times),
            lambda: scipy_slerp(batch_times).as_quat(),
            1,
            1,
            None,
        ),
    ):
        ours_s, theirs_s = compare(ours, theirs, args.repeats)
        unit = 1e6 if n_ours > 1 else 1e3
        rows.append((name, ours_s / n_ours * unit, theirs_s / n_theirs * unit, target))

    print(
        f"interpolation benchmark: {KEYS} keys over {span:.1f} s, {JOINTS} joints, {args.repeats} repeats, medians"
    )
    print(
        f"agreement with scipy: joints scalar {joint_error:.1e}, joints batch {batch_error:.1e}, slerp {quat_error:.1e}"
    )
    print()
    print(f"{'case':<40} {'ours':>10} {'scipy':>10} {'scipy/ours':>11}  target")
    for name, ours_value, their_value, target in rows:
        ratio = their_value / ours_value
        verdict = "" if target is None else f">= {target:g}x  {'met' if ratio >= target else 'NOT MET'}"
        print(f"{name:<40} {ours_value:>10.3f} {their_value:>10.3f} {ratio:>10.1f}x  {verdict}")


if __name__ == "__main__":
    main()
