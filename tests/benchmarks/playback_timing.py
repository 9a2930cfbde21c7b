"""Benchmark: real-time loop timing on the sim backend, fast-mode speed, and what --lead auto buys.

Run: python tests/benchmarks/playback_timing.py [--seconds 10] [--skip-rt] [--quick] [--json FILE]

Prints, measured in one run:
  1. p50 / p99 / p99.9 lateness, late and missed ticks, and CPU use of the playback loop (demo animation on the
     sim backend, MonotonicClock) at 500 Hz and 1 kHz, beside a plain `time.sleep(dt)` loop and a sleep-until-
     deadline loop at the same rates; with and without SCHED_FIFO (opt-in --rt-priority) where allowed.
  2. Fast mode (FakeClock): simulated seconds per wall second for the 6-DOF arm at 500 Hz control, beside a
     bare `mj_step` loop on the same model with the same steps per tick (what the physics alone costs).
  3. --lead auto on the demo: RMS error between the animation and the measured motion, without and with lead.
Targets (issue 25): 500 Hz p99.9 lateness <= 100 us, <= 0.1 % late and <= 1 missed tick in 10,000; 1 kHz <= 2
missed in 10,000; fast mode within 2.5x of bare `mj_step`; lead auto cuts the RMS error >= 3x.
--quick: 1 s per loop, no SCHED_FIFO, 2 fast-mode runs of one pass.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import time
import warnings

import mujoco
import numpy as np
from figures import Report, Target, add_options, print_figures

from player.animation import load_animation
from player.playback import Playback, PlaybackOptions
from player.playback.clock import FakeClock, MonotonicClock
from player.playback.motion import build_motion
from player.playback.telemetry import Telemetry
from player.robot import configs_dir, load_robot
from sim.backend import SimBackend

DEMO = configs_dir() / "animations" / "demo.yaml"


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def sleep_loop(rate: float, seconds: float) -> tuple[np.ndarray, int, float]:
    """The naive loop: work, then time.sleep(dt). Lateness is measured against the ideal t0 + k*dt."""
    dt = 1.0 / rate
    n = int(seconds * rate)
    late = np.empty(n)
    t0 = time.perf_counter()
    c0 = cpu_seconds()
    for k in range(n):
        late[k] = time.perf_counter() - (t0 + k * dt)
        time.sleep(dt)
    return late, 0, (cpu_seconds() - c0) / (time.perf_counter() - t0)


def sleep_until_loop(rate: float, seconds: float) -> tuple[np.ndarray, int, float]:
    """Absolute deadlines but sleep only (no spin): shows what the last sub-millisecond of spinning buys."""
    dt = 1.0 / rate
    n = int(seconds * rate)
    late = np.empty(n)
    t0 = time.perf_counter()
    c0 = cpu_seconds()
    for k in range(n):
        deadline = t0 + k * dt
        remaining = deadline - time.perf_counter()
        if remaining > 0:
            time.sleep(remaining)
        late[k] = max(0.0, time.perf_counter() - deadline)
    return late, 0, (cpu_seconds() - c0) / (time.perf_counter() - t0)


def player_loop(rate: float, seconds: float) -> tuple[np.ndarray, int, float]:
    robot = load_robot()
    animation = load_animation(DEMO)
    options = PlaybackOptions(rate=rate, loops=max(1, math.ceil(seconds / animation.duration)))
    motion = build_motion(animation, robot, rate).motion
    backend = SimBackend(robot, dt=options.dt)
    telemetry = Telemetry(robot.joint_names, keep_rows=True)  # the lateness of every tick, for percentiles
    limit = int(seconds * rate)
    with backend:
        playback = Playback(motion, robot, backend, MonotonicClock(), options, telemetry)
        playback.on_tick = lambda t, k: playback.request_stop() if k >= limit else None
        t0 = time.perf_counter()
        c0 = cpu_seconds()
        summary = playback.run()
        cpu = (cpu_seconds() - c0) / (time.perf_counter() - t0)
    return np.asarray(telemetry.lateness), summary.missed_ticks, cpu


def row(name: str, late: np.ndarray, missed: int, cpu: float, rate: float) -> str:
    if late.size == 0:
        raise RuntimeError(f"{name}: no tick was timed")
    us = late * 1e6
    p50, p99, p999 = np.percentile(us, [50, 99, 99.9])
    late_ticks = int(np.sum(late > 0.1 / rate))
    return (
        f"{name:<34}{p50:>9.1f}{p99:>10.1f}{p999:>11.1f}{us.max():>11.1f}{late_ticks:>7}{missed:>8}"
        f"{len(late):>8}{cpu * 100:>7.0f}%"
    )


def timing(seconds: float, skip_rt: bool, report: Report) -> None:
    print(f"1. lateness over {seconds:g} s (us); late = more than 10% of a period; cpu = process CPU / wall")
    print("   time.sleep(dt): the plain loop, whose lateness against t0 + k*dt accumulates (drift);")
    print("   sleep to deadline: absolute deadlines, sleep only; player: absolute deadlines, sleep then spin")
    print(
        f"{'loop':<34}{'p50':>9}{'p99':>10}{'p99.9':>11}{'max':>11}{'late':>7}{'missed':>8}{'ticks':>8}{'cpu':>8}"
    )
    modes = [("normal", None)]
    if not skip_rt:
        modes.append(("SCHED_FIFO 50", 50))
    for label, prio in modes:
        if prio is not None:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            except OSError as exc:
                print(f"   ({label} not available: {exc})")
                continue
        for rate in (500.0, 1000.0):
            print(row(f"time.sleep(dt) {rate:g} Hz [{label}]", *sleep_loop(rate, seconds), rate))
            reference = sleep_until_loop(rate, seconds)
            print(row(f"sleep to deadline {rate:g} Hz [{label}]", *reference, rate))
            ours = player_loop(rate, seconds)
            print(row(f"player on sim {rate:g} Hz [{label}]", *ours, rate))
            loop_figures(report, f"{rate:g} Hz [{label}]", rate, ours, reference)
        if prio is not None:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def loop_figures(
    report: Report,
    label: str,
    rate: float,
    ours: tuple[np.ndarray, int, float],
    reference: tuple[np.ndarray, int, float],
) -> None:
    """The loop's figures beside the sleep-to-deadline loop's, with issue 25's targets."""
    late, missed, _ = ours
    ref_late = reference[0]
    p99, p999 = np.percentile(late * 1e6, [99, 99.9])
    ref_p99, ref_p999 = np.percentile(ref_late * 1e6, [99, 99.9])
    report.add(f"loop {label} p99 lateness", p99, "us", reference=("sleep to deadline", ref_p99))
    p999_target = Target("<=", 100.0) if rate == 500.0 else None
    report.add(
        f"loop {label} p99.9 lateness",
        p999,
        "us",
        reference=("sleep to deadline", ref_p999),
        target=p999_target,
    )
    late_share = 100.0 * float(np.mean(late > 0.1 / rate))
    ref_share = 100.0 * float(np.mean(ref_late > 0.1 / rate))
    share_target = Target("<=", 0.1) if rate == 500.0 else None
    report.add(
        f"loop {label} late ticks",
        late_share,
        "%",
        reference=("sleep to deadline", ref_share),
        target=share_target,
    )
    per_10k = 1e4 * missed / max(1, late.size)
    report.add(
        f"loop {label} missed ticks", per_10k, "per 10k", target=Target("<=", 1.0 if rate == 500.0 else 2.0)
    )


def bare_mj_step(robot, options: PlaybackOptions, ticks: int) -> float:
    """Wall seconds of ``ticks`` bare ``mj_step`` calls on the sim backend's own model, as many steps per tick."""
    backend = SimBackend(robot, dt=options.dt)
    model, data, substeps = backend.simulation.model, backend.simulation.data, backend.substeps
    t0 = time.perf_counter()
    for _ in range(ticks):
        mujoco.mj_step(model, data, substeps)
    return time.perf_counter() - t0


def fast_mode(runs: int, loops: int, report: Report) -> None:
    robot = load_robot()
    animation = load_animation(DEMO)
    rate = 500.0
    options = PlaybackOptions(rate=rate, loops=loops)
    motion = build_motion(animation, robot, rate).motion
    factors = []
    bare = []
    for _ in range(runs):  # interleaved with the reference, so both see the same machine
        backend = SimBackend(robot, dt=options.dt)
        with backend:
            playback = Playback(motion, robot, backend, FakeClock(), options)
            t0 = time.perf_counter()
            summary = playback.run()
            wall = time.perf_counter() - t0
        factors.append(summary.ticks * options.dt / wall)
        bare.append(summary.ticks * options.dt / bare_mj_step(robot, options, summary.ticks))
    ours, reference = float(np.median(factors)), float(np.median(bare))
    print(
        f"2. fast mode, 6-DOF arm at {rate:g} Hz: {ours:.0f}x real time "
        f"(runs: {', '.join(f'{f:.0f}x' for f in factors)}); bare mj_step, same model and steps: "
        f"{reference:.0f}x; ours takes {reference / ours:.2f}x its time (target <= 2.5x)"
    )
    report.add(
        "fast mode, sim at 500 Hz",
        ours,
        "x real time",
        better="higher",
        reference=("bare mj_step", reference),
        target=Target(">=", 1 / 2.5, of="ratio"),
    )


def lead(report: Report) -> None:
    robot = load_robot()
    animation = load_animation(DEMO)
    rate = 100.0
    motion = build_motion(animation, robot, rate).motion
    lag = tuple(j.lag_s for j in robot.joints)
    variants = (
        ("no lead", PlaybackOptions(rate=rate)),
        ("lead auto", PlaybackOptions(rate=rate, lead_s=lag)),
        ("+ gravity ff", PlaybackOptions(rate=rate, lead_s=lag, gravity_feedforward=True)),
    )
    results = {}
    for label, options in variants:
        telemetry = Telemetry(robot.joint_names, keep_rows=True)
        backend = SimBackend(robot, dt=options.dt, initial_positions=robot.home)
        with backend:
            Playback(motion, robot, backend, FakeClock(), options, telemetry).run()
        t = np.asarray(telemetry.times)
        meas = np.asarray(telemetry.measured)
        keep = (t >= 0) & (t <= motion.duration)
        target = np.asarray([_full(motion, robot, x) for x in t[keep]])
        results[label] = np.sqrt(np.mean((meas[keep] - target) ** 2, axis=0))
    print("3. RMS error between the animation and the measured motion (deg), demo at 100 Hz on the sim arm")
    print(f"{'joint':<14}" + "".join(f"{label:>14}" for label, _ in variants) + f"{'ratio':>9}{'ratio':>9}")
    for j, name in enumerate(robot.joint_names):
        a, b, c = (math.degrees(results[label][j]) for label, _ in variants)
        print(f"{name:<14}{a:>14.3f}{b:>14.3f}{c:>14.3f}{a / b:>8.1f}x{a / c:>8.1f}x")
    a, b, c = (math.degrees(float(np.sqrt(np.mean(results[label] ** 2)))) for label, _ in variants)
    print(f"{'all joints':<14}{a:>14.3f}{b:>14.3f}{c:>14.3f}{a / b:>8.1f}x{a / c:>8.1f}x   (target >= 3x)")
    report.add(
        "RMS error, lead auto (demo, 100 Hz)",
        b,
        "deg",
        reference=("no lead", a),
        target=Target(">=", 3, of="ratio"),
    )
    report.add("RMS error, lead auto + gravity ff", c, "deg", reference=("no lead", a))
    print(
        "   (ratios: no lead / lead auto, and no lead / lead auto with --gravity-feedforward; the shoulder and"
    )
    print(
        "    elbow carry the arm's weight: their error without feedforward is mostly the servo's static sag)"
    )


def _full(motion, robot, t):
    from player.playback.motion import RobotFrame

    return RobotFrame(motion, robot, hold=robot.home)(t)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=10.0, help="seconds per timed loop (default 10)")
    parser.add_argument("--skip-rt", action="store_true", help="do not try SCHED_FIFO")
    add_options(parser)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    report = Report("playback_timing", args.quick)
    seconds = 1.0 if args.quick else args.seconds
    timing(seconds, args.skip_rt or args.quick, report)
    fast_mode(2 if args.quick else 7, 1 if args.quick else 3, report)
    lead(report)
    print()
    print_figures(report)
    report.write(args.json)


if __name__ == "__main__":
    main()
