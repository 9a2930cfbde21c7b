"""The one signal guard: what SIGINT and SIGTERM do, and keeping them from cutting a bus's connect or close in half.

- :func:`handled` and :func:`smooth_stop` (around a run): the signals call a handler (a smooth stop; a second
  Ctrl-C aborts), and the previous handlers come back afterwards.

A servo bus is unsafe only in the middle of a sequence: torque on but the watchdog not yet armed, the watchdog
disarmed on three servos of six. ``open()`` and ``close()`` of a backend are such sequences, and the command line
installs its own handlers (smooth stop on SIGINT/SIGTERM) only *between* them. So, around those sequences:

- :func:`sigterm_raises` (around a connect): SIGTERM with its default action would kill the process on the spot;
  it raises KeyboardInterrupt instead, so the connect's cleanup runs (torque back off, watchdog disarmed).
- :func:`signals_deferred` (around a close or a cleanup): SIGINT and SIGTERM wait until the bus is safe, then act
  as they would have (KeyboardInterrupt, the handler that was installed, or the default action).

All of them do nothing outside the main thread (only it may set signal handlers).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from types import FrameType
from typing import Any

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, a SIGTERM that would kill the process raises KeyboardInterrupt instead."""
    if not _main_thread() or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield  # someone already handles SIGTERM (the CLI's smooth stop, a test harness)
        return
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM are held; on leaving it they act as they would have."""
    if not _main_thread():
        yield
        return
    received: list[int] = []
    previous: dict[int, Any] = {sig: signal.getsignal(sig) for sig in _SIGNALS}
    for sig in _SIGNALS:
        signal.signal(sig, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)
        for signum in dict.fromkeys(received):
            handler = previous[signum]
            if callable(handler):
                handler(signum, None)  # e.g. KeyboardInterrupt, or the CLI's stop request
            elif handler is signal.SIG_DFL:
                os.kill(os.getpid(), signum)  # the default action (SIGTERM: exit), now that the bus is safe


@contextlib.contextmanager
def handled(handler: Callable[[int], None], signals: Sequence[int] = _SIGNALS) -> Iterator[None]:
    """Within the block, each of ``signals`` calls ``handler(signum)``; the previous handlers return after it.

    Outside the main thread (where handlers cannot be set) the block runs unguarded.
    """
    if not _main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, lambda signum, frame: handler(signum)) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


class StopRequest(threading.Event):
    """A stop request: set by SIGINT or SIGTERM within :func:`smooth_stop` (pass it as ``stop=`` to a run).

    Attributes:
        signals: The signals received, in order (the caller can exit as the shell expects: 128 + the first).
    """

    def __init__(self) -> None:
        super().__init__()
        self.signals: list[int] = []


@contextlib.contextmanager
def smooth_stop(request_stop: Callable[[], None] | None = None) -> Iterator[StopRequest]:
    """Within the block, SIGINT and SIGTERM ask for a smooth stop; a second one raises KeyboardInterrupt (the abort).

    For a script as for the command line::

        with smooth_stop() as stop:
            summary = play(the_plan, backend, stop=stop)  # Ctrl-C: decelerate to rest, then return
        if stop.signals:
            sys.exit(128 + stop.signals[0])

    Args:
        request_stop: Also called on the first signal (a run's ``request_stop``), or None.

    Yields:
        The :class:`StopRequest`: an event set on the first signal, with the signals received.
    """
    stop = StopRequest()

    def handler(signum: int) -> None:
        stop.signals.append(signum)
        if len(stop.signals) > 1:
            raise KeyboardInterrupt
        stop.set()
        if request_stop is not None:
            request_stop()

    with handled(handler):
        yield stop
