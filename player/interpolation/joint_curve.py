"""Joint curves: keyframes of one scalar track (a joint angle, a coordinate) interpolated over time.

A :class:`JointCurve` validates its keys and precomputes everything once; evaluation is then cheap:

* the per-tick scalar path (:meth:`JointCurve.position`, ``velocity``, ``acceleration``, ``evaluate``) is pure
  Python floats: a cursor remembers the last segment (playback time only moves forward), a ``bisect`` finds the
  segment otherwise, and the cubic is evaluated in Horner form from per-segment coefficients;
* the batch path (:meth:`JointCurve.__call__`) evaluates arrays of times with numpy
  (:class:`player.interpolation.piecewise_cubic.PiecewiseCubic`; several curves at once with
  :class:`player.interpolation.joint_curve_bundle.JointCurveBundle`).

Semantics follow glTF 2.0, Appendix C (animation samplers): outside ``[start, end]`` the curve
holds its end values with zero velocity and acceleration; at a key's exact time ``step`` returns that key's value.
Every piece is evaluated from the key on its left (right-continuous), so the velocity reported exactly at a key is
the leaving slope and exactly at ``end`` it is 0 (the hold).
"""

from __future__ import annotations

import math
import warnings
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from numbers import Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

from player.errors import InputError, PlayerWarning, UnknownNameError
from player.interpolation.piecewise_cubic import PiecewiseCubic
from player.interpolation.polynomial import BarycentricPolynomial
from player.interpolation.tangents import TANGENT_RULES, rule_tangents

__all__ = ["INTERPOLATIONS", "POLYNOMIAL_WARN_KEYS", "TANGENT_RULES", "JointCurve", "Key"]

#: Valid names of a track's ``interpolation``.
INTERPOLATIONS = ("step", "linear", "polynomial", "hermite")

#: ``polynomial`` warns (PlayerWarning) when a curve has more keys than this.
POLYNOMIAL_WARN_KEYS = 6

# The first row's lower bound: finite so that t = -inf takes the slow path (u would be infinite).
_BEFORE_ALL = -1.7976931348623157e308


@dataclass(frozen=True)
class Key:
    """One keyframe, in the track's value units.

    Attributes:
        t: Key time, s.
        value: Key value.
        tangent_in: Explicit slope arriving at the key (value units per second), or ``None``.
        tangent_out: Explicit slope leaving the key, or ``None``. A key with only one of the two uses it on
            both sides. Given on a key of any Hermite track, it overrides that track's tangent rule there.
        tension: Per-key override of the track's cardinal / Kochanek-Bartels tension, or ``None``.
        continuity: Per-key override of the track's Kochanek-Bartels continuity, or ``None``.
        bias: Per-key override of the track's Kochanek-Bartels bias, or ``None``.
    """

    t: float
    value: float
    tangent_in: float | None = None
    tangent_out: float | None = None
    tension: float | None = None
    continuity: float | None = None
    bias: float | None = None

    @property
    def has_tangent(self) -> bool:
        """Whether the key gives an explicit slope on either side."""
        return self.tangent_in is not None or self.tangent_out is not None


def _finite(value: object, field: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(f"{what} is {value!r}; expected a finite number", field=field)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{what} is {number}; expected a finite number", field=field)
    return number


def _checked_keys(keys: Sequence[Key]) -> tuple[Key, ...]:
    checked = tuple(keys)
    if not checked:
        raise InputError("no keys; expected at least one key", field="keys")
    previous = -math.inf
    for i, key in enumerate(checked):
        if not isinstance(key, Key):
            raise InputError(f"expected a Key, found {type(key).__name__}", field=f"keys[{i}]")
        t = _finite(key.t, f"keys[{i}].t", "time")
        if t <= previous:
            raise InputError(
                f"expected key times strictly increasing, found {t} after {previous} (keys[{i - 1}].t)",
                field=f"keys[{i}].t",
            )
        previous = t
        _finite(key.value, f"keys[{i}].value", "value")
        for name in ("tangent_in", "tangent_out", "tension", "continuity", "bias"):
            if getattr(key, name) is not None:
                _finite(getattr(key, name), f"keys[{i}].{name}", name.replace("_", " "))
    return checked


def _check_finite_segments(coefficients: Sequence[tuple[float, ...]], keys: Sequence[Key]) -> None:
    """Finite keys can still make a segment overflow (keys 1e-320 s apart, values near 1e308): say which."""
    for row, c in enumerate(coefficients[1:-1]):
        if not all(math.isfinite(x) for x in c):
            a, b = keys[row], keys[row + 1]
            raise InputError(
                f"the curve from t={a.t} (value {a.value}) to t={b.t} (value {b.value}) overflows; "
                "expected keys further apart in time or values of a sensible size",
                field=f"keys[{row + 1}]",
            )


def _read_only(values: Sequence[float]) -> NDArray[np.float64]:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


class JointCurve:
    """A scalar keyframe track: ``step``, ``linear``, ``polynomial`` or ``hermite`` with a tangent rule.

    Everything is computed in the constructor; afterwards the only state that changes is the scalar path's
    segment cursor, which affects speed, never results (share a curve between threads only if each tolerates
    the other moving the cursor - it is always a valid segment index).

    Args:
        keys: The keys, strictly increasing in time; at least one.
        interpolation: One of :data:`INTERPOLATIONS`.
        tangents: Hermite tangent rule, one of :data:`TANGENT_RULES` (ignored by the other interpolations).
            ``monotone`` equals scipy's ``PchipInterpolator``; ``explicit`` needs a tangent on every key.
        tension: Track default tension (cardinal: slopes are ``(1 - tension)`` x Catmull-Rom; Kochanek-Bartels T).
        continuity: Track default Kochanek-Bartels continuity.
        bias: Track default Kochanek-Bartels bias.

    Raises:
        InputError: Bad keys or parameters, with ``field`` such as ``keys[3].t`` (no ``source``: the animation
            loader adds the file and track).
        UnknownNameError: Unknown ``interpolation`` or ``tangents``; the message lists the valid names.

    Attributes:
        keys: The keys as given.
        interpolation: The interpolation name.
        tangents: The tangent rule name.
        tension: Track default tension.
        continuity: Track default continuity.
        bias: Track default bias.
        times: Key times, read-only array.
        values: Key values, read-only array.
        tangents_in: Resolved slope arriving at each key (value units per second), read-only array.
        tangents_out: Resolved slope leaving each key, read-only array. At the first and last key the side
            outside the key range repeats the inside slope (the curve itself holds there).
        start: First key time, s.
        end: Last key time, s.
    """

    def __init__(
        self,
        keys: Sequence[Key],
        interpolation: str = "hermite",
        tangents: str = "monotone",
        tension: float = 0.0,
        continuity: float = 0.0,
        bias: float = 0.0,
    ) -> None:
        if interpolation not in INTERPOLATIONS:
            raise UnknownNameError("interpolation", interpolation, INTERPOLATIONS, field="interpolation")
        if tangents not in TANGENT_RULES:
            raise UnknownNameError("tangent rule", tangents, TANGENT_RULES, field="tangents")
        self.tension = _finite(tension, "tension", "tension")
        self.continuity = _finite(continuity, "continuity", "continuity")
        self.bias = _finite(bias, "bias", "bias")
        self.keys = _checked_keys(keys)
        self.interpolation = interpolation
        self.tangents = tangents
        times = [float(k.t) for k in self.keys]
        values = [float(k.value) for k in self.keys]
        self._times = times
        self.start = times[0]
        self.end = times[-1]
        n = len(times)

        self._polynomial: BarycentricPolynomial | None = None
        if interpolation == "polynomial":
            if n > POLYNOMIAL_WARN_KEYS:
                warnings.warn(
                    f"polynomial interpolation through {n} keys is one polynomial of degree {n - 1}, which "
                    f"wiggles between the keys (Runge's phenomenon); use hermite for more than "
                    f"{POLYNOMIAL_WARN_KEYS} keys",
                    PlayerWarning,
                    stacklevel=2,
                )
            self._polynomial = BarycentricPolynomial(times, values)
        slopes_in, slopes_out = self._resolve_slopes(times, values)
        self.times = _read_only(times)
        self.values = _read_only(values)
        self.tangents_in = _read_only(slopes_in)
        self.tangents_out = _read_only(slopes_out)

        # Row r covers [times[r-1], times[r]): row 0 holds the first value, row n the last, rows 1..n-1 are
        # the segments. Each row: (lo, hi, origin, c0, c1, c2, c3, 2 c2, 3 c3, 6 c3), local time u = t - origin.
        coefficients = [(values[0], 0.0, 0.0, 0.0)]
        for k in range(n - 1):
            coefficients.append(self._segment(k, times, values, slopes_out[k], slopes_in[k + 1]))
        coefficients.append((values[-1], 0.0, 0.0, 0.0))
        _check_finite_segments(coefficients, self.keys)
        origins = [times[0], *times[:-1], times[-1]]
        lows = [_BEFORE_ALL, *times]
        highs = [*times, math.inf]
        self._rows = [
            (lo, hi, o, c0, c1, c2, c3, 2.0 * c2, 3.0 * c3, 6.0 * c3)
            for lo, hi, o, (c0, c1, c2, c3) in zip(lows, highs, origins, coefficients, strict=True)
        ]
        if self._polynomial is not None:
            # The interior is the barycentric polynomial: a row that never brackets t sends it to the slow path.
            self._rows = [self._rows[0], (math.nan,) * 10, self._rows[-1]]
            self._table: PiecewiseCubic | None = None
        else:
            self._table = PiecewiseCubic(times, origins, coefficients)
        self._last_row = len(self._rows) - 1
        self._cursor = 0

    def _resolve_slopes(self, times: list[float], values: list[float]) -> tuple[list[float], list[float]]:
        n = len(times)
        keys = self.keys
        if self.interpolation != "hermite":
            given = [i for i, k in enumerate(keys) if k.has_tangent]
            if given:
                warnings.warn(
                    f"tangents on keys are ignored by {self.interpolation} interpolation "
                    f"(keys[{given[0]}] and {len(given) - 1} more)",
                    PlayerWarning,
                    stacklevel=3,
                )
        if self.interpolation == "step" or n == 1:
            return [0.0] * n, [0.0] * n
        if self.interpolation == "linear":
            delta = [(values[k + 1] - values[k]) / (times[k + 1] - times[k]) for k in range(n - 1)]
            return [delta[0], *delta], [*delta, delta[-1]]
        if self._polynomial is not None:
            slopes = [self._polynomial.evaluate(t)[1] for t in times]
            return slopes, list(slopes)
        if self.tangents == "explicit":
            for i, key in enumerate(keys):
                if not key.has_tangent:
                    raise InputError(
                        f"key {i} (t={key.t}) has no tangent; the explicit tangent rule needs a tangent "
                        "(or tangent_in and tangent_out) on every key",
                        field=f"keys[{i}]",
                    )

        def per_key(name: str, default: float) -> list[float]:
            return [default if getattr(k, name) is None else float(getattr(k, name)) for k in keys]

        slopes_in, slopes_out = rule_tangents(
            self.tangents,
            times,
            values,
            per_key("tension", self.tension),
            per_key("continuity", self.continuity),
            per_key("bias", self.bias),
        )
        for i, key in enumerate(keys):
            if key.has_tangent:
                given_in = key.tangent_in if key.tangent_in is not None else key.tangent_out
                given_out = key.tangent_out if key.tangent_out is not None else key.tangent_in
                slopes_in[i] = float(given_in)  # type: ignore[arg-type]
                slopes_out[i] = float(given_out)  # type: ignore[arg-type]
        return slopes_in, slopes_out

    def _segment(
        self, k: int, times: list[float], values: list[float], m0: float, m1: float
    ) -> tuple[float, float, float, float]:
        """Ascending coefficients of segment k in local time u = t - times[k]."""
        y0 = values[k]
        if self.interpolation == "step":
            return (y0, 0.0, 0.0, 0.0)
        h = times[k + 1] - times[k]
        delta = (values[k + 1] - y0) / h
        if self.interpolation == "linear":
            return (y0, delta, 0.0, 0.0)
        # Cubic Hermite with end slopes m0, m1 (the glTF CUBICSPLINE basis expanded in powers of u).
        c3 = m0 + m1 - 2.0 * delta
        hh = h * h  # 0.0 for h below 1.5e-154: a non-zero c3 is then infinite (the finite check reports it)
        c3 = c3 / hh if hh > 0.0 else (0.0 if c3 == 0.0 else math.inf)
        return (y0, m0, (3.0 * delta - 2.0 * m0 - m1) / h, c3)

    # -- scalar per-tick path ------------------------------------------------------------------------------

    def position(self, t: float) -> float:
        """Value at time t (s): pure Python, allocation-free when t moves forward."""
        row = self._rows[self._cursor]
        if row[0] <= t < row[1]:
            u = t - row[2]
            return row[3] + u * (row[4] + u * (row[5] + u * row[6]))
        return self._slow(t)[0]

    def velocity(self, t: float) -> float:
        """Time derivative (value units per second) at time t (s); 0 outside the key range."""
        row = self._rows[self._cursor]
        if row[0] <= t < row[1]:
            u = t - row[2]
            return row[4] + u * (row[7] + u * row[8])
        return self._slow(t)[1]

    def acceleration(self, t: float) -> float:
        """Second time derivative (value units per second squared) at time t (s); 0 outside the key range."""
        row = self._rows[self._cursor]
        if row[0] <= t < row[1]:
            return row[7] + (t - row[2]) * row[9]
        return self._slow(t)[2]

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Position, velocity and acceleration at time t (s)."""
        row = self._rows[self._cursor]
        if row[0] <= t < row[1]:
            return self._row_values(row, t)
        return self._slow(t)

    @staticmethod
    def _row_values(row: tuple[float, ...], t: float) -> tuple[float, float, float]:
        u = t - row[2]
        return (
            row[3] + u * (row[4] + u * (row[5] + u * row[6])),
            row[4] + u * (row[7] + u * row[8]),
            row[7] + u * row[9],
        )

    def _slow(self, t: float) -> tuple[float, float, float]:
        """The cursor's row does not contain t: find the row (next one first, then bisect) and move there."""
        if t != t:  # NaN
            return (math.nan, math.nan, math.nan)
        if t < self.start:
            self._cursor = 0
            return (self._rows[0][3], 0.0, 0.0)
        if t >= self.end:
            self._cursor = self._last_row
            return (self._rows[-1][3], 0.0, 0.0)
        if self._polynomial is not None:
            return self._polynomial.evaluate(t)
        r = self._cursor + 1
        if not (r < self._last_row and self._rows[r][0] <= t < self._rows[r][1]):
            r = bisect_right(self._times, t)
        self._cursor = r
        return self._row_values(self._rows[r], t)

    # -- batch path ----------------------------------------------------------------------------------------

    @property
    def piecewise(self) -> PiecewiseCubic | None:
        """The packed coefficient table of the batch path, or ``None`` for ``polynomial`` curves."""
        return self._table

    def __call__(self, times: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """Evaluate at an array of times with numpy.

        Args:
            times: Times, s, any shape (sorted 1-D times take the fastest path).
            derivative: 0 (position), 1 (velocity) or 2 (acceleration).

        Returns:
            An array of the shape of ``times``; the same numbers as the scalar path.
        """
        if self._table is not None:
            return self._table(times, derivative)[..., 0]
        if derivative not in (0, 1, 2):
            raise InputError(f"expected 0, 1 or 2, found {derivative!r}", field="derivative")
        assert self._polynomial is not None
        t_in = np.asarray(times, dtype=float)
        t = t_in.ravel()
        out = np.full(t.shape, np.nan)
        before = t < self.start
        after = t >= self.end
        inside = ~(before | after | np.isnan(t))
        out[before] = self.values[0] if derivative == 0 else 0.0
        out[after] = self.values[-1] if derivative == 0 else 0.0
        out[inside] = self._polynomial(t[inside], derivative)
        return out.reshape(t_in.shape)

    # -- summaries -----------------------------------------------------------------------------------------

    @cached_property
    def peak_velocity(self) -> float:
        """Largest |velocity| over [start, end] (exact for piecewise cubics, dense-sampled for polynomial)."""
        return self._peak(1)

    @cached_property
    def peak_acceleration(self) -> float:
        """Largest |acceleration| over [start, end] (exact for piecewise cubics, dense-sampled for polynomial)."""
        return self._peak(2)

    def _peak(self, derivative: int) -> float:
        if len(self._times) == 1:
            return 0.0
        if self._polynomial is not None:
            grid = np.linspace(self.start, self.end, 256 * len(self._times))
            return float(np.max(np.abs(self._polynomial(grid, derivative))))
        peak = 0.0
        for k in range(1, self._last_row):
            _, hi, o, _, c1, c2, c3, d2, d3, a3 = self._rows[k]
            h = hi - o
            if derivative == 2:
                candidates = [d2, d2 + a3 * h]
            else:
                candidates = [c1, c1 + h * (d2 + h * d3)]
                if c3 != 0.0:
                    u = -c2 / (3.0 * c3)  # the vertex of the quadratic velocity
                    if 0.0 < u < h:
                        candidates.append(c1 + u * (d2 + u * d3))
            peak = max(peak, *(abs(c) for c in candidates))
        return peak

    def __repr__(self) -> str:
        rule = f"/{self.tangents}" if self.interpolation == "hermite" else ""
        return f"JointCurve({len(self.keys)} keys, {self.interpolation}{rule}, t=[{self.start}, {self.end}])"
