import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from player.puppet.mapping import AxisMap
from player.puppet.rig import parse_rig


def axis(**fields):
    channel = {"source": "osc:/x", "to": [-45, 45], **fields}
    rig = parse_rig({"version": 1, "inputs": {"osc": {}}, "channels": {"j0": channel}}, "<test>")
    return AxisMap(rig.channels[0])


def deg(x):
    return math.degrees(x)


def test_linear_range_maps_ends_and_centre():
    m = axis(range=[0.0, 1.0])
    assert deg(m(0.0)) == pytest.approx(-45)
    assert deg(m(0.5)) == pytest.approx(0)
    assert deg(m(1.0)) == pytest.approx(45)
    assert deg(m(0.75)) == pytest.approx(22.5)


def test_separate_halves_around_centre():
    m = axis(range=[0.0, 1.0], center=0.2)
    assert deg(m(0.2)) == pytest.approx(0)
    assert deg(m(0.1)) == pytest.approx(-22.5)  # half of the lower half
    assert deg(m(0.6)) == pytest.approx(22.5)  # half of the upper half


def test_clamped_to_the_output_range():
    m = axis(range=[0.0, 1.0])
    assert deg(m(-3.0)) == pytest.approx(-45)
    assert deg(m(7.0)) == pytest.approx(45)


@given(st.floats(0.01, 0.9))
def test_deadzone_is_rescaled_no_step_at_its_edge(d):
    m = axis(deadzone=d)
    eps = 1e-9
    assert m(d) == pytest.approx(0.0, abs=1e-12)
    assert m(d + eps) == pytest.approx(0.0, abs=1e-6)
    assert m(-d - eps) == pytest.approx(0.0, abs=1e-6)
    # Continuous and still reaching the full range.
    assert deg(m(1.0)) == pytest.approx(45)
    assert deg(m(-1.0)) == pytest.approx(-45)
    xs = [-1 + 2 * k / 2000 for k in range(2001)]
    ys = [m(x) for x in xs]
    steps = [abs(b - a) for a, b in zip(ys, ys[1:], strict=False)]
    assert max(steps) <= math.radians(90) / 2000 / (1 - d) * 1.0001


def test_invert_mirrors():
    plain, inverted = axis(), axis(invert=True)
    for x in (-1, -0.3, 0, 0.6, 1):
        assert inverted(x) == pytest.approx(-plain(x))


def test_expo_is_finer_near_centre_and_keeps_the_ends():
    m = axis(curve="expo 0.5")
    assert deg(m(1.0)) == pytest.approx(45)
    assert deg(m(0.5)) == pytest.approx(45 * (0.5 * 0.5 + 0.5 * 0.125))
    assert abs(m(0.2)) < abs(axis()(0.2))


def test_smoothstep_curve_is_flat_at_the_ends_and_odd():
    m = axis(curve="smoothstep")
    assert deg(m(0.0)) == pytest.approx(0)
    assert deg(m(1.0)) == pytest.approx(45)
    assert m(-0.4) == pytest.approx(-m(0.4))
    slope_end = (m(1.0) - m(0.999)) / 0.001
    slope_mid = (m(0.0005) - m(-0.0005)) / 0.001
    assert slope_end < 0.01 * slope_mid


@given(st.floats(-2, 2), st.floats(-2, 2))
def test_monotone(a, b):
    m = axis(curve="expo 0.7", deadzone=0.1)
    lo, hi = min(a, b), max(a, b)
    assert m(lo) <= m(hi) + 1e-15
