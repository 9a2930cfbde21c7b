"""The schedule of one run: what to aim for at each tick, phase by phase, before the safety filter.

A run is four phases: a soft-start **ramp** from the present pose to the first frame (negative animation time,
ending at t = 0), the **animation** at the scheduled tick times (over every loop), the **end** (hold the last
frame, or ramp home, until the filter has brought every joint to rest on it), and, on a stop request at any
point, a bounded **stop** (each joint decelerates to rest). The schedule knows nothing of backends: the loop
asks it for the next :class:`Step` and passes the filter it sends through, whose last command is where the
end and stop phases start from.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

from player.animation import Animation
from player.errors import AnimationError, OptionError
from player.playback.motion import Motion, RobotFrame
from player.playback.options import MAX_TICKS, PlaybackOptions
from player.playback.safety import SafetyFilter, ramp, stop_ramp
from player.robot import Robot

#: After the last setpoint, how long (s) the run may keep sending it while the filter brings joints to rest.
SETTLE_MAX_S = 2.0
PHASES = ("ramp", "animation", "hold", "home", "stop")

Frame = Callable[[float], list[float]]


class Step(NamedTuple):
    """What one tick aims for.

    Attributes:
        t: Animation time of the tick (s): negative during the ramp, past the end while settling or stopping.
        target: The joint setpoint (rad, robot order) before the safety filter.
        animation_target: The animation's own pose at ``t`` when the command is compensated (lead, gravity
            feedforward), for the tracking figures; None otherwise.
        phase: One of :data:`PHASES`.
    """

    t: float
    target: Sequence[float]
    animation_target: Sequence[float] | None
    phase: str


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


class Schedule:
    """The targets of one run, tick by tick (see the module docstring for the phases).

    Args:
        motion: What to play.
        robot: The robot (joint order, limits, home).
        present: The pose the robot stands in when the run starts (rad): where the ramp starts, and what joints
            the motion does not drive hold. A joint found outside its limits starts from the nearest limit (where
            the backend brings it back to, and where the safety filter's first command is).
        options: How to play.
    """

    def __init__(
        self, motion: Motion, robot: Robot, present: Sequence[float], options: PlaybackOptions
    ) -> None:
        self.robot = robot
        self.options = options
        self.dt = options.dt
        present = [min(max(q, j.lower), j.upper) for q, j in zip(present, robot.joints, strict=True)]
        self.frame = command_sampler(motion, robot, present, options)
        compensating = options.lead_s is not None or options.gravity_feedforward
        self.animation_frame = RobotFrame(motion, robot, hold=present) if compensating else None
        self.times = loop_times(options, motion.duration)
        #: Ticks in the animation phase (``math.inf`` when looping forever).
        self.animation_ticks = _phase_ticks(len(self.times), options.loops)
        first = self.frame(self.times[0])
        # Arrive at the first frame with the speed the animation starts with (one tick's difference), so the
        # hand-over from the soft start is smooth even when the first key is not at rest.
        following = self.frame(self.times[1]) if len(self.times) > 1 else first
        start_velocity = [(b - a) / self.dt for a, b in zip(first, following, strict=True)]
        self.ramp = ramp(present, first, robot.joints, self.dt, end_velocity=start_velocity)[:-1]
        self.t_start = self.times[0]
        #: True once a stop request turned the run into a stop.
        self.stopped = False
        self._t_step = self.dt * options.speed
        self._settle_ticks = int(math.ceil(SETTLE_MAX_S / self.dt))
        self._tail: list[list[float]] | None = None
        self._tail_phase = ""
        self._tail_t0 = 0.0
        self._tail_k0 = 0
        self._final: list[float] = []
        self._last_t = self.t_start

    def step(self, k: int, safety: SafetyFilter, stop_requested: bool = False) -> Step | None:
        """The target of tick ``k`` (ticks count from 0; missed ticks are skipped numbers); None when done.

        Args:
            k: The tick number.
            safety: The filter the commands go through; its last command is where an end or stop starts.
            stop_requested: Turn the run into a stop (from this tick on).
        """
        joints = self.robot.joints
        n_ramp, n_anim = len(self.ramp), self.animation_ticks
        tail = self._tail
        # Out of time to settle on the final setpoint (a clamped jump the filter is still catching up on): stop
        # where the filter is, at its acceleration limit, rather than end the run at speed.
        out_of_time = tail is not None and k - self._tail_k0 >= len(tail) + self._settle_ticks
        if (stop_requested or out_of_time) and self._tail_phase != "stop":
            self.stopped = self.stopped or stop_requested
            tail = self._begin_tail(
                stop_ramp(safety.positions, safety.velocities, joints, self.dt), "stop", k
            )
            self._final = tail[-1] if tail else list(safety.positions)
        if tail is not None:
            i = k - self._tail_k0
            if i >= len(tail):
                # Keep the final setpoint until the filter has brought every joint to rest on it.
                if i >= len(tail) + self._settle_ticks or _settled(safety, self._final):
                    return None
                target = self._final
            else:
                target = tail[i]
            return self._emit(self._tail_t0 + (i + 1) * self._t_step, target, None, self._tail_phase)
        if k < n_ramp:
            return self._emit(self.t_start + (k - n_ramp) * self._t_step, self.ramp[k], None, "ramp")
        if k < n_ramp + n_anim:
            t = self._time_at(k - n_ramp)
            now = self.animation_frame(t) if self.animation_frame is not None else None
            return self._emit(t, self.frame(t), now, "animation")
        last_frame = self.frame(self.times[-1])
        end_pose = self.options.end_pose
        tail = self._begin_tail(
            ramp(last_frame, list(self.robot.home), joints, self.dt) if end_pose == "home" else [],
            end_pose,
            k,
        )
        self._final = tail[-1] if tail else last_frame
        if _settled(safety, self._final):
            return None
        return self._emit(self._tail_t0 + self._t_step, tail[0] if tail else self._final, None, end_pose)

    def _time_at(self, i: int) -> float:
        """The animation time of the i-th tick of the animation phase (see :func:`animation_times`)."""
        times = self.times
        if len(times) == 1:
            return times[0]
        if i < len(times):
            return times[i]
        return times[1 + (i - len(times)) % (len(times) - 1)]

    def _begin_tail(self, tail: list[list[float]], phase: str, k: int) -> list[list[float]]:
        self._tail, self._tail_phase, self._tail_t0, self._tail_k0 = tail, phase, self._last_t, k
        return tail

    def _emit(self, t: float, target: Sequence[float], now: Sequence[float] | None, phase: str) -> Step:
        self._last_t = t
        return Step(t, target, now, phase)


def _phase_ticks(per_loop: int, loops: float) -> float:
    """Ticks in the animation phase: the first loop, then ``per_loop - 1`` for each further one."""
    if math.isinf(loops):
        return math.inf
    return per_loop * int(loops) if per_loop == 1 else per_loop + (per_loop - 1) * (int(loops) - 1)


def _settled(safety: SafetyFilter, goal: Sequence[float]) -> bool:
    """True when the filter's last command is on ``goal`` and at rest."""
    return all(abs(q - g) < 1e-9 for q, g in zip(safety.positions, goal, strict=True)) and all(
        abs(v) < 1e-9 for v in safety.velocities
    )
