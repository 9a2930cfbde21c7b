"""Compile before moving: solve every pose track at the control rate into a joint-space table.

The table is then streamed like any joint animation (:class:`CompiledPoses` is a ``player.playback.motion.Motion``), and
the :class:`~player.kinematics.ik_report.IKReport` says, before anything moves, where the targets were out of reach and where
consecutive solutions jump faster than the velocity limits (an IK branch flip). Compiling never raises for those:
the caller decides (the CLI refuses to play unless told to clamp).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from player.errors import AnimationError, UnknownNameError
from player.kinematics.ik_report import BranchFlip, IKReport, UnreachableInterval
from player.kinematics.ik_solver import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKSolver,
)
from player.kinematics.mjcf import load_model, site_names
from player.robot import Robot

#: Samples between two progress reports.
PROGRESS_EVERY = 1000
#: Iteration cap of the first (cold) solve of a track, and the number of extra seeds tried when it fails.
COLD_ITERATIONS = 200
COLD_SEEDS = 24
#: Over-limit steps of one joint less than this far apart (s) are reported as one branch flip.
FLIP_MERGE_S = 0.1


@dataclass(frozen=True)
class CompiledPoses:
    """Pose tracks solved into joint positions at a fixed rate; a ``Motion`` over the chain joints.

    Attributes:
        joint_names: The chain joints driven by the pose tracks, in robot order.
        duration: The animation's duration (s).
        rate: Sample rate of the table (Hz); row ``k`` is time ``k / rate``.
        table: Joint positions, shape ``(samples, len(joint_names))`` (rad), read-only.
        position_errors: Worst position error over the sites at each sample (m), read-only.
        orientation_errors: Worst orientation error over the sites at each sample (rad), read-only.
        report: Unreachable intervals and branch flips.
    """

    joint_names: tuple[str, ...]
    duration: float
    rate: float
    table: np.ndarray
    position_errors: np.ndarray
    orientation_errors: np.ndarray
    report: IKReport
    _rows: tuple[tuple[float, ...], ...] = field(repr=False, compare=False, default=())

    @property
    def times(self) -> np.ndarray:
        """Sample times (s)."""
        return np.arange(len(self.table)) / self.rate

    def positions(self, t: float) -> list[float]:
        """Joint positions (rad) at animation time ``t``: linear interpolation between table rows, O(1).

        Before 0 the first row holds, after the last sample the last row.
        """
        rows = self._rows
        last = len(rows) - 1
        x = t * self.rate
        if x <= 0.0 or last <= 0:
            return list(rows[0]) if rows else []
        k = int(x)
        u = x - k
        if u > 1.0 - 1e-9:  # t = k / rate computed in floating point lands a hair below k
            k += 1
            u = 0.0
        if k >= last:
            return list(rows[last])
        if u < 1e-9:
            return list(rows[k])
        return [a + (b - a) * u for a, b in zip(rows[k], rows[k + 1], strict=True)]


def compile_pose_tracks(
    animation: Any,
    robot: Robot,
    rate: float,
    *,
    model: mujoco.MjModel | None = None,
    initial: Sequence[float] | None = None,
    position_tolerance: float = POSITION_TOLERANCE,
    orientation_tolerance: float = ORIENTATION_TOLERANCE,
    progress: Callable[[int], None] | None = None,
) -> CompiledPoses:
    """Solve every pose track of ``animation`` at ``t = k / rate`` for ``k = 0 .. round(duration * rate)``.

    Each sample is warm-started from the previous solution; the first one from ``initial`` (robot joint order,
    rad; the robot's home when omitted), with extra deterministic seeds if that does not converge.

    Args:
        animation: A ``player.animation.Animation`` (uses ``poses``, ``tracks``, ``duration``, ``source``).
        robot: The robot; its MJCF model is used unless ``model`` is given.
        rate: Control rate (Hz).
        model: An already loaded model of the robot.
        initial: Start configuration for the first solve, all robot joints in robot order (rad).
        position_tolerance: IK tolerance (m).
        orientation_tolerance: IK tolerance (rad).
        progress: Called now and then with the number of samples solved since the last call (for a progress
            bar; the total is ``len(animation.poses) * (round(duration * rate) + 1)``).

    Returns:
        The joint table over the chain joints and the report (which may list problems; this does not raise).

    Raises:
        UnknownNameError: A pose track is keyed on a site the model does not have (lists the known sites).
        AnimationError: A joint track drives a joint that a pose track also drives (names both), or two pose
            tracks share a joint.
        KinematicsError: A site's chain cannot be solved (ball/free joints, joints missing from the robot).
    """
    if not rate > 0.0:
        raise ValueError(f"rate must be positive, got {rate}")
    model = model if model is not None else load_model(robot)
    source = getattr(animation, "source", None)
    poses = dict(animation.poses)
    known_sites = site_names(model)
    solvers: dict[str, IKSolver] = {}
    owner: dict[str, str] = {}
    for site in poses:
        if not known_sites:
            raise AnimationError(
                f"unknown site {site!r}; the robot model {robot.model_path} has no named sites",
                source=source,
                field=f"poses.{site}",
            )
        if site not in known_sites:
            raise UnknownNameError("site", site, known_sites, source=source, field=f"poses.{site}")
        solver = IKSolver(
            robot,
            site,
            model=model,
            position_tolerance=position_tolerance,
            orientation_tolerance=orientation_tolerance,
        )
        for joint in solver.joint_names:
            if joint in owner:
                raise AnimationError(
                    f"pose tracks {owner[joint]!r} and {site!r} both drive joint {joint!r}",
                    source=source,
                    field=f"poses.{site}",
                )
            owner[joint] = site
        solvers[site] = solver
    for track in animation.tracks:
        if track in owner:
            chain = ", ".join(solvers[owner[track]].joint_names)
            raise AnimationError(
                f"joint track {track!r} drives a joint that pose track {owner[track]!r} also drives "
                f"(its chain: {chain}); remove one of them",
                source=source,
                field=f"tracks.{track}",
            )

    joint_names = tuple(n for n in robot.joint_names if n in owner)
    count = round(animation.duration * rate) + 1
    table = np.zeros((count, len(joint_names)))
    pos_err = np.zeros(count)
    ori_err = np.zeros(count)
    unreachable: list[UnreachableInterval] = []
    flips: list[BranchFlip] = []
    start = dict(zip(robot.joint_names, initial if initial is not None else robot.home, strict=True))
    for site, solver in solvers.items():
        columns = [joint_names.index(n) for n in solver.joint_names]
        q, p_err, o_err, ok = _solve_track(
            poses[site], solver, rate, count, [start[n] for n in solver.joint_names], progress
        )
        table[:, columns] = q
        np.maximum(pos_err, p_err, out=pos_err)
        np.maximum(ori_err, o_err, out=ori_err)
        unreachable += _unreachable_intervals(site, ok, p_err, o_err, rate)
        limits = [robot.joint(n).velocity_limit / rate for n in solver.joint_names]
        flips += _branch_flips(site, solver.joint_names, q, limits, rate)
    for array in (table, pos_err, ori_err):
        array.setflags(write=False)
    report = IKReport(tuple(unreachable), tuple(flips), position_tolerance, orientation_tolerance)
    return CompiledPoses(
        joint_names=joint_names,
        duration=float(animation.duration),
        rate=float(rate),
        table=table,
        position_errors=pos_err,
        orientation_errors=ori_err,
        report=report,
        _rows=tuple(tuple(row) for row in table.tolist()),
    )


def _solve_track(
    track: Any,
    solver: IKSolver,
    rate: float,
    count: int,
    initial: list[float],
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve one pose track warm-started sample by sample; returns (q, position error, orientation error, ok)."""
    q = np.zeros((count, len(solver.joint_names)))
    p_err = np.zeros(count)
    o_err = np.zeros(count)
    ok = np.zeros(count, dtype=bool)
    position, quat = track.sample(0.0)
    result = _cold_solve(solver, position, quat, initial)
    for k in range(count):
        if k:
            position, quat = track.sample(k / rate)
            result = solver.solve(position, quat, result.q, min_iterations=1)
        q[k] = result.q
        p_err[k] = result.position_error
        o_err[k] = result.orientation_error
        ok[k] = result.converged
        if progress is not None and k % PROGRESS_EVERY == PROGRESS_EVERY - 1:
            progress(PROGRESS_EVERY)
    if progress is not None and count % PROGRESS_EVERY:
        progress(count % PROGRESS_EVERY)
    return q, p_err, o_err, ok


def _cold_solve(solver: IKSolver, position: Any, quat: Any, initial: list[float]) -> IKResult:
    """The first solve: from ``initial``, then from deterministic seeds until one converges.

    A converged answer is polished with a few more steps: the warm-started samples after it land far inside the
    tolerance, and a first sample left at the edge of it would show as a jump (an acceleration spike) at t = 0.
    """
    best = solver.solve(position, quat, initial, max_iterations=COLD_ITERATIONS)
    if not best.converged:
        rng = np.random.default_rng(0)
        for _ in range(COLD_SEEDS):
            seed = rng.uniform(solver.lower, solver.upper)
            result = solver.solve(position, quat, seed, max_iterations=COLD_ITERATIONS)
            if _cost(result, solver) < _cost(best, solver):
                best = result
            if result.converged:
                break
    return solver.solve(position, quat, best.q, min_iterations=3) if best.converged else best


def _cost(result: IKResult, solver: IKSolver) -> float:
    return result.position_error**2 + (solver.orientation_weight * result.orientation_error) ** 2


def _unreachable_intervals(
    site: str, ok: np.ndarray, p_err: np.ndarray, o_err: np.ndarray, rate: float
) -> list[UnreachableInterval]:
    intervals: list[UnreachableInterval] = []
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return intervals
    # Split the failing sample indices into runs of consecutive indices.
    breaks = np.flatnonzero(np.diff(bad) > 1)
    for first, last in zip(np.r_[0, breaks + 1], np.r_[breaks, bad.size - 1], strict=True):
        i, j = int(bad[first]), int(bad[last])
        intervals.append(
            UnreachableInterval(
                site=site,
                start=i / rate,
                end=j / rate,
                max_position_error=float(p_err[i : j + 1].max()),
                max_orientation_error=float(o_err[i : j + 1].max()),
            )
        )
    return intervals


def _branch_flips(
    site: str, joints: tuple[str, ...], q: np.ndarray, limits: list[float], rate: float
) -> list[BranchFlip]:
    flips: list[BranchFlip] = []
    jumps = np.abs(np.diff(q, axis=0))
    gap = max(1, round(FLIP_MERGE_S * rate))
    for column, (joint, limit) in enumerate(zip(joints, limits, strict=True)):
        over = np.flatnonzero(jumps[:, column] > limit * (1.0 + 1e-9))
        if over.size == 0:
            continue
        breaks = np.flatnonzero(np.diff(over) > gap)
        for first, last in zip(np.r_[0, breaks + 1], np.r_[breaks, over.size - 1], strict=True):
            run = over[first : last + 1]
            worst = int(run[np.argmax(jumps[run, column])])
            flips.append(
                BranchFlip(
                    site=site,
                    joint=joint,
                    time=(worst + 1) / rate,
                    jump=float(jumps[worst, column]),
                    limit=limit,
                    start=(int(run[0]) + 1) / rate,
                    end=(int(run[-1]) + 1) / rate,
                    steps=int(run.size),
                )
            )
    flips.sort(key=lambda f: (f.start, joints.index(f.joint)))
    return flips


__all__ = ["FLIP_MERGE_S", "CompiledPoses", "compile_pose_tracks"]
