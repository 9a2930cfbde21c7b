"""A single-writer lock on a serial port, so that two players never fight over one servo bus.

The lock is ``fcntl.flock`` on ``/tmp/player-<device>.lock`` (``<device>`` is the port's real path with ``/``
replaced by ``-``, so ``/dev/serial/by-id/...`` and ``/dev/ttyUSB0`` share one lock). The kernel releases it when
the holder exits, even after a crash, so a stale file never blocks anyone. The holder writes its pid into the
file for the error message of the next comer, and removes the file when it releases the lock (so that lock files
of emulator ptys, ``/dev/pts/N``, do not pile up): a newcomer that locked a file just unlinked notices that the
path no longer names its file and starts again.

Only a serial device gets a lock: a missing path, a regular file (a YAML file given as the port) or a device
that is not a terminal (``/dev/null``) is refused first, as bad input, without creating anything.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
from pathlib import Path

from player.errors import InputError, PortBusyError

LOCK_DIR = Path("/tmp")


def lock_path(port: str, lock_dir: Path = LOCK_DIR) -> Path:
    """The lock file guarding ``port``."""
    real = os.path.realpath(port)
    return lock_dir / ("player-" + real.strip("/").replace("/", "-") + ".lock")


def check_serial_device(port: str) -> None:
    """Refuse ``port`` unless it is an existing terminal device (a serial adapter, a UART, a pty).

    Raises:
        InputError: Missing, not a device, not a terminal, or no permission (with what to do about it).
    """
    hint = "`ls /dev/ttyUSB* /dev/ttyACM* /dev/serial/by-id/` lists serial ports"
    try:
        mode = os.stat(port).st_mode
    except FileNotFoundError:
        raise InputError(f"no such device (is the adapter plugged in? {hint})", source=port) from None
    except OSError as exc:
        raise InputError(f"cannot use this port: {exc.strerror}", source=port) from None
    if not stat.S_ISCHR(mode):
        kind = (
            "a folder" if stat.S_ISDIR(mode) else "a regular file" if stat.S_ISREG(mode) else "not a device"
        )
        raise InputError(f"is {kind}, not a serial port ({hint})", source=port)
    try:
        fd = os.open(port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as exc:
        if exc.errno in (errno.EACCES, errno.EPERM):
            raise InputError(
                "permission denied (add yourself to the dialout group: sudo usermod -aG dialout $USER, "
                "then log in again)",
                source=port,
            ) from None
        raise InputError(f"cannot open: {exc.strerror}", source=port) from None
    try:
        terminal = os.isatty(fd)
    finally:
        os.close(fd)
    if not terminal:
        raise InputError(f"is a device but not a serial port (not a terminal; {hint})", source=port)


class PortLock:
    """An exclusive, non-blocking lock on one serial port (a plain class: it has a lifecycle).

    Args:
        port: The serial device path.
        lock_dir: Where lock files live.
    """

    def __init__(self, port: str, lock_dir: Path = LOCK_DIR) -> None:
        self.port = port
        self.path = lock_path(port, lock_dir)
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> None:
        """Take the lock (no-op when already held).

        Raises:
            InputError: The port is not a serial device (nothing is created then).
            PortBusyError: When another process (or another backend in this one) holds it; names its pid.
        """
        if self._fd is not None:
            return
        check_serial_device(self.port)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(fd)
                os.close(fd)
                who = f"pid {holder}" if holder else "another process"
                raise PortBusyError(
                    f"{self.port} is in use by another player ({who}; lock {self.path}); "
                    "stop it first: only one program may drive a servo bus"
                ) from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # the previous holder unlinked it between our open and our flock: take the new file
        try:
            os.fchmod(fd, 0o666)  # let other users take the lock after us despite the umask
        except OSError:
            pass
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def release(self) -> None:
        """Release the lock and remove its file (no-op when not held); see the module doc for the race."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            try:
                if os.stat(self.path).st_ino == os.fstat(fd).st_ino:
                    os.unlink(self.path)  # while still holding it: a newcomer re-checks the path
            except OSError:
                pass
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None
