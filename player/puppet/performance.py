"""Puppeteering from a script: :func:`perform` does what ``player puppet`` does, the command line only prints.

::

    from player import load_robot, smooth_stop
    from player.puppet import load_rig, perform

    robot = load_robot()
    with smooth_stop() as stop:  # Ctrl-C or SIGTERM: the smooth stop
        result = perform(load_rig("osc_arm"), robot, clips=["wave"], duration=30, stop=stop)
    print(result.summary.live_ticks, result.summary.tracking_events)

It loads the clips (layered under the live channels, switched by ``/player/clip``), opens the rig's inputs and the
backend, runs the live source on the one loop (:class:`~player.puppet.puppet_run.PuppetRun`), and, when asked,
records the pass into a take (:mod:`~player.puppet.recorder`).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from player.animation import Animation, load_animation
from player.errors import OptionError, UnknownOptionError
from player.playback.clock import Clock
from player.playback.motion import build_motion
from player.playback.telemetry import Telemetry
from player.puppet.clip_deck import ClipDeck
from player.puppet.input_event import InputSource
from player.puppet.puppet_run import PuppetOptions, PuppetRun, PuppetSummary
from player.puppet.recorder import RecordedTake, TakeRecorder
from player.puppet.rig import Rig
from player.robot import Robot

#: The largest deviation (deg) of a take's keys from what was commanded, by default.
DEFAULT_TAKE_TOLERANCE_DEG = 0.3


@dataclass(frozen=True)
class Clips:
    """The clips a performance layers its live channels on.

    Attributes:
        deck: The clips, named by file stem, the first one playing; None without clips.
        animations: The animations, in the order given.
    """

    deck: ClipDeck | None
    animations: tuple[Animation, ...]


@dataclass(frozen=True)
class Performance:
    """What :func:`perform` did.

    Attributes:
        summary: The run's figures.
        take: The take written (``record``), or None.
        journal_failure: Why the take's journal could not be written mid-run (a full disk), or None; the journal
            then holds what reached the disk, for :func:`~player.puppet.recorder.recover_take`.
        journal: The take's journal path (``record``), or None.
    """

    summary: PuppetSummary
    take: RecordedTake | None
    journal_failure: str | None
    journal: Path | None


def load_clips(paths: Sequence[str | os.PathLike[str]], robot: Robot, rate: float) -> Clips:
    """Load and prepare clips for ``robot`` at ``rate`` (Hz); the first one plays from the start.

    Raises:
        InputError: A clip does not load.
        OptionError: Two clips share a file stem (clips are named by it; field ``clips``).
    """
    motions = {}
    animations = []
    for path in paths:
        animation = load_animation(path)
        animations.append(animation)
        name = Path(path).stem
        if name in motions:
            raise OptionError(
                f"expected clips with different file stems, found {name!r} twice", field="clips"
            )
        motions[name] = build_motion(animation, robot, rate).motion
    deck = ClipDeck(motions, robot, 1.0 / rate) if motions else None
    if deck is not None:
        deck.play(deck.names[0], 0.0)
    return Clips(deck, tuple(animations))


def check_record_channels(rig: Rig, names: Sequence[str]) -> list[str]:
    """The channels a layered recording redoes, checked against the rig (field ``record_channels``)."""
    valid = [c.joint for c in rig.channels]
    for name in names:
        if name not in valid:
            raise UnknownOptionError("channel", name, valid, field="record_channels")
    if not names:
        raise OptionError("expected channel names, found none", field="record_channels")
    return list(names)


def _recording(
    rig: Rig, loaded: Clips, live_joints: list[str] | None, rate: float, duration: float | None
) -> tuple[PuppetOptions, list[str]]:
    """The run's options and the joints a take records: the live channels and the clips' tracks.

    Redoing some channels over a clip (``live_joints``) without a duration lasts one pass of the clip, so the take's
    tracks line up with the clip's.
    """
    options = PuppetOptions(rate=rate, duration=duration)
    if live_joints is not None:
        if loaded.animations and duration is None:
            options = PuppetOptions(rate=rate, duration=loaded.animations[0].duration)
        return options, list(live_joints)
    recorded = [c.joint for c in rig.channels]
    recorded += [j for a in loaded.animations for j in a.tracks if j not in recorded]
    return options, recorded


def perform(
    rig: Rig,
    robot: Robot,
    backend: str = "sim",
    *,
    port: str | None = None,
    baud: int | None = None,
    clips: Sequence[str | os.PathLike[str]] = (),
    record: str | os.PathLike[str] | None = None,
    record_channels: Sequence[str] | None = None,
    tolerance_deg: float = DEFAULT_TAKE_TOLERANCE_DEG,
    rate: float = 100.0,
    duration: float | None = None,
    log: Telemetry | None = None,
    clock: Clock | None = None,
    inputs: Sequence[InputSource] | None = None,
    on_ready: Callable[[Sequence[InputSource]], None] | None = None,
    on_tick: Callable[[PuppetRun], None] | None = None,
    stop: threading.Event | None = None,
    **backend_options: object,
) -> Performance:
    """Perform live with ``rig`` on ``robot``: open the inputs and the backend, run, record; always close them.

    Args:
        rig: The rig (see :func:`~player.puppet.rig.load_rig`).
        robot: The robot (see :func:`player.load_robot`).
        backend: ``sim`` or ``dynamixel`` (see :func:`player.backends.open_backend`).
        port: The serial port (dynamixel; default: the robot file's).
        baud: The baud rate (dynamixel; default: the robot file's).
        clips: Animations to layer the live channels on (``/player/clip STEM`` switches; the first one loops).
        record: Record what is commanded into this take (an animation file), or None.
        record_channels: Record only these channels: the others play the first clip, and the take keeps its
            tracks for them (a layered pass; without ``duration`` the run lasts one pass of the clip).
        tolerance_deg: The largest deviation of the take's keys from what was commanded (deg).
        rate: The control rate (Hz).
        duration: Live time to run for (s), then the smooth stop; None runs until ``stop`` is set.
        log: The per-tick log (a :class:`Telemetry` made with ``live=True``), or None.
        clock: The time source (the wall clock by default).
        inputs: Inputs to use instead of the rig's own (scripted input in tests), or None.
        on_ready: Called with the open inputs once everything is open, just before the run starts.
        on_tick: Called after each tick with the run (status lines).
        stop: Set it (from a signal handler, another thread) to bring the run to a smooth stop.
        **backend_options: More backend options (``view`` for the sim).

    Raises:
        InputError: Bad input (options, clips, channels); nothing moved.
    """
    from player.backends.registry import open_backend
    from player.playback.clock import MonotonicClock
    from player.puppet.devices import open_inputs

    rig = rig.for_robot(robot)  # its joints checked, each channel in its joint's unit
    PuppetOptions(rate=rate, duration=duration).validate()
    live_joints = check_record_channels(rig, record_channels) if record_channels is not None else None
    loaded = load_clips(clips, robot, rate)
    options, recorded = _recording(rig, loaded, live_joints, rate, duration)
    run = partial(PuppetRun, rig, robot, options=options, deck=loaded.deck, log=log, live_joints=live_joints)
    with ExitStack() as stack:
        opened = list(inputs) if inputs is not None else open_inputs(rig, stack)
        recorder = TakeRecorder(record, robot, recorded, rate) if record is not None else None
        with open_backend(robot, backend, port, baud, dt=options.dt, **backend_options) as bus:
            the_clock = MonotonicClock() if clock is None else clock
            live = run(
                backend=bus, clock=the_clock, inputs=opened, recorder=recorder, on_tick=on_tick, stop=stop
            )
            if on_ready is not None:
                on_ready(opened)
            summary = live.run()
    if recorder is None:
        return Performance(summary, None, None, None)
    layered_on = loaded.animations[0] if (loaded.animations and live_joints is not None) else None
    take = recorder.finish(layered_on, tolerance_deg)
    return Performance(summary, take, recorder.failure, recorder.journal.path)
