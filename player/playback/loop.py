"""The playback loop: clock + motion + safety + backend + telemetry.

It orchestrates and never touches bytes or physics. One run is: read the present pose; ramp smoothly to the
first frame (negative animation time, ending at t = 0); play the motion at the scheduled tick times (``--loop``
times); then hold the last frame or return home. A stop request (Ctrl-C, SIGTERM) at any point becomes a
bounded deceleration to rest. Every command passes the :class:`~player.playback.safety.SafetyFilter` just before
``Backend.send``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from player.backends.base import Backend
from player.errors import InputError
from player.playback.clock import Clock, Ticker
from player.playback.motion import Motion, RobotFrame
from player.playback.safety import SafetyFilter, ramp, stop_ramp
from player.playback.telemetry import JointTracking, Telemetry
from player.robot import Robot

END_POSES = ("hold", "home")
#: A tick is counted late when it starts more than this fraction of a period after its deadline.
LATE_FRACTION = 0.1
#: After the last setpoint, how long (s) the loop may keep sending it while the filter brings joints to rest.
SETTLE_MAX_S = 2.0
#: The lowest control rate (Hz): below it one tick's step is a jump that a servo makes at its own full speed,
#: whatever the per-tick speed limit says.
MIN_RATE_HZ = 10.0
#: The most animation ticks one run may have (about 28 hours at 100 Hz); more is a typo in --rate, --speed or
#: --loop, and would only be found out of memory or after hours of pre-flight.
MAX_TICKS = 10_000_000


@dataclass(frozen=True)
class PlaybackOptions:
    """How to play.

    Attributes:
        rate: Control rate (Hz).
        speed: Time scale: 2 plays twice as fast.
        loops: How many times to play the [start, end] span.
        start: Animation time to start from (s).
        end: Animation time to end at (s); None means the animation's duration.
        lead_s: Per-joint lead (s of wall-clock time, robot order): each joint's setpoint is sampled that much
            ahead, to cancel the servo's lag; on the animation clock that is ``lead_s * speed``. None for no lead.
        end_pose: ``hold`` (keep the last frame) or ``home`` (ramp to the robot's home pose).
        gravity_feedforward: Offset the animated joints' setpoints by the servo's gravity sag (see
            :mod:`player.kinematics.gravity`).
    """

    rate: float = 100.0
    speed: float = 1.0
    loops: int = 1
    start: float = 0.0
    end: float | None = None
    lead_s: tuple[float, ...] | None = None
    end_pose: str = "hold"
    gravity_feedforward: bool = False

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return 1.0 / self.rate

    def validate(self) -> None:
        """Raise :class:`InputError` naming the option that is out of range."""
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise InputError(f"expected a positive rate in Hz, found {self.rate}", field="--rate")
        if self.rate < MIN_RATE_HZ:
            raise InputError(
                f"expected a control rate of at least {MIN_RATE_HZ:g} Hz, found {self.rate:g}", field="--rate"
            )
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"expected a positive time scale, found {self.speed}", field="--speed")
        if self.loops < 1:
            raise InputError(f"expected at least 1 loop, found {self.loops}", field="--loop")
        if not (math.isfinite(self.start) and self.start >= 0):
            raise InputError(f"expected a time >= 0 s, found {self.start}", field="--start")
        if self.end is not None and not (math.isfinite(self.end) and self.end > self.start):
            raise InputError(
                f"expected a time after --start ({self.start} s), found {self.end}", field="--end"
            )
        if self.end_pose not in END_POSES:
            raise InputError(
                f"expected one of {', '.join(END_POSES)}, found {self.end_pose!r}", field="--end-pose"
            )


def command_sampler(
    motion: Motion, robot: Robot, hold: Sequence[float], options: PlaybackOptions
) -> Callable[[float], list[float]]:
    """The full joint vector (rad) to command at each animation time: lead and gravity feedforward applied.

    Joints the motion does not drive hold ``hold``. The pre-flight check and the playback loop use this same
    sampler, so what is checked is what is sent.
    """
    # The servo's lag is wall-clock time; the animation clock runs `speed` times as fast.
    lead = None if options.lead_s is None else [lead * options.speed for lead in options.lead_s]
    frame: Callable[[float], list[float]] = RobotFrame(motion, robot, hold=hold, lead_s=lead)
    if options.gravity_feedforward:
        from player.kinematics.gravity import GravityFeedforward, compensated

        names = robot.joint_names
        frame = compensated(frame, GravityFeedforward(robot), [names.index(n) for n in motion.joint_names])
    return frame


def animation_times(options: PlaybackOptions, duration: float) -> list[float]:
    """The animation time sampled at each tick of the animation phase, over all loops.

    Ticks are ``dt`` apart in wall time, so ``dt * speed`` apart on the animation clock; each loop runs from
    ``start`` to ``end`` inclusive (the last tick lands exactly on ``end``; a further loop continues from the
    tick after ``start``, so a cyclic animation runs through the seam at its own speed). When the span is not a whole number
    of steps, the steps of a loop are evened out to span / round(span / step), so no tick is more than half a
    step from its nominal time and the last key is still played.

    Raises:
        InputError: ``start`` is after the end of the animation, or the run would take more than
            :data:`MAX_TICKS` ticks.
    """
    if options.start > duration:
        raise InputError(
            f"expected a time within the animation (0 to {duration:g} s), found {options.start:g}",
            field="--start",
        )
    end = duration if options.end is None else min(options.end, duration)
    start = min(options.start, end)
    span = end - start
    steps = span / (options.dt * options.speed)
    ticks = (steps + 1) * options.loops
    if not ticks <= MAX_TICKS:
        raise InputError(
            f"{options.loops} loop(s) of {span:g} s at {options.rate:g} Hz and speed {options.speed:g} would take "
            f"{ticks:.3g} ticks; expected at most {MAX_TICKS:,}",
            field="--rate/--speed/--loop",
        )
    n = max(1, round(steps)) if span > 0 else 0
    one_loop = [start + span * k / n for k in range(n)] + [end]
    # Each further loop starts one step after its start: the tick on ``end`` is also where a cyclic animation
    # (last frame = first) begins again, and sending it twice would stall the motion for a tick at the seam.
    return one_loop + one_loop[1:] * (options.loops - 1) if n else one_loop * options.loops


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
    """

    ticks: int
    late_ticks: int
    missed_ticks: int
    worst_lateness_s: float
    stopped: bool
    clamps: dict[str, int]
    tracking: list[JointTracking]
    backend_stats: dict[str, float] = field(default_factory=dict)


class Playback:
    """Plays one motion on one backend.

    Args:
        motion: What to play.
        robot: The robot (joint order, limits, home).
        backend: Where the commands go; must be open.
        clock: Time source (:class:`~player.playback.clock.MonotonicClock` in real time, a fake clock for ``--fast``).
        options: How to play.
        telemetry: Collects the per-tick log; one is created when None.
        on_tick: Called after every tick with (animation time, tick index); for status lines.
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
    ) -> None:
        options.validate()
        self.motion = motion
        self.robot = robot
        self.backend = backend
        self.clock = clock
        self.options = options
        self.telemetry = telemetry if telemetry is not None else Telemetry(robot.joint_names)
        self.on_tick = on_tick
        self._stop_requested = False

    def request_stop(self) -> None:
        """Ask the loop to decelerate to rest and end (safe from a signal handler)."""
        self._stop_requested = True

    def run(self) -> PlaybackSummary:
        """Play; return the summary. The telemetry log is written however the run ends."""
        try:
            return self._run()
        finally:
            self.telemetry.write()

    def _run(self) -> PlaybackSummary:
        robot, opts, backend, telemetry = self.robot, self.options, self.backend, self.telemetry
        joints = robot.joints
        dt = opts.dt
        present = list(backend.read().positions)
        frame = command_sampler(self.motion, robot, present, opts)
        compensating = opts.lead_s is not None or opts.gravity_feedforward
        target_frame = RobotFrame(self.motion, robot, hold=present) if compensating else None
        times = animation_times(opts, self.motion.duration)
        first = frame(times[0])
        # Arrive at the first frame with the speed the animation starts with (one tick's difference), so the
        # hand-over from the soft start is smooth even when the first key is not at rest.
        following = frame(times[1]) if len(times) > 1 else first
        start_velocity = [(b - a) / dt for a, b in zip(first, following, strict=True)]
        ramp_points = ramp(present, first, joints, dt, end_velocity=start_velocity)[:-1]
        n_ramp = len(ramp_points)
        n_anim = len(times)
        t_step = dt * opts.speed
        t_start = times[0]
        safety = SafetyFilter(joints, dt, present)
        ticker = Ticker(self.clock, dt)
        tail: list[list[float]] | None = None
        tail_kind = ""
        tail_t0 = 0.0
        tail_k0 = 0
        final: list[float] = []
        settle_ticks = int(math.ceil(SETTLE_MAX_S / dt))
        late_limit = LATE_FRACTION * dt
        ticks = late = missed = 0
        worst = 0.0
        stopped = False
        last_t = t_start
        while True:
            tick = ticker.wait()
            k = tick.number
            missed += tick.missed
            # Out of time to settle on the final setpoint (a clamped jump the filter is still catching up on):
            # stop where the filter is, at its acceleration limit, rather than end the run at speed.
            out_of_time = tail is not None and k - tail_k0 >= len(tail) + settle_ticks
            if (self._stop_requested or out_of_time) and tail_kind != "stop":
                stopped = stopped or self._stop_requested
                tail = stop_ramp(safety.positions, safety.velocities, joints, dt)
                tail_kind, tail_t0, tail_k0 = "stop", last_t, k
                final = tail[-1] if tail else list(safety.positions)
            target_now: Sequence[float] | None = None
            if tail is not None:
                i = k - tail_k0
                if i >= len(tail):
                    # Keep the final setpoint until the filter has brought every joint to rest on it.
                    if i >= len(tail) + settle_ticks or _settled(safety, final):
                        break
                    target = final
                else:
                    target = tail[i]
                t = tail_t0 + (i + 1) * t_step
            elif k < n_ramp:
                target = ramp_points[k]
                t = t_start + (k - n_ramp) * t_step
            elif k < n_ramp + n_anim:
                t = times[k - n_ramp]
                target = frame(t)
                if target_frame is not None:
                    target_now = target_frame(t)
            else:
                last_frame = frame(times[-1])
                if opts.end_pose == "home":
                    tail = ramp(last_frame, list(robot.home), joints, dt)
                else:
                    tail = []
                final = tail[-1] if tail else last_frame
                tail_kind, tail_t0, tail_k0 = opts.end_pose, last_t, k
                if _settled(safety, final):
                    break
                target = tail[0] if tail else final
                t = tail_t0 + t_step
            measured = backend.read().positions
            command = safety.apply(target)
            backend.send(command)
            telemetry.record(t, tick.lateness, command, measured, target_now)
            last_t = t
            ticks += 1
            if tick.lateness > late_limit:
                late += 1
            if tick.lateness > worst:
                worst = tick.lateness
            if self.on_tick is not None:
                self.on_tick(t, k)
        return PlaybackSummary(
            ticks=ticks,
            late_ticks=late,
            missed_ticks=missed,
            worst_lateness_s=worst,
            stopped=stopped,
            clamps={j.name: c for j, c in zip(joints, safety.clamp_counts, strict=True) if c},
            tracking=telemetry.tracking(dt, start=t_start),
            backend_stats=backend.stats(),
        )


def _settled(safety: SafetyFilter, goal: Sequence[float]) -> bool:
    """True when the filter's last command is on ``goal`` and at rest."""
    return all(abs(q - g) < 1e-9 for q, g in zip(safety.positions, goal, strict=True)) and all(
        abs(v) < 1e-9 for v in safety.velocities
    )
