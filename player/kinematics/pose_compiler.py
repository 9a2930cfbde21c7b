"""Compile before moving: solve every pose track at the control rate into a joint-space table.

The table is then streamed like any joint animation (:class:`CompiledPoses` is a ``player.playback.motion.Motion``), and
the :class:`~player.kinematics.ik_report.IKReport` says, before anything moves, where the targets were out of reach and where
consecutive solutions jump faster than the velocity limits (an IK branch flip). Compiling never raises for those:
the caller decides (the CLI refuses to play unless told to clamp).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from player.errors import AnimationError, UnknownNameError
from player.kinematics.ik_report import BranchFlip, IKReport, UnreachableInterval
from player.kinematics.ik_solver import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKSolver,
)
from player.kinematics.mjcf import body_names, load_model, site_names
from player.kinematics.path_tracker import TrackedPath, classify_miss, track_path
from player.robot import Robot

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
    _slopes: tuple[tuple[float, ...], ...] = field(repr=False, compare=False, default=())

    @property
    def times(self) -> np.ndarray:
        """Sample times (s)."""
        return np.arange(len(self.table)) / self.rate

    def positions(self, t: float) -> list[float]:
        """Joint positions (rad) at animation time ``t``: a C1 cubic through the table rows, O(1).

        At ``t = k / rate`` it is row ``k`` exactly. Between rows it is the cubic Hermite with central-difference
        tangents (Catmull-Rom on the rows), so a player sampling between rows (another rate, a time lead) sees a
        joint velocity without corners; straight lines between rows would put one at every row. Before 0 the
        first row holds, after the last sample the last row.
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
        u2 = u * u
        u3 = u2 * u
        h00 = 2.0 * u3 - 3.0 * u2 + 1.0
        h10 = u3 - 2.0 * u2 + u
        h01 = 1.0 - h00
        h11 = u3 - u2
        slopes = self._slopes
        return [
            h00 * a + h10 * ma + h01 * b + h11 * mb
            for a, b, ma, mb in zip(rows[k], rows[k + 1], slopes[k], slopes[k + 1], strict=True)
        ]


def _row_slopes(table: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """Per-row tangents (change per row): central differences inside, one-sided at the ends."""
    if len(table) < 2:
        return tuple(tuple(0.0 for _ in row) for row in table.tolist())
    slopes = np.empty_like(table)
    slopes[1:-1] = 0.5 * (table[2:] - table[:-2])
    slopes[0] = table[1] - table[0]
    slopes[-1] = table[-1] - table[-2]
    return tuple(tuple(row) for row in slopes.tolist())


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
    held_qpos: Sequence[float] | None = None,
) -> CompiledPoses:
    """Solve every pose track of ``animation`` at ``t = k / rate`` for ``k = 0 .. round(duration * rate)``.

    Global start, local tracking (:func:`player.kinematics.path_tracker.track_path`): the first sample is solved
    from many seeds (the track's ``seed:`` over ``initial``, ``initial`` (the present pose; home when omitted),
    home, and a spread within the limits); the path is tracked from each distinct solution, nearest the preferred
    pose first, and the first that is reached and continuous throughout is kept; otherwise the tracker re-seeds
    where it failed and bridges back to the start. What is still missed is reported with its reason.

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
        held_qpos: The whole model ``qpos`` at which to hold what IK does not move (a free-joint base's present
            pose); the ``home`` keyframe's (else the model's ``qpos0``) when omitted.

    Returns:
        The joint table over the chain joints and the report (which may list problems; this does not raise).

    Raises:
        UnknownNameError: A pose track is keyed on a site the model does not have (lists the known sites), or
            its ``seed:`` names a joint not on the site's chain.
        AnimationError: A joint track drives a joint that a pose track also drives (names both), or two pose
            tracks share a joint.
        KinematicsError: A site's chain cannot be solved (joints missing from the robot).
    """
    if not rate > 0.0:
        raise ValueError(f"rate: expected a positive rate (Hz), found {rate}")
    model = model if model is not None else load_model(robot)
    source = getattr(animation, "source", None)
    poses = dict(animation.poses)
    frames = _body_frames(poses, model, robot, source)
    if frames:
        model = load_model(robot, frames)  # a site at each keyed body (and its offset)
    solvers, owner = _site_solvers(
        poses, robot, model, source, position_tolerance, orientation_tolerance, held_qpos
    )
    _refuse_shared_joints(animation.tracks, owner, solvers, source)
    joint_names = tuple(n for n in robot.joint_names if n in owner)
    count = round(animation.duration * rate) + 1
    table = np.zeros((count, len(joint_names)))
    pos_err = np.zeros(count)
    ori_err = np.zeros(count)
    unreachable: list[UnreachableInterval] = []
    flips: list[BranchFlip] = []
    start = dict(zip(robot.joint_names, initial if initial is not None else robot.home, strict=True))
    times = np.arange(count) / rate
    for site, solver in solvers.items():
        pose = poses[site]
        limits = [robot.joint(n).velocity_limit / rate for n in solver.joint_names]
        path = _track_site(solver, pose, times, rate, limits, start, robot, animation.scale, progress)
        table[:, [joint_names.index(n) for n in solver.joint_names]] = path.q
        np.maximum(pos_err, path.position_errors, out=pos_err)
        np.maximum(ori_err, path.orientation_errors, out=ori_err)
        unreachable += _unreachable_intervals(site, path, solver, pose, rate)
        flips += _branch_flips(site, solver.joint_names, path.q, limits, rate)
    report = IKReport(tuple(unreachable), tuple(flips), position_tolerance, orientation_tolerance)
    return _compiled(joint_names, float(animation.duration), float(rate), table, pos_err, ori_err, report)


def _compiled(
    joint_names: tuple[str, ...],
    duration: float,
    rate: float,
    table: np.ndarray,
    pos_err: np.ndarray,
    ori_err: np.ndarray,
    report: IKReport,
) -> CompiledPoses:
    """The solved table as a ``Motion``: its arrays made read-only, its rows and tangents kept for sampling."""
    for array in (table, pos_err, ori_err):
        array.setflags(write=False)
    return CompiledPoses(
        joint_names=joint_names,
        duration=duration,
        rate=rate,
        table=table,
        position_errors=pos_err,
        orientation_errors=ori_err,
        report=report,
        _rows=tuple(tuple(row) for row in table.tolist()),
        _slopes=_row_slopes(table),
    )


def _site_solvers(
    poses: dict[str, Any],
    robot: Robot,
    model: mujoco.MjModel,
    source: str | None,
    position_tolerance: float,
    orientation_tolerance: float,
    held_qpos: Sequence[float] | None,
) -> tuple[dict[str, IKSolver], dict[str, str]]:
    """A solver per pose track, and the pose track that owns each chain joint.

    Raises:
        UnknownNameError: A track's ``seed:`` names a joint not on its site's chain.
        AnimationError: Two pose tracks share a joint.
    """
    solvers: dict[str, IKSolver] = {}
    owner: dict[str, str] = {}
    for site in poses:
        solver = IKSolver(
            robot,
            site,
            model=model,
            position_tolerance=position_tolerance,
            orientation_tolerance=orientation_tolerance,
            constraint=poses[site].constraint,
            held_qpos=held_qpos,
        )
        for name in poses[site].seed or {}:
            if name not in solver.joint_names:
                raise UnknownNameError(
                    "seed joint", name, solver.joint_names, source=source, field=f"poses.{site}.seed.{name}"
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
    return solvers, owner


def _refuse_shared_joints(
    tracks: Mapping[str, Any], owner: dict[str, str], solvers: dict[str, IKSolver], source: str | None
) -> None:
    """Raise AnimationError when a joint track drives a joint a pose track drives (naming both)."""
    for track in tracks:
        if track in owner:
            chain = ", ".join(solvers[owner[track]].joint_names)
            raise AnimationError(
                f"joint track {track!r} drives a joint that pose track {owner[track]!r} also drives "
                f"(its chain: {chain}); remove one of them",
                source=source,
                field=f"tracks.{track}",
            )


def _track_site(
    solver: IKSolver,
    pose: Any,
    times: np.ndarray,
    rate: float,
    limits: list[float],
    start: dict[str, float],
    robot: Robot,
    file_scale: float,
    progress: Callable[[int], None] | None,
) -> TrackedPath:
    """Track one pose track's path, preferring its seed over ``start``, also trying ``start`` and home."""
    home = dict(zip(robot.joint_names, robot.home, strict=True))
    preferred = {**start, **_seed_in_si(pose.seed or {}, robot, file_scale)}
    return track_path(
        solver,
        _targets(pose, times),
        pose.sample,
        rate,
        limits,
        [preferred[n] for n in solver.joint_names],
        extra_seeds=[[start[n] for n in solver.joint_names], [home[n] for n in solver.joint_names]],
        progress=progress,
    )


def _targets(pose: Any, times: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The track's (position, quat_wxyz) at every sample time, through the batch curve paths."""
    positions = np.stack([axis(times) for axis in pose.position], axis=1)
    quats = pose.orientation(times)
    return list(zip(positions, quats, strict=True))


def _body_frames(
    poses: dict[str, Any], model: mujoco.MjModel, robot: Robot, source: str | None
) -> dict[str, tuple[float, float, float]]:
    """The pose tracks keyed on a body rather than a site, with their offsets (a site of that name wins).

    Raises:
        UnknownNameError: A name is neither a site nor a body of the model (both are listed).
        AnimationError: An ``offset`` on a track keyed on a site (the site is the tool point already).
    """
    sites, bodies = site_names(model), body_names(model)
    frames: dict[str, tuple[float, float, float]] = {}
    for name, pose in poses.items():
        offset = getattr(pose, "offset", None)
        if name in sites:
            if offset is not None:
                raise AnimationError(
                    f"offset applies to a pose track keyed on a body; {name!r} is a site of "
                    f"{robot.model_path}, already at the tool point (move the site, or key its body)",
                    source=source,
                    field=f"poses.{name}.offset",
                )
            continue
        if name in bodies:
            frames[name] = offset if offset is not None else (0.0, 0.0, 0.0)
            continue
        if not sites and not bodies:
            raise AnimationError(
                f"unknown site or body {name!r}; the robot model {robot.model_path} has no named sites or bodies",
                source=source,
                field=f"poses.{name}",
            )
        raise UnknownNameError("site or body", name, (*sites, *bodies), source=source, field=f"poses.{name}")
    return frames


def _unreachable_intervals(
    site: str, path: TrackedPath, solver: IKSolver, pose: Any, rate: float
) -> list[UnreachableInterval]:
    intervals: list[UnreachableInterval] = []
    bad = np.flatnonzero(~path.ok)
    if bad.size == 0:
        return intervals
    p_err, o_err = path.position_errors, path.orientation_errors
    # Split the failing sample indices into runs of consecutive indices.
    breaks = np.flatnonzero(np.diff(bad) > 1)
    for first, last in zip(np.r_[0, breaks + 1], np.r_[breaks, bad.size - 1], strict=True):
        i, j = int(bad[first]), int(bad[last])
        worst = i + int(
            np.argmax(
                p_err[i : j + 1] / solver.position_tolerance + o_err[i : j + 1] / solver.orientation_tolerance
            )
        )
        intervals.append(
            UnreachableInterval(
                site=site,
                start=i / rate,
                end=j / rate,
                max_position_error=float(p_err[i : j + 1].max()),
                max_orientation_error=float(o_err[i : j + 1].max()),
                reason=classify_miss(solver, pose.sample(worst / rate), path.q[worst]),
                constrained=pose.constraint.describe(),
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


def _seed_in_si(seed: Mapping[str, float], robot: Robot, file_scale: float) -> dict[str, float]:
    """A pose track's seed in SI (rad; m for a slide joint).

    The reader scaled every value by the file's angle unit, which never applies to a slide joint: its seed is in
    the robot file's unit for it, as its joint track would be.
    """
    out = {}
    for name, value in seed.items():
        joint = robot.joint(name) if name in robot.joint_names else None
        out[name] = value / file_scale * joint.scale if joint is not None and joint.kind == "slide" else value
    return out
