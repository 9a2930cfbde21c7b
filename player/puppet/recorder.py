"""Recording a live pass: what was commanded, journaled as a teach take is, then reduced to editable keys.

Each live tick appends the commanded positions of the recorded joints, stamped with the *measured* live time, to
``TAKE.yaml.journal`` (:class:`~player.teach.journal.TakeJournal`: fsynced at least every 0.5 s, so a crash loses
at most that; :func:`recover_take` (``player puppet``'s recovery) turns it into a take). When the run
ends the journal becomes ``TAKE.yaml`` (keys within a tolerance, :func:`~player.teach.session.write_take`) and
``TAKE.raw.csv``, and is deleted.

A reduced curve may bend harder between its keys than the commanded motion did (a 0.3 deg deviation over two
ticks is an acceleration of 1500 deg/s^2), so the take is checked against the robot's limits at the control rate
as ``player play`` will check it, and reduced again with a tighter tolerance (down to a tenth) until it passes.

Layered recording: with ``joints`` a subset (the channels recorded) and a clip, the take keeps the clip's tracks
for the other joints, so a performer can redo one channel at a time and replay the whole with ``player play``.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from player.animation import Animation, load_animation, save_animation
from player.errors import InputError, PlayerWarning, WriteFailedError
from player.playback.clock import Clock
from player.playback.motion import RobotFrame, build_motion
from player.playback.safety import preflight
from player.robot import Robot
from player.teach.journal import JournalHeader, Sample, TakeJournal, journal_path_for, read_journal
from player.teach.session import DEFAULT_TOLERANCE_DEG, TakeFiles, take_units, write_take

#: Tolerances tried, as fractions of the one asked for, until the take is within the robot's limits.
TOLERANCE_STEPS = (1.0, 0.3, 0.1)


class RecordedTake(NamedTuple):
    """What :meth:`TakeRecorder.finish` wrote.

    Attributes:
        files: The take files (see :class:`~player.teach.session.TakeFiles`).
        tolerance_deg: The tolerance the keys were finally reduced with (deg).
        violations: Limit violations ``player play`` will still find (0: it replays without clamping).
    """

    files: TakeFiles
    tolerance_deg: float
    violations: int


class TakeRecorder:
    """Journals commanded positions of some joints and writes the take at the end.

    Args:
        out_path: The take to write (``TAKE.yaml``); its journal goes beside it.
        robot: The robot (names, joint order of the commands).
        joints: The joints to record, in any order.
        rate_hz: The control rate, for the journal header.
        clock: The clock deciding when the journal syncs (the real monotonic clock when None).

    Raises:
        InputError: When a journal of an unfinished take is in the way, or it cannot be created.
    """

    def __init__(
        self,
        out_path: str | os.PathLike[str],
        robot: Robot,
        joints: Sequence[str],
        rate_hz: float,
        clock: Clock | None = None,
    ) -> None:
        self.out_path = Path(out_path)
        self.robot = robot
        self.rate_hz = rate_hz
        names = robot.joint_names
        self.joints = tuple(n for n in names if n in joints)
        self._columns = [names.index(n) for n in self.joints]
        self.journal = TakeJournal(
            journal_path_for(out_path),
            robot=robot.name,
            joints=self.joints,
            rate_hz=rate_hz,
            take_units=take_units(robot, self.joints),
            clock=clock,
        )
        #: Why the journal could not be written mid-run (the recording then stopped), or None.
        self.failure: str | None = None

    def append(self, t: float, command: Sequence[float]) -> None:
        """Journal the commanded positions (rad) at live time ``t`` (s): the tick time they were computed for.

        A journal that cannot be written (a full disk) ends the recording, not the run: it is reported once (a
        :class:`~player.errors.PlayerWarning`), :attr:`failure` says why, and the journal keeps what reached the
        disk.
        """
        if self.failure is not None:
            return
        try:
            self.journal.append(t, [command[i] for i in self._columns])
        except WriteFailedError as exc:
            self.failure = exc.reason
            warnings.warn(
                f"{exc.source}: cannot write the take's journal: {exc.reason}; the run goes on without recording",
                PlayerWarning,
                stacklevel=2,
            )

    def finish(
        self, clip: Animation | None = None, tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    ) -> RecordedTake | None:
        """Close the journal and write the take (None when nothing was recorded); the journal is then deleted.

        Args:
            clip: The clip played under the recording: its tracks for joints not recorded are kept in the take
                (when its units are those of the take, degrees).
            tolerance_deg: Largest deviation of the written keys from what was commanded (deg).
        """
        if self.failure is not None:  # no room for a take either; the journal is kept for recover_take
            return None
        self.journal.close()
        contents = read_journal(self.journal.path)
        if not contents.samples:
            self.journal.remove()
            return None
        result = write_checked_take(
            contents.header, contents.samples, self.out_path, self.robot, self.rate_hz, tolerance_deg, clip
        )
        self.journal.remove()
        return result


def write_checked_take(
    header: JournalHeader,
    samples: Sequence[Sample],
    out_path: Path,
    robot: Robot,
    rate_hz: float,
    tolerance_deg: float,
    clip: Animation | None = None,
) -> RecordedTake:
    """Reduce journaled samples to a take within the robot's limits, tightening the tolerance as needed.

    The take is checked as ``player play`` will check it (pre-flight at ``rate_hz``); while it breaks a limit it
    is reduced again with the tolerances of :data:`TOLERANCE_STEPS`. When none helps (the motion itself is at
    the limits, or ticks ran late) the tolerance asked for is kept, with its fewer keys, and the violations that
    remain are reported. The normal end of a recording and the recovery of its journal both come here.
    """
    first = None
    joints = tuple(header.joints)
    for step in TOLERANCE_STEPS:
        result = _write(header, samples, out_path, robot, rate_hz, tolerance_deg * step, clip, joints)
        if result.violations == 0:
            return result
        first = first or result
    assert first is not None
    return _write(header, samples, out_path, robot, rate_hz, first.tolerance_deg, clip, joints)


def recover_take(
    journal_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    robot: Robot,
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
) -> RecordedTake:
    """Turn the journal of an interrupted recording into a take, as the normal end would have (then delete it).

    The same limit check and tolerance tightening as :meth:`TakeRecorder.finish` (see
    :func:`write_checked_take`), at the journal's control rate; a torn last line is dropped.

    Raises:
        InputError: When the journal is unreadable, holds no sample, or was recorded for another robot.
    """
    contents = read_journal(journal_path)
    if not contents.samples:
        raise InputError("the journal holds no sample; nothing to recover", source=str(journal_path))
    header = contents.header
    missing = [j for j in header.joints if j not in robot.joint_names]
    if header.robot != robot.name or missing:
        raise InputError(
            f"recorded for robot {header.robot!r} (joints {', '.join(header.joints)}); the robot given is "
            f"{robot.name!r} ({robot.source}), which lacks {', '.join(missing) or 'nothing but its name'}",
            source=str(journal_path),
            field="robot",
        )
    result = write_checked_take(
        header, contents.samples, Path(out_path), robot, header.rate_hz, tolerance_deg
    )
    Path(journal_path).unlink(missing_ok=True)
    return result


def _write(
    header: JournalHeader,
    samples: Sequence[Sample],
    out_path: Path,
    robot: Robot,
    rate_hz: float,
    tolerance: float,
    clip: Animation | None,
    joints: Sequence[str],
) -> RecordedTake:
    # Commands, not measurements: nothing to filter, and the keys may not bend past what the commands obeyed.
    files = write_take(
        header, samples, out_path, tolerance, limits_of=robot, check_rate=rate_hz, smooth=False
    )
    if clip is not None:
        merge_clip(out_path, clip, joints)
    return RecordedTake(files, tolerance, _violations(out_path, robot, rate_hz))


def _violations(take_path: Path, robot: Robot, rate_hz: float) -> int:
    """How many limit violations the pre-flight check of ``player play`` finds in the take as written."""
    take = load_animation(take_path)
    motion = build_motion(take, robot, rate_hz).motion
    dt = 1.0 / rate_hz
    times = [k * dt for k in range(int(take.duration / dt) + 1)]
    return len(preflight(RobotFrame(motion, robot, hold=robot.home), robot.joints, times, dt))


def merge_clip(take_path: Path, clip: Animation, recorded: Sequence[str]) -> None:
    """Add ``clip``'s joint tracks for the joints not ``recorded`` to the take (same units only)."""
    take = load_animation(take_path)
    extra = [track for name, track in clip.tracks.items() if name not in recorded]
    if not extra or clip.units != take.units:
        return
    merged = Animation.create([*take.tracks.values(), *extra], units=take.units, source=str(take_path))
    save_animation(merged, take_path)
