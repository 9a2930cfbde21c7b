"""Live over clip: what each joint follows (live input, the clip, a held pose, home) and the transitions.

Per joint and per tick the layer picks a *source*:

* a joint without a channel, or whose channel is off live (``clip``) or has had no input yet (``wait``): the clip
  (or, where the playing clip has no track, the pose the joint was left at);
* a ``live`` channel: in ``override`` its filtered target; in ``add`` the clip plus its target as an offset;
* a ``lost`` channel: its ``on_loss`` choice, ``clip``, ``hold`` (the last live value; in ``add`` the last offset
  on the clip) or ``home``.

Whenever the source changes (entering or leaving live, a loss, a return) and whenever the clip changes (a switch,
``stop``, a loop seam) the joint goes through a quintic :class:`~player.puppet.inertialization.Inertialization`
from its present output and velocity, so position and velocity stay continuous and the new source is never
overshot. The output is ``source + offset(t)``; a transition that interrupts another starts from the output as it
is, so the two compose.

A transition lasts ``fade_s``, or longer when the joint's limits ask for it: the quintic's largest acceleration is
its start acceleration ``|a0| <= (8 |v0| t1 + 20 |x0|) / t1^2`` and its largest speed about ``|v0| + 2.11 |x0| / t1``,
so t1 is lengthened until both fit within :data:`LIMIT_MARGIN` of the joint's limits. The safety filter still
has the last word.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from player.puppet.channel import Channel
from player.puppet.clip_deck import ClipDeck
from player.puppet.inertialization import Inertialization
from player.robot import Robot

#: Fraction of a joint's speed and acceleration limits a transition may use by itself (the source it blends
#: into moves and accelerates too).
LIMIT_MARGIN = 0.6


def transition_time(
    x0: float, v0: float, fade_s: float, velocity_limit: float, acceleration_limit: float
) -> float:
    """The duration (s) of a transition from offset (x0, v0): ``fade_s``, lengthened to respect the limits."""
    a = LIMIT_MARGIN * acceleration_limit
    x, v = abs(x0), abs(v0)
    # a t^2 - 8 v t - 20 x >= 0, the start acceleration within a.
    t_acc = (8 * v + math.sqrt(64 * v * v + 80 * a * x)) / (2 * a)
    room = LIMIT_MARGIN * velocity_limit - v
    t_vel = 2.11 * x / room if room > 0 else 0.0
    return max(fade_s, t_acc, t_vel)


class Layers:
    """Composes clip and live channels into one target per joint, with transitions.

    Args:
        robot: The robot (joint order, home pose).
        channels: Joint index -> its channel.
        deck: The clips, or None.
        hold: The pose joints keep before any clip drives them (rad), e.g. the present pose.
        dt: The control period (s).
        fade_s: Transition duration (s).
    """

    def __init__(
        self,
        robot: Robot,
        channels: Mapping[int, Channel],
        deck: ClipDeck | None,
        hold: Sequence[float],
        dt: float,
        fade_s: float,
    ) -> None:
        n = len(robot.joints)
        self.channels = dict(channels)
        self.deck = deck
        self.dt = dt
        self.fade_s = fade_s
        self._home = list(robot.home)
        self._limits = [(j.velocity_limit, j.acceleration_limit) for j in robot.joints]
        self._rest = list(hold)
        self.outputs = list(hold)
        self.velocities = [0.0] * n
        #: Per joint, the source it follows: clip, live, hold or home ("" before the first step).
        self.sources = [""] * n
        self.transitions = 0
        self._held: list[float | None] = [None] * n
        self._live_prev: list[float | None] = [None] * n
        self._offsets: list[tuple[Inertialization, float] | None] = [None] * n
        self._epoch = deck.epoch if deck is not None else 0
        self._couple_speed: dict[int, float] = {}

    def start(self, positions: Sequence[float], velocities: Sequence[float]) -> None:
        """Begin from this output and velocity (the end of the soft start); every joint then transitions."""
        self.outputs = list(positions)
        self.velocities = list(velocities)
        self.sources = [""] * len(self.outputs)

    def couple(self, joint: int, speed_rad_s: float) -> None:
        """Make every transition of ``joint`` into live slow enough to peak at ``speed_rad_s`` (a leader's coupling).

        Every time, not only the first: a leader channel switched off and on again, or back after a loss, is
        brought over at the coupling speed too.
        """
        self._couple_speed[joint] = speed_rad_s

    def set_fade(self, seconds: float) -> None:
        """Set the duration of the transitions that start from now on (at least one tick)."""
        self.fade_s = max(seconds, self.dt)

    def step(self, t: float) -> list[float]:
        """The targets (rad) at live time ``t``; channels must have been updated for this tick."""
        dt = self.dt
        n = len(self.outputs)
        if self.deck is not None:
            clip, clip_v = self.deck.sample(t)
            clip_changed = self.deck.epoch != self._epoch
            self._epoch = self.deck.epoch
        else:
            clip, clip_v, clip_changed = [None] * n, [0.0] * n, False
        for j in range(n):
            c_now = clip[j]
            if c_now is None:
                c, cv = self._rest[j], 0.0
            else:
                c, cv = c_now, clip_v[j]
                self._rest[j] = c_now
            channel = self.channels.get(j)
            source, d, dv = "clip", c, cv
            if channel is not None:
                state = channel.state
                add = channel.spec.mode == "add"
                if state == "live" and channel.value is not None:
                    live = channel.value
                    previous = self._live_prev[j]
                    lv = (live - previous) / dt if previous is not None else 0.0
                    self._live_prev[j] = live
                    self._held[j] = live
                    source, d, dv = "live", (c + live if add else live), (cv + lv if add else lv)
                else:
                    self._live_prev[j] = None
                    if state == "lost" and channel.spec.on_loss == "hold":
                        held = self._held[j]
                        if add:
                            source, d, dv = "hold", c + (held or 0.0), cv
                        else:
                            source, d, dv = "hold", (held if held is not None else self.outputs[j]), 0.0
                    elif state == "lost" and channel.spec.on_loss == "home":
                        source, d, dv = "home", self._home[j], 0.0
            if source != self.sources[j] or clip_changed:
                # Switch at once and blend out the difference from where the output was heading.
                predicted = self.outputs[j] + self.velocities[j] * dt
                x0, v0 = predicted - d, self.velocities[j] - dv
                duration = transition_time(x0, v0, self.fade_s, *self._limits[j])
                speed = self._couple_speed.get(j) if source == "live" else None
                if speed is not None:
                    # The quintic from rest peaks at 2.11 |x0| / t1 (at t1 / 4).
                    duration = max(duration, 2.11 * abs(x0) / speed)
                self._offsets[j] = (Inertialization(x0, v0, duration), t)
                self.sources[j] = source
                self.transitions += 1
            blend = self._offsets[j]
            out = d
            if blend is not None:
                curve, t0 = blend
                if curve.done(t - t0):
                    self._offsets[j] = None
                else:
                    out = d + curve.offset(t - t0)
            self.velocities[j] = (out - self.outputs[j]) / dt
            self.outputs[j] = out
        return list(self.outputs)

    def in_transition(self, joint: int) -> bool:
        """True while ``joint`` is blending towards its source."""
        return self._offsets[joint] is not None
