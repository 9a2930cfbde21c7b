"""FrameSource: what each video frame shows, sampled at the video rate from a run's per-tick log.

A run (simulated now, or recorded on servos earlier) is a :class:`~player.render.run_log.RunLog` at the control
rate; a video wants states at its own rate. Frame ``k`` shows animation time ``start + k / fps``: the measured and
commanded positions there, interpolated linearly between the two ticks around it, and the worst tracking error
of any joint over the ticks from ``start`` up to that time.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from player.errors import OptionError
from player.render.run_log import RunLog

__all__ = ["FrameSource", "VideoFrame"]


class VideoFrame(NamedTuple):
    """The state one frame shows.

    Attributes:
        number: Frame number, from 0.
        t: Animation time (s).
        measured: Measured joint positions (rad), in the log's joint order.
        commanded: Commanded joint positions (rad).
        worst_error: The largest |measured - command| of any joint so far (rad).
        worst_joint: The joint it belongs to.
    """

    number: int
    t: float
    measured: np.ndarray
    commanded: np.ndarray
    worst_error: float
    worst_joint: str


class FrameSource:
    """The frames of a video of ``log`` at ``fps``, over animation times ``[start, end)``.

    Args:
        log: The run.
        fps: Video frames per second.
        start: First frame's animation time (s); default 0, or the log's first time when it starts later.
        end: Animation time the video ends at (s), exclusive; default the log's last time. The video has
            ``round((end - start) * fps)`` frames.

    Raises:
        OptionError: ``fps`` is not positive, or ``[start, end]`` is empty or not inside the log's times (naming
            ``start`` or ``end`` and the log's range).
    """

    def __init__(self, log: RunLog, fps: float, start: float | None = None, end: float | None = None) -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise OptionError(f"expected a positive frame rate, found {fps}", field="fps")
        first, last = float(log.times[0]), float(log.times[-1])
        span = f"the run covers t = {first:g} to {last:g} s"
        start = max(0.0, first) if start is None else float(start)
        end = last if end is None else float(end)
        if not first - 1e-9 <= start < last:
            raise OptionError(f"expected a time the run covers, found {start:g} ({span})", field="start")
        if not start < end <= last + 1e-9:
            raise OptionError(
                f"expected a time after the start {start:g} s, found {end:g} ({span})", field="end"
            )
        self.log = log
        self.fps = float(fps)
        self.start = start
        self.end = end
        count = max(1, round((end - start) * fps))
        self.times = start + np.arange(count) / self.fps
        self.times.setflags(write=False)
        ticks = log.times
        self._measured = _interpolate(self.times, ticks, log.measured)
        self._commanded = _interpolate(self.times, ticks, log.commands)
        # Worst error so far: a running maximum over the ticks from `start`, read at each frame's time.
        errors = np.abs(log.errors)
        errors[ticks < start - 1e-9] = 0.0
        row_max = errors.max(axis=1)
        worst_row = np.maximum.accumulate(row_max)
        worst_joint = errors.argmax(axis=1)
        # The tick the running maximum was last reached at, to name its joint.
        where = np.maximum.accumulate(np.where(row_max >= worst_row, np.arange(len(ticks)), 0))
        upto = np.clip(np.searchsorted(ticks, self.times + 1e-9, side="right") - 1, 0, len(ticks) - 1)
        self._worst = worst_row[upto]
        self._worst_joint = worst_joint[where[upto]]

    def __len__(self) -> int:
        return len(self.times)

    def poses(self) -> np.ndarray:
        """Every frame's measured and commanded joint positions, ``(2 * frames, joints)`` (rad): what is drawn."""
        return np.vstack((self._measured, self._commanded))

    def __getitem__(self, index: int) -> VideoFrame:
        if not -len(self) <= index < len(self):
            raise IndexError(f"frame {index} out of range (the video has {len(self)})")
        index %= len(self)
        return VideoFrame(
            index,
            float(self.times[index]),
            self._measured[index],
            self._commanded[index],
            float(self._worst[index]),
            self.log.joint_names[int(self._worst_joint[index])],
        )

    def __iter__(self) -> Iterator[VideoFrame]:
        return (self[k] for k in range(len(self)))


def _interpolate(times: np.ndarray, ticks: np.ndarray, values: np.ndarray) -> np.ndarray:
    out = np.column_stack([np.interp(times, ticks, values[:, j]) for j in range(values.shape[1])])
    out.setflags(write=False)
    return out
