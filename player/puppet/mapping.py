"""From a raw input value to a joint target: normalize, dead zone, curve, invert, output range, clamp.

The steps, in order (after the animatronics convention of ``pup_core.AxisMap``):

1. raw -> [-1, 1], each half scaled separately around ``center`` (so an off-centre stick rest still maps to 0);
2. the 1€ filter runs here, on the normalized value, *before* the dead zone, so that noise does not chatter
   across the dead zone's edge (see :class:`~player.puppet.channel.Channel`);
3. dead zone, **rescaled** so that the output has no step at its edge: ``sign(n) (|n| - d) / (1 - d)``;
4. curve: ``linear``, ``expo E`` (``(1 - E) n + E n^3``, the RC transmitter expo) or ``smoothstep`` (the cubic
   ``3u^2 - 2u^3`` over the full range);
5. invert;
6. to the output range ``to`` (joint units, radians here), then clamped to it.
"""

from __future__ import annotations

from player.puppet.rig import ChannelSpec


class AxisMap:
    """The mapping of one channel (see the module docstring for the steps).

    Args:
        spec: The channel; only its mapping fields are used.
    """

    def __init__(self, spec: ChannelSpec) -> None:
        low, high = spec.range
        self._low, self._high, self._center = low, high, spec.center
        self._deadzone = spec.deadzone
        self._curve = spec.curve
        self._expo = spec.expo
        self._invert = spec.invert
        self._out_low, self._out_high = spec.to
        self._out_min = min(spec.to)
        self._out_max = max(spec.to)

    def normalize(self, raw: float) -> float:
        """Step 1: the raw value to [-1, 1] (clamped), ``center`` -> 0, ``range`` ends -> -1 and +1."""
        low, high, center = self._low, self._high, self._center
        if (raw - center) * (high - center) >= 0:
            n = (raw - center) / (high - center)
        else:
            n = -(raw - center) / (low - center)
        return -1.0 if n < -1.0 else 1.0 if n > 1.0 else n

    def shape(self, n: float) -> float:
        """Steps 3 to 6: a normalized (and filtered) value to the joint target (rad)."""
        d = self._deadzone
        magnitude = n if n >= 0 else -n
        if magnitude <= d:
            n = 0.0
        else:
            n = (magnitude - d) / (1.0 - d) * (1.0 if n > 0 else -1.0)
        if self._curve == "expo":
            n = (1.0 - self._expo) * n + self._expo * n * n * n
        elif self._curve == "smoothstep":
            u = 0.5 * (n + 1.0)
            n = 2.0 * u * u * (3.0 - 2.0 * u) - 1.0
        if self._invert:
            n = -n
        out = self._out_low + 0.5 * (n + 1.0) * (self._out_high - self._out_low)
        return self._out_min if out < self._out_min else self._out_max if out > self._out_max else out

    def __call__(self, raw: float) -> float:
        """The joint target (rad) for a raw value, unfiltered."""
        return self.shape(self.normalize(raw))
