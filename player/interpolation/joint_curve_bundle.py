"""Many joint curves evaluated together on shared times: the fast way to pre-sample a whole trajectory."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from player.errors import InputError
from player.interpolation.joint_curve import JointCurve
from player.interpolation.piecewise_cubic import PiecewiseCubic

__all__ = ["JointCurveBundle"]


class JointCurveBundle:
    """Several :class:`~player.interpolation.joint_curve.JointCurve` objects evaluated as the columns of one array.

    The piecewise curves are re-expressed on the union of their key times (an exact Taylor shift of each
    cubic, see :meth:`PiecewiseCubic.rebased`) and packed into one coefficient table of shape
    (rows, 4, joints), so one batch call finds each sample's segment once for all joints and evaluates
    all of them with one small matrix product per segment. Polynomial curves, which have no piecewise
    table, are evaluated on their own and written into their column.

    Args:
        curves: The curves, in column order; at least one.

    Attributes:
        curves: The curves as given.
    """

    def __init__(self, curves: Sequence[JointCurve]) -> None:
        self.curves = tuple(curves)
        if not self.curves:
            raise InputError("no curves; expected at least one JointCurve", field="curves")
        self._piecewise = [i for i, c in enumerate(self.curves) if c.piecewise is not None]
        self._polynomial = [i for i, c in enumerate(self.curves) if c.piecewise is None]
        self._table: PiecewiseCubic | None = None
        if self._piecewise:
            tables = [self.curves[i].piecewise for i in self._piecewise]
            breaks = np.unique(np.concatenate([t.breaks for t in tables if t is not None]))
            self._table = PiecewiseCubic.stacked([t.rebased(breaks) for t in tables if t is not None])
        self._all_piecewise = not self._polynomial

    def __len__(self) -> int:
        return len(self.curves)

    def positions(self, t: float) -> list[float]:
        """Every curve's value at time t (s) on the scalar per-tick path."""
        return [c.position(t) for c in self.curves]

    def __call__(self, times: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """Evaluate every curve at an array of times.

        Args:
            times: Times, s, any shape (sorted 1-D times take the fastest path).
            derivative: 0 (position), 1 (velocity) or 2 (acceleration).

        Returns:
            Shape ``times.shape + (len(curves),)``, column j from ``curves[j]``.
        """
        if self._all_piecewise and self._table is not None:
            return self._table(times, derivative)
        t = np.asarray(times, dtype=float)
        out = np.empty((*t.shape, len(self.curves)))
        if self._table is not None:
            out[..., self._piecewise] = self._table(t, derivative)
        for i in self._polynomial:
            out[..., i] = self.curves[i](t, derivative)
        return out
