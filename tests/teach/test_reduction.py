from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.signal import savgol_filter

from player.interpolation import JointCurve, Key
from player.teach.reduction import curve_values, reduce_joint, reduce_take, smooth

ENCODER_STEP_DEG = 360.0 / 4096  # XM430 position resolution: what a real take is quantised to


def _player_curve(reduction):
    """The curve the player builds from the written keys (the player's default hermite/monotone)."""
    keys = [Key(float(t), float(v)) for t, v in zip(reduction.times, reduction.values, strict=True)]
    return JointCurve(keys, interpolation="hermite", tangents="monotone")


def _random_take(seed, seconds=20.0, rate=100.0, joints=4, noise_deg=0.05):
    """Smooth random motions (sums of sines, 0.05-0.8 Hz, tens of degrees), jittered timestamps, noise, quantised."""
    rng = np.random.default_rng(seed)
    n = int(seconds * rate)
    t = np.arange(n) / rate + rng.uniform(0, 2e-3, n)  # measured times: late by up to 2 ms
    positions = {}
    for j in range(joints):
        freqs = rng.uniform(0.05, 0.8, 3)
        amps = rng.uniform(2, 40, 3)
        phases = rng.uniform(0, 2 * np.pi, 3)
        clean = sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in zip(amps, freqs, phases, strict=True))
        noisy = clean + rng.normal(0, noise_deg, n)
        positions[f"j{j}"] = np.round(noisy / ENCODER_STEP_DEG) * ENCODER_STEP_DEG
    return t, positions


def test_the_reduction_measures_on_the_saved_curve_which_is_scipys_pchip():
    rng = np.random.default_rng(1)
    for trial in range(20):
        n = 2 + trial
        x = np.cumsum(rng.uniform(0.01, 1.0, n))
        y = rng.normal(size=n)
        if n > 4:
            y[2] = y[3]  # a flat segment
        t = np.linspace(x[0], x[-1], 777)
        oracle = PchipInterpolator(x, y)
        np.testing.assert_allclose(curve_values(x, y, t), oracle(t), rtol=0, atol=1e-12)
        saved = JointCurve([Key(float(a), float(b)) for a, b in zip(x, y, strict=True)])
        np.testing.assert_allclose(saved(t), oracle(t), rtol=0, atol=1e-12)
        inner = x[1:-1]  # at the ends the saved curve holds still (zero velocity outside the keys)
        np.testing.assert_allclose(saved(inner, derivative=1), oracle.derivative()(inner), rtol=0, atol=1e-9)


def test_the_reduction_curve_is_the_saved_joint_curve_even_on_a_local_window():
    from player.teach.reduction import _window

    rng = np.random.default_rng(7)
    x = np.round(np.cumsum(rng.uniform(0.01, 0.5, 60)), 4)
    y = np.round(rng.normal(size=60).cumsum(), 4)
    t = np.linspace(x[0] - 1, x[-1] + 1, 5000)
    saved = JointCurve([Key(float(a), float(b)) for a, b in zip(x, y, strict=True)])
    np.testing.assert_allclose(curve_values(x, y, t), saved(t), rtol=0, atol=1e-12)
    # The search evaluates only the keys near a change: there it must agree with the whole curve.
    samples = np.linspace(x[0], x[-1], 3000)
    is_key = np.isin(samples, x)
    is_key[np.searchsorted(samples, x).clip(0, samples.size - 1)] = True
    keyed = samples[is_key]
    values = np.interp(keyed, x, y)
    whole = JointCurve([Key(float(a), float(b)) for a, b in zip(keyed, values, strict=True)])(samples)
    lookup = np.full(samples.size, np.nan)
    lookup[is_key] = values
    for index in np.flatnonzero(is_key)[::7]:
        lo, hi, keys = _window(is_key, int(index))
        local = curve_values(samples[keys], lookup[keys], samples[lo:hi])
        np.testing.assert_allclose(local, whole[lo:hi], rtol=0, atol=1e-12)


def test_pchip_holds_the_ends():
    x = np.array([0.0, 1.0, 2.0])
    y = np.array([1.0, 3.0, 2.0])
    np.testing.assert_array_equal(curve_values(x, y, np.array([-5.0, 9.0])), [1.0, 2.0])


@pytest.mark.parametrize("window, order", [(7, 2), (5, 2), (9, 3), (11, 2)])
def test_smooth_matches_scipy_savgol(window, order):
    y = np.random.default_rng(2).normal(size=300).cumsum()
    np.testing.assert_allclose(
        smooth(y, window, order), savgol_filter(y, window, order, mode="interp"), atol=1e-9
    )


@pytest.mark.parametrize("window, order", [(7, 2), (9, 3)])
def test_smooth_in_time_on_uniform_times_is_savgol(window, order):
    y = np.random.default_rng(3).normal(size=200).cumsum()
    t = 5.0 + 0.01 * np.arange(y.size)
    np.testing.assert_allclose(
        smooth(y, window, order, times=t), savgol_filter(y, window, order, mode="interp"), atol=1e-9
    )


def test_smooth_in_time_keeps_a_quadratic_sampled_unevenly_where_index_smoothing_bends_it():
    """Late ticks and left-out samples make the times uneven: a fit in time is still exact, one by index is not."""
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.choice([0.01, 0.01, 0.01, 0.02, 0.013], size=300))
    quadratic = 400 * t**2 - 30 * t + 2
    np.testing.assert_allclose(smooth(quadratic, times=t), quadratic, atol=1e-8)
    assert np.abs(smooth(quadratic) - quadratic).max() > 0.01  # the index-based filter is off on uneven times


def test_smooth_is_zero_phase_and_keeps_quadratics():
    t = np.linspace(0, 1, 101)
    quadratic = 3 * t**2 - t + 2
    np.testing.assert_allclose(smooth(quadratic), quadratic, atol=1e-12)  # no lag, no bias
    short = np.array([1.0, 5.0, 2.0])
    np.testing.assert_array_equal(smooth(short), short)


@pytest.mark.parametrize("seed", range(6))
def test_random_takes_stay_within_tolerance_of_raw_samples(seed):
    t, positions = _random_take(seed)
    tolerance = 0.3
    result = reduce_take(t, positions, tolerance)
    worst = 0.0
    for name, raw in positions.items():
        joint = result.joints[name]
        assert np.all(np.diff(joint.times) > 0)
        deviation = np.abs(_player_curve(joint)(t) - raw)  # at the measured (unrounded) times
        assert deviation.max() <= tolerance + 1e-9, name
        assert joint.worst_deviation == pytest.approx(deviation.max(), abs=1e-9)
        worst = max(worst, deviation.max())
        # Far fewer keys than samples (2000 samples of smooth motion).
        assert joint.times.size < 0.15 * raw.size, (name, joint.times.size)
    assert result.worst_deviation == pytest.approx(worst, abs=1e-9)
    assert result.keys_kept == sum(j.times.size for j in result.joints.values())
    assert result.samples == t.size


def test_tolerance_is_against_raw_even_when_noise_exceeds_it():
    """Noise larger than the tolerance: the filter cannot hide it; keys fall back to raw values and it still holds."""
    rng = np.random.default_rng(3)
    t = np.arange(300) / 100.0
    raw = 10 * np.sin(t) + rng.normal(0, 0.5, t.size)
    joint = reduce_joint(t, raw, 0.3)
    assert np.abs(_player_curve(joint)(t) - raw).max() <= 0.3 + 1e-9


def test_recorded_take_from_the_simulated_arm():
    """A take recorded from the MuJoCo arm following a smooth setpoint stream (real dynamics, gravity, lag)."""
    from player.robot import load_robot
    from sim.backend import SimBackend

    robot = load_robot()
    backend = SimBackend(robot, dt=0.01)
    rng = np.random.default_rng(4)
    home = np.array(robot.home)
    freqs = rng.uniform(0.1, 0.5, len(home))
    amps = np.radians(rng.uniform(5, 30, len(home)))
    times, samples = [], []
    with backend:
        for k in range(1500):
            s = k * 0.01
            backend.send(home + amps * np.sin(2 * np.pi * freqs * s))
            times.append(s)
            samples.append(np.degrees(backend.read().positions))
    samples_deg = np.array(samples)
    positions = {name: samples_deg[:, i] for i, name in enumerate(robot.joint_names)}
    result = reduce_take(times, positions, 0.3)
    for name, raw in positions.items():
        deviation = np.abs(_player_curve(result.joints[name])(np.array(times)) - raw)
        assert deviation.max() <= 0.3 + 1e-9
    assert result.keys_kept < 0.1 * samples_deg.size


def test_resting_joint_needs_two_keys_and_nan_samples_are_skipped():
    t = np.arange(500) / 100.0
    rest = np.full(t.size, 12.5)
    moving = 30 * np.sin(t)
    moving[[10, 11, 250]] = np.nan  # failed reads
    result = reduce_take(t, {"rest": rest, "moving": moving}, 0.3)
    assert result.joints["rest"].times.tolist() == [0.0, t[-1]]
    assert result.joints["rest"].values.tolist() == [12.5, 12.5]
    ok = np.isfinite(moving)
    curve = _player_curve(result.joints["moving"])
    assert np.abs(curve(t[ok]) - moving[ok]).max() <= 0.3 + 1e-9


def test_results_are_read_only_and_inputs_checked():
    result = reduce_take([0.0, 1.0, 2.0], {"a": [0.0, 1.0, 0.0]}, 0.3)
    with pytest.raises(ValueError):
        result.joints["a"].times[0] = 5.0
    with pytest.raises(ValueError, match="tolerance"):
        reduce_take([0.0, 1.0], {"a": [0.0, 1.0]}, 0.0)
    with pytest.raises(ValueError, match="samples"):
        reduce_take([0.0, 1.0], {"a": [0.0]}, 0.3)
    with pytest.raises(ValueError, match="no finite"):
        reduce_take([0.0, 1.0], {"a": [np.nan, np.nan]}, 0.3)


def test_key_times_are_rounded_but_deviation_is_measured_at_the_sample_times():
    rng = np.random.default_rng(7)
    t = np.arange(400) / 100.0 + rng.uniform(0, 1e-3, 400)  # timestamps with microseconds
    raw = 60 * np.sin(3 * t)  # fast: 180 deg/s, so 50 us of rounding is 0.009 deg
    joint = reduce_joint(t, raw, 0.3)
    assert np.all(joint.times == np.round(joint.times, 4))
    deviation = np.abs(_player_curve(joint)(t) - raw)
    assert deviation.max() <= 0.3 and joint.worst_deviation == pytest.approx(deviation.max(), abs=1e-12)


def test_duplicate_times_are_dropped():
    result = reduce_take([0.0, 0.5, 0.5, 1.0], {"a": [0.0, 1.0, 9.0, 2.0]}, 0.01, window=1)
    assert np.all(np.diff(result.joints["a"].times) > 0)
    assert result.samples == 3


def test_sixty_second_take_of_six_joints_stays_within_tolerance():
    # Its speed (about 0.85 s) is measured by tests/benchmarks/keyframe_reduction.py, not asserted here.
    t, positions = _random_take(5, seconds=60.0, joints=6)
    result = reduce_take(t, positions, 0.3)
    assert result.worst_deviation <= 0.3


def limited_take(
    seed: int, vmax: float = 60.0, amax: float = 300.0, rate: float = 100.0, seconds: float = 8.0
):
    """A take that obeys the limits as the safety filter makes commands obey them: per-tick velocity and
    acceleration clipped while chasing random step targets (deg, s): bang-bang moves with sharp corners."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    n = int(seconds * rate)
    q, v = 0.0, 0.0
    target = rng.uniform(-60, 60)
    out = np.empty(n)
    for k in range(n):
        if k % 150 == 0:
            target = rng.uniform(-60, 60)
        # Brake to stop at the target: the speed that can still stop in the distance left.
        distance = target - q
        wanted = np.sign(distance) * min(vmax, np.sqrt(2 * amax * abs(distance)))
        v = v + np.clip(wanted - v, -amax * dt, amax * dt)
        q += v * dt
        out[k] = q
    return np.arange(n) * dt, out


def tick_rates(times: np.ndarray, values: np.ndarray, rate: float) -> tuple[float, float]:
    """Peak |velocity| and |acceleration| by finite differences at the control rate, as the pre-flight finds them."""
    from player.interpolation import JointCurve, Key

    curve = JointCurve([Key(float(a), float(b)) for a, b in zip(times, values, strict=True)])
    q = curve(np.arange(round(times[-1] * rate) + 1) / rate)
    v = np.diff(q) * rate
    return float(np.max(np.abs(v))), float(np.max(np.abs(np.diff(v) * rate)))


@pytest.mark.parametrize("seed", range(4))
def test_with_rate_limits_the_saved_curve_stays_within_them(seed):
    vmax, amax = 60.0, 300.0
    t, q = limited_take(seed, vmax, amax)
    # Commands, not measurements: no noise to filter (window 1), as a puppet pass is recorded.
    free = reduce_take(t, {"j": q}, 0.3, window=1).joints["j"]
    held = reduce_take(t, {"j": q}, 0.3, window=1, rate_limits={"j": (vmax, amax)}).joints["j"]
    free_v, free_a = tick_rates(free.times, free.values, 100.0)
    v, a = tick_rates(held.times, held.values, 100.0)
    from player.teach.reduction import tick_rates as library_rates

    _, v_lib, a_lib = library_rates(held.times, held.values, 100.0)
    assert float(np.max(np.abs(v_lib))) == pytest.approx(v) and float(np.max(np.abs(a_lib))) == pytest.approx(
        a
    )
    assert (
        free_a > amax * 1.02 or free_v > vmax * 1.02
    )  # the keys alone bend past the limits: the case exists
    # What `player play` checks (finite differences at the control rate, 100 Hz by default) is within the limits
    # as the pre-flight judges them (1e-6 relative): where the take is at its limits, the keys hold exact values.
    assert v <= vmax * (1 + 1e-6) and a <= amax * (1 + 1e-6)
    assert held.worst_deviation <= 0.3 + 1e-9  # still within tolerance of the take
    assert held.times.size > free.times.size  # by adding keys, not by moving them
