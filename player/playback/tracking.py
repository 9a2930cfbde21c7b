"""The tracking watch: a joint that stays too far from its command for too long is reported the moment it happens.

A servo follows its command late: by its lag (``lag_s``), plus half a tick for the controller's hold. Comparing
the measured position with the command just sent would therefore see ``lag x speed`` of error on every fast move
(8 degrees at 180 deg/s on the shipped arm) and trip on motion that is perfectly fine. The watch compares each
measured position with the command the servo got ``lag_s + dt / 2`` earlier (linearly interpolated between two
ticks), so what is left is what the servo failed to do: a joint blocked by an obstacle, a stalled or unpowered
servo, a slipping gear.

A joint is beyond its tolerance when ``|measured - delayed command| > tolerance``: the robot file's
``tracking_tolerance``, or by default :func:`default_tolerance` = ``lag x velocity limit + margin``
(:data:`MARGIN_RAD`, :data:`MARGIN_M`), with the lag taken as :data:`DEFAULT_LAG_S` while the joint is not
calibrated (then the command is not delayed either, beyond the half tick). Beyond it for ``tracking_time_s`` in a
row (counted in ticks sent), the watch raises one :class:`TrackingEvent` for that joint (once per run); the loop
warns with it, and on ``on_tracking_error: stop`` brings the run to the usual smooth stop.

Per tick it costs a few float operations per joint: no numpy, no allocation beyond keeping the command list.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from player.errors import PlayerWarning
from player.robot import JointSpec, Robot

__all__ = [
    "DEFAULT_LAG_S",
    "MARGIN_M",
    "MARGIN_RAD",
    "TrackingEvent",
    "TrackingWarning",
    "TrackingWatch",
    "default_tolerance",
]

#: The lag (s) a joint without a measured ``lag_s`` is assumed to have, for its default tolerance: the high end of
#: hobby servos (8-105 ms were measured on third-party models).
DEFAULT_LAG_S = 0.1
#: What a hinge's default tolerance adds to lag x velocity limit (rad): 3 degrees, for gravity sag and overshoot.
MARGIN_RAD = math.radians(3.0)
#: What a slide's default tolerance adds (m).
MARGIN_M = 0.003


def default_tolerance(joint: JointSpec) -> float:
    """The tolerance (rad; m) of a joint without ``tracking_tolerance``: lag x velocity limit + margin."""
    lag = DEFAULT_LAG_S if joint.lag_s is None else joint.lag_s
    return lag * joint.velocity_limit + (MARGIN_M if joint.kind == "slide" else MARGIN_RAD)


@dataclass(frozen=True)
class TrackingEvent:
    """A joint that stayed beyond its tolerance for the robot's ``tracking_time_s``.

    Attributes:
        joint: The joint.
        error: Measured minus the delayed command when reported (rad; m).
        tolerance: Its tolerance (rad; m).
        duration_s: How long it had been beyond it (s).
        t: The animation time when reported (s; negative during the soft start).
        action: ``warn`` (the run goes on) or ``stop`` (the run stops smoothly).
        unit: The joint's display unit, and ``per_unit`` its size in SI.
        per_unit: SI per display unit (``error / per_unit`` is in ``unit``).
    """

    joint: str
    error: float
    tolerance: float
    duration_s: float
    t: float
    action: str
    unit: str = "deg"
    per_unit: float = math.pi / 180.0

    def describe(self) -> str:
        """One line for people, in the joint's unit."""
        what = (
            "stopping (on_tracking_error: stop)"
            if self.action == "stop"
            else "going on (on_tracking_error: warn)"
        )
        side = "ahead of" if self.error > 0 else "behind"
        return (
            f"tracking: {self.joint} is {abs(self.error) / self.per_unit:.3g} {self.unit} {side} its command "
            f"(tolerance {self.tolerance / self.per_unit:.3g} {self.unit}) for {self.duration_s * 1e3:.0f} ms, "
            f"at t = {self.t:.3f} s; {what}"
        )


#: What :meth:`TrackingWatch.update` returns on a tick without news.
NO_EVENTS: tuple[TrackingEvent, ...] = ()


class TrackingWarning(PlayerWarning):
    """The warning a :class:`TrackingEvent` is reported through (``.event`` holds it)."""

    def __init__(self, event: TrackingEvent) -> None:
        super().__init__(event.describe())
        self.event = event


class TrackingWatch:
    """Watches measured positions against the delayed commands, tick by tick.

    Args:
        robot: The robot: each joint's ``lag_s`` and ``tracking_tolerance``, ``tracking_time_s`` and
            ``on_tracking_error``.
        dt: The control period (s).
        initial: The positions (SI, robot order) before the first command: the history the first ticks compare to.
    """

    def __init__(self, robot: Robot, dt: float, initial: Sequence[float]) -> None:
        joints = robot.joints
        self.action = robot.on_tracking_error
        self.dt = dt
        self.tolerances = [
            j.tracking_tolerance if j.tracking_tolerance is not None else default_tolerance(j) for j in joints
        ]
        # Delay in ticks: the servo's lag plus the hold's half tick, split into whole ticks and a fraction.
        delays = [((j.lag_s or 0.0) + dt / 2) / dt for j in joints]
        self._whole = [int(d) for d in delays]
        self._frac = [d - int(d) for d in delays]
        self._size = max(self._whole) + 2
        self._params = list(zip(range(len(joints)), self._whole, self._frac, self.tolerances, strict=True))
        self._history: list[Sequence[float]] = [list(initial)] * self._size
        self._k = -1
        self._ticks_needed = max(1, math.ceil(robot.tracking_time_s / dt - 1e-9))
        self._over = [0] * len(joints)
        self._reported = [False] * len(joints)
        self._units = [j.readable for j in joints]  # deg, or mm for a slide: as limit violations are told
        self._names = [j.name for j in joints]
        #: The largest |error| seen per joint (rad; m), against the delayed command.
        self.worst = [0.0] * len(joints)
        #: Ticks each joint spent beyond its tolerance.
        self.ticks_beyond = [0] * len(joints)
        #: Every event raised, in order.
        self.events: list[TrackingEvent] = []

    def update(
        self, t: float, command: Sequence[float], measured: Sequence[float]
    ) -> Sequence[TrackingEvent]:
        """Record the command just sent and check the position measured before it; return the new events.

        Args:
            t: The tick's animation time (s).
            command: The command sent this tick (SI, robot order).
            measured: The position read this tick, before the command was sent.
        """
        self._k += 1
        k, size, history, over, worst = self._k, self._size, self._history, self._over, self.worst
        history[k % size] = command
        new: list[TrackingEvent] | None = None
        for j, whole, frac, tolerance in self._params:
            a = history[(k - whole) % size][j]
            error = measured[j] - (a + frac * (history[(k - whole - 1) % size][j] - a))
            beyond = error if error > 0 else -error
            if beyond > worst[j]:
                worst[j] = beyond
            if beyond <= tolerance:
                over[j] = 0
                continue
            over[j] += 1
            self.ticks_beyond[j] += 1
            if over[j] >= self._ticks_needed and not self._reported[j]:
                self._reported[j] = True
                unit, per_unit = self._units[j]
                event = TrackingEvent(
                    self._names[j],
                    error,
                    self.tolerances[j],
                    over[j] * self.dt,
                    t,
                    self.action,
                    unit,
                    per_unit,
                )
                self.events.append(event)
                new = [event] if new is None else [*new, event]
        return NO_EVENTS if new is None else new
