"""Tangent rules for the joint Hermite: the slope (value units per second) the curve has at each key.

Every rule returns two lists, ``(slopes_in, slopes_out)``: the slope arriving at key k and the slope leaving it.
Only Kochanek-Bartels with non-zero continuity makes them differ (a deliberate kink); for the other rules they
are the same list. Notation: ``h[k] = t[k+1] - t[k]`` and
``delta[k] = (y[k+1] - y[k]) / h[k]`` (the secant slope of segment k).

The rules are pure Python on a handful of keys: they run once, when a curve is built.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "TANGENT_RULES",
    "cardinal_tangents",
    "catmull_rom_tangents",
    "kochanek_bartels_tangents",
    "monotone_tangents",
    "rule_tangents",
    "zero_tangents",
]

#: Valid names of the ``tangents`` rule of a Hermite track (``explicit`` takes the slopes from the keys).
TANGENT_RULES = ("monotone", "catmull-rom", "cardinal", "kochanek-bartels", "zero", "explicit")

Slopes = tuple[list[float], list[float]]


def _secants(times: Sequence[float], values: Sequence[float]) -> tuple[list[float], list[float]]:
    h = [times[k + 1] - times[k] for k in range(len(times) - 1)]
    delta = [(values[k + 1] - values[k]) / h[k] for k in range(len(h))]
    return h, delta


def _sign(x: float) -> int:
    return (x > 0) - (x < 0)


def _pchip_end(h0: float, h1: float, d0: float, d1: float) -> float:
    # scipy.interpolate.PchipInterpolator._edge_case (Moler, "Numerical Computing with MATLAB", pchiptx.m):
    # a one-sided three-point estimate, zeroed if it points against the end secant and limited to 3x it
    # where the data turns.
    d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    if _sign(d) != _sign(d0):
        return 0.0
    if _sign(d0) != _sign(d1) and abs(d) > 3.0 * abs(d0):
        return 3.0 * d0
    return d


def monotone_tangents(times: Sequence[float], values: Sequence[float]) -> Slopes:
    """Fritsch-Butland (1984) shape-preserving slopes, identical to ``scipy.interpolate.PchipInterpolator``.

    Interior keys get the weighted harmonic mean of the two adjacent secants, or 0 where the data turns or is
    flat, so the curve never overshoots the key values; the ends use scipy's three-point rule. Two keys give a
    straight line.

    Args:
        times: Strictly increasing key times, s.
        values: Key values.

    Returns:
        ``(slopes_in, slopes_out)``, equal lists.
    """
    n = len(times)
    if n < 2:
        return [0.0] * n, [0.0] * n
    h, delta = _secants(times, values)
    if n == 2:
        return [delta[0]] * 2, [delta[0]] * 2
    m = [0.0] * n
    for k in range(1, n - 1):
        d_prev, d_next = delta[k - 1], delta[k]
        if d_prev == 0.0 or d_next == 0.0 or _sign(d_prev) != _sign(d_next):
            continue
        # (w1 + w2) / m_k = w1 / delta[k-1] + w2 / delta[k], same operation order as scipy's _find_derivatives.
        w1 = 2.0 * h[k] + h[k - 1]
        w2 = h[k] + 2.0 * h[k - 1]
        m[k] = 1.0 / ((w1 / d_prev + w2 / d_next) / (w1 + w2))
    m[0] = _pchip_end(h[0], h[1], delta[0], delta[1])
    m[-1] = _pchip_end(h[-1], h[-2], delta[-1], delta[-2])
    return m, list(m)


def cardinal_tangents(times: Sequence[float], values: Sequence[float], tension: Sequence[float]) -> Slopes:
    """Cardinal slopes: ``(1 - c_k)`` times the chord Catmull-Rom slope, ends included.

    Interior: ``(1 - c_k) (y[k+1] - y[k-1]) / (t[k+1] - t[k-1])``; ends: ``(1 - c_k)`` times the one-sided secant.
    ``c = 0`` is Catmull-Rom, ``c = 1`` stops at every key.

    Args:
        times: Strictly increasing key times, s.
        values: Key values.
        tension: Tension ``c_k`` of each key.

    Returns:
        ``(slopes_in, slopes_out)``, equal lists.
    """
    n = len(times)
    if n < 2:
        return [0.0] * n, [0.0] * n
    _, delta = _secants(times, values)
    m = [delta[0]] + [
        (values[k + 1] - values[k - 1]) / (times[k + 1] - times[k - 1]) for k in range(1, n - 1)
    ]
    m.append(delta[-1])
    m = [(1.0 - c) * mk for c, mk in zip(tension, m, strict=True)]
    return m, list(m)


def catmull_rom_tangents(times: Sequence[float], values: Sequence[float]) -> Slopes:
    """Chord Catmull-Rom slopes ``(y[k+1] - y[k-1]) / (t[k+1] - t[k-1])``; the ends use the one-sided secant.

    Args:
        times: Strictly increasing key times, s.
        values: Key values.

    Returns:
        ``(slopes_in, slopes_out)``, equal lists.
    """
    return cardinal_tangents(times, values, [0.0] * len(times))


def kochanek_bartels_tangents(
    times: Sequence[float],
    values: Sequence[float],
    tension: Sequence[float],
    continuity: Sequence[float],
    bias: Sequence[float],
) -> Slopes:
    """Kochanek-Bartels (TCB) slopes with the non-uniform timing adjustment.

    Kochanek & Bartels, "Interpolating splines with local tension, continuity, and bias control", SIGGRAPH
    1984, with their adjustment for non-uniform key spacing. With
    ``a = p[k] - p[k-1]`` and ``b = p[k+1] - p[k]`` (per-segment parameter units)::

        DS_k = (1-T)(1+B)(1-C)/2 a + (1-T)(1-B)(1+C)/2 b     (arriving)
        DD_k = (1-T)(1+B)(1+C)/2 a + (1-T)(1-B)(1-C)/2 b     (leaving)

    The timing adjustment scales DS by ``2 h[k-1] / (h[k-1] + h[k])`` and DD by ``2 h[k] / (h[k-1] + h[k])``;
    as time derivatives that is ``m_in = 2 DS / (h[k-1] + h[k])`` and ``m_out = 2 DD / (h[k-1] + h[k])``.
    T = B = C = 0 gives the chord Catmull-Rom. The end keys use the one-sided secant scaled by ``(1 - T)``.

    Args:
        times: Strictly increasing key times, s.
        values: Key values.
        tension: T of each key.
        continuity: C of each key.
        bias: B of each key.

    Returns:
        ``(slopes_in, slopes_out)``; they differ where C != 0.
    """
    n = len(times)
    if n < 2:
        return [0.0] * n, [0.0] * n
    h, delta = _secants(times, values)
    m_in = [0.0] * n
    m_out = [0.0] * n
    m_in[0] = m_out[0] = (1.0 - tension[0]) * delta[0]
    m_in[-1] = m_out[-1] = (1.0 - tension[-1]) * delta[-1]
    for k in range(1, n - 1):
        t, c, b = tension[k], continuity[k], bias[k]
        a_prev = values[k] - values[k - 1]
        a_next = values[k + 1] - values[k]
        ds = (1 - t) * (1 + b) * (1 - c) / 2 * a_prev + (1 - t) * (1 - b) * (1 + c) / 2 * a_next
        dd = (1 - t) * (1 + b) * (1 + c) / 2 * a_prev + (1 - t) * (1 - b) * (1 - c) / 2 * a_next
        span = h[k - 1] + h[k]
        m_in[k] = 2.0 * ds / span
        m_out[k] = 2.0 * dd / span
    return m_in, m_out


def zero_tangents(times: Sequence[float]) -> Slopes:
    """Zero slope at every key: ease in and out of each key (the robot stops there).

    Args:
        times: Key times, s.

    Returns:
        ``(slopes_in, slopes_out)``, all zero.
    """
    return [0.0] * len(times), [0.0] * len(times)


def rule_tangents(
    rule: str,
    times: Sequence[float],
    values: Sequence[float],
    tension: Sequence[float],
    continuity: Sequence[float],
    bias: Sequence[float],
) -> Slopes:
    """The slopes of a named rule (one of :data:`TANGENT_RULES`).

    ``explicit`` returns zeros here: its slopes come from the keys, which the caller applies on top.

    Args:
        rule: The rule name, already validated.
        times: Strictly increasing key times, s.
        values: Key values.
        tension: Per-key tension (cardinal and Kochanek-Bartels).
        continuity: Per-key continuity (Kochanek-Bartels).
        bias: Per-key bias (Kochanek-Bartels).

    Returns:
        ``(slopes_in, slopes_out)``.
    """
    if rule == "monotone":
        return monotone_tangents(times, values)
    if rule == "catmull-rom":
        return catmull_rom_tangents(times, values)
    if rule == "cardinal":
        return cardinal_tangents(times, values, tension)
    if rule == "kochanek-bartels":
        return kochanek_bartels_tangents(times, values, tension, continuity, bias)
    return zero_tangents(times)
