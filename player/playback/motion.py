"""Motions: what the playback loop samples each tick, in radians, for a set of the robot's joints.

An animation's joint tracks are a :class:`TrackMotion`; pose tracks are compiled by inverse kinematics into a
table before anything moves (:mod:`player.kinematics`); :class:`CombinedMotion` puts both side by side. Live
inputs layered on a clip will be motions too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NamedTuple, Protocol

from player.errors import AnimationError, UnknownNameError
from player.robot import Robot

if TYPE_CHECKING:
    from player.animation import Animation, JointTrack
    from player.kinematics.ik_report import IKReport


class Motion(Protocol):
    """Joint positions over time."""

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints this motion drives (a subset of the robot's, any order)."""
        ...

    @property
    def duration(self) -> float:
        """The last time with new information (s); before 0 and after it the motion holds."""
        ...

    def positions(self, t: float) -> list[float]:
        """Return the positions (rad) of :attr:`joint_names` at animation time ``t`` (s)."""
        ...


class TrackMotion:
    """The joint tracks of an animation, converted to radians.

    Args:
        tracks: The joint tracks, by joint name.
        duration: The animation's duration (s).
    """

    def __init__(self, tracks: Sequence[JointTrack], duration: float) -> None:
        self._tracks = tuple(tracks)
        self.joint_names = tuple(track.name for track in self._tracks)
        self.duration = duration
        self._evaluators = tuple((track.curve.position, track.scale) for track in self._tracks)

    def positions(self, t: float) -> list[float]:
        """Return the track positions (rad) at ``t``."""
        return [position(t) * scale for position, scale in self._evaluators]

    def positions_at(self, times: Sequence[float]) -> list[float]:
        """Return each track's position (rad) at its own time (``times[k]`` for track ``k``)."""
        return [position(t) * scale for (position, scale), t in zip(self._evaluators, times, strict=True)]


class CombinedMotion:
    """Several motions over disjoint joints, sampled together.

    Args:
        parts: The motions; no joint may appear in two of them.
    """

    def __init__(self, parts: Sequence[Motion]) -> None:
        self._parts = tuple(parts)
        names: list[str] = []
        for part in self._parts:
            names.extend(part.joint_names)
        self.joint_names = tuple(names)
        self.duration = max((p.duration for p in self._parts), default=0.0)

    def positions(self, t: float) -> list[float]:
        """Return every part's positions, concatenated in :attr:`joint_names` order."""
        out: list[float] = []
        for part in self._parts:
            out.extend(part.positions(t))
        return out

    def positions_at(self, times: Sequence[float]) -> list[float]:
        """Return each joint's position (rad) at its own time, in :attr:`joint_names` order."""
        out: list[float] = []
        start = 0
        for part in self._parts:
            end = start + len(part.joint_names)
            out.extend(sample_each(part, times[start:end]))
            start = end
        return out


def sample_each(motion: Motion, times: Sequence[float]) -> list[float]:
    """Joint ``k`` of ``motion`` at ``times[k]`` (per-joint leads): one pass where the motion can do it."""
    at = getattr(motion, "positions_at", None)
    if at is not None:
        result: list[float] = at(times)
        return result
    return [motion.positions(t)[k] for k, t in enumerate(times)]


class RobotFrame:
    """Expands a motion over some joints to the robot's full joint vector, holding the other joints.

    Args:
        motion: The motion.
        robot: The robot (its joint order is the output order).
        hold: Positions (rad) for the joints the motion does not drive, in robot order.
        lead_s: Per-joint time lead (s, robot order): each joint is sampled that much ahead of ``t``.
    """

    def __init__(
        self, motion: Motion, robot: Robot, hold: Sequence[float], lead_s: Sequence[float] | None = None
    ) -> None:
        self.motion = motion
        self.duration = motion.duration
        names = robot.joint_names
        self._index = [names.index(n) for n in motion.joint_names]
        self._hold = list(hold)
        leads = list(lead_s) if lead_s is not None else [0.0] * len(names)
        self._leads = [leads[i] for i in self._index]
        self._uniform_lead = len(set(self._leads)) <= 1
        self._lead0 = self._leads[0] if self._leads else 0.0

    def __call__(self, t: float) -> list[float]:
        """Return the full joint vector (rad) at animation time ``t``."""
        out = list(self._hold)
        if self._uniform_lead:
            for i, q in zip(self._index, self.motion.positions(t + self._lead0), strict=True):
                out[i] = q
        else:
            values = sample_each(self.motion, [t + lead for lead in self._leads])
            for i, q in zip(self._index, values, strict=True):
                out[i] = q
        return out


class BuiltMotion(NamedTuple):
    """An animation made playable.

    Attributes:
        motion: What the playback loop samples.
        ik_report: Problems found while compiling pose tracks (None when there are no pose tracks).
    """

    motion: Motion
    ik_report: IKReport | None


def build_motion(
    animation: Animation, robot: Robot, rate: float, progress: Callable[[int], None] | None = None
) -> BuiltMotion:
    """Turn an animation into a motion for ``robot``: joint tracks directly, pose tracks compiled by IK.

    Pose tracks are solved at the control rate before anything moves; the report lists unreachable targets and
    branch flips (the caller decides whether to refuse). ``progress`` is told how many pose samples have been
    solved, now and then (see :func:`player.kinematics.compile_pose_tracks`).

    Raises:
        UnknownNameError: A joint track names a joint the robot does not have (the message lists them).
        AnimationError: The animation has no tracks, or a joint track and a pose track drive the same joint.
    """
    names = robot.joint_names
    for name in animation.tracks:
        if name not in names:
            raise UnknownNameError("joint", name, names, source=animation.source, field=f"tracks.{name}")
    parts: list[Motion] = []
    report = None
    if animation.tracks:
        tracks = [
            track.for_joint(robot.joint(track.name).kind, robot.joint(track.name).scale, animation.source)
            for track in animation.tracks.values()
        ]
        parts.append(TrackMotion(tracks, animation.duration))
    if animation.poses:
        from player.kinematics import compile_pose_tracks

        compiled = compile_pose_tracks(animation, robot, rate, progress=progress)
        parts.append(compiled)
        report = compiled.report
    if not parts:
        raise AnimationError("no tracks to play", source=animation.source)
    motion = parts[0] if len(parts) == 1 else CombinedMotion(parts)
    return BuiltMotion(motion, report)
