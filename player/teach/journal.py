"""The take journal: an append-only record of a teach session, so that a crash loses at most the last 0.5 s.

While a take is being recorded every sample goes to ``TAKE.yaml.journal`` beside the output file. The file is
JSON Lines (one JSON value per line, UTF-8):

* line 1, the header (an object)::

    {"format": "servo-player take journal", "version": 1, "mode": "continuous", "robot": "sim_arm",
     "joints": ["shoulder", "elbow"], "units": "rad", "start_wall_time": "2026-12-12T22:30:00.123+00:00",
     "start_unix_s": 1797115800.123, "rate_hz": 100.0}

* then one line per sample (an array): ``[t_measured_s, position_0, ..., position_n-1, dropped]`` where
  ``t_measured_s`` is seconds since the take started (monotonic clock, measured at the read), positions are in
  radians in header joint order (``null`` when the read failed) and ``dropped`` is 0 or 1 (a failed read, or a
  tick that came more than 1.5 periods after the previous sample);
* in keyframe mode each line is a captured key in the same layout, and the object ``{"undo": 1}`` removes the
  key before it.

Durability: the journal is flushed and ``os.fsync``-ed whenever ``sync_interval_s`` (default 0.25 s, at most 0.5
s) of clock time has passed since the last sync (checked on each append and, through :meth:`TakeJournal.sync_if_due`,
on each tick of the recorder) and on close. A crash can tear the last
line; :func:`read_journal` drops a torn last line and reports it. Final files are written with
:func:`write_atomic` (temporary file in the same folder, fsync, ``os.replace``), and a journal is deleted only
after the final take is on disk.

A write or sync that fails (a full disk) raises :class:`~player.errors.WriteFailedError` once and closes the
journal: the lines already synced stay on disk, for :func:`read_journal` (a recovery) once there is room.
"""

from __future__ import annotations

import datetime
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, NamedTuple

from player.errors import InputError, JournalInTheWayError, WriteFailedError
from player.files import fsync_directory, write_text_atomic
from player.playback.clock import Clock, MonotonicClock

JOURNAL_FORMAT = "servo-player take journal"
JOURNAL_VERSION = 1
JOURNAL_SUFFIX = ".journal"
MODES = ("continuous", "keyframes")
#: The units a take may write a joint's track in, and their SI size (rad, or m for a slide joint).
TAKE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0, "mm": 1e-3, "m": 1.0}

#: Longest time between two syncs the journal promises (the issue's durability bound).
MAX_SYNC_INTERVAL_S = 0.5


class JournalHeader(NamedTuple):
    """The first line of a journal.

    Attributes:
        mode: ``continuous`` (samples) or ``keyframes`` (captured keys).
        robot: Robot name.
        joints: Joint names, the column order of every sample.
        start_wall_time: ISO 8601 wall-clock time (UTC) when the take started.
        start_unix_s: The same as Unix seconds.
        rate_hz: Sampling rate asked for (Hz).
        take_units: The unit each joint's track of the take is written in (``deg`` for a hinge, ``mm`` or ``m``
            for a slide joint), in :attr:`joints` order; empty (journals written before it) means degrees.
    """

    mode: str
    robot: str
    joints: tuple[str, ...]
    start_wall_time: str
    start_unix_s: float
    rate_hz: float
    take_units: tuple[str, ...] = ()

    def unit_of(self, index: int) -> tuple[str, float]:
        """The unit the take writes joint ``index`` in, and its SI size (rad or m)."""
        unit = self.take_units[index] if self.take_units else "deg"
        return unit, TAKE_UNITS[unit]


class Sample(NamedTuple):
    """One journaled sample (or captured key).

    Attributes:
        t: Measured time since the take started (s).
        positions: Joint positions (rad) in header joint order; NaN where the read failed.
        dropped: True for a failed read or a late tick.
        uncertain: True when the read took so long that when it was taken is not known to within a fraction of a
            period (the host or the bus stalled during it): its positions are kept in the raw take, but the
            reduction does not fit them (a stamp off by a few ms at speed reads as a jerk).
    """

    t: float
    positions: tuple[float, ...]
    dropped: bool
    uncertain: bool = False


class JournalContents(NamedTuple):
    """What :func:`read_journal` found.

    Attributes:
        header: The header line.
        samples: Samples (or keys, undo applied) in file order.
        torn: True when the last line was incomplete (a crash mid-write) and was dropped.
    """

    header: JournalHeader
    samples: tuple[Sample, ...]
    torn: bool


def journal_path_for(out_path: str | os.PathLike[str]) -> Path:
    """The journal that belongs to output ``out_path``: ``TAKE.yaml`` -> ``TAKE.yaml.journal``."""
    out = Path(out_path)
    return out.with_name(out.name + JOURNAL_SUFFIX)


class TakeJournal:
    """Appends samples to a journal file and keeps it durable.

    Args:
        path: The journal file; must not exist yet (an existing journal is an unfinished take to recover).
        robot: Robot name for the header.
        joints: Joint names (column order).
        rate_hz: Sampling rate for the header.
        mode: ``continuous`` or ``keyframes``.
        take_units: The unit of each joint's track in the take (``deg``, ``mm`` or ``m``); default degrees.
        clock: The time source deciding when to sync (:class:`~player.playback.clock.MonotonicClock` by
            default; a fake clock in tests).
        sync_interval_s: Sync when this much clock time has passed since the last sync (<= 0.5 s).

    Raises:
        JournalInTheWayError: When the journal already exists (the journal of an unfinished take).
        InputError: When the journal cannot be created.
        WriteFailedError: From an append, an undo or a sync that could not write (the journal is then closed).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        robot: str,
        joints: Sequence[str],
        rate_hz: float,
        mode: str = "continuous",
        take_units: Sequence[str] | None = None,
        clock: Clock | None = None,
        sync_interval_s: float = 0.25,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode: expected one of {MODES}, found {mode!r}")
        units = ["deg"] * len(joints) if take_units is None else list(take_units)
        if len(units) != len(joints) or any(u not in TAKE_UNITS for u in units):
            raise ValueError(f"take_units: expected one of {tuple(TAKE_UNITS)} per joint, found {units!r}")
        if not 0 < sync_interval_s <= MAX_SYNC_INTERVAL_S:
            raise ValueError(
                f"sync_interval_s: expected a value in (0, {MAX_SYNC_INTERVAL_S}], found {sync_interval_s}"
            )
        self.path = Path(path)
        self.joints = tuple(joints)
        self._clock = (MonotonicClock() if clock is None else clock).now
        self._sync_interval_s = sync_interval_s
        self.syncs = 0
        self.appended = 0
        #: Why a write failed (the journal is then closed), or None.
        self.failure: str | None = None
        self._dirty = False
        try:
            self._file: IO[str] | None = open(self.path, "x", encoding="utf-8")  # noqa: SIM115 (lifecycle object)
        except FileExistsError:
            raise JournalInTheWayError(str(self.path)) from None
        except OSError as exc:
            raise InputError(f"cannot create the take journal: {exc}", source=str(self.path)) from None
        now = datetime.datetime.now(datetime.UTC)
        header = {
            "format": JOURNAL_FORMAT,
            "version": JOURNAL_VERSION,
            "mode": mode,
            "robot": robot,
            "joints": list(self.joints),
            "units": "rad",
            "start_wall_time": now.isoformat(timespec="milliseconds"),
            "start_unix_s": now.timestamp(),
            "rate_hz": float(rate_hz),
            "take_units": units,
        }
        try:
            self._write(json.dumps(header) + "\n")
            self.sync()
        except WriteFailedError as exc:  # nothing recorded yet: bad output, before anything moves
            self.path.unlink(missing_ok=True)
            raise InputError(f"cannot write the take journal: {exc.reason}", source=str(self.path)) from None
        fsync_directory(self.path.parent)

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._file is None

    def append(
        self, t: float, positions: Sequence[float] | None, dropped: bool = False, uncertain: bool = False
    ) -> None:
        """Append one sample; ``positions`` None (or NaN entries) for a failed read. Syncs when due.

        The flag written holds bits: 1 dropped (a failed read or a late tick), 2 uncertain (the read stalled).
        """
        if self._file is None:
            raise ValueError("the journal is closed")
        if positions is None:
            values: list[float | None] = [None] * len(self.joints)
        else:
            if len(positions) != len(self.joints):
                raise ValueError(f"expected {len(self.joints)} positions, found {len(positions)}")
            values = [float(p) if math.isfinite(p) else None for p in positions]
        flag = int(bool(dropped)) | (2 if uncertain else 0)
        self._write(json.dumps([float(t), *values, flag]) + "\n")
        self._dirty = True
        self.appended += 1
        self.sync_if_due()

    def undo(self) -> None:
        """Record that the last key was taken back (keyframe mode)."""
        if self._file is None:
            raise ValueError("the journal is closed")
        self._write('{"undo": 1}\n')
        self._dirty = True
        self.sync_if_due()

    def sync(self) -> None:
        """Flush Python's buffer and ``os.fsync`` the file now."""
        if self._file is None:
            return
        try:
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            raise self._failed(exc) from None
        self._last_sync = self._clock()
        self._dirty = False
        self.syncs += 1

    def _write(self, line: str) -> None:
        assert self._file is not None
        try:
            self._file.write(line)
        except OSError as exc:
            raise self._failed(exc) from None

    def _failed(self, exc: OSError) -> WriteFailedError:
        """Close the journal after a write error (what its buffer held is lost) and return the error to raise."""
        handle, self._file = self._file, None
        self.failure = exc.strerror or str(exc)
        if handle is not None:
            try:
                handle.close()
            except OSError:
                pass
        return WriteFailedError(str(self.path), self.failure)

    def close(self) -> None:
        """Sync and close (idempotent). The file stays until :meth:`remove`."""
        if self._file is None:
            return
        try:
            self.sync()
        finally:
            self._file.close()
            self._file = None

    def remove(self) -> None:
        """Close and delete the journal; call only once the final take is safely written."""
        self.close()
        self.path.unlink(missing_ok=True)
        fsync_directory(self.path.parent)

    def sync_if_due(self) -> None:
        """Sync when something is written but not yet synced and ``sync_interval_s`` has passed.

        Appends call it; a recorder calls it on every tick as well, so that a line written just after a sync
        (a key captured, then none for a while) reaches the disk within the interval and not at the next append.
        """
        if self._dirty and self._clock() - self._last_sync >= self._sync_interval_s:
            self.sync()

    def __enter__(self) -> TakeJournal:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def read_journal(path: str | os.PathLike[str]) -> JournalContents:
    """Read a journal, dropping a torn last line (from a crash mid-write).

    Raises:
        InputError: When the file is missing, is not a take journal, or is damaged before its last line.
    """
    source = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError("journal not found", source=source) from None
    except OSError as exc:
        raise InputError(f"cannot read the journal: {exc}", source=source) from None
    lines = data.split(b"\n")
    # A complete file ends with "\n", so the last element is b"". Anything else there is a torn write.
    tail = lines.pop()
    torn = False
    if tail.strip():
        try:  # a complete last line that only lacks its newline is kept; anything else is a torn write
            json.loads(tail.decode("utf-8"))
            lines.append(tail)
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            torn = True
    if not lines:
        raise InputError("empty journal (no header line)", source=source)
    header = _parse_header(lines[0], source)
    width = len(header.joints) + 2
    samples: list[Sample] = []
    for number, raw in enumerate(lines[1:], start=2):
        try:
            item = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            if number == len(lines) and not torn:
                torn = True  # a torn line followed by a newline written on recovery of the file system
                continue
            raise InputError("damaged line (not JSON)", source=source, field=f"line {number}") from None
        if isinstance(item, dict) and item.get("undo"):
            if samples:
                samples.pop()
            continue
        if not isinstance(item, list) or len(item) != width:
            raise InputError(
                f"expected [t, {len(header.joints)} positions, dropped], found {raw[:60]!r}",
                source=source,
                field=f"line {number}",
            )
        t, *positions, dropped = item
        if not _is_number(t) or not math.isfinite(t):
            raise InputError(f"bad time {t!r}", source=source, field=f"line {number}")
        for p in positions:
            if p is not None and not _is_number(p):
                raise InputError(
                    f"bad position {p!r}; expected a number (rad) or null",
                    source=source,
                    field=f"line {number}",
                )
        # The writer puts null for a failed read; a non-finite number (NaN, Infinity) means the same.
        values = tuple(math.nan if p is None or not math.isfinite(p) else float(p) for p in positions)
        flag = (
            int(dropped) if _is_number(dropped) else 1
        )  # bits: 1 dropped, 2 uncertain (older journals: 0 or 1)
        samples.append(Sample(float(t), values, bool(flag & 1), bool(flag & 2)))
    return JournalContents(header, tuple(samples), torn)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _parse_header(raw: bytes, source: str) -> JournalHeader:
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise InputError("not a take journal (bad header line)", source=source, field="line 1") from None
    if not isinstance(doc, dict) or doc.get("format") != JOURNAL_FORMAT:
        raise InputError(
            f"not a take journal (expected format {JOURNAL_FORMAT!r})", source=source, field="line 1"
        )
    if doc.get("version") != JOURNAL_VERSION:
        raise InputError(
            f"unsupported journal version {doc.get('version')!r}; expected {JOURNAL_VERSION}",
            source=source,
            field="line 1",
        )
    if doc.get("units") != "rad" or doc.get("mode") not in MODES:
        raise InputError("header: expected units rad and a known mode", source=source, field="line 1")
    joints = doc.get("joints")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise InputError("header: expected a list of joint names", source=source, field="line 1")
    if len(set(joints)) != len(joints):  # the take would keep one of the columns and silently drop the other
        raise InputError(f"header: a joint name repeats in {joints!r}", source=source, field="line 1")
    take_units = doc.get("take_units", [])
    if not isinstance(take_units, list) or (
        take_units and (len(take_units) != len(joints) or any(u not in TAKE_UNITS for u in take_units))
    ):
        raise InputError(
            f"header: expected take_units, one of {', '.join(TAKE_UNITS)} per joint, found {take_units!r}",
            source=source,
            field="line 1",
        )
    for name in ("start_unix_s", "rate_hz"):
        if name in doc and not _is_number(doc[name]):
            raise InputError(
                f"header: expected a number for {name!r}, found {doc[name]!r}", source=source, field="line 1"
            )
    return JournalHeader(
        mode=str(doc["mode"]),
        robot=str(doc.get("robot", "")),
        joints=tuple(joints),
        start_wall_time=str(doc.get("start_wall_time", "")),
        start_unix_s=float(doc.get("start_unix_s", 0.0)),
        rate_hz=float(doc.get("rate_hz", 0.0)),
        take_units=tuple(take_units),
    )


def raw_take_csv(header: JournalHeader, samples: Sequence[Sample]) -> str:
    """The raw take as CSV text: ``t_s,<joint>_<unit>...,dropped``.

    Units are degrees (mm or m for a slide joint); full float precision; empty cells for failed reads. The last
    column holds the sample's flag bits: 1 dropped (a failed read or a late tick), 2 uncertain (the read stalled).
    """
    units = [header.unit_of(j) for j in range(len(header.joints))]
    lines = [",".join(["t_s", *(f"{name}_{units[j][0]}" for j, name in enumerate(header.joints)), "dropped"])]
    for sample in samples:
        cells = [repr(sample.t)]
        cells += ["" if math.isnan(p) else repr(p / units[j][1]) for j, p in enumerate(sample.positions)]
        cells.append(str(int(sample.dropped) | (2 if sample.uncertain else 0)))
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


#: The atomic writer, under the name teach sessions use.
write_atomic = write_text_atomic
