"""A run on the simulated arm as fast as it computes, kept in memory as the log a video is made from.

The same loop as a fast run of ``player play``: soft start, the safety filter on every tick, then the motion; only the
clock is simulated. The video is then sampled from what was *measured*, as a camera would have seen it.
"""

from __future__ import annotations

import time
from typing import NamedTuple

from player.backends.base import Backend
from player.playback.clock import FakeClock
from player.playback.loop import PlaybackSummary
from player.playback.session import Plan, play
from player.playback.telemetry import Telemetry
from player.render.run_log import RunLog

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


def simulate_run(the_plan: Plan, backend: Backend, *, clamp: bool = False) -> SimulatedRun:
    """Play ``the_plan`` on ``backend`` (open it first) on a fake clock and return the run's log.

    Args:
        the_plan: From :func:`player.playback.session.plan`.
        backend: The simulated arm, open.
        clamp: Play a plan with limit violations anyway (clamped), as ``player play`` does when told to clamp.

    Raises:
        PlayerError: Whatever playing raises (an unsafe plan without ``clamp``, backend errors).
    """
    robot = the_plan.robot
    telemetry = Telemetry(robot.joint_names, keep_rows=True)
    started = time.perf_counter()
    summary = play(the_plan, backend, clock=FakeClock(), telemetry=telemetry, clamp=clamp)
    physics_s = time.perf_counter() - started
    log = RunLog.from_rows(
        robot.joint_names,
        telemetry.times,
        telemetry.lateness,
        telemetry.commands,
        telemetry.measured,
        the_plan.animation.source,
    )
    return SimulatedRun(log, summary, physics_s)
