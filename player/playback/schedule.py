"""A clip as a run's source: the animation at its scheduled tick times, then its end, before the safety filter.

:class:`ClipSource` gives the **animation** phase (the animation at the scheduled tick times, over every loop) and
its end (``hold`` the last frame, or ramp ``home``). The phases every run has around it (the soft-start ramp, the
settling at the end, a stop request's bounded stop) are :class:`~player.playback.phases.RunPhases`';
:class:`Schedule` is the two together. The times (:func:`loop_times`, :func:`animation_times`) and the sampler
(:func:`command_sampler`) are shared with the pre-flight check, so that what is checked is what is sent.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from player.animation import Animation
from player.errors import AnimationError, OptionError
from player.playback.motion import Motion, RobotFrame
from player.playback.options import MAX_TICKS, PlaybackOptions
from player.playback.phases import RunPhases, SourceStart, Step
from player.playback.safety import SafetyFilter, ramp
from player.robot import Robot

Frame = Callable[[float], list[float]]


def command_sampler(motion: Motion, robot: Robot, hold: Sequence[float], options: PlaybackOptions) -> Frame:
    """The full joint vector (rad) to command at each animation time: lead and gravity feedforward applied.

    Joints the motion does not drive hold ``hold``. The pre-flight check and the playback loop use this same
    sampler, so what is checked is what is sent.
    """
    # The servo's lag is wall-clock time; the animation clock runs `speed` times as fast.
    lead = None if options.lead_s is None else [lead * options.speed for lead in options.lead_s]
    frame: Frame = RobotFrame(motion, robot, hold=hold, lead_s=lead)
    if options.gravity_feedforward:
        from player.kinematics.gravity import GravityFeedforward, compensated

        names = robot.joint_names
        frame = compensated(frame, GravityFeedforward(robot), [names.index(n) for n in motion.joint_names])
    return frame


def check_length(animation: Animation, rate: float) -> None:
    """Refuse an animation too long to sample at ``rate`` (more than MAX_TICKS samples), naming its last key.

    A key time typed with a few zeros too many (``t: 100000000``) is the usual cause; the message says which key.

    Raises:
        AnimationError: Naming the file and the key that ends the animation.
    """
    samples = animation.duration * rate
    if samples <= MAX_TICKS:
        return
    ends = [
        (track.end, f"tracks.{name}.keys[{len(track.curve.keys) - 1}].t")
        for name, track in animation.tracks.items()
    ]
    ends += [
        (pose.end, f"poses.{site}.keys[{len(pose.times) - 1}].t") for site, pose in animation.poses.items()
    ]
    end, field = max(ends)
    raise AnimationError(
        f"the last key, at {end:g} s, makes the animation {samples:.3g} samples long at {rate:g} Hz; expected at "
        f"most {MAX_TICKS:,} (is the key time a typo?)",
        source=animation.source,
        field=field,
    )


def loop_times(options: PlaybackOptions, duration: float) -> list[float]:
    """The animation time sampled at each tick of one loop: ``start`` to ``end`` inclusive.

    Ticks are ``dt`` apart in wall time, so ``dt * speed`` apart on the animation clock, and the last tick lands
    exactly on ``end``. When the span is not a whole number of steps, the steps are evened out to
    span / round(span / step), so no tick is more than half a step from its nominal time and the last key is still
    played. A further loop continues from the tick after ``start`` (see :func:`animation_times`).

    Raises:
        OptionError: ``start`` is after the end of the animation, or the run would take more than
            :data:`~player.playback.options.MAX_TICKS` ticks (a loop that long, or that many finite loops).
    """
    if options.start > duration:
        raise OptionError(
            f"expected a time within the animation (0 to {duration:g} s), found {options.start:g}",
            field="start",
        )
    end = duration if options.end is None else min(options.end, duration)
    start = min(options.start, end)
    span = end - start
    steps = span / (options.dt * options.speed)
    ticks = (steps + 1) * (1 if math.isinf(options.loops) else options.loops)
    if not ticks <= MAX_TICKS:
        raise OptionError(
            f"{options.loops} loop(s) of {span:g} s at {options.rate:g} Hz and speed {options.speed:g} would take "
            f"{ticks:.3g} ticks; expected at most {MAX_TICKS:,}",
            field="rate/speed/loops",
        )
    n = max(1, round(steps)) if span > 0 else 0
    return [start + span * k / n for k in range(n)] + [end]


def animation_times(options: PlaybackOptions, duration: float, loops: int | None = None) -> list[float]:
    """The animation time sampled at each tick of the animation phase, over ``loops`` loops (default: all).

    Each further loop starts one step after its start: the tick on ``end`` is also where a cyclic animation (last
    frame = first) begins again, and sending it twice would stall the motion for a tick at the seam. A run that
    loops forever has no finite list: give ``loops`` (two loops cover every tick-to-tick step, the seam included).

    Raises:
        OptionError: As :func:`loop_times`; or ``loops`` is None for a run that loops forever.
    """
    one_loop = loop_times(options, duration)
    count = options.loops if loops is None else loops
    if math.isinf(count):
        raise OptionError(
            "a run that loops forever has no finite list of times; expected a loop count", field="loops"
        )
    count = int(count)
    if len(one_loop) == 1:
        return one_loop * count
    return one_loop + one_loop[1:] * (count - 1)


class ClipSource:
    """A clip as a run's source: the animation at its scheduled tick times, then its end (see the module docstring).

    Args:
        motion: What to play.
        robot: The robot (joint order, limits, home).
        options: How to play.
    """

    def __init__(self, motion: Motion, robot: Robot, options: PlaybackOptions) -> None:
        self.motion, self.robot, self.options = motion, robot, options
        self.dt = options.dt
        self.end_phase = options.end_pose
        self.times = loop_times(options, motion.duration)
        #: Ticks in the animation phase (``math.inf`` when looping forever).
        self.animation_ticks = _phase_ticks(len(self.times), options.loops)
        self._t_step = self.dt * options.speed
        self._home: list[list[float]] | None = None
        self.frame: Frame = lambda t: []
        self.animation_frame: Frame | None = None

    def start(self, present: Sequence[float]) -> SourceStart:
        """Sample from here on; joints the motion does not drive hold ``present``."""
        options = self.options
        self.frame = command_sampler(self.motion, self.robot, present, options)
        compensating = options.lead_s is not None or options.gravity_feedforward
        self.animation_frame = RobotFrame(self.motion, self.robot, hold=present) if compensating else None
        first = self.frame(self.times[0])
        # Arrive at the first frame with the speed the animation starts with (one tick's difference), so the
        # hand-over from the soft start is smooth even when the first key is not at rest.
        following = self.frame(self.times[1]) if len(self.times) > 1 else first
        velocity = [(b - a) / self.dt for a, b in zip(first, following, strict=True)]
        return SourceStart(self.times[0], self._t_step, first, velocity)

    def poll(self, t: float, now: float) -> None:
        """A clip takes no input."""

    def live_inputs(self) -> None:
        """A clip has no live input."""

    def target(self, i: int, measured: Sequence[float]) -> Step | None:
        """The animation's ``i``-th tick, then (``end_pose: home``) the ramp home; None after."""
        if i < self.animation_ticks:
            t = self._time_at(i)
            now = self.animation_frame(t) if self.animation_frame is not None else None
            return Step(t, self.frame(t), now, "animation")
        if self.end_phase != "home":
            return None
        if self._home is None:
            self._home = ramp(self.frame(self.times[-1]), list(self.robot.home), self.robot.joints, self.dt)
        j = int(i - self.animation_ticks)
        if j >= len(self._home):
            return None
        return Step(self.times[-1] + (j + 1) * self._t_step, self._home[j], None, "home")

    def _time_at(self, i: int) -> float:
        """The animation time of the i-th tick of the animation phase (see :func:`animation_times`)."""
        times = self.times
        if len(times) == 1:
            return times[0]
        if i < len(times):
            return times[i]
        return times[1 + (i - len(times)) % (len(times) - 1)]


class Schedule(RunPhases):
    """A clip's whole run, tick by tick: :class:`ClipSource` inside the phases every run has.

    Args:
        motion: What to play.
        robot: The robot (joint order, limits, home).
        present: The pose the robot stands in when the run starts (rad): where the ramp starts, and what joints
            the motion does not drive hold (see :class:`~player.playback.phases.RunPhases`).
        options: How to play.
    """

    def __init__(
        self, motion: Motion, robot: Robot, present: Sequence[float], options: PlaybackOptions
    ) -> None:
        self.clip = ClipSource(motion, robot, options)
        super().__init__(self.clip, robot, present, options.dt)
        self.times = self.clip.times

    def step(
        self,
        k: int,
        safety: SafetyFilter,
        stop_requested: bool = False,
        measured: Sequence[float] = (),
    ) -> Step | None:
        """The target of tick ``k``; None when done (see :meth:`RunPhases.step`)."""
        return super().step(k, safety, stop_requested, measured)


def _phase_ticks(per_loop: int, loops: float) -> float:
    """Ticks in the animation phase: the first loop, then ``per_loop - 1`` for each further one."""
    if math.isinf(loops):
        return math.inf
    return per_loop * int(loops) if per_loop == 1 else per_loop + (per_loop - 1) * (int(loops) - 1)
