"""Benchmark: IK on the shipped arm, ours vs mink: speed, the success table, and a full pose-track compile.

Run: ``.venv/bin/python tests/benchmarks/ik.py [--poses N] [--paths N] [--quick] [--json FILE]``

Success table: ``--paths`` (200) random reachable paths made by forward kinematics of smooth joint paths (sums of
slow sines around random centres across the joint ranges; a quarter of them swing to within 2 deg of a joint
limit), 2 s at 100 Hz. Both solvers start from the same seed, the robot's home (where a real clip starts). mink
tracks warm-started from its solve of the first pose from home; ours is
:func:`player.kinematics.path_tracker.track_path` (the compiler's global start and local tracking). A path is
solved when every sample is within 0.5 mm and 0.1 deg and no step is faster than the joints' velocity limits
(a branch flip). Target: ours 100 %.

Speed:
Both solvers get the same sequence of reachable targets (forward kinematics of a smooth random joint trajectory
sampled at 500 Hz), start from the same configuration, warm-start every solve from the previous solution and
iterate until the site is within 0.5 mm and 0.1 deg of the target (or 50 iterations). mink: ``FrameTask`` on the
``tool`` site with the same orientation weight, ``ConfigurationLimit``, QP solver ``daqp``, LM damping 1e-12
(its default), one ``solve_ik`` + ``integrate_inplace`` per iteration. The errors of both are measured the same
way, from MuJoCo's site pose. Timings are wall-clock on a shared machine, best of 3 interleaved runs: read the
ratio, measured in one run. Target (issue 25): ours >= 5x mink on the 500 Hz path; >= 2x on the 50 Hz one.

Compile: the shipped 10 s pose demo through ``compile_pose_tracks`` at 500 Hz. Target: < 1 s.

``--quick`` runs all three the same way on 200 poses and 3 paths (one of them near a limit).
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco
import numpy as np
from figures import Report, Target, add_options, print_figures

from player.kinematics import IKSolver, load_model
from player.robot import load_robot

RATE = 500.0
REPEATS = 3
#: The success table's paths: duration (s), rate (Hz), share swinging near a limit, closest approach (deg).
PATH_S = 2.0
PATH_RATE = 100.0
NEAR_LIMIT_SHARE = 0.25
NEAR_LIMIT_DEG = 2.0


#: Centre and amplitude (deg) of the benchmark's joint motion: a large workspace sweep that keeps the elbow bent
#: (away from the stretched-arm singularity at elbow = 0) and wrist_roll away from +-90 deg (where the wrist_yaw
#: axis lines up with wrist_pitch's), so that the warm-started solution stays on one IK branch.
CENTRE_DEG = (0.0, 10.0, 70.0, 60.0, 0.0, 0.0)
AMPLITUDE_DEG = (60.0, 25.0, 30.0, 30.0, 50.0, 50.0)


def smooth_trajectory(count: int, seed: int = 1, rate: float = RATE) -> np.ndarray:
    """A smooth joint trajectory (rad) sampled at ``rate``: per joint, a sum of three slow sines (0.1-0.5 Hz)."""
    rng = np.random.default_rng(seed)
    t = np.arange(count) / rate
    q = np.empty((count, len(CENTRE_DEG)))
    for j, (centre, amplitude) in enumerate(zip(CENTRE_DEG, AMPLITUDE_DEG, strict=True)):
        freqs = rng.uniform(0.1, 0.5, 3)
        phases = rng.uniform(0, 2 * math.pi, 3)
        wave = sum(np.sin(2 * math.pi * f * t + p) for f, p in zip(freqs, phases, strict=True)) / 3
        q[:, j] = np.radians(centre + amplitude * wave)
    return q


class SiteError:
    """The pose error of a site measured exactly as our solver measures it (MuJoCo routines, preallocated)."""

    def __init__(self, data: mujoco.MjData, site: int) -> None:
        self.xpos = data.site_xpos[site]
        self.xmat = data.site_xmat[site]
        self.quat, self.inv, self.err, self.vel, self.dp = (np.zeros(n) for n in (4, 4, 4, 3, 3))

    def __call__(self, pos: np.ndarray, quat: np.ndarray) -> tuple[float, float]:
        """(position error m, orientation error rad) after kinematics."""
        mujoco.mju_sub3(self.dp, pos, self.xpos)
        mujoco.mju_mat2Quat(self.quat, self.xmat)
        mujoco.mju_negQuat(self.inv, self.quat)
        mujoco.mju_mulQuat(self.err, quat, self.inv)
        mujoco.mju_quat2Vel(self.vel, self.err, 1.0)
        return mujoco.mju_norm3(self.dp), mujoco.mju_norm3(self.vel)


def run_ours(solver: IKSolver, targets, q0) -> tuple[float, np.ndarray, int]:
    """Solve every target warm-started; returns (seconds, errors (n, 2), iterations)."""
    errors = np.zeros((len(targets), 2))
    iterations = 0
    q = q0
    start = time.perf_counter()
    for k, (pos, quat) in enumerate(targets):
        result = solver.solve(pos, quat, q)
        q = result.q
        errors[k] = result.position_error, result.orientation_error
        iterations += result.iterations
    return time.perf_counter() - start, errors, iterations


def run_mink(model: mujoco.MjModel, site: str, targets, q0, weight: float, tol_p: float, tol_o: float):
    """The same with mink; returns (seconds, errors (n, 2), iterations)."""
    import mink

    configuration = mink.Configuration(model)
    task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=weight)
    limits = [mink.ConfigurationLimit(model)]
    site_error = SiteError(configuration.data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site))
    configuration.update(np.asarray(q0, dtype=float))
    errors = np.zeros((len(targets), 2))
    iterations = 0
    dt = 1.0 / RATE
    start = time.perf_counter()
    for k, (pos, quat) in enumerate(targets):
        task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(np.asarray(quat)), np.asarray(pos)))
        for it in range(51):
            p_err, o_err = site_error(pos, quat)
            if (p_err <= tol_p and o_err <= tol_o) or it == 50:
                break
            velocity = mink.solve_ik(configuration, [task], dt, "daqp", limits=limits)
            configuration.integrate_inplace(velocity, dt)
            iterations += 1
        errors[k] = p_err, o_err
    return time.perf_counter() - start, errors, iterations


def compile_demo(robot, model: mujoco.MjModel) -> tuple[float, int, bool]:
    """Compile the shipped 10 s pose demo at 500 Hz; returns (seconds, samples, report clean)."""
    from player.animation import load_animation
    from player.kinematics import compile_pose_tracks
    from player.robot import configs_dir

    animation = load_animation(configs_dir() / "animations" / "pose_demo.yaml")
    start = time.perf_counter()
    compiled = compile_pose_tracks(animation, robot, RATE, model=model)
    return time.perf_counter() - start, len(compiled.table), compiled.report.is_clean


def compare(solver: IKSolver, count: int, rate: float, report: Report, target: Target) -> float:
    """Run both solvers on ``count`` poses of the smooth path sampled at ``rate``; print a table; return the ratio."""
    q_path = smooth_trajectory(count, rate=rate)
    targets = [tuple(a.copy() for a in solver.forward(q)) for q in q_path]
    q0 = q_path[0]
    mink_args = (solver.orientation_weight, solver.position_tolerance, solver.orientation_tolerance)
    # Best of REPEATS interleaved runs of each (the machine is shared; the first run also warms caches).
    ours_s = mink_s = math.inf
    for _ in range(REPEATS):
        seconds, ours_err, ours_it = run_ours(solver, targets, q0)
        ours_s = min(ours_s, seconds)
        seconds, mink_err, mink_it = run_mink(solver.model, solver.site, targets, q0, *mink_args)
        mink_s = min(mink_s, seconds)
    print(f"\n{count} warm-started poses, path sampled at {rate:g} Hz, tolerance 0.5 mm / 0.1 deg")
    print(
        f"{'':6} {'solves/s':>9} {'us/solve':>9} {'iter/solve':>10} {'max mm':>7} {'max deg':>7} {'failed':>6}"
    )
    for name, seconds, err, its in (("ours", ours_s, ours_err, ours_it), ("mink", mink_s, mink_err, mink_it)):
        tol_p, tol_o = solver.position_tolerance, solver.orientation_tolerance
        failed = int(np.sum((err[:, 0] > tol_p) | (err[:, 1] > tol_o)))
        print(
            f"{name:6} {count / seconds:9.0f} {seconds / count * 1e6:9.1f} {its / count:10.2f} "
            f"{err[:, 0].max() * 1000:7.3f} {math.degrees(err[:, 1].max()):7.3f} {failed:6d}"
        )
    ratio = mink_s / ours_s
    report.add(
        f"solve, {rate:g} Hz path",
        ours_s / count * 1e6,
        "us",
        better="lower",
        reference=("mink", mink_s / count * 1e6),
        target=target,
    )
    print(f"ratio ours/mink: {ratio:.1f}x  (target {target.text('us').removeprefix('ratio ')})")
    return ratio


class RandomPath:
    """One random smooth joint path within the limits: per joint, centre + amplitude * (three slow sines), scaled to +-1."""

    def __init__(self, rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray) -> None:
        n = len(lower)
        margin = np.radians(1.0)
        amplitude = rng.uniform(0.1, 0.6, n)
        amplitude = np.minimum(amplitude, (upper - lower) / 2 - margin)
        centre = rng.uniform(lower + amplitude + margin, upper - amplitude - margin)
        self.freqs = rng.uniform(0.2, 0.6, (n, 3))
        self.phases = rng.uniform(0, 2 * math.pi, (n, 3))
        # Normalise so the extreme over the path is exactly +-amplitude (near-limit paths do reach their edge).
        t = np.linspace(0.0, PATH_S, 2001)
        waves = np.sin(2 * math.pi * self.freqs[None] * t[:, None, None] + self.phases[None]).sum(axis=2)
        peak = np.where(waves.max(axis=0) >= -waves.min(axis=0), waves.max(axis=0), waves.min(axis=0))
        self.scale = 1.0 / np.abs(peak)
        self.near_limit = bool(rng.uniform() < NEAR_LIMIT_SHARE)
        if self.near_limit:
            # Swing joint j to within NEAR_LIMIT_DEG of one of its limits: its wave's extreme (+-1 after the
            # scale) lands there, on the side the extreme is on.
            j = int(rng.integers(n))
            side = float(np.sign(peak[j]))
            edge = (upper[j] if side > 0 else lower[j]) - side * np.radians(NEAR_LIMIT_DEG)
            centre[j] = edge - side * amplitude[j]
        self.centre, self.amplitude = centre, amplitude

    def __call__(self, t: float) -> np.ndarray:
        """Joint positions (rad) at ``t``."""
        wave = np.sin(2 * math.pi * self.freqs * t + self.phases).sum(axis=1)
        return self.centre + self.amplitude * wave * self.scale


def path_solved(
    q: np.ndarray, errors: np.ndarray, step_limits: np.ndarray, tol_p: float, tol_o: float
) -> bool:
    """Every sample within tolerance and no step over the velocity limits."""
    reached = bool(np.all((errors[:, 0] <= tol_p) & (errors[:, 1] <= tol_o)))
    return reached and bool(np.all(np.abs(np.diff(q, axis=0)) <= step_limits * (1 + 1e-9)))


def mink_track(
    model, site: str, targets, q0, weight: float, tol_p: float, tol_o: float, first_iterations: int
):
    """mink warm-started along the targets from ``q0`` (the first solve may take ``first_iterations``)."""
    import mink

    configuration = mink.Configuration(model)
    task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=weight)
    limits = [mink.ConfigurationLimit(model)]
    site_error = SiteError(configuration.data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site))
    configuration.update(np.asarray(q0, dtype=float))
    errors = np.zeros((len(targets), 2))
    q = np.zeros((len(targets), model.nq))
    dt = 1.0 / PATH_RATE
    for k, (pos, quat) in enumerate(targets):
        task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(np.asarray(quat)), np.asarray(pos)))
        cap = first_iterations if k == 0 else 50
        for it in range(cap + 1):
            p_err, o_err = site_error(pos, quat)
            if (p_err <= tol_p and o_err <= tol_o) or it == cap:
                break
            velocity = mink.solve_ik(configuration, [task], dt, "daqp", limits=limits)
            configuration.integrate_inplace(velocity, dt)
        errors[k] = p_err, o_err
        q[k] = configuration.q
    return q, errors


def success_table(robot, solver: IKSolver, paths: int, report: Report) -> None:
    """Print the share of random reachable FK-made paths solved by ours and by mink, both from home."""
    from player.kinematics.path_tracker import track_path

    rng = np.random.default_rng(2026)
    count = round(PATH_S * PATH_RATE) + 1
    times = np.arange(count) / PATH_RATE
    step_limits = np.array([robot.joint(n).velocity_limit / PATH_RATE for n in solver.joint_names])
    tol_p, tol_o = solver.position_tolerance, solver.orientation_tolerance
    home = np.array(solver.home)
    rows = {
        "ours": [0, 0, 0.0, 0.0, 0.0],
        "mink": [0, 0, 0.0, 0.0, 0.0],
    }  # solved, near-limit solved, s, mm, deg
    near = 0
    failures = []
    for index in range(paths):
        path = RandomPath(rng, solver.lower, solver.upper)
        near += path.near_limit
        targets = [tuple(a.copy() for a in solver.forward(path(t))) for t in times]

        def sample(t: float, path=path):
            return tuple(a.copy() for a in solver.forward(path(t)))

        start = time.perf_counter()
        ours = track_path(solver, targets, sample, PATH_RATE, step_limits, home)
        seconds = time.perf_counter() - start
        errors = np.stack([ours.position_errors, ours.orientation_errors], axis=1)
        ok = path_solved(ours.q, errors, step_limits, tol_p, tol_o)
        _tally(rows["ours"], ok, path.near_limit, seconds, errors)
        if not ok:
            failures.append(index)
        start = time.perf_counter()
        q, errors = mink_track(
            solver.model, solver.site, targets, home, solver.orientation_weight, tol_p, tol_o, 200
        )
        seconds = time.perf_counter() - start
        ok = path_solved(q[:, : len(home)], errors, step_limits, tol_p, tol_o)
        _tally(rows["mink"], ok, path.near_limit, seconds, errors)
    print(
        f"\nsuccess table: {paths} random reachable FK-made paths ({PATH_S:g} s at {PATH_RATE:g} Hz, "
        f"{near} near a limit), both from home; solved = every sample within 0.5 mm / 0.1 deg, no flip"
    )
    print(
        f"{'':6} {'solved':>8} {'share':>7} {'near-limit':>10} {'s/path':>7} {'worst mm':>9} {'worst deg':>9}"
    )
    for name, (solved, solved_near, seconds, mm, deg) in rows.items():
        print(
            f"{name:6} {solved:8d} {100 * solved / paths:6.1f}% {solved_near:5d}/{near:<4d} "
            f"{seconds / paths:7.3f} {mm:9.3f} {deg:9.3f}"
        )
    if failures:
        print(f"ours failed on paths {failures}")
    print(f"target: ours 100 % -> {'met' if not failures else 'NOT met'}")
    report.add(
        "success table: share of paths solved",
        100 * rows["ours"][0] / paths,
        "%",
        better="higher",
        reference=("mink", 100 * rows["mink"][0] / paths),
        target=Target(">=", 100.0),
    )


def _tally(row: list, ok: bool, near_limit: bool, seconds: float, errors: np.ndarray) -> None:
    row[0] += ok
    row[1] += ok and near_limit
    row[2] += seconds
    row[3] = max(row[3], float(errors[:, 0].max()) * 1000)
    row[4] = max(row[4], math.degrees(float(errors[:, 1].max())))


def main() -> None:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--poses", type=int, default=None, help="number of poses (default 2000, 200 with --quick)"
    )
    parser.add_argument(
        "--paths",
        type=int,
        default=None,
        help="paths in the success table (default 200, 3 with --quick; 0 skips it)",
    )
    add_options(parser)
    args = parser.parse_args()
    poses = args.poses if args.poses is not None else (200 if args.quick else 2000)
    paths = args.paths if args.paths is not None else (3 if args.quick else 200)
    report = Report("ik", quick=args.quick)

    robot = load_robot()
    model = load_model(robot)
    solver = IKSolver(robot, "tool", model=model)
    print(
        f"IK benchmark on {robot.name} (site 'tool', {len(solver.joint_names)} joints), mujoco {mujoco.__version__}"
    )
    compare(solver, poses, RATE, report, Target(">=", 5.0, of="ratio"))
    compare(solver, poses, 50.0, report, Target(">=", 2.0, of="ratio"))
    if paths:
        success_table(robot, solver, paths, report)

    seconds, samples, clean = compile_demo(robot, model)
    print(
        f"\ncompile_pose_tracks: configs/animations/pose_demo.yaml (10 s) at 500 Hz: {samples} samples in "
        f"{seconds:.3f} s ({samples / seconds:.0f} samples/s, report clean: {clean})  (target < 1 s)"
    )
    report.add("compile_pose_tracks, pose_demo 10 s at 500 Hz", seconds, "s", target=Target("<=", 1.0))
    print()
    print_figures(report)
    report.write(args.json)


if __name__ == "__main__":
    main()
