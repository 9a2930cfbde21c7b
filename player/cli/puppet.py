"""`player puppet RIG.yaml`: drive the figure live from OSC, MIDI, a gamepad or a leader arm, layered on clips."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from player.cli import check_output, common_options
from player.errors import InputError

if TYPE_CHECKING:
    from player.puppet.input_event import InputSource
    from player.puppet.performance import Performance
    from player.puppet.puppet_run import PuppetRun, PuppetSummary
    from player.puppet.recorder import RecordedTake
    from player.robot import Robot

EPILOG = """\
examples:
  player puppet osc_arm                                         live on the simulated arm until Ctrl-C
  player puppet osc_arm --clip wave --log live.csv
  player puppet osc_arm --duration 10 --record take.yaml
  player puppet osc_arm --clip take.yaml --record-channels elbow --record take2.yaml
  player play take.yaml                                         replay what was recorded
  player puppet --recover take.yaml.journal --record take.yaml  a take cut short by a crash

The rig file (YAML, version 1; the shipped osc_arm is a commented example, `player list` prints its path) maps each input to a joint: input range, output
range in joint units (deg by default), curve, dead zone, 1-euro filter, override or add on the clip, and what
to do when input stops (hold, clip, home after timeout_s). Every command passes the same safety filter as
`player play`; the run starts with a soft ramp and ends (Ctrl-C, SIGTERM or --duration) with a smooth stop.

OSC control: /player/live CHANNEL 0|1 (live layer off/on), /player/clip NAME|stop (NAME = a --clip file's
stem), /player/fade SECONDS (transition time). Unknown addresses are ignored and counted.
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `puppet` subcommand."""
    from player.cli.playing import add_robot_argument, add_rt_priority_argument

    parser = subparsers.add_parser(
        "puppet",
        parents=[common_options()],
        help="drive joints live from OSC or MIDI, layered on clips, and record the pass",
        description="Live puppeteering: inputs -> mapping -> filter -> layers over a clip -> safety -> backend.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("rig", metavar="RIG.yaml", nargs="?", help="rig file (YAML, version 1)")
    add_robot_argument(parser)
    parser.add_argument(
        "--backend", default="sim", choices=("sim", "dynamixel"), help="where commands go (default: sim)"
    )
    parser.add_argument("--port", help="serial port for --backend dynamixel (default: from the robot file)")
    parser.add_argument(
        "--baud", type=int, help="baud rate for --backend dynamixel (default: from the robot file)"
    )
    parser.add_argument(
        "--clip",
        action="append",
        metavar="ANIM",
        help="animation to layer the live channels on (loops); repeat to load several and switch with "
        "/player/clip NAME; the first one plays from the start",
    )
    parser.add_argument("--record", metavar="TAKE.yaml", help="record what is commanded into an animation")
    parser.add_argument(
        "--record-channels",
        metavar="A,B",
        help="record only these channels (joint names); the other channels play from --clip, not live, and the "
        "take keeps the clip's tracks for them; without --duration the run lasts one pass of the clip",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="DEG",
        help="largest deviation of the recorded keys from what was commanded (deg, default 0.3)",
    )
    parser.add_argument("--force", action="store_true", help="let --record replace an existing take")
    parser.add_argument(
        "--recover",
        metavar="JOURNAL",
        help="turn the journal of an interrupted recording into --record TAKE.yaml",
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="run for this many seconds of live time, then stop smoothly",
    )
    parser.add_argument(
        "--rate", type=float, default=100.0, metavar="HZ", help="control rate (default: 100 Hz)"
    )
    parser.add_argument(
        "--log",
        metavar="FILE.csv",
        help="one row per tick: t, wall_s (Unix time), lateness_s, <joint>.input/.command/.measured (rad)",
    )
    parser.add_argument(
        "--view", action="store_true", help="sim only: open MuJoCo's viewer (needs a display)"
    )
    add_rt_priority_argument(parser)
    parser.add_argument("--quiet", action="store_true", help="no live status line and no summary")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `player puppet`."""
    if args.recover is not None:
        return _recover(args)
    if args.rig is None:
        raise InputError("expected a rig file (RIG.yaml), or --recover JOURNAL", field="RIG.yaml")
    from player.cli.playing import set_realtime_priority
    from player.playback.telemetry import Telemetry
    from player.puppet.performance import DEFAULT_TAKE_TOLERANCE_DEG, perform
    from player.puppet.rig import load_rig
    from player.robot import load_robot
    from player.signals import smooth_stop

    robot = load_robot(args.robot)
    rig = load_rig(args.rig)
    if args.backend != "sim" and args.view:
        raise InputError("--view shows the simulated arm only", field="--view")
    if args.rt_priority is not None and not 1 <= args.rt_priority <= 99:
        raise InputError(f"expected a priority from 1 to 99, found {args.rt_priority}", field="--rt-priority")
    reads = [args.rig, robot.source, robot.model_path, *(args.clip or [])]
    check_output(args.log, "--log", reads=[*reads, args.record], stream=True)
    check_output(args.record, "--record", reads=reads, force=args.force)
    channels = _record_channels(args)
    tolerance = DEFAULT_TAKE_TOLERANCE_DEG if args.tolerance is None else args.tolerance
    log = Telemetry(robot.joint_names, args.log, live=True)  # opened now: before anything moves
    status = LiveStatus(enabled=not args.quiet)

    def ready(inputs: Sequence[InputSource]) -> None:
        set_realtime_priority(args.rt_priority)
        if not args.quiet:
            _print_listening(inputs)

    options = {"view": args.view} if args.backend == "sim" else {}
    with smooth_stop() as stop:
        try:
            result = perform(
                rig,
                robot,
                args.backend,
                port=args.port,
                baud=args.baud,
                clips=args.clip or (),
                record=args.record,
                record_channels=channels,
                tolerance_deg=tolerance,
                rate=args.rate,
                duration=args.duration,
                log=log,
                on_ready=ready,
                on_tick=status,
                stop=stop,
                **options,
            )
        finally:
            status.close()
    summary = result.summary
    if not args.quiet:
        _print_summary(summary, args.log, result.take, tolerance, robot, log.log_failure)
    return _exit_code(args, result, stop.signals, log.log_failure)


def _exit_code(
    args: argparse.Namespace, result: Performance, signals: list[int], log_failure: str | None
) -> int:
    """0, or 1 (a journal or log that failed, a rate not kept), or 128 + the signal that stopped the run."""
    # Stopped by a signal: the shell's convention, 128 + its number (130 for Ctrl-C, 143 for SIGTERM).
    if signals:
        return 128 + signals[0]
    if result.journal_failure is not None:  # said by its warning mid-run
        print(
            f"player puppet: error: {result.journal}: the take's journal could not be written "
            f"({result.journal_failure}); no take was written. Make room, then `player puppet --recover "
            f"{result.journal} --record {args.record}` saves what reached the disk",
            file=sys.stderr,
        )
        return 1
    summary = result.summary
    if summary.overrun_s:  # the rule of `player play`: the rate was not kept
        print(
            f"player puppet: error: the loop could not keep {args.rate:g} Hz for {summary.overrun_s} s "
            f"({summary.missed_ticks} ticks missed); lower --rate",
            file=sys.stderr,
        )
        return 1
    return 1 if log_failure is not None else 0  # a failed log: said by its warning, and in the summary


def _record_channels(args: argparse.Namespace) -> list[str] | None:
    if args.record_channels is None:
        return None
    if args.record is None:
        raise InputError("--record-channels needs --record TAKE.yaml", field="--record-channels")
    return [n.strip() for n in args.record_channels.split(",") if n.strip()]


def _recover(args: argparse.Namespace) -> int:
    """The normal end's work on a journal left by a crash: the same limit check and tolerance tightening."""
    from player.puppet.recorder import recover_take
    from player.robot import load_robot

    if args.record is None:
        raise InputError("--recover needs --record TAKE.yaml, the take to write", field="--recover")
    check_output(args.record, "--record", reads=[args.recover], force=args.force)
    robot = load_robot(args.robot)
    tolerance = 0.3 if args.tolerance is None else args.tolerance
    try:
        take = recover_take(args.recover, args.record, robot, tolerance)
    except InputError as exc:
        raise (exc.with_field("--robot") if exc.field == "robot" else exc) from None
    print(f"recovered {args.recover}, checked against the limits of {robot.name} ({robot.source})")
    _print_take(take, tolerance)
    return 0


def _print_listening(inputs: Sequence[InputSource]) -> None:
    for source in inputs:
        port, host = getattr(source, "port", None), getattr(source, "host", None)
        where = f" on UDP {host}:{port}" if port is not None else ""
        print(f"listening: {source.name}{where}", file=sys.stderr)


class LiveStatus:
    """A live one-line status on stderr (only on a terminal), refreshed at most 10 times a second.

    Per channel: its input and output (in the joint's unit: deg, or mm for a slide) and its state (live, clip,
    lost, wait).
    """

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self._next = 0.0

    def __call__(self, loop: PuppetRun) -> None:
        """Refresh from the loop's channels."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + 0.1
        parts = [f"{loop.phase:<5} t={loop.t:7.2f}s"]
        gate = loop.gate
        if (
            gate is not None
            and not gate.open
            and gate.worst_joint is not None
            and math.isfinite(gate.worst_gap)
        ):
            joint = loop.robot.joints[gate.worst_joint]
            unit, size = joint.readable
            parts.append(f"gate: {joint.name} {gate.worst_gap / size:.0f} {unit} from its leader")
        layers = loop.layers
        for j, channel in loop.channels.items():
            unit, size = loop.robot.joints[j].readable
            value = "   --" if channel.input is None else f"{channel.input / size:6.1f}"
            out = f"{layers.outputs[j] / size:6.1f}" if layers is not None else "   --"
            state = layers.sources[j] if layers is not None and channel.state == "live" else channel.state
            parts.append(f"{channel.spec.joint} {value}>{out} {unit} {state}")
        sys.stderr.write("\r" + " | ".join(parts) + "\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _print_summary(
    s: PuppetSummary,
    log: str | None,
    take: RecordedTake | None,
    tolerance_deg: float,
    robot: Robot,
    log_failure: str | None = None,
) -> None:
    """Every run's summary (as `player play` prints it), then what the live run adds."""
    from player.cli.playing import print_summary

    print_summary(s, log, lead=False, robot=robot, log_failure=log_failure)
    print(f"live: {s.live_ticks} ticks, {s.transitions} transitions, {s.controls} control messages")
    print(f"{'channel':<14}{'source':<24}{'received':>9}{'rejected':>9}{'losses':>7}  state")
    for c in s.channels:
        print(f"{c.joint:<14}{c.source:<24}{c.received:>9}{c.rejected:>9}{c.losses:>7}  {c.state}")
    _print_messages(s)
    if s.leader_coupled is not None:
        print(_leader_line(s))
    if take is not None:
        _print_take(take, tolerance_deg)


def _print_messages(s: PuppetSummary) -> None:
    """What the inputs sent that no channel took: ignored, unknown clips, malformed packets, floods."""
    for name, count in s.ignored.items():
        print(f"ignored on {name}: {count} message(s) for no channel")
    for name, count in s.unknown_clips.items():
        print(f"/player/clip for no clip: {name!r} ({count} message(s))")
    for name, kinds in s.malformed.items():
        if kinds:
            shown = ", ".join(f"{n} ({kind})" for kind, n in sorted(kinds.items()))
            print(f"malformed on {name}: {sum(kinds.values())} packet(s) refused: {shown}")
    for name, count in s.dropped.items():
        if count:
            print(f"dropped on {name}: {count} message(s) in a flood (more than one tick can take)")


def _leader_line(s: PuppetSummary) -> str:
    if s.leader_coupled:
        return "leader arm: coupled"
    if s.leader_gap_rad is not None and math.isfinite(s.leader_gap_rad[1]):
        joint, gap = s.leader_gap_rad
        return (
            f"leader arm: never coupled: {joint} was {math.degrees(gap):.1f} deg from its leader (the start "
            "gate waits until every joint is within gate_deg, 45.8 deg by default); move the leader closer"
        )
    return "leader arm: never coupled: no reading from the leader"


def _print_take(take: RecordedTake, asked_deg: float | None) -> None:
    files = take.files
    tightened = (
        f", tightened from {asked_deg:g} deg to pass the limit check"
        if asked_deg is not None and take.tolerance_deg < asked_deg
        else ""
    )
    print(
        f"take written to {files.animation_path}: {files.keys_kept} keys from {files.samples} samples, "
        f"worst deviation {files.worst_deviation_deg:.3f} deg (tolerance {take.tolerance_deg:g} deg{tightened})"
    )
    if take.violations:
        print(
            f"the take still breaks the robot's limits at {take.violations} place(s): replay it with "
            f"`player play {files.animation_path} --clamp`, or record with more filtering (spring_ms)"
        )
