from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from player.errors import InputError
from player.interpolation.rotation_comparison import (
    COMPARISON_METHODS,
    MethodTrace,
    axis_angle_lerp,
    compare_methods,
    euler_lerp,
    matrix_lerp,
    nearest_rotation,
)
from player.interpolation.rotations import (
    euler_from_quat,
    matrix_from_quat,
    quat_angle,
    quat_from_axis_angle,
    quat_from_euler,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    slerp,
)

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def rz_quat(deg: float) -> np.ndarray:
    return quat_from_axis_angle([0, 0, 1], math.radians(deg))


def test_matrix_lerp_classic_numbers_and_convention() -> None:
    # +90 degrees about X, right-handed, column vectors (v' = R v; MuJoCo, scipy): y -> z.
    rx90 = matrix_from_quat(quat_from_axis_angle([1, 0, 0], math.pi / 2))
    assert np.allclose(rx90, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)
    assert np.allclose(rx90, Rotation.from_euler("x", 90, degrees=True).as_matrix(), atol=1e-15)
    m = matrix_lerp(np.eye(3), rx90, 0.5)
    assert np.allclose(m, [[1, 0, 0], [0, 0.5, -0.5], [0, 0.5, 0.5]], atol=1e-15)
    # The classic [[1,0,0],[0,.5,.5],[0,-.5,.5]] is the same lerp in the ROW-vector convention (v' = v R, the
    # transpose of our matrices; older graphics texts): lerp commutes with transposition.
    m_row = matrix_lerp(np.eye(3), rx90.T, 0.5)
    assert np.allclose(m_row, [[1, 0, 0], [0, 0.5, 0.5], [0, -0.5, 0.5]], atol=1e-15)
    assert np.array_equal(m_row, m.T)
    for mm in (m, m_row):
        mtm = mm.T @ mm
        assert np.allclose(mtm, np.diag([1.0, 0.5, 0.5]), atol=1e-15)  # not I: it shrinks by 1/sqrt(2)
        assert np.max(np.abs(mtm - np.eye(3))) == pytest.approx(0.5)
        assert np.linalg.det(mm) == pytest.approx(0.5)
    # The right answer (slerp) is 45 degrees about X, a proper rotation.
    assert np.allclose(matrix_from_quat(slerp(IDENTITY, quat_from_axis_angle([1, 0, 0], math.pi / 2), 0.5)),
                       Rotation.from_euler("x", 45, degrees=True).as_matrix(), atol=1e-15)  # fmt: skip


def test_matrix_lerp_of_a_180_degree_pair_is_singular() -> None:
    m = matrix_lerp(np.eye(3), matrix_from_quat(rz_quat(180)), 0.5)
    assert abs(np.linalg.det(m)) < 1e-15


def test_nearest_rotation_is_a_rotation_and_fixes_rotations() -> None:
    rng = np.random.default_rng(0)
    r = nearest_rotation(rng.normal(size=(20, 3, 3)))
    assert np.allclose(np.swapaxes(r, -1, -2) @ r, np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(r), 1.0)
    rot = Rotation.random(5, random_state=1).as_matrix()
    assert np.allclose(nearest_rotation(rot), rot, atol=1e-14)


def test_euler_lerp_wraps_the_long_way() -> None:
    q0, q1 = rz_quat(170), rz_quat(-170)  # yaw 170 -> -170: geodesic 20 degrees
    mid = euler_lerp(q0, q1, 0.5, "xyz")
    assert np.degrees(quat_angle(mid, slerp(q0, q1, 0.5))) == pytest.approx(180.0, abs=1e-9)
    trace = compare_methods([0, 1], [q0, q1], np.linspace(0, 1, 201))
    assert np.degrees(trace["slerp"].angle_travelled[-1]) == pytest.approx(20.0, abs=1e-9)
    assert np.degrees(trace["euler"].angle_travelled[-1]) == pytest.approx(340.0, abs=1e-6)


def test_euler_lerp_without_wrap_has_non_uniform_speed() -> None:
    q0 = quat_from_euler(np.radians([10, 20, 30]), "xyz")
    q1 = quat_from_euler(np.radians([80, -40, 60]), "xyz")
    assert np.allclose(euler_lerp(q0, q1, 0.0), q0) and np.allclose(euler_lerp(q0, q1, 1.0), q1)
    angles = euler_lerp(q0, q1, 0.5)
    assert np.allclose(euler_from_quat(angles, "xyz"), np.radians([45, -10, 45]))
    trace = compare_methods([0, 1], [q0, q1], np.linspace(0, 1, 401))
    speed = trace["euler"].angular_speed[5:-5]
    assert speed.max() / speed.min() > 1.05
    assert trace["euler"].angle_travelled[-1] > trace["slerp"].angle_travelled[-1] * 1.01
    slerp_speed = trace["slerp"].angular_speed
    assert np.allclose(slerp_speed, slerp_speed[0], rtol=1e-6)


def test_axis_angle_lerp_is_nearly_right_for_small_rotations_and_wrong_near_180() -> None:
    q0 = quat_from_rotvec([0.05, 0.02, -0.03])
    q1 = quat_from_rotvec([0.02, 0.06, 0.01])
    assert quat_angle(axis_angle_lerp(q0, q1, 0.5), slerp(q0, q1, 0.5)) < math.radians(0.1)
    far0, far1 = rz_quat(170), rz_quat(-170)
    trace = compare_methods([0, 1], [far0, far1], np.linspace(0, 1, 201))
    assert np.degrees(trace["axis-angle"].angle_travelled[-1]) == pytest.approx(340.0, abs=1e-6)
    assert np.allclose(axis_angle_lerp(far0, far1, 0.5), IDENTITY, atol=1e-15)  # passes through no rotation


def test_compare_methods_traces() -> None:
    rng = np.random.default_rng(2)
    times = np.array([0.0, 0.5, 1.6, 2.0, 3.1])
    keys = [quat_normalize(rng.normal(size=4))]
    for _ in range(4):
        keys.append(quat_multiply(keys[-1], quat_from_rotvec(rng.normal(scale=0.6, size=3))))
    ts = np.linspace(-0.5, 3.5, 801)
    result = compare_methods(times, keys, ts)
    assert tuple(result) == COMPARISON_METHODS
    for name, trace in result.items():
        assert isinstance(trace, MethodTrace)
        assert trace.angle_travelled.shape == trace.angular_speed.shape == ts.shape
        assert trace.angle_travelled[0] == 0.0
        assert np.all(np.diff(trace.angle_travelled) >= 0)
        assert np.all(np.isfinite(trace.angular_speed))
        assert (trace.orthogonality_error is None) == (name != "matrix")
        # Holds outside the keys: no motion before the first or after the last key.
        assert np.allclose(trace.angular_speed[ts < -0.01], 0.0)
        assert np.allclose(trace.angular_speed[ts > 3.11], 0.0)
    # slerp travels the sum of the geodesic key-to-key angles; the others travel at least as far.
    total = float(np.sum(quat_angle(np.array(keys[:-1]), np.array(keys[1:]))))
    assert result["slerp"].angle_travelled[-1] == pytest.approx(total, rel=1e-12)
    for name in ("squad", "nlerp", "euler", "axis-angle", "matrix"):
        assert result[name].angle_travelled[-1] >= total * (1 - 1e-9)
    ortho = result["matrix"].orthogonality_error
    assert ortho is not None
    at_keys = np.isin(np.round(ts, 9), times)
    assert np.max(ortho[at_keys]) < 1e-14
    assert np.max(ortho) > 0.01
    # slerp: constant speed inside each segment.
    for k in range(len(times) - 1):
        inside = (ts > times[k] + 0.02) & (ts < times[k + 1] - 0.02)
        speed = result["slerp"].angular_speed[inside]
        assert np.ptp(speed) < 1e-6 * speed.mean()


def test_compare_methods_rejects_bad_sample_times_and_keys() -> None:
    with pytest.raises(InputError):
        compare_methods([0, 1], [IDENTITY, IDENTITY], [0.0, 0.0])
    with pytest.raises(InputError):
        compare_methods([0, 1], [IDENTITY, [0, 0, 0, 0]], [0.0, 1.0])
    single = compare_methods([0.0], [IDENTITY], [0.0, 1.0])
    assert all(np.array_equal(tr.angle_travelled, [0.0, 0.0]) for tr in single.values())
