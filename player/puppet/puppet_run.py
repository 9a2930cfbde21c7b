"""One live performance: a :class:`~player.puppet.live_source.LiveSource` on the one loop, and its summary.

The loop (:class:`~player.playback.loop.Loop`) is the one ``play`` runs: a soft start from the present pose, every
command through the safety filter, the smooth stop (a stop request, or ``duration``), the overrun warning, the
tracking watch (a joint held by an obstacle while puppeteering is reported, and on ``on_tracking_error: stop``
stops the run) and the log (:class:`~player.playback.telemetry.Telemetry` with its live columns). What is
puppet's own is the source, and what the summary adds: per channel counts, ignored and malformed messages, the
leader's coupling.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from player.backends.base import Backend
from player.errors import OptionError
from player.playback.clock import Clock
from player.playback.loop import Loop, PlaybackSummary, Recorder
from player.playback.options import MAX_RATE_HZ, MIN_RATE_HZ
from player.playback.phases import Step
from player.playback.telemetry import Telemetry
from player.puppet.channel import Channel
from player.puppet.clip_deck import ClipDeck
from player.puppet.input_event import InputSource
from player.puppet.layers import Layers
from player.puppet.live_source import LiveSource
from player.puppet.rig import Rig
from player.puppet.start_gate import StartGate
from player.robot import Robot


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
        """Raise :class:`~player.errors.OptionError` naming the parameter that is out of range."""
        if not (math.isfinite(self.rate) and MIN_RATE_HZ <= self.rate <= MAX_RATE_HZ):
            raise OptionError(
                f"expected a control rate from {MIN_RATE_HZ:g} to {MAX_RATE_HZ:g} Hz, found {self.rate}",
                field="rate",
            )
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise OptionError(
                f"expected a positive number of seconds, found {self.duration}", field="duration"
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
class PuppetSummary(PlaybackSummary):
    """What happened during a live run: every run's figures (:class:`PlaybackSummary`), and the live ones.

    Attributes:
        live_ticks: Ticks of the live phase (``source_ticks``).
        channels: Per channel counts.
        ignored: Per input, messages for no channel (unknown addresses, unknown control messages).
        controls: Control messages applied.
        transitions: Transitions started (all joints).
        leader_coupled: Whether the leader arm's start gate opened (None without a leader).
        leader_gap_rad: While it stayed closed, the largest gap it saw last (rad), and on which joint.
        unknown_clips: ``/player/clip`` names that are no clip, and how often each came.
        malformed: Per input that parses packets (OSC), the packets refused as malformed, per kind of fault.
        dropped: Per input that caps its messages per tick (OSC), the messages dropped in a flood.
    """

    live_ticks: int = 0
    channels: list[ChannelSummary] = field(default_factory=list)
    ignored: dict[str, int] = field(default_factory=dict)
    controls: int = 0
    transitions: int = 0
    leader_coupled: bool | None = None
    leader_gap_rad: tuple[str, float] | None = None
    unknown_clips: dict[str, int] = field(default_factory=dict)
    malformed: dict[str, dict[str, int]] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)


class PuppetRun:
    """Runs one live performance on one backend.

    Args:
        rig: The rig (its joints must be the robot's; see :meth:`Rig.check_joints`).
        robot: The robot (joint order, limits, home).
        backend: Where commands go; must be open.
        clock: Time source (a fake clock in tests).
        inputs: The open inputs.
        options: Rate and duration.
        deck: Clips to layer on (the caller starts one with :meth:`ClipDeck.play`), or None.
        log: The per-tick log (:class:`Telemetry` with ``live=True``); when None, one without a file that keeps
            its rows in memory.
        recorder: Takes what was commanded on each live tick, or None.
        live_joints: Only these channels take live input (the others play the clip), or None for all.
        on_tick: Called after each tick with the run (for status lines: :attr:`phase`, :attr:`t`...).
        stop: An event that, once set, turns the run into a smooth stop (:meth:`request_stop` sets it).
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
        log: Telemetry | None = None,
        recorder: Recorder | None = None,
        live_joints: Sequence[str] | None = None,
        on_tick: Callable[[PuppetRun], None] | None = None,
        stop: threading.Event | None = None,
    ) -> None:
        options.validate()
        rig = rig.for_robot(robot)  # checks its joints; a slide channel's `to` in metres
        self.robot, self.options, self.on_tick = robot, options, on_tick
        self.source = LiveSource(rig, robot, inputs, options.dt, deck=deck, live_joints=live_joints)
        self.telemetry = log if log is not None else Telemetry(robot.joint_names, keep_rows=True, live=True)
        self.loop = Loop(
            self.source,
            robot,
            backend,
            clock,
            options.dt,
            telemetry=self.telemetry,
            duration=options.duration,
            recorder=recorder,
            on_tick=self._ticked,
            stop=stop,
        )
        #: The live time of the last tick (s; negative during the soft start).
        self.t = 0.0
        #: The phase of the last tick: ``start`` (the soft start), ``live`` or ``stop``.
        self.phase = "start"

    @property
    def channels(self) -> dict[int, Channel]:
        """Joint index -> its channel."""
        return self.source.channels

    @property
    def layers(self) -> Layers | None:
        """The layers, once the run started."""
        return self.source.layers

    @property
    def gate(self) -> StartGate | None:
        """The leader arm's start gate (None without a leader)."""
        return self.source.gate

    def request_stop(self) -> None:
        """Ask the loop to decelerate to rest and end (safe from a signal handler)."""
        self.loop.request_stop()

    def _ticked(self, step: Step, k: int) -> None:
        self.t = step.t
        self.phase = "start" if step.phase == "ramp" else step.phase
        if self.on_tick is not None:
            self.on_tick(self)

    def run(self) -> PuppetSummary:
        """Run; return the summary. The log is written however the run ends."""
        run = self.loop.run()
        source = self.source
        inputs = source.inputs
        return PuppetSummary(
            **{f.name: getattr(run, f.name) for f in dataclasses.fields(PlaybackSummary)},
            live_ticks=run.source_ticks,
            channels=[
                ChannelSummary(c.spec.joint, c.spec.source.address, c.received, c.rejected, c.losses, c.state)
                for c in source.channels.values()
            ],
            ignored=dict(source.ignored),
            controls=source.controls,
            transitions=source.layers.transitions if source.layers is not None else 0,
            leader_coupled=None if source.gate is None else source.gate.open,
            leader_gap_rad=source.leader_gap(),
            unknown_clips=dict(source.unknown_clips),
            # Only inputs that parse packets have these counters (OscInput); the others have nothing to count.
            malformed={s.name: dict(s.malformed_kinds) for s in inputs if hasattr(s, "malformed_kinds")},
            dropped={s.name: int(s.dropped) for s in inputs if hasattr(s, "dropped")},
        )
