"""Unit-quaternion algebra in w, x, y, z order (MuJoCo's), and conversions to and from the other rotation forms.

Every function accepts a single quaternion ``(4,)`` or a stack ``(..., 4)`` and broadcasts like numpy. Rotation
matrices use the column-vector convention of MuJoCo and scipy: ``v_world = R @ v_body``, so the matrix of +90
degrees about X is ``[[1, 0, 0], [0, 0, -1], [0, 1, 0]]``. Quaternion products are Hamilton products and compose
like matrices: ``quat_multiply(a, b)`` rotates by ``b`` first, then by ``a``.

These numpy functions are for building curves and for batch work; the per-tick path in
:class:`player.interpolation.orientation_curve.OrientationCurve` uses precomputed segments and the ``math`` module instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from player.errors import InputError

__all__ = [
    "axis_angle_from_quat",
    "euler_from_quat",
    "matrix_from_quat",
    "nlerp",
    "quat_angle",
    "quat_conjugate",
    "quat_from_axis_angle",
    "quat_from_euler",
    "quat_from_matrix",
    "quat_from_rotvec",
    "quat_multiply",
    "quat_normalize",
    "quat_wxyz_from_xyzw",
    "quat_xyzw_from_wxyz",
    "rotvec_from_quat",
    "slerp",
]

#: Below this 4-D angle between two unit quaternions (rad), slerp falls back to normalised lerp. The two differ
#: by about angle**3 / 32 there (< 1e-19 rad), far below any encoder step, and sin(angle) ~ 0 is avoided.
SLERP_LERP_THRESHOLD = 1e-6

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _as_quat(q: ArrayLike, name: str = "q") -> np.ndarray:
    a = np.asarray(q, dtype=float)
    if a.shape[-1:] != (4,):
        raise InputError(f"expected shape (..., 4) in w, x, y, z order, found shape {a.shape}", field=name)
    return a


def _as_vec3(v: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape[-1:] != (3,):
        raise InputError(f"expected shape (..., 3), found shape {a.shape}", field=name)
    return a


def quat_multiply(q0: ArrayLike, q1: ArrayLike) -> np.ndarray:
    """Hamilton product ``q0 * q1`` (rotate by ``q1``, then by ``q0``).

    Args:
        q0: Left quaternion(s), w, x, y, z.
        q1: Right quaternion(s), w, x, y, z.

    Returns:
        The product, broadcast over leading dimensions.
    """
    a = _as_quat(q0, "q0")
    b = _as_quat(q1, "q1")
    w0, x0, y0, z0 = np.moveaxis(a, -1, 0)
    w1, x1, y1, z1 = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
        ],
        axis=-1,
    )


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)``: the inverse rotation of a unit quaternion.

    Args:
        q: Quaternion(s), w, x, y, z.

    Returns:
        The conjugate(s).
    """
    a = _as_quat(q)
    result: np.ndarray = a * np.array([1.0, -1.0, -1.0, -1.0])
    return result


def quat_normalize(q: ArrayLike) -> np.ndarray:
    """Scale quaternion(s) to unit norm.

    Args:
        q: Quaternion(s), w, x, y, z.

    Returns:
        The unit quaternion(s), same sign.

    Raises:
        InputError: A quaternion is zero (or non-finite), so it names no rotation.
    """
    a = _as_quat(q)
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    if not np.all(np.isfinite(norm)) or np.any(norm == 0.0):
        raise InputError(
            "expected finite, non-zero quaternions to normalise, found a zero or non-finite one", field="q"
        )
    result: np.ndarray = a / norm
    return result


def quat_xyzw_from_wxyz(q_wxyz: ArrayLike) -> np.ndarray:
    """Reorder w, x, y, z (MuJoCo) to x, y, z, w (scipy, ROS).

    Args:
        q_wxyz: Quaternion(s) scalar first.

    Returns:
        The same quaternion(s) scalar last.
    """
    return np.roll(_as_quat(q_wxyz, "q_wxyz"), -1, axis=-1)


def quat_wxyz_from_xyzw(q_xyzw: ArrayLike) -> np.ndarray:
    """Reorder x, y, z, w (scipy, ROS) to w, x, y, z (MuJoCo).

    Args:
        q_xyzw: Quaternion(s) scalar last.

    Returns:
        The same quaternion(s) scalar first.
    """
    return np.roll(_as_quat(q_xyzw, "q_xyzw"), 1, axis=-1)


def matrix_from_quat(q: ArrayLike) -> np.ndarray:
    """Rotation matrix (column-vector convention, ``v_world = R @ v_body``) of unit quaternion(s).

    Args:
        q: Unit quaternion(s), w, x, y, z. Not re-normalised.

    Returns:
        Array of shape (..., 3, 3).
    """
    w, x, y, z = np.moveaxis(_as_quat(q), -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quat_from_matrix(matrix: ArrayLike) -> np.ndarray:
    """Unit quaternion(s) of rotation matrix(ces), with w >= 0.

    Uses Shepperd's method (J. Guidance and Control 1(3), 1978): of the four ways to read the quaternion off the
    matrix, take the one with the largest divisor, so no branch loses precision.

    Args:
        matrix: Rotation matrix(ces) of shape (..., 3, 3), column-vector convention.

    Returns:
        Quaternion(s) of shape (..., 4), w >= 0.
    """
    m = np.asarray(matrix, dtype=float)
    if m.shape[-2:] != (3, 3):
        raise InputError(f"expected shape (..., 3, 3), found shape {m.shape}", field="matrix")
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    # 4 w^2, 4 x^2, 4 y^2, 4 z^2 up to a common factor; pick the largest.
    candidates = np.stack([trace, m00, m11, m22], axis=-1)
    choice = np.argmax(candidates, axis=-1)
    out = np.empty((*m.shape[:-2], 4))
    wq = np.stack(
        [
            1 + trace,
            m[..., 2, 1] - m[..., 1, 2],
            m[..., 0, 2] - m[..., 2, 0],
            m[..., 1, 0] - m[..., 0, 1],
        ],
        axis=-1,
    )
    xq = np.stack(
        [
            m[..., 2, 1] - m[..., 1, 2],
            1 + 2 * m00 - trace,
            m[..., 0, 1] + m[..., 1, 0],
            m[..., 0, 2] + m[..., 2, 0],
        ],
        axis=-1,
    )
    yq = np.stack(
        [
            m[..., 0, 2] - m[..., 2, 0],
            m[..., 0, 1] + m[..., 1, 0],
            1 + 2 * m11 - trace,
            m[..., 1, 2] + m[..., 2, 1],
        ],
        axis=-1,
    )
    zq = np.stack(
        [
            m[..., 1, 0] - m[..., 0, 1],
            m[..., 0, 2] + m[..., 2, 0],
            m[..., 1, 2] + m[..., 2, 1],
            1 + 2 * m22 - trace,
        ],
        axis=-1,
    )
    c = choice[..., None]
    out = np.where(c == 0, wq, np.where(c == 1, xq, np.where(c == 2, yq, zq)))
    out = out / np.linalg.norm(out, axis=-1, keepdims=True)
    result: np.ndarray = np.where(out[..., :1] < 0, -out, out)
    return result


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """Quaternion(s) of a rotation by ``angle`` (rad) about ``axis`` (normalised here).

    Args:
        axis: Rotation axis, shape (..., 3); any non-zero length.
        angle: Rotation angle in radians, broadcast against the axis' leading dimensions.

    Returns:
        Unit quaternion(s), shape (..., 4).

    Raises:
        InputError: The axis is zero.
    """
    a = _as_vec3(axis, "axis")
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(norm == 0.0) or not np.all(np.isfinite(norm)):
        raise InputError("expected a finite, non-zero axis, found a zero or non-finite one", field="axis")
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    vec = np.sin(half) * a / norm
    return np.concatenate([np.broadcast_to(np.cos(half), (*vec.shape[:-1], 1)), vec], axis=-1)


def axis_angle_from_quat(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Axis and angle of unit quaternion(s); the angle is in [0, pi].

    Args:
        q: Unit quaternion(s), w, x, y, z.

    Returns:
        ``(axis, angle)``: unit axis (..., 3) and angle (...,) in radians. For the identity the axis is (1, 0, 0).
    """
    a = _as_quat(q)
    a = np.where(a[..., :1] < 0, -a, a)
    v = a[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, a[..., 0])
    safe = np.where(s > 0, s, 1.0)[..., None]
    axis = np.where((s > 0)[..., None], v / safe, np.array([1.0, 0.0, 0.0]))
    return axis, angle


def quat_from_rotvec(rotvec: ArrayLike) -> np.ndarray:
    """Quaternion(s) of rotation vector(s) (axis times angle, rad).

    Args:
        rotvec: Rotation vector(s), shape (..., 3).

    Returns:
        Unit quaternion(s), shape (..., 4).
    """
    r = _as_vec3(rotvec, "rotvec")
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    small = angle < 1e-4
    safe = np.where(small, 1.0, angle)
    # sin(angle/2)/angle, with its Taylor series where the quotient would lose digits.
    scale = np.where(small, 0.5 - angle**2 / 48.0 + angle**4 / 3840.0, np.sin(0.5 * safe) / safe)
    return np.concatenate([np.cos(0.5 * angle), scale * r], axis=-1)


def rotvec_from_quat(q: ArrayLike) -> np.ndarray:
    """Rotation vector(s) (axis times angle, angle in [0, pi]) of unit quaternion(s).

    Args:
        q: Unit quaternion(s), w, x, y, z.

    Returns:
        Rotation vector(s), shape (..., 3), radians.
    """
    a = _as_quat(q)
    a = np.where(a[..., :1] < 0, -a, a)
    w = a[..., :1]
    v = a[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, w)
    small = s < 1e-4  # then w ~ 1 (unit quaternion, w >= 0)
    w_safe = np.where(small, w, 1.0)
    ratio = s / w_safe
    # angle / s = (2 / w) atan(s / w) / (s / w), expanded where the quotient would lose digits.
    series = (2.0 / w_safe) * (1.0 - ratio**2 / 3.0 + ratio**4 / 5.0)
    scale = np.where(small, series, angle / np.where(small, 1.0, s))
    result: np.ndarray = scale * v
    return result


def _parse_seq(seq: str) -> tuple[list[int], bool]:
    if (
        not isinstance(seq, str)
        or len(seq) != 3
        or not (set(seq) <= set("xyz") or set(seq) <= set("XYZ"))
        or seq[0] == seq[1]
        or seq[1] == seq[2]
    ):
        raise InputError(
            "expected an Euler sequence of 3 axes, all lower case (extrinsic) or all upper case (intrinsic), "
            f"no axis twice in a row, like 'xyz' or 'ZYX', found {seq!r}",
            field="seq",
        )
    return [_AXIS_INDEX[c] for c in seq.lower()], seq.isupper()


def quat_from_euler(angles: ArrayLike, seq: str) -> np.ndarray:
    """Quaternion(s) of Euler angles, with scipy's sequence convention.

    ``"xyz"`` (lower case) is extrinsic: rotate about the fixed x, then the fixed y, then the fixed z axis.
    ``"XYZ"`` (upper case) is intrinsic: rotate about x, then about the new y, then about the newer z. Any of the
    12 proper Euler / Tait-Bryan orders is accepted.

    Args:
        angles: Angles in radians, shape (..., 3), in the order of ``seq``.
        seq: Axis sequence, e.g. ``"xyz"``, ``"ZYX"``, ``"zxz"``.

    Returns:
        Unit quaternion(s), shape (..., 4).
    """
    axes, intrinsic = _parse_seq(seq)
    a = _as_vec3(angles, "angles")
    q = None
    for i, axis in enumerate(axes):
        half = 0.5 * a[..., i]
        qi = np.zeros((*a.shape[:-1], 4))
        qi[..., 0] = np.cos(half)
        qi[..., 1 + axis] = np.sin(half)
        if q is None:
            q = qi
        else:
            q = quat_multiply(q, qi) if intrinsic else quat_multiply(qi, q)
    assert q is not None
    return q


def euler_from_quat(q: ArrayLike, seq: str) -> np.ndarray:
    """Euler angles of unit quaternion(s), with scipy's sequence convention (see :func:`quat_from_euler`).

    Implements the direct method of Bernardes and Viollet, "Quaternion to Euler angles conversion: a direct,
    general and computationally efficient method", PLoS ONE 17(11), 2022 (also what scipy uses). Ranges: first
    and third angle in [-pi, pi]; second in [0, pi] for symmetric sequences (``"zxz"``), in [-pi/2, pi/2] for
    Tait-Bryan ones. At gimbal lock the third angle is set to zero and the first carries the whole rotation.

    Args:
        q: Unit quaternion(s), w, x, y, z.
        seq: Axis sequence, e.g. ``"xyz"``, ``"ZYX"``, ``"zxz"``.

    Returns:
        Angles in radians, shape (..., 3), in the order of ``seq``.
    """
    axes, intrinsic = _parse_seq(seq)
    quat = _as_quat(q)
    # Work on the extrinsic sequence: intrinsic XYZ(a, b, c) equals extrinsic zyx(c, b, a).
    if intrinsic:
        axes = axes[::-1]
    i, j, k = axes
    symmetric = i == k
    if symmetric:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2  # +1 for a cyclic (even) order, -1 otherwise
    w = quat[..., 0]
    qi, qj, qk = quat[..., 1 + i], quat[..., 1 + j], quat[..., 1 + k] * sign
    if symmetric:
        a, b, c, d = w, qi, qj, qk
    else:
        # Rotate the Tait-Bryan case into a symmetric one by pi/2 about the middle axis.
        a, b, c, d = w - qj, qi + qk, qj + w, qk - qi
    second = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum = np.arctan2(b, a)
    half_diff = np.arctan2(d, c)
    eps = 1e-7
    near_zero = np.abs(second) <= eps
    near_pi = np.abs(second - np.pi) <= eps
    regular = ~(near_zero | near_pi)
    # At gimbal lock only the sum (second ~ 0) or difference (second ~ pi) of the outer angles is defined: the
    # angle applied last is set to zero and the one applied first carries the whole rotation (scipy's choice).
    if intrinsic:
        first = np.where(regular, half_sum + half_diff, np.where(near_zero, 2 * half_sum, 2 * half_diff))
        third = np.where(regular, half_sum - half_diff, 0.0)
        if not symmetric:
            first = first * sign
    else:
        first = np.where(regular, half_sum - half_diff, np.where(near_zero, 2 * half_sum, -2 * half_diff))
        third = np.where(regular, half_sum + half_diff, 0.0)
        if not symmetric:
            third = third * sign
    if not symmetric:
        second = second - np.pi / 2

    def wrap(x: np.ndarray) -> np.ndarray:
        wrapped: np.ndarray = (x + np.pi) % (2 * np.pi) - np.pi
        return wrapped

    # The second angle is already in range; wrapping it would turn a symmetric sequence's pi into -pi.
    return np.stack(np.broadcast_arrays(wrap(first), second, wrap(third)), axis=-1)


def quat_angle(q0: ArrayLike, q1: ArrayLike) -> np.ndarray:
    """Geodesic angle (rad, in [0, pi]) of the rotation taking ``q0`` to ``q1``; sign-free (q ~ -q).

    Uses ``2 * atan2(|q0 - s q1|, |q0 + s q1|)`` with ``s = sign(q0 . q1)``, times 2 for the rotation angle:
    accurate to ~1e-14 relative even for tiny angles, where ``acos(dot)`` loses half the digits.

    Args:
        q0: Unit quaternion(s), w, x, y, z.
        q1: Unit quaternion(s), w, x, y, z.

    Returns:
        Angle(s) in radians.
    """
    a = _as_quat(q0, "q0")
    b = _as_quat(q1, "q1")
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    result: np.ndarray = 4.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))
    return result


def _shortest(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    # dot == 0 (a 180-degree relative rotation) keeps q1 as given, so the path is a fixed function of the keys.
    return np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -q1, q1)


def slerp(q0: ArrayLike, q1: ArrayLike, u: ArrayLike) -> np.ndarray:
    """Spherical linear interpolation (Shoemake 1985), the short way round.

    ``q1`` is negated when ``q0 . q1 < 0`` (same rotation, shorter arc). At exactly 180 degrees (dot = 0) both arcs
    are equally short and ``q1`` is used as given: deterministic, but a tiny change of a key can flip the
    direction, so do not author 180-degree steps. Identical keys and ``q`` vs ``-q`` return the key unchanged.

    Args:
        q0: Start unit quaternion(s), w, x, y, z.
        q1: End unit quaternion(s), w, x, y, z.
        u: Fraction(s) of the way, 0 at ``q0`` and 1 at ``q1``; broadcast.

    Returns:
        Unit quaternion(s).
    """
    a = _as_quat(q0, "q0")
    b = _shortest(a, _as_quat(q1, "q1"))
    uu = np.asarray(u, dtype=float)[..., None]
    omega = 2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))[..., None]
    tiny = omega < SLERP_LERP_THRESHOLD
    inv_sin = 1.0 / np.sin(np.where(tiny, 1.0, omega))
    c0 = np.where(tiny, 1.0 - uu, np.sin((1.0 - uu) * omega) * inv_sin)
    c1 = np.where(tiny, uu, np.sin(uu * omega) * inv_sin)
    out = c0 * a + c1 * b
    result: np.ndarray = out / np.linalg.norm(out, axis=-1, keepdims=True)
    return result


def nlerp(q0: ArrayLike, q1: ArrayLike, u: ArrayLike) -> np.ndarray:
    """Normalised linear interpolation, the short way round (same sign rule as :func:`slerp`).

    Same path as slerp but not constant speed: it runs faster in the middle of a segment (by 0.92 degrees of
    deviation at most for a 90-degree step).

    Args:
        q0: Start unit quaternion(s), w, x, y, z.
        q1: End unit quaternion(s), w, x, y, z.
        u: Fraction(s) of the way; broadcast.

    Returns:
        Unit quaternion(s).
    """
    a = _as_quat(q0, "q0")
    b = _shortest(a, _as_quat(q1, "q1"))
    uu = np.asarray(u, dtype=float)[..., None]
    out = (1.0 - uu) * a + uu * b
    result: np.ndarray = out / np.linalg.norm(out, axis=-1, keepdims=True)
    return result
