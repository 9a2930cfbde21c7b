"""Keyframe reduction: turn a continuous take into the few keys an animator can edit.

The recipe, per joint:

1. **Filter** the raw samples with a zero-phase Savitzky-Golay smoother (quadratic fit over a short centred
   window, :func:`smooth`), so that keys do not pick up sensor noise and quantisation.
2. **Insert keys greedily**: start from the first and last sample; evaluate the curve the take is saved as (a
   :class:`~player.interpolation.JointCurve` with the default monotone tangents, :func:`curve_values`) at every
   sample time;
   while the worst deviation from the **raw** samples exceeds ``tolerance``, add a key at the worst sample (value
   from the filtered signal; if the worst sample is already a key, its value becomes the raw sample). This always
   terminates: at worst every sample is a key holding its raw value.
3. **Prune**: try removing each interior key in turn and keep the removal when the curve still stays within
   ``tolerance``; greedy insertion sometimes leaves keys that later insertions made redundant.
4. **Keep within the rate limits** (when given): a curve through few keys can bend harder between them than
   the take did. The saved curve is sampled as the pre-flight samples it (at the control rate, velocity and
   acceleration by finite differences over one tick); wherever it goes past the joint's limits, the samples
   around the offending ticks become keys holding their exact (unrounded) values, until it is within the limits
   or every sample there is such a key. Where
   the take's samples are the ticks (a puppet pass records its commands at their tick times), the curve through
   every sample is the take itself, so a take that obeyed the limits is accepted by ``player play``.

Keys are chosen **per joint** (each joint gets its own key times): a joint that rests needs two keys while a busy
one needs many, so this keeps far fewer keys than shared key times would. The tolerance is measured against the
raw samples, never against the filtered ones, so the promise "the replayed curve stays within ``tolerance`` of
what you did" holds for the file as written. Key times and values are rounded to ``decimals`` (default 4) during
the search, so the verified curve is exactly the one in the file; deviations are measured at the samples' own
(unrounded) times. Values are in whatever unit the caller uses
(``player teach`` passes degrees, the file's units) and ``tolerance`` is in the same unit.

Cost: each insertion or removal re-evaluates only the samples near the changed key (monotone tangents are local:
a key moves the tangents of at most two neighbours each side), so a 60 s take at 100 Hz with 6 joints reduces in
well under a second.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from player.interpolation.tangents import monotone_tangents

FloatArray = NDArray[np.float64]

#: Default filter window (samples, odd) and polynomial order of :func:`smooth`.
SMOOTH_WINDOW = 7
SMOOTH_ORDER = 2
#: The share of a limit the saved curve may use: room for key rounding and for sampling at other phases.
RATE_MARGIN = 0.98
#: The control rate (Hz) at which the saved curve's rates are checked unless told otherwise (play's default).
CHECK_RATE_HZ = 100.0


class JointReduction(NamedTuple):
    """The keys kept for one joint.

    Attributes:
        times: Key times (s), strictly increasing, read-only.
        values: Key values (caller's unit), read-only.
        worst_deviation: Largest ``|curve(t_i) - raw_i|`` over the raw samples (caller's unit).
    """

    times: FloatArray
    values: FloatArray
    worst_deviation: float


class Reduction(NamedTuple):
    """The result of :func:`reduce_take`.

    Attributes:
        joints: Per-joint keys, in input order.
        keys_kept: Total keys over all joints.
        samples: Samples used per joint (finite, strictly increasing times).
        worst_deviation: Largest deviation over all joints (caller's unit).
    """

    joints: Mapping[str, JointReduction]
    keys_kept: int
    samples: int
    worst_deviation: float


def reduce_take(
    times: ArrayLike,
    positions: Mapping[str, ArrayLike],
    tolerance: float,
    *,
    window: int = SMOOTH_WINDOW,
    decimals: int | None = 4,
    rate_limits: Mapping[str, tuple[float, float]] | None = None,
    check_rate: float = CHECK_RATE_HZ,
) -> Reduction:
    """Reduce a continuous take to the fewest monotone-Hermite keys within ``tolerance`` of the raw samples.

    Args:
        times: Sample times (s), non-decreasing; samples whose (rounded) time does not increase are dropped.
        positions: Joint name -> samples (same length as ``times``); NaN marks a failed read (skipped).
        tolerance: Largest allowed deviation from the raw samples (caller's unit), > 0.
        window: Filter window in samples (odd; 1 disables filtering).
        decimals: Round key times and values to this many decimals (None: no rounding).
        rate_limits: Joint name -> ``(velocity, acceleration)`` limits (caller's unit per s and per s^2) the
            saved curve must stay within (keys are added where it would not); a joint not named is not held.
        check_rate: The control rate (Hz) at which those limits are checked, as ``player play`` checks them
            (finite differences over one tick).

    Returns:
        The keys per joint, the number kept and the worst deviation from the raw samples.

    Raises:
        ValueError: On mismatched lengths, a non-positive tolerance, or a joint without any finite sample.
    """
    if not tolerance > 0:
        raise ValueError(f"tolerance: expected a value > 0, found {tolerance}")
    t_all = np.asarray(times, dtype=float)
    t_keys = t_all
    if decimals is not None:
        t_keys = np.round(t_all, decimals)
        if tolerance <= 10.0**-decimals:
            raise ValueError(
                f"tolerance: expected a value above the rounding step 1e-{decimals}, found {tolerance}"
            )
    joints: dict[str, JointReduction] = {}
    used = 0
    for name, column in positions.items():
        y_all = np.asarray(column, dtype=float)
        if y_all.shape != t_all.shape:
            raise ValueError(f"joint {name!r}: {y_all.shape[0]} samples for {t_all.shape[0]} times")
        keep = _usable(t_keys, y_all)
        t, y = t_all[keep], y_all[keep]
        if t.size == 0:
            raise ValueError(f"joint {name!r} has no finite sample")
        limits = None if rate_limits is None else rate_limits.get(name)
        joints[name] = reduce_joint(
            t, y, tolerance, window=window, decimals=decimals, rate_limits=limits, check_rate=check_rate
        )
        used = max(used, t.size)
    return Reduction(
        joints=joints,
        keys_kept=sum(j.times.size for j in joints.values()),
        samples=used,
        worst_deviation=max((j.worst_deviation for j in joints.values()), default=0.0),
    )


def reduce_joint(
    t: FloatArray,
    raw: FloatArray,
    tolerance: float,
    *,
    window: int = SMOOTH_WINDOW,
    decimals: int | None = 4,
    rate_limits: tuple[float, float] | None = None,
    check_rate: float = CHECK_RATE_HZ,
) -> JointReduction:
    """Reduce one joint's samples (finite ``raw``, ``t`` strictly increasing also once rounded); see :func:`reduce_take`.

    Keys sit at sample times rounded to ``decimals``; deviations are measured at the samples' own times.
    ``rate_limits`` is ``(velocity, acceleration)`` in the caller's unit per s and per s^2 (step 4), checked as the
    pre-flight does at ``check_rate`` (Hz).
    """
    n = t.size

    def rounded(v: FloatArray) -> FloatArray:
        return np.round(v, decimals) if decimals is not None else v

    tk = rounded(t)  # key times
    if n > 1 and not np.all(np.diff(tk) > 0):
        raise ValueError(
            "expected sample times strictly increasing after rounding to `decimals`, found times that do not increase"
        )
    if n == 1:
        value = rounded(raw.copy())
        return _frozen(tk.copy(), value, float(abs(value[0] - raw[0])))
    candidate = rounded(smooth(raw, window, times=t))  # key values come from the filtered signal
    raw_key = rounded(raw)
    is_key = np.zeros(n, dtype=bool)
    is_key[[0, -1]] = True
    value = candidate.copy()  # value[i] is the key value used if sample i is a key
    _insert_until_within(t, tk, raw, raw_key, is_key, value, tolerance)
    error = np.abs(curve_values(tk[is_key], value[is_key], t) - raw)
    _prune(t, tk, raw, is_key, value, error, tolerance)
    # Keys added for the rates move their neighbours' tangents: insert again for the tolerance, until both hold.
    while rate_limits is not None and _add_rate_keys(t, tk, raw, is_key, value, *rate_limits, check_rate):
        _insert_until_within(t, tk, raw, raw_key, is_key, value, tolerance)
    keys = np.flatnonzero(is_key)
    worst_deviation = float(np.max(np.abs(curve_values(tk[keys], value[keys], t) - raw)))
    return _frozen(tk[keys].copy(), value[keys].copy(), worst_deviation)


def _insert_until_within(
    t: FloatArray,
    tk: FloatArray,
    raw: FloatArray,
    raw_key: FloatArray,
    is_key: NDArray[np.bool_],
    value: FloatArray,
    tolerance: float,
) -> None:
    """Step 2: add a key at the worst sample until every sample is within ``tolerance`` (or holds its raw value)."""
    error = np.abs(curve_values(tk[is_key], value[is_key], t) - raw)
    while True:
        worst = int(np.argmax(error))
        if error[worst] <= tolerance:
            return
        if is_key[worst]:
            if value[worst] == raw_key[worst]:  # already the raw value: nothing better here, give up on it
                error[worst] = -np.inf
                continue
            value[worst] = raw_key[worst]
        is_key[worst] = True
        _update(t, tk, raw, is_key, value, error, worst)


def smooth(
    values: ArrayLike,
    window: int = SMOOTH_WINDOW,
    order: int = SMOOTH_ORDER,
    *,
    times: ArrayLike | None = None,
) -> FloatArray:
    """Zero-phase Savitzky-Golay smoothing (numpy only), equal to ``scipy.signal.savgol_filter(mode='interp')``.

    Each interior sample becomes the value at the centre of the least-squares polynomial of degree ``order``
    over the ``window`` samples centred on it (Savitzky & Golay 1964); the first and last ``window // 2``
    samples take the value of the polynomial fitted to the first or last window. Without ``times`` uniform
    spacing is assumed. With ``times`` (the samples' measured times) each polynomial is fitted in time, so late
    ticks and samples left out (failed or stalled reads) do not bend the result; on uniform times it is the same
    filter. Signals shorter than the window are returned unchanged.
    """
    y = np.asarray(values, dtype=float)
    if window % 2 == 0 or window < 1:
        raise ValueError(f"window: expected an odd number >= 1, found {window}")
    if window == 1 or y.size < window or order >= window:
        return y.copy()
    if times is not None:
        return _smooth_in_time(y, np.asarray(times, dtype=float), window, order)
    half = window // 2
    offsets = np.arange(-half, half + 1, dtype=float)
    vandermonde = np.vander(offsets, order + 1, increasing=True)
    projector = np.linalg.pinv(vandermonde)  # rows: polynomial coefficients from the window's samples
    out = y.copy()
    # Interior: correlate with the row giving the constant term (the fitted value at the centre).
    out[half:-half] = np.convolve(y, projector[0][::-1], mode="valid")
    # Edges: evaluate the polynomial of the first / last full window at the edge samples.
    for segment, positions, target in (
        (y[:window], offsets[:half], slice(0, half)),
        (y[-window:], offsets[half + 1 :], slice(y.size - half, y.size)),
    ):
        coefficients = projector @ segment
        out[target] = np.vander(positions, order + 1, increasing=True) @ coefficients
    return out


def _smooth_in_time(y: FloatArray, t: FloatArray, window: int, order: int) -> FloatArray:
    """:func:`smooth` with each window's polynomial fitted against the samples' times (all windows at once)."""
    if t.shape != y.shape:
        raise ValueError(f"{t.size} times for {y.size} values")
    n, half = y.size, window // 2
    first = np.clip(np.arange(n) - half, 0, n - window)  # the window of sample i: centred, or the first/last
    index = first[:, None] + np.arange(window)[None, :]
    offsets = t[index] - t[:, None]  # time from sample i to each sample of its window (s)
    scale = np.maximum(np.abs(offsets).max(axis=1, keepdims=True), 1e-12)  # conditioning: offsets in [-1, 1]
    powers = (offsets / scale)[:, :, None] ** np.arange(order + 1)[None, None, :]  # (n, window, order + 1)
    normal = np.einsum("nwi,nwj->nij", powers, powers)
    rhs = np.einsum("nwi,nw->ni", powers, y[index])
    # The fitted polynomial's value at sample i's own time is its constant term.
    return np.asarray(np.linalg.solve(normal, rhs[:, :, None])[:, 0, 0], dtype=float)


def curve_values(x: FloatArray, y: FloatArray, t: FloatArray) -> FloatArray:
    """The curve a take is saved as, through keys ``(x, y)``, at times ``t`` (holding its ends outside).

    That is the animation format's default :class:`~player.interpolation.JointCurve`: cubic Hermite with the
    slopes of :func:`~player.interpolation.tangents.monotone_tangents`, the very function the curve uses, so the
    tolerance is measured on what ``player play`` will sample (a test checks the two agree). The evaluation is
    vectorised here because the search evaluates small local curves tens of thousands of times, where building
    a ``JointCurve`` each time would cost 25x more.
    """
    if x.size == 1:
        return np.full(t.shape, y[0])
    m = np.asarray(monotone_tangents(x.tolist(), y.tolist())[1])
    k = np.clip(np.searchsorted(x, t, side="right") - 1, 0, x.size - 2)
    h = x[k + 1] - x[k]
    s = np.clip((t - x[k]) / h, 0.0, 1.0)
    s2 = s * s
    s3 = s2 * s
    result: FloatArray = (
        (2.0 * s3 - 3.0 * s2 + 1.0) * y[k]
        + (s3 - 2.0 * s2 + s) * h * m[k]
        + (-2.0 * s3 + 3.0 * s2) * y[k + 1]
        + (s3 - s2) * h * m[k + 1]
    )
    return result


def _window(is_key: NDArray[np.bool_], index: int) -> tuple[int, int, NDArray[np.intp]]:
    """The sample range whose curve depends on the key at sample ``index`` (3 keys each side), and its keys.

    A monotone tangent depends on its key's two neighbours, and a segment on the tangents at its two ends, so
    the curve over keys ``p-3 .. p+3`` depends on keys ``p-4 .. p+4``; the keys returned reach two further each
    side, so every one of those is an interior key (or a true end) of the local curve and gets the same tangent
    as in the whole curve: the local curve equals the whole curve on the window.
    """
    keys = np.flatnonzero(is_key)
    position = int(np.searchsorted(keys, index))
    lo = keys[max(position - 3, 0)]
    hi = keys[min(position + 3, keys.size - 1)]
    return int(lo), int(hi) + 1, keys[max(position - 5, 0) : position + 6]


def _update(
    t: FloatArray,
    tk: FloatArray,
    raw: FloatArray,
    is_key: NDArray[np.bool_],
    value: FloatArray,
    error: FloatArray,
    index: int,
) -> None:
    """Refresh ``error`` near the key at sample ``index`` after it was added or changed."""
    lo, hi, keys = _window(is_key, index)
    error[lo:hi] = np.abs(curve_values(tk[keys], value[keys], t[lo:hi]) - raw[lo:hi])


def _prune(
    t: FloatArray,
    tk: FloatArray,
    raw: FloatArray,
    is_key: NDArray[np.bool_],
    value: FloatArray,
    error: FloatArray,
    tolerance: float,
) -> None:
    """Remove interior keys whose removal keeps every sample within ``tolerance``, left to right."""
    limit = max(tolerance, float(np.max(error)))  # never make the result worse than it already is
    for index in np.flatnonzero(is_key)[1:-1]:
        is_key[index] = False
        lo, hi, keys = _window(is_key, index)
        trial = np.abs(curve_values(tk[keys], value[keys], t[lo:hi]) - raw[lo:hi])
        if np.max(trial) <= limit:
            error[lo:hi] = trial
        else:
            is_key[index] = True


def tick_rates(x: FloatArray, y: FloatArray, rate: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The curve through keys ``(x, y)`` sampled as ``player play`` samples it, at ``k / rate`` from its first key.

    Returns:
        The tick times, the velocities and the accelerations by finite differences over one tick (the
        pre-flight's measure): velocity ``i`` spans ticks ``i, i + 1``, acceleration ``i`` ticks ``i .. i + 2``.
    """
    ticks = x[0] + np.arange(int(np.floor((x[-1] - x[0]) * rate + 1e-9)) + 1) / rate
    q = curve_values(x, y, ticks)
    v = np.diff(q) * rate
    return ticks, v, np.diff(v) * rate


def _add_rate_keys(
    t: FloatArray,
    tk: FloatArray,
    raw: FloatArray,
    is_key: NDArray[np.bool_],
    value: FloatArray,
    velocity: float,
    acceleration: float,
    rate: float,
) -> bool:
    """Step 4: where the saved curve, sampled at ``rate``, goes past the limits, make the nearby samples keys.

    Returns:
        Whether any key was added.
    """
    if not (velocity > 0.0 and acceleration > 0.0) or t.size < 3:
        return False
    added = False
    while True:
        keys = np.flatnonzero(is_key)
        ticks, v, a = tick_rates(tk[keys], value[keys], rate)
        fast = np.flatnonzero(np.abs(v) > RATE_MARGIN * velocity)
        hard = np.flatnonzero(np.abs(a) > RATE_MARGIN * acceleration)
        # The ticks each offending difference spans, and the samples on either side of each of them.
        spans = np.unique(np.concatenate([fast, fast + 1, hard, hard + 1, hard + 2]))
        if spans.size == 0:
            return added
        right = np.clip(np.searchsorted(t, ticks[spans]), 0, t.size - 1)
        left = np.clip(right - 1, 0, t.size - 1)
        near = np.unique(np.concatenate([left, right]))
        # Keys there hold the sample's exact value: rounded to `decimals`, a run of keys at the limits would
        # differ by up to 4 x half a rounding step over two ticks, an acceleration the take never had.
        new = near[~is_key[near] | (value[near] != raw[near])]
        if new.size == 0:
            return (
                added  # every sample there is an exact key: the curve is the take itself, as fast as it was
            )
        is_key[new] = True
        value[new] = raw[new]
        added = True


def _usable(t: FloatArray, y: FloatArray) -> NDArray[np.bool_]:
    """Mask of the finite samples whose (rounded) time strictly increases over every earlier kept sample."""
    keep = np.isfinite(t) & np.isfinite(y)
    index = np.flatnonzero(keep)
    if index.size:
        times = t[index]
        later = np.concatenate(([True], times[1:] > np.maximum.accumulate(times)[:-1]))
        keep[index[~later]] = False
    return keep


def _frozen(times: FloatArray, values: FloatArray, worst: float) -> JointReduction:
    times.setflags(write=False)
    values.setflags(write=False)
    return JointReduction(times, values, worst)


def keys_as_pairs(reduction: JointReduction) -> list[list[float]]:
    """The keys as ``[[t, value], ...]`` plain floats, ready for an animation document."""
    return [[float(a), float(b)] for a, b in zip(reduction.times, reduction.values, strict=True)]


__all__: Sequence[str] = (
    "JointReduction",
    "Reduction",
    "keys_as_pairs",
    "curve_values",
    "tick_rates",
    "reduce_joint",
    "reduce_take",
    "smooth",
)
