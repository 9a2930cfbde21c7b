"""A single-writer lock on a serial port, so that two players never fight over one servo bus.

The lock is ``fcntl.flock`` on ``/tmp/player-<device>.lock`` (``<device>`` is the port's real path with ``/``
replaced by ``-``, so ``/dev/serial/by-id/...`` and ``/dev/ttyUSB0`` share one lock). The kernel releases it when
the holder exits, even after a crash, so a stale file never blocks anyone. The holder writes its pid into the
file for the error message of the next comer.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from player.errors import PortBusyError

LOCK_DIR = Path("/tmp")


def lock_path(port: str, lock_dir: Path = LOCK_DIR) -> Path:
    """The lock file guarding ``port``."""
    real = os.path.realpath(port)
    return lock_dir / ("player-" + real.strip("/").replace("/", "-") + ".lock")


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
            PortBusyError: When another process (or another backend in this one) holds it; names its pid.
        """
        if self._fd is not None:
            return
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
            os.fchmod(fd, 0o666)  # let other users take the lock after us despite the umask
        except OSError:
            pass
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def release(self) -> None:
        """Release the lock (no-op when not held). The file stays: unlinking it would race with a new holder."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None
