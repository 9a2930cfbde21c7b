"""Orientation keyframes interpolated by slerp, squad or nlerp: :class:`OrientationCurve`.

The constructor validates the keys, normalises and unflips them, and precomputes per-segment data (4-D angle,
1/sin of it, squad control points). Two evaluation paths share those tables:

* :meth:`OrientationCurve.quat` - one time, pure Python ``math`` with a monotonic cursor (the per-tick path; about
  1 us for slerp, no numpy: ``tests/benchmarks/interpolation.py`` measures it);
* :meth:`OrientationCurve.__call__` and :meth:`OrientationCurve.angular_velocity` - arrays of times, numpy.

Squad is Shoemake's spherical cubic, squad(u) = slerp(slerp(q_k, q_{k+1}, u), slerp(a_k, b_k, u), 2u(1 - u)),
with control points chosen per segment so that it is C1 at the keys for any key times. Differentiating at
u = 0 and u = 1 (the outer weight 2u(1 - u) is 0 there, with derivative +-2) gives the body angular velocity

    w(q_k, leaving)    = (r_k + 2 rot(q_k^-1 a_k)) / h_k
    w(q_{k+1}, arriving) = (r_k - 2 rot(q_{k+1}^-1 b_k)) / h_k

where r_k = rot(q_k^-1 q_{k+1}) is the segment's rotation vector and h_k its duration. So for any chosen key rate
w_k (body frame), a_k = q_k exp_rot((w_k h_k - r_k) / 2) and b_k = q_{k+1} exp_rot((r_k - w_{k+1} h_k) / 2) make
the curve arrive at and leave every key with the same angular velocity. We take the chord (non-uniform
Catmull-Rom) rate w_k = (r_{k-1} + r_k) / (h_{k-1} + h_k), the joint curves' ``catmull-rom`` rule, and at the end
keys the end segments' slerp rates (a_0 = q_0, b_{n-2} = q_{n-1}).

A repeated key holds: a key beside a segment that does not turn (|r| <= ``HOLD_ROTATION_RAD``) gets the rate 0, as
the monotone Hermite rule gives a repeated joint key a zero slope. Then a_k = q_k and b_k = q_{k+1} on the still
segment, which is exactly constant, and the curve stays C1 everywhere (both sides of every key share its rate).
Without it, the chord rate of the key before a turn would swing the hold segment away and back (4.4 degrees in a 1 s
hold before a 90 degree turn).

On uniform times this is exactly Shoemake's squad, s_k = q_k exp(-(log(q_k^-1 q_{k+1}) + log(q_k^-1 q_{k-1}))/4).
On non-uniform times Shoemake's squad is not C1 (about 7x relative rate jump, reference section 1.6).
numpy-quaternion's ``squad`` instead takes the mean of the adjacent segment rates; that is C1 too while its control
rotations stay below 180 degrees, but they grow with the interval ratio and wrap (losing C1: a relative rate jump
of ~2 measured) for a short fast segment next to a long one. With the chord rate the control rotation is
rot(q_k^-1 a_k) = (h_k r_{k-1} - h_{k-1} r_k) / (2 (h_{k-1} + h_k)), at most max(|r|) / 2 <= pi / 2 (likewise for
b_k), so it never wraps and the argument above holds for all key times.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Iterable
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from player.errors import InputError, UnknownNameError
from player.interpolation.rotations import (
    SLERP_LERP_THRESHOLD,
    quat_conjugate,
    quat_from_rotvec,
    quat_multiply,
    rotvec_from_quat,
)

__all__ = ["ORIENTATION_METHODS", "OrientationCurve"]

ORIENTATION_METHODS = ("slerp", "squad", "nlerp")

Quat = tuple[float, float, float, float]

# Central-difference step (in segment fraction u) for squad's angular velocity; the 4-point stencil's truncation
# error ~ step**4 and its rounding error ~ 1e-16 / step are both ~1e-12 here.
_SQUAD_DIFF_STEP = 1e-3
#: A segment that turns by at most this (rad) is a hold: its end keys get the rate 0 under squad.
HOLD_ROTATION_RAD = 1e-9


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def _angle_4d(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # Angle between unit 4-vectors, accurate also when tiny (half the rotation angle between them).
    result: np.ndarray = 2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))
    return result


def _slerp_rows(
    a: np.ndarray, b: np.ndarray, omega: np.ndarray, inv_sin: np.ndarray, u: np.ndarray
) -> np.ndarray:
    # Slerp without sign flip, with the segment's precomputed angle; inv_sin == 0 marks the lerp fallback.
    # Same operations in the same order as _scalar_slerp, so both paths agree to the last bit or two.
    c0 = np.sin((1.0 - u) * omega) * inv_sin
    c1 = np.sin(u * omega) * inv_sin
    tiny = inv_sin == 0.0
    if not tiny.any():
        result: np.ndarray = c0[:, None] * a + c1[:, None] * b
        return result
    c0[tiny] = 1.0 - u[tiny]
    c1[tiny] = u[tiny]
    out: np.ndarray = c0[:, None] * a + c1[:, None] * b
    out[tiny] /= np.linalg.norm(out[tiny], axis=-1, keepdims=True)
    return out


def _segment_tables(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    omega = _angle_4d(a, b)
    tiny = omega < SLERP_LERP_THRESHOLD
    inv_sin = np.where(tiny, 0.0, 1.0 / np.sin(np.where(tiny, 1.0, omega)))
    return np.where(tiny, 0.0, omega), inv_sin


def _scalar_slerp(c: tuple[float, ...], i: int, u: float) -> Quat:
    # c[i:i+10] = q0 (w, x, y, z), q1 (w, x, y, z), 4-D angle, 1/sin(angle) (0 marks the lerp fallback).
    w0, x0, y0, z0, w1, x1, y1, z1, omega, inv_sin = c[i : i + 10]
    if inv_sin == 0.0:
        w, x, y, z = w0 + u * (w1 - w0), x0 + u * (x1 - x0), y0 + u * (y1 - y0), z0 + u * (z1 - z0)
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        return (w * n, x * n, y * n, z * n)
    c0 = math.sin((1.0 - u) * omega) * inv_sin
    c1 = math.sin(u * omega) * inv_sin
    return (c0 * w0 + c1 * w1, c0 * x0 + c1 * x1, c0 * y0 + c1 * y1, c0 * z0 + c1 * z1)


class OrientationCurve:
    """Unit-quaternion keyframes at strictly increasing times, interpolated by slerp, squad or nlerp.

    Outside ``[start, end]`` the curve holds the end orientations (and its angular velocity is zero). A single
    key gives a constant curve. At a key's exact time the curve returns that (normalised, unflipped) key.

    Attributes:
        times: Key times in seconds, read-only (n,).
        quats_wxyz: The keys as interpolated: normalised, and each negated where needed so that consecutive keys
            have a non-negative dot product (the short way round); read-only (n, 4). Same rotations as given.
        method: One of :data:`ORIENTATION_METHODS`.
        start: First key time (s).
        end: Last key time (s).
    """

    def __init__(self, times: ArrayLike, quats_wxyz: ArrayLike, method: str = "slerp") -> None:
        """Validate, normalise and unflip the keys, and precompute the segments.

        Args:
            times: Key times in seconds, finite and strictly increasing.
            quats_wxyz: One quaternion per key, w, x, y, z; finite and non-zero, normalised here silently.
            method: ``"slerp"`` (constant speed per segment, C0 at keys), ``"squad"`` (C1), or ``"nlerp"``.

        Raises:
            InputError: Bad times (``field="keys[i].t"``), bad quaternions (``field="keys[i].quat"``), or
                mismatched counts (``field="keys"``), without ``source``; UnknownNameError for the method.
        """
        if method not in ORIENTATION_METHODS:
            raise UnknownNameError("orientation method", method, ORIENTATION_METHODS, field="orientation")
        t = self._check_times(times)
        q = self._check_quats(quats_wxyz, len(t))
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        for k in range(1, len(q)):
            if float(np.dot(q[k - 1], q[k])) < 0.0:
                q[k] = -q[k]
        self.method = method
        self.times = _read_only(t)
        self.quats_wxyz = _read_only(q)
        self.start = float(t[0])
        self.end = float(t[-1])
        self._build_segments()
        self._cursor = 0
        self._first: Quat = tuple(float(c) for c in q[0])  # type: ignore[assignment]
        self._last: Quat = tuple(float(c) for c in q[-1])  # type: ignore[assignment]
        self._times_list = [float(x) for x in t]

    # -- validation -----------------------------------------------------------------------------------------

    @staticmethod
    def _check_times(times: ArrayLike) -> np.ndarray:
        try:
            t = np.array(times, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"expected numbers as key times, found {exc}", field="keys") from None
        if t.ndim != 1 or len(t) == 0:
            raise InputError(
                f"expected a 1-D sequence of at least one key time, found shape {t.shape}", field="keys"
            )
        for i, ti in enumerate(t):
            if not math.isfinite(ti):
                raise InputError(f"expected a finite key time, found {ti}", field=f"keys[{i}].t")
            if i and not ti > t[i - 1]:
                raise InputError(
                    f"expected key times strictly increasing, found {ti} after {t[i - 1]}",
                    field=f"keys[{i}].t",
                )
            if i and not math.isfinite(1.0 / float(ti - t[i - 1])):  # segment fractions u would be NaN
                raise InputError(
                    f"key time {ti} is too close to the previous one ({t[i - 1]}); expected keys further apart",
                    field=f"keys[{i}].t",
                )
        return t

    @staticmethod
    def _check_quats(quats_wxyz: ArrayLike, n: int) -> np.ndarray:
        try:
            rows = list(cast(Iterable[Any], quats_wxyz))
        except TypeError:
            raise InputError(
                "expected a sequence of quaternions [w, x, y, z], found no sequence", field="keys"
            ) from None
        if len(rows) != n:
            raise InputError(f"expected {n} quaternions (one per key time), found {len(rows)}", field="keys")
        out = np.empty((n, 4))
        for i, row in enumerate(rows):
            field = f"keys[{i}].quat"
            try:
                r = np.array(row, dtype=float)
            except (TypeError, ValueError):
                raise InputError(
                    f"expected a quaternion of 4 numbers [w, x, y, z], found {row!r}", field=field
                ) from None
            if r.shape != (4,):
                raise InputError(
                    f"expected a quaternion of 4 numbers [w, x, y, z], found {row!r}", field=field
                )
            if not np.all(np.isfinite(r)):
                raise InputError(f"expected a finite quaternion, found {r.tolist()}", field=field)
            if not np.any(r != 0.0):
                raise InputError(
                    "quaternion is zero; it names no rotation (identity is [1, 0, 0, 0])", field=field
                )
            out[i] = r
        return out

    # -- precomputation -------------------------------------------------------------------------------------

    def _build_segments(self) -> None:
        t, q = self.times, self.quats_wxyz
        n = len(t)
        h = np.diff(t)
        self._h = h
        self._inv_h = 1.0 / h
        q0, q1 = q[:-1], q[1:]
        self._omega, self._inv_sin = _segment_tables(q0, q1)
        # World-frame slerp rate per segment: q(t) = exp(u log(q1 q0^-1)) q0.
        self._slerp_rate = (
            rotvec_from_quat(quat_multiply(q1, quat_conjugate(q0))) / h[:, None] if n > 1 else None
        )
        segs: list[tuple[float, ...]] = []
        self._a = self._b = None
        if self.method == "squad" and n > 1:
            a, b = self._squad_points(q, h)
            self._a, self._b = a, b
            self._omega_ab, self._inv_sin_ab = _segment_tables(a, b)
        for k in range(n - 1):
            row = (
                float(t[k]),
                float(self._inv_h[k]),
                *map(float, q0[k]),
                *map(float, q1[k]),
                float(self._omega[k]),
                float(self._inv_sin[k]),
            )
            if self._a is not None and self._b is not None:
                row = (
                    *row,
                    *map(float, self._a[k]),
                    *map(float, self._b[k]),
                    float(self._omega_ab[k]),
                    float(self._inv_sin_ab[k]),
                )
            segs.append(row)
        self._segments = segs
        self._segment_eval: Callable[..., Quat] = {
            "slerp": self._eval_slerp,
            "squad": self._eval_squad,
            "nlerp": self._eval_nlerp,
        }[self.method]

    @staticmethod
    def _squad_points(q: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-segment squad control points a_k, b_k for chord key rates (module docstring).

        Everything is in body-frame rotation vectors: r_k = rot(q_k^-1 q_{k+1}) is the same vector seen from
        q_k or q_{k+1} (a rotation leaves its own axis fixed), so rates of adjacent segments add directly.
        """
        r = rotvec_from_quat(quat_multiply(quat_conjugate(q[:-1]), q[1:]))  # (n-1, 3)
        rate = np.empty((len(q), 3))
        rate[0] = r[0] / h[0]
        rate[-1] = r[-1] / h[-1]
        rate[1:-1] = (r[:-1] + r[1:]) / (h[:-1] + h[1:])[:, None]
        still = np.linalg.norm(r, axis=1) <= HOLD_ROTATION_RAD  # repeated keys hold (module docstring)
        rate[:-1][still] = 0.0
        rate[1:][still] = 0.0
        hh = h[:, None]
        a = quat_multiply(q[:-1], quat_from_rotvec((rate[:-1] * hh - r) / 2.0))
        b = quat_multiply(q[1:], quat_from_rotvec((r - rate[1:] * hh) / 2.0))
        return a, b

    # -- scalar per-tick path -------------------------------------------------------------------------------

    def _locate(self, t: float) -> int:
        ts = self._times_list
        k = self._cursor
        if ts[k] <= t < ts[k + 1]:
            return k
        if k + 2 < len(ts) and ts[k + 1] <= t < ts[k + 2]:
            k += 1
        else:
            if math.isnan(t):
                raise InputError("expected a time, found NaN", field="t")
            k = min(max(bisect_right(ts, t) - 1, 0), len(ts) - 2)
        self._cursor = k
        return k

    def quat(self, t: float) -> Quat:
        """Orientation at time ``t`` (s), as a ``(w, x, y, z)`` tuple of floats: the per-tick path.

        Pure Python floats and ``math``; a cursor makes monotonic calls O(1) (bisect otherwise).

        Args:
            t: Time in seconds; outside the key range the end orientation is held.

        Returns:
            Unit quaternion ``(w, x, y, z)``.
        """
        if t <= self.start:
            return self._first
        if t >= self.end:
            return self._last
        seg = self._segments[self._locate(t)]
        u = (t - seg[0]) * seg[1]
        if u == 0.0:
            return (seg[2], seg[3], seg[4], seg[5])
        return self._segment_eval(seg, u)

    @staticmethod
    def _eval_slerp(seg: tuple[float, ...], u: float) -> Quat:
        return _scalar_slerp(seg, 2, u)

    @staticmethod
    def _eval_nlerp(seg: tuple[float, ...], u: float) -> Quat:
        w0, x0, y0, z0, w1, x1, y1, z1 = seg[2:10]
        w, x, y, z = w0 + u * (w1 - w0), x0 + u * (x1 - x0), y0 + u * (y1 - y0), z0 + u * (z1 - z0)
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        return (w * n, x * n, y * n, z * n)

    @staticmethod
    def _eval_squad(seg: tuple[float, ...], u: float) -> Quat:
        pw, px, py, pz = _scalar_slerp(seg, 2, u)
        sw, sx, sy, sz = _scalar_slerp(seg, 12, u)
        dw, dx, dy, dz = pw - sw, px - sx, py - sy, pz - sz
        ew, ex, ey, ez = pw + sw, px + sx, py + sy, pz + sz
        omega = 2.0 * math.atan2(
            math.sqrt(dw * dw + dx * dx + dy * dy + dz * dz), math.sqrt(ew * ew + ex * ex + ey * ey + ez * ez)
        )
        inv_sin = 0.0 if omega < SLERP_LERP_THRESHOLD else 1.0 / math.sin(omega)
        return _scalar_slerp((pw, px, py, pz, sw, sx, sy, sz, omega, inv_sin), 0, 2.0 * u * (1.0 - u))

    # -- batch path -----------------------------------------------------------------------------------------

    def _segments_of(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(times, dtype=float)
        if not np.all(np.isfinite(t)):
            raise InputError("expected finite sample times, found NaN or infinity", field="t")
        flat = t.reshape(-1)
        k = np.clip(np.searchsorted(self.times, flat, side="right") - 1, 0, len(self.times) - 2)
        u = np.clip((flat - self.times[k]) * self._inv_h[k], 0.0, 1.0)
        return t, k, u

    def _eval_rows(self, k: np.ndarray, u: np.ndarray) -> np.ndarray:
        q = self.quats_wxyz
        q0, q1 = q[k], q[k + 1]
        if self.method == "nlerp":
            out = (1.0 - u)[:, None] * q0 + u[:, None] * q1
            result: np.ndarray = out / np.linalg.norm(out, axis=1, keepdims=True)
            return result
        p = _slerp_rows(q0, q1, self._omega[k], self._inv_sin[k], u)
        if self.method == "slerp":
            return p
        assert self._a is not None and self._b is not None
        s = _slerp_rows(self._a[k], self._b[k], self._omega_ab[k], self._inv_sin_ab[k], u)
        omega, inv_sin = _segment_tables(p, s)
        return _slerp_rows(p, s, omega, inv_sin, 2.0 * u * (1.0 - u))

    def __call__(self, times: ArrayLike) -> np.ndarray:
        """Orientations at many times (batch path, numpy).

        Args:
            times: Times in seconds, any shape.

        Returns:
            Unit quaternions, shape ``(*times.shape, 4)``, w, x, y, z; end orientations held outside the range.
        """
        t = np.asarray(times, dtype=float)
        if len(self.times) == 1:
            return np.broadcast_to(self.quats_wxyz[0], (*t.shape, 4)).copy()
        t, k, u = self._segments_of(t)
        out = self._eval_rows(k, u)
        flat = t.reshape(-1)
        at_key = u == 0.0
        out[at_key] = self.quats_wxyz[k[at_key]]
        out[flat >= self.end] = self.quats_wxyz[-1]
        return out.reshape(*t.shape, 4)

    def angular_velocity(self, times: ArrayLike) -> np.ndarray:
        """World-frame angular velocity (rad/s) at many times.

        slerp: constant per segment (exact); nlerp: exact derivative of the normalised lerp; squad: 4-point
        central difference of the segment's own formula (accurate to ~1e-10 relative). At a key time the
        segment that starts there is used; strictly outside the key range the velocity is zero (hold).

        Args:
            times: Times in seconds, any shape.

        Returns:
            Angular velocities, shape ``(*times.shape, 3)``.
        """
        t = np.asarray(times, dtype=float)
        if len(self.times) == 1:
            return np.zeros((*t.shape, 3))
        t, k, u = self._segments_of(t)
        flat = t.reshape(-1)
        if self.method == "slerp":
            assert self._slerp_rate is not None
            omega = self._slerp_rate[k]
        else:
            if self.method == "nlerp":
                q0, q1 = self.quats_wxyz[k], self.quats_wxyz[k + 1]
                p = (1.0 - u)[:, None] * q0 + u[:, None] * q1
                norm = np.linalg.norm(p, axis=1, keepdims=True)
                q = p / norm
                dp = (q1 - q0) * self._inv_h[k][:, None]
                dq = (dp - q * np.sum(q * dp, axis=1, keepdims=True)) / norm
            else:
                d = _SQUAD_DIFF_STEP
                f = [self._eval_rows(k, u + s * d) for s in (-2.0, -1.0, 1.0, 2.0)]
                dq = (f[0] - 8.0 * f[1] + 8.0 * f[2] - f[3]) / (12.0 * d) * self._inv_h[k][:, None]
                q = self._eval_rows(k, u)
            omega = 2.0 * quat_multiply(dq, quat_conjugate(q))[:, 1:]
        omega = np.where(((flat < self.start) | (flat > self.end))[:, None], 0.0, omega)
        return omega.reshape(*t.shape, 3)
