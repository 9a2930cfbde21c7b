"""Atomic file writes: a reader, or a crash, sees the old file or the complete new one, never half of one.

Used for everything the player writes that a person keeps: saved animations, taught takes, robot drafts, CSVs.

What an output may replace: a regular file, or a path where nothing is yet. A FIFO, a device node, a socket or a
folder is refused (:func:`output_target`): the atomic rename would turn it into a regular file, and as root
``/dev/null`` would be gone. A symlink is written *through*: its target (at the end of the chain) is replaced, and
the link stays a link, as ``open(path, "w")`` would treat it; the target obeys the same rule.

Streams (the logs of a run) are different: they are written as the run goes, never renamed, so they may also go
to a FIFO or a terminal (``/dev/stdout``); :func:`open_stream` opens one.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

from player.errors import InputError


@contextmanager
def atomic_write(path: str | os.PathLike[str]) -> Iterator[TextIO]:
    """Open a temporary file beside ``path`` for writing text; on success fsync it and rename it over ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was.

    ``path`` may be a symlink: its target is replaced (see the module's docstring).

    Raises:
        InputError: When ``path`` is neither a regular file nor absent (:func:`output_target`).
        OSError: When the file cannot be created, written or renamed.
    """
    target = output_target(path)
    fd, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(
            fd, 0o666 & ~current_umask()
        )  # mkstemp makes it 0600; an output gets what `open` would give
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp_name, target)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise
    fsync_directory(target.parent)


def current_umask() -> int:
    """The process's file-creation mask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path) as handle:
        handle.write(text)


def fsync_directory(folder: str | os.PathLike[str]) -> None:
    """Make a create, rename or unlink in ``folder`` durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def kind_of(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, in words (for messages)."""
    kinds = (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def output_target(path: str | os.PathLike[str]) -> Path:
    """The file a write to ``path`` replaces: ``path`` itself, or the target at the end of its symlinks.

    Raises:
        InputError: Naming ``path`` when that target exists and is not a regular file (a device node, a FIFO, a
            socket, a folder), or when the symlinks cannot be followed (a loop).
    """
    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise InputError(f"cannot be written: {exc.strerror or exc}", source=str(path)) from None
    if stat.S_ISREG(mode):
        return target
    via = f" (through the symlink to {target})" if target != given else ""
    raise InputError(
        f"is {kind_of(mode)}{via}; an output replaces only a regular file or creates a new one",
        source=str(path),
    )


def open_stream(path: str | os.PathLike[str]) -> tuple[TextIO, bool]:
    """Open ``path`` to stream text to it as a run goes; return the handle and whether it is a regular file.

    A regular file (or a new one) is truncated and written in place; a FIFO or a character device (a terminal,
    ``/dev/stdout``, ``/dev/null``) is written to as it is. A FIFO that no process reads is refused, as it would
    block the run at its first line. Only a regular file is worth an ``fsync``.

    Raises:
        InputError: Naming ``path`` when it is a folder, a block device or a socket, when a FIFO has no reader, or
            when it cannot be opened.
    """
    try:
        mode: int | None = os.stat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise InputError(f"cannot be written: {exc.strerror or exc}", source=str(path)) from None
    if mode is not None and not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode) or stat.S_ISCHR(mode)):
        raise InputError(
            f"is {kind_of(mode)}; expected a file, a FIFO or a terminal to stream to", source=str(path)
        )
    flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0)
    fifo = mode is not None and stat.S_ISFIFO(mode)
    try:
        fd = os.open(path, flags | (os.O_NONBLOCK if fifo else 0), 0o666)
    except OSError as exc:
        if fifo and exc.errno == errno.ENXIO:
            raise InputError(
                "is a FIFO that no process reads; start its reader first", source=str(path)
            ) from None
        raise InputError(f"cannot be written: {exc.strerror or exc}", source=str(path)) from None
    if fifo:
        os.set_blocking(fd, True)
    regular = stat.S_ISREG(os.fstat(fd).st_mode)
    return os.fdopen(fd, "w", encoding="utf-8", newline=""), regular
