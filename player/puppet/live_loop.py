"""The live loop: inputs -> channels -> layers over the clip -> safety filter -> backend, at the control rate.

One run: read the present pose; soft-start (a limited ramp, :func:`~player.playback.safety.ramp`) to where the
layers begin (the clip's first frame, or the present pose); then, on every tick of the absolute-deadline
:class:`~player.playback.clock.Ticker`, read the backend, poll every input (as late in the tick as possible, just
before the targets are computed), update the channels, compose the layers, pass the
:class:`~player.playback.safety.SafetyFilter`, send, log and record. ``duration`` or a stop request ends the
run through :func:`~player.playback.safety.stop_ramp`: a bounded deceleration to rest.

OSC control messages: ``/player/live CHANNEL 0|1`` switches a channel's live layer off or on, ``/player/clip
NAME|stop`` switches clips, ``/player/fade SECONDS`` sets the transition time. Messages for no channel are
ignored (counted per input), never an error.

Deterministic under a :class:`~player.playback.clock.FakeClock` with a
:class:`~player.puppet.input_event.ScriptedInput`.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from player.backends.base import Backend
from player.errors import InputError, PlayerWarning, excerpt
from player.playback.clock import Clock, Ticker
from player.playback.overrun import OverrunWatch
from player.playback.safety import SafetyFilter, ramp, stop_ramp
from player.playback.telemetry import JointTracking
from player.puppet.channel import Channel
from player.puppet.clip_deck import ClipDeck
from player.puppet.input_event import InputEvent, InputSource
from player.puppet.layers import Layers
from player.puppet.puppet_log import PuppetLog
from player.puppet.rig import DEFAULT_COUPLE_SPEED_RAD_S, DEFAULT_GATE_RAD, MAX_FADE_S, Rig
from player.puppet.start_gate import StartGate
from player.robot import Robot

#: The lowest control rate (Hz), as for playback.
MIN_RATE_HZ = 10.0
#: A tick is counted late when it starts more than this fraction of a period after its deadline.
LATE_FRACTION = 0.1
CONTROL_PREFIX = "osc:/player/"
#: Unknown ``/player/clip`` names warned about (once each) and kept apart in the summary; a sender cycling
#: through random names cannot grow the table or the warnings without bound.
MAX_CLIP_WARNINGS = 20


class Recorder(Protocol):
    """Takes what was commanded on each live tick (see :class:`~player.puppet.recorder.TakeRecorder`)."""

    def append(self, t: float, command: Sequence[float]) -> None:
        """Record the command sent at measured live time ``t`` (s)."""
        ...


@dataclass(frozen=True)
class PuppetOptions:
    """How to run.

    Attributes:
        rate: Control rate (Hz).
        duration: Live time to run for (s), then stop smoothly; None runs until stopped.
    """

    rate: float = 100.0
    duration: float | None = None

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return 1.0 / self.rate

    def validate(self) -> None:
        """Raise :class:`InputError` naming the option that is out of range."""
        if not (math.isfinite(self.rate) and self.rate >= MIN_RATE_HZ):
            raise InputError(
                f"expected a control rate of at least {MIN_RATE_HZ:g} Hz, found {self.rate}", field="--rate"
            )
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(
                f"expected a positive number of seconds, found {self.duration}", field="--duration"
            )


@dataclass(frozen=True)
class ChannelSummary:
    """What one channel saw.

    Attributes:
        joint: The joint it drives.
        source: Its source address.
        received: Messages taken.
        rejected: Messages for it whose value was not a number.
        losses: Times its input stopped for longer than its timeout.
        state: Its state at the end.
    """

    joint: str
    source: str
    received: int
    rejected: int
    losses: int
    state: str


@dataclass(frozen=True)
class PuppetSummary:
    """What happened during a live run.

    Attributes:
        ticks: Ticks run (commands sent), soft start and stop included.
        live_ticks: Ticks of the live phase.
        late_ticks: Ticks that started more than :data:`LATE_FRACTION` of a period late.
        missed_ticks: Ticks skipped because the loop fell a whole period or more behind.
        worst_lateness_s: The largest lateness (s).
        stopped: True when a stop request (not ``duration``) ended the run.
        overrun_s: Seconds spent in a sustained overrun (see :mod:`~player.playback.overrun`): the rate was
            not kept, as ``play`` judges it.
        clamps: Per joint, how many ticks the safety filter changed the setpoint.
        channels: Per channel counts.
        ignored: Per input, messages for no channel (unknown addresses, unknown control messages).
        controls: Control messages applied.
        transitions: Transitions started (all joints).
        tracking: Per-joint tracking of command by measured position.
        backend_stats: Counters from the backend.
        leader_coupled: Whether the leader arm's start gate opened (None without a leader).
        leader_gap_rad: While it stayed closed, the largest gap it saw last (rad), and on which joint.
        unknown_clips: ``/player/clip`` names that are no clip, and how often each came.
        malformed: Per input that parses packets (OSC), the packets refused as malformed, per kind of fault.
        dropped: Per input that caps its messages per tick (OSC), the messages dropped in a flood.
    """

    ticks: int
    live_ticks: int
    late_ticks: int
    missed_ticks: int
    worst_lateness_s: float
    stopped: bool
    overrun_s: int
    clamps: dict[str, int]
    channels: list[ChannelSummary]
    ignored: dict[str, int]
    controls: int
    transitions: int
    tracking: list[JointTracking]
    backend_stats: dict[str, float] = field(default_factory=dict)
    leader_coupled: bool | None = None
    leader_gap_rad: tuple[str, float] | None = None
    unknown_clips: dict[str, int] = field(default_factory=dict)
    malformed: dict[str, dict[str, int]] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)


class PuppetLoop:
    """Runs one live performance on one backend.

    Args:
        rig: The rig (its joints must be the robot's; see :meth:`Rig.check_joints`).
        robot: The robot (joint order, limits, home).
        backend: Where commands go; must be open.
        clock: Time source (a fake clock in tests).
        inputs: The open inputs.
        options: Rate and duration.
        deck: Clips to layer on (the caller starts one with :meth:`ClipDeck.play`), or None.
        log: Collects the per-tick log; when None, one without a file that keeps its rows in memory.
        recorder: Takes what was commanded on each live tick, or None.
        live_joints: Only these channels take live input (the others play the clip), or None for all.
        on_tick: Called after each tick with the loop (for status lines).
    """

    def __init__(
        self,
        rig: Rig,
        robot: Robot,
        backend: Backend,
        clock: Clock,
        inputs: Sequence[InputSource],
        options: PuppetOptions,
        *,
        deck: ClipDeck | None = None,
        log: PuppetLog | None = None,
        recorder: Recorder | None = None,
        live_joints: Sequence[str] | None = None,
        on_tick: Callable[[PuppetLoop], None] | None = None,
    ) -> None:
        options.validate()
        rig = rig.for_robot(robot)  # checks its joints; a slide channel's `to` in metres
        self.rig, self.robot, self.backend, self.clock = rig, robot, backend, clock
        self.inputs = tuple(inputs)
        self.options = options
        self.deck = deck
        self.log = log if log is not None else PuppetLog(robot.joint_names, keep_rows=True)
        self.recorder = recorder
        self.on_tick = on_tick
        names = robot.joint_names
        self.channels = {names.index(spec.joint): Channel(spec) for spec in rig.channels}
        if live_joints is not None:
            for channel in self.channels.values():
                channel.enabled = channel.spec.joint in live_joints
        leader = [j for j, c in self.channels.items() if c.spec.source.kind == "leader"]
        self.gate: StartGate | None = None
        self._gated_live: dict[int, bool] = {}
        if leader:
            settings = rig.inputs.get("leader", {})
            self.gate = StartGate(
                leader,
                math.radians(float(settings["gate_deg"])) if "gate_deg" in settings else DEFAULT_GATE_RAD,
                math.radians(float(settings["couple_speed_deg_s"]))
                if "couple_speed_deg_s" in settings
                else DEFAULT_COUPLE_SPEED_RAD_S,
            )
            for j in leader:  # off live until the gate opens
                self._gated_live[j] = self.channels[j].enabled
                self.channels[j].enabled = False
        self._routes: dict[str, list[Channel]] = {}
        for channel in self.channels.values():
            self._routes.setdefault(channel.spec.source.address, []).append(channel)
        self.ignored = {source.name: 0 for source in self.inputs}
        self.controls = 0
        #: ``/player/clip`` names that are no clip, and how often each came (kept to :data:`MAX_CLIP_WARNINGS`
        #: names; later names count under ``"..."``).
        self.unknown_clips: dict[str, int] = {}
        self.t = 0.0
        self.phase = "start"
        self.layers: Layers | None = None
        self._stop_requested = False

    def request_stop(self) -> None:
        """Ask the loop to decelerate to rest and end (safe from a signal handler)."""
        self._stop_requested = True

    def run(self) -> PuppetSummary:
        """Run; return the summary. The log is written however the run ends."""
        try:
            return self._run()
        finally:
            self.log.write()

    def _run(self) -> PuppetSummary:
        robot, backend, dt = self.robot, self.backend, self.options.dt
        joints = robot.joints
        present = list(backend.read().positions)
        self.log.begin(dt)
        layers = Layers(robot, self.channels, self.deck, present, dt, self.rig.fade_s)
        self.layers = layers
        first, first_v = self._first_frame(present)
        points = ramp(present, first, joints, dt, end_velocity=first_v)[:-1]
        # The layers take over where the ramp was heading: at the first frame on t = 0, at the clip's speed.
        layers.start([q - v * dt for q, v in zip(first, first_v, strict=True)], first_v)
        n_ramp = len(points)
        safety = SafetyFilter(joints, dt, present)
        ticker = Ticker(self.clock, dt)
        late_limit = LATE_FRACTION * dt
        duration = self.options.duration
        tail: list[list[float]] | None = None
        tail_k0 = 0
        ticks = late = missed = live_ticks = 0
        worst = 0.0
        stopped = False
        overrun = OverrunWatch(dt)  # the same rule as play's
        while True:
            tick = ticker.wait()
            k = tick.number
            missed += tick.missed
            if overrun.tick(k, tick.missed):
                warnings.warn(overrun.describe(), PlayerWarning, stacklevel=2)
            t = (k - n_ramp) * dt
            if tail is None and (self._stop_requested or (duration is not None and t > duration + 1e-9)):
                stopped = self._stop_requested
                tail = stop_ramp(safety.positions, safety.velocities, joints, dt)
                tail_k0 = k
                self.phase = "stop"
            measured = backend.read().positions
            now = self.clock.now()
            self._poll(now, t)
            for channel in self.channels.values():
                channel.update(now, dt)
            if tail is not None:
                i = k - tail_k0
                if i >= len(tail):
                    break
                target = tail[i]
            elif k < n_ramp:
                target = points[k]
                self.phase = "start"
            else:
                self.phase = "live"
                if self.gate is not None and not self.gate.open:
                    self._check_gate(measured)
                target = layers.step(t)
                live_ticks += 1
            command = safety.apply(target)
            wall = time.time()
            backend.send(command)
            self.t = t
            self.log.record(t, wall, tick.lateness, self._inputs(), command, measured)
            if self.recorder is not None and self.phase == "live":
                # One command a tick, one tick apart: the stream the safety filter bounded, tick by tick. Not when
                # the tick ran (a late tick stretched the recorded time and the take seemed faster than the limits
                # let it move), nor its scheduled time (after a missed tick the filter's one step would be spread
                # over several ticks: a dip the replay's check calls an acceleration past the limit).
                self.recorder.append((live_ticks - 1) * dt, command)
            ticks += 1
            if tick.lateness > late_limit:
                late += 1
            worst = max(worst, tick.lateness)
            if self.on_tick is not None:
                self.on_tick(self)
        return PuppetSummary(
            ticks=ticks,
            live_ticks=live_ticks,
            late_ticks=late,
            missed_ticks=missed,
            worst_lateness_s=worst,
            stopped=stopped,
            overrun_s=overrun.overrun_s,
            clamps={j.name: c for j, c in zip(joints, safety.clamp_counts, strict=True) if c},
            channels=[
                ChannelSummary(c.spec.joint, c.spec.source.address, c.received, c.rejected, c.losses, c.state)
                for c in self.channels.values()
            ],
            ignored=dict(self.ignored),
            controls=self.controls,
            transitions=layers.transitions,
            tracking=self.log.telemetry.tracking(),
            backend_stats=backend.stats(),
            leader_coupled=None if self.gate is None else self.gate.open,
            leader_gap_rad=self._gap(),
            unknown_clips=dict(self.unknown_clips),
            # Only inputs that parse packets have these counters (OscInput); the others have nothing to count.
            malformed={s.name: dict(s.malformed_kinds) for s in self.inputs if hasattr(s, "malformed_kinds")},
            dropped={s.name: int(s.dropped) for s in self.inputs if hasattr(s, "dropped")},
        )

    def _gap(self) -> tuple[str, float] | None:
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

    def _inputs(self) -> list[float | None]:
        out: list[float | None] = [None] * len(self.robot.joints)
        for j, channel in self.channels.items():
            out[j] = channel.input
        return out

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
