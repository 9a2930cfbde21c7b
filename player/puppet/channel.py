"""One channel at run time: its latest input, the filter chain, and whether it is live, lost or off.

Per tick: the newest raw value is normalized, 1€-filtered (on the normalized value, before the dead zone), shaped
to the joint target by :class:`~player.puppet.mapping.AxisMap`, and optionally smoothed by a critically damped
spring. A channel that has had no message for ``timeout_s`` is *lost* (counted once per loss); its filters are
reset so that a return starts from the new value, and the layer above makes that return velocity-continuous.
"""

from __future__ import annotations

from player.puppet.mapping import AxisMap
from player.puppet.one_euro import OneEuroFilter
from player.puppet.rig import ChannelSpec
from player.puppet.spring import CriticallyDampedSpring

#: Channel states: ``live`` (input arriving), ``wait`` (no input yet), ``lost`` (input stopped), ``clip``
#: (switched off live by ``/player/live CHANNEL 0`` or by recording only some channels).
STATES = ("live", "wait", "lost", "clip")


class Channel:
    """The run-time state of one rig channel.

    Args:
        spec: The channel from the rig.
    """

    def __init__(self, spec: ChannelSpec) -> None:
        self.spec = spec
        self.map = AxisMap(spec)
        f = spec.filter
        self._euro = OneEuroFilter(f.min_cutoff, f.beta, f.d_cutoff) if f.kind == "one-euro" else None
        self._spring = CriticallyDampedSpring(f.spring_halflife_s) if f.spring_halflife_s > 0 else None
        self.enabled = True
        self.raw: float | None = None
        self.last_message_t: float | None = None
        self.received = 0
        self.rejected = 0
        self.losses = 0
        self.state = "wait"
        #: The mapped target before the filter (rad), None while the channel has no input.
        self.input: float | None = None
        #: The filtered target (rad), None while the channel has no input.
        self.value: float | None = None

    def feed(self, now: float, values: tuple[object, ...]) -> None:
        """Take one message: its first argument is the raw value (numbers only; others are rejected)."""
        raw = values[0] if values else None
        if isinstance(raw, bool) or not isinstance(raw, int | float) or raw != raw:
            self.rejected += 1
            return
        self.raw = float(raw)
        self.last_message_t = now
        self.received += 1

    def update(self, now: float, dt: float) -> str:
        """Advance one tick at time ``now`` (s); return the state."""
        if not self.enabled:
            self.state = "clip"
        elif self.last_message_t is None:
            self.state = "wait"
        elif now - self.last_message_t > self.spec.timeout_s:
            if self.state == "live":
                self.losses += 1
                self._reset()
            self.state = "lost"
        else:
            self.state = "live"
        if self.raw is None or self.state in ("wait", "lost"):
            self.input = None
            return self.state
        n = self.map.normalize(self.raw)
        self.input = self.map.shape(n)
        if self._euro is not None:
            n = self._euro(now, n)
        value = self.map.shape(n)
        if self._spring is not None:
            value = self._spring(value, dt)
        self.value = value
        return self.state

    def _reset(self) -> None:
        if self._euro is not None:
            self._euro.reset()
        if self._spring is not None:
            self._spring.reset()
