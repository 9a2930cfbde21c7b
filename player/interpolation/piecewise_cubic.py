"""A packed table of cubics for the batch path: evaluate one or many joints over an array of times.

Rows are the time intervals between break points plus the two holds outside them; row ``r`` covers
``breaks[r-1] <= t < breaks[r]`` (row 0 is everything before ``breaks[0]``, the last row everything from
``breaks[-1]`` on), and holds a cubic in local time ``u = t - origins[r]`` with ascending coefficients
``coefficients[r] = [c0, c1, c2, c3]`` for each column (joint). The hold rows have only ``c0``.

Why this is fast: for sorted times (the normal case when pre-sampling a trajectory) the row of every sample is
found with one ``searchsorted`` of the few break points into the times, and each row's block of samples is a
single BLAS product ``[1, u, u^2, u^3] @ C_r`` written straight into the output. That avoids the per-sample
gather of coefficients that makes plain numpy 3-7x slower than scipy's compiled PPoly
(``tests/benchmarks/interpolation.py`` compares the two). Unsorted times are grouped by row, chunk by chunk, with a stable radix
sort of the (small) row numbers, evaluated the same way and gathered back into place.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from player.errors import InputError

__all__ = ["PiecewiseCubic"]

_MAX_LOOKUP_CELLS = 1 << 16
_UNSORTED_CHUNK = 16384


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
                f"expected {n} breaks, {n + 1} origins and ({n + 1}, 4, columns) coefficients, "
                f"found origins {self.origins.shape} and coefficients {coefs.shape}",
                field="coefficients",
            )
        d1 = _derivative_coefficients(coefs)
        self._levels = (coefs, d1, _derivative_coefficients(d1))
        for array in (self.breaks, self.origins, *self._levels):
            array.setflags(write=False)
        self._lows = np.concatenate([[-np.inf], self.breaks])
        self._highs = np.concatenate([self.breaks, [np.inf]])
        self._lookup = self._row_lookup_table()

    def _row_lookup_table(self) -> tuple[NDArray[np.intp], float] | None:
        """A uniform grid over the breaks giving each cell's row, for unsorted times (searchsorted is slow there).

        Cells are at most half the smallest gap wide, so a cell holds at most one break and the row read from it
        (even off by one cell from rounding) is within one of the right row; two comparisons then fix it.
        Returns ``None`` (use searchsorted) when that would need too many cells.
        """
        if self.breaks.shape[0] < 2:
            return None
        span = float(self.breaks[-1] - self.breaks[0])
        ratio = 2.0 * span / float(np.min(np.diff(self.breaks)))  # inf for gaps near 1e-320 s
        if not ratio < _MAX_LOOKUP_CELLS:
            return None
        cells = int(np.ceil(ratio)) + 1
        starts = self.breaks[0] + np.arange(cells) * (span / cells)
        return np.searchsorted(self.breaks, starts, side="right"), cells / span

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
            raise InputError(f"expected 0, 1 or 2, found {derivative!r}", field="derivative")
        t_in = np.asarray(times, dtype=float)
        t = t_in.ravel()
        coefs = self._levels[derivative]
        m = t.shape[0]
        out = np.empty((m, coefs.shape[2]))
        if m == 0:
            return out.reshape((*t_in.shape, coefs.shape[2]))
        if m == 1 or bool(np.all(t[1:] >= t[:-1])):  # False with any NaN
            bounds = [0, *np.searchsorted(t, self.breaks, side="left").tolist(), m]
            self._blocks(t, bounds, coefs, out, np.empty((coefs.shape[1], m)))
        else:
            self._unsorted(t, coefs, out)
        return out.reshape((*t_in.shape, coefs.shape[2]))

    def _blocks(
        self,
        t: NDArray[np.float64],
        bounds: list[int],
        coefs: NDArray[np.float64],
        out: NDArray[np.float64],
        basis: NDArray[np.float64],
    ) -> None:
        """Sorted times; samples bounds[r]:bounds[r+1] lie in row r. ``basis`` is scratch, (degree + 1, len(t))."""
        k = coefs.shape[1]
        last = len(bounds) - 2
        basis[0] = 1.0  # row j holds u**j, written in place one block at a time
        origins = self.origins.tolist()
        for r in range(last + 1):
            a, b = bounds[r], bounds[r + 1]
            if a == b:
                continue
            if r == 0 or r == last:  # holds: constant (also for t = +-inf)
                out[a:b] = coefs[r, 0]
                continue
            if k > 1:
                u = basis[1, a:b]
                np.subtract(t[a:b], origins[r], out=u)
                for j in range(2, k):
                    np.multiply(basis[j - 1, a:b], u, out=basis[j, a:b])
            np.matmul(basis[:, a:b].T, coefs[r], out=out[a:b])

    def _unsorted(self, t: NDArray[np.float64], coefs: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """Any order: chunk by chunk, group by row, evaluate like sorted times, gather back into place.

        The grouping is a stable radix sort of the (small) row numbers.

        Chunks keep the scratch buffers small and reused: whole-array temporaries cost more in page faults
        than the arithmetic (measured on the project's 2-core VMs).
        """
        rows = self.origins.shape[0]
        row_type = np.int16 if rows < 2**15 else np.intp
        size = min(_UNSORTED_CHUNK, t.shape[0])
        grouped = np.empty((size, coefs.shape[2]))
        basis = np.empty((coefs.shape[1], size))
        position = np.empty(size, dtype=np.intp)
        counting = np.arange(size)
        for start in range(0, t.shape[0], size):
            chunk = t[start : start + size]
            n = chunk.shape[0]
            row = self._rows_of(chunk).astype(row_type)
            order = np.argsort(row, kind="stable")
            bounds = [0, *np.cumsum(np.bincount(row, minlength=rows)).tolist()]
            self._blocks(chunk[order], bounds, coefs, grouped[:n], basis[:, :n])
            position[order] = counting[:n]  # where each sample went; gathering back beats scattering
            np.take(grouped[:n], position[:n], axis=0, out=out[start : start + n])
        nan = np.isnan(t)
        if nan.any():
            out[nan] = np.nan

    def _rows_of(self, t: NDArray[np.float64]) -> NDArray[np.intp]:
        """Row of each time, any order (NaN gets some valid row; the caller overwrites it)."""
        if self._lookup is None:
            return np.searchsorted(self.breaks, t, side="right")
        table, scale = self._lookup
        x = (t - self.breaks[0]) * scale
        np.fmax(x, 0.0, out=x)  # fmax/fmin also map NaN into range
        np.fmin(x, table.shape[0] - 1, out=x)
        row = table[x.astype(np.intp)]
        row -= t < self._lows[row]
        row += t >= self._highs[row]
        result: np.ndarray = row
        return result
