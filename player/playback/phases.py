"""The phases every run goes through, whatever it follows: soft start, the source, the end or a stop.

A run follows a :class:`Source` (a clip: :class:`~player.playback.schedule.ClipSource`; a live performance:
:class:`~player.puppet.live_source.LiveSource`; later a show's cues). Around it, :class:`RunPhases` adds what
every run has, in one place:

* the **ramp**, a soft start from the present pose to where the source begins, arriving with the speed the source
  starts with (negative source time, ending at the source's first time);
* the **source** phase, tick by tick, until the source ends (returns None) or the run's ``duration`` is over;
* the **end**: the last target is held until the safety filter has brought every joint to rest on it (at most
  :data:`SETTLE_MAX_S`; a clamped jump still being caught up with then becomes a stop);
* on a stop request at any point, the **stop**: each joint decelerates to rest at its limits
  (:func:`~player.playback.safety.stop_ramp`), then settles likewise.

The phases know nothing of backends: the loop (:mod:`~player.playback.loop`) asks for the next :class:`Step` and
passes the filter it sends through, whose last command is where the end and stop start from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

from player.playback.safety import SafetyFilter, ramp, stop_ramp
from player.robot import Robot

#: After the last setpoint, how long (s) the run may keep sending it while the filter brings joints to rest.
SETTLE_MAX_S = 2.0


class Step(NamedTuple):
    """What one tick aims for.

    Attributes:
        t: The source's time of the tick (s): negative during the ramp, past the end while settling or stopping.
        target: The joint setpoint (rad; m; robot order) before the safety filter.
        animation_target: The source's own pose at ``t`` when the command is compensated (lead, gravity
            feedforward), for the tracking figures; None otherwise.
        phase: ``ramp``, ``stop``, or the source's own phase names (a clip: ``animation``, ``hold``, ``home``; a
            live run: ``live``).
    """

    t: float
    target: Sequence[float]
    animation_target: Sequence[float] | None
    phase: str


class SourceStart(NamedTuple):
    """Where a source begins.

    Attributes:
        t0: The source's time at its first tick (s).
        t_step: The source's time between two ticks (s): the control period, times the playback speed.
        first: Its first target (rad; m): the ramp's goal.
        velocity: Its speed there (rad/s; m/s, per wall-clock second): the ramp arrives with it.
    """

    t0: float
    t_step: float
    first: Sequence[float]
    velocity: Sequence[float]


class Source(Protocol):
    """What a run follows (see the module docstring).

    Attributes:
        end_phase: The phase name of the end, once the source has ended (a clip: ``hold`` or ``home``).
    """

    end_phase: str

    def start(self, present: Sequence[float]) -> SourceStart:
        """Begin; ``present`` is the pose the run starts in (rad; m; within the limits)."""
        ...

    def poll(self, t: float, now: float) -> None:
        """Take what arrived since the last tick (live input); called every tick, before the target is asked.

        Args:
            t: The source time of this tick (s; negative during the ramp).
            now: The clock's time (s).
        """
        ...

    def target(self, i: int, measured: Sequence[float]) -> Step | None:
        """The ``i``-th tick of the source phase (from 0), or None when the source has ended.

        ``measured`` is what the backend read this tick (rad; m).
        """
        ...

    def live_inputs(self) -> Sequence[float | None] | None:
        """Per joint, the live input this tick (the log's ``<joint>.input``), or None for a source without any.

        Inputs are in rad (m for a slide); None for a joint without one.
        """
        ...


class RunPhases:
    """The targets of one run, tick by tick (see the module docstring).

    Args:
        source: What the run follows.
        robot: The robot (joint order, limits).
        present: The pose the robot stands in when the run starts (rad; m). A joint found outside its limits
            starts from the nearest limit (where the safety filter's first command is).
        dt: The control period (s).
        duration: End the source phase with a stop once the source's time is this far past its start (s), or
            None to follow the source to its end.
    """

    def __init__(
        self,
        source: Source,
        robot: Robot,
        present: Sequence[float],
        dt: float,
        duration: float | None = None,
    ) -> None:
        self.source = source
        self.robot = robot
        self.dt = dt
        self.duration = duration
        self.present = [min(max(q, j.lower), j.upper) for q, j in zip(present, robot.joints, strict=True)]
        begin = source.start(self.present)
        self.t_start, self._t_step = begin.t0, begin.t_step
        self.ramp = ramp(self.present, begin.first, robot.joints, dt, end_velocity=begin.velocity)[:-1]
        #: True once a stop request turned the run into a stop.
        self.stopped = False
        #: Ticks of the source phase run so far.
        self.source_ticks = 0
        #: True when the last step came from the source (not the ramp, the end or a stop).
        self.from_source = False
        self._settle_ticks = int(math.ceil(SETTLE_MAX_S / dt))
        self._tail: list[list[float]] | None = None
        self._tail_phase = ""
        self._tail_t0 = 0.0
        self._tail_k0 = 0
        self._final: Sequence[float] = []
        self._last: Step | None = None

    def time_of(self, k: int) -> float:
        """The source time of tick ``k`` outside the tails: the ramp's, or the source's nominal one."""
        return self.t_start + (k - len(self.ramp)) * self._t_step

    def step(
        self, k: int, safety: SafetyFilter, stop_requested: bool, measured: Sequence[float]
    ) -> Step | None:
        """The target of tick ``k`` (ticks count from 0; missed ticks are skipped numbers); None when done.

        Args:
            k: The tick number.
            safety: The filter the commands go through; its last command is where an end or stop starts.
            stop_requested: Turn the run into a stop (from this tick on).
            measured: What the backend read this tick (rad; m).
        """
        tail = self._tail
        # Out of time to settle on the final setpoint (a clamped jump the filter is still catching up on), or
        # the run's duration is over: stop where the filter is, at its limits, rather than end the run at speed.
        out_of_time = tail is not None and k - self._tail_k0 >= len(tail) + self._settle_ticks
        over = (
            self.duration is not None
            and tail is None
            and self.time_of(k) - self.t_start > self.duration + 1e-9
        )
        self.from_source = False
        if (stop_requested or out_of_time or over) and self._tail_phase != "stop":
            self.stopped = self.stopped or stop_requested
            joints = self.robot.joints
            stop = stop_ramp(safety.positions, safety.velocities, joints, self.dt)
            self._begin_tail(stop, "stop", k, stop[-1] if stop else list(safety.positions))
        if self._tail is not None:
            return self._tail_step(k, safety)
        n_ramp = len(self.ramp)
        if k < n_ramp:
            return self._emit(Step(self.time_of(k), self.ramp[k], None, "ramp"))
        step = self.source.target(k - n_ramp, measured)
        if step is None:
            final = list(self._last.target) if self._last is not None else list(self.present)
            self._begin_tail([], self.source.end_phase, k, final)
            return self._tail_step(k, safety)
        self.source_ticks += 1
        self.from_source = True
        return self._emit(step)

    @property
    def phase(self) -> str:
        """The phase of the last step (``ramp``, the source's own, its end, ``stop``)."""
        return "ramp" if self._last is None else self._last.phase

    def _tail_step(self, k: int, safety: SafetyFilter) -> Step | None:
        tail = self._tail
        assert tail is not None
        i = k - self._tail_k0
        if i >= len(tail):
            # Keep the final setpoint until the filter has brought every joint to rest on it.
            if i >= len(tail) + self._settle_ticks or _settled(safety, self._final):
                return None
            target: Sequence[float] = self._final
        else:
            target = tail[i]
        return self._emit(Step(self._tail_t0 + (i + 1) * self._t_step, target, None, self._tail_phase))

    def _begin_tail(self, tail: list[list[float]], phase: str, k: int, final: Sequence[float]) -> None:
        self._tail, self._tail_phase, self._tail_k0, self._final = tail, phase, k, final
        self._tail_t0 = self._last.t if self._last is not None else self.time_of(k) - self._t_step

    def _emit(self, step: Step) -> Step:
        self._last = step
        return step


def _settled(safety: SafetyFilter, goal: Sequence[float]) -> bool:
    """True when the filter's last command is on ``goal`` and at rest."""
    return all(abs(q - g) < 1e-9 for q, g in zip(safety.positions, goal, strict=True)) and all(
        abs(v) < 1e-9 for v in safety.velocities
    )
