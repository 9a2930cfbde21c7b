"""Global start, local tracking: solving a whole pose path so that it is reached and continuous wherever it can be.

A warm-started IK stream is local: it follows whichever branch its first solve landed on, and a first solve from
home can land on a far branch that later runs into the limits (or that a 5-joint arm cannot follow). So
:func:`track_path`

1. solves the first sample from many seeds (the preferred pose, home, the present pose, a per-track seed, and a
   deterministic spread within the limits: a Halton sequence) and keeps the distinct solutions;
2. tracks the whole path from each of them, nearest the preferred pose first, warm-starting every sample from the
   previous one; a sample that does not converge, or lands further than the joints' velocity limits allow in one
   period, is retried by continuation (the target is approached in sub-steps from the previous sample);
3. keeps the first path that is reached and continuous throughout; otherwise
4. re-seeds where the best path failed: solves that sample from many seeds and tracks each solution *backwards*
   to the start; one that gets there continuously is a branch that bridges the whole stretch, and the path is
   tracked forward from it (repeated for later failures).

What is still missed is then classified per sample (:func:`classify_miss`): ``position`` / ``orientation``
(no seed reaches the target even without joint limits: outside the workspace or the dexterity of the arm),
``joint limit`` (a seed reaches it once the limits are lifted) or ``branch`` (some seed reaches it, but no
continuous path from the rest of the track does).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from player.kinematics.ik_solver import IKResult, IKSolver

__all__ = [
    "MISS_REASONS",
    "TrackedPath",
    "classify_miss",
    "distinct_solutions",
    "spread_seeds",
    "track_path",
]

#: Seeds spread within the limits for a global solve, and the iteration cap of each cold solve.
SPREAD_SEEDS = 48
COLD_ITERATIONS = 200
#: Two solutions are one branch when no joint differs by more than this (rad).
DISTINCT_RAD = 0.05
#: At most this many start branches are tracked, this many re-seeds tried, and this many branches found at a
#: re-seed tracked back to the start.
MAX_BRANCHES = 12
MAX_RESEEDS = 4
MAX_BRIDGES = 12
#: Sub-steps of the continuation retry of a failed sample.
SUBSTEPS = (4, 16)
#: Samples between two progress reports.
PROGRESS_EVERY = 1000
#: Why a target is missed.
MISS_REASONS = ("position", "orientation", "joint limit", "branch")

Target = tuple[Sequence[float] | np.ndarray, Sequence[float] | np.ndarray]


class TrackedPath(NamedTuple):
    """A path solved sample by sample.

    Attributes:
        q: Joint positions, shape ``(samples, joints)`` (rad).
        position_errors: Position error per sample (m).
        orientation_errors: Constrained orientation error per sample (rad).
        ok: Whether each sample converged.
        continuous: Whether each step into a sample stays within the velocity limits (``continuous[0]`` is True).
    """

    q: np.ndarray
    position_errors: np.ndarray
    orientation_errors: np.ndarray
    ok: np.ndarray
    continuous: np.ndarray

    @property
    def failures(self) -> int:
        """Samples not reached plus steps over the velocity limits."""
        return int(np.count_nonzero(~self.ok) + np.count_nonzero(~self.continuous))

    def first_failure(self) -> int | None:
        """The first sample not reached or not reached continuously (None when there is none)."""
        bad = np.flatnonzero(~self.ok | ~self.continuous)
        return int(bad[0]) if bad.size else None


def spread_seeds(solver: IKSolver, count: int = SPREAD_SEEDS) -> list[np.ndarray]:
    """``count`` configurations spread evenly within the limits (a Halton sequence: deterministic, no clumps)."""
    primes = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53)
    n = len(solver.joint_names)
    lower, upper = solver.lower, solver.upper
    seeds = []
    for i in range(1, count + 1):
        u = np.array([_radical_inverse(i, primes[j % len(primes)]) for j in range(n)])
        seeds.append(lower + u * (upper - lower))
    return seeds


def _radical_inverse(i: int, base: int) -> float:
    result, f = 0.0, 1.0 / base
    while i:
        result += f * (i % base)
        i //= base
        f /= base
    return result


def distinct_solutions(
    solver: IKSolver, target: Target, seeds: Sequence[Sequence[float] | np.ndarray]
) -> tuple[list[IKResult], IKResult]:
    """Solve ``target`` from every seed; return the distinct converged solutions (in seed order) and the best try.

    Each converged answer is polished with a few more steps, so that the samples tracked after it start far
    inside the tolerance (one left at its edge would show as a jump at the start).
    """
    position, quat = target
    found: list[IKResult] = []
    best: IKResult | None = None
    for seed in seeds:
        result = solver.solve(position, quat, seed, max_iterations=COLD_ITERATIONS)
        if best is None or _cost(result, solver) < _cost(best, solver):
            best = result
        if not result.converged:
            continue
        q = np.asarray(result.q)
        if any(np.max(np.abs(q - np.asarray(other.q))) < DISTINCT_RAD for other in found):
            continue
        found.append(solver.solve(position, quat, result.q, min_iterations=3))
    assert best is not None
    return found, best


def _cost(result: IKResult, solver: IKSolver) -> float:
    return result.position_error**2 + (solver.orientation_weight * result.orientation_error) ** 2


def track_path(
    solver: IKSolver,
    targets: Sequence[Target],
    sample: Callable[[float], Target],
    rate: float,
    step_limits: Sequence[float],
    preferred: Sequence[float],
    extra_seeds: Sequence[Sequence[float]] = (),
    progress: Callable[[int], None] | None = None,
) -> TrackedPath:
    """Solve every target of a path (module docstring): reached and continuous wherever a branch allows.

    Args:
        solver: The site's solver (its constraint decides what "reached" means).
        targets: ``(position, quat_wxyz)`` at ``t = k / rate`` for every sample ``k``.
        sample: The path at any time (for the continuation sub-steps between samples).
        rate: Sample rate (Hz).
        step_limits: Largest continuous change per sample per joint (rad): velocity limit / rate.
        preferred: The pose the result should stay nearest (the track's seed, the present pose, or home).
        extra_seeds: More seeds for the first solve (home, the present pose).
        progress: Told how many samples were solved, now and then; the calls add up to ``len(targets)``.

    Returns:
        The chosen path: the first of the branches, in order of distance from ``preferred``, that is reached and
        continuous throughout (tried from the start, then from the re-seeds), or else the one that got furthest
        before its first failure, with what it then missed.
    """
    tracker = _Tracker(solver, targets, sample, rate, np.asarray(step_limits))
    count = len(targets)
    reported = 0

    def report(samples: int) -> None:
        nonlocal reported
        reported += samples
        if progress is not None and samples > 0:
            progress(samples)

    preferred_q = np.clip(np.asarray(preferred, dtype=float), solver.lower, solver.upper)
    seeds = [preferred_q, *map(np.asarray, extra_seeds), *spread_seeds(solver)]
    starts, best_try = distinct_solutions(solver, targets[0], seeds)
    starts.sort(key=lambda r: float(np.linalg.norm(np.asarray(r.q) - preferred_q)))
    if not starts:
        starts = [best_try]
    # Probe each start branch up to its first failure (a failure costs the continuation retries once); the
    # first that gets through is the answer, else the one that got furthest is re-seeded where it failed.
    best_reach = -1
    best: tuple[np.ndarray, list[IKResult] | None] = (np.asarray(starts[0].q), None)
    best_rows: list[IKResult] = []
    for index, start in enumerate(starts[:MAX_BRANCHES]):
        q_start = np.asarray(start.q)
        path, reach = tracker.forward(q_start, report if index == 0 else None, stop_at_failure=True)
        if path is not None:
            report(count - reported)
            return path
        if reach > best_reach:
            best_reach, best, best_rows = reach, (q_start, None), tracker.last_rows
    for _ in range(MAX_RESEEDS):
        bridged = _bridge(tracker, best_rows, preferred_q)
        if bridged is None:
            break
        path, reach, prefix = bridged
        if path is not None:
            report(count - reported)
            return path
        if reach <= best_reach:
            break
        best_reach, best, best_rows = reach, (best[0], prefix), tracker.last_rows
    path, _ = tracker.forward(best[0], None, prefix=best[1])
    assert path is not None
    report(count - reported)
    return path


def _bridge(
    tracker: _Tracker, rows: list[IKResult], preferred: np.ndarray
) -> tuple[TrackedPath | None, int, list[IKResult]] | None:
    """Re-seed where a branch failed (``rows`` are its good samples before) and bridge back to it or the start.

    Each solution of the failed sample is tracked backwards until it joins the failed branch (its sample ``j`` is
    within one velocity-limited step of the branch's sample ``j - 1``: the branches meet, as two IK branches do
    at a singularity) or reaches the start. The spliced path is then tracked forward. Returns the full path of
    the first bridge that gets through, else how far the best one got and its spliced prefix, or None when no
    solution bridges at all.
    """
    k = len(rows)
    if k <= 0:
        return None
    solver = tracker.solver
    q_before = np.asarray(rows[-1].q)
    seeds = [q_before, preferred, *spread_seeds(solver)]
    solutions, _ = distinct_solutions(solver, tracker.targets[k], seeds)
    solutions.sort(key=lambda r: float(np.linalg.norm(np.asarray(r.q) - q_before)))
    best: tuple[TrackedPath | None, int, list[IKResult]] | None = None
    for solution in solutions[:MAX_BRIDGES]:
        prefix = tracker.backward(solution, rows)
        if prefix is None:
            continue
        path, reach = tracker.forward(np.asarray(prefix[0].q), None, stop_at_failure=True, prefix=prefix)
        if path is not None:
            return path, reach, prefix
        if best is None or reach > best[1]:
            best = (None, reach, prefix)
    return best


class _Tracker:
    """Warm-started tracking with continuation retries, forwards or backwards along the sample list."""

    def __init__(
        self,
        solver: IKSolver,
        targets: Sequence[Target],
        sample: Callable[[float], Target],
        rate: float,
        step_limits: np.ndarray,
    ) -> None:
        self.solver = solver
        self.targets = targets
        self.sample = sample
        self.rate = rate
        self.step_limits = (step_limits * (1.0 + 1e-9)).tolist()
        self.last_rows: list[IKResult] = []

    def _step(self, q_prev: Sequence[float], k: int, k_prev: int) -> tuple[IKResult, bool]:
        """Solve sample ``k`` from the solution of ``k_prev``; continuation when one step fails or jumps."""
        solver = self.solver
        position, quat = self.targets[k]
        result = solver.solve(position, quat, q_prev, min_iterations=1)
        if self._good(result, q_prev):
            return result, True
        t_prev, t = k_prev / self.rate, k / self.rate
        for substeps in SUBSTEPS:
            q: Sequence[float] = q_prev
            for i in range(1, substeps + 1):
                if i < substeps:
                    pos_i, quat_i = self.sample(t_prev + (t - t_prev) * i / substeps)
                else:
                    pos_i, quat_i = position, quat
                step = solver.solve(pos_i, quat_i, q, min_iterations=1)
                q = step.q
            if self._good(step, q_prev):
                return step, True
            if step.converged and not result.converged:
                result = step
        return result, result.converged and self._continuous(result, q_prev)

    def _good(self, result: IKResult, q_prev: Sequence[float]) -> bool:
        return result.converged and self._continuous(result, q_prev)

    def _continuous(self, result: IKResult, q_prev: Sequence[float]) -> bool:
        return all(
            abs(a - b) <= limit for a, b, limit in zip(result.q, q_prev, self.step_limits, strict=True)
        )

    def forward(
        self,
        q_start: np.ndarray,
        progress: Callable[[int], None] | None,
        *,
        stop_at_failure: bool = False,
        prefix: list[IKResult] | None = None,
    ) -> tuple[TrackedPath | None, int]:
        """Track the path from ``q_start`` (a solution of the first sample), or onwards from ``prefix``.

        Args:
            q_start: Start of the first solve (unused with ``prefix``).
            progress: Told how many samples were solved, now and then.
            stop_at_failure: Stop at the first sample not reached continuously (a probe).
            prefix: Samples already solved (0 .. m - 1, each reached continuously); tracking goes on from m.

        Returns:
            The path (None when ``stop_at_failure`` and a sample failed) and the index of the first failed
            sample (the sample count when none); :attr:`last_rows` then holds the good samples before it.
        """
        count = len(self.targets)
        if prefix:
            rows = list(prefix)
        else:
            position, quat = self.targets[0]
            rows = [self.solver.solve(position, quat, q_start, min_iterations=1)]
        result = rows[-1]
        continuous = [True] * len(rows)
        first_failure = count if all(r.converged for r in rows) else 0
        for k in range(len(rows), count):
            if first_failure < count and stop_at_failure:
                break
            if result.converged:
                result, cont = self._step(result.q, k, k - 1)
            else:  # inside a missed stretch: no continuation retries (they would cost 20 solves per sample)
                result = self.solver.solve(*self.targets[k], result.q, min_iterations=1)
                cont = True
            rows.append(result)
            # A miss is reported as a miss, not also as a jump.
            continuous.append(cont or not result.converged)
            if first_failure == count and not (result.converged and cont):
                first_failure = k
            if progress is not None and (k + 1) % PROGRESS_EVERY == 0:
                progress(PROGRESS_EVERY)
        if first_failure < count and stop_at_failure:
            self.last_rows = rows[:first_failure]
            return None, first_failure
        if progress is not None and count % PROGRESS_EVERY:
            progress(count % PROGRESS_EVERY)
        path = TrackedPath(
            np.array([r.q for r in rows]),
            np.array([r.position_error for r in rows]),
            np.array([r.orientation_error for r in rows]),
            np.array([r.converged for r in rows], dtype=bool),
            np.array(continuous, dtype=bool),
        )
        return path, first_failure

    def backward(self, solution: IKResult, rows: list[IKResult]) -> list[IKResult] | None:
        """Track ``solution`` (of sample ``len(rows)``) back until it joins ``rows`` or reaches sample 0.

        Returns the spliced samples ``0 .. len(rows)`` (the branch's up to the join, then the bridge), or None
        when a backward step fails first.
        """
        k = len(rows)
        bridge = [solution]
        for j in range(k - 1, -1, -1):
            if self._continuous(bridge[-1], rows[j].q):
                return rows[: j + 1] + bridge[::-1]
            result, good = self._step(bridge[-1].q, j, j + 1)
            if not good:
                return None
            bridge.append(result)
        return bridge[::-1]


def classify_miss(solver: IKSolver, target: Target, q_near: Sequence[float]) -> str:
    """Why ``target`` was missed: one of :data:`MISS_REASONS` (module docstring)."""
    seeds = [np.asarray(q_near), solver.home, *spread_seeds(solver, SPREAD_SEEDS // 2)]
    solutions, best = distinct_solutions(solver, target, seeds)
    if solutions:
        return "branch"
    wide = 2.0 * math.pi
    lower = [lo - wide for lo in solver.lower]
    upper = [hi + wide for hi in solver.upper]
    position, quat = target
    for seed in seeds[:8]:
        free = solver.solve(position, quat, seed, max_iterations=COLD_ITERATIONS, limits=(lower, upper))
        if free.converged:
            return "joint limit"
    position_excess = best.position_error / solver.position_tolerance * solver.constraint.position_weight
    orientation_excess = (
        best.orientation_error / solver.orientation_tolerance * solver.constraint.orientation_weight
    )
    return "position" if position_excess >= orientation_excess else "orientation"
