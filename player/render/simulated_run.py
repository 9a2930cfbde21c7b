"""A run on the simulated arm as fast as it computes, kept in memory as the log a video is made from.

The same loop as ``player play --fast``: soft start, the safety filter on every tick, then the motion; only the
clock is simulated. The video is then sampled from what was *measured*, as a camera would have seen it.
"""

from __future__ import annotations

import time
from typing import NamedTuple

from player.backends.base import Backend
from player.playback.clock import FakeClock
from player.playback.loop import Playback, PlaybackOptions, PlaybackSummary
from player.playback.motion import Motion
from player.playback.telemetry import Telemetry
from player.render.run_log import RunLog
from player.robot import Robot

__all__ = ["SimulatedRun", "simulate_run"]


class SimulatedRun(NamedTuple):
    """A finished fast run.

    Attributes:
        log: One row per tick (soft start at negative time, then the motion, then the settle).
        summary: The playback summary, as ``play`` prints it.
        physics_s: Wall time the run took (s): physics, sampling and safety.
    """

    log: RunLog
    summary: PlaybackSummary
    physics_s: float


def simulate_run(
    motion: Motion, robot: Robot, backend: Backend, options: PlaybackOptions, source: str = "<sim>"
) -> SimulatedRun:
    """Play ``motion`` on ``backend`` (open it first) on a fake clock and return the run's log.

    Raises:
        PlayerError: Whatever the playback loop raises (limits, backend errors).
    """
    telemetry = Telemetry(robot.joint_names)
    started = time.perf_counter()
    summary = Playback(motion, robot, backend, FakeClock(), options, telemetry).run()
    physics_s = time.perf_counter() - started
    log = RunLog.from_rows(
        robot.joint_names, telemetry.times, telemetry.lateness, telemetry.commands, telemetry.measured, source
    )
    return SimulatedRun(log, summary, physics_s)
