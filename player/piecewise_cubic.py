"""A packed table of cubics for the batch path: evaluate one or many joints over an array of times.

Rows are the time intervals between break points plus the two holds outside them; row ``r`` covers
``breaks[r-1] <= t < breaks[r]`` (row 0 is everything before ``breaks[0]``, the last row everything from
``breaks[-1]`` on), and holds a cubic in local time ``u = t - origins[r]`` with ascending coefficients
``coefficients[r] = [c0, c1, c2, c3]`` for each column (joint). The hold rows have only ``c0``.

Why this is fast: for sorted times (the normal case when pre-sampling a trajectory) the row of every sample is
found with one ``searchsorted`` of the few break points into the times, and each row's block of samples is a
single BLAS product ``[1, u, u^2, u^3] @ C_r`` written straight into the output. That avoids the per-sample
gather of coefficients that makes plain numpy 3-7x slower than scipy's compiled PPoly
(``reference/interpolation.md`` §2.3). Unsorted times fall back to a per-sample gather and Horner.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from player.errors import InputError

__all__ = ["PiecewiseCubic"]


def _derivative_coefficients(coefficients: NDArray[np.float64]) -> NDArray[np.float64]:
    """Ascending coefficients (rows, k, cols) -> those of the time derivative (rows, k-1, cols)."""
    powers = np.arange(1, coefficients.shape[1], dtype=float)[None, :, None]
    return np.ascontiguousarray(coefficients[:, 1:] * powers)


class PiecewiseCubic:
    """Cubic pieces between break points with constant holds outside, for many columns at once.

    Args:
        breaks: Strictly increasing break times, shape (n,), n >= 1.
        origins: Local-time origin of each row, shape (n + 1,).
        coefficients: Ascending local-time coefficients, shape (n + 1, 4, columns).
    """

    def __init__(self, breaks: ArrayLike, origins: ArrayLike, coefficients: ArrayLike) -> None:
        self.breaks = np.array(breaks, dtype=float)
        self.origins = np.array(origins, dtype=float)
        coefs = np.array(coefficients, dtype=float)
        if coefs.ndim == 2:
            coefs = coefs[:, :, None]
        n = self.breaks.shape[0]
        if self.origins.shape != (n + 1,) or coefs.shape[:2] != (n + 1, 4):
            raise InputError(
                f"expected {n} breaks, {n + 1} origins and ({n + 1}, 4, columns) coefficients; "
                f"got origins {self.origins.shape} and coefficients {coefs.shape}",
                field="coefficients",
            )
        d1 = _derivative_coefficients(coefs)
        self._levels = (coefs, d1, _derivative_coefficients(d1))
        for array in (self.breaks, self.origins, *self._levels):
            array.setflags(write=False)

    @property
    def columns(self) -> int:
        """Number of columns (joints) evaluated together."""
        return int(self._levels[0].shape[2])

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """The position coefficients, shape (n + 1, 4, columns), read-only."""
        return self._levels[0]

    def rebased(self, breaks: ArrayLike) -> PiecewiseCubic:
        """The same function on a finer set of break points (a superset of these).

        Each new row takes the piece that contains its start and re-expands it about the new origin
        (an exact Taylor shift of the cubic), so the result evaluates to the same values.

        Args:
            breaks: Strictly increasing times that include every current break point.

        Returns:
            A table with ``len(breaks) + 1`` rows.
        """
        new_breaks = np.array(breaks, dtype=float)
        row = np.empty(new_breaks.shape[0] + 1, dtype=np.intp)
        row[0] = 0
        row[1:] = np.searchsorted(self.breaks, new_breaks, side="right")
        origins = np.empty(row.shape[0])
        origins[0] = new_breaks[0]
        origins[1:] = new_breaks
        c = self._levels[0][row]
        d = (origins - self.origins[row])[:, None]
        c0, c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        shifted = np.stack(
            [c0 + d * (c1 + d * (c2 + d * c3)), c1 + d * (2.0 * c2 + 3.0 * d * c3), c2 + 3.0 * d * c3, c3],
            axis=1,
        )
        # Hold rows are constants: keep them exact rather than shifted by a possibly large d.
        shifted[row == 0] = c[row == 0]
        last = self.origins.shape[0] - 1
        shifted[row == last] = c[row == last]
        return PiecewiseCubic(new_breaks, origins, shifted)

    @staticmethod
    def stacked(tables: list[PiecewiseCubic]) -> PiecewiseCubic:
        """Tables on identical break points, side by side as one table (columns concatenated).

        Args:
            tables: Tables sharing ``breaks`` and ``origins``.

        Returns:
            One table with all their columns.
        """
        return PiecewiseCubic(
            tables[0].breaks, tables[0].origins, np.concatenate([t.coefficients for t in tables], axis=2)
        )

    def __call__(self, times: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """Evaluate at an array of times.

        Args:
            times: Times, s, any shape.
            derivative: 0 (position), 1 (velocity) or 2 (acceleration).

        Returns:
            Shape ``times.shape + (columns,)``. Holds give 0 velocity and acceleration; NaN times give NaN.
        """
        if derivative not in (0, 1, 2):
            raise InputError(f"derivative must be 0, 1 or 2, got {derivative!r}", field="derivative")
        t_in = np.asarray(times, dtype=float)
        t = t_in.ravel()
        coefs = self._levels[derivative]
        m = t.shape[0]
        out = np.empty((m, coefs.shape[2]))
        if m == 0:
            return out.reshape((*t_in.shape, coefs.shape[2]))
        if np.isfinite(t[0]) and np.isfinite(t[-1]) and (m == 1 or bool(np.all(t[1:] >= t[:-1]))):
            self._sorted(t, coefs, out)
        else:
            self._gathered(t, coefs, out)
        return out.reshape((*t_in.shape, coefs.shape[2]))

    def _sorted(self, t: NDArray[np.float64], coefs: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        m = t.shape[0]
        k = coefs.shape[1]
        bounds = [0, *np.searchsorted(t, self.breaks, side="left").tolist(), m]
        basis = np.empty((k, m))  # row j holds u**j; written in place, one block per row
        basis[0] = 1.0
        origins = self.origins.tolist()
        for r in range(len(bounds) - 1):
            a, b = bounds[r], bounds[r + 1]
            if a == b:
                continue
            if k > 1:
                u = basis[1, a:b]
                np.subtract(t[a:b], origins[r], out=u)
                for j in range(2, k):
                    np.multiply(basis[j - 1, a:b], u, out=basis[j, a:b])
            np.matmul(basis[:, a:b].T, coefs[r], out=out[a:b])

    def _gathered(self, t: NDArray[np.float64], coefs: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        row = np.searchsorted(self.breaks, t, side="right")
        u = t - self.origins[row]
        u[np.isinf(u)] = 0.0  # +-inf lies in a hold row, where only c0 counts
        c = coefs[row]
        out[:] = c[:, -1]
        for j in range(coefs.shape[1] - 2, -1, -1):
            out *= u[:, None]
            out += c[:, j]
