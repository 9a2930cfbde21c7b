"""The schedule alone, without a backend: phases in order, times as planned, a bounded stop, ends at rest."""

from __future__ import annotations

import math

import pytest

from player.playback import PlaybackOptions, SafetyFilter
from player.playback.schedule import Schedule, animation_times


class Wave:
    """Joint i: offset + amp * sin^2 envelope (starts and ends at rest)."""

    def __init__(self, names, duration=2.0):
        self.joint_names = tuple(names)
        self.duration = duration

    def positions(self, t):
        t = min(max(t, 0.0), self.duration)
        s = math.sin(math.pi * t / self.duration) ** 2
        return [0.2 + 0.3 * s * math.sin(3.0 * t + i) for i in range(len(self.joint_names))]


def _run(robot, options, present, stop_at_tick=None, skip=()):
    """Drive the schedule through a safety filter as the loop would; return the steps sent."""
    motion = Wave(robot.joint_names)
    schedule = Schedule(motion, robot, present, options)
    safety = SafetyFilter(robot.joints, options.dt, present)
    steps = []
    k = 0
    while k < 100_000:
        if k in skip:
            k += 1
            continue
        step = schedule.step(k, safety, stop_requested=stop_at_tick is not None and k >= stop_at_tick)
        if step is None:
            return schedule, safety, steps
        safety.apply(step.target)
        steps.append(step)
        k += 1
    raise AssertionError("the schedule never ended")


@pytest.mark.parametrize("end_pose", ["hold", "home"])
def test_phases_come_in_order_and_the_animation_is_sampled_at_its_planned_times(robot3, end_pose):
    options = PlaybackOptions(rate=100.0, end_pose=end_pose)
    schedule, safety, steps = _run(robot3, options, present=[-0.4, 0.5, 0.1])
    phases = [s.phase for s in steps]
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order == ["ramp", "animation", end_pose] or order == ["ramp", "animation"]
    ramp_times = [s.t for s in steps if s.phase == "ramp"]
    assert ramp_times and all(t < 0 for t in ramp_times)
    assert [s.t for s in steps if s.phase == "animation"] == animation_times(options, 2.0)
    # Ends at rest on the last frame (hold) or on home.
    goal = list(robot3.home) if end_pose == "home" else Wave(robot3.joint_names).positions(2.0)
    assert safety.positions == pytest.approx(goal, abs=1e-9)
    assert max(map(abs, safety.velocities)) < 1e-9
    assert not schedule.stopped


def test_a_stop_request_decelerates_within_the_limits_and_ends_at_rest(robot3):
    options = PlaybackOptions(rate=200.0)
    schedule, safety, steps = _run(robot3, options, present=list(robot3.home), stop_at_tick=150)
    assert schedule.stopped
    stop_steps = [s for s in steps if s.phase == "stop"]
    assert stop_steps and all(s.phase == "stop" for s in steps[steps.index(stop_steps[0]) :])
    assert len(stop_steps) <= 0.5 * options.rate  # about 0.3 s
    assert max(map(abs, safety.velocities)) < 1e-9
    # Animation time keeps running forward through the stop (the log stays monotonic).
    times = [s.t for s in steps]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))


def test_missed_ticks_skip_animation_time_instead_of_stalling(robot3):
    options = PlaybackOptions(rate=100.0)
    schedule, _, steps = _run(robot3, options, present=list(robot3.home), skip=set(range(40, 45)))
    anim = [s.t for s in steps if s.phase == "animation"]
    planned = animation_times(options, 2.0)
    assert len(anim) < len(planned) and set(anim) <= set(planned)


def test_a_joint_found_beyond_its_limit_starts_from_the_limit_and_the_filter_never_acts(robot3, recwarn):
    """The backend brings such a joint back to its nearest limit before playing; the ramp starts there."""
    upper = robot3.joints[0].upper
    present = [upper + 0.05, 0.5, 0.1]  # 2.9 deg beyond the limit, as a slumped, freshly powered arm
    options = PlaybackOptions(rate=100.0)
    _, safety, steps = _run(robot3, options, present=present)
    assert steps[0].phase == "ramp" and steps[0].target[0] <= upper
    assert all(step.target[0] <= upper + 1e-12 for step in steps)
    assert safety.clamp_counts == [0, 0, 0]  # every target was within the limits as planned: nothing clipped
