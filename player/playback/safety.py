"""Safety at the last boundary: the pre-flight check, the per-tick limiter, and the start and stop ramps.

Every setpoint passes :meth:`SafetyFilter.apply` right before it leaves the process, whatever produced it
(a file, IK, a live input later). The filter clamps to the position limits and limits each per-tick step so
that speed and acceleration stay within the robot's limits, braking early enough never to hit a position limit
at speed.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from typing import NamedTuple

from player.errors import PlayerWarning
from player.robot import JointSpec

#: Differences below this (rad) are "the same pose" (a 4096-count encoder step is 1.5e-3 rad).
POSE_TOLERANCE_RAD = 1e-3
#: Nominal duration of a safe stop (s); joints faster than their acceleration limit allows take longer.
STOP_TIME_S = 0.3
_EPS = 1e-9


class Violation(NamedTuple):
    """A stretch of the motion that breaks a limit.

    Attributes:
        joint: Joint name.
        kind: ``position``, ``velocity`` or ``acceleration``.
        start: Animation time where it starts (s).
        end: Animation time where it ends (s).
        time: Animation time of the worst value (s).
        value: The worst value (rad, rad/s or rad/s^2).
        limit: The limit it breaks (same unit, signed: the bound that was crossed).
        unit: The unit :meth:`describe` speaks (``deg``, or ``mm`` for a slide joint).
        per_unit: The SI size of one ``unit`` (rad or m).
    """

    joint: str
    kind: str
    start: float
    end: float
    time: float
    value: float
    limit: float
    unit: str = "deg"
    per_unit: float = math.pi / 180.0

    def describe(self) -> str:
        """One line for people, in degrees (millimetres for a slide joint)."""
        unit = self.unit + {"position": "", "velocity": "/s", "acceleration": "/s^2"}[self.kind]
        span = (
            f"t={self.time:.3f} s"
            if self.end - self.start < 1e-9
            else f"t={self.time:.3f} s (in {self.start:.3f}-{self.end:.3f} s)"
        )
        return (
            f"{self.joint}: {self.kind} {self.value / self.per_unit:.2f} {unit} at {span} "
            f"exceeds the limit {self.limit / self.per_unit:.2f} {unit}"
        )


def preflight(
    sample: Callable[[float], Sequence[float]],
    joints: Sequence[JointSpec],
    times: Sequence[float],
    dt: float,
) -> list[Violation]:
    """Sample a motion at the control rate and list every limit violation, grouped into intervals.

    Args:
        sample: Returns the commanded positions (rad, one per joint in ``joints``) at an animation time.
        joints: The joints, with their limits.
        times: The animation times of consecutive ticks (their wall-clock spacing is ``dt``).
        dt: The control period (s); velocity and acceleration are finite differences over it.

    Returns:
        The violations, ordered by joint then time.
    """
    n = len(joints)
    found: list[list[Violation]] = [[] for _ in range(n)]
    prev: list[float] | None = None
    prev_v: list[float] | None = None
    for t in times:
        q = list(sample(t))
        v = [(q[j] - prev[j]) / dt for j in range(n)] if prev is not None else None
        a = [(v[j] - prev_v[j]) / dt for j in range(n)] if (v is not None and prev_v is not None) else None
        for j, spec in enumerate(joints):
            if q[j] > spec.upper + _EPS or q[j] != q[j]:  # NaN is no position at all
                _add(found[j], spec, "position", t, q[j], spec.upper, dt)
            elif q[j] < spec.lower - _EPS:
                _add(found[j], spec, "position", t, q[j], spec.lower, dt)
            if v is not None and abs(v[j]) > spec.velocity_limit * (1 + 1e-6) + _EPS:
                _add(found[j], spec, "velocity", t, v[j], math.copysign(spec.velocity_limit, v[j]), dt)
            if a is not None and abs(a[j]) > spec.acceleration_limit * (1 + 1e-6) + _EPS:
                _add(
                    found[j],
                    spec,
                    "acceleration",
                    t,
                    a[j],
                    math.copysign(spec.acceleration_limit, a[j]),
                    dt,
                )
        prev, prev_v = q, v
    return [v for per_joint in found for v in sorted(per_joint, key=lambda x: (x.kind, x.start))]


class MovingEnd(NamedTuple):
    """A joint still moving when the motion ends (its last key reached at speed).

    Attributes:
        joint: Joint name.
        speed: Its speed at the last tick (rad/s).
        overshoot: How far past the last frame the safety filter's stop at the acceleration limit carries it
            before it returns (rad): about v^2 / 2a.
        unit: The unit :meth:`describe` speaks (``deg``, or ``mm`` for a slide joint).
        per_unit: The SI size of one ``unit``.
    """

    joint: str
    speed: float
    overshoot: float
    unit: str = "deg"
    per_unit: float = math.pi / 180.0

    def describe(self) -> str:
        """One line for people, in degrees (millimetres for a slide joint)."""
        return (
            f"{self.joint} is still moving at {abs(self.speed) / self.per_unit:.1f} {self.unit}/s when the "
            f"animation ends: it is stopped at its acceleration limit and may pass the last key by up to "
            f"{self.overshoot / self.per_unit:.2f} {self.unit} (to end at rest, repeat the last key a little later)"
        )


def moving_at_end(
    sample: Callable[[float], Sequence[float]], joints: Sequence[JointSpec], times: Sequence[float], dt: float
) -> list[MovingEnd]:
    """The joints whose commanded speed at the last tick cannot be shed within one tick at their limit."""
    if len(times) < 2:
        return []
    last, before = list(sample(times[-1])), list(sample(times[-2]))
    found = []
    for j, spec in enumerate(joints):
        speed = (last[j] - before[j]) / dt
        # Faster than the speed limit is a violation that preflight() lists already.
        if spec.acceleration_limit * dt * (1 + 1e-6) < abs(speed) <= spec.velocity_limit:
            found.append(
                MovingEnd(spec.name, speed, speed * speed / (2 * spec.acceleration_limit), *spec.readable)
            )
    return found


def _add(
    found: list[Violation], joint: JointSpec, kind: str, t: float, value: float, limit: float, dt: float
) -> None:
    """Append a violation, merging it with the previous one of the same kind when they are adjacent ticks."""
    for i in range(len(found) - 1, -1, -1):
        last = found[i]
        if last.kind != kind:
            continue
        if t - last.end <= dt * 1.5 and math.copysign(1, last.limit) == math.copysign(1, limit):
            worse = abs(value) > abs(last.value)
            found[i] = last._replace(
                end=t, time=t if worse else last.time, value=value if worse else last.value
            )
            return
        break
    unit, per_unit = joint.readable
    found.append(Violation(joint.name, kind, t, t, t, value, limit, unit, per_unit))


class SafetyFilter:
    """Per-tick limiter: position clamp, speed and acceleration limits, braking before position limits.

    When the motion is within limits the filter passes it through unchanged. Each joint that the filter has to
    change is warned about once (``PlayerWarning``) with its name, and counted in :attr:`clamp_counts`.

    Args:
        joints: The joints, with their limits.
        dt: The control period (s).
        initial: The present positions (rad); the first command starts from here at rest.
    """

    def __init__(self, joints: Sequence[JointSpec], dt: float, initial: Sequence[float]) -> None:
        self.joints = tuple(joints)
        self.dt = dt
        self._lower = [j.lower for j in joints]
        self._upper = [j.upper for j in joints]
        self._vmax = [j.velocity_limit for j in joints]
        self._amax = [j.acceleration_limit for j in joints]
        self._dv = [a * dt for a in self._amax]
        self._per_joint = (self._lower, self._upper, self._amax, self._vmax, self._dv)
        self.positions = [
            min(max(q, lo), hi) for q, lo, hi in zip(initial, self._lower, self._upper, strict=True)
        ]
        self.velocities = [0.0] * len(self.joints)
        self.clamp_counts = [0] * len(self.joints)
        self._previous_goal = list(self.positions)
        #: Why targets may jump this tick, for the warning (the loop sets it after missed ticks); empty otherwise.
        self.cause = ""

    def reset(self, positions: Sequence[float], velocities: Sequence[float] | None = None) -> None:
        """Restart from a known state (e.g. after a ramp computed elsewhere)."""
        self.positions = list(positions)
        self.velocities = list(velocities) if velocities is not None else [0.0] * len(self.joints)
        self._previous_goal = list(self.positions)

    def apply(self, targets: Sequence[float]) -> list[float]:
        """Return the commands to send for ``targets`` (rad), updating the filter's state."""
        dt = self.dt
        out = self.positions
        vel = self.velocities
        previous_goal = self._previous_goal
        for j, (target, lo, hi, a, vmax, dv) in enumerate(zip(targets, *self._per_joint, strict=True)):
            q = out[j]
            # Fast path, the common case: in range, in step with the previous goal, within the speed and
            # acceleration limits, and far enough from the limit ahead to stop (a conservative bound on the
            # whole-tick stopping distance below). Passed through exactly; the general path would agree.
            if lo <= target <= hi and -1e-12 < previous_goal[j] - q < 1e-12:
                v = (target - previous_goal[j]) / dt
                if -vmax <= v <= vmax and -dv <= v - vel[j] <= dv:
                    speed = v if v > 0 else -v
                    if speed * speed / (2 * a) + speed * dt + a * dt * dt <= (hi - q if v > 0 else q - lo):
                        previous_goal[j] = target
                        vel[j] = (target - q) / dt
                        out[j] = target
                        continue
            # NaN (a failed solve, a bad input) passes every comparison: keep to the last goal, never send it.
            invalid = target != target
            if invalid:
                target = previous_goal[j]
            goal = lo if target < lo else hi if target > hi else target
            # Track the goal's own speed plus a correction for the error left by earlier limiting; the
            # correction is capped at the speed from which the error can be closed at 70% of a_max, so that a
            # joint catching up after a limit converges without overshooting.
            error = previous_goal[j] - q
            v = (goal - previous_goal[j]) / dt
            previous_goal[j] = goal
            in_sync = -1e-12 < error < 1e-12
            if not in_sync:
                catch_up = min(abs(error) / dt, math.sqrt(1.4 * a * abs(error)))
                v += catch_up if error > 0 else -catch_up
            limited = v
            if limited > vmax:
                limited = vmax
            elif limited < -vmax:
                limited = -vmax
            # Brake before the limit ahead: moving at v this tick and then slowing by a*dt per tick covers
            # v*dt + dt*(m*v - a*dt*m*(m+1)/2) with m = floor(v / (a*dt)); when that overruns the room left,
            # slow to the speed whose stopping distance v^2/2a + v*dt/2 fits in the room less a*dt^2/8 (the
            # most by which the whole-tick distance exceeds that formula), so the next tick is safe too.
            speed = limited if limited > 0 else -limited
            room = hi - q if limited > 0 else q - lo
            m = int(speed / dv)
            if speed * dt + dt * (m * speed - dv * m * (m + 1) / 2) > room:
                half = a * dt / 2
                room -= 0.125 * a * dt * dt
                v_brake = -half + math.sqrt(half * half + 2 * a * (room if room > 0 else 0.0))
                if limited > v_brake:
                    limited = v_brake
                elif limited < -v_brake:
                    limited = -v_brake
            # Acceleration has the last word: it keeps the command smooth even when braking runs late.
            v_prev = vel[j]
            if limited > v_prev + dv:
                limited = v_prev + dv
            elif limited < v_prev - dv:
                limited = v_prev - dv
            if in_sync and limited == v and goal == target:
                q_new = goal  # within limits: passed through exactly
                if invalid:
                    self._report(j, math.nan, q_new)
            else:
                q_new = q + limited * dt
                if q_new > hi:
                    q_new = hi
                elif q_new < lo:
                    q_new = lo
                if invalid or goal != target or abs(q_new - target) > 1e-9:
                    self._report(j, math.nan if invalid else target, q_new)
            vel[j] = (q_new - q) / dt
            out[j] = q_new
        return list(out)

    def _report(self, j: int, target: float, command: float) -> None:
        self.clamp_counts[j] += 1
        if self.clamp_counts[j] == 1:
            name = self.joints[j].name
            unit, per_unit = self.joints[j].readable
            cause = f" {self.cause}" if self.cause else ""
            warnings.warn(
                f"{name}: setpoint limited by the safety filter{cause} (target {target / per_unit:.2f} {unit}, "
                f"sent {command / per_unit:.2f} {unit}); further limits on {name} are counted, not shown",
                PlayerWarning,
                stacklevel=3,
            )


def ramp(
    start: Sequence[float],
    goal: Sequence[float],
    joints: Sequence[JointSpec],
    dt: float,
    margin: float = 0.8,
    end_velocity: Sequence[float] | None = None,
) -> list[list[float]]:
    """Plan a smooth move from rest at ``start`` to ``goal`` (all joints arriving together) within the limits.

    Without ``end_velocity`` the move is a minimum-jerk quintic ending at rest; its duration is the shortest for
    which every joint stays under ``margin`` times its speed and acceleration limits (a quintic over distance D
    and time T peaks at 1.875 D/T and 5.774 D/T^2). With ``end_velocity`` (rad/s: the speed the motion that
    follows starts with) the move is a cubic Hermite arriving at that speed, lengthened until its sampled speed,
    acceleration and positions respect the limits, so the hand-over to a motion that starts moving is smooth
    too; when no such cubic is found within 30 s the quintic is used.

    Returns:
        The setpoints of each tick after the start, the last one equal to ``goal``; empty when the poses
        already agree within :data:`POSE_TOLERANCE_RAD`.
    """
    distances = [abs(g - s) for s, g in zip(start, goal, strict=True)]
    # Already there: no ramp, unless the motion that follows starts moving faster than one tick at the
    # acceleration limit reaches from rest; then the ramp is a run-up (back a little, then forward) so that the
    # motion is not started with a jump in speed.
    run_up = end_velocity is not None and any(
        abs(v) > 0.5 * spec.acceleration_limit * dt for v, spec in zip(end_velocity, joints, strict=True)
    )
    if max(distances, default=0.0) < POSE_TOLERANCE_RAD and not run_up:
        return []
    duration = 0.0
    for d, spec in zip(distances, joints, strict=True):
        duration = max(
            duration,
            1.875 * d / (margin * spec.velocity_limit),
            math.sqrt(5.7735 * d / (margin * spec.acceleration_limit)),
        )
    n = max(1, math.ceil(duration / dt - 1e-9))
    if end_velocity is not None and any(abs(v) > 1e-12 for v in end_velocity):
        m = n  # the quintic below keeps its own (shortest) duration if no cubic is found
        while m * dt <= 30.0:
            points = _hermite_ramp(start, goal, end_velocity, m, dt)
            if _within_limits(start, points, end_velocity, joints, dt, margin):
                return points
            m = max(m + 1, math.ceil(m * 1.15))
    if max(distances, default=0.0) < POSE_TOLERANCE_RAD:
        return []  # a run-up that does not fit within the limits: start from rest (the filter limits the rest)
    points = []
    for k in range(1, n + 1):
        s = k / n
        blend = s * s * s * (10 - 15 * s + 6 * s * s)
        points.append([a + (b - a) * blend for a, b in zip(start, goal, strict=True)])
    return points


def _hermite_ramp(
    start: Sequence[float], goal: Sequence[float], end_velocity: Sequence[float], n: int, dt: float
) -> list[list[float]]:
    """Cubic Hermite from (start, 0) to (goal, end_velocity) over n ticks."""
    duration = n * dt
    points = []
    for k in range(1, n + 1):
        s = k / n
        h01 = s * s * (3 - 2 * s)
        h11 = s * s * (s - 1)
        points.append(
            [
                a + (b - a) * h01 + duration * v * h11
                for a, b, v in zip(start, goal, end_velocity, strict=True)
            ]
        )
    return points


def _within_limits(
    start: Sequence[float],
    points: Sequence[Sequence[float]],
    end_velocity: Sequence[float],
    joints: Sequence[JointSpec],
    dt: float,
    margin: float,
) -> bool:
    """Check a planned ramp tick by tick, including the hand-over to the motion that follows."""
    prev: Sequence[float] = list(start)
    prev_v = [0.0] * len(prev)
    for p in [*points, [q + v * dt for q, v in zip(points[-1], end_velocity, strict=True)]]:
        for j, spec in enumerate(joints):
            v = (p[j] - prev[j]) / dt
            if not spec.lower <= p[j] <= spec.upper and abs(p[j] - points[-1][j]) > 1e-12:
                return False
            if abs(v) > margin * spec.velocity_limit and abs(v) > abs(end_velocity[j]) + 1e-12:
                return False
            if abs(v - prev_v[j]) > margin * spec.acceleration_limit * dt:
                return False
            prev_v[j] = v
        prev = p
    return True


def stop_ramp(
    positions: Sequence[float], velocities: Sequence[float], joints: Sequence[JointSpec], dt: float
) -> list[list[float]]:
    """Plan a safe stop: each joint decelerates to rest, in :data:`STOP_TIME_S` when its limit allows.

    A joint whose speed cannot be shed in that time at its acceleration limit takes ``|v| / a_max``. Positions
    stay within the limits (the filter that produced ``velocities`` already brakes before them).

    Returns:
        The setpoints of each tick until every joint is at rest.
    """
    decel = [
        min(spec.acceleration_limit, max(abs(speed) / STOP_TIME_S, 1e-12))
        for speed, spec in zip(velocities, joints, strict=True)
    ]
    n = max((math.ceil(abs(s) / (a * dt) - 1e-9) for s, a in zip(velocities, decel, strict=True)), default=0)
    q = list(positions)
    vel = list(velocities)
    points = []
    for _ in range(n):
        for j, spec in enumerate(joints):
            step = decel[j] * dt
            vel[j] = 0.0 if abs(vel[j]) <= step else vel[j] - math.copysign(step, vel[j])
            q[j] = min(max(q[j] + vel[j] * dt, spec.lower), spec.upper)
        points.append(list(q))
    return points
