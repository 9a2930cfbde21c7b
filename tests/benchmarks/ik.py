"""Benchmark: warm-started IK on the shipped arm, ours vs mink, at equal tolerance; and a full pose-track compile.

Run: ``.venv/bin/python tests/benchmarks/ik.py [--poses N]``

Both solvers get the same sequence of reachable targets (forward kinematics of a smooth random joint trajectory
sampled at 500 Hz), start from the same configuration, warm-start every solve from the previous solution and
iterate until the site is within 0.5 mm and 0.1 deg of the target (or 50 iterations). mink: ``FrameTask`` on the
``tool`` site with the same orientation weight, ``ConfigurationLimit``, QP solver ``daqp``, LM damping 1e-12
(its default), one ``solve_ik`` + ``integrate_inplace`` per iteration. The errors of both are measured the same
way, from MuJoCo's site pose. Timings are wall-clock on a shared machine, best of 3 interleaved runs: read the
ratio, measured in one run.
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco
import numpy as np

from player.kinematics import IKSolver, load_model
from player.robot import load_robot

RATE = 500.0
REPEATS = 3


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


def compare(solver: IKSolver, count: int, rate: float) -> float:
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
    print(f"ratio ours/mink: {ratio:.1f}x  (target >= 2x)")
    return ratio


def main() -> None:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--poses", type=int, default=2000, help="number of poses (default %(default)s)")
    args = parser.parse_args()

    robot = load_robot()
    model = load_model(robot)
    solver = IKSolver(robot, "tool", model=model)
    print(
        f"IK benchmark on {robot.name} (site 'tool', {len(solver.joint_names)} joints), mujoco {mujoco.__version__}"
    )
    compare(solver, args.poses, RATE)
    compare(solver, args.poses, 50.0)

    seconds, samples, clean = compile_demo(robot, model)
    print(
        f"\ncompile_pose_tracks: configs/animations/pose_demo.yaml (10 s) at 500 Hz: {samples} samples in "
        f"{seconds:.3f} s ({samples / seconds:.0f} samples/s, report clean: {clean})  (target < 1 s)"
    )


if __name__ == "__main__":
    main()
