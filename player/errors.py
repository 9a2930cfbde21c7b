"""The exception tree: every error the player raises derives from :class:`PlayerError`.

Library code raises these with structured fields; only the CLI turns them into one-line messages and exit codes.
Errors from third-party libraries (YAML, MuJoCo, the Dynamixel SDK) are re-raised as ours so that callers never
depend on what sits underneath.

Messages say what was expected and what was found, in that grammar: ``expected a positive rate, found 0``. They
name the library's own words, never a command-line flag: a parameter by its name (``rate``, ``fps``, ``start``),
a file by its path and a field by its dotted path. Parameter errors are marked by their class: the ``field`` of
an :class:`OptionError` (and of :class:`UnknownOptionError`) is a parameter of a library call, which the CLI
renames to the flag that sets it (``player.cli.FLAGS``) whatever the error's ``source``; the ``field`` of any other
error belongs to a file (a rig's ``rate`` stays ``rate``) and is never renamed. What to run to fix an error is a
structured field or class too (:class:`JournalInTheWayError`, :class:`ServoHardwareError`,
:class:`NoVideoEncoderError`), which the CLI turns into its command.
"""

from __future__ import annotations

from collections.abc import Iterable

#: The most characters of a value a message quotes.
EXCERPT_CHARS = 80


def excerpt(text: str, limit: int = EXCERPT_CHARS) -> str:
    """``text`` cut to about ``limit`` characters, saying how much was left out (a message quotes, never dumps)."""
    if len(text) <= limit:
        return text
    return f"{text[: limit - 20]}... ({len(text):,} characters)"


class PlayerError(Exception):
    """Base class of every error raised by the player."""

    #: Exit code the CLI uses for this kind of error.
    exit_code = 1


class InputError(PlayerError):
    """Bad user input (a file, a field, an option): nothing has moved.

    Attributes:
        source: The file (or option) the bad value came from, or ``None``.
        field: Where in that source, as a dotted path such as ``tracks.elbow.keys[3].t``, or ``None``.
        problem: What was found and what was expected.
    """

    exit_code = 2

    def __init__(self, problem: str, *, source: str | None = None, field: str | None = None) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        parts = [p for p in (source, field) if p]
        super().__init__(": ".join([*parts, problem]))

    def with_field(self, field: str) -> InputError:
        """The same error, naming ``field`` instead (the CLI names its flag where the library named a parameter)."""
        renamed = type(self).__new__(type(self))  # the same fields, without re-running a subclass's __init__
        renamed.__dict__.update(self.__dict__)
        renamed.field = field
        parts = [p for p in (self.source, field) if p]
        renamed.args = (": ".join([*parts, self.problem]),)
        return renamed


class OptionError(InputError, ValueError):
    """A parameter of a library call is out of range (``rate``, ``speed``, ...).

    It is a ``ValueError``, as scipy raises for a bad argument, and an :class:`InputError`, so the command line
    reports it as bad input (exit 2) under the name of its flag. ``field`` is the parameter's name; ``source`` may
    name the file the parameter points to (an output path), and does not make ``field`` a field of that file.
    """


class AnimationError(InputError):
    """An animation file is malformed or inconsistent."""


class RobotConfigError(InputError):
    """A robot description file is malformed or inconsistent."""


class UnknownNameError(InputError):
    """A name is not one of the valid choices; the message lists them."""

    def __init__(
        self,
        kind: str,
        name: object,
        valid: Iterable[str],
        *,
        source: str | None = None,
        field: str | None = None,
    ) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        super().__init__(
            f"unknown {kind} {excerpt(repr(name))}; expected one of: {excerpt(', '.join(self.valid), 400)}",
            source=source,
            field=field,
        )


class UnknownOptionError(UnknownNameError, OptionError):
    """A parameter's value is not one of its valid choices (``backend``, ``camera``, ...); the message lists them.

    ``field`` is the parameter's name, as for every :class:`OptionError`.
    """


class JournalInTheWayError(InputError):
    """The journal of an unfinished take is where a new take's journal would go; it is never overwritten.

    Attributes:
        journal: Its path: recovering it into a take, or deleting it, clears the way.
    """

    def __init__(self, journal: str) -> None:
        self.journal = journal
        super().__init__(
            "a journal of an unfinished take is in the way; recover it or delete it", source=journal
        )


class LimitViolationError(InputError):
    """The pre-flight check found setpoints beyond the robot's limits, and clamping was not requested.

    Attributes:
        violations: The violations found (see :class:`player.playback.safety.Violation`).
    """

    def __init__(self, message: str, violations: tuple[object, ...]) -> None:
        self.violations = violations
        super().__init__(message)


class BackendError(PlayerError):
    """A backend (simulator or servo bus) failed."""


class CommunicationError(BackendError):
    """Talking to the servo bus failed (timeouts, corrupt replies, a missing servo) beyond the retry budget."""


class ServosNotFoundError(CommunicationError):
    """Servos of the robot do not answer on the bus, or answer as another model (every one listed at once).

    Attributes:
        port: The serial port searched.
        baud: The baud rate searched at (the servos may be set to another: a scan of every baud rate finds them).
        problems: One phrase per servo, e.g. ``servo 3 (elbow) does not answer``.
    """

    def __init__(self, port: str, baud: int, problems: Iterable[str]) -> None:
        self.port = port
        self.baud = baud
        self.problems = tuple(problems)
        super().__init__(f"{port} at {baud} baud: {'; '.join(self.problems)}")


class ServoHardwareError(BackendError):
    """A servo reported a hardware error (overload, overheating, input voltage, electrical shock...).

    Attributes:
        servo_id: The servo's bus ID.
        joint: The joint it drives.
        bits: The decoded Hardware Error Status bit names.
        port: The serial port of its bus, or ``None``.
    """

    def __init__(self, servo_id: int, joint: str, bits: tuple[str, ...], port: str | None = None) -> None:
        self.servo_id = servo_id
        self.joint = joint
        self.bits = bits
        self.port = port
        # The error latches: only a reboot clears Hardware Error Status (e-manual, Shutdown (63)).
        super().__init__(
            f"servo {servo_id} ({joint}) reported a hardware error: {', '.join(bits) or 'unknown'}; it holds "
            "until the servo reboots: power-cycle it, or send it the Reboot instruction"
        )


class PortBusyError(BackendError):
    """Another process holds the servo bus; only one player may write to a bus at a time."""

    exit_code = 2


class KinematicsError(PlayerError):
    """Inverse kinematics could not follow a pose track (unreachable targets, branch flips)."""

    exit_code = 2


class NotSupportedError(PlayerError):
    """The backend or servo cannot do what was asked (for example compliant mode on a servo without it)."""

    exit_code = 2


def install_hint(extra: str) -> str:
    """The one way every message says how to install an optional extra."""
    return f"pip install 'servo-player[{extra}]'"


class MissingDependencyError(NotSupportedError):
    """An optional dependency is not installed (exit 2, like all that is missing before anything runs).

    Attributes:
        package: The missing distribution, e.g. ``av``.
        extra: The extra of servo-player that installs it, e.g. ``preview``.
    """

    def __init__(self, what: str, package: str, extra: str, alternative: str = "") -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{what} needs {package}, which is not installed: {install_hint(extra)}{alternative}"
        )


class NoVideoEncoderError(MissingDependencyError):
    """No H.264 encoder is installed (neither PyAV nor a system ffmpeg); PNG frames into a folder need none.

    Attributes:
        out: The video file that cannot be encoded.
    """

    def __init__(self, out: str) -> None:
        self.out = out
        super().__init__(
            f"encoding {out} (H.264)",
            "PyAV",
            "preview",
            "; or a system ffmpeg on PATH (apt install ffmpeg); or write PNG frames to a folder instead",
        )


class RenderError(PlayerError):
    """A preview cannot be rendered or encoded here: no offscreen OpenGL, no video encoder, an encoder failure."""


class WriteFailedError(PlayerError):
    """A file written as the work goes (a take's journal) failed mid-way: a full disk, a drive pulled out.

    Attributes:
        source: The file.
        reason: The operating system's words (``No space left on device``).
    """

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: cannot write: {reason}")


class PlayerWarning(UserWarning):
    """Something the user should know that does not stop the work (a normalised quaternion, a clamp)."""
