"""Live puppeteering: OSC, MIDI, gamepad or leader-arm input drives joints, layered on clips, recorded.

The parts, one concept per module: :mod:`~player.puppet.rig` (the rig file), :mod:`~player.puppet.mapping`
(raw value to joint target), :mod:`~player.puppet.one_euro` and :mod:`~player.puppet.spring` (filters),
:mod:`~player.puppet.channel` (one channel at run time), :mod:`~player.puppet.inertialization` and
:mod:`~player.puppet.layers` (live over clip, velocity-continuous transitions), :mod:`~player.puppet.clip_deck`
(clips), the inputs (:mod:`~player.puppet.osc_input`, :mod:`~player.puppet.midi_input`), the live source
(:mod:`~player.puppet.live_source`) its run on the one loop (:mod:`~player.puppet.puppet_run`), the whole performance as one call
(:mod:`~player.puppet.performance`), and the recorder
(:mod:`~player.puppet.recorder`); and a test signal for a rig, :mod:`~player.puppet.sine_sender` (OSC messages
encoded by :mod:`~player.puppet.osc_message`).
"""

from player.puppet.channel import Channel
from player.puppet.clip_deck import ClipDeck
from player.puppet.inertialization import Inertialization
from player.puppet.input_event import InputEvent, InputSource, ScriptedInput
from player.puppet.layers import Layers
from player.puppet.live_source import LiveSource
from player.puppet.mapping import AxisMap
from player.puppet.one_euro import OneEuroFilter
from player.puppet.performance import Performance, load_clips, perform
from player.puppet.puppet_run import PuppetOptions, PuppetRun, PuppetSummary
from player.puppet.rig import ChannelSpec, Rig, load_rig, parse_rig
from player.puppet.sine_sender import Sine, SineSender
from player.puppet.spring import CriticallyDampedSpring

__all__ = [
    "AxisMap",
    "Channel",
    "ChannelSpec",
    "ClipDeck",
    "CriticallyDampedSpring",
    "Inertialization",
    "InputEvent",
    "InputSource",
    "Layers",
    "OneEuroFilter",
    "Performance",
    "LiveSource",
    "PuppetRun",
    "PuppetOptions",
    "PuppetSummary",
    "Rig",
    "ScriptedInput",
    "Sine",
    "SineSender",
    "load_clips",
    "load_rig",
    "parse_rig",
    "perform",
]
