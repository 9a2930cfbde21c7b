"""`player puppet RIG.yaml`: drive the figure live from OSC, MIDI, a gamepad or a leader arm, layered on clips."""

from __future__ import annotations

import argparse
import math
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING

from player.cli import check_output, common_options
from player.errors import InputError

if TYPE_CHECKING:
    from player.puppet.input_event import InputSource
    from player.puppet.puppet_run import PuppetRun, PuppetSummary
    from player.puppet.recorder import RecordedTake
    from player.puppet.rig import Rig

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
    from player.animation import load_animation
    from player.backends.registry import open_backend
    from player.cli.playing import set_realtime_priority
    from player.playback.clock import MonotonicClock
    from player.playback.motion import build_motion
    from player.playback.telemetry import Telemetry
    from player.puppet.clip_deck import ClipDeck
    from player.puppet.devices import open_inputs
    from player.puppet.puppet_run import PuppetOptions, PuppetRun
    from player.puppet.recorder import TakeRecorder
    from player.puppet.rig import load_rig
    from player.robot import load_robot
    from player.signals import smooth_stop

    robot = load_robot(args.robot)
    rig = load_rig(args.rig)
    rig = rig.for_robot(robot)  # its joints checked, each channel in its joint's unit
    options = PuppetOptions(rate=args.rate, duration=args.duration)
    options.validate()
    if args.backend != "sim" and args.view:
        raise InputError("--view shows the simulated arm only", field="--view")
    reads = [args.rig, robot.source, robot.model_path, *(args.clip or [])]
    check_output(args.log, "--log", reads=[*reads, args.record], stream=True)
    check_output(args.record, "--record", reads=reads, force=args.force)
    live_joints = _record_channels(args, rig)
    recorded = list(live_joints) if live_joints is not None else [c.joint for c in rig.channels]
    clips = {}
    animations = []
    for path in args.clip or []:
        animation = load_animation(path)
        animations.append(animation)
        name = Path(path).stem
        if name in clips:
            raise InputError(f"two clips are named {name!r}; clips are named by file stem", field="--clip")
        clips[name] = build_motion(animation, robot, args.rate).motion
        if live_joints is None:
            recorded += [j for j in animation.tracks if j not in recorded]
    if live_joints is not None and animations and args.duration is None:
        # Redoing some channels over a clip: one pass of the clip, so the take's tracks line up.
        options = PuppetOptions(rate=args.rate, duration=animations[0].duration)
        options.validate()
    deck = ClipDeck(clips, robot, options.dt) if clips else None
    if deck is not None:
        deck.play(deck.names[0], 0.0)
    if args.rt_priority is not None and not 1 <= args.rt_priority <= 99:
        raise InputError(f"expected a priority from 1 to 99, found {args.rt_priority}", field="--rt-priority")
    backend_options: dict[str, object] = {"dt": options.dt}
    if args.backend == "sim":
        backend_options["view"] = args.view
    log = Telemetry(robot.joint_names, args.log, live=True)
    status = LiveStatus(enabled=not args.quiet)
    with ExitStack() as stack:
        inputs = open_inputs(rig, stack)
        recorder = TakeRecorder(args.record, robot, recorded, args.rate) if args.record else None
        with open_backend(robot, args.backend, args.port, args.baud, **backend_options) as backend:
            set_realtime_priority(args.rt_priority)
            loop = PuppetRun(
                rig,
                robot,
                backend,
                MonotonicClock(),
                inputs,
                options,
                deck=deck,
                log=log,
                recorder=recorder,
                live_joints=live_joints,
                on_tick=status,
            )
            if not args.quiet:
                _print_listening(inputs)
            with smooth_stop(loop.request_stop) as signals:
                try:
                    summary = loop.run()
                finally:
                    status.close()
        take = None
        if recorder is not None:
            tolerance = 0.3 if args.tolerance is None else args.tolerance
            take = recorder.finish(
                animations[0] if (animations and live_joints is not None) else None, tolerance
            )
    if not args.quiet:
        _print_summary(
            summary, args.log, take, 0.3 if args.tolerance is None else args.tolerance, log.log_failure
        )
    # Stopped by a signal: the shell's convention, 128 + its number (130 for Ctrl-C, 143 for SIGTERM).
    if signals:
        return 128 + signals[0]
    if recorder is not None and recorder.failure is not None:  # said by its warning mid-run
        journal = recorder.journal.path
        print(
            f"player puppet: error: {journal}: the take's journal could not be written ({recorder.failure}); no "
            f"take was written. Make room, then `player puppet --recover {journal} --record {args.record}` saves "
            "what reached the disk",
            file=sys.stderr,
        )
        return 1
    if summary.overrun_s:  # the rule of `player play`: the rate was not kept
        print(
            f"player puppet: error: the loop could not keep {options.rate:g} Hz for {summary.overrun_s} s "
            f"({summary.missed_ticks} ticks missed); lower --rate",
            file=sys.stderr,
        )
        return 1
    return 1 if log.log_failure is not None else 0  # a failed log: said by its warning, and in the summary


def _record_channels(args: argparse.Namespace, rig: Rig) -> list[str] | None:
    if args.record_channels is None:
        return None
    if args.record is None:
        raise InputError("--record-channels needs --record TAKE.yaml", field="--record-channels")
    names = [n.strip() for n in args.record_channels.split(",") if n.strip()]
    valid = [c.joint for c in rig.channels]
    for name in names:
        if name not in valid:
            from player.errors import UnknownNameError

            raise UnknownNameError("channel", name, valid, field="--record-channels")
    if not names:
        raise InputError("expected channel names separated by commas", field="--record-channels")
    return names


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


def _print_listening(inputs: list[InputSource]) -> None:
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
    log_failure: str | None = None,
) -> None:
    state = "stopped (safe stop)" if s.stopped else "finished"
    print(
        f"{state}: {s.ticks} ticks ({s.live_ticks} live), {s.late_ticks} late, {s.missed_ticks} missed, "
        f"worst lateness {s.worst_lateness_s * 1e3:.3f} ms, {s.transitions} transitions, "
        f"{s.controls} control messages"
    )
    print(f"{'channel':<14}{'source':<24}{'received':>9}{'rejected':>9}{'losses':>7}  state")
    for c in s.channels:
        print(f"{c.joint:<14}{c.source:<24}{c.received:>9}{c.rejected:>9}{c.losses:>7}  {c.state}")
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
    if s.leader_coupled is not None:
        if s.leader_coupled:
            print("leader arm: coupled")
        elif s.leader_gap_rad is not None and math.isfinite(s.leader_gap_rad[1]):
            joint, gap = s.leader_gap_rad
            print(
                f"leader arm: never coupled: {joint} was {math.degrees(gap):.1f} deg from its leader (the start "
                "gate waits until every joint is within gate_deg, 45.8 deg by default); move the leader closer"
            )
        else:
            print("leader arm: never coupled: no reading from the leader")
    if s.clamps:
        print("limited by the safety filter: " + ", ".join(f"{k} ({v} ticks)" for k, v in s.clamps.items()))
    if s.backend_stats:
        print("backend: " + ", ".join(f"{k} {v:g}" for k, v in s.backend_stats.items()))
    if log and log_failure is not None:
        print(f"log INCOMPLETE: {Path(log)} holds the rows before the write failed ({log_failure})")
    elif log:
        print(f"log written to {Path(log)}")
    if take is not None:
        _print_take(take, tolerance_deg)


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
