"""The servo's motion profile: the setpoint path from the present target to Goal Position.

X-series velocity-based profile (e-manual "Profile Velocity", "Profile Acceleration"): with Profile Velocity 0 the
setpoint jumps to the goal (step); otherwise it moves at up to Profile Velocity, and with a non-zero Profile
Acceleration it ramps its speed up and down (trapezoid; a triangle on short moves). Units here are pulses and
pulses per second; the servo converts its register units.
"""

from __future__ import annotations

import math


class TrapezoidProfile:
    """A setpoint that chases a goal with bounded speed and acceleration.

    Attributes:
        position: Setpoint (pulses).
        velocity: Setpoint velocity (pulses/s, signed).
    """

    def __init__(self, position: float = 0.0) -> None:
        self.position = position
        self.velocity = 0.0

    def reset(self, position: float) -> None:
        """Jump to ``position`` at rest."""
        self.position = position
        self.velocity = 0.0

    def advance(self, goal: float, speed_max: float, accel: float, dt: float) -> None:
        """Move towards ``goal`` for ``dt`` seconds.

        Args:
            goal: Target (pulses).
            speed_max: Largest speed (pulses/s); 0 or less means no profile (jump to the goal).
            accel: Acceleration (pulses/s^2); 0 or less means infinite (constant speed ``speed_max``).
            dt: Duration (s); nothing happens for ``dt <= 0``.
        """
        if speed_max <= 0.0:
            self.reset(goal)
            return
        if dt <= 0.0:
            return
        remaining = goal - self.position
        if remaining == 0.0 and self.velocity == 0.0:
            return
        direction = math.copysign(1.0, remaining)
        if accel <= 0.0:
            velocity = direction * speed_max
        elif self.velocity * direction < 0.0:  # moving away from the goal: brake first
            velocity = self.velocity + direction * min(accel * dt, abs(self.velocity))
        else:
            speed = abs(self.velocity)
            if speed * speed / (2.0 * accel) >= abs(remaining):  # within stopping distance: decelerate
                speed = max(speed - accel * dt, 0.0)
            else:
                speed = min(speed_max, speed + accel * dt)
            velocity = direction * speed
        step = velocity * dt
        if velocity * direction >= 0.0 and abs(step) >= abs(remaining):
            self.reset(goal)
            return
        self.position += step
        self.velocity = velocity
        if velocity == 0.0 and abs(goal - self.position) < 0.5:  # stalled within half a pulse: arrived
            self.reset(goal)
