from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.interpolate import BarycentricInterpolator, CubicHermiteSpline, PchipInterpolator, lagrange

from player.errors import InputError, PlayerWarning, UnknownNameError
from player.interpolation.joint_curve import INTERPOLATIONS, TANGENT_RULES, JointCurve, Key

SEEDS = range(12)


def random_keys(rng: np.random.Generator, n: int | None = None, flat: bool = False):
    """Non-uniform key times (gaps 0.05-1 s) and values; ``flat`` draws small integers (repeats, flats)."""
    n = int(rng.integers(2, 12)) if n is None else n
    t = rng.uniform(-1.0, 2.0) + np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, n - 1))])
    y = rng.integers(-2, 3, n).astype(float) if flat else rng.normal(0.0, 1.0, n)
    return t, y


def keys_of(t, y, **per_key_arrays) -> list[Key]:
    return [
        Key(float(ti), float(yi), **{name: float(v[i]) for name, v in per_key_arrays.items()})
        for i, (ti, yi) in enumerate(zip(t, y, strict=True))
    ]


# (interpolation, tangents, track options, smooth at the knots)
CASES = [
    ("step", "monotone", {}, False),
    ("linear", "monotone", {}, False),
    ("polynomial", "monotone", {}, True),
    ("hermite", "monotone", {}, True),
    ("hermite", "catmull-rom", {}, True),
    ("hermite", "cardinal", {"tension": 0.3}, True),
    ("hermite", "kochanek-bartels", {"tension": -0.2, "bias": 0.3}, True),
    ("hermite", "kochanek-bartels", {"continuity": 0.4}, False),
    ("hermite", "zero", {}, True),
    ("hermite", "explicit", {}, True),
]
CASE_IDS = [f"{i}-{r}-{'-'.join(o)}" if i == "hermite" else i for i, r, o, _ in CASES]


def make_curve(case, t, y, rng) -> JointCurve:
    interpolation, tangents, options, _ = case
    if tangents == "explicit":
        keys = keys_of(t, y, tangent_in=rng.normal(0, 2, len(t)))
    else:
        keys = keys_of(t, y)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlayerWarning)  # polynomial through many keys
        return JointCurve(keys, interpolation, tangents, **options)


def close(actual, expected, tol=1e-12):
    expected = np.asarray(expected)
    scale = max(1.0, float(np.max(np.abs(expected)))) if expected.size else 1.0
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol * scale)


def inside_times(t, rng, n=200):
    return np.sort(np.concatenate([rng.uniform(t[0], t[-1], n), t[:-1]]))


# -- independent oracles ------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_explicit_matches_scipy_cubic_hermite_spline(seed):
    rng = np.random.default_rng(seed)
    t, y = random_keys(rng)
    m = rng.normal(0.0, 2.0, len(t))
    curve = JointCurve(keys_of(t, y, tangent_out=m), tangents="explicit")
    oracle = CubicHermiteSpline(t, y, m)
    tq = inside_times(t, rng)
    for d in (0, 1, 2):
        close(curve(tq, d), oracle(tq, d))
        close([curve.evaluate(x)[d] for x in tq], oracle(tq, d))


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("flat", [False, True])
def test_monotone_matches_scipy_pchip(seed, flat):
    rng = np.random.default_rng(seed)
    t, y = random_keys(rng, flat=flat)
    curve = JointCurve(keys_of(t, y))
    oracle = PchipInterpolator(t, y)
    tq = inside_times(t, rng)
    np.testing.assert_allclose(curve.tangents_out, oracle(t, 1), rtol=0, atol=1e-12)
    for d in (0, 1, 2):
        close(curve(tq, d), oracle(tq, d))
        close([curve.evaluate(x)[d] for x in tq], oracle(tq, d))


@pytest.mark.parametrize("seed", SEEDS)
def test_linear_matches_numpy_interp(seed):
    rng = np.random.default_rng(seed)
    t, y = random_keys(rng)
    curve = JointCurve(keys_of(t, y), interpolation="linear")
    tq = np.concatenate([inside_times(t, rng), [t[0] - 1.0, t[-1], t[-1] + 1.0]])
    close(curve(tq), np.interp(tq, t, y))
    close([curve.position(x) for x in tq], np.interp(tq, t, y))


@pytest.mark.parametrize("seed", SEEDS)
def test_polynomial_matches_scipy_barycentric_and_lagrange(seed):
    rng = np.random.default_rng(seed)
    t, y = random_keys(rng, n=int(rng.integers(2, 7)))
    curve = JointCurve(keys_of(t, y), interpolation="polynomial")
    tq = inside_times(t, rng)
    oracle = BarycentricInterpolator(t, y)
    for d in (0, 1, 2):
        expected = oracle(tq) if d == 0 else oracle.derivative(tq, d)
        close(curve(tq, d), expected, tol=1e-10 if d else 1e-12)
        close([curve.evaluate(x)[d] for x in tq], expected, tol=1e-10 if d else 1e-12)
    close(curve(tq), lagrange(t - t[0], y)(tq - t[0]), tol=1e-10)


def test_polynomial_through_many_close_keys_stays_finite_and_accurate():
    # 300 Chebyshev-spaced keys in 0.1 s: the weights 1 / prod(t_j - t_k) overflowed, and every sample was NaN.
    n = 300
    t = 0.05 * (1.0 - np.cos(np.pi * np.arange(n) / (n - 1)))
    y = np.sin(40.0 * t)
    with pytest.warns(PlayerWarning):
        curve = JointCurve(keys_of(t, y), interpolation="polynomial")
    tq = np.linspace(0.0, 0.1, 1001)
    close(curve(tq), np.sin(40.0 * tq), tol=1e-12)
    close([curve.position(x) for x in tq], np.sin(40.0 * tq), tol=1e-12)
    inside = tq[1:-1]
    close(curve(inside, 1), 40.0 * np.cos(40.0 * inside), tol=1e-6)


@pytest.mark.parametrize("interpolation", ["hermite", "linear", "polynomial"])
def test_keys_too_close_for_a_finite_curve_are_an_input_error(interpolation):
    with pytest.raises(InputError) as info:
        JointCurve([Key(0.0, 1.0), Key(1e-320, 2.0), Key(1.0, 0.0)], interpolation=interpolation)
    assert info.value.field == "keys[1]"
    assert "the curve from t=0.0 (value 1.0) to t=1e-320 (value 2.0) overflows" in info.value.problem
    # A flat segment has nothing to overflow (the batch table's row lookup overflowed on it).
    held = JointCurve([Key(0.0, 1.0), Key(1e-320, 1.0), Key(1.0, 3.0)], interpolation="linear")
    assert held.position(0.5) == 2.0
    assert held(np.array([0.5, 0.0, 1.0])).tolist() == [2.0, 1.0, 3.0]


def test_catmull_rom_matches_chord_formula_through_scipy():
    rng = np.random.default_rng(7)
    t, y = random_keys(rng, n=9)
    m = np.empty_like(y)
    m[1:-1] = (y[2:] - y[:-2]) / (t[2:] - t[:-2])
    m[0] = (y[1] - y[0]) / (t[1] - t[0])
    m[-1] = (y[-1] - y[-2]) / (t[-1] - t[-2])
    tq = inside_times(t, rng)
    close(JointCurve(keys_of(t, y), tangents="catmull-rom")(tq), CubicHermiteSpline(t, y, m)(tq))
    close(
        JointCurve(keys_of(t, y), tangents="cardinal", tension=0.25)(tq),
        CubicHermiteSpline(t, y, 0.75 * m)(tq),
    )


def test_kochanek_bartels_segments_match_scipy_with_formula_slopes():
    rng = np.random.default_rng(3)
    t, y = random_keys(rng, n=7)
    tcb = rng.uniform(-0.5, 0.5, (3, len(t)))
    curve = JointCurve(
        keys_of(t, y, tension=tcb[0], continuity=tcb[1], bias=tcb[2]), tangents="kochanek-bartels"
    )
    T, C, B = tcb
    m_in = np.empty_like(y)
    m_out = np.empty_like(y)
    a, b = y[1:-1] - y[:-2], y[2:] - y[1:-1]
    span = t[2:] - t[:-2]
    i = slice(1, -1)
    m_in[i] = ((1 - T[i]) * (1 + B[i]) * (1 - C[i]) * a + (1 - T[i]) * (1 - B[i]) * (1 + C[i]) * b) / span
    m_out[i] = ((1 - T[i]) * (1 + B[i]) * (1 + C[i]) * a + (1 - T[i]) * (1 - B[i]) * (1 - C[i]) * b) / span
    m_in[0] = m_out[0] = (1 - T[0]) * (y[1] - y[0]) / (t[1] - t[0])
    m_in[-1] = m_out[-1] = (1 - T[-1]) * (y[-1] - y[-2]) / (t[-1] - t[-2])
    np.testing.assert_allclose(curve.tangents_in, m_in, atol=1e-12)
    np.testing.assert_allclose(curve.tangents_out, m_out, atol=1e-12)
    for k in range(len(t) - 1):
        oracle = CubicHermiteSpline(t[k : k + 2], y[k : k + 2], [m_out[k], m_in[k + 1]])
        tq = np.linspace(t[k], t[k + 1], 17)[:-1]
        close(curve(tq), oracle(tq))


# -- properties ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_passes_through_every_key(case):
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        t, y = random_keys(rng)
        curve = make_curve(case, t, y, rng)
        assert [curve.position(float(x)) for x in t] == y.tolist()
        assert curve(t).tolist() == y.tolist()


def one_sided_slopes(curve, tk, h=1e-6):
    p = curve.position(tk)
    return (p - curve.position(tk - h)) / h, (curve.position(tk + h) - p) / h


@pytest.mark.parametrize(
    "case", [c for c in CASES if c[3]], ids=[i for i, c in zip(CASE_IDS, CASES, strict=True) if c[3]]
)
def test_smooth_rules_are_c1_at_knots(case):
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        t, y = random_keys(rng, n=int(rng.integers(3, 10)))
        curve = make_curve(case, t, y, rng)
        scale = max(1.0, curve.peak_acceleration)
        for tk in t[1:-1]:
            left, right = one_sided_slopes(curve, float(tk))
            assert abs(left - right) < 4e-6 * scale, (tk, left, right)
            assert abs(curve.velocity(float(tk) - 1e-9) - curve.velocity(float(tk))) < 1e-7 * scale


@pytest.mark.parametrize("interpolation", ["linear", "step"])
def test_the_c1_check_detects_kinks(interpolation):
    """Control for the test above: the same check must fail on a curve with corners."""
    curve = JointCurve([Key(0, 0), Key(1, 1), Key(2, 0)], interpolation=interpolation)
    left, right = one_sided_slopes(curve, 1.0)
    assert abs(left - right) > 1.0


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_velocity_and_acceleration_match_finite_differences(case):
    h = 1e-5
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        t, y = random_keys(rng)
        curve = make_curve(case, t, y, rng)
        # sample times at least 2h away from every knot
        tq = rng.uniform(t[0], t[-1], 50)
        tq = tq[np.min(np.abs(tq[:, None] - t[None, :]), axis=1) > 2 * h]
        p, v = curve(tq), curve(tq, 1)
        fd_v = (curve(tq + h) - curve(tq - h)) / (2 * h)
        fd_a = (curve(tq + h, 1) - curve(tq - h, 1)) / (2 * h)
        scale = max(1.0, float(np.max(np.abs(curve(tq, 2)))))
        np.testing.assert_allclose(v, fd_v, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(curve(tq, 2), fd_a, rtol=0, atol=1e-5 * scale)
        assert np.all(np.isfinite(p))


@pytest.mark.parametrize("seed", SEEDS)
def test_monotone_never_overshoots_a_segment(seed):
    rng = np.random.default_rng(seed)
    t, y = random_keys(rng, flat=bool(seed % 2))
    curve = JointCurve(keys_of(t, y))
    for k in range(len(t) - 1):
        p = curve(np.linspace(t[k], t[k + 1], 401))
        assert p.min() >= min(y[k], y[k + 1]) - 1e-12
        assert p.max() <= max(y[k], y[k + 1]) + 1e-12


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_scalar_path_equals_batch_path(case):
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        t, y = random_keys(rng)
        curve = make_curve(case, t, y, rng)
        tq = np.concatenate([rng.uniform(t[0] - 1, t[-1] + 1, 300), t, [-np.inf, np.inf]])
        forward = np.sort(tq)
        shuffled = rng.permutation(tq)  # unsorted: bisect on the scalar path, gather on the batch path
        for times in (forward, shuffled):
            for d in range(3):
                scalar = [(curve.position, curve.velocity, curve.acceleration)[d](float(x)) for x in times]
                close(scalar, curve(times, d))
                close([curve.evaluate(float(x))[d] for x in times], curve(times, d))


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_holds_end_values_outside_the_key_range(case):
    rng = np.random.default_rng(5)
    t, y = random_keys(rng, n=5)
    curve = make_curve(case, t, y, rng)
    for x, value in (
        (t[0] - 0.5, y[0]),
        (-np.inf, y[0]),
        (t[-1], y[-1]),
        (t[-1] + 3, y[-1]),
        (np.inf, y[-1]),
    ):
        assert curve.evaluate(float(x)) == (value, 0.0, 0.0)
        assert [curve(x, d) for d in range(3)] == [value, 0.0, 0.0]
    assert curve.start == t[0] and curve.end == t[-1]


def test_step_returns_the_key_value_at_its_exact_time():
    curve = JointCurve([Key(0.0, 1.0), Key(0.5, 2.0), Key(1.25, -3.0)], interpolation="step")
    assert [curve.position(x) for x in (0.0, 0.4999999, 0.5, 1.2499999, 1.25, 9.0)] == [1, 1, 2, 2, -3, -3]
    assert curve([0.5, 0.4999999, 1.25, 0.0]).tolist() == [2, 1, -3, 1]
    assert curve.peak_velocity == 0.0


def test_kochanek_bartels_continuity_kink_equals_slope_difference():
    keys = [Key(0, 0), Key(0.7, 1.0, continuity=0.6), Key(1.2, 0.2), Key(2.0, 0.5)]
    curve = JointCurve(keys, tangents="kochanek-bartels")
    m_in, m_out = curve.tangents_in[1], curve.tangents_out[1]
    assert abs(m_out - m_in) > 0.1
    left, right = one_sided_slopes(curve, 0.7, h=1e-7)
    assert left == pytest.approx(m_in, abs=1e-5)
    assert right == pytest.approx(m_out, abs=1e-5)
    assert right - left == pytest.approx(m_out - m_in, abs=2e-5)


@pytest.mark.parametrize("seed", SEEDS)
def test_kochanek_bartels_with_zero_tcb_is_catmull_rom(seed):
    rng = np.random.default_rng(seed)
    t, y = random_keys(rng)
    kb = JointCurve(keys_of(t, y), tangents="kochanek-bartels")
    cr = JointCurve(keys_of(t, y), tangents="catmull-rom")
    np.testing.assert_allclose(kb.tangents_out, cr.tangents_out, rtol=0, atol=1e-12)
    tq = inside_times(t, rng)
    close(kb(tq), cr(tq))


def test_cardinal_tension_one_is_zero_tangents():
    rng = np.random.default_rng(11)
    t, y = random_keys(rng, n=8)
    cardinal = JointCurve(keys_of(t, y), tangents="cardinal", tension=1.0)
    zero = JointCurve(keys_of(t, y), tangents="zero")
    assert cardinal.tangents_out.tolist() == [0.0] * 8 == zero.tangents_in.tolist()
    tq = inside_times(t, rng)
    assert np.array_equal(cardinal(tq), zero(tq))
    assert all(zero.velocity(float(x)) == 0.0 for x in t)


def test_hold_move_hold_overshoot_matches_reference_table():
    keys = keys_of(np.arange(6.0), [0, 0, 0, 1, 1, 1])
    tq = np.linspace(0, 5, 50001)
    monotone = JointCurve(keys)(tq)
    assert monotone.min() == 0.0 and monotone.max() == 1.0
    catmull_rom = JointCurve(keys, tangents="catmull-rom")(tq)
    assert round(float(catmull_rom.min()), 3) == -0.074
    assert round(float(catmull_rom.max()), 3) == 1.074


def test_polynomial_warns_beyond_six_keys():
    t = np.arange(7.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        JointCurve(keys_of(t[:6], t[:6]), interpolation="polynomial")
    with pytest.warns(PlayerWarning, match="7 keys.*degree 6"):
        JointCurve(keys_of(t, t), interpolation="polynomial")


def test_per_key_tangent_overrides_the_rule():
    t, y = np.array([0.0, 0.4, 1.0, 1.8, 2.1]), np.array([0.0, 1.0, 0.5, 2.0, 1.0])
    plain = JointCurve(keys_of(t, y))
    keys = keys_of(t, y)
    keys[2] = Key(1.0, 0.5, tangent_in=-3.0)  # one tangent given: used on both sides
    keys[3] = Key(1.8, 2.0, tangent_in=1.0, tangent_out=-1.0)
    curve = JointCurve(keys)
    assert curve.tangents_in.tolist() == [*plain.tangents_in[:2], -3.0, 1.0, plain.tangents_in[4]]
    assert curve.tangents_out.tolist() == [*plain.tangents_out[:2], -3.0, -1.0, plain.tangents_out[4]]
    assert curve.velocity(1.0) == -3.0 and curve.velocity(1.8) == -1.0
    assert curve.velocity(1.8 - 1e-12) == pytest.approx(1.0, abs=1e-9)


def test_key_tangents_are_ignored_with_a_warning_outside_hermite():
    with pytest.warns(PlayerWarning, match="ignored by linear"):
        curve = JointCurve([Key(0, 0), Key(1, 2, tangent_in=5.0)], interpolation="linear")
    assert curve.velocity(0.5) == 2.0


def test_single_key_is_constant_and_two_monotone_keys_are_linear():
    single = JointCurve([Key(1.0, 3.0)])
    assert [single.position(x) for x in (-1.0, 1.0, 5.0)] == [3.0, 3.0, 3.0]
    assert single(np.array([0.0, 2.0])).tolist() == [3.0, 3.0]
    assert single.peak_velocity == 0.0 == single.peak_acceleration
    line = JointCurve([Key(0.0, 1.0), Key(2.0, 3.0)])
    assert line.position(0.5) == 1.5 and line.velocity(1.3) == 1.0 and line.acceleration(1.3) == 0.0


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_peak_velocity_and_acceleration_bound_dense_samples(case):
    rng = np.random.default_rng(2)
    t, y = random_keys(rng, n=6)
    curve = make_curve(case, t, y, rng)
    # dense samples plus the left limits at the knots (a segment's extreme acceleration is often at its end)
    tq = np.concatenate([np.linspace(t[0], t[-1], 20001)[:-1], t[1:] - 1e-9])
    dense_v, dense_a = np.abs(curve(tq, 1)).max(), np.abs(curve(tq, 2)).max()
    assert dense_v <= curve.peak_velocity + 1e-9 and curve.peak_velocity <= dense_v * 1.001 + 1e-9
    assert dense_a <= curve.peak_acceleration + 1e-9 and curve.peak_acceleration <= dense_a * 1.001 + 1e-9


def test_arrays_are_read_only_and_names_are_exported():
    curve = JointCurve([Key(0, 0), Key(1, 1)])
    for array in (curve.times, curve.values, curve.tangents_in, curve.tangents_out):
        with pytest.raises(ValueError):
            array[0] = 5.0
    assert INTERPOLATIONS == ("step", "linear", "polynomial", "hermite")
    assert TANGENT_RULES == ("monotone", "catmull-rom", "cardinal", "kochanek-bartels", "zero", "explicit")


# -- validation -----------------------------------------------------------------------------------------------

GOOD = [Key(0, 0), Key(1, 1), Key(2, 0), Key(3, 1)]


@pytest.mark.parametrize(
    ("keys", "options", "field", "message"),
    [
        ([], {}, "keys", "no keys; expected at least one key"),
        ([*GOOD[:3], Key(2.0, 5)], {}, "keys[3].t", "increasing, found 2.0 after 2.0 (keys[2].t)"),
        ([*GOOD[:3], Key(1.5, 5)], {}, "keys[3].t", "strictly increasing"),
        ([Key(math.nan, 0), *GOOD[1:]], {}, "keys[0].t", "time is nan; expected a finite number"),
        ([*GOOD[:2], Key(2, math.inf)], {}, "keys[2].value", "value is inf; expected a finite number"),
        ([*GOOD[:2], Key(2, 0, tangent_out=math.nan)], {}, "keys[2].tangent_out", "tangent out is nan"),
        ([*GOOD[:2], Key(2, 0, bias=math.inf)], {}, "keys[2].bias", "bias is inf"),
        ([Key("0", 0)], {}, "keys[0].t", "time is '0'; expected a finite number"),
        ([(0, 0)], {}, "keys[0]", "expected a Key, found tuple"),
        (GOOD, {"tension": math.nan}, "tension", "tension is nan"),
        (
            [Key(0, 0, tangent_in=1.0), Key(1, 1, tangent_out=0.0), Key(2, 0), Key(3, 1, tangent_in=0)],
            {"tangents": "explicit"},
            "keys[2]",
            "key 2 (t=2) has no tangent; the explicit tangent rule needs a tangent",
        ),
    ],
)
def test_bad_keys_raise_input_error_naming_the_field(keys, options, field, message):
    with pytest.raises(InputError) as info:
        JointCurve(keys, **options)
    assert info.value.field == field
    assert info.value.source is None
    assert message in info.value.problem


@pytest.mark.parametrize(
    ("option", "valid"), [("interpolation", INTERPOLATIONS), ("tangents", TANGENT_RULES)]
)
def test_unknown_names_list_the_valid_ones(option, valid):
    with pytest.raises(UnknownNameError) as info:
        JointCurve(GOOD, **{option: "cubic"})
    assert info.value.field == option
    assert info.value.valid == valid
    assert "'cubic'" in str(info.value) and ", ".join(valid) in str(info.value)


def test_batch_rejects_bad_derivative_order():
    for curve in (JointCurve(GOOD), JointCurve(GOOD, interpolation="polynomial")):
        with pytest.raises(InputError, match="derivative: expected 0, 1 or 2, found 3"):
            curve([0.5], derivative=3)
