"""The ``player`` command line: subcommands, and the only place that prints for users and maps errors to exit codes.

Each subcommand lives in its own module under ``player.cli`` and exposes ``register(subparsers)``; heavy libraries
(MuJoCo, the Dynamixel SDK, matplotlib) are imported inside the command, so ``player sample`` starts quickly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from player.errors import (
    InputError,
    JournalInTheWayError,
    NoVideoEncoderError,
    OptionError,
    PlayerError,
    PlayerWarning,
    ServoHardwareError,
    ServosNotFoundError,
)

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = (
    "demo",
    "play",
    "check",
    "calibrate",
    "render",
    "sample",
    "plot",
    "info",
    "listing",
    "teach",
    "puppet",
    "osc_send",
    "emulate",
    "scan",
    "doctor",
    "robot",
)

DESCRIPTION = """\
Play keyframe animations on Dynamixel servos or on a simulated MuJoCo arm.

Start with `player demo` (plays the shipped demo on the simulated arm), then `player play ANIM`.
Animations are YAML files: joint tracks in degrees by default, pose tracks in metres. `player list` prints
the shipped robots, animations and rigs (each usable by name from any folder, or copied as a start).
"""

EPILOG = """\
examples:
  player demo                                   play the demo animation on the simulated arm
  player sample wave                            print the interpolated tracks as CSV (100 Hz)
  player check wave                             list every limit violation before anything moves
  player play wave --fast --log run.csv         as fast as the simulation goes, with a per-tick log
  player list                                   the shipped files, with their paths
  player emulate                                serve an emulated Dynamixel bus on a pseudo-terminal

exit codes: 0 success, 1 failure (or violations found by `check`), 2 bad input (nothing moved).
Add --debug to any command to see the traceback behind an error.
"""


#: Library parameter -> the flag that sets it, for every subcommand: library errors name parameters, the CLI names
#: its flags (see :func:`as_flags`).
FLAGS = {
    "rate": "--rate",
    "speed": "--speed",
    "loops": "--loop",
    "start": "--start",
    "end": "--end",
    "end_pose": "--end-pose",
    "fps": "--fps",
    "lead_s": "--lead",
    "lead": "--lead",
    "rate/speed/loops": "--rate/--speed/--loop",
    "backend": "--backend",
    "port": "--port",
    "baud": "--baud",
    "joints": "--joints",
    "rate_hz": "--rate",
    "duration_s": "--duration",
    "duration": "--duration",
    "record_channels": "--record-channels",
    "clips": "--clip",
    "spacing_s": "--spacing",
    "tolerance_deg": "--tolerance",
    "frequency_hz": "--frequency",
    "cycles": "--cycles",
    "reboot": "--reboot",
    "amplitude_rad": "--amplitude",
    "amplitude_m": "--amplitude",
    "hold_s": "--hold",
    "sine_hz": "--sine",
    "value_range": "--range",
    "seconds": "--seconds",
    "host": "--host",
    "out": "--out",
    "camera": "--camera",
    "preset": "--preset",
    "encoder": "--encoder",
}


def as_flags(error: PlayerError) -> PlayerError:
    """The error as the command line says it: a library parameter (``rate``) becomes its flag (``--rate``).

    Only an :class:`~player.errors.OptionError`'s field is a parameter, whatever its ``source`` (``render``'s
    output path); any other error's field belongs to a file and keeps its name (a rig's ``rate`` stays ``rate``).
    """
    if isinstance(error, OptionError) and error.field in FLAGS:
        return error.with_field(FLAGS[error.field])
    return error


def common_options() -> argparse.ArgumentParser:
    """A parent parser with the options every subcommand takes (pass as ``parents=[common_options()]``)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show the traceback behind an error"
    )
    return common


def check_writable(path: str, option: str) -> None:
    """Fail before anything moves when ``path`` could not be written at the end of the run."""
    if is_stream(path):  # a FIFO or a terminal: nothing is created beside it
        return
    folder = Path(path).resolve().parent
    if not folder.is_dir():
        raise InputError(f"folder {folder} does not exist", source=path, field=option)
    if not os.access(folder, os.W_OK):
        raise InputError(f"folder {folder} is not writable", source=path, field=option)
    if Path(path).is_dir():
        raise InputError("is a folder; expected a file name", source=path, field=option)


def check_output(
    path: str | None,
    option: str,
    reads: Sequence[str | os.PathLike[str] | None] = (),
    force: bool | None = None,
    stream: bool = False,
) -> None:
    """Fail before anything moves when an output could not be written or would destroy something.

    Args:
        path: The output file (None: no output, nothing to check).
        option: Its flag, for the message.
        reads: Files this command reads: an output may never replace one of them.
        force: None when the output may replace an earlier one (a log); False when an existing file is data the
            user keeps (a take) and is refused; True when the user said ``--force``.
        stream: True for a log streamed as the run goes (it may be a FIFO or a terminal, see
            :func:`player.files.open_stream`); False for a file replaced atomically at the end, which must be a
            regular file or new (:func:`player.files.output_target`).

    Raises:
        InputError: Naming the flag and what is wrong.
    """
    from player.files import output_target

    if path is None:
        return
    if not stream:
        try:
            output_target(path)
        except InputError as exc:
            raise exc.with_field(option) from None
    check_writable(path, option)
    for read in reads:
        if read is not None and _same_file(path, read):
            raise InputError(
                f"is a file this command reads ({read}); choose another file", source=path, field=option
            )
    if force is False and Path(path).exists():
        raise InputError(
            "exists; choose another file, or pass --force to replace it", source=path, field=option
        )


def is_stream(path: str) -> bool:
    """True when ``path`` is a FIFO or a character device (a pipe, a terminal, ``/dev/stdout``)."""
    import stat

    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISCHR(mode)


def _same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    try:
        return Path(a).resolve() == Path(b).resolve() or (Path(a).exists() and Path(a).samefile(b))
    except OSError:
        return False


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other bad-input error (exit 2).

    argparse prints the whole usage block before the message; ``--help`` still shows it.
    """

    def error(self, message: str) -> NoReturn:
        """Print ``<prog>: error: <message>`` alone and exit 2."""
        self.exit(2, f"{self.prog}: error: {message}; see `{self.prog} --help`\n")


#: Pose samples from which solving them earns a progress bar (about half a second of IK).
PROGRESS_MIN_SAMPLES = 20_000


@contextmanager
def ik_progress() -> Iterator[Callable[[int, int], None]]:
    """A progress callback ``(solved, total)`` for solving pose tracks.

    It shows a tqdm bar on stderr when on a terminal and the work is long (:data:`PROGRESS_MIN_SAMPLES`).
    """
    bar: Any = None

    def update(solved: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            if total < PROGRESS_MIN_SAMPLES or not sys.stderr.isatty():
                bar = False
                return
            from tqdm import tqdm

            bar = tqdm(
                total=total, unit="pose", desc="solving pose tracks (IK)", file=sys.stderr, leave=False
            )
        if bar:
            bar.update(solved)

    try:
        yield update
    finally:
        if bar:
            bar.close()


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every subcommand registered."""
    parser = _Parser(
        prog="player",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"player.cli.{name}").register(subparsers)
    return parser


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    for action in parser._subparsers._group_actions if parser._subparsers else ():
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            chosen: argparse.ArgumentParser = action.choices[command]
            return chosen
    return parser


#: The longest message the command line prints (a hostile file must not flood the terminal).
MAX_MESSAGE_CHARS = 2000


def printable(text: str) -> str:
    """``text`` made safe for a terminal, on one line.

    Control characters (newlines, escape sequences) are shown escaped, and the text is cut to
    :data:`MAX_MESSAGE_CHARS`: names come from files, and files can hold anything.
    """
    safe = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    if len(safe) > MAX_MESSAGE_CHARS:
        safe = f"{safe[: MAX_MESSAGE_CHARS - 40]}... ({len(safe):,} characters in all)"
    return safe


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("servo-player")
    except PackageNotFoundError:  # running from a checkout that was never installed
        return "unknown (not installed)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # an argument the command does not take: say so in the command's own words
        (_subparser(parser, args.command) if args.command else parser).error(
            f"unrecognized arguments: {printable(' '.join(extra))}"
        )
    if args.command is None:
        parser.print_help()
        return 2
    debug = bool(getattr(args, "debug", False))
    with warnings.catch_warnings():
        warnings.simplefilter("always", PlayerWarning)
        warnings.showwarning = _show_warning
        real_stdout, stdout = sys.stdout, _Stdout(sys.stdout)
        sys.stdout = stdout
        try:
            _resolve_shipped(args)
            code = int(args.run(args))
            stdout.flush()  # a full device fails here, not in the interpreter's exit
            return code
        except PlayerError as exc:
            if debug:
                raise
            print(
                f"player {args.command}: error: {printable(str(as_flags(exc)) + _hint(exc, args.command))}",
                file=sys.stderr,
            )
            return exc.exit_code
        except KeyboardInterrupt:
            print(f"player {args.command}: interrupted", file=sys.stderr)
            return 130
        except ImportError as exc:
            # Ctrl-C while a library loads (MuJoCo takes a while) surfaces as the library's ImportError.
            if debug or not isinstance(exc.__context__ or exc.__cause__, KeyboardInterrupt):
                raise
            print(f"player {args.command}: interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:
            _silence_stdout(real_stdout)
            return 0
        except OSError as exc:
            if debug:
                raise
            if exc is stdout.error:
                _silence_stdout(real_stdout)
                print(
                    f"player {args.command}: error: cannot write to stdout: {exc.strerror or exc}",
                    file=sys.stderr,
                )
                return 1
            if exc.filename is None:
                raise
            # A file that could not be written or read after the checks (a full disk, a drive pulled out): one
            # line naming it, not a traceback; a failure of the work (exit 1), not bad input.
            print(
                f"player {args.command}: error: {printable(str(exc.filename))}: {exc.strerror or exc}",
                file=sys.stderr,
            )
            return 1
        finally:
            sys.stdout = real_stdout


class _Stdout:
    """``sys.stdout`` as the commands see it: the same stream, remembering a write error it raised.

    So that a full device behind stdout (``player sample ANIM > /dev/full``) is told apart from any other OSError.
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.error: OSError | None = None

    def write(self, text: str) -> int:
        """Write ``text`` to the stream."""
        try:
            return int(self._stream.write(text))
        except OSError as exc:
            self.error = exc
            raise

    def flush(self) -> None:
        """Flush the stream."""
        try:
            self._stream.flush()
        except OSError as exc:
            self.error = exc
            raise

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _silence_stdout(stream: Any) -> None:
    """Point stdout at /dev/null, so that the interpreter's own flush at exit adds no second message."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


#: Arguments that name a file of a kind that ships (``player play wave``, ``--robot sim_arm``, ``puppet osc_arm``).
SHIPPED_ARGUMENTS = {
    "animation": "animation",
    "robot": "robot",
    "rig": "rig",
    "clip": "animation",
    "hand": "animation",
}


def _resolve_shipped(args: argparse.Namespace) -> None:
    from player.shipped import resolve

    for name, kind in SHIPPED_ARGUMENTS.items():
        value = getattr(args, name, None)
        if isinstance(value, str):
            setattr(args, name, resolve(value, kind))
        elif isinstance(value, list):
            setattr(args, name, [resolve(v, kind) if isinstance(v, str) else v for v in value])


#: Subcommand -> the flag that names the take a recovered journal is written to.
RECOVER_TAKE_FLAGS = {"teach": "--out", "puppet": "--record"}


def _hint(error: PlayerError, command: str) -> str:
    """The command that fixes ``error``, when there is one (the library names no commands)."""
    if isinstance(error, ServoHardwareError) and error.port is not None:
        return f" (`player doctor --port {error.port} --reboot {error.servo_id}`)"
    if isinstance(error, JournalInTheWayError):
        recorder = command if command in RECOVER_TAKE_FLAGS else "teach"
        return f" (`player {recorder} --recover {error.journal} {RECOVER_TAKE_FLAGS[recorder]} TAKE.yaml`)"
    if isinstance(error, NoVideoEncoderError):
        return " (`--out DIR/`)"
    if isinstance(error, ServosNotFoundError):  # the servos may be set to another baud rate
        return f" (try `player scan --port {error.port} --all-bauds`)"
    return ""


def _show_warning(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
    # On a terminal a live status line may be showing: clear it first (it is redrawn at its next refresh).
    clear = "\r\x1b[K" if sys.stderr.isatty() else ""
    print(f"{clear}warning: {printable(str(message))}", file=sys.stderr)


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())
