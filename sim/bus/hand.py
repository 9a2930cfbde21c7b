"""A scripted hand for ``player emulate --hand ANIM``: it moves every limp joint along an animation.

Used to test teach-and-replay end to end: the teacher switches torque off and "moves the arm by hand"; here the hand
is a version-1 animation file whose joint tracks (by joint name) say where each limp joint goes.

The hand's clock starts at the first moment a tracked joint goes from torque on to torque off. Before that, limp
tracked joints are held at the animation's pose at time 0 (so the arm starts where the take will start). Joints
without a track, and joints with torque on, are left to the simulation.
"""

from __future__ import annotations

from collections.abc import Sequence

from player.animation import Animation, JointTrack
from player.robot import JointSpec


class ScriptedHand:
    """Moves limp joints along an animation's joint tracks.

    Args:
        animation: The motion; tracks are matched to ``joints`` by name (others are ignored), in each joint's unit
            as playback reads them (a slide joint's track without ``units:`` in the robot file's unit for it).
        joints: The robot's joints in emulator order.
    """

    def __init__(self, animation: Animation, joints: Sequence[JointSpec]) -> None:
        self.animation = animation
        self._tracks: dict[int, JointTrack] = {
            index: animation.tracks[joint.name].for_joint(joint.kind, joint.scale, animation.source)
            for index, joint in enumerate(joints)
            if joint.name in animation.tracks
        }
        self._previous_limp: list[bool] | None = None
        #: Monotonic time the clock started, or None before the first torque-off.
        self.start: float | None = None

    @property
    def tracked(self) -> tuple[int, ...]:
        """Indices of the joints the hand can move."""
        return tuple(self._tracks)

    def positions(self, now: float, limp: Sequence[bool]) -> dict[int, float]:
        """Joint index -> position (rad) for every limp tracked joint at monotonic time ``now``."""
        previous = self._previous_limp
        if self.start is None and previous is not None:
            if any(limp[i] and not previous[i] for i in self._tracks):
                self.start = now
        self._previous_limp = list(limp)
        t = 0.0 if self.start is None else now - self.start
        return {index: track.position_rad(t) for index, track in self._tracks.items() if limp[index]}
