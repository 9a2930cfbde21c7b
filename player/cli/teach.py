"""``player teach``: hand-guide the arm with torque off and save what you did as an animation."""

from __future__ import annotations

import argparse
import math
import os
import select
import signal
import sys
import termios
import time
import tty
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Any

from player.errors import InputError, WriteFailedError
from player.robot import Robot

DESCRIPTION = """\
Switch torque off on the taught joints, move the arm by hand, and save a take as a version-1 animation.

keyframes (default): Enter captures the present pose as a key at the elapsed time; with --spacing S key i
  goes at i*S seconds instead (pose to pose). u takes back the last key, q finishes. The take starts at its
  first key (t = 0; the others keep their spacing); --keep-lead-in keeps the time before the first Enter.
continuous (--continuous): records present positions at --rate Hz with measured timestamps until q, Ctrl-C or
  --duration seconds; the raw take is kept as TAKE.raw.csv and reduced to the fewest keys whose monotone Hermite
  curve stays within --tolerance degrees of the raw samples (keys kept and worst deviation are printed).

While recording, every sample is journaled to TAKE.yaml.journal (fsynced at least every 0.5 s); after a crash,
`player teach --recover TAKE.yaml.journal --out TAKE.yaml` turns it into a take. Final files are written
atomically. Torque STAYS OFF on the taught joints when teach ends: hold the arm, then replay with `player play`.
With --duration no keyboard is read (scripts, tests); keyframes then need --spacing (one key every S seconds).
"""

EPILOG = """\
examples:
  player teach --port /dev/ttyUSB0 --out wave.yaml                       keyframes: Enter, u, q
  player teach --port /dev/ttyUSB0 --out wave.yaml --spacing 1.0          pose to pose, keys 1 s apart
  player teach --port /dev/ttyUSB0 --out take.yaml --continuous --joints shoulder,elbow
  player teach --port /dev/ttyUSB0 --out take.yaml --continuous --duration 10 --tolerance 0.5
  player teach --recover take.yaml.journal --out take.yaml                after a crash or a pulled cable
  player play take.yaml                                                   replay it
"""


def register(subparsers: Any) -> None:
    """Add the ``teach`` subcommand."""
    from player.cli import common_options

    parser = subparsers.add_parser(
        "teach",
        parents=[common_options()],
        help="hand-guide the arm (torque off) and save keyframes or a continuous take",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--robot", metavar="R", help="robot description YAML (default: the shipped sim arm)")
    parser.add_argument(
        "--backend",
        choices=("dynamixel", "sim"),
        default="dynamixel",
        help="where the arm is: a Dynamixel bus or the MuJoCo arm (default: %(default)s)",
    )
    parser.add_argument("--port", metavar="P", help="serial port (default: the robot file's bus.port)")
    parser.add_argument(
        "--baud", metavar="B", type=int, help="baud rate, bit/s (default: the robot file's bus.baud)"
    )
    parser.add_argument("--out", metavar="TAKE.yaml", required=True, help="the animation to write")
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an existing TAKE.yaml (and its raw take): a take is data",
    )
    parser.add_argument(
        "--joints", metavar="a,b,...", help="comma-separated joints to teach (default: all); others hold"
    )
    parser.add_argument("--continuous", action="store_true", help="record a continuous take instead of keys")
    parser.add_argument(
        "--rate", metavar="HZ", type=float, default=100.0, help="sampling rate, Hz (default: %(default)s)"
    )
    parser.add_argument(
        "--duration", metavar="S", type=float, help="stop after S seconds; no keyboard is read (headless)"
    )
    parser.add_argument(
        "--spacing",
        metavar="S",
        type=float,
        help="keyframes: key i at i*S seconds (headless: one key every S s)",
    )
    parser.add_argument(
        "--keep-lead-in",
        action="store_true",
        help="keyframes: keep the time before the first key (by default the take starts at its first key, t = 0)",
    )
    parser.add_argument(
        "--tolerance",
        metavar="DEG",
        type=float,
        default=0.3,
        help="continuous: largest deviation of the reduced curve from the raw take, degrees (mm for a slide joint) "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--compliant",
        action="store_true",
        help="current-based compliant mode instead of torque off, where the servo supports it",
    )
    parser.add_argument(
        "--recover", metavar="JOURNAL", help="turn the journal of an interrupted take into --out, then exit"
    )
    parser.add_argument(
        "--keep-journal", action="store_true", help="with --recover: keep the journal after writing the take"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``player teach``."""
    from player.teach.take_file import recover

    if args.recover:
        files = recover(
            args.recover,
            args.out,
            args.tolerance,
            keep_journal=args.keep_journal,
            keep_lead_in=args.keep_lead_in,
        )
        _print_files(files)
        if not args.keep_journal:
            print(f"removed the journal {args.recover}")
        return 0
    return _teach(args)


def _teach(args: argparse.Namespace) -> int:
    from player.cli import check_output
    from player.robot import load_robot
    from player.teach.opener import open_teach_session
    from player.teach.take_file import raw_path_for

    if args.continuous and args.spacing is not None:
        raise InputError("--spacing is for keyframe capture; drop it or --continuous", field="--spacing")
    if args.continuous and args.keep_lead_in:
        raise InputError(
            "--keep-lead-in is for keyframe capture (a continuous take starts at its first sample); drop it or "
            "--continuous",
            field="--keep-lead-in",
        )
    headless = args.duration is not None
    if not headless and not sys.stdin.isatty():
        raise InputError(
            "teach reads keys from a terminal and stdin is not one; give --duration S to run headless",
            field="stdin",
        )
    robot = load_robot(args.robot)
    # Before any torque goes off: the take can be written, replaces nothing read, and no earlier take unasked.
    for out in (args.out, str(raw_path_for(args.out)) if args.continuous else None):
        check_output(out, "--out", reads=[robot.source, robot.model_path], force=args.force)
    joints = [name.strip() for name in args.joints.split(",") if name.strip()] if args.joints else None
    display = _Display(sys.stdout.isatty(), robot)
    mode = "continuous" if args.continuous else "keyframes"
    with open_teach_session(
        robot,
        args.out,
        backend=args.backend,
        port=args.port,
        baud=args.baud,
        joints=joints,
        mode=mode,
        rate_hz=args.rate,
        duration_s=args.duration,
        spacing_s=args.spacing,
        tolerance_deg=args.tolerance,
        compliant=args.compliant,
        keep_lead_in=args.keep_lead_in,
        on_status=display.show,
        headless=headless,
    ) as session:  # every option checked before a word is printed
        _print_start(session, args, headless)
        with _terminate_stops(session), _keyboard(not headless) as poll_key:
            try:
                result = session.run(poll_key)
            except WriteFailedError as exc:  # the take could not be written at the end: its journal is kept
                display.done()
                print(
                    f"player teach: error: {exc}; once there is room, `player teach --recover "
                    f"{_journal(args)} --out {args.out}` writes the take",
                    file=sys.stderr,
                )
                return 1
    display.done()
    return _report(result, session.joints, robot, args)


def _journal(args: argparse.Namespace) -> Path:
    """Where the take's journal is kept (for the recover command)."""
    from player.teach.journal import journal_path_for

    return journal_path_for(args.out)


def _print_start(session: Any, args: argparse.Namespace, headless: bool) -> None:
    """Say what is released, and how the take ends."""
    how = "compliant" if args.compliant else "torque off"
    print(f"teach ({session.mode}): {how} on {', '.join(session.joints)}; move the arm by hand")
    if headless:
        print(f"recording for {args.duration} s (no keyboard)")
    elif session.mode == "continuous":
        print("recording: q or Ctrl-C to finish")
    else:
        print("Enter: capture a key   u: undo the last key   q: finish")
    sys.stdout.flush()


def _report(result: Any, joints: tuple[str, ...], robot: Robot, args: argparse.Namespace) -> int:
    """Print how the take ended and what was written; the exit code."""
    from player.teach.session import BUS_LOST_S

    taught = ", ".join(joints)
    print(f"stopped: {result.stop_reason}")
    if result.journal_failure is not None:
        journal = _journal(args)
        print(
            f"player teach: error: {journal}: cannot write the take journal ({result.journal_failure}); the take "
            f"stopped there, torque stays OFF on {taught}. Make room, then "
            f"`player teach --recover {journal} --out {args.out}` saves what reached the disk",
            file=sys.stderr,
        )
        return 1
    if result.files is None:
        print("nothing captured; no file written")
        print(f"torque stays OFF on {taught}")
        return 1
    _print_files(result.files)
    print(f"torque stays OFF on {taught}: support the arm; `player play {args.out}` replays it")
    _note_limits(str(result.files.animation_path), robot, args.robot)
    if result.stop_reason == "bus lost":
        print(
            f"player teach: error: the bus stopped answering for {BUS_LOST_S:g} s; the take up to then is saved",
            file=sys.stderr,
        )
        return 1
    return 0


def _note_limits(take_path: str, robot: Robot, robot_arg: str | None) -> None:
    """Say when `player play` would refuse the take: a hand can move faster than the servos may."""
    import shlex

    from player.animation import load_animation
    from player.errors import PlayerError
    from player.playback.session import plan

    try:
        violations = plan(load_animation(take_path), robot).violations
    except PlayerError as exc:  # the take was checked as an animation when written; say it, keep it
        print(f"note: the take cannot be planned on {robot.name}: {exc}")
        return
    if violations:
        check = f"player check {shlex.quote(take_path)}" + (
            f" --robot {shlex.quote(robot_arg)}" if robot_arg else ""
        )
        print(
            f"note: the take breaks {robot.name}'s limits at 100 Hz ({len(violations)} violation(s); first: "
            f"{violations[0].describe()}), so `player play` refuses it as it is: `{check}` lists them; "
            "replay it slower (--speed 0.5) or with --clamp"
        )


def _print_files(files: Any) -> None:
    if files.raw_path is not None:
        stalled = f", {files.uncertain} read too slowly to know when (kept raw, not fitted)"
        print(
            f"raw take: {files.raw_path} ({files.samples} samples, {files.dropped} dropped"
            f"{stalled if files.uncertain else ''}, {files.duration_s:.2f} s)"
        )
        print(f"keys kept: {files.keys_kept}   worst deviation: {files.worst_deviation_deg:.3f} deg")
    else:
        print(f"keys: {files.samples} per joint, last at {files.duration_s:.3f} s")
    print(f"wrote {files.animation_path}")


def _joint_value(name: str, value: float, unit: tuple[str, float]) -> str:
    """``name 17.00 mm`` (or ``name 12.50 deg``); ``---`` for a position not read."""
    label, size = unit
    return f"{name}    --- {label}" if math.isnan(value) else f"{name} {value / size:7.2f} {label}"


class _Display:
    """The live status line (degrees; mm for a slide joint) on a terminal; on a pipe only key events are printed."""

    def __init__(self, live: bool, robot: Robot) -> None:
        self.live = live
        self._robot = robot
        self._last = -math.inf
        self._shown = False

    def show(self, status: Any) -> None:
        if status.event and not self.live:
            print(f"{status.event} at {status.elapsed_s:.3f} s ({status.keys} keys)", flush=True)
        now = time.monotonic()
        if not self.live or (now - self._last < 0.1 and not status.event):
            return
        self._last = now
        angles = "  ".join(
            _joint_value(name, p, self._robot.joint(name).readable)
            for name, p in zip(status.joints, status.positions, strict=True)
        )
        count = (
            f"{status.samples} samples ({status.dropped} dropped)"
            if status.samples
            else f"{status.keys} keys"
        )
        sys.stdout.write(f"\r{status.elapsed_s:7.2f} s  {angles}  {count}\x1b[K")
        sys.stdout.flush()
        self._shown = True

    def done(self) -> None:
        if self._shown:
            sys.stdout.write("\n")
            sys.stdout.flush()


@contextmanager
def _keyboard(enabled: bool) -> Iterator[Any]:
    """Single-key, non-blocking reads from the terminal (cbreak mode), restored on every exit path."""
    if not enabled:
        yield None
        return
    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(
            fd, termios.TCSANOW
        )  # no line buffering, no echo, keep typed-ahead keys; Ctrl-C still works

        def poll(timeout_s: float) -> str | None:
            ready, _, _ = select.select([fd], [], [], max(timeout_s, 0.0))
            if not ready:
                return None
            data = os.read(fd, 1)
            return data.decode("utf-8", "replace") if data else None

        yield poll
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def _terminate_stops(session: Any) -> AbstractContextManager[None]:
    """SIGTERM (and SIGHUP) finish the take cleanly instead of killing it."""
    from player.signals import handled

    return handled(lambda signum: session.request_stop(), (signal.SIGTERM, signal.SIGHUP))
