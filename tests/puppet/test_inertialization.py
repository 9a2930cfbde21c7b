import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st

from player.puppet.inertialization import MIN_DURATION_S, Inertialization


def velocity(curve, t, h=1e-6):
    return (curve.offset(t + h) - curve.offset(t - h)) / (2 * h)


@given(st.floats(-1, 1), st.floats(-10, 10), st.floats(0.05, 2.0))
@example(-5e-324, 1.0, 0.05)  # a subnormal offset closing: t1 = 2.5e-323, and t1 * 1e-6 was 0
@example(-5e-324, 10.0, 0.05)  # -5 x0 / v0 underflowed to 0: the product divided by zero
@example(1e-300, -10.0, 2.0)
def test_starts_at_x0_v0_and_lands_at_rest(x0, v0, duration):
    curve = Inertialization(x0, v0, duration)
    assert curve.offset(0.0) == x0
    h = curve.t1 * 1e-6
    assert (curve.offset(h) - x0) / h == pytest.approx(v0, abs=1e-3 * (1 + abs(v0) + abs(x0) / curve.t1))
    t1 = curve.t1
    assert 0 < t1 <= duration
    assert curve.offset(t1) == 0.0
    assert abs(curve.offset(t1 * (1 - 1e-3))) <= 1e-11 * (5 * abs(x0) + abs(v0) * t1)
    # Velocity is zero at t1 too (fourth-order contact: x' ~ (1 - t/t1)^3 just before).
    assert abs(velocity(curve, t1 * (1 - 1e-3), h=t1 * 1e-5)) < 1e-6 * (1 + abs(x0) / t1 + abs(v0))


@given(st.floats(-1, 1).filter(lambda x: abs(x) > 1e-6), st.floats(-20, 20), st.floats(0.05, 2.0))
def test_never_crosses_zero_no_overshoot_of_the_new_source(x0, v0, duration):
    curve = Inertialization(x0, v0, duration)
    for k in range(1001):
        assert curve.offset(curve.t1 * k / 1000) * x0 >= -1e-15


@given(st.floats(-1e-6, 1e-6), st.floats(-20, 20), st.floats(0.05, 2.0))
@example(-5e-324, 10.0, 0.05)
def test_tiny_closing_offsets_pass_zero_by_at_most_v0_times_the_floor(x0, v0, duration):
    assume(x0 * v0 < 0)
    curve = Inertialization(x0, v0, duration)
    assert MIN_DURATION_S <= curve.t1 <= duration
    sign = 1 if x0 > 0 else -1
    for k in range(1001):
        assert curve.offset(curve.t1 * k / 1000) * sign >= -abs(v0) * MIN_DURATION_S


def test_opening_offset_keeps_its_velocity_no_v0_clamp():
    # The offset is opening at the switch (v0 has x0's sign): Bollo's clamp would set v0 to 0, a velocity jump.
    curve = Inertialization(0.1, 2.0, 0.5)
    assert curve.t1 == 0.5
    assert velocity(curve, 1e-4) == pytest.approx(2.0, rel=1e-2)
    assert max(curve.offset(k / 1000) for k in range(500)) > 0.1  # it bulges outward first


def test_closing_fast_shortens_the_transition():
    curve = Inertialization(0.1, -2.0, 0.5)
    assert curve.t1 == pytest.approx(5 * 0.1 / 2.0)
