"""Clocks and the fixed-rate ticker: absolute deadlines ``t0 + k*dt``, never "now + dt".

The playback loop samples the animation at each tick's *scheduled* time, so jitter in when a tick runs never
shows up as jitter in what is commanded. A :class:`FakeClock` makes playback deterministic (and as fast as the
backend allows) in tests and in fast runs.
"""

from __future__ import annotations

import time
from typing import NamedTuple, Protocol


class Clock(Protocol):
    """A monotonic time source that can wait for an absolute deadline."""

    def now(self) -> float:
        """Return the current time in seconds (monotonic, arbitrary origin)."""
        ...

    def sleep_until(self, deadline: float) -> None:
        """Return once ``now() >= deadline`` (immediately if it already is)."""
        ...


class MonotonicClock:
    """The real clock: ``time.perf_counter`` with sleep-then-spin waiting.

    ``time.sleep`` wakes up late by tens to hundreds of microseconds on a loaded machine, so the clock sleeps
    until ``spin_s`` before the deadline and busy-waits the rest. A larger ``spin_s`` lowers lateness and costs
    CPU (about ``spin_s * rate`` of a core).

    Args:
        spin_s: How long before a deadline to stop sleeping and start spinning (s).
    """

    def __init__(self, spin_s: float = 0.0003) -> None:
        self.spin_s = spin_s

    def now(self) -> float:
        """Return ``time.perf_counter()``."""
        return time.perf_counter()

    def sleep_until(self, deadline: float) -> None:
        """Sleep, then spin, until ``deadline``."""
        remaining = deadline - time.perf_counter() - self.spin_s
        if remaining > 0:
            time.sleep(remaining)
        while time.perf_counter() < deadline:
            pass


class FakeClock:
    """A clock that only moves when asked to wait: deterministic and instant.

    Args:
        start: The initial time (s).
    """

    def __init__(self, start: float = 0.0) -> None:
        self._now = start

    def now(self) -> float:
        """Return the fake time."""
        return self._now

    def sleep_until(self, deadline: float) -> None:
        """Jump to ``deadline`` if it is in the future."""
        if deadline > self._now:
            self._now = deadline

    def advance(self, seconds: float) -> None:
        """Move time forward (simulates work that takes time)."""
        self._now += seconds


class Tick(NamedTuple):
    """One tick of a :class:`Ticker`.

    Attributes:
        number: Tick number k since the ticker started (skipped ticks are not reused).
        deadline: Its scheduled time ``t0 + k*dt`` on the clock.
        lateness: How late the tick started (s, >= 0).
        missed: How many ticks were skipped just before this one.
    """

    number: int
    deadline: float
    lateness: float
    missed: int


class Ticker:
    """A fixed-rate schedule with absolute deadlines.

    Late policy: a tick that starts after its deadline is *late* and its lateness is reported. When a tick starts
    a whole period or more late, the ticks it overran are *missed*: they are skipped (and counted) rather than
    run in a burst, and the schedule stays on ``t0 + k*dt``. Callers sample their motion at the scheduled time of
    the tick they run, so a stall delays motion but never distorts it.

    Args:
        clock: The clock to wait on.
        period: The tick period dt (s).
    """

    def __init__(self, clock: Clock, period: float) -> None:
        if not period > 0:
            raise ValueError(f"period: expected a positive period (s), found {period}")
        self.clock = clock
        self.period = period
        self.t0 = clock.now()
        self._next = 0

    def wait(self) -> Tick:
        """Wait for the next deadline and return the tick."""
        k = self._next
        deadline = self.t0 + k * self.period
        self.clock.sleep_until(deadline)
        now = self.clock.now()
        lateness = now - deadline
        missed = 0
        if lateness >= self.period:
            missed = int(lateness // self.period)
            k += missed
            deadline = self.t0 + k * self.period
            lateness = now - deadline
        self._next = k + 1
        return Tick(k, deadline, max(lateness, 0.0), missed)
