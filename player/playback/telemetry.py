"""The per-tick log and the end-of-run summary, in constant memory whatever the length of the run.

The log is streamed: the file is opened when the telemetry is made (so an unwritable path fails before
anything moves) and rows are flushed to it at least every :data:`FLUSH_S` seconds, so a crash or a kill keeps all
but the last moments of a run. The summary's figures (RMS and largest error, lag) are running statistics.
Columns: ``t`` (the animation's scheduled time, to the microsecond; the soft-start ramp runs at negative t and
ends at t = 0), ``lateness_s``, then ``<joint>.command`` and ``<joint>.measured`` per joint, in radians.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from player.errors import InputError

#: Largest lag (s) the lag estimate searches.
MAX_LAG_S = 0.3
#: The log is flushed to the file at least this often (s of wall time).
FLUSH_S = 0.5
#: The lag statistics sample the run at about this rate (Hz): enough to find a lag to a tick, cheap at 1 kHz.
LAG_SAMPLE_HZ = 100.0


@dataclass(frozen=True)
class JointTracking:
    """How well one joint followed.

    Attributes:
        name: Joint name.
        rms_error: RMS of measured minus command (rad), over the animation (t >= 0).
        max_error: Largest |measured - command| (rad).
        lag_s: The delay that best aligns measured with command (s).
        rms_error_vs_target: RMS of measured minus the un-led animation target (rad), when a lead was used.
    """

    name: str
    rms_error: float
    max_error: float
    lag_s: float
    rms_error_vs_target: float | None = None


class Telemetry:
    """Streams one row per tick to the CSV log and keeps running statistics for the summary.

    Args:
        joint_names: The joints, in robot order.
        path: Where to write the CSV log, or None for no log.
        keep_rows: Also keep every row in memory (``times``, ``lateness``, ``commands``, ``measured``,
            ``targets``), for tests and short analyses; memory then grows with the run.

    Raises:
        InputError: The log cannot be created (before anything moves).
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        path: str | os.PathLike[str] | None = None,
        *,
        keep_rows: bool = False,
    ) -> None:
        self.joint_names = tuple(joint_names)
        self.path = Path(path) if path is not None else None
        self.keep_rows = keep_rows
        self.times: list[float] = []
        self.lateness: list[float] = []
        self.commands: list[Sequence[float]] = []
        self.measured: list[Sequence[float]] = []
        self.targets: list[Sequence[float] | None] = []
        self._file: TextIO | None = None
        self._next_flush = 0.0
        if self.path is not None:
            self._file = self._open(self.path)
        self.begin(0.01, 0.0)

    def _open(self, path: Path) -> TextIO:
        try:
            handle = path.open("w", encoding="utf-8", newline="")
        except OSError as exc:
            raise InputError(f"cannot write the log: {exc.strerror or exc}", source=str(path)) from None
        header = ["t", "lateness_s"]
        for name in self.joint_names:
            header += [f"{name}.command", f"{name}.measured"]
        handle.write(",".join(header) + "\n")
        handle.flush()
        return handle

    def begin(self, dt: float, start: float) -> None:
        """Start the summary's statistics for a run with tick ``dt`` whose animation begins at ``start``."""
        n = len(self.joint_names)
        self._dt = dt
        self._start = start - 1e-12
        self._count = 0
        self._err_sum = [0.0] * n
        self._err_sq = [0.0] * n
        self._err_max = [0.0] * n
        self._target_count = 0
        self._target_sq = [0.0] * n
        self._cmd_min = [math.inf] * n
        self._cmd_max = [-math.inf] * n
        self._shifts = max(1, int(MAX_LAG_S / dt) + 1)
        self._history = np.zeros((self._shifts, n))  # recent commands, a ring indexed by tick
        self._lag_stride = max(1, round(1.0 / (LAG_SAMPLE_HZ * dt)))
        self._lag_count = np.zeros(self._shifts)
        self._lag_sum = np.zeros((self._shifts, n))
        self._lag_sq = np.zeros((self._shifts, n))

    def record(
        self,
        t: float,
        lateness: float,
        command: Sequence[float],
        measured: Sequence[float],
        target: Sequence[float] | None = None,
    ) -> None:
        """Log one tick: animation time, lateness (s), command and measured positions (rad)."""
        if self.keep_rows:
            self.times.append(t)
            self.lateness.append(lateness)
            self.commands.append(command)
            self.measured.append(measured)
            self.targets.append(target)
        if self._file is not None:
            cells = [repr(round(float(t), 6)), repr(float(lateness))]
            for c, m in zip(command, measured, strict=True):
                cells += [repr(float(c)), repr(float(m))]
            self._file.write(",".join(cells) + "\n")
            now = time.monotonic()
            if now >= self._next_flush:
                self._file.flush()
                self._next_flush = now + FLUSH_S
        if t >= self._start:
            self._accumulate(command, measured, target)

    def _accumulate(
        self, command: Sequence[float], measured: Sequence[float], target: Sequence[float] | None
    ) -> None:
        k = self._count
        self._count = k + 1
        for j, (c, m) in enumerate(zip(command, measured, strict=True)):
            e = m - c
            self._err_sum[j] += e
            self._err_sq[j] += e * e
            if abs(e) > self._err_max[j]:
                self._err_max[j] = abs(e)
            if c < self._cmd_min[j]:
                self._cmd_min[j] = c
            if c > self._cmd_max[j]:
                self._cmd_max[j] = c
        if target is not None:
            self._target_count += 1
            for j, (g, m) in enumerate(zip(target, measured, strict=True)):
                self._target_sq[j] += (m - g) ** 2
        history = self._history
        history[k % self._shifts] = command
        if k % self._lag_stride == 0:
            # measured[k] - command[k - s] for every shift s that has a command yet (s <= k).
            shifts = min(k + 1, self._shifts)
            rows = (k - np.arange(shifts)) % self._shifts
            diff = np.asarray(measured, dtype=float)[None, :] - history[rows]
            self._lag_count[:shifts] += 1
            self._lag_sum[:shifts] += diff
            self._lag_sq[:shifts] += diff * diff

    def write(self) -> None:
        """Flush and close the log (if there is one); the rows are already on their way to it."""
        if self._file is None:
            return
        try:
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            raise InputError(f"cannot write the log: {exc.strerror or exc}", source=str(self.path)) from None
        finally:
            self._file.close()
            self._file = None

    close = write

    def tracking(self, dt: float | None = None, start: float | None = None) -> list[JointTracking]:
        """Per-joint tracking error and lag over the animation part of the run (t >= ``start`` of :meth:`begin`).

        Args:
            dt: Ignored (the tick of :meth:`begin` is used); kept for callers of the earlier interface.
            start: Ignored likewise.
        """
        if self._count == 0:
            return []
        n = self._count
        out = []
        for j, name in enumerate(self.joint_names):
            rms = math.sqrt(self._err_sq[j] / n)
            vs_target = math.sqrt(self._target_sq[j] / self._target_count) if self._target_count else None
            moved = self._cmd_max[j] - self._cmd_min[j] >= 1e-3
            lag = self._lag(j) if moved and n >= 4 else 0.0
            out.append(JointTracking(name, rms, self._err_max[j], lag, vs_target))
        return out

    def _lag(self, joint: int) -> float:
        """The shift (s) of least variance of measured minus delayed command, refined by a parabola."""
        counts = self._lag_count
        usable = int(np.count_nonzero(counts >= max(2.0, 0.5 * counts[0])))  # shifts seen over half the run
        if usable < 1:
            return 0.0
        c = counts[:usable]
        mean = self._lag_sum[:usable, joint] / c
        costs = self._lag_sq[:usable, joint] / c - mean * mean  # a static offset (gravity sag) is not lag
        best = int(np.argmin(costs))
        shift = float(best)
        if 0 < best < usable - 1:
            c0, c1, c2 = costs[best - 1], costs[best], costs[best + 1]
            denom = c0 - 2 * c1 + c2
            if denom > 0:
                shift += 0.5 * (c0 - c2) / denom
        return shift * self._dt if math.isfinite(shift) else 0.0


def estimate_lag(command: np.ndarray, measured: np.ndarray, dt: float) -> float:
    """The delay (s) that best aligns ``measured`` with delayed ``command`` (whole arrays; see :class:`Telemetry`).

    The same statistics as a run's summary, over recorded arrays (rows in time order, one column).
    """
    telemetry = Telemetry(["joint"])
    telemetry.begin(dt, 0.0)
    for c, m in zip(np.asarray(command, dtype=float), np.asarray(measured, dtype=float), strict=True):
        telemetry.record(0.0, 0.0, (float(c),), (float(m),))
    return telemetry.tracking()[0].lag_s
