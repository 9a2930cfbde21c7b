"""The animation values (format version 1): Animation, JointTrack and PoseTrack.

A file holds joint tracks (``tracks:``, one curve per joint, in the file's ``units``) and end-effector pose tracks
(``poses:``, positions in metres and ``quat_wxyz`` orientations). Loading validates everything once and builds the
curves; every error names the file, the field path (``tracks.elbow.keys[2].t``) and what was expected. The joint
curves keep the file's units so that sampling reproduces the typed key values exactly; :attr:`JointTrack.scale`
converts to radians. The format is documented in README.md ("The animation file"); the rules are in
:mod:`player.animation.reader`, the saved form in :mod:`player.animation.writer`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from player.animation.pose_constraint import PoseConstraint
from player.errors import AnimationError
from player.interpolation.joint_curve import JointCurve
from player.interpolation.orientation_curve import OrientationCurve

__all__ = [
    "DEFAULT_ORIENTATION",
    "FORMAT_VERSION",
    "LENGTH_UNITS",
    "POSE_ORIENTATIONS",
    "TRACK_UNITS",
    "UNITS",
    "Animation",
    "JointTrack",
    "PoseTrack",
    "sample_times",
]


FORMAT_VERSION = 1
#: Joint value units a file may use, and the factor that turns them into radians.
UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
#: The units of a slide (prismatic) joint's track, and the factor that turns them into metres.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
#: Every unit a track may state for itself (``units:`` on the track).
TRACK_UNITS = {**UNITS, **LENGTH_UNITS}
#: A pose track's ``orientation:`` choices: the curve methods, and ``none`` (position only).
POSE_ORIENTATIONS = ("slerp", "squad", "nlerp", "none")
#: The orientation interpolation of a pose track that does not choose: squad is C1 (slerp steps the angular
#: velocity at every key, which the joints see as an acceleration spike of step x control rate).
DEFAULT_ORIENTATION = "squad"


@dataclass(frozen=True)
class JointTrack:
    """One joint's curve.

    Attributes:
        name: The joint name (a joint of the robot the animation is played on).
        curve: The curve in the file's units (degrees or radians; tangents in those units per second), or in the
            track's own ``units`` (``m``/``mm`` for a slide joint).
        scale: Multiply curve values by this to get radians (metres for a slide joint).
        units: The unit the track states for itself (``units:`` on the track), None when it takes the file's: a
            slide joint's track without one is read in the robot file's unit for that joint (an angle unit never
            applies to a slide), see :func:`player.playback.motion.build_motion`.
    """

    name: str
    curve: JointCurve
    scale: float
    units: str | None = None

    def for_joint(self, kind: str, joint_scale: float, source: str = "") -> JointTrack:
        """The track with the scale that turns its values into the joint's SI unit (rad, or m for a slide).

        A slide joint's track is in its own ``units:`` (``m``/``mm``) or, without one, in the robot file's unit for
        that joint (``joint_scale``: metres per unit): the file's angle unit never applies to it. A hinge's track
        is in its own angle unit or the file's.

        Args:
            kind: The robot joint's type, ``hinge`` or ``slide``.
            joint_scale: SI units per robot-file unit of that joint (used for a slide track without ``units``).
            source: The animation file, for the message.

        Raises:
            AnimationError: The track states a length unit for a hinge or an angle unit for a slide joint.
        """
        if kind == "slide":
            if self.units is None:
                return dataclasses.replace(self, scale=joint_scale)
            if self.units in LENGTH_UNITS:
                return self
            expected = "a length unit (m or mm)"
        else:
            if self.units not in LENGTH_UNITS:
                return self
            expected = "an angle unit (deg or rad)"
        raise AnimationError(
            f"{self.name} is a {kind} joint of the robot, but its track says units: {self.units}; expected "
            f"{expected}",
            source=source,
            field=f"tracks.{self.name}.units",
        )

    def position_rad(self, t: float) -> float:
        """Position at animation time ``t`` (s), in radians (held before the first and after the last key)."""
        return self.curve.position(t) * self.scale

    def velocity_rad(self, t: float) -> float:
        """Velocity at ``t`` (rad/s)."""
        return self.curve.velocity(t) * self.scale

    @property
    def start(self) -> float:
        """First key time (s)."""
        return self.curve.start

    @property
    def end(self) -> float:
        """Last key time (s)."""
        return self.curve.end


@dataclass(frozen=True)
class PoseTrack:
    """An end-effector pose track on one site (or body) of the robot model.

    Attributes:
        site: The MJCF site name (for example ``tool``), or a body's name: then the body's frame, moved by
            ``offset``.
        position: x, y and z curves (metres), Hermite with the track's tangent rule.
        orientation: The orientation curve (``quat_wxyz``); with ``orientation_method == "none"`` it is squad
            through the keys' quaternions when they were given (shown, not solved for), else the identity.
        tangents: The tangent rule of the position curves.
        orientation_method: ``slerp``, ``squad``, ``nlerp`` or ``none`` (position only).
        constraint: What IK must meet (pose, position only, or position and one tool axis) and the weights.
        seed: Joint positions (rad) to start the IK search from, by joint name (``seed:`` in the file), or
            ``None``; read-only.
        quats_given: Whether the keys carry quaternions (``False`` only for ``orientation: none``).
        offset: For a track keyed on a body: the point (m, in the body's frame) that follows the keys; None for
            the body's origin, or for a site.
    """

    site: str
    position: tuple[JointCurve, JointCurve, JointCurve]
    orientation: OrientationCurve
    tangents: str
    orientation_method: str
    constraint: PoseConstraint = field(default_factory=PoseConstraint)
    seed: Mapping[str, float] | None = None
    quats_given: bool = True
    offset: tuple[float, float, float] | None = None

    def sample(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Return ``(position_m, quat_wxyz)`` at animation time ``t`` (s)."""
        x, y, z = self.position
        return (x.position(t), y.position(t), z.position(t)), self.orientation.quat(t)

    @property
    def times(self) -> np.ndarray:
        """Key times (s), read-only."""
        return self.position[0].times

    @property
    def start(self) -> float:
        """First key time (s)."""
        return self.position[0].start

    @property
    def end(self) -> float:
        """Last key time (s)."""
        return self.position[0].end


@dataclass(frozen=True)
class Animation:
    """A validated animation.

    Attributes:
        source: The file it came from (used in messages), or a description such as ``<teach take>``.
        units: Units of the joint tracks: ``deg`` or ``rad``.
        tracks: Joint tracks by joint name, in file order (read-only mapping).
        poses: Pose tracks by site name, in file order (read-only mapping).
        duration: The last key time over all tracks and poses (s).
    """

    source: str
    units: str
    tracks: Mapping[str, JointTrack]
    poses: Mapping[str, PoseTrack]
    duration: float

    @property
    def scale(self) -> float:
        """Factor from the joint tracks' units to radians."""
        return UNITS[self.units]

    @classmethod
    def create(
        cls,
        tracks: Iterable[JointTrack] = (),
        poses: Iterable[PoseTrack] = (),
        *,
        units: str = "deg",
        source: str = "<memory>",
    ) -> Animation:
        """Build an animation from tracks made in code (duration computed, mappings made read-only).

        Raises:
            AnimationError: When there is no track, a name repeats, or ``units`` is unknown.
        """
        if units not in UNITS:
            raise AnimationError(f"unknown units {units!r}; expected one of: deg, rad", source=source)
        joint_map: dict[str, JointTrack] = {}
        for track in tracks:
            if track.name in joint_map:
                raise AnimationError("duplicate track", source=source, field=f"tracks.{track.name}")
            joint_map[track.name] = track
        pose_map: dict[str, PoseTrack] = {}
        for pose in poses:
            if pose.site in pose_map:
                raise AnimationError("duplicate pose track", source=source, field=f"poses.{pose.site}")
            pose_map[pose.site] = pose
        if not joint_map and not pose_map:
            raise AnimationError(
                "expected at least one joint track (tracks:) or pose track (poses:)", source=source
            )
        ends = [t.end for t in joint_map.values()] + [p.end for p in pose_map.values()]
        return cls(source, units, MappingProxyType(joint_map), MappingProxyType(pose_map), float(max(ends)))


def sample_times(duration: float, rate: float) -> np.ndarray:
    """The sample times ``k / rate`` for ``k = 0 .. round(duration * rate)`` (s), as used by ``player sample``."""
    count = round(duration * rate) + 1
    return np.arange(count, dtype=float) / rate
