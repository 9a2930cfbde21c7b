"""The emulated servo's trapezoid profile: bounded speed and acceleration, no overshoot, trapezoid timing."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.bus.profile import TrapezoidProfile

DT = 0.001


def _run(profile: TrapezoidProfile, goal: float, speed: float, accel: float, seconds: float) -> list[float]:
    positions = []
    for _ in range(round(seconds / DT)):
        profile.advance(goal, speed, accel, DT)
        positions.append(profile.position)
    return positions


@given(st.floats(-5000, 5000), st.floats(10, 3000), st.floats(100, 50000))
def test_bounded_speed_and_acceleration_without_overshoot(goal: float, speed: float, accel: float) -> None:
    profile = TrapezoidProfile(0.0)
    previous_velocity = 0.0
    previous_distance = abs(goal)
    low, high = sorted((0.0, goal))
    for _ in range(1000):
        profile.advance(goal, speed, accel, DT)
        assert low - 1e-9 <= profile.position <= high + 1e-9  # never overshoots
        assert abs(goal - profile.position) <= previous_distance  # never moves away
        previous_distance = abs(goal - profile.position)
        assert abs(profile.velocity) <= speed * (1 + 1e-12)
        if profile.position != goal:  # the arrival step snaps to the goal and stops
            assert abs(profile.velocity - previous_velocity) <= accel * DT * (1 + 1e-9)
        previous_velocity = profile.velocity


def test_trapezoid_timing() -> None:
    # d = 2000 pulses, v = 1000 /s, a = 4000 /s^2: ramp 0.25 s (125 pulses each way), cruise 1.75 s: T = 2.25 s.
    profile = TrapezoidProfile(0.0)
    path = _run(profile, 2000.0, 1000.0, 4000.0, 3.0)
    arrival = next(i for i, p in enumerate(path) if p == 2000.0) * DT
    assert arrival == pytest.approx(2000 / 1000 + 1000 / 4000, abs=0.01)
    assert path[round(0.25 / DT) - 1] == pytest.approx(125.0, abs=2.0)


def test_no_profile_jumps_and_zero_dt_does_nothing() -> None:
    profile = TrapezoidProfile(10.0)
    profile.advance(500.0, 100.0, 0.0, 0.0)
    assert profile.position == 10.0
    profile.advance(500.0, 0.0, 0.0, DT)
    assert (profile.position, profile.velocity) == (500.0, 0.0)


def test_goal_reversal_brakes_smoothly() -> None:
    profile = TrapezoidProfile(0.0)
    _run(profile, 10000.0, 1000.0, 2000.0, 1.0)  # cruising at +1000 /s
    assert profile.velocity == pytest.approx(1000.0)
    before = profile.velocity
    profile.advance(0.0, 1000.0, 2000.0, DT)
    assert profile.velocity == pytest.approx(before - 2000.0 * DT)  # decelerates, no instant reversal
    path = _run(profile, 0.0, 1000.0, 2000.0, 5.0)
    assert path[-1] == 0.0
