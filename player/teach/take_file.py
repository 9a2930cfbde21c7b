"""A take on disk: ``TAKE.yaml`` (and a continuous take's ``TAKE.raw.csv``) written from journaled samples.

:func:`write_take` turns the samples of a finished teach session (or of a recorded puppet take) into a version-1
animation, atomically: a keyframe take's keys as captured, a continuous take reduced to the fewest keys within a
tolerance (:mod:`player.teach.reduction`) with its raw samples kept beside it. :func:`recover` does the same for
the journal of an interrupted take.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from player.animation import Animation, animation_text, parse_animation
from player.errors import AnimationError, InputError, WriteFailedError
from player.robot import Robot
from player.teach.journal import JournalHeader, Sample, raw_take_csv, read_journal, write_atomic
from player.teach.reduction import CHECK_RATE_HZ, SMOOTH_WINDOW, Reduction, keys_as_pairs, reduce_take

__all__ = [
    "DECIMALS",
    "DEFAULT_TOLERANCE_DEG",
    "TakeFiles",
    "raw_path_for",
    "recover",
    "take_animation",
    "take_units",
    "write_take",
]

DEFAULT_TOLERANCE_DEG = 0.3
#: Key times and values in keyframe files are rounded to this many decimals (0.1 ms, 1e-4 degree).
DECIMALS = 4


class TakeFiles(NamedTuple):
    """What was written for a take.

    Attributes:
        animation_path: The version-1 animation (``TAKE.yaml``).
        raw_path: The raw samples (``TAKE.raw.csv``), None in keyframe mode.
        keys_kept: Keys written over all tracks.
        samples: Raw samples (continuous) or captured keys (keyframes).
        dropped: Samples flagged dropped.
        worst_deviation_deg: Worst deviation of the written curves from the raw samples whose time is known (0 for
            keyframes).
        duration_s: Take length (s).
        uncertain: Samples whose read stalled (kept raw, not fitted).
    """

    animation_path: Path
    raw_path: Path | None
    keys_kept: int
    samples: int
    dropped: int
    worst_deviation_deg: float
    duration_s: float
    uncertain: int = 0


def raw_path_for(out_path: str | os.PathLike[str]) -> Path:
    """Where a continuous take's raw samples go: ``TAKE.yaml`` -> ``TAKE.raw.csv`` in the same folder."""
    out = Path(out_path)
    return out.with_name(out.stem + ".raw.csv")


def take_units(robot: Robot, joints: Sequence[str]) -> list[str]:
    """The unit a take writes each joint's track in: degrees for a hinge, millimetres for a slide joint."""
    return ["mm" if robot.joint(name).kind == "slide" else "deg" for name in joints]


def _track_units(header: JournalHeader) -> dict[str, str]:
    """The joints whose take track is not in degrees, with their unit (a slide joint's mm)."""
    return {
        name: header.unit_of(j)[0] for j, name in enumerate(header.joints) if header.unit_of(j)[0] != "deg"
    }


def take_animation(
    tracks: dict[str, list[list[float]]], source: str, units: dict[str, str] | None = None
) -> Animation:
    """A take as an animation (units deg, hermite/monotone tracks), validated as ``player play`` will load it.

    ``units`` gives the tracks that are in another unit (a slide joint's ``mm``) their own ``units:``.

    Journals edited by hand or damaged on disk (negative or repeated times) would otherwise give a take that
    ``player play`` refuses; that is an error here, before anything is written or deleted.

    Raises:
        InputError: The keys do not make a valid animation.
    """
    doc = {
        "version": 1,
        "units": "deg",
        "tracks": {
            name: {
                **({"units": units[name]} if units and name in units else {}),
                "interpolation": "hermite",
                "tangents": "monotone",
                "keys": keys,
            }
            for name, keys in tracks.items()
        },
    }
    try:
        return parse_animation(doc, source)
    except AnimationError as exc:
        where = f"{exc.field}: " if exc.field else ""
        raise InputError(
            f"the take would not be a valid animation ({where}{exc.problem}); the take is not written",
            source=source,
        ) from None


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def _write(path: Path, text: str) -> None:
    """Write a take's file atomically.

    Raises:
        WriteFailedError: It cannot be written (a full disk; the folder was checked before anything moved, so this
            is a failure of the work, exit 1, not bad input): the journal stays for :func:`recover`.
    """
    try:
        write_atomic(path, text)
    except OSError as exc:
        raise WriteFailedError(str(path), f"{exc.strerror or exc}; the journal is kept") from None


def write_take(
    header: JournalHeader,
    samples: Sequence[Sample],
    out_path: str | os.PathLike[str],
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
    *,
    keep_lead_in: bool = False,
    limits_of: Robot | None = None,
    check_rate: float = CHECK_RATE_HZ,
    smooth: bool = True,
) -> TakeFiles:
    """Write a take from journaled samples: reduce a continuous take (and keep it raw), or write captured keys.

    Both kinds start at t = 0: a continuous take at its first sample, a keyframe take at its first key (every key
    shifted by the same amount, so the spacing is kept) unless ``keep_lead_in``, which keeps the captured times.
    The journal and the raw take keep the times as measured.

    Args:
        header: The journal's header.
        samples: Its samples.
        out_path: The take to write.
        tolerance_deg: Largest deviation of a continuous take's keys from the samples (deg; mm for a slide).
        keep_lead_in: Keep a keyframe take's captured times.
        limits_of: A robot whose joints' velocity and acceleration limits the reduced curve must keep, sampled
            at ``check_rate`` Hz as ``player play`` checks it (keys are added where it would not); None: none.
        check_rate: See ``limits_of``.
        smooth: Filter the samples before choosing key values (measured positions); False for commands.

    Raises:
        InputError: When no sample holds a position for some joint.
    """
    out = Path(out_path)
    if out.is_dir():  # checked before the raw take is written beside it
        raise InputError("is a folder; expected a file name for the take", source=str(out))
    if not out.parent.is_dir():  # bad input (a recovery into a folder that is not there), not a failed write
        raise InputError(f"cannot write: the folder {out.parent} does not exist", source=str(out))
    if header.mode == "keyframes":
        return _write_keyframe_take(header, samples, out, keep_lead_in)
    return _write_continuous_take(header, samples, out, tolerance_deg, limits_of, check_rate, smooth)


def _write_keyframe_take(
    header: JournalHeader, samples: Sequence[Sample], out: Path, keep_lead_in: bool
) -> TakeFiles:
    """Write the captured keys as they are (shifted to start at t = 0 unless ``keep_lead_in``)."""
    # The wait before the first Enter is not motion: replayed, it was seconds of stillness. One shift for all
    # joints (the first key of any joint), so a joint whose first read failed stays in step with the others.
    lead_in = 0.0 if keep_lead_in or not samples else samples[0].t
    tracks = {}
    for j, name in enumerate(header.joints):
        # A key without a position for this joint (a failed read) is left out of its track: a NaN key
        # would make the whole take unloadable.
        per_unit = header.unit_of(j)[1]
        tracks[name] = [
            [round(s.t - lead_in, DECIMALS), round(s.positions[j] / per_unit, DECIMALS)]
            for s in samples
            if math.isfinite(s.positions[j])
        ]
        if not tracks[name]:
            raise InputError(f"no key holds a position for joint {name!r}; nothing to write", source=str(out))
    comment = [
        f"Taught with `player teach` on {header.robot} ({header.start_wall_time}): {len(samples)} keys."
    ]
    _write(out, animation_text(take_animation(tracks, str(out), _track_units(header)), comment))
    kept = sum(len(keys) for keys in tracks.values())
    duration = samples[-1].t - lead_in if samples else 0.0
    return TakeFiles(out, None, kept, len(samples), 0, 0.0, duration)


def _write_continuous_take(
    header: JournalHeader,
    samples: Sequence[Sample],
    out: Path,
    tolerance_deg: float,
    limits_of: Robot | None,
    check_rate: float,
    smooth: bool,
) -> TakeFiles:
    """Keep the raw take beside ``out``, and write its reduction to the fewest keys within the tolerance."""
    dropped = sum(s.dropped for s in samples)
    own_units = _track_units(header)  # the tracks not in degrees (a slide joint's mm)
    duration = samples[-1].t if samples else 0.0
    raw_path = raw_path_for(out)
    _write(raw_path, raw_take_csv(header, samples))
    # Key times count from the first sample: a take starts at t = 0 where its first pose was read. (Measured
    # stamps start a few ms after the session clock; a gap there would read as a hold, then a sudden start.)
    times = [s.t - samples[0].t for s in samples]
    reduction: Reduction = reduce_take(
        times,
        _fitted_columns(header, samples, out),
        tolerance_deg,
        decimals=DECIMALS,
        window=SMOOTH_WINDOW if smooth else 1,
        rate_limits=_rate_limits(header, limits_of),
        check_rate=check_rate,
    )
    tracks = {name: keys_as_pairs(joint) for name, joint in reduction.joints.items()}
    comment = [
        f"Taught with `player teach` (continuous capture) on {header.robot} ({header.start_wall_time}).",
        f"{len(samples)} samples ({dropped} dropped) reduced to {reduction.keys_kept} keys; worst deviation "
        f"{reduction.worst_deviation:.3f} deg from the raw take ({raw_path.name}), tolerance {tolerance_deg} deg"
        + (" (mm for slide joints)." if own_units else "."),
    ]
    _write(out, animation_text(take_animation(tracks, str(out), own_units), comment))
    return TakeFiles(
        out,
        raw_path,
        reduction.keys_kept,
        len(samples),
        dropped,
        reduction.worst_deviation,
        duration,
        sum(s.uncertain for s in samples),
    )


def _fitted_columns(header: JournalHeader, samples: Sequence[Sample], out: Path) -> dict[str, list[float]]:
    """Each joint's samples in its track's unit, NaN where the reduction must not fit them.

    Raises:
        InputError: No sample holds a position for some joint.
    """
    # Each column in its track's unit (deg; mm for a slide joint): the tolerance applies in that unit. A sample
    # whose time is uncertain is not fitted (NaN, as a failed read) unless it is a column's first or last
    # position (the take starts and ends where it did); the raw take keeps it.
    columns = {}
    for j, name in enumerate(header.joints):
        column = [s.positions[j] / header.unit_of(j)[1] for s in samples]
        held = [i for i, v in enumerate(column) if math.isfinite(v)]
        ends = {held[0], held[-1]} if held else set()
        columns[name] = [
            math.nan if s.uncertain and i not in ends else v
            for i, (s, v) in enumerate(zip(samples, column, strict=True))
        ]
    for name, column in columns.items():
        if not any(math.isfinite(v) for v in column):
            raise InputError(
                f"no sample holds a position for joint {name!r}; nothing to write", source=str(out)
            )
    return columns


def _rate_limits(header: JournalHeader, limits_of: Robot | None) -> dict[str, tuple[float, float]] | None:
    """Each joint's (velocity, acceleration) limits in its track's unit, or None without a robot."""
    if limits_of is None:
        return None
    limits = {}
    for j, name in enumerate(header.joints):
        joint, size = limits_of.joint(name), header.unit_of(j)[1]
        limits[name] = (joint.velocity_limit / size, joint.acceleration_limit / size)
    return limits


def recover(
    journal_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
    *,
    keep_journal: bool = False,
    keep_lead_in: bool = False,
) -> TakeFiles:
    """Turn the journal of an interrupted take into a take (a torn last line is dropped).

    The journal is deleted once the take is written, unless ``keep_journal``; ``keep_lead_in`` is as for
    :func:`write_take`.

    Raises:
        InputError: When the journal is unreadable or holds no sample.
    """
    out, journal = Path(out_path), Path(journal_path)
    if journal.exists() and any(_same_file(journal, path) for path in (out, raw_path_for(out))):
        # The take would be written over the journal, which is then deleted: both would be lost.
        raise InputError(
            f"the take {out} would overwrite the journal being recovered; choose another name",
            source=str(journal),
        )
    contents = read_journal(journal_path)
    if not contents.samples:
        raise InputError("the journal holds no sample; nothing to recover", source=str(journal_path))
    files = write_take(contents.header, contents.samples, out_path, tolerance_deg, keep_lead_in=keep_lead_in)
    if not keep_journal:
        Path(journal_path).unlink(missing_ok=True)
    return files
