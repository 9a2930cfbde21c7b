from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from player.interpolation.tangents import (
    TANGENT_RULES,
    cardinal_tangents,
    catmull_rom_tangents,
    kochanek_bartels_tangents,
    monotone_tangents,
    rule_tangents,
    zero_tangents,
)


def random_data(seed: int, n: int = 9):
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, n - 1))])
    return t.tolist(), rng.normal(size=n).tolist()


@pytest.mark.parametrize("seed", range(20))
def test_monotone_equals_scipy_pchip_derivatives(seed):
    t, y = random_data(seed, n=2 + seed % 9)
    if seed % 3 == 0:
        y = np.round(np.array(y)).tolist()  # flat segments and repeated values
    m_in, m_out = monotone_tangents(t, y)
    np.testing.assert_allclose(m_out, PchipInterpolator(t, y)(t, 1), rtol=0, atol=1e-13)
    assert m_in == m_out


def test_monotone_end_rule_limits_and_zeroes():
    # d = ((2h0+h1) d0 - h0 d1) / (h0+h1): with d0 = 1, d1 = -10 (turning data) d = 6 > 3 |d0| -> 3 d0
    assert monotone_tangents([0, 1, 2], [0, 1, -9])[0][0] == 3.0
    # d0 = 1, d1 = 10: d = (3 - 10) / 2 < 0, against the secant -> 0
    assert monotone_tangents([0, 1, 2], [0, 1, 11])[0][0] == 0.0
    # a local extremum or a flat neighbour gets slope 0
    assert monotone_tangents([0, 1, 2], [0, 1, 0])[0][1] == 0.0
    assert monotone_tangents([0, 1, 2, 3], [0, 1, 1, 2])[0][1:3] == [0.0, 0.0]


def test_two_keys_are_linear_for_the_secant_rules():
    t, y = [0.5, 2.5], [1.0, 5.0]
    for slopes in (monotone_tangents(t, y), catmull_rom_tangents(t, y)):
        assert slopes == ([2.0, 2.0], [2.0, 2.0])
    assert kochanek_bartels_tangents(t, y, [0.5, 0.0], [0.3, 0.3], [0.1, 0.1]) == ([1.0, 2.0], [1.0, 2.0])


@pytest.mark.parametrize("rule", ["catmull-rom", "kochanek-bartels", "monotone"])
def test_rules_reproduce_straight_lines_on_non_uniform_knots(rule):
    t, _ = random_data(4)
    y = [3.0 - 2.0 * x for x in t]
    zeros = [0.0] * len(t)
    m_in, m_out = rule_tangents(rule, t, y, zeros, zeros, zeros)
    np.testing.assert_allclose(m_in, -2.0, rtol=1e-12)
    np.testing.assert_allclose(m_out, -2.0, rtol=1e-12)


def test_catmull_rom_is_the_chord_slope():
    m, _ = catmull_rom_tangents([0.0, 1.0, 4.0, 5.0], [0.0, 2.0, 3.0, 7.0])
    assert m == [2.0, 3.0 / 4.0, 5.0 / 4.0, 4.0]


def test_cardinal_scales_catmull_rom_per_key_and_tension_one_is_zero():
    t, y = random_data(2)
    cr, _ = catmull_rom_tangents(t, y)
    tension = np.linspace(-0.5, 1.0, len(t)).tolist()
    m, _ = cardinal_tangents(t, y, tension)
    np.testing.assert_allclose(m, (1 - np.array(tension)) * cr, rtol=1e-15)
    assert m[-1] == 0.0
    assert cardinal_tangents(t, y, [1.0] * len(t)) == zero_tangents(t)


def test_kochanek_bartels_hand_example():
    # t = 0, 1, 3; y = 0, 1, 5; middle key T=0.2, C=0.3, B=-0.1; a = 1, b = 4:
    # DS = .8*.9*.7/2*1 + .8*1.1*1.3/2*4 = 2.54, DD = .8*.9*1.3/2*1 + .8*1.1*.7/2*4 = 1.7; m = 2 D / (1 + 2)
    m_in, m_out = kochanek_bartels_tangents([0, 1, 3], [0, 1, 5], [0, 0.2, 0.5], [0, 0.3, 0], [0, -0.1, 0])
    assert m_in[1] == pytest.approx(2 * 2.54 / 3, rel=1e-14)
    assert m_out[1] == pytest.approx(2 * 1.7 / 3, rel=1e-14)
    assert m_in[0] == m_out[0] == 1.0  # one-sided secant, T = 0
    assert m_in[2] == m_out[2] == 0.5 * 2.0  # (1 - T) x secant


def test_kochanek_bartels_timing_adjustment_vanishes_on_uniform_knots():
    """On uniform knots the adjusted slopes are the paper's per-parameter DS, DD divided by the spacing."""
    rng = np.random.default_rng(8)
    h = 0.4
    t = (np.arange(6) * h).tolist()
    y = rng.normal(size=6)
    T, C, B = (rng.uniform(-0.5, 0.5, 6) for _ in range(3))
    m_in, m_out = kochanek_bartels_tangents(t, y.tolist(), T.tolist(), C.tolist(), B.tolist())
    k = np.arange(1, 5)
    a, b = y[k] - y[k - 1], y[k + 1] - y[k]
    ds = (1 - T[k]) * (1 + B[k]) * (1 - C[k]) / 2 * a + (1 - T[k]) * (1 - B[k]) * (1 + C[k]) / 2 * b
    dd = (1 - T[k]) * (1 + B[k]) * (1 + C[k]) / 2 * a + (1 - T[k]) * (1 - B[k]) * (1 - C[k]) / 2 * b
    np.testing.assert_allclose(np.array(m_in)[k], ds / h, rtol=1e-12)
    np.testing.assert_allclose(np.array(m_out)[k], dd / h, rtol=1e-12)


def test_kochanek_bartels_zero_is_catmull_rom_and_tension_one_is_zero():
    t, y = random_data(5)
    zeros, ones = [0.0] * len(t), [1.0] * len(t)
    np.testing.assert_allclose(
        kochanek_bartels_tangents(t, y, zeros, zeros, zeros)[1], catmull_rom_tangents(t, y)[1]
    )
    assert kochanek_bartels_tangents(t, y, ones, zeros, zeros) == zero_tangents(t)


def test_rule_names_and_single_key():
    assert TANGENT_RULES == ("monotone", "catmull-rom", "cardinal", "kochanek-bartels", "zero", "explicit")
    for rule in TANGENT_RULES:
        assert rule_tangents(rule, [1.0], [2.0], [0.0], [0.0], [0.0]) == ([0.0], [0.0])
