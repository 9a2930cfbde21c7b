"""The 1€ filter (Casiez, Roussel and Vogel, CHI 2012): an adaptive low-pass for noisy live input.

A first-order low-pass whose cutoff rises with speed: ``f_c = min_cutoff + beta * |dx/dt|``. Slow movements
are smoothed hard (little jitter), fast ones barely (little lag). The derivative is itself low-passed at
``d_cutoff``.

One detail matters for matching the published reference data (``groundTruth.csv`` of the authors'
implementations): the derivative is taken against the **previous filtered value**, not the previous raw sample
(which is off by up to 0.076 on that data).
"""

from __future__ import annotations

import math


def smoothing_factor(dt: float, cutoff_hz: float) -> float:
    """The exponential smoothing factor alpha of a first-order low-pass at ``cutoff_hz`` sampled every ``dt``.

    alpha = 1 / (1 + tau / dt) with tau = 1 / (2 pi f_c) (eq. 2 of the paper).
    """
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt)


class OneEuroFilter:
    """A 1€ filter on one scalar signal.

    Args:
        min_cutoff: Cutoff at rest (Hz); lower means less jitter and more lag when slow.
        beta: Speed coefficient (Hz per unit/s of the signal); higher means less lag when fast.
        d_cutoff: Cutoff of the derivative's own low-pass (Hz).
    """

    def __init__(self, min_cutoff: float = 1.0, beta: float = 0.0, d_cutoff: float = 1.0) -> None:
        if not (min_cutoff > 0 and d_cutoff > 0 and beta >= 0):
            raise ValueError(
                f"expected min_cutoff > 0, d_cutoff > 0 and beta >= 0, found {min_cutoff}, {d_cutoff} and {beta}"
            )
        self.min_cutoff = min_cutoff
        self.beta = beta
        self.d_cutoff = d_cutoff
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next sample passes unchanged."""
        self._t: float | None = None
        self._x = 0.0
        self._dx = 0.0

    @property
    def value(self) -> float | None:
        """The last filtered value, or None before the first sample."""
        return None if self._t is None else self._x

    def __call__(self, t: float, x: float) -> float:
        """Filter sample ``x`` taken at time ``t`` (s); returns the filtered value.

        A sample at the same time as the previous one (or earlier) leaves the state unchanged.
        """
        if self._t is None:
            self._t, self._x, self._dx = t, x, 0.0
            return x
        dt = t - self._t
        if not dt > 0:
            return self._x
        dx = (x - self._x) / dt  # against the previous *filtered* value, as the reference implementation
        a_d = smoothing_factor(dt, self.d_cutoff)
        self._dx = a_d * dx + (1.0 - a_d) * self._dx
        cutoff = self.min_cutoff + self.beta * abs(self._dx)
        a = smoothing_factor(dt, cutoff)
        self._x = a * x + (1.0 - a) * self._x
        self._t = t
        return self._x
