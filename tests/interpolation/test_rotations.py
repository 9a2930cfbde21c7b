from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from player.errors import InputError
from player.interpolation.rotations import (
    axis_angle_from_quat,
    euler_from_quat,
    matrix_from_quat,
    nlerp,
    quat_angle,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_euler,
    quat_from_matrix,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_wxyz,
    rotvec_from_quat,
    slerp,
)

SEQUENCES = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "XYZ", "XZY", "YXZ", "ZYX", "zxz", "xyx", "ZXZ", "YZY"]


def random_quats(n: int, seed: int = 0) -> np.ndarray:
    return quat_normalize(np.random.default_rng(seed).normal(size=(n, 4)))


def scipy_rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(quat_xyzw_from_wxyz(q))


def same_rotation(a: np.ndarray, b: np.ndarray) -> float:
    """Largest sign-free distance between quaternions: 0 when they are the same rotations."""
    return float(np.max(1.0 - np.abs(np.sum(a * b, axis=-1))))


def rx(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# -- algebra and conversions -------------------------------------------------------------------------------


def test_order_conversions_round_trip_and_match_scipy() -> None:
    q = random_quats(50)
    assert np.array_equal(quat_wxyz_from_xyzw(quat_xyzw_from_wxyz(q)), q)
    assert np.array_equal(quat_xyzw_from_wxyz([1.0, 2.0, 3.0, 4.0]), [2.0, 3.0, 4.0, 1.0])
    assert same_rotation(quat_wxyz_from_xyzw(scipy_rot(q).as_quat()), q) < 1e-15


def test_multiply_composes_like_scipy_and_conjugate_inverts() -> None:
    a, b = random_quats(40, 1), random_quats(40, 2)
    expected = quat_wxyz_from_xyzw((scipy_rot(a) * scipy_rot(b)).as_quat())
    assert same_rotation(quat_multiply(a, b), expected) < 1e-14
    ident = quat_multiply(a, quat_conjugate(a))
    assert np.allclose(ident, [1.0, 0.0, 0.0, 0.0], atol=1e-15)


def test_normalize_rejects_zero_and_keeps_sign() -> None:
    assert np.allclose(quat_normalize([-2.0, 0.0, 0.0, 0.0]), [-1.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError):
        quat_normalize([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError):
        quat_normalize([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InputError):
        quat_normalize([1.0, 0.0, 0.0])


def test_matrix_conversions_match_scipy_and_round_trip() -> None:
    q = random_quats(200, 3)
    m = matrix_from_quat(q)
    assert np.max(np.abs(m - scipy_rot(q).as_matrix())) < 1e-14
    back = quat_from_matrix(m)
    assert np.all(back[:, 0] >= 0)
    assert same_rotation(back, q) < 1e-15
    assert np.max(np.abs(np.linalg.norm(back, axis=1) - 1)) < 1e-15
    # Shepperd branches: near-180-degree rotations about each axis (trace ~ -1) stay accurate.
    for axis in np.eye(3):
        qq = quat_from_axis_angle(axis, math.pi - 1e-9)
        assert same_rotation(quat_from_matrix(matrix_from_quat(qq)), qq) < 1e-15


def test_matrix_convention_is_column_vectors() -> None:
    assert np.allclose(matrix_from_quat(quat_from_axis_angle([1, 0, 0], math.pi / 2)), rx(90), atol=1e-15)
    assert np.allclose(matrix_from_quat(quat_from_axis_angle([0, 0, 1], math.pi / 2)) @ [1, 0, 0], [0, 1, 0])


def test_rotvec_matches_scipy_including_tiny_angles() -> None:
    q = random_quats(200, 4)
    assert np.max(np.abs(rotvec_from_quat(q) - scipy_rot(q).as_rotvec())) < 1e-14
    rng = np.random.default_rng(5)
    for angle in (0.0, 1e-12, 1e-7, 1e-4, 1.0, math.pi - 1e-6):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rv = axis * angle
        q1 = quat_from_rotvec(rv)
        assert abs(np.linalg.norm(q1) - 1) < 1e-15
        assert np.allclose(q1, quat_wxyz_from_xyzw(Rotation.from_rotvec(rv).as_quat()), rtol=0, atol=1e-15)
        assert np.allclose(rotvec_from_quat(q1), rv, rtol=1e-12, atol=1e-18)


def test_axis_angle_round_trip_and_identity() -> None:
    q = random_quats(100, 6)
    axis, angle = axis_angle_from_quat(q)
    assert np.all((angle >= 0) & (angle <= math.pi))
    assert np.allclose(np.linalg.norm(axis, axis=1), 1.0)
    assert same_rotation(quat_from_axis_angle(axis, angle), q) < 1e-15
    assert np.allclose(axis * angle[:, None], scipy_rot(q).as_rotvec(), atol=1e-14)
    axis0, angle0 = axis_angle_from_quat([1.0, 0.0, 0.0, 0.0])
    assert angle0 == 0.0 and np.array_equal(axis0, [1.0, 0.0, 0.0])
    with pytest.raises(InputError):
        quat_from_axis_angle([0, 0, 0], 1.0)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_euler_matches_scipy(seq: str) -> None:
    q = random_quats(100, 7)
    angles = euler_from_quat(q, seq)
    assert np.max(np.abs(angles - scipy_rot(q).as_euler(seq))) < 1e-12
    assert same_rotation(quat_from_euler(angles, seq), q) < 1e-14
    expected = quat_wxyz_from_xyzw(Rotation.from_euler(seq, angles).as_quat())
    assert same_rotation(quat_from_euler(angles, seq), expected) < 1e-14


def test_euler_intrinsic_and_extrinsic_differ_as_expected() -> None:
    angles = np.radians([10.0, 20.0, 30.0])
    # Extrinsic xyz: fixed x, then fixed y, then fixed z  ->  R = Rz Ry Rx.
    assert np.allclose(matrix_from_quat(quat_from_euler(angles, "xyz")), rz(30) @ ry(20) @ rx(10))
    # Intrinsic XYZ: x, then new y, then newer z  ->  R = Rx Ry Rz.
    assert np.allclose(matrix_from_quat(quat_from_euler(angles, "XYZ")), rx(10) @ ry(20) @ rz(30))
    # Intrinsic ZYX (a, b, c) is extrinsic xyz (c, b, a).
    assert same_rotation(quat_from_euler(angles[::-1], "ZYX"), quat_from_euler(angles, "xyz")) < 1e-15


@pytest.mark.parametrize("seq", ["xyz", "ZYX", "zxz", "XZX"])
def test_euler_gimbal_lock_still_round_trips(seq: str) -> None:
    middle = math.pi / 2 if seq[0] != seq[2] else 0.0
    q = quat_from_euler([0.3, middle, -0.2], seq)
    angles = euler_from_quat(q, seq)
    assert np.all(np.isfinite(angles))
    assert angles[2] == 0.0  # scipy's choice at gimbal lock
    assert quat_angle(quat_from_euler(angles, seq), q) < 1e-7


def test_euler_rejects_bad_sequences() -> None:
    for seq in ("xxy", "xYz", "xy", "abc"):
        with pytest.raises(InputError):
            quat_from_euler([0, 0, 0], seq)


def test_quat_angle_is_sign_free_and_accurate_for_tiny_angles() -> None:
    q = random_quats(20, 8)
    for angle in (1e-9, 1e-7, 1e-5, 0.5, 3.0):
        dq = quat_from_axis_angle([0.3, -0.5, 0.8], angle)
        q1 = quat_multiply(q, dq)
        got = quat_angle(q, q1)
        assert np.allclose(got, angle, rtol=1e-6, atol=0)
        assert np.array_equal(quat_angle(q, -q1), got)
    # acos(dot) would give ~3e-2 relative error at 1e-7 rad; this stays accurate.
    assert abs(quat_angle([1, 0, 0, 0], quat_from_axis_angle([0, 0, 1], 1e-7)) - 1e-7) < 1e-20


# -- the classic composition numbers ------------------------------------------------------------------------


# The classic numbers read "Rz(90) Ry(90)" as "rotate about z, then about (fixed) y": the row-vector convention
# (v' = v Rz Ry) of older graphics texts. With our column vectors (v' = R v) that rotation is Ry(90) @ Rz(90).
# Written as Rz(90) @ Ry(90) with column vectors (y first) it is 120 degrees about (-1, 1, 1)/sqrt(3) instead.


def test_rz90_then_ry90_is_120_degrees_about_the_diagonal() -> None:
    x, y, z = np.eye(3)
    m = ry(90) @ rz(90)
    assert np.allclose(m @ x, y) and np.allclose(m @ y, z) and np.allclose(m @ z, x)  # cycles the axes
    axis, angle = axis_angle_from_quat(quat_from_matrix(m))
    assert math.degrees(float(angle)) == pytest.approx(120.0, abs=1e-12)
    assert np.allclose(axis, np.ones(3) / math.sqrt(3), atol=1e-15)
    qz = quat_from_axis_angle([0, 0, 1], math.pi / 2)
    qy = quat_from_axis_angle([0, 1, 0], math.pi / 2)
    assert same_rotation(quat_multiply(qy, qz), quat_from_matrix(m)) < 1e-15
    axis_col, angle_col = axis_angle_from_quat(quat_from_matrix(rz(90) @ ry(90)))
    assert math.degrees(float(angle_col)) == pytest.approx(120.0, abs=1e-12)
    assert np.allclose(axis_col, np.array([-1.0, 1.0, 1.0]) / math.sqrt(3), atol=1e-15)


def test_rz30_then_ry30_is_not_40_degrees_about_the_diagonal() -> None:
    """Angles and axes do not scale: a third of each rotation does not give a third of the product."""
    m = ry(30) @ rz(30)
    axis, angle = axis_angle_from_quat(quat_from_matrix(m))
    # Independent: angle from the trace, axis from the skew-symmetric part.
    angle_trace = math.acos((np.trace(m) - 1) / 2)
    axis_skew = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    axis_skew /= np.linalg.norm(axis_skew)
    assert float(angle) == pytest.approx(angle_trace, abs=1e-14)
    assert np.allclose(axis, axis_skew, atol=1e-14)
    assert math.degrees(float(angle)) == pytest.approx(42.1812, abs=1e-4)  # not 40
    assert np.allclose(axis, [0.186157, 0.694747, 0.694747], atol=1e-6)  # not (1, 1, 1)/sqrt(3)
    off_diagonal_deg = math.degrees(math.acos(float(axis @ np.ones(3)) / math.sqrt(3)))
    assert off_diagonal_deg == pytest.approx(24.536, abs=1e-3)


# -- slerp and nlerp ------------------------------------------------------------------------------------------


def test_slerp_matches_scipy_as_rotations() -> None:
    q0, q1 = random_quats(300, 9), random_quats(300, 10)
    u = np.random.default_rng(11).uniform(0, 1, 300)
    ours = slerp(q0, q1, u)
    for i in range(0, 300, 3):
        ref = Slerp([0.0, 1.0], scipy_rot(np.stack([q0[i], q1[i]])))(u[i]).as_quat()
        assert 1.0 - abs(float(ours[i] @ quat_wxyz_from_xyzw(ref))) < 1e-12
    assert np.max(np.abs(np.linalg.norm(ours, axis=1) - 1)) < 1e-15


def test_slerp_endpoints_and_constant_speed() -> None:
    q0, q1 = random_quats(1, 12)[0], random_quats(1, 13)[0]
    assert same_rotation(slerp(q0, q1, 0.0), q0) < 1e-15
    assert same_rotation(slerp(q0, q1, 1.0), q1) < 1e-15
    u = np.linspace(0, 1, 11)
    path = slerp(q0, q1, u)
    steps = quat_angle(path[:-1], path[1:])
    assert np.allclose(steps, quat_angle(q0, q1) / 10, rtol=1e-10)


def test_slerp_takes_the_short_way() -> None:
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    q20 = quat_from_axis_angle([0, 0, 1], math.radians(20))
    for func in (slerp, nlerp):
        mid = func(q0, -q20, 0.5)
        assert math.degrees(float(quat_angle(mid, q0))) == pytest.approx(10.0, abs=1e-12)
        assert same_rotation(mid, quat_from_axis_angle([0, 0, 1], math.radians(10))) < 1e-15


@pytest.mark.parametrize("func", [slerp, nlerp])
def test_identical_and_opposite_keys_give_the_key(func) -> None:
    q = random_quats(1, 14)[0]
    for other in (q, -q, q * (1 + 1e-16)):
        for u in (0.0, 0.3, 0.5, 1.0):
            out = func(q, other, u)
            assert np.all(np.isfinite(out))
            assert np.allclose(out, q, atol=1e-15)


def test_slerp_at_180_degrees_is_deterministic() -> None:
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    q180 = np.array([0.0, 0.0, 0.0, 1.0])  # 180 degrees about z; dot = 0: both arcs equally long
    mid = slerp(q0, q180, 0.5)
    assert np.array_equal(mid, slerp(q0, q180, 0.5))
    assert np.allclose(mid, quat_from_axis_angle([0, 0, 1], math.pi / 2), atol=1e-15)
    # The rule (keep q1 as given at dot = 0) makes -q180 go the other way, also deterministically.
    assert np.allclose(slerp(q0, -q180, 0.5), quat_from_axis_angle([0, 0, 1], -math.pi / 2), atol=1e-15)
    path = slerp(q0, q180, np.linspace(0, 1, 9))
    assert np.all(np.isfinite(path)) and np.allclose(np.linalg.norm(path, axis=1), 1)


def test_slerp_tiny_angles_use_lerp_without_loss() -> None:
    q0 = random_quats(1, 15)[0]
    for angle in (1e-12, 1e-8, 1e-6, 3e-6):
        q1 = quat_multiply(q0, quat_from_axis_angle([1, 2, 3], angle))
        mid = slerp(q0, q1, 0.5)
        assert abs(float(quat_angle(q0, mid)) - angle / 2) < 1e-9 * angle + 3e-16  # q1's own rounding
        assert abs(np.linalg.norm(mid) - 1) < 1e-15


def test_nlerp_stays_on_the_slerp_arc_but_not_at_constant_speed() -> None:
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    q1 = quat_from_axis_angle([0, 1, 0], math.radians(90))
    u = np.linspace(0, 1, 21)
    path = nlerp(q0, q1, u)
    assert np.allclose(quat_angle(q0, path) + quat_angle(path, q1), math.radians(90), atol=1e-14)
    steps = quat_angle(path[:-1], path[1:])
    assert steps.max() / steps.min() > 1.1  # faster in the middle
    # The worst deviation from slerp for a 90-degree step is 0.92 degrees (reference table).
    dev = np.degrees(quat_angle(path, slerp(q0, q1, u)).max())
    assert dev == pytest.approx(0.92, abs=0.01)


# -- properties (hypothesis) --------------------------------------------------------------------------------

_component = st.floats(-1.0, 1.0, allow_nan=False)
_quat = st.tuples(_component, _component, _component, _component).filter(
    lambda c: sum(x * x for x in c) > 1e-6
)


@settings(max_examples=300, deadline=None)
@given(_quat, _quat, st.floats(0.0, 1.0), st.sampled_from([1.0, -1.0]), st.sampled_from([0.0, 1e-9, 1e-4]))
def test_slerp_is_the_unit_speed_geodesic(c0, c1, u, sign, near) -> None:
    q0 = quat_normalize(np.array(c0))
    # Mix in near-identical / near-opposite pairs, where sin(angle) ~ 0.
    q1 = quat_normalize(sign * (q0 + near * np.array(c1)) if near else np.array(c1))
    out = slerp(q0, q1, u)
    assert np.all(np.isfinite(out))
    assert abs(np.linalg.norm(out) - 1.0) < 1e-15
    total = float(quat_angle(q0, q1))
    assert total <= math.pi + 1e-15  # shortest path
    assert abs(float(quat_angle(q0, out)) - u * total) < 1e-9
    assert abs(float(quat_angle(out, q1)) - (1 - u) * total) < 1e-9


@settings(max_examples=200, deadline=None)
@given(_quat, st.sampled_from(SEQUENCES))
def test_conversions_round_trip(c, seq) -> None:
    q = quat_normalize(np.array(c))
    assert quat_angle(quat_from_matrix(matrix_from_quat(q)), q) < 1e-12
    assert quat_angle(quat_from_rotvec(rotvec_from_quat(q)), q) < 1e-12
    axis, angle = axis_angle_from_quat(q)
    assert quat_angle(quat_from_axis_angle(axis, angle), q) < 1e-12
    assert (
        quat_angle(quat_from_euler(euler_from_quat(q, seq), seq), q) < 1e-6
    )  # gimbal lock: eps 1e-7 in angle
