from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from player.errors import InputError, UnknownNameError
from player.interpolation.orientation_curve import ORIENTATION_METHODS, OrientationCurve
from player.interpolation.rotations import (
    quat_angle,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_wxyz,
    rotvec_from_quat,
    slerp,
)


def random_keys(n: int, seed: int, uniform: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A random-walk rotation path (steps up to ~70 degrees) at random non-uniform times (0.2-1.5 s apart)."""
    rng = np.random.default_rng(seed)
    gaps = np.full(n - 1, 0.7) if uniform else rng.uniform(0.2, 1.5, n - 1)
    t = np.concatenate([[0.3], 0.3 + np.cumsum(gaps)])
    q = [quat_normalize(rng.normal(size=4))]
    for _ in range(n - 1):
        q.append(quat_multiply(q[-1], quat_from_rotvec(rng.normal(scale=0.7, size=3))))
    q = np.array(q)
    q[rng.uniform(size=n) < 0.5] *= -1  # random signs: the curve must unflip them
    return t, q


def finite_difference_omega(curve: OrientationCurve, t: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """World angular velocity 2 dq/dt q^-1 by central differences of the batch path."""
    dq = (curve(t + h) - curve(t - h)) / (2 * h)
    return 2.0 * quat_multiply(dq, quat_conjugate(curve(t)))[..., 1:]


def knot_jumps(curve: OrientationCurve, times: np.ndarray, offset: float = 2e-7) -> np.ndarray:
    """Relative angular-velocity jump across each interior knot, by finite differences just left and right.

    For a C1 curve the measured jump is ~ 2 * offset * |angular acceleration| / |omega| (it shrinks with offset).
    """
    out = []
    for tk in times[1:-1]:
        left = finite_difference_omega(curve, np.array([tk - offset]), offset / 2)[0]
        right = finite_difference_omega(curve, np.array([tk + offset]), offset / 2)[0]
        out.append(np.linalg.norm(left - right) / max(np.linalg.norm(left), np.linalg.norm(right)))
    return np.array(out)


class SegmentSquad:
    """squad(u) = slerp(slerp(q_k, q_{k+1}, u), slerp(a_k, b_k, u), 2u(1-u)) with given control points (test-only)."""

    def __init__(self, t: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
        self.t, self.q, self.a, self.b = t, q, a, b

    def __call__(self, times: np.ndarray) -> np.ndarray:
        out = []
        for x in np.atleast_1d(times):
            k = int(np.clip(np.searchsorted(self.t, x, side="right") - 1, 0, len(self.t) - 2))
            u = (x - self.t[k]) / (self.t[k + 1] - self.t[k])
            p = slerp(self.q[k], self.q[k + 1], u)
            s = slerp(self.a[k], self.b[k], u)
            out.append(slerp(p, s, 2 * u * (1 - u)))
        return np.array(out)


def shoemake_squad(t: np.ndarray, q: np.ndarray) -> SegmentSquad:
    """Plain Shoemake (1987) squad: shared s_k = q_k exp(-(log(q_k^-1 q_{k+1}) + log(q_k^-1 q_{k-1})) / 4)."""
    s = q.copy()
    for i in range(1, len(q) - 1):
        inv = quat_conjugate(q[i])
        r = rotvec_from_quat(quat_multiply(inv, q[i + 1])) + rotvec_from_quat(quat_multiply(inv, q[i - 1]))
        s[i] = quat_multiply(q[i], quat_from_rotvec(-r / 4))
    return SegmentSquad(t, q, s[:-1], s[1:])


def mean_rate_squad(t: np.ndarray, q: np.ndarray) -> SegmentSquad:
    """numpy-quaternion's squad weights: the log terms scaled by the interval ratios (mean of adjacent rates)."""
    h = np.diff(t)
    a, b = q[:-1].copy(), q[1:].copy()

    def rot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return rotvec_from_quat(quat_multiply(quat_conjugate(x), y))

    for k in range(len(q) - 1):
        if k > 0:
            a[k] = quat_multiply(
                q[k], quat_from_rotvec(-(rot(q[k], q[k + 1]) + h[k] / h[k - 1] * rot(q[k], q[k - 1])) / 4)
            )
        if k < len(q) - 2:
            b[k] = quat_multiply(
                q[k + 1],
                quat_from_rotvec(-(h[k] / h[k + 1] * rot(q[k + 1], q[k + 2]) + rot(q[k + 1], q[k])) / 4),
            )
    return SegmentSquad(t, q, a, b)


# -- oracles ----------------------------------------------------------------------------------------------


def test_slerp_curve_matches_scipy_slerp_as_rotations() -> None:
    t, q = random_keys(20, 0)
    curve = OrientationCurve(t, q, "slerp")
    ts = np.random.default_rng(1).uniform(t[0], t[-1], 2000)
    ref = quat_wxyz_from_xyzw(Slerp(t, Rotation.from_quat(quat_xyzw_from_wxyz(q)))(ts).as_quat())
    assert np.max(1.0 - np.abs(np.sum(curve(ts) * ref, axis=1))) < 1e-12
    assert np.max(quat_angle(curve(ts), ref)) < 1e-7  # the same, as an angle (sqrt of the above)


def test_squad_equals_shoemake_on_uniform_times() -> None:
    t, q = random_keys(8, 2, uniform=True)
    curve = OrientationCurve(t, q, "squad")
    oracle = shoemake_squad(t, curve.quats_wxyz)
    ts = np.linspace(t[0], t[-1], 301)
    assert np.max(quat_angle(curve(ts), oracle(ts))) < 1e-7


@pytest.mark.parametrize("method", ORIENTATION_METHODS)
def test_unit_norm_passes_through_keys_and_holds(method: str) -> None:
    t, q = random_keys(12, 3)
    curve = OrientationCurve(t, q, method)
    ts = np.linspace(t[0] - 1, t[-1] + 1, 3001)
    assert np.max(np.abs(np.linalg.norm(curve(ts), axis=1) - 1)) < 1e-15
    keys = curve(t)
    assert np.array_equal(keys, curve.quats_wxyz)
    assert np.max(quat_angle(keys, q)) < 1e-7  # the given rotations (signs may differ)
    assert np.array_equal(curve(t[0] - 5.0), curve.quats_wxyz[0])
    assert np.array_equal(curve(t[-1] + 5.0), curve.quats_wxyz[-1])
    assert curve.quat(t[0] - 5.0) == tuple(curve.quats_wxyz[0])
    assert curve.quat(t[-1] + 5.0) == tuple(curve.quats_wxyz[-1])
    assert np.array_equal(curve.angular_velocity([t[0] - 1, t[-1] + 1]), np.zeros((2, 3)))


@pytest.mark.parametrize("method", ORIENTATION_METHODS)
def test_scalar_path_equals_batch_path(method: str) -> None:
    t, q = random_keys(15, 4)
    curve = OrientationCurve(t, q, method)
    rng = np.random.default_rng(5)
    forward = np.linspace(t[0] - 0.5, t[-1] + 0.5, 1500)
    shuffled = rng.uniform(t[0] - 0.5, t[-1] + 0.5, 500)  # exercises the bisect fallback
    for ts in (forward, shuffled, t):
        scalar = np.array([curve.quat(float(x)) for x in ts])
        assert np.max(np.abs(scalar - curve(ts))) < 1e-15
    assert all(type(c) is float for c in curve.quat(float(t[1]) + 0.01))


def test_unflips_consecutive_keys() -> None:
    t, q = random_keys(10, 6)
    curve = OrientationCurve(t, q, "slerp")
    assert np.all(np.sum(curve.quats_wxyz[:-1] * curve.quats_wxyz[1:], axis=1) >= 0)
    assert np.allclose(np.abs(np.sum(curve.quats_wxyz * q / np.linalg.norm(q, axis=1)[:, None], axis=1)), 1)
    assert np.array_equal(curve.quats_wxyz[0], q[0] / np.linalg.norm(q[0]))


# -- slerp properties ------------------------------------------------------------------------------------


def test_slerp_angular_velocity_is_constant_within_a_segment() -> None:
    t, q = random_keys(6, 7)
    curve = OrientationCurve(t, q, "slerp")
    for k in range(len(t) - 1):
        ts = np.linspace(t[k], t[k + 1], 40)[2:-2]
        fd = finite_difference_omega(curve, ts)
        expected = rotvec_from_quat(
            quat_multiply(curve.quats_wxyz[k + 1], quat_conjugate(curve.quats_wxyz[k]))
        )
        expected = expected / (t[k + 1] - t[k])
        assert np.max(np.abs(fd - expected)) < 1e-7 * np.linalg.norm(expected) + 1e-9
        assert np.allclose(curve.angular_velocity(ts), expected, rtol=0, atol=1e-12)


def test_shortest_path_midpoint() -> None:
    q20 = quat_from_axis_angle([0, 0, 1], math.radians(20))
    for method in ORIENTATION_METHODS:
        curve = OrientationCurve([0.0, 1.0], [[1, 0, 0, 0], -q20], method)
        mid = curve(0.5)
        assert math.degrees(float(quat_angle(mid, [1, 0, 0, 0]))) == pytest.approx(10.0, abs=1e-10)
        assert math.degrees(float(quat_angle(curve.quat(0.5), [1, 0, 0, 0]))) == pytest.approx(
            10.0, abs=1e-10
        )


@pytest.mark.parametrize("method", ORIENTATION_METHODS)
def test_identical_and_opposite_keys_give_no_nan(method: str) -> None:
    q = quat_normalize([0.3, -0.2, 0.9, 0.1])
    curve = OrientationCurve([0, 1, 2, 3], [q, q, -q, q], method)
    ts = np.linspace(-1, 4, 101)
    out = curve(ts)
    assert np.all(np.isfinite(out))
    assert np.allclose(out, q, atol=1e-15)
    assert np.all(np.isfinite(curve.angular_velocity(ts)))
    assert np.allclose(curve.angular_velocity(ts), 0.0, atol=1e-9)
    assert np.allclose([curve.quat(float(x)) for x in ts], q, atol=1e-15)


def test_180_degree_segment_is_deterministic() -> None:
    q180 = [0.0, 0.0, 0.0, 1.0]
    a = OrientationCurve([0, 1], [[1, 0, 0, 0], q180])
    b = OrientationCurve([0, 1], [[1, 0, 0, 0], q180])
    assert np.array_equal(a(0.5), b(0.5)) and a.quat(0.5) == b.quat(0.5)
    assert np.allclose(a(0.5), quat_from_axis_angle([0, 0, 1], math.pi / 2), atol=1e-15)
    assert np.all(np.isfinite(a(np.linspace(0, 1, 11))))


def test_single_key_is_constant() -> None:
    q = [0.0, 2.0, 0.0, 0.0]
    for method in ORIENTATION_METHODS:
        curve = OrientationCurve([1.5], [q], method)
        assert curve.start == curve.end == 1.5
        assert curve.quat(-3.0) == curve.quat(1.5) == curve.quat(9.0) == (0.0, 1.0, 0.0, 0.0)
        assert np.array_equal(curve([0, 1.5, 3]), np.tile([0.0, 1.0, 0.0, 0.0], (3, 1)))
        assert np.array_equal(curve.angular_velocity([0, 1.5, 3]), np.zeros((3, 3)))


# -- squad: C1 also for non-uniform key times -------------------------------------------------------------


def test_squad_is_c1_on_non_uniform_times_where_shoemake_is_not() -> None:
    t, q = random_keys(10, 8)
    assert np.ptp(np.diff(t)) > 0.5  # clearly non-uniform
    curve = OrientationCurve(t, q, "squad")
    assert np.max(knot_jumps(curve, t)) < 1e-3
    # The same finite-difference measure sees the kinks of plain Shoemake squad and of slerp.
    assert np.max(knot_jumps(shoemake_squad(t, curve.quats_wxyz), t)) > 0.05  # type: ignore[arg-type]
    # numpy-quaternion's ratio-weighted construction is C1 here too (moderate ratios).
    assert np.max(knot_jumps(mean_rate_squad(t, curve.quats_wxyz), t)) < 1e-3  # type: ignore[arg-type]
    assert np.max(knot_jumps(OrientationCurve(t, q, "slerp"), t)) > 0.05


def test_squad_angular_velocity_matches_finite_differences_and_is_continuous() -> None:
    t, q = random_keys(8, 9)
    curve = OrientationCurve(t, q, "squad")
    ts = np.linspace(t[0] + 1e-3, t[-1] - 1e-3, 400)
    omega = curve.angular_velocity(ts)
    assert np.max(np.abs(omega - finite_difference_omega(curve, ts))) < 1e-6 * np.max(np.abs(omega))
    left = curve.angular_velocity(t[1:-1] - 1e-10)
    right = curve.angular_velocity(t[1:-1])
    assert np.max(np.linalg.norm(left - right, axis=1) / np.linalg.norm(right, axis=1)) < 1e-6
    # At a key the rate is the chord rate: the time-weighted mean of the two adjacent (constant) slerp rates.
    slerp_rates = OrientationCurve(t, q, "slerp").angular_velocity(t[:-1])
    h = np.diff(t)[:, None]
    chord = (h[:-1] * slerp_rates[:-1] + h[1:] * slerp_rates[1:]) / (h[:-1] + h[1:])
    assert np.allclose(right, chord, atol=1e-8)
    # End keys: the end segments' slerp rates.
    assert np.allclose(curve.angular_velocity([t[0], t[-1]]), slerp_rates[[0, -1]], atol=1e-8)


def test_squad_stays_c1_for_extreme_interval_ratios() -> None:
    # A short fast segment beside a long slow one (ratios up to 56): mean-of-rates control points
    # (numpy-quaternion's) would wrap past 180 degrees here and lose C1; chord rates cannot.
    t = np.array([0.0, 0.1, 2.0, 2.2, 5.0, 5.05, 5.3])
    _, q = random_keys(7, 12)
    curve = OrientationCurve(t, q, "squad")
    coarse, fine = knot_jumps(curve, t, 2e-7), knot_jumps(curve, t, 2e-8)
    assert np.max(fine) < 1e-3
    assert np.all(fine < coarse / 5)  # shrinks with the offset: no jump, only acceleration
    assert np.max(knot_jumps(mean_rate_squad(t, curve.quats_wxyz), t, 2e-8)) > 0.5  # type: ignore[arg-type]
    ts = np.linspace(t[0], t[-1], 5001)
    assert np.max(np.abs(np.linalg.norm(curve(ts), axis=1) - 1)) < 1e-15
    # Control rotations stay within 90 degrees of their keys (the bound that rules out wrapping).
    assert np.max(np.degrees(quat_angle(curve._a, curve.quats_wxyz[:-1]))) <= 90.0
    assert np.max(np.degrees(quat_angle(curve._b, curve.quats_wxyz[1:]))) <= 90.0


def test_squad_with_two_keys_is_slerp() -> None:
    t, q = random_keys(2, 10)
    ts = np.linspace(t[0], t[-1], 50)
    assert np.max(quat_angle(OrientationCurve(t, q, "squad")(ts), OrientationCurve(t, q)(ts))) < 1e-7


@pytest.mark.parametrize("method", ["nlerp", "squad"])
def test_angular_velocity_matches_finite_differences(method: str) -> None:
    t, q = random_keys(6, 11)
    curve = OrientationCurve(t, q, method)
    ts = np.linspace(t[0] + 1e-3, t[-1] - 1e-3, 300)
    fd = finite_difference_omega(curve, ts)
    assert np.max(np.abs(curve.angular_velocity(ts) - fd)) < 1e-6 * np.max(np.abs(fd))


# -- validation and immutability ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("times", "quats", "field"),
    [
        ([0, 1], [[1, 0, 0, 0], [0, 0, 0, 0]], "keys[1].quat"),
        ([0, 1], [[1, 0, 0, 0], [1, 0, 0]], "keys[1].quat"),
        ([0, 1], [[1, 0, 0, float("nan")], [1, 0, 0, 0]], "keys[0].quat"),
        ([0, 1], [[1, 0, 0, 0], "abcd"], "keys[1].quat"),
        ([0, 1, 1], [[1, 0, 0, 0]] * 3, "keys[2].t"),
        ([0, 2, 1], [[1, 0, 0, 0]] * 3, "keys[2].t"),
        ([0, float("inf")], [[1, 0, 0, 0]] * 2, "keys[1].t"),
        ([0, 1], [[1, 0, 0, 0]], "keys"),
        ([], [], "keys"),
    ],
)
def test_bad_keys_raise_input_error_with_field(times, quats, field: str) -> None:
    with pytest.raises(InputError) as info:
        OrientationCurve(times, quats)
    assert info.value.field == field
    assert info.value.source is None


def test_unknown_method_lists_the_valid_ones() -> None:
    with pytest.raises(UnknownNameError, match="slerp, squad, nlerp"):
        OrientationCurve([0, 1], [[1, 0, 0, 0]] * 2, "bezier")


def test_non_unit_keys_are_normalised_and_arrays_read_only() -> None:
    curve = OrientationCurve([0, 1], [[2, 0, 0, 0], [0, 0, 3, 0]])
    assert np.allclose(np.linalg.norm(curve.quats_wxyz, axis=1), 1)
    with pytest.raises(ValueError):
        curve.quats_wxyz[0, 0] = 5.0
    with pytest.raises(ValueError):
        curve.times[0] = 5.0


def test_nan_time_is_rejected() -> None:
    curve = OrientationCurve([0, 1, 2], [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])
    with pytest.raises(InputError):
        curve.quat(float("nan"))
    with pytest.raises(InputError):
        curve([0.5, float("nan")])


def test_keys_closer_than_a_finite_segment_rate_are_an_input_error() -> None:
    with pytest.raises(InputError) as info:
        OrientationCurve([0.0, 1e-320], [[1, 0, 0, 0], [0, 1, 0, 0]])
    assert info.value.field == "keys[1].t"
    assert "too close" in info.value.problem


# -- squad: a repeated key holds ----------------------------------------------------------------------------


def keys_with_holds(seed: int) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Random keys where some consecutive pairs repeat the same orientation (possibly with the other sign)."""
    t, q = random_keys(9, seed)
    rng = np.random.default_rng(seed + 1000)
    holds = sorted(rng.choice(np.arange(len(q) - 1), size=3, replace=False).tolist())
    for k in holds:
        q[k + 1] = q[k] * rng.choice([-1.0, 1.0])  # the same orientation: q ~ -q
    return t, q, holds


@pytest.mark.parametrize("seed", range(20))
def test_squad_holds_exactly_between_equal_keys_and_stays_c1(seed: int) -> None:
    t, q, holds = keys_with_holds(seed)
    curve = OrientationCurve(t, q, "squad")
    for k in holds:
        ts = np.linspace(t[k], t[k + 1], 201)
        swing = quat_angle(curve(ts), curve.quats_wxyz[k])
        assert np.max(swing) <= 1e-9, f"seed {seed}: segment {k} swings {np.degrees(np.max(swing))} deg"
        assert all(quat_angle(curve.quat(float(x)), curve.quats_wxyz[k]) <= 1e-9 for x in ts)  # per-tick path
        assert np.max(np.linalg.norm(curve.angular_velocity(ts), axis=1)) <= 1e-6
    # C1 at every key: the rate is the same on both sides (zero beside a hold, the chord rate elsewhere).
    left = curve.angular_velocity(t[1:-1] - 1e-9)
    right = curve.angular_velocity(t[1:-1] + 1e-9)
    scale = max(1.0, float(np.max(np.linalg.norm(right, axis=1))))
    assert np.max(np.linalg.norm(left - right, axis=1)) < 1e-5 * scale


def test_squad_hold_before_a_turn_does_not_swing_back() -> None:
    # The case: a 1 s hold, then a 90 degree turn about z.
    turn = quat_from_axis_angle([0.0, 0.0, 1.0], math.pi / 2)
    start = np.array([1.0, 0.0, 0.0, 0.0])
    t = np.array([0.0, 1.0, 2.0, 3.0])
    q = np.array([start, start, turn, turn])
    ts = np.linspace(0.0, 1.0, 101)
    assert np.max(quat_angle(OrientationCurve(t, q, "squad")(ts), start)) <= 1e-9
    assert np.max(quat_angle(OrientationCurve(t, q, "slerp")(ts), start)) <= 1e-9
