"""The clips a performance layers on: loaded once, one playing at a time, looping, switched by name.

Clips are ordinary animations made playable for the robot (:func:`~player.playback.motion.build_motion`, so pose
tracks are solved by IK before anything moves). The playing clip loops; its time starts at 0 when it is switched
on. Joints the playing clip has no track for get ``None``: the layer above keeps them where they were.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from player.errors import UnknownNameError
from player.playback.motion import Motion
from player.robot import Robot


class ClipDeck:
    """Named clips, one playing.

    Args:
        clips: Name -> motion (as built for ``robot``).
        robot: The robot (its joint order is the output order).
        dt: The control period (s): velocities are differences over one tick.
    """

    def __init__(self, clips: Mapping[str, Motion], robot: Robot, dt: float) -> None:
        self._clips = dict(clips)
        names = robot.joint_names
        self._index = {name: [names.index(j) for j in m.joint_names] for name, m in self._clips.items()}
        self._n = len(names)
        self._dt = dt
        self.current: str | None = None
        self.start_t = 0.0
        #: Increases on every switch and every loop seam (a place where a transition is due).
        self.epoch = 0
        self._loop_count = 0

    @property
    def names(self) -> tuple[str, ...]:
        """The clip names, in load order."""
        return tuple(self._clips)

    def play(self, name: str | None, t: float) -> None:
        """Start clip ``name`` from its beginning at live time ``t``; None stops the clip.

        Raises:
            UnknownNameError: When no clip has that name (the message lists them).
        """
        if name is not None and name not in self._clips:
            raise UnknownNameError("clip", name, self._clips, field="/player/clip")
        self.current = name
        self.start_t = t
        self._loop_count = 0
        self.epoch += 1

    def sample(self, t: float) -> tuple[list[float | None], list[float]]:
        """Positions (None where the playing clip has no track) and velocities of every joint at live time ``t``."""
        positions: list[float | None] = [None] * self._n
        velocities = [0.0] * self._n
        if self.current is None:
            return positions, velocities
        motion = self._clips[self.current]
        duration = motion.duration
        local = t - self.start_t
        if duration > 0:
            loops = int(local // duration)
            if loops != self._loop_count:
                self._loop_count = loops
                self.epoch += 1
            local -= loops * duration
        else:
            local = 0.0
        now = motion.positions(local)
        before = motion.positions(local - self._dt) if local >= self._dt else None
        after = motion.positions(local + self._dt) if before is None else None
        for k, i in enumerate(self._index[self.current]):
            positions[i] = now[k]
            if before is not None:
                velocities[i] = (now[k] - before[k]) / self._dt
            elif after is not None:
                velocities[i] = (after[k] - now[k]) / self._dt
        return positions, velocities


def clip_names(paths: Sequence[str]) -> list[str]:
    """Clip names from their files: the file stem (``wave.yaml`` -> ``wave``)."""
    from pathlib import Path

    return [Path(p).stem for p in paths]
