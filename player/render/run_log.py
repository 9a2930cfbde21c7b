"""RunLog: a telemetry log (of ``player play``, teach replays, puppet runs) read back as arrays.

The columns are those :mod:`player.playback.telemetry` writes: ``t`` (the animation's scheduled time, s),
``lateness_s``, then ``<joint>.command`` and ``<joint>.measured`` per joint, in radians. Other columns are
ignored, so a log with more of them still reads.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from player.errors import InputError

__all__ = ["RunLog", "read_run_log"]


@dataclass(frozen=True)
class RunLog:
    """One run, one row per control tick (arrays are read-only).

    Attributes:
        joint_names: The joints, in column order.
        times: Scheduled animation time of each tick (s), shape ``(n,)``; negative during the soft start.
        lateness_s: How late each tick started (s), shape ``(n,)``.
        commands: The setpoints sent (rad), shape ``(n, joints)``.
        measured: The positions read at the start of each tick (rad), shape ``(n, joints)``.
        source: The file it was read from (or a description).
    """

    joint_names: tuple[str, ...]
    times: np.ndarray
    lateness_s: np.ndarray
    commands: np.ndarray
    measured: np.ndarray
    source: str = "<memory>"

    def __post_init__(self) -> None:
        for name in ("times", "lateness_s", "commands", "measured"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def from_rows(
        cls,
        joint_names: Sequence[str],
        times: Sequence[float],
        lateness_s: Sequence[float],
        commands: Sequence[Sequence[float]],
        measured: Sequence[Sequence[float]],
        source: str = "<memory>",
    ) -> RunLog:
        """A log from per-tick rows, as :class:`~player.playback.telemetry.Telemetry` collects them."""
        shape = (len(times), len(joint_names))
        return cls(
            tuple(joint_names),
            np.asarray(times, dtype=float),
            np.asarray(lateness_s, dtype=float),
            np.asarray(commands, dtype=float).reshape(shape),
            np.asarray(measured, dtype=float).reshape(shape),
            source,
        )

    @property
    def errors(self) -> np.ndarray:
        """Tracking error, measured minus command (rad), shape ``(n, joints)``."""
        errors: np.ndarray = self.measured - self.commands
        return errors


def read_run_log(path: str | os.PathLike[str]) -> RunLog:
    """Read a telemetry CSV log.

    Raises:
        InputError: The file cannot be read, lacks the ``t`` column or a joint's ``.command``/``.measured`` pair,
            has a cell that is not a finite number (the message gives its line and column), has fewer than two
            rows or more than :data:`MAX_ROWS`, or its times do not increase. The file is streamed (a chunk of
            rows at a time), and a byte-order mark before the header is skipped.
    """
    source = os.fspath(path)
    try:
        # utf-8-sig: a CSV saved by a spreadsheet starts with a byte-order mark; it is not part of the "t" header.
        with open(source, newline="", encoding="utf-8-sig") as f:
            values, header, joints = _read_rows(csv.reader(f), source)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"cannot read the log: {getattr(exc, 'strerror', None) or exc}", source=source
        ) from None
    if len(values) < 2:
        raise InputError(f"expected at least 2 rows of ticks, found {len(values)}", source=source)
    times = values[:, 0]
    offset = 2 if "lateness_s" in header else 1
    lateness = values[:, 1] if offset == 2 else np.zeros(len(times))
    pairs = values[:, offset:].reshape(len(times), len(joints), 2)
    return RunLog(tuple(joints), times, lateness, pairs[:, :, 0], pairs[:, :, 1], source)


#: Most rows a log may have (as many as a run may have ticks): more is a hostile or a broken file.
MAX_ROWS = 10_000_000
#: Rows parsed into one array at a time: the file is streamed, never held whole as text.
_CHUNK = 65_536


def _read_rows(reader: Iterator[list[str]], source: str) -> tuple[np.ndarray, list[str], list[str]]:
    """The wanted columns of every row as floats, the header and the joints; rows checked as they stream past."""
    first = next(reader, None)
    if first is None:
        raise InputError(
            "empty file; expected a telemetry log (t,lateness_s,<joint>.command,...)", source=source
        )
    header = [h.strip() for h in first]
    if "t" not in header:
        raise InputError(
            f"no 't' column; expected a telemetry log, as `player play` writes (found: {', '.join(header)})",
            source=source,
        )
    joints = [h[: -len(".command")] for h in header if h.endswith(".command")]
    missing = [f"{j}.measured" for j in joints if f"{j}.measured" not in header]
    if not joints or missing:
        raise InputError(
            "expected a <joint>.command and a <joint>.measured column per joint, "
            + (f"missing {', '.join(missing)}" if missing else "found no <joint>.command column"),
            source=source,
        )
    wanted = ["t", *(["lateness_s"] if "lateness_s" in header else [])]
    for j in joints:
        wanted += [f"{j}.command", f"{j}.measured"]
    columns = [header.index(name) for name in wanted]
    chunks: list[np.ndarray] = []
    chunk = np.empty((_CHUNK, len(columns)))
    filled = 0
    last_t = -math.inf
    for i, row in enumerate(reader):
        if i >= MAX_ROWS:
            raise InputError(
                f"more than {MAX_ROWS:,} rows (a run has at most that many ticks)", source=source
            )
        for k, column in enumerate(columns):
            try:
                value = float(row[column])
            except (IndexError, ValueError):
                value = math.nan
            if not math.isfinite(value):
                cell = row[column] if column < len(row) else ""
                raise InputError(
                    f"expected a finite number, found {cell!r}",
                    source=source,
                    field=f"line {i + 2}, {wanted[k]}",
                )
            chunk[filled, k] = value
        t = chunk[filled, 0]
        if not t > last_t:
            how = "the times go backwards" if t < last_t else "a time repeats"
            raise InputError(
                f"{how} (t = {t!r} after {last_t!r}); expected one row per tick in order, times increasing",
                source=source,
                field=f"line {i + 2}, t",
            )
        last_t = t
        filled += 1
        if filled == _CHUNK:
            chunks.append(chunk)
            chunk, filled = np.empty((_CHUNK, len(columns))), 0
    chunks.append(chunk[:filled])
    return np.concatenate(chunks), header, joints
