"""Teach sessions: switch torque off, let a person move the arm by hand, and turn what they did into a take.

Two capture modes:

* ``keyframes``: each captured pose becomes a key. A capture happens when the user presses Enter (key time = the
  elapsed time since the session started), or with ``spacing_s`` S the i-th key is placed at i*S seconds; without
  a keyboard (``poll_key=None``, headless, with ``duration_s``) a key is then captured automatically at every
  multiple of S. ``u`` takes back the last key, ``q`` finishes. The take starts at its first key (t = 0, the
  others shifted by as much), unless ``keep_lead_in``: the time before the first Enter was the person getting
  ready, and kept it replays as stillness.
* ``continuous``: present positions are sampled on absolute deadlines t0 + k/rate, each stamped with the
  **measured** time (the midpoint of the monotonic clock just before and just after the read). A sample is
  flagged ``dropped`` when its read failed (no positions) or when it came more than 1.5 periods after the
  previous one, and ``uncertain`` when its read took so long that its stamp is in doubt (more than twice the
  fastest read plus :data:`UNCERTAIN_READ_S`): such a sample stays in the raw take, but the reduction does not
  fit it (unless it is the first or last sample that holds a position). Ends on ``q``, Ctrl-C, or after ``duration_s``.

Every sample (or key) is journaled as it is taken (:mod:`player.teach.journal`), so a crash loses at most the last
0.5 s. When the session ends, the take is written atomically (:mod:`player.teach.take_file`): ``TAKE.yaml`` (a
version-1 animation in degrees, hermite/monotone tracks for the taught joints) and, for a continuous take,
``TAKE.raw.csv`` (every raw sample, see :func:`~player.teach.take_file.raw_path_for`). The journal is deleted only
after both are on disk. **Torque stays off on the taught
joints when the session ends** (the arm would otherwise jump back to a stale goal or hold where a person's hand
left it); switch it on again by playing an animation.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

from player.backends.base import Backend
from player.errors import (
    BackendError,
    NotSupportedError,
    OptionError,
    UnknownNameError,
    UnknownOptionError,
    WriteFailedError,
)
from player.playback.clock import Clock, MonotonicClock
from player.robot import Robot
from player.teach.journal import TakeJournal, journal_path_for, read_journal
from player.teach.take_file import (
    DECIMALS,
    DEFAULT_TOLERANCE_DEG,
    TakeFiles,
    raw_path_for,
    recover,
    take_animation,
    take_units,
    write_take,
)

#: The session's own names, and the take file's that callers have imported from here.
__all__ = [
    "BUS_LOST_S",
    "DECIMALS",
    "DEFAULT_TOLERANCE_DEG",
    "LATE_PERIODS",
    "MODES",
    "UNCERTAIN_READ_S",
    "KeyPoll",
    "TakeFiles",
    "TeachResult",
    "TeachSession",
    "TeachStatus",
    "raw_path_for",
    "recover",
    "resolve_joints",
    "take_animation",
    "take_units",
    "write_take",
]

MODES = ("keyframes", "continuous")
#: A read longer than twice the session's fastest plus this (s) leaves its sample's time uncertain (the host or the
#: bus stalled during it; the stamp, the read's midpoint, may then be off by half of it).
UNCERTAIN_READ_S = 0.001
#: A sample is late (flagged dropped) when it follows the previous one by more than this many periods.
LATE_PERIODS = 1.5
#: A continuous run of failed reads this long ends the take ("bus lost": a pulled cable, a dead adapter).
BUS_LOST_S = 1.0

#: Signature of the keyboard poll: wait at most ``timeout_s`` for one key, return it (``"\n"``, ``"u"``, ``"q"``) or None.
KeyPoll = Callable[[float], str | None]


class TeachStatus(NamedTuple):
    """What the live display shows, reported once per tick.

    Attributes:
        elapsed_s: Time since the session started (s).
        joints: Taught joint names.
        positions: Their present positions (rad); NaN when the read failed.
        keys: Keys captured so far (keyframe mode).
        samples: Samples recorded so far (continuous mode).
        dropped: Dropped samples so far.
        event: ``"key"``, ``"undo"`` or ``""``: what happened on this tick.
    """

    elapsed_s: float
    joints: tuple[str, ...]
    positions: tuple[float, ...]
    keys: int
    samples: int
    dropped: int
    event: str


class TeachResult(NamedTuple):
    """The end of a teach session.

    Attributes:
        files: What was written, or None when nothing was captured.
        stop_reason: ``"duration"``, ``"q"``, ``"Ctrl-C"``, ``"stop requested"``, ``"bus lost"`` or
            ``"journal failed"``.
        journal_failure: When the journal could not be written (a full disk): the operating system's words. The
            session then stopped, wrote no take and kept the journal as far as it reached the disk, for
            :func:`recover` once there is room.
    """

    files: TakeFiles | None
    stop_reason: str
    journal_failure: str | None = None


def resolve_joints(robot: Robot, joints: Sequence[str] | None) -> tuple[str, ...]:
    """The taught joints: ``joints`` checked against the robot, in the robot's order (all when None).

    Raises:
        UnknownOptionError: Naming the bad joint and listing the robot's joints.
    """
    if not joints:
        return robot.joint_names
    for name in joints:
        if name not in robot.joint_names:
            raise UnknownOptionError("joint", name, robot.joint_names, field="joints")
    return tuple(name for name in robot.joint_names if name in joints)


class TeachSession:
    """One teach session on an open backend.

    Args:
        backend: An open backend; it must support ``set_torque`` (or ``set_compliant`` with ``compliant``).
        robot: The robot description.
        joints: Joint names to teach (others keep their torque and hold).
        out_path: The take file to write (``TAKE.yaml``); the journal goes beside it.
        mode: ``keyframes`` or ``continuous``.
        rate_hz: Sampling rate (continuous) and display rate (keyframes).
        duration_s: Stop after this long (required without a keyboard).
        spacing_s: Keyframe mode: key i at i * spacing_s.
        tolerance_deg: Reduction tolerance for a continuous take (degrees, against the raw samples).
        compliant: Use the backend's compliant (current-based) mode instead of switching torque off.
        keep_lead_in: Keyframe mode: keep the key times as captured (the first key at its elapsed time) instead
            of starting the take at its first key.
        clock: The time source (:class:`~player.playback.clock.MonotonicClock` by default; a fake clock makes
            a session deterministic in tests).
        on_status: Called once per tick with a :class:`TeachStatus` (the live display).
        sync_interval_s: Journal sync interval (s, <= 0.5).
    """

    def __init__(
        self,
        backend: Backend,
        robot: Robot,
        joints: Sequence[str] | None,
        out_path: str | os.PathLike[str],
        *,
        mode: str = "keyframes",
        rate_hz: float = 100.0,
        duration_s: float | None = None,
        spacing_s: float | None = None,
        tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
        compliant: bool = False,
        keep_lead_in: bool = False,
        clock: Clock | None = None,
        on_status: Callable[[TeachStatus], None] | None = None,
        sync_interval_s: float = 0.25,
    ) -> None:
        if mode not in MODES:
            raise UnknownNameError("teach mode", mode, MODES)
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise OptionError(f"expected a positive rate (Hz), found {rate_hz}", field="rate_hz")
        if duration_s is not None and not duration_s > 0:
            raise OptionError(f"expected a positive duration (s), found {duration_s}", field="duration_s")
        if spacing_s is not None and not (math.isfinite(spacing_s) and spacing_s >= 10.0**-DECIMALS):
            # Key times are written to DECIMALS places: a finer spacing would repeat them (an unloadable take).
            raise OptionError(
                f"expected a finite spacing of at least {10.0**-DECIMALS:g} s, found {spacing_s}",
                field="spacing_s",
            )
        if not tolerance_deg > 10.0**-DECIMALS:
            raise OptionError(
                f"expected a tolerance > 0.0001 degree, found {tolerance_deg}", field="tolerance_deg"
            )
        self.backend = backend
        self.robot = robot
        self.joints = resolve_joints(robot, joints)
        self.out_path = Path(out_path)
        self.mode = mode
        self.rate_hz = float(rate_hz)
        self.duration_s = duration_s
        self.spacing_s = spacing_s
        self.tolerance_deg = tolerance_deg
        self.compliant = compliant
        self.keep_lead_in = keep_lead_in
        self._time = MonotonicClock() if clock is None else clock
        self._clock = self._time.now
        self._on_status = on_status
        self._sync_interval_s = sync_interval_s
        self._columns = [backend.joint_names.index(name) for name in self.joints]
        self._stop_reason: str | None = None

    def request_stop(self) -> None:
        """Ask the session to finish at the next tick (safe from a signal handler or another thread)."""
        self._stop_reason = "stop requested"

    def check_ready(self, headless: bool) -> None:
        """Raise now what :meth:`run` would refuse: a headless take needs a duration, and keys a spacing.

        Raises:
            OptionError: Naming the parameter that is missing.
            NotSupportedError: The backend cannot measure, go limp, or (with ``compliant``) yield to a hand.
        """
        backend = self.backend
        capabilities = backend.capabilities
        if not capabilities.measures_position:
            raise NotSupportedError(
                f"{backend.description} cannot measure where the joints are, so it cannot record a take"
            )
        if self.compliant and not capabilities.compliant:
            raise NotSupportedError(
                f"{backend.description} has no compliant mode; teach with torque off instead"
            )
        if not self.compliant and not capabilities.can_go_limp:
            raise NotSupportedError(
                f"{backend.description} cannot switch torque off, so it cannot be hand-guided"
            )
        if headless and self.duration_s is None:
            raise OptionError("without a keyboard, give a duration so the take can end", field="duration_s")
        if headless and self.mode == "keyframes" and self.spacing_s is None:
            raise OptionError("keyframe capture without a keyboard needs a key spacing", field="spacing_s")

    def run(self, poll_key: KeyPoll | None = None) -> TeachResult:
        """Release the taught joints, capture until told to stop, and write the take.

        Args:
            poll_key: Keyboard poll (see :data:`KeyPoll`), or None to run headless (then ``duration_s`` is needed).

        Raises:
            InputError: When a journal of an unfinished take is in the way, or headless without a duration.
            NotSupportedError: When the backend cannot release the joints.
        """
        self.check_ready(headless=poll_key is None)
        journal = TakeJournal(
            journal_path_for(self.out_path),
            robot=self.robot.name,
            joints=self.joints,
            rate_hz=self.rate_hz,
            mode=self.mode,
            take_units=take_units(self.robot, self.joints),
            clock=self._time,
            sync_interval_s=self._sync_interval_s,
        )
        try:
            hold = list(self.backend.read().positions)
            self._release()
            reason = self._capture(journal, poll_key, hold)
        except WriteFailedError as exc:  # the take is the session's purpose: stop now, keep what is on disk
            return TeachResult(None, "journal failed", exc.reason)
        except BaseException:
            if journal.appended:
                journal.close()  # kept on disk: recover() turns it into a take
            else:
                journal.remove()  # nothing captured: do not leave a journal in the way of the next take
            raise
        journal.close()
        contents = read_journal(journal.path)
        if not contents.samples:
            journal.remove()
            return TeachResult(None, reason)
        files = write_take(
            contents.header,
            contents.samples,
            self.out_path,
            self.tolerance_deg,
            keep_lead_in=self.keep_lead_in,
        )
        journal.remove()
        return TeachResult(files, reason)

    def _release(self) -> None:
        if self.compliant:
            self.backend.set_compliant(True, list(self.joints))
        else:
            self.backend.set_torque(False, list(self.joints))

    def _capture(self, journal: TakeJournal, poll_key: KeyPoll | None, hold: list[float]) -> str:
        """Run the capture loop; return why it stopped. Ctrl-C anywhere in the loop finishes the take."""
        try:
            return self._loop(journal, poll_key, hold)
        except KeyboardInterrupt:
            return "Ctrl-C"

    def _loop(self, journal: TakeJournal, poll_key: KeyPoll | None, hold: list[float]) -> str:
        dt = 1.0 / self.rate_hz
        continuous = self.mode == "continuous"
        auto_spacing = self.spacing_s is not None and poll_key is None
        keys: list[float] = []  # key times (keyframe mode)
        samples = dropped = 0
        last_t = -math.inf
        last_good = 0.0
        capture_pending = False  # Enter was pressed on a tick whose read failed: capture on the next good one
        present = (math.nan,) * len(self.joints)
        fastest_read = math.inf
        t0 = self._clock()
        k = 0
        while True:
            event = ""
            command = self._wait(t0 + k * dt, poll_key)
            if command == "q":
                return "q"
            if self._stop_reason is not None:
                return self._stop_reason
            before = self._clock()
            try:
                positions = self._read()
            except BackendError:
                positions = None
            after = self._clock()
            t = 0.5 * (before + after) - t0
            if positions is not None:
                present = positions
                last_good = t
                if self.backend.steps_when_sent:
                    self.backend.send(hold)
            elif t - last_good >= BUS_LOST_S:
                return "bus lost"
            if continuous:
                late = t - last_t > LATE_PERIODS * dt
                read_s = after - before
                uncertain = positions is not None and read_s > 2.0 * fastest_read + UNCERTAIN_READ_S
                if positions is not None:
                    fastest_read = min(fastest_read, read_s)
                flag = positions is None or (samples > 0 and late)
                journal.append(t, positions, flag, uncertain)
                samples += 1
                dropped += flag
                last_t = t
            elif command == "u":
                capture_pending = False
                if keys:
                    keys.pop()
                    journal.undo()
                    event = "undo"
            else:
                capture_pending |= command == "\n"
                capture_pending |= auto_spacing and t >= len(keys) * (self.spacing_s or 0.0)
                if capture_pending and positions is not None:
                    capture_pending = False
                    key_t = self._key_time(len(keys), t, keys)
                    if key_t is not None:
                        journal.append(key_t, positions)
                        keys.append(key_t)
                        event = "key"
            journal.sync_if_due()  # a key captured just after a sync must not wait for the next one
            if self._on_status is not None:
                self._on_status(TeachStatus(t, self.joints, present, len(keys), samples, dropped, event))
            if self.duration_s is not None and t >= self.duration_s:
                return "duration"
            # Absolute deadlines; when a tick overran by more than a period, skip the missed deadlines.
            k = max(k + 1, math.floor((self._clock() - t0) / dt))

    def _key_time(self, index: int, elapsed: float, keys: list[float]) -> float | None:
        """The time of the next key, or None when it would not come strictly after the previous one."""
        spacing = self.spacing_s
        key_t = index * spacing if spacing is not None else round(elapsed, DECIMALS)
        if keys and key_t <= keys[-1]:
            return None
        return key_t

    def _wait(self, deadline: float, poll_key: KeyPoll | None) -> str | None:
        """Wait until ``deadline`` (absolute), returning the first command key typed meanwhile."""
        while True:
            remaining = deadline - self._clock()
            if poll_key is None:
                self._time.sleep_until(deadline)
                return None
            key = poll_key(max(remaining, 0.0))
            if key is not None:
                key = "\n" if key in ("\r", "\n", "enter") else key.lower()
                if key in ("\n", "u", "q"):
                    return key
            if deadline - self._clock() <= 0:
                return None

    def _read(self) -> tuple[float, ...] | None:
        """The taught joints' positions, or None when the read failed.

        A backend may answer a failed tick with its last good state (the Dynamixel backend does, marking it
        ``stale``); such an answer counts as a failed read here.
        """
        state = self.backend.read()
        if state.stale:
            return None
        return tuple(float(state.positions[i]) for i in self._columns)
