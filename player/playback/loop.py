"""The playback loop: read, filter, send, record, once per tick, on the targets a schedule gives.

It orchestrates and never touches bytes or physics. What to aim for at each tick (soft start, animation, end,
stop) is the :class:`~player.playback.schedule.Schedule`'s; every command passes the
:class:`~player.playback.safety.SafetyFilter` just before ``Backend.send``.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from player.backends.base import Backend
from player.errors import PlayerWarning
from player.playback.clock import Clock, Ticker
from player.playback.motion import Motion
from player.playback.options import PlaybackOptions
from player.playback.overrun import OverrunWatch
from player.playback.safety import SafetyFilter
from player.playback.schedule import Schedule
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


class Playback:
    """Plays one motion on one backend.

    Args:
        motion: What to play.
        robot: The robot (joint order, limits, home).
        backend: Where the commands go; must be open.
        clock: Time source (:class:`~player.playback.clock.MonotonicClock` in real time, a fake clock for
            ``--fast``).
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
        self.motion = motion
        self.robot = robot
        self.backend = backend
        self.clock = clock
        self.options = options
        self.telemetry = telemetry if telemetry is not None else Telemetry(robot.joint_names)
        self.on_tick = on_tick
        self.stop = threading.Event() if stop is None else stop

    def request_stop(self) -> None:
        """Ask the loop to decelerate to rest and end (safe from a signal handler)."""
        self.stop.set()

    def run(self) -> PlaybackSummary:
        """Play; return the summary. The telemetry log is flushed and closed however the run ends."""
        try:
            return self._run()
        finally:
            self.telemetry.write()

    def _run(self) -> PlaybackSummary:
        backend, telemetry, on_tick, stop = self.backend, self.telemetry, self.on_tick, self.stop
        dt = self.options.dt
        present = backend.read().positions
        schedule = Schedule(self.motion, self.robot, present, self.options)
        safety = SafetyFilter(self.robot.joints, dt, present)
        watch = TrackingWatch(self.robot, dt, present)
        tracking_stop = False
        telemetry.begin(dt, schedule.t_start)  # the soft-start ramp stays out of the tracking figures
        ticker = Ticker(self.clock, dt)
        late_limit = LATE_FRACTION * dt
        ticks = late = missed = 0
        worst = 0.0
        overrun = OverrunWatch(dt)
        causes: dict[str, int] = {}
        counters = backend.stats()
        while True:
            tick = ticker.wait()
            missed += tick.missed
            # The counters as this tick starts, against those as the last one started: what its work ran into.
            now = backend.stats()
            if tick.missed:
                cause = missed_cause(counters, now)
                causes[cause] = causes.get(cause, 0) + tick.missed
            counters = now
            if overrun.tick(tick.number, tick.missed):
                warnings.warn(f"{overrun.describe()}: {describe_missed(causes)}", PlayerWarning, stacklevel=2)
            step = schedule.step(tick.number, safety, stop.is_set())
            if step is None:
                break
            measured = backend.read().positions
            # A stall skips animation time: the target jumps, and a limited setpoint then says why.
            safety.cause = f"after {tick.missed} missed tick(s): {cause}" if tick.missed else ""
            command = safety.apply(step.target)
            backend.send(command)
            for event in watch.update(step.t, command, measured):  # nothing on a normal tick
                warnings.warn(TrackingWarning(event), stacklevel=2)
                if event.action == "stop" and not stop.is_set():
                    tracking_stop = True
                    stop.set()
            telemetry.record(step.t, tick.lateness, command, measured, step.animation_target)
            ticks += 1
            if tick.lateness > late_limit:
                late += 1
            if tick.lateness > worst:
                worst = tick.lateness
            if on_tick is not None:
                on_tick(step.t, tick.number)
        return PlaybackSummary(
            ticks=ticks,
            late_ticks=late,
            missed_ticks=missed,
            worst_lateness_s=worst,
            stopped=schedule.stopped,
            clamps={j.name: c for j, c in zip(self.robot.joints, safety.clamp_counts, strict=True) if c},
            tracking=telemetry.tracking(),
            backend_stats=backend.stats(),
            overrun_s=overrun.overrun_s,
            missed_causes=causes,
            tracking_events=tuple(watch.events),
            tracking_stop=tracking_stop,
        )
