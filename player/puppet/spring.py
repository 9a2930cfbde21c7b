"""A critically damped spring that follows a target: the optional second filter stage after the mapping.

The 1€ filter lets noise through at speed by design; a servo turns that into acceleration noise. A spring with a
20 ms halflife after it cuts the acceleration noise about seven-fold for 20 ms more lag (reference/puppeteering.md).
The update is the exact solution over one step (Holden, "Spring-It-On": ``simple_spring_damper_exact``):
with y = 2 ln 2 / halflife, j0 = x - goal and j1 = v + y j0,
x <- goal + e^(-y dt) (j0 + j1 dt) and v <- e^(-y dt) (v - y j1 dt).
"""

from __future__ import annotations

import math


class CriticallyDampedSpring:
    """Follows a goal without overshoot; its position and velocity are continuous.

    Args:
        halflife_s: Time for the distance to the goal to halve (s), > 0.
    """

    def __init__(self, halflife_s: float) -> None:
        if not halflife_s > 0:
            raise ValueError(f"halflife_s: expected a positive half-life (s), found {halflife_s}")
        self._y = 2.0 * math.log(2.0) / halflife_s
        self.position: float | None = None
        self.velocity = 0.0

    def reset(self, position: float | None = None, velocity: float = 0.0) -> None:
        """Start again at ``position`` (None: at the next goal)."""
        self.position = position
        self.velocity = velocity

    def __call__(self, goal: float, dt: float) -> float:
        """Advance by ``dt`` (s) towards ``goal``; return the new position."""
        if self.position is None:
            self.position = goal
            return goal
        y = self._y
        j0 = self.position - goal
        j1 = self.velocity + y * j0
        decay = math.exp(-y * dt)
        self.position = goal + decay * (j0 + j1 * dt)
        self.velocity = decay * (self.velocity - y * j1 * dt)
        return self.position
