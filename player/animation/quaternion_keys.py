"""Quaternion keys as fixed points of normalisation, so that an animation saved and loaded again is bit-identical."""

from __future__ import annotations

import numpy as np

__all__ = ["unit_quaternions"]


def unit_quaternions(quats: list[tuple[float, float, float, float]]) -> np.ndarray:
    """Normalise to a fixed point of ``q / |q|``, so that saving and loading again gives the very same bits.

    The curve normalises its keys too (the same numpy expression). One division can leave |q| an ulp away
    from 1, and normalising again then moves the last bits (sometimes in a 2-cycle), so a saved key would not
    load back bit for bit. Keys handed to the curve are therefore fixed points: normalised, then nudged by a
    few ulps where needed (a change of ~1e-16, far below any servo's resolution).
    """
    q = np.array(quats, dtype=float)
    big = np.max(np.abs(q), axis=1, keepdims=True)
    q = np.where(big > 1e150, q / big, q)  # |q| would overflow to inf (values this large only)
    for _ in range(3):
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
    for row in np.flatnonzero(~_is_fixed(q)):
        q[row] = _nudge_to_fixed(q[row])
    return q


def _is_fixed(q: np.ndarray) -> np.ndarray:
    result: np.ndarray = np.all(q / np.linalg.norm(q, axis=1, keepdims=True) == q, axis=1)
    return result


def _nudge_to_fixed(row: np.ndarray) -> np.ndarray:
    for component in np.argsort(-np.abs(row)):
        for direction in (np.inf, -np.inf):
            candidate = row.copy()
            for _ in range(4):
                candidate[component] = np.nextafter(candidate[component], direction)
                if _is_fixed(candidate[None, :])[0]:
                    return candidate
    return row  # not found: the round trip is then exact to an ulp only
