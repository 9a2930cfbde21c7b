"""The per-tick log of a live run: ``t,wall_s,lateness_s,<joint>.input,<joint>.command,<joint>.measured``.

``t`` is the live time (s, to the microsecond; the soft start runs at negative t and ends at 0), ``wall_s`` the
Unix time taken just before the command was sent (to line the log up with other recordings: audio, video, the
sender's own log), ``input`` the mapped target before the filter (rad; empty when the joint has no channel or its
channel has no input), ``command`` what was sent after the safety filter, ``measured`` what the backend read
(rad). As for ``player play``, the file is opened before anything moves and rows are streamed to it at least
every :data:`~player.playback.telemetry.FLUSH_S` seconds, so a performance of any length runs in constant memory
and a crash keeps all but its last moments. The summary's tracking figures come from
:class:`~player.playback.telemetry.Telemetry`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path

from player.playback.log_stream import LogStream
from player.playback.telemetry import FLUSH_S, Telemetry


class PuppetLog:
    """Streams one row per tick to the CSV and keeps the tracking statistics.

    Args:
        joint_names: The joints, in robot order.
        path: Where to write the CSV, or None for no file.
        keep_rows: Also keep every row in memory (``wall``, ``inputs`` and the telemetry's ``times``,
            ``commands``...), for tests and short analyses.

    Raises:
        InputError: The file cannot be created (before anything moves).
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
        self.telemetry = Telemetry(joint_names, keep_rows=keep_rows)
        self.wall: list[float] = []
        self.inputs: list[Sequence[float | None]] = []
        self._rows: list[str] = []
        self._next_flush = time.monotonic() + FLUSH_S
        self._file: LogStream | None = None
        if self.path is not None:
            header = ["t", "wall_s", "lateness_s"]
            for name in self.joint_names:
                header += [f"{name}.input", f"{name}.command", f"{name}.measured"]
            self._file = LogStream(self.path, header)

    @property
    def log_failure(self) -> str | None:
        """Why the file stopped being written mid-run (a full disk: it holds the rows before), or None."""
        return None if self._file is None else self._file.failure

    def begin(self, dt: float) -> None:
        """Start the statistics for a run with tick ``dt`` (the live part, t >= 0)."""
        self.telemetry.begin(dt, 0.0)

    def record(
        self,
        t: float,
        wall_s: float,
        lateness: float,
        inputs: Sequence[float | None],
        command: Sequence[float],
        measured: Sequence[float],
    ) -> None:
        """Log one tick."""
        self.telemetry.record(t, lateness, command, measured)
        if self.keep_rows:
            self.wall.append(wall_s)
            self.inputs.append(inputs)
        if self._file is None or not self._file.open:
            return
        cells = [repr(round(t, 6)), f"{wall_s:.6f}", repr(float(lateness))]
        for i, c, m in zip(inputs, command, measured, strict=True):
            cells += ["" if i is None else repr(float(i)), repr(float(c)), repr(float(m))]
        self._rows.append(",".join(cells))
        if time.monotonic() >= self._next_flush:
            self._flush()

    def _flush(self) -> None:
        self._next_flush = time.monotonic() + FLUSH_S
        if self._file is not None:
            self._file.write_lines(self._rows)
        self._rows = []

    def write(self) -> None:
        """Write what is pending, then fsync (a regular file) and close the file (see :attr:`log_failure`)."""
        if self._file is None:
            return
        self._flush()
        self._file.close()
