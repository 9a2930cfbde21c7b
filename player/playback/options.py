"""How to play: the playback options and their bounds, in the library's own parameter names."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from player.errors import OptionError

if TYPE_CHECKING:
    from player.robot import Robot

END_POSES = ("hold", "home")
#: The lowest control rate (Hz): below it one tick's step is a jump that a servo makes at its own full speed,
#: whatever the per-tick speed limit says.
MIN_RATE_HZ = 10.0
#: The highest control rate (Hz): what the clock holds on a busy 2-core host (see the playback benchmark) and
#: more than a Dynamixel bus carries for one servo at 4.5 Mbps; beyond it a run only misses ticks.
MAX_RATE_HZ = 2000.0
#: The most animation ticks one run may have (about 28 hours at 100 Hz); more is a typo in the rate, the speed or
#: the loop count, and would only be found out of memory or after hours of pre-flight.
MAX_TICKS = 10_000_000


@dataclass(frozen=True)
class PlaybackOptions:
    """How to play.

    Attributes:
        rate: Control rate (Hz).
        speed: Time scale: 2 plays twice as fast.
        loops: How many times to play the [start, end] span; ``math.inf`` loops until stopped (an installation's
            show). Memory stays constant however long the run.
        start: Animation time to start from (s).
        end: Animation time to end at (s); None means the animation's duration.
        lead_s: Per-joint lead (s of wall-clock time, robot order): each joint's setpoint is sampled that much
            ahead, to cancel the servo's lag; on the animation clock that is ``lead_s * speed``. None for no lead.
        lead: The lead as a person gives it, resolved against the robot by :meth:`for_robot` (which
            :func:`~player.playback.session.plan` calls): ``"auto"`` (each joint's measured ``lag_s``), or a number
            of seconds for every joint; None to use ``lead_s`` as it is.
        end_pose: ``hold`` (keep the last frame) or ``home`` (ramp to the robot's home pose).
        gravity_feedforward: Offset the animated joints' setpoints by the servo's gravity sag (see
            :mod:`player.kinematics.gravity`).
    """

    rate: float = 100.0
    speed: float = 1.0
    loops: float = 1
    start: float = 0.0
    end: float | None = None
    lead_s: tuple[float, ...] | None = None
    end_pose: str = "hold"
    gravity_feedforward: bool = False
    lead: str | float | None = None

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return 1.0 / self.rate

    def validate(self) -> None:
        """Raise :class:`~player.errors.OptionError` (a ``ValueError``) naming the parameter out of range."""
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise OptionError(f"expected a positive rate in Hz, found {self.rate}", field="rate")
        if self.rate < MIN_RATE_HZ:
            raise OptionError(
                f"expected a control rate of at least {MIN_RATE_HZ:g} Hz, found {self.rate:g}", field="rate"
            )
        if self.rate > MAX_RATE_HZ:
            raise OptionError(
                f"expected a control rate of at most {MAX_RATE_HZ:g} Hz, found {self.rate:g}", field="rate"
            )
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise OptionError(f"expected a positive time scale, found {self.speed}", field="speed")
        if not (self.loops >= 1 and (math.isinf(self.loops) or float(self.loops).is_integer())):
            raise OptionError(
                f"expected a whole number of loops, at least 1, or inf, found {self.loops}", field="loops"
            )
        if not (math.isfinite(self.start) and self.start >= 0):
            raise OptionError(f"expected a time >= 0 s, found {self.start}", field="start")
        if self.end is not None and not (math.isfinite(self.end) and self.end > self.start):
            raise OptionError(
                f"expected a time after the start ({self.start} s), found {self.end}", field="end"
            )
        if self.end_pose not in END_POSES:
            raise OptionError(
                f"expected one of {', '.join(END_POSES)}, found {self.end_pose!r}", field="end_pose"
            )
        if self.lead_s is not None and not all(math.isfinite(s) and 0.0 <= s <= 1.0 for s in self.lead_s):
            raise OptionError(f"expected leads between 0 and 1 s, found {self.lead_s}", field="lead_s")
        if self.lead is not None:
            _lead_seconds(self.lead)

    def for_robot(self, robot: Robot) -> PlaybackOptions:
        """These options with ``lead`` resolved into ``lead_s`` for ``robot`` (unchanged without ``lead``).

        Raises:
            OptionError: ``lead`` is ``"auto"`` and a joint has no measured ``lag_s``, or ``lead`` is not
                ``"auto"`` nor a number of seconds from 0 to 1 (field ``lead``).
        """
        if self.lead is None:
            return self
        seconds = _lead_seconds(self.lead)
        if seconds is not None:
            return replace(self, lead=None, lead_s=(seconds,) * len(robot.joints))
        if robot.uncalibrated:
            raise OptionError(
                f"expected a measured lag_s for every joint of robot {robot.name} ({robot.source}), found none for "
                f"{', '.join(robot.uncalibrated)}: measure them with `player calibrate` (or write each joint's "
                "lag_s, in seconds, by hand), or give the lead in seconds",
                field="lead",
            )
        return replace(self, lead=None, lead_s=tuple(j.lag_s or 0.0 for j in robot.joints))


def _lead_seconds(lead: str | float) -> float | None:
    """The lead in seconds, or None for ``"auto"``."""
    if lead == "auto":
        return None
    try:
        seconds = float(lead)
    except (TypeError, ValueError):
        raise OptionError(f"expected auto or a number of seconds, found {lead!r}", field="lead") from None
    if not (math.isfinite(seconds) and 0 <= seconds <= 1.0):
        raise OptionError(f"expected a lead between 0 and 1 s, found {lead}", field="lead")
    return seconds
