"""The one live loop: every run (play, a teach replay, puppet, calibration, a render's simulated run) is this loop.

Each tick, on an absolute deadline: **read** the backend, take the sources' input (:meth:`Source.poll`),
compute the **targets** (:class:`~player.playback.phases.RunPhases`: the soft start, the source, the end or a
stop), pass the **safety filter** (:class:`~player.playback.safety.SafetyFilter`, just before ``Backend.send``),
**send**, **record** (one CSV writer, :class:`~player.playback.telemetry.Telemetry`; and a take's recorder), then
the **tracking watch** (:class:`~player.playback.tracking.TrackingWatch`). Around the ticks, in one place: the
overrun warning (:mod:`~player.playback.overrun`) with the missed ticks' causes, and one
:class:`PlaybackSummary`. Runs differ only in their source and their clock. The loop orchestrates and never
touches bytes or physics.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from player.backends.base import Backend
from player.errors import PlayerWarning
from player.playback.clock import Clock, Ticker
from player.playback.motion import Motion
from player.playback.options import PlaybackOptions
from player.playback.overrun import OverrunWatch
from player.playback.phases import RunPhases, Source, Step
from player.playback.safety import SafetyFilter
from player.playback.schedule import ClipSource
from player.playback.telemetry import JointTracking, Telemetry
from player.playback.tracking import TrackingEvent, TrackingWarning, TrackingWatch
from player.robot import Robot

#: A tick is counted late when it starts more than this fraction of a period after its deadline.
LATE_FRACTION = 0.1


#: Why ticks were missed, told from the backend's counters (``Backend.stats``) over the tick that overran, in
#: order of precedence: a late servo reply also fails the read it was late for.
MISSED_CAUSES = (
    ("late_replies", "a servo answering late"),
    ("failed_ticks", "bus reads that failed (dropped or corrupt replies)"),
    ("read_retries", "bus reads retried (dropped or corrupt replies)"),
)
#: The cause when no backend counter moved: the host itself was late.
LATE_TICKS = "late ticks (the host fell behind)"


def missed_cause(before: Mapping[str, float], after: Mapping[str, float]) -> str:
    """Why a tick overran, from the backend's counters before and after it: one of :data:`MISSED_CAUSES`."""
    for key, cause in MISSED_CAUSES:
        if after.get(key, 0.0) > before.get(key, 0.0):
            return cause
    return LATE_TICKS


def describe_missed(causes: Mapping[str, int]) -> str:
    """``55 after bus reads that failed (...), 3 after late ticks (...)``: most first."""
    return ", ".join(f"{n} after {cause}" for cause, n in sorted(causes.items(), key=lambda c: -c[1]))


@dataclass(frozen=True)
class PlaybackSummary:
    """What happened during a run.

    Attributes:
        ticks: Ticks run (sent commands).
        late_ticks: Ticks that started more than :data:`LATE_FRACTION` of a period late.
        missed_ticks: Ticks skipped because the loop fell a whole period or more behind.
        worst_lateness_s: The largest lateness (s).
        stopped: True when a stop request ended the run early.
        clamps: Per joint, how many ticks the safety filter changed the setpoint.
        tracking: Per-joint tracking error and lag.
        backend_stats: Counters from the backend (retries...).
        overrun_s: Seconds of the run spent in a sustained overrun (see :mod:`~player.playback.overrun`): the rate was
            more than the host or the bus could keep. 0 when the loop kept up.
        tracking_events: Joints that stayed beyond their tracking tolerance (see
            :mod:`player.playback.tracking`), in the order reported.
        tracking_stop: True when such a joint stopped the run (``on_tracking_error: stop``).
        missed_causes: Missed ticks per cause (:data:`MISSED_CAUSES` or :data:`LATE_TICKS`).
        source_ticks: Ticks of the source phase (the animation; a live run's live ticks).
    """

    ticks: int
    late_ticks: int
    missed_ticks: int
    worst_lateness_s: float
    stopped: bool
    clamps: dict[str, int]
    tracking: list[JointTracking]
    backend_stats: dict[str, float] = field(default_factory=dict)
    overrun_s: int = 0
    tracking_events: tuple[TrackingEvent, ...] = ()
    tracking_stop: bool = False
    missed_causes: dict[str, int] = field(default_factory=dict)
    source_ticks: int = 0


class Recorder(Protocol):
    """Takes what was commanded on each tick of the source phase (a take: see :mod:`player.puppet.recorder`)."""

    def append(self, t: float, command: Sequence[float]) -> None:
        """Record the command sent ``t`` seconds into the source phase (one tick apart)."""
        ...


class Loop:
    """Runs one source on one backend (see the module docstring).

    Args:
        source: What the run follows.
        robot: The robot (joint order, limits, tracking settings).
        backend: Where the commands go; must be open.
        clock: Time source (:class:`~player.playback.clock.MonotonicClock` in real time, a
            :class:`~player.playback.clock.FakeClock` to run a simulator as fast as it goes).
        dt: The control period (s).
        telemetry: The per-tick log; one without a file is made when None.
        duration: Stop smoothly once the source has run this long (s of source time), or None.
        recorder: Takes the command of every source-phase tick, or None.
        on_tick: Called after every tick with (its step, its tick number); for status lines.
        stop: An event that, once set, turns the run into a smooth stop (:meth:`request_stop` sets it).
    """

    def __init__(
        self,
        source: Source,
        robot: Robot,
        backend: Backend,
        clock: Clock,
        dt: float,
        *,
        telemetry: Telemetry | None = None,
        duration: float | None = None,
        recorder: Recorder | None = None,
        on_tick: Callable[[Step, int], None] | None = None,
        stop: threading.Event | None = None,
    ) -> None:
        self.source, self.robot, self.backend, self.clock, self.dt = source, robot, backend, clock, dt
        self.telemetry = telemetry if telemetry is not None else Telemetry(robot.joint_names)
        self.duration = duration
        self.recorder = recorder
        self.on_tick = on_tick
        self.stop = threading.Event() if stop is None else stop

    def request_stop(self) -> None:
        """Ask the loop to decelerate to rest and end (safe from a signal handler)."""
        self.stop.set()

    def run(self) -> PlaybackSummary:
        """Run; return the summary. The log is flushed and closed however the run ends."""
        try:
            return self._run()
        finally:
            self.telemetry.write()

    def _run(self) -> PlaybackSummary:
        backend, telemetry, stop, dt = self.backend, self.telemetry, self.stop, self.dt
        present = backend.read().positions
        phases = RunPhases(self.source, self.robot, present, dt, self.duration)
        safety = SafetyFilter(self.robot.joints, dt, present)
        watch = TrackingWatch(self.robot, dt, present)
        telemetry.begin(dt, phases.t_start)  # the soft-start ramp stays out of the tracking figures
        ticker = Ticker(self.clock, dt)
        timing = _Timing(dt, backend.stats())
        tracking_stop = False
        while True:
            tick = ticker.wait()
            cause = timing.tick(tick.number, tick.missed, backend.stats())
            measured = backend.read().positions
            self.source.poll(phases.time_of(tick.number), self.clock.now())
            step = phases.step(tick.number, safety, stop.is_set(), measured)
            if step is None:
                break
            # A stall skips source time: the target jumps, and a limited setpoint then says why.
            safety.cause = f"after {tick.missed} missed tick(s): {cause}" if tick.missed else ""
            command = safety.apply(step.target)
            wall = time.time() if telemetry.live else 0.0
            backend.send(command)
            timing.sent(tick.lateness)
            inputs = self.source.live_inputs()
            telemetry.record(step.t, tick.lateness, command, measured, step.animation_target, inputs, wall)
            if self.recorder is not None and phases.from_source:
                # One command a tick, one tick apart: the stream the safety filter bounded, tick by tick. Not when
                # the tick ran (a late tick would stretch the take), nor its scheduled time (after a missed tick the
                # filter's one step would be spread over several ticks: a dip the replay's check calls too sharp).
                self.recorder.append((phases.source_ticks - 1) * dt, command)
            for event in watch.update(step.t, command, measured):  # nothing on a normal tick
                warnings.warn(TrackingWarning(event), stacklevel=2)
                if event.action == "stop" and not stop.is_set():
                    tracking_stop = True
                    stop.set()
            if self.on_tick is not None:
                self.on_tick(step, tick.number)
        return PlaybackSummary(
            ticks=timing.ticks,
            late_ticks=timing.late,
            missed_ticks=timing.missed,
            worst_lateness_s=timing.worst,
            stopped=phases.stopped,
            clamps={j.name: c for j, c in zip(self.robot.joints, safety.clamp_counts, strict=True) if c},
            tracking=telemetry.tracking(),
            backend_stats=backend.stats(),
            overrun_s=timing.overrun.overrun_s,
            missed_causes=timing.causes,
            tracking_events=tuple(watch.events),
            tracking_stop=tracking_stop,
            source_ticks=phases.source_ticks,
        )


class _Timing:
    """The loop's timing figures: late, missed (with their causes) and overrun, tick by tick."""

    def __init__(self, dt: float, counters: Mapping[str, float]) -> None:
        self.late_limit = LATE_FRACTION * dt
        self.overrun = OverrunWatch(dt)
        self.ticks = self.late = self.missed = 0
        self.worst = 0.0
        self.causes: dict[str, int] = {}
        self._counters = counters

    def tick(self, number: int, missed: int, counters: Mapping[str, float]) -> str:
        """A tick starts: count what was missed before it; return why ("" when nothing was)."""
        self.missed += missed
        cause = ""
        # The counters as this tick starts, against those as the last one started: what its work ran into.
        if missed:
            cause = missed_cause(self._counters, counters)
            self.causes[cause] = self.causes.get(cause, 0) + missed
        self._counters = counters
        if self.overrun.tick(number, missed):
            warnings.warn(
                f"{self.overrun.describe()}: {describe_missed(self.causes)}", PlayerWarning, stacklevel=3
            )
        return cause

    def sent(self, lateness: float) -> None:
        """A tick sent its command ``lateness`` seconds after its deadline."""
        self.ticks += 1
        if lateness > self.late_limit:
            self.late += 1
        if lateness > self.worst:
            self.worst = lateness


class Playback:
    """Plays one motion on one backend: a :class:`~player.playback.schedule.ClipSource` on the :class:`Loop`.

    Args:
        motion: What to play.
        robot: The robot (joint order, limits, home).
        backend: Where the commands go; must be open.
        clock: Time source (:class:`~player.playback.clock.MonotonicClock` in real time, a fake clock for a fast
            run).
        options: How to play.
        telemetry: Collects the per-tick log; one is created when None.
        on_tick: Called after every tick with (animation time, tick index); for status lines.
        stop: An event that, once set, turns the run into a smooth stop (:meth:`request_stop` sets it).
    """

    def __init__(
        self,
        motion: Motion,
        robot: Robot,
        backend: Backend,
        clock: Clock,
        options: PlaybackOptions,
        telemetry: Telemetry | None = None,
        on_tick: Callable[[float, int], None] | None = None,
        stop: threading.Event | None = None,
    ) -> None:
        options.validate()
        options = options.for_robot(robot)  # lead "auto": each joint's measured lag
        self.motion = motion
        self.robot = robot
        self.options = options
        self.on_tick = on_tick
        self.loop = Loop(
            ClipSource(motion, robot, options),
            robot,
            backend,
            clock,
            options.dt,
            telemetry=telemetry,
            on_tick=self._report,
            stop=stop,
        )
        self.backend, self.clock, self.telemetry, self.stop = (
            backend,
            clock,
            self.loop.telemetry,
            self.loop.stop,
        )

    def request_stop(self) -> None:
        """Ask the loop to decelerate to rest and end (safe from a signal handler)."""
        self.loop.request_stop()

    def _report(self, step: Step, k: int) -> None:
        if self.on_tick is not None:
            self.on_tick(step.t, k)

    def run(self) -> PlaybackSummary:
        """Play; return the summary. The telemetry log is flushed and closed however the run ends."""
        return self.loop.run()
