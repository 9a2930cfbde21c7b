"""Quintic inertialization: switch to a new source at once and blend out the difference.

At a switch the offset between what was being output and the new source is x0 (position) and v0 (velocity); the
output is ``new source + x(t)``, where x is a quintic from (x0, v0) to rest at zero at t1 (Bollo, GDC 2018,
*Gears of War 4*). With Bollo's choice of start acceleration a0 = (-8 v0 t1 - 20 x0) / t1^2 (the one that also
makes the third derivative zero at t1) it factors as

    x(t) = (x0 + (v0 + 4 x0 / t1) t) (1 - t / t1)^4.

Unlike the published version, v0 is **not** clamped to close the offset: that clamp makes a velocity jump as large
as a linear crossfade's when the offset is opening at the switch (measured in reference/puppeteering.md: 3.47
against 0.078 units/s per tick). The ``t1 <= -5 x0 / v0`` clamp is kept: it is exactly the condition that the
linear factor keeps its sign up to t1, so the offset never crosses zero (no overshoot of the new source). With v0
opening the linear factor never changes sign; the offset bulges outward first, which is the "inertia".

The clamp has a floor, :data:`MIN_DURATION_S`: a tiny offset closing fast (x0 = -5e-324 rad, a subnormal) would
give a t1 that underflows to zero, and every division by t1 would fail. Below the floor the offset may pass zero,
by at most |v0| x :data:`MIN_DURATION_S` (1e-8 rad at 10 rad/s): nothing a servo can show.
"""

from __future__ import annotations

#: The shortest transition (s): far below a control tick, far above where t1 and x0 / t1 lose precision.
MIN_DURATION_S = 1e-9


class Inertialization:
    """The offset curve of one transition.

    Args:
        x0: Offset at the switch (old output minus new source), in the joint's unit.
        v0: Offset velocity at the switch (unit/s).
        duration: The longest the transition may take (s), > 0; shorter when the offset closes fast.
    """

    def __init__(self, x0: float, v0: float, duration: float) -> None:
        if not duration > 0:
            raise ValueError(f"duration: expected a positive duration (s), found {duration}")
        t1 = duration
        if x0 * v0 < 0:  # closing: keep the zero crossing at or after t1
            t1 = min(t1, max(-5.0 * x0 / v0, MIN_DURATION_S))
        self.x0 = x0
        self.v0 = v0
        self.t1 = t1
        self._slope = v0 + 4.0 * x0 / t1

    def offset(self, t: float) -> float:
        """The offset x(t) at ``t`` seconds after the switch (0 from t1 on)."""
        if t >= self.t1:
            return 0.0
        if t <= 0:
            return self.x0
        s = 1.0 - t / self.t1
        s2 = s * s
        return (self.x0 + self._slope * t) * s2 * s2

    def done(self, t: float) -> bool:
        """True from t1 on."""
        return t >= self.t1
