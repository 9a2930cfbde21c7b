"""The rotation interpolations known to fail, kept for teaching, and :func:`compare_methods` to show why.

* :func:`matrix_lerp` - entry-wise lerp of rotation matrices: the result is not a rotation (``M^T M != I``, it
  shrinks and shears; a 180-degree pair is singular at the midpoint).
* :func:`euler_lerp` - lerp of Euler angles: wrong path and non-uniform speed, long way round at angle wrap
  (yaw 170 -> -170 degrees travels 340 degrees), ambiguous at gimbal lock.
* :func:`axis_angle_lerp` - lerp of absolute rotation vectors: nearly right for small nearby rotations, the long
  way round near 180 degrees.

:func:`compare_methods` samples the same keys with each of these and with the :class:`OrientationCurve` methods
and reports the angle travelled and the angular speed over time (and the orthogonality error of matrix lerp):
the picture ``player plot`` draws when it compares rotations.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from player.errors import InputError
from player.interpolation.orientation_curve import OrientationCurve
from player.interpolation.rotations import (
    euler_from_quat,
    matrix_from_quat,
    quat_angle,
    quat_from_euler,
    quat_from_matrix,
    quat_from_rotvec,
    rotvec_from_quat,
)

__all__ = [
    "COMPARISON_METHODS",
    "MethodTrace",
    "axis_angle_lerp",
    "compare_methods",
    "euler_lerp",
    "matrix_lerp",
    "nearest_rotation",
]

#: Keys of :func:`compare_methods`' result, in plotting order.
COMPARISON_METHODS = ("slerp", "squad", "nlerp", "euler", "axis-angle", "matrix")


class MethodTrace(NamedTuple):
    """One interpolation method sampled over time.

    Attributes:
        angle_travelled: Cumulative geodesic angle (rad) from the first sample, (n,).
        angular_speed: Angular speed (rad/s), the time derivative of ``angle_travelled`` (``numpy.gradient``), (n,).
        orthogonality_error: ``max |M^T M - I|`` per sample for matrix lerp, (n,); ``None`` for the others (their
            samples are unit quaternions, hence rotations).
    """

    angle_travelled: np.ndarray
    angular_speed: np.ndarray
    orthogonality_error: np.ndarray | None = None


def matrix_lerp(R0: ArrayLike, R1: ArrayLike, u: ArrayLike) -> np.ndarray:
    """Entry-wise lerp ``(1 - u) R0 + u R1`` of 3x3 matrices - NOT a rotation in general.

    Args:
        R0: Start rotation matrix (3, 3) or stack (..., 3, 3).
        R1: End rotation matrix, same convention.
        u: Fraction(s) of the way; broadcast over leading dimensions.

    Returns:
        The interpolated matrices, shape (..., 3, 3).
    """
    a = np.asarray(R0, dtype=float)
    b = np.asarray(R1, dtype=float)
    uu = np.asarray(u, dtype=float)[..., None, None]
    result: np.ndarray = (1.0 - uu) * a + uu * b
    return result


def euler_lerp(q0: ArrayLike, q1: ArrayLike, u: ArrayLike, seq: str = "xyz") -> np.ndarray:
    """Lerp of the Euler angles of two orientations (each key converted on its own, no unwrapping).

    Args:
        q0: Start unit quaternion(s), w, x, y, z.
        q1: End unit quaternion(s), w, x, y, z.
        u: Fraction(s) of the way; broadcast.
        seq: Euler sequence, scipy convention (see :func:`player.interpolation.rotations.quat_from_euler`).

    Returns:
        Unit quaternion(s) of the interpolated angles.
    """
    e0 = euler_from_quat(q0, seq)
    e1 = euler_from_quat(q1, seq)
    uu = np.asarray(u, dtype=float)[..., None]
    return quat_from_euler((1.0 - uu) * e0 + uu * e1, seq)


def axis_angle_lerp(q0: ArrayLike, q1: ArrayLike, u: ArrayLike) -> np.ndarray:
    """Lerp of the two orientations' rotation vectors (axis times angle, angle in [0, pi]).

    Args:
        q0: Start unit quaternion(s), w, x, y, z.
        q1: End unit quaternion(s), w, x, y, z.
        u: Fraction(s) of the way; broadcast.

    Returns:
        Unit quaternion(s) of the interpolated rotation vector.
    """
    r0 = rotvec_from_quat(q0)
    r1 = rotvec_from_quat(q1)
    uu = np.asarray(u, dtype=float)[..., None]
    return quat_from_rotvec((1.0 - uu) * r0 + uu * r1)


def nearest_rotation(matrix: ArrayLike) -> np.ndarray:
    """Closest rotation matrix in the Frobenius norm (polar decomposition via SVD, det fixed to +1).

    Args:
        matrix: Matrix or stack, (..., 3, 3).

    Returns:
        Rotation matrices, (..., 3, 3).
    """
    u, _, vt = np.linalg.svd(np.asarray(matrix, dtype=float))
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    result: np.ndarray = u @ vt
    return result


def _trace(quats: np.ndarray, t: np.ndarray, orthogonality_error: np.ndarray | None = None) -> MethodTrace:
    steps = quat_angle(quats[:-1], quats[1:])
    travelled = np.concatenate([[0.0], np.cumsum(steps)])
    speed = np.gradient(travelled, t) if len(t) > 1 else np.zeros(1)
    return MethodTrace(travelled, speed, orthogonality_error)


def compare_methods(
    curve_times: ArrayLike, quats_wxyz: ArrayLike, sample_times: ArrayLike
) -> dict[str, MethodTrace]:
    """Sample the same orientation keys with every method and trace angle travelled and angular speed.

    Each method interpolates segment by segment between consecutive keys and holds the end keys outside the key
    range, like :class:`OrientationCurve`. Euler lerp uses the extrinsic ``"xyz"`` sequence.

    Args:
        curve_times: Key times (s), strictly increasing.
        quats_wxyz: Keys, (n, 4), w, x, y, z.
        sample_times: Sample times (s), 1-D, increasing.

    Returns:
        A :class:`MethodTrace` per name in :data:`COMPARISON_METHODS`.

    Raises:
        InputError: Bad keys (as :class:`OrientationCurve`) or bad sample times.
    """
    ts = np.asarray(sample_times, dtype=float)
    if ts.ndim != 1 or len(ts) == 0:
        raise InputError(f"expected a non-empty 1-D array of sample times, found shape {ts.shape}", field="t")
    if not np.all(np.isfinite(ts)) or np.any(np.diff(ts) <= 0):
        raise InputError(
            "expected finite, strictly increasing sample times, found one not finite or not after the one before",
            field="t",
        )
    result: dict[str, MethodTrace] = {}
    for method in ("slerp", "squad", "nlerp"):
        curve = OrientationCurve(curve_times, quats_wxyz, method)
        result[method] = _trace(curve(ts), ts)
    # curve validated the keys; reuse its normalised keys (the failed methods do not care about the sign).
    keys = curve.quats_wxyz
    times = curve.times
    if len(times) == 1:
        k = np.zeros(len(ts), dtype=int)
        u = np.zeros(len(ts))
        k1 = k
    else:
        k = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, len(times) - 2)
        u = np.clip((ts - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
        k1 = k + 1
    result["euler"] = _trace(euler_lerp(keys[k], keys[k1], u, "xyz"), ts)
    result["axis-angle"] = _trace(axis_angle_lerp(keys[k], keys[k1], u), ts)
    mats = matrix_from_quat(keys)
    m = matrix_lerp(mats[k], mats[k1], u)
    ortho = np.max(np.abs(np.swapaxes(m, -1, -2) @ m - np.eye(3)), axis=(-2, -1))
    result["matrix"] = _trace(quat_from_matrix(nearest_rotation(m)), ts, ortho)
    return result
