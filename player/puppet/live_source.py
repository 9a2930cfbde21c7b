"""A live performance as a run's source: inputs -> channels -> layers over the clip, tick by tick.

Each tick the one loop (:mod:`player.playback.loop`) reads the backend, then :meth:`LiveSource.poll` takes every
input's messages (as late in the tick as possible, just before the targets are computed) and updates the channels,
and :meth:`LiveSource.target` composes the layers (:class:`~player.puppet.layers.Layers`: live over the clip, with
velocity-continuous hand-overs). The soft start to where the layers begin (the clip's first frame, or the present
pose), the safety filter, the smooth stop, the log and the tracking watch are the loop's, as for every run.

OSC control messages: ``/player/live CHANNEL 0|1`` switches a channel's live layer off or on, ``/player/clip
NAME|stop`` switches clips, ``/player/fade SECONDS`` sets the transition time. Messages for no channel are
ignored (counted per input), never an error.

Deterministic under a :class:`~player.playback.clock.FakeClock` with a
:class:`~player.puppet.input_event.ScriptedInput`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

from player.errors import PlayerWarning, excerpt
from player.playback.phases import SourceStart, Step
from player.puppet.channel import Channel
from player.puppet.clip_deck import ClipDeck
from player.puppet.input_event import InputEvent, InputSource
from player.puppet.layers import Layers
from player.puppet.rig import DEFAULT_COUPLE_SPEED_RAD_S, DEFAULT_GATE_RAD, MAX_FADE_S, Rig
from player.puppet.start_gate import StartGate
from player.robot import Robot

CONTROL_PREFIX = "osc:/player/"
#: Unknown ``/player/clip`` names warned about (once each) and kept apart in the summary; a sender cycling
#: through random names cannot grow the table or the warnings without bound.
MAX_CLIP_WARNINGS = 20


class LiveSource:
    """The live channels over the clips (see the module docstring).

    Args:
        rig: The rig, for ``robot`` (:meth:`Rig.for_robot`: its joints checked, a slide channel in metres).
        robot: The robot (joint order, limits, home).
        inputs: The open inputs.
        dt: The control period (s).
        deck: Clips to layer on (the caller starts one with :meth:`ClipDeck.play`), or None.
        live_joints: Only these channels take live input (the others play the clip), or None for all.
    """

    #: A live source never ends by itself: a stop (or the run's duration) ends it.
    end_phase = "hold"

    def __init__(
        self,
        rig: Rig,
        robot: Robot,
        inputs: Sequence[InputSource],
        dt: float,
        *,
        deck: ClipDeck | None = None,
        live_joints: Sequence[str] | None = None,
    ) -> None:
        self.rig, self.robot, self.dt = rig, robot, dt
        self.inputs = tuple(inputs)
        self.deck = deck
        names = robot.joint_names
        self.channels = {names.index(spec.joint): Channel(spec) for spec in rig.channels}
        if live_joints is not None:
            for channel in self.channels.values():
                channel.enabled = channel.spec.joint in live_joints
        self.gate: StartGate | None = None
        self._gated_live: dict[int, bool] = {}
        self._open_gate(rig)
        self._routes: dict[str, list[Channel]] = {}
        for channel in self.channels.values():
            self._routes.setdefault(channel.spec.source.address, []).append(channel)
        self.ignored = {source.name: 0 for source in self.inputs}
        self.controls = 0
        #: ``/player/clip`` names that are no clip, and how often each came (kept to :data:`MAX_CLIP_WARNINGS`
        #: names; later names count under ``"..."``).
        self.unknown_clips: dict[str, int] = {}
        self.layers: Layers | None = None

    def _open_gate(self, rig: Rig) -> None:
        """Channels from a leader arm wait behind a start gate (off live until it opens)."""
        leader = [j for j, c in self.channels.items() if c.spec.source.kind == "leader"]
        if not leader:
            return
        settings = rig.inputs.get("leader", {})
        self.gate = StartGate(
            leader,
            math.radians(float(settings["gate_deg"])) if "gate_deg" in settings else DEFAULT_GATE_RAD,
            math.radians(float(settings["couple_speed_deg_s"]))
            if "couple_speed_deg_s" in settings
            else DEFAULT_COUPLE_SPEED_RAD_S,
        )
        for j in leader:
            self._gated_live[j] = self.channels[j].enabled
            self.channels[j].enabled = False

    def start(self, present: Sequence[float]) -> SourceStart:
        """Begin at the present pose: the layers take over where the soft start is heading."""
        dt = self.dt
        self.layers = Layers(self.robot, self.channels, self.deck, present, dt, self.rig.fade_s)
        first, first_v = self._first_frame(present)
        # The layers take over where the ramp was heading: at the first frame on t = 0, at the clip's speed.
        self.layers.start([q - v * dt for q, v in zip(first, first_v, strict=True)], first_v)
        return SourceStart(0.0, dt, first, first_v)

    def poll(self, t: float, now: float) -> None:
        """Take every input's messages, then update the channels (filters, timeouts) to ``now``."""
        self._poll(now, t)
        for channel in self.channels.values():
            channel.update(now, self.dt)

    def target(self, i: int, measured: Sequence[float]) -> Step:
        """The layers' targets at live time ``i * dt``; the leader's start gate is checked first."""
        assert self.layers is not None
        if self.gate is not None and not self.gate.open:
            self._check_gate(measured)
        t = i * self.dt
        return Step(t, self.layers.step(t), None, "live")

    def live_inputs(self) -> list[float | None]:
        """Per joint, its channel's mapped input (rad; m), None without a channel or before any input."""
        out: list[float | None] = [None] * len(self.robot.joints)
        for j, channel in self.channels.items():
            out[j] = channel.input
        return out

    def leader_gap(self) -> tuple[str, float] | None:
        """While the leader's start gate is closed, the joint with the largest gap it saw last, and the gap (rad)."""
        gate = self.gate
        if gate is None or gate.open or gate.worst_joint is None:
            return None
        return self.robot.joints[gate.worst_joint].name, gate.worst_gap

    def _check_gate(self, measured: Sequence[float]) -> None:
        """Open the leader's start gate when every leader channel is close enough; then couple them."""
        assert self.gate is not None and self.layers is not None
        targets: list[float | None] = [None] * len(measured)
        for j in self.gate.joints:
            targets[j] = self.channels[j].input
        if self.gate.check(targets, measured):
            for j in self.gate.joints:
                self.channels[j].enabled = self._gated_live[j]
                self.layers.couple(j, self.gate.speed_rad_s)

    def _unknown_clip(self, name: str) -> None:
        """Count a ``/player/clip`` for no clip; warn once per name, listing the names there are."""
        shown = excerpt(name, 60)
        if shown not in self.unknown_clips and len(self.unknown_clips) >= MAX_CLIP_WARNINGS:
            shown = "..."
        count = self.unknown_clips.get(shown, 0)
        self.unknown_clips[shown] = count + 1
        if count == 0 and shown != "...":
            valid = (
                ", ".join([*self.deck.names, "stop"]) if self.deck is not None else "none (no clip is loaded)"
            )
            warnings.warn(
                f"/player/clip: unknown clip {shown!r}; the clips are: {valid}", PlayerWarning, stacklevel=3
            )

    def _set_live(self, j: int, on: bool) -> None:
        """Switch channel ``j``'s live layer; a leader channel goes live only through the start gate."""
        if self.gate is not None and j in self._gated_live and not self.gate.open:
            self._gated_live[j] = on  # applied when the gate opens, through the coupling transition
        else:
            self.channels[j].enabled = on

    def _first_frame(self, present: Sequence[float]) -> tuple[list[float], list[float]]:
        """Where the layers begin (the clip at t = 0 where it has tracks, else the present pose) and its speed."""
        if self.deck is None:
            return list(present), [0.0] * len(present)
        positions, velocities = self.deck.sample(0.0)
        first = [p if p is not None else q for p, q in zip(positions, present, strict=True)]
        return first, velocities

    def _poll(self, now: float, t: float) -> None:
        for source in self.inputs:
            for event in source.poll():
                targets = self._routes.get(event.address)
                if targets is not None:
                    for channel in targets:
                        channel.feed(now, event.values)
                elif not (event.address.startswith(CONTROL_PREFIX) and self._control(event, t)):
                    self.ignored[source.name] += 1

    def _control(self, event: InputEvent, t: float) -> bool:
        """Apply a ``/player/...`` message; False when it is not one we know (it is then ignored)."""
        command = event.address[len(CONTROL_PREFIX) :]
        values = event.values
        if command == "live" and len(values) == 2 and isinstance(values[0], str):
            matches = [j for j, c in self.channels.items() if c.spec.joint == values[0]]
            on = values[1]
            # 0 or 1 only: not NaN, not OSC's T (True), not a fader's 0.7.
            if not matches or isinstance(on, bool) or not isinstance(on, int | float) or on not in (0, 1):
                return False
            self._set_live(matches[0], on == 1)
        elif command == "clip" and len(values) == 1 and isinstance(values[0], str):
            name = values[0]
            if self.deck is None or (name != "stop" and name not in self.deck.names):
                self._unknown_clip(name)
                return False
            self.deck.play(None if name == "stop" else name, t)
        elif command == "fade" and len(values) == 1 and isinstance(values[0], int | float):
            seconds = values[0]
            if isinstance(seconds, bool) or not (0 < seconds <= MAX_FADE_S) or self.layers is None:
                return False  # NaN fails the comparison too
            self.layers.set_fade(float(seconds))
        else:
            return False
        self.controls += 1
        return True
