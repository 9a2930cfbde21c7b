"""Falling behind: the one rule by which `play` and `puppet` decide that the host cannot keep the control rate.

Each second of deadlines is judged on its own: more than :data:`OVERRUN_SHARE` of its ticks missed makes it a
second behind; :data:`OVERRUN_SECONDS` such seconds in a row are an overrun (a brief stall of the host is not),
and every further second behind adds to it. A run with an overrun ends with exit status 1.
"""

from __future__ import annotations

#: Falling behind: a second of ticks in which more than this share were missed...
OVERRUN_SHARE = 0.25
#: ...this many seconds in a row is an overrun, reported as it starts (a brief stall of the host is not).
OVERRUN_SECONDS = 3


class OverrunWatch:
    """Counts the seconds a loop spent in a sustained overrun.

    Args:
        dt: The control period (s).
    """

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self._per_second = max(1, round(1.0 / dt))
        self._start = 0
        self._missed = 0
        self._behind = 0
        #: Seconds of the run spent in a sustained overrun.
        self.overrun_s = 0

    def tick(self, number: int, missed: int) -> bool:
        """Take tick ``number`` and the ticks it skipped; True once, when the first overrun starts (warn then)."""
        self._missed += missed
        if number - self._start < self._per_second:
            return False
        share = self._missed > OVERRUN_SHARE * (number - self._start)
        self._behind = self._behind + 1 if share else 0
        self._start, self._missed = number, 0
        if self._behind < OVERRUN_SECONDS:
            return False
        self.overrun_s += OVERRUN_SECONDS if self._behind == OVERRUN_SECONDS else 1
        return self._behind == OVERRUN_SECONDS and self.overrun_s == OVERRUN_SECONDS

    def describe(self) -> str:
        """The warning as an overrun starts."""
        return (
            f"falling behind: more than {OVERRUN_SHARE:.0%} of the ticks missed for {OVERRUN_SECONDS} s at "
            f"{1.0 / self.dt:g} Hz (the host or the bus cannot keep this rate)"
        )
