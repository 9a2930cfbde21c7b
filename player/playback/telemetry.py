"""The per-tick log and the end-of-run summary, in constant memory whatever the length of the run.

The log is streamed: the file is opened when the telemetry is made (so an unwritable path fails before
anything moves) and rows are flushed to it at least every :data:`FLUSH_S` seconds, so a crash or a kill keeps all
but the last moments of a run. The summary's figures (RMS and largest error, lag) are running statistics.
Columns: ``t`` (the source's scheduled time, to the microsecond: the animation's; a live run's live time; the
soft-start ramp runs at negative t and ends where the source begins), ``lateness_s``, then ``<joint>.command`` and
``<joint>.measured`` per joint, in radians (metres for a slide).

A live run's log (``live=True``: puppeteering) has two more kinds of column: ``wall_s`` after ``t``, the Unix
time taken just before the command was sent (to line the log up with other recordings: audio, video, the
sender's own log), and ``<joint>.input`` before each joint's command, the mapped live target before the filter
(empty when the joint has no live input): ``t,wall_s,lateness_s,<joint>.input,<joint>.command,<joint>.measured``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from player.playback.log_stream import LogStream

#: Largest lag (s) the lag estimate searches.
MAX_LAG_S = 0.3
#: The log is flushed to the file at least this often (s of wall time).
FLUSH_S = 0.5
#: Rows folded into the statistics at a time (a bound on the memory they take, a few hundred kB).
STATISTICS_CHUNK = 4096

#: One tick: source time, lateness, command, measured, animation target (or None), live inputs (or None), wall time.
Row = tuple[
    float,
    float,
    Sequence[float],
    Sequence[float],
    Sequence[float] | None,
    Sequence[float | None] | None,
    float,
]


@dataclass(frozen=True)
class JointTracking:
    """How well one joint followed.

    Attributes:
        name: Joint name.
        rms_error: RMS of measured minus command (rad), over the animation (t >= 0).
        max_error: Largest |measured - command| (rad).
        lag_s: The delay that best aligns measured with command (s); 0 when it could not be measured.
        rms_error_vs_target: RMS of measured minus the un-led animation target (rad), when a lead was used.
        lag_measured: Whether ``lag_s`` was measured: False for a joint whose command did not move (no motion
            to align) or a run of fewer than 4 ticks.
    """

    name: str
    rms_error: float
    max_error: float
    lag_s: float
    rms_error_vs_target: float | None = None
    lag_measured: bool = True


class Telemetry:
    """Streams one row per tick to the CSV log and keeps running statistics for the summary.

    Args:
        joint_names: The joints, in robot order.
        path: Where to write the CSV log, or None for no log.
        keep_rows: Also keep every row in memory (``times``, ``lateness``, ``commands``, ``measured``,
            ``targets``; with ``live``, ``inputs`` and ``wall``), for tests and short analyses; memory then grows
            with the run.
        live: Log a live run's columns too (``wall_s``, ``<joint>.input``: see the module docstring).

    Raises:
        InputError: The log cannot be created (before anything moves).

    A write error later (a full disk) ends the log, not the run: see :class:`~player.playback.log_stream.LogStream`
    and :attr:`log_failure`.
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        path: str | os.PathLike[str] | None = None,
        *,
        keep_rows: bool = False,
        live: bool = False,
    ) -> None:
        self.joint_names = tuple(joint_names)
        self.path = Path(path) if path is not None else None
        self.keep_rows = keep_rows
        self.live = live
        self.inputs: list[Sequence[float | None]] = []
        self.wall: list[float] = []
        self.times: list[float] = []
        self.lateness: list[float] = []
        self.commands: list[Sequence[float]] = []
        self.measured: list[Sequence[float]] = []
        self.targets: list[Sequence[float] | None] = []
        self._file: LogStream | None = None
        if self.path is not None:
            header = ["t", "wall_s", "lateness_s"] if live else ["t", "lateness_s"]
            for name in self.joint_names:
                header += [f"{name}.input"] if live else []
                header += [f"{name}.command", f"{name}.measured"]
            self._file = LogStream(self.path, header)
        self.begin(0.01, 0.0)

    @property
    def log_failure(self) -> str | None:
        """Why the log stopped being written mid-run (it holds the rows before), or None."""
        return None if self._file is None else self._file.failure

    def begin(self, dt: float, start: float) -> None:
        """Start the summary's statistics for a run with tick ``dt`` whose animation begins at ``start``."""
        n = len(self.joint_names)
        self._dt = dt
        self._start = start - 1e-12
        self._count = 0
        self._err_sq = np.zeros(n)
        self._err_max = np.zeros(n)
        self._target_count = 0
        self._target_sq = np.zeros(n)
        self._cmd_min = np.full(n, np.inf)
        self._cmd_max = np.full(n, -np.inf)
        # Lag statistics per candidate shift s (in ticks, up to MAX_LAG_S) of measured[k] - command[k - s]: the
        # count, sum and sum of squares, over every tick of the animation (see _accumulate).
        self._shifts = max(1, int(MAX_LAG_S / dt) + 1)
        self._tail = np.zeros((0, n))  # the last commands of the previous chunk, for the lag's shifts
        self._lag_count = np.zeros(self._shifts)
        self._lag_sum = np.zeros((self._shifts, n))
        self._lag_sq = np.zeros((self._shifts, n))
        # Rows wait here (a tuple append per tick): written to the log at least every FLUSH_S (of wall time and of
        # ticks), and folded into the statistics, vectorised, a STATISTICS_CHUNK of rows at a time.
        self._unwritten: list[Row] = []
        self._unfolded: list[Row] = []
        self._chunk = max(1, int(FLUSH_S / dt))
        self._next_flush = time.monotonic() + FLUSH_S

    def record(
        self,
        t: float,
        lateness: float,
        command: Sequence[float],
        measured: Sequence[float],
        target: Sequence[float] | None = None,
        inputs: Sequence[float | None] | None = None,
        wall_s: float = 0.0,
    ) -> None:
        """Log one tick: source time, lateness (s), command and measured positions (rad; m).

        Args:
            t: The source's time (s).
            lateness: How late the tick started (s).
            command: What was sent.
            measured: What was read.
            target: The animation's own pose when the command is compensated, for the tracking figures.
            inputs: A live run's inputs per joint (None where there is none).
            wall_s: A live run's Unix time just before the command was sent.
        """
        if self.keep_rows:
            self.times.append(t)
            self.lateness.append(lateness)
            self.commands.append(command)
            self.measured.append(measured)
            self.targets.append(target)
            if self.live:
                self.inputs.append(inputs if inputs is not None else [None] * len(command))
                self.wall.append(wall_s)
        row = (t, lateness, command, measured, target, inputs, wall_s)
        if self._file is not None and self._file.open:
            self._unwritten.append(row)
            if len(self._unwritten) >= self._chunk or time.monotonic() >= self._next_flush:
                self._flush()
        if t >= self._start:
            self._unfolded.append(row)
            if len(self._unfolded) >= STATISTICS_CHUNK:
                self._fold()

    def _flush(self) -> None:
        """Write the unwritten rows to the log and flush it."""
        rows, self._unwritten = self._unwritten, []
        self._next_flush = time.monotonic() + FLUSH_S
        if self._file is None or not rows:
            return
        lines = [self._line(row) for row in rows]
        self._file.write_lines(lines)

    def _line(self, row: Row) -> str:
        t, late, cmd, meas, _, inputs, wall = row
        if not self.live:
            cells = [repr(round(float(t), 6)), repr(float(late))]
            for c, m in zip(cmd, meas, strict=True):
                cells += [repr(float(c)), repr(float(m))]
            return ",".join(cells)
        cells = [repr(round(float(t), 6)), f"{wall:.6f}", repr(float(late))]
        for i, c, m in zip(inputs if inputs is not None else [None] * len(cmd), cmd, meas, strict=True):
            cells += ["" if i is None else repr(float(i)), repr(float(c)), repr(float(m))]
        return ",".join(cells)

    def _fold(self) -> None:
        """Fold the unfolded rows into the running statistics."""
        rows, self._unfolded = self._unfolded, []
        if rows:
            self._accumulate(rows)

    def _accumulate(self, rows: list[Row]) -> None:
        cmd = np.array([row[2] for row in rows], dtype=float)
        meas = np.array([row[3] for row in rows], dtype=float)
        err = meas - cmd
        self._err_sq += np.sum(err * err, axis=0)
        self._err_max = np.maximum(self._err_max, np.max(np.abs(err), axis=0))
        self._cmd_min = np.minimum(self._cmd_min, np.min(cmd, axis=0))
        self._cmd_max = np.maximum(self._cmd_max, np.max(cmd, axis=0))
        with_target = [i for i, row in enumerate(rows) if row[4] is not None]
        if with_target:
            tgt = np.array([rows[i][4] for i in with_target], dtype=float)
            self._target_sq += np.sum((meas[with_target] - tgt) ** 2, axis=0)
            self._target_count += len(with_target)
        self._accumulate_lag(cmd, meas)
        self._count += len(rows)

    def _accumulate_lag(self, cmd: np.ndarray, meas: np.ndarray) -> None:
        """Add this chunk's sum and sum of squares of measured[k] - command[k - s], for every shift s.

        With H the commands of the chunk after the last ``T`` of the previous one, the sums over the chunk's rows
        i (where command[k - s] exists: i >= s - T) expand as sum(m) - sum(c) and sum(m^2) - 2 sum(m c) +
        sum(c^2): running sums give the single terms, and one FFT cross-correlation per joint gives sum(m c) for
        every shift at once, so a tick costs O(log n), not O(shifts).
        """
        m, shifts = len(cmd), self._shifts
        history = np.concatenate([self._tail, cmd])
        tail = self._tail.shape[0]
        s = np.arange(shifts)
        first = np.maximum(s - tail, 0)  # first chunk row with a command s ticks before it
        count = np.maximum(m - first, 0)
        ok = count > 0
        first = np.minimum(first, m)

        def suffix(values: np.ndarray) -> np.ndarray:  # sum over rows first..m-1, per shift and joint
            cumulative = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
            result: np.ndarray = cumulative[m] - cumulative[first]
            return result

        def window(values: np.ndarray) -> np.ndarray:  # sum of history rows tail+first-s .. tail+m-1-s
            cumulative = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
            lo = np.clip(tail + first - s, 0, len(values))
            hi = np.clip(tail + m - s, 0, len(values))
            result: np.ndarray = cumulative[hi] - cumulative[lo]
            return result

        size = 1 << int(np.ceil(np.log2(len(history) + m)))
        spectrum = np.fft.rfft(history, size, axis=0) * np.conj(np.fft.rfft(meas, size, axis=0))
        correlation = np.fft.irfft(spectrum, size, axis=0)  # [d] = sum_i meas[i] history[i + d], d mod size
        cross = correlation[(tail - s) % size]
        cross[~ok] = 0.0
        self._lag_count += count
        self._lag_sum += np.where(ok[:, None], suffix(meas) - window(history), 0.0)
        self._lag_sq += np.where(
            ok[:, None], suffix(meas * meas) - 2.0 * cross + window(history * history), 0.0
        )
        self._tail = history[-(shifts - 1) :] if shifts > 1 else history[:0]

    def write(self) -> None:
        """Write what is pending, then flush, fsync and close the log (if there is one; see :attr:`log_failure`)."""
        self._flush()
        if self._file is not None:
            self._file.close()

    close = write

    def tracking(self, dt: float | None = None, start: float | None = None) -> list[JointTracking]:
        """Per-joint tracking error and lag over the animation part of the run (t >= ``start`` of :meth:`begin`).

        Args:
            dt: Ignored (the tick of :meth:`begin` is used); kept for callers of the earlier interface.
            start: Ignored likewise.
        """
        self._fold()
        if self._count == 0:
            return []
        n = self._count
        out = []
        for j, name in enumerate(self.joint_names):
            rms = math.sqrt(float(self._err_sq[j]) / n)
            vs_target = (
                math.sqrt(float(self._target_sq[j]) / self._target_count) if self._target_count else None
            )
            measurable = float(self._cmd_max[j] - self._cmd_min[j]) >= 1e-3 and n >= 4
            lag = self._lag(j) if measurable else 0.0
            out.append(JointTracking(name, rms, float(self._err_max[j]), lag, vs_target, measurable))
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
