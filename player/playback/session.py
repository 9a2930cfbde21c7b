"""Playing from a script: :func:`plan` decides everything before anything moves, :func:`play` runs it.

The command line's ``play``, ``check`` and ``demo`` are thin callers of these, so a script gets the same checks
and the same motion::

    animation = load_animation("wave.yaml")
    robot = load_robot()
    the_plan = plan(animation, robot, PlaybackOptions(rate=100))
    with open_backend(robot, "sim") as backend:  # from player.backends
        summary = play(the_plan, backend, clock=FakeClock())
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from player.animation import Animation
from player.backends.base import Backend
from player.errors import LimitViolationError, PlayerWarning
from player.playback.clock import Clock, MonotonicClock
from player.playback.loop import Playback, PlaybackSummary
from player.playback.motion import Motion, build_motion
from player.playback.options import PlaybackOptions
from player.playback.safety import MovingEnd, Violation, moving_at_end, preflight
from player.playback.schedule import animation_times, check_length, command_sampler
from player.playback.telemetry import Telemetry
from player.robot import Robot

if TYPE_CHECKING:
    from player.kinematics.ik_report import IKReport

__all__ = ["Plan", "ik_rate", "plan", "play"]

#: Told (samples solved since the last call, samples in all) while pose tracks are solved.
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class Plan:
    """Everything decided before anything moves.

    Attributes:
        animation: What is played.
        robot: What plays it.
        motion: The animation made playable (pose tracks compiled by IK at the control rate).
        options: How it is played.
        violations: Every limit violation the pre-flight check found, at the control rate.
        ik_report: Unreachable targets and branch flips while compiling pose tracks (None without pose tracks).
        moving_at_end: Joints still moving at the last tick (stopped at their acceleration limit).
    """

    animation: Animation
    robot: Robot
    motion: Motion
    options: PlaybackOptions
    violations: tuple[Violation, ...]
    ik_report: IKReport | None
    moving_at_end: tuple[MovingEnd, ...]

    @property
    def ik_problems(self) -> tuple[str, ...]:
        """The IK report's lines (empty when pose tracks solved cleanly or there are none)."""
        return () if self.ik_report is None else tuple(self.ik_report.lines())

    @property
    def clean(self) -> bool:
        """True when pre-flight found no violation and IK no problem."""
        return not self.violations and not self.ik_problems

    def raise_if_unsafe(self, clamp: bool = False) -> None:
        """Refuse a plan that breaks limits or could not be solved, unless ``clamp`` (then warn).

        Raises:
            LimitViolationError: Naming the count of each and the first problem.
        """
        if self.clean:
            return
        counts = f"{len(self.violations)} limit violation(s), {len(self.ik_problems)} IK problem(s)"
        if clamp:
            import warnings

            warnings.warn(
                f"{counts}: playing anyway with clamping (setpoints are limited before they are sent)",
                PlayerWarning,
                stacklevel=2,
            )
            return
        first = self.violations[0].describe() if self.violations else self.ik_problems[0]
        raise LimitViolationError(
            f"{self.animation.source}: refusing to play: {counts}; first: {first}", tuple(self.violations)
        )


def ik_rate(animation: Animation, options: PlaybackOptions) -> float:
    """The rate (Hz) pose tracks are solved at: one row per tick on the animation clock, ending on its end.

    Ticks are ``dt * speed`` apart on the animation clock; the rate is evened out to a whole number of rows over
    the animation, so that the last row lands on its end (a table stopping short never reaches the last pose).
    """
    rate = options.rate / options.speed
    if animation.duration > 0:
        rate = max(1, round(animation.duration * rate)) / animation.duration
    return rate


def plan(
    animation: Animation,
    robot: Robot,
    options: PlaybackOptions | None = None,
    progress: Progress | None = None,
) -> Plan:
    """Make ``animation`` playable on ``robot`` and check all of it against the limits, at the control rate.

    Args:
        animation: The animation (see :func:`player.load_animation`).
        robot: The robot (see :func:`player.load_robot`).
        options: How to play (defaults: 100 Hz, speed 1, once).
        progress: Told ``(solved, total)`` pose samples now and then while pose tracks are solved.

    Raises:
        OptionError: An option is out of range (a ``ValueError``; its ``field`` names the parameter).
        UnknownNameError: A track names a joint or site the robot does not have.
        RobotConfigError: The robot's model does not load, or lacks a joint or actuator the robot file names.
        PlayerError: Other bad input (the animation and the robot do not fit together).
    """
    options = PlaybackOptions() if options is None else options
    options.validate()
    options = options.for_robot(robot)  # lead "auto": each joint's measured lag
    from player.kinematics.robot_model import check_robot_model

    check_robot_model(robot)  # joints, actuators, meshes: what the sim and IK will need, whatever plays it
    check_length(animation, options.rate / options.speed)  # a typo in a key time, named as such
    # A bad start or a run too long fails before any IK. One loop and its seam with the next are every step a
    # run sends, however many loops it plays (forever included).
    times = animation_times(options, animation.duration, loops=2 if options.loops > 1 else 1)
    rate = ik_rate(animation, options)
    total = len(animation.poses) * (round(animation.duration * rate) + 1)
    solved = None if progress is None else (lambda n: progress(n, total))
    built = build_motion(animation, robot, rate, solved)
    frame = command_sampler(built.motion, robot, robot.home, options)
    violations = preflight(frame, robot.joints, times, options.dt)
    moving = moving_at_end(frame, robot.joints, times, options.dt)
    return Plan(animation, robot, built.motion, options, tuple(violations), built.ik_report, tuple(moving))


def play(
    plan: Plan,
    backend: Backend,
    *,
    clock: Clock | None = None,
    telemetry: Telemetry | None = None,
    on_tick: Callable[[float, int], None] | None = None,
    clamp: bool = False,
    stop: threading.Event | None = None,
) -> PlaybackSummary:
    """Play a plan on an open backend: soft start, the motion, then hold (or home); a stop request stops smoothly.

    The backend's tick period is set to the plan's control period first.

    Args:
        plan: From :func:`plan`.
        backend: An open backend (see :func:`player.backends.open_backend`), for the same robot.
        clock: The time source; the wall clock (:class:`MonotonicClock`) by default, a
            :class:`~player.playback.clock.FakeClock` to run a simulator as fast as it goes.
        telemetry: Collects the per-tick log; a fresh one when None.
        on_tick: Called after every tick with (animation time, tick number).
        clamp: Play a plan with violations anyway (setpoints are limited before they are sent); say so to
            people first (:meth:`Plan.raise_if_unsafe` with ``clamp=True`` warns).
        stop: Set it (from another thread or a signal handler) to bring the run to a smooth stop.

    Raises:
        LimitViolationError: The plan is unsafe and ``clamp`` is False; nothing moved.
        ValueError: The backend drives other joints than the plan's robot.
    """
    if tuple(backend.joint_names) != plan.robot.joint_names:
        raise ValueError(
            f"the backend drives {', '.join(backend.joint_names)}; the plan is for {', '.join(plan.robot.joint_names)}"
        )
    if not (clamp or plan.clean):
        plan.raise_if_unsafe()
    backend.set_tick_period(plan.options.dt)
    playback = Playback(
        plan.motion,
        plan.robot,
        backend,
        MonotonicClock() if clock is None else clock,
        plan.options,
        telemetry,
        on_tick=on_tick,
        stop=stop,
    )
    return playback.run()
