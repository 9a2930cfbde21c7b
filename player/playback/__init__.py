"""Playback: the clock, the motion sampled at scheduled times, the safety filter, the loop and its telemetry.

:mod:`~player.playback.session` is the scripting entry point (:func:`plan` then :func:`play`); the rest are its
parts: :mod:`~player.playback.clock` (absolute deadlines, a fake clock), :mod:`~player.playback.motion` (what
to play), :mod:`~player.playback.safety` (pre-flight and the per-tick filter), :mod:`~player.playback.loop` (one
run on one backend) and :mod:`~player.playback.telemetry` (the log and the summary's tracking figures).
"""

from player.playback.clock import Clock, FakeClock, MonotonicClock, Ticker
from player.playback.loop import Playback, PlaybackSummary
from player.playback.motion import Motion, build_motion
from player.playback.options import PlaybackOptions
from player.playback.safety import SafetyFilter, Violation, preflight
from player.playback.session import Plan, plan, play
from player.playback.telemetry import Telemetry

__all__ = [
    "Clock",
    "FakeClock",
    "MonotonicClock",
    "Motion",
    "Playback",
    "PlaybackOptions",
    "PlaybackSummary",
    "Plan",
    "SafetyFilter",
    "Telemetry",
    "Ticker",
    "Violation",
    "build_motion",
    "plan",
    "play",
    "preflight",
]
