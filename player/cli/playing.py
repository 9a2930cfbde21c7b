"""What `play`, `check` and `demo` share: their options, turning them into a prepared run, and the summary."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import shlex
import sys
import time
import warnings
from pathlib import Path

from player.cli import check_output, ik_progress
from player.errors import InputError, LimitViolationError, PlayerWarning
from player.playback.loop import LATE_TICKS, PlaybackSummary, describe_missed
from player.playback.options import END_POSES, PlaybackOptions
from player.playback.session import Plan, plan
from player.robot import TRACKING_POLICIES, Robot, load_robot


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--robot``."""
    parser.add_argument(
        "--robot",
        metavar="FILE",
        help="robot description (YAML); default: the shipped simulated arm, sim_arm (`player list`)",
    )


def add_timing_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options that decide which setpoints are produced (shared by play, check and demo)."""
    add_robot_argument(parser)
    parser.add_argument(
        "--rate", type=float, default=100.0, metavar="HZ", help="control rate in Hz (default: %(default)s)"
    )
    parser.add_argument(
        "--speed", type=float, default=1.0, help="time scale: 2 plays twice as fast (default: %(default)s)"
    )
    parser.add_argument(
        "--loop",
        type=_loops,
        default=1,
        metavar="N|forever",
        help="play N times, or forever (until Ctrl-C: an installation's show); memory stays constant (default: 1)",
    )
    parser.add_argument(
        "--start", type=float, default=0.0, metavar="S", help="start at this animation time, s (default: 0)"
    )
    parser.add_argument(
        "--end",
        type=float,
        default=None,
        metavar="S",
        help="end at this animation time, s (default: the end)",
    )
    parser.add_argument(
        "--lead",
        default=None,
        metavar="auto|SECONDS",
        help="send each setpoint this far ahead of its time to cancel servo lag; auto uses each joint's lag_s "
        "from the robot file (default: no lead)",
    )
    parser.add_argument(
        "--gravity-feedforward",
        action="store_true",
        help="offset the animated joints by the sag a position servo shows under the arm's weight (g(q)/kp from "
        "the robot's MJCF model); with --lead auto the measured motion lines up with the animation in time and place",
    )


def _loops(text: str) -> float:
    """``--loop``: a whole number, or ``forever``."""
    if text.strip().lower() in ("forever", "inf"):
        return math.inf
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number or forever, found {text!r}") from None


def add_play_arguments(parser: argparse.ArgumentParser, *, backend_choice: bool = True) -> None:
    """Add the options of a run that moves something."""
    if backend_choice:
        parser.add_argument(
            "--backend",
            default="sim",
            choices=("sim", "dynamixel"),
            help="where setpoints go: the simulated arm (default) or Dynamixel servos",
        )
        parser.add_argument(
            "--port", help="serial port for --backend dynamixel (default: from the robot file)"
        )
        parser.add_argument(
            "--baud", type=int, help="baud rate for --backend dynamixel (default: from the robot file)"
        )
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--realtime", dest="fast", action="store_false", help="run on the wall clock (default)")
    pace.add_argument(
        "--fast", dest="fast", action="store_true", help="sim only: run as fast as possible, never sleep"
    )
    parser.set_defaults(fast=False)
    parser.add_argument(
        "--log",
        metavar="FILE.csv",
        help="write one row per tick: t, lateness_s, <joint>.command/.measured (rad)",
    )
    parser.add_argument(
        "--clamp",
        action="store_true",
        help="play even if the pre-flight check finds limit violations (they are clamped)",
    )
    parser.add_argument(
        "--end-pose",
        choices=END_POSES,
        default="hold",
        help="after the last frame: hold it (default) or ramp home",
    )
    parser.add_argument(
        "--view", action="store_true", help="sim only: open MuJoCo's interactive viewer (needs a display)"
    )
    parser.add_argument(
        "--on-tracking-error",
        choices=TRACKING_POLICIES,
        default=None,
        help="a joint that stays further from its command than its tracking_tolerance for tracking_time_ms: warn "
        "and go on, or stop smoothly and exit 1 (default: the robot file's on_tracking_error, else warn)",
    )
    add_rt_priority_argument(parser)
    parser.add_argument("--quiet", action="store_true", help="no live status line and no summary")


def add_rt_priority_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--rt-priority`` (see :func:`set_realtime_priority`)."""
    parser.add_argument(
        "--rt-priority",
        type=int,
        metavar="N",
        default=None,
        help="opt-in real-time scheduling (SCHED_FIFO priority N, 1-99; needs root or CAP_SYS_NICE): lower "
        "timing jitter when the machine is busy",
    )


def prepare(args: argparse.Namespace, animation_path: str) -> Plan:
    """Load the robot and the animation, and plan the run (pose tracks solved, pre-flight checked)."""
    from player.animation import load_animation

    robot = load_robot(args.robot)
    if getattr(args, "on_tracking_error", None) is not None:  # the flag overrides the robot file
        robot = dataclasses.replace(robot, on_tracking_error=args.on_tracking_error)
    animation = load_animation(animation_path)
    options = PlaybackOptions(
        rate=args.rate,
        speed=args.speed,
        loops=args.loop,
        start=args.start,
        end=args.end,
        lead=args.lead,
        end_pose=getattr(args, "end_pose", "hold"),
        gravity_feedforward=args.gravity_feedforward,
    )
    if args.lead == "auto" and robot.uncalibrated:  # the library's refusal, with the command that fixes it
        raise InputError(
            f"robot {robot.name} is not calibrated: no lag_s for {', '.join(robot.uncalibrated)} in "
            f"{robot.source}; run `player calibrate --robot {robot.source}` to measure and write them (or add "
            "each joint's lag_s, in seconds, by hand, or give --lead SECONDS)",
            field="--lead",
        )
    with ik_progress() as progress:
        return plan(animation, robot, options, progress)


def check_command(args: argparse.Namespace, animation_path: str) -> str:
    """The `player check` command line that reports on exactly what this run would send."""
    words = ["player", "check", animation_path]
    if args.robot:
        words += ["--robot", args.robot]
    defaults = {"rate": 100.0, "speed": 1.0, "loop": 1, "start": 0.0, "end": None, "lead": None}
    for name, default in defaults.items():
        value = getattr(args, name)
        if value != default:
            shown = (
                "forever" if value == math.inf else f"{value:g}" if isinstance(value, float) else str(value)
            )
            words += [f"--{name}", shown]
    if args.gravity_feedforward:
        words.append("--gravity-feedforward")
    if getattr(args, "backend", "sim") == "dynamixel":
        words += ["--backend", "dynamixel"]
        if getattr(args, "baud", None):
            words += ["--baud", str(args.baud)]
    return " ".join(shlex.quote(w) for w in words)


def set_realtime_priority(priority: int | None) -> None:
    """Switch this process to SCHED_FIFO (opt-in); warn and carry on where that is not allowed."""
    if priority is None:
        return
    if not 1 <= priority <= 99:
        raise InputError(f"expected a priority from 1 to 99, found {priority}", field="--rt-priority")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, AttributeError) as exc:
        warnings.warn(
            f"--rt-priority {priority} not applied ({exc}); running with normal scheduling",
            PlayerWarning,
            stacklevel=2,
        )


class StatusLine:
    """A live one-line status on stderr (only on a terminal), refreshed at most 10 times a second."""

    def __init__(self, duration: float, enabled: bool) -> None:
        self.duration = duration
        self.enabled = enabled and sys.stderr.isatty()
        self._next = 0.0
        self.late = 0

    def __call__(self, t: float, k: int) -> None:
        """Update the line for animation time ``t``."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + 0.1
        width = 30
        frac = min(max(t / self.duration, 0.0), 1.0) if self.duration > 0 else 1.0
        bar = "#" * int(frac * width)
        phase = "ramp to start" if t < 0 else "playing" if t <= self.duration else "finishing"
        sys.stderr.write(f"\r[{bar:<{width}}] t = {t:6.2f} / {self.duration:.2f} s  {phase:<13}")
        sys.stderr.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def print_summary(
    summary: PlaybackSummary,
    log: str | None,
    lead: bool,
    robot: Robot | None = None,
    log_failure: str | None = None,
) -> None:
    """Print the end-of-run summary for people: each joint in its own unit (deg, or mm for a slide), ms.

    ``log_failure`` is why the log stopped being written mid-run (it then holds only the rows before).
    """
    out = sys.stdout
    state = (
        "stopped early by the tracking watch (safe stop)"
        if summary.tracking_stop
        else "stopped early (safe stop)"
        if summary.stopped
        else "finished"
    )
    print(
        f"{state}: {summary.ticks} ticks, {summary.late_ticks} late, {summary.missed_ticks} missed, "
        f"worst lateness {summary.worst_lateness_s * 1e3:.3f} ms",
        file=out,
    )
    if summary.missed_causes:
        print(f"missed ticks: {describe_missed(summary.missed_causes)}", file=out)
    name_width = max([13, *(len(tr.name) for tr in summary.tracking)]) + 1  # a long joint name stays readable
    header = f"{'joint':<{name_width}}{'unit':<6}{'rms err':>10}{'max err':>10}{'lag ms':>9}"  # measured vs command
    if lead:
        header += f"{'rms vs anim':>13}"
    print(header, file=out)
    for tr in summary.tracking:
        unit, per_unit = _display_unit(robot, tr.name)
        line = (
            f"{tr.name:<{name_width}}{unit:<6}{tr.rms_error / per_unit:>10.3f}{tr.max_error / per_unit:>10.3f}"
            + (f"{tr.lag_s * 1e3:>9.1f}" if tr.lag_measured else f"{'not measured':>13}")
        )
        if lead and tr.rms_error_vs_target is not None:
            line += f"{tr.rms_error_vs_target / per_unit:>13.3f}"
        print(line, file=out)
    if summary.clamps:
        print(
            "limited by the safety filter: "
            + ", ".join(f"{k} ({v} ticks)" for k, v in summary.clamps.items()),
            file=out,
        )
    for event in summary.tracking_events:
        print(event.describe(), file=out)
    if summary.backend_stats:
        print("backend: " + ", ".join(f"{k} {v:g}" for k, v in summary.backend_stats.items()), file=out)
    if log and log_failure is not None:
        print(f"log INCOMPLETE: {Path(log)} holds the rows before the write failed ({log_failure})", file=out)
    elif log:
        print(f"log written to {Path(log)}", file=out)


def _display_unit(robot: Robot | None, joint: str) -> tuple[str, float]:
    """A joint's unit for people and the SI amount in one of it (degrees for a hinge in radians: errors are small)."""
    if robot is not None and joint in robot.joint_names:
        return robot.joint(joint).readable
    return "deg", math.pi / 180.0


def check_bus(robot: Robot, rate: float, baud: int | None) -> None:
    """Refuse what a Dynamixel bus refuses before its port is touched (`play` and `check` alike).

    That is a joint without a servo, a servo mapping whose limits fall outside the servo's range, and a control
    rate the wire cannot carry.

    Raises:
        RobotConfigError: The robot file's servos cannot drive these joints (naming the joint and field).
        OptionError: The rate does not fit on the bus at this baud (field ``rate``).
    """
    from player.backends.dynamixel import DynamixelBackend

    DynamixelBackend(robot, baud=baud, dt=1.0 / rate)  # validates, the wire's rate too; opens nothing


def run_playback(
    args: argparse.Namespace, the_plan: Plan, animation_path: str, announce: str | None = None
) -> int:
    """Refuse unsafe motion, open the backend, play with signals turned into smooth stops, print the summary.

    ``announce`` is printed once the backend is open (so a refusal, or a viewer without a display, comes first).
    """
    from player.backends.registry import open_backend
    from player.playback.clock import FakeClock, MonotonicClock
    from player.playback.session import play
    from player.playback.telemetry import Telemetry
    from player.signals import smooth_stop

    backend_name = _check_run(args, the_plan, animation_path)
    port, baud = (
        (None, None) if backend_name == "sim" else (getattr(args, "port", None), getattr(args, "baud", None))
    )
    options: dict[str, object] = {"dt": the_plan.options.dt}
    if backend_name == "sim":
        options["view"] = args.view
    if backend_name == "dynamixel":
        check_bus(the_plan.robot, the_plan.options.rate, baud)
    clock = FakeClock() if args.fast else MonotonicClock()
    try:
        telemetry = Telemetry(the_plan.robot.joint_names, args.log)  # opened now: before anything moves
    except InputError as exc:
        raise exc.with_field("--log") from None
    status = StatusLine(the_plan.motion.duration, enabled=not args.quiet and not args.fast)
    with open_backend(the_plan.robot, backend_name, port, baud, **options) as backend:
        if announce:
            print(announce, flush=True)
        if not args.fast:
            set_realtime_priority(args.rt_priority)
        with smooth_stop() as stop:
            try:
                summary = play(
                    the_plan, backend, clock=clock, telemetry=telemetry, on_tick=status, clamp=True, stop=stop
                )
            finally:
                status.close()
    if not args.quiet:
        compensating = the_plan.options.lead_s is not None or the_plan.options.gravity_feedforward
        print_summary(
            summary, args.log, lead=compensating, robot=the_plan.robot, log_failure=telemetry.log_failure
        )
    return _exit_code(args, the_plan, summary, stop.signals, telemetry.log_failure)


def _check_run(args: argparse.Namespace, the_plan: Plan, animation_path: str) -> str:
    """Everything refused before the backend opens (unsafe motion, flags that do not fit); the backend's name."""
    try:
        the_plan.raise_if_unsafe(args.clamp)
    except LimitViolationError as exc:
        raise LimitViolationError(
            f"{exc}. Run `{check_command(args, animation_path)}` for the list, or pass --clamp",
            exc.violations,
        ) from None
    if args.rt_priority is not None and not 1 <= args.rt_priority <= 99:  # with --fast too: bad input is bad
        raise InputError(f"expected a priority from 1 to 99, found {args.rt_priority}", field="--rt-priority")
    robot = the_plan.robot
    check_output(args.log, "--log", reads=[animation_path, robot.source, robot.model_path], stream=True)
    for moving in the_plan.moving_at_end:
        warnings.warn(f"{animation_path}: {moving.describe()}", PlayerWarning, stacklevel=3)
    backend_name: str = getattr(args, "backend", "sim")
    if args.fast and backend_name != "sim":
        raise InputError(
            "--fast runs only on the simulated arm; real servos need the wall clock", field="--fast"
        )
    if args.view and backend_name != "sim":
        raise InputError("--view shows the simulated arm only", field="--view")
    for flag in ("port", "baud"):
        if backend_name == "sim" and getattr(args, flag, None) is not None:
            raise InputError(
                f"--{flag} is for --backend dynamixel; the simulated arm has no serial port",
                field=f"--{flag}",
            )
    return backend_name


def _exit_code(
    args: argparse.Namespace,
    the_plan: Plan,
    summary: PlaybackSummary,
    signals: list[int],
    log_failure: str | None,
) -> int:
    """0; 1 after a tracking stop, a failed log or a rate not kept; 128 + the signal that stopped the run."""
    # Stopped by a signal: the shell's convention, 128 + its number (130 for Ctrl-C, 143 for SIGTERM).
    if signals:
        return 128 + signals[0]
    if summary.tracking_stop:
        print(f"player {args.command}: error: {summary.tracking_events[0].describe()}", file=sys.stderr)
        return 1
    if log_failure is not None:  # said once, by its warning mid-run, and in the summary
        return 1
    if summary.overrun_s:
        host = (
            max(summary.missed_causes, key=summary.missed_causes.__getitem__, default=LATE_TICKS)
            == LATE_TICKS
        )
        fix = (
            "lower --rate"
            if host
            else "check the bus's cabling, power and termination (`player doctor` measures it), or lower --rate"
        )
        print(
            f"player {args.command}: error: the loop could not keep {the_plan.options.rate:g} Hz for "
            f"{summary.overrun_s} s ({summary.missed_ticks} ticks missed: {describe_missed(summary.missed_causes)}); "
            f"{fix}",
            file=sys.stderr,
        )
        return 1
    return 0
