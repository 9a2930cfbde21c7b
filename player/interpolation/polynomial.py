"""The one polynomial through all keys, evaluated in barycentric form (stable, O(n) per sample).

Berrut & Trefethen, "Barycentric Lagrange Interpolation", SIAM Review 46(3), 2004: with weights
``w_j = 1 / prod_{k != j} (x_j - x_k)`` the interpolant is ``p(x) = sum(w_j y_j / (x - x_j)) / sum(w_j / (x - x_j))``
(their eq. 4.2), exact at the nodes. Derivatives use the differentiation matrix of the same nodes
(their eq. 9.4): ``D_ij = (w_j / w_i) / (x_i - x_j)``, ``D_ii = -sum_{j != i} D_ij``. ``p'`` and ``p''`` have lower
degree, so the barycentric formula on the node values ``D y`` and ``D D y`` gives them exactly.

Degree-n polynomials through keyframes wiggle (Runge's phenomenon), which is why :class:`player.interpolation.joint_curve.JointCurve` warns beyond a handful of keys.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["BarycentricPolynomial"]


class BarycentricPolynomial:
    """The polynomial through ``(times[j], values[j])``; no holds (the caller clamps to the key range).

    Args:
        times: Distinct node times, s.
        values: Node values.
    """

    def __init__(self, times: Sequence[float], values: Sequence[float]) -> None:
        x = np.array(times, dtype=float)
        diff = x[:, None] - x[None, :]
        np.fill_diagonal(diff, 1.0)
        # Only ratios of the weights matter: summing logs keeps the products of many gaps (0.01**200, 400!)
        # from underflowing or overflowing, which made every sample NaN.
        log_w = -np.sum(np.log(np.abs(diff)), axis=1)
        w = np.prod(np.sign(diff), axis=1) * np.exp(log_w - np.max(log_w))
        # Keys too close for finite derivatives overflow here; the curve's own finiteness check then reports
        # them as one error, so numpy's warnings would only repeat it.
        with np.errstate(over="ignore", invalid="ignore"):
            d = (w[None, :] / w[:, None]) / diff
            np.fill_diagonal(d, 0.0)
            np.fill_diagonal(d, -d.sum(axis=1))
            y = np.array(values, dtype=float)
            dy = d @ y
        self._x = x
        self._w = w
        self._y = (y, dy, d @ dy)
        for a in (self._x, self._w, *self._y):
            a.setflags(write=False)
        # Pure-Python copies for the scalar path.
        self._nodes = list(
            zip(x.tolist(), w.tolist(), y.tolist(), dy.tolist(), self._y[2].tolist(), strict=True)
        )

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Position, velocity and acceleration at one time (pure Python floats)."""
        num0 = num1 = num2 = den = 0.0
        for xj, wj, y0, y1, y2 in self._nodes:
            dt = t - xj
            if dt == 0.0:
                return y0, y1, y2
            q = wj / dt
            num0 += q * y0
            num1 += q * y1
            num2 += q * y2
            den += q
        return num0 / den, num1 / den, num2 / den

    def __call__(self, times: NDArray[np.float64], derivative: int = 0) -> NDArray[np.float64]:
        """Evaluate a 1-D array of times; ``derivative`` is 0, 1 or 2."""
        y = self._y[derivative]
        dt = times[:, None] - self._x[None, :]
        exact = dt == 0.0
        dt[exact] = 1.0  # placeholder; rows with an exact node are overwritten below
        q = self._w / dt
        out = (q @ y) / q.sum(axis=1)
        hit_row, hit_node = np.nonzero(exact)
        out[hit_row] = y[hit_node]
        result: np.ndarray = out
        return result
