import csv
import math
from pathlib import Path

import pytest

from player.puppet.one_euro import OneEuroFilter, smoothing_factor
from player.puppet.spring import CriticallyDampedSpring

DATA = Path(__file__).parent / "data" / "one_euro_ground_truth.csv"


def _rows():
    with DATA.open() as f:
        return [(float(r["noisy"]), float(r["filtered"])) for r in csv.DictReader(f)]


def test_matches_the_published_ground_truth():
    # The reference data was produced at exactly 120 Hz (the CSV prints the stamps rounded to 6 digits).
    f = OneEuroFilter(min_cutoff=1.0, beta=0.1, d_cutoff=1.0)
    worst = max(abs(f(i / 120.0, noisy) - filtered) for i, (noisy, filtered) in enumerate(_rows()))
    assert worst < 5e-6


def test_derivative_against_the_raw_sample_would_not_match():
    # The oracle must be able to tell the detail the module docstring insists on: a 1-euro that takes dx
    # against the previous raw sample drifts from the ground truth by far more than the tolerance above.
    x_prev = dx = 0.0
    raw_prev = None
    worst = 0.0
    for i, (noisy, filtered) in enumerate(_rows()):
        t = i / 120.0
        if raw_prev is None:
            x_prev, raw_prev = noisy, noisy
            continue
        dt = 1 / 120.0
        a_d = smoothing_factor(dt, 1.0)
        dx = a_d * (noisy - raw_prev) / dt + (1 - a_d) * dx
        a = smoothing_factor(dt, 1.0 + 0.1 * abs(dx))
        x_prev = a * noisy + (1 - a) * x_prev
        raw_prev = noisy
        worst = max(worst, abs(x_prev - filtered))
        assert t >= 0
    assert worst > 1e-3


def test_first_sample_passes_and_constant_input_stays():
    f = OneEuroFilter(1.0, 5.0)
    assert f(0.0, 0.3) == 0.3
    for k in range(1, 50):
        assert f(k * 0.01, 0.3) == pytest.approx(0.3, abs=1e-15)


def test_cutoff_rises_with_speed():
    # A ramp: with a larger beta the filter lags less.
    def lag(beta):
        f = OneEuroFilter(1.0, beta)
        y = 0.0
        for k in range(200):
            y = f(k * 0.01, k * 0.01)
        return 1.99 - y

    assert lag(5.0) < lag(0.5) < lag(0.0)


def test_repeated_timestamp_leaves_state():
    f = OneEuroFilter(1.0, 1.0)
    f(0.0, 0.0)
    y = f(0.01, 1.0)
    assert f(0.01, 5.0) == y


def test_spring_follows_a_step_without_overshoot_and_halves_in_its_halflife():
    spring = CriticallyDampedSpring(0.05)
    spring(0.0, 0.01)
    values = [spring(1.0, 0.001) for _ in range(1000)]
    assert max(values) <= 1.0
    assert all(b >= a for a, b in zip(values, values[1:], strict=False))
    # The critically damped response to a step is 1 - (1 + y t) e^{-y t}; y = 2 ln 2 / halflife.
    y = 2 * math.log(2) / 0.05
    t = 0.05
    assert values[49] == pytest.approx(1 - (1 + y * t) * math.exp(-y * t), rel=1e-9)
