from __future__ import annotations

import warnings

import numpy as np
import pytest

from player.errors import InputError, PlayerWarning
from player.interpolation.joint_curve import JointCurve, Key
from player.interpolation.joint_curve_bundle import JointCurveBundle
from player.interpolation.piecewise_cubic import PiecewiseCubic


def random_curve(rng, interpolation="hermite", tangents="monotone", n=None):
    n = int(rng.integers(1, 10)) if n is None else n
    t = rng.uniform(-1, 1) + np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, n - 1))])
    keys = [Key(float(a), float(b)) for a, b in zip(t, rng.normal(size=n), strict=True)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlayerWarning)
        return JointCurve(keys, interpolation, tangents)


@pytest.mark.parametrize("seed", range(8))
def test_bundle_columns_equal_the_curves_on_different_key_times(seed):
    rng = np.random.default_rng(seed)
    kinds = [("hermite", "monotone"), ("hermite", "catmull-rom"), ("step", "monotone"), ("linear", "zero")]
    if seed % 2:
        kinds.append(("polynomial", "monotone"))
    curves = [random_curve(rng, *kind) for kind in kinds]
    bundle = JointCurveBundle(curves)
    tq = np.concatenate([rng.uniform(-3, 10, 400), *(c.times for c in curves), [-np.inf, np.inf]])
    for times in (np.sort(tq), tq):
        for d in range(3):
            got = bundle(times, d)
            assert got.shape == (tq.shape[0], len(curves))
            for j, curve in enumerate(curves):
                expected = curve(times, d)
                scale = max(1.0, float(np.abs(expected).max()))
                np.testing.assert_allclose(got[:, j], expected, rtol=0, atol=1e-12 * scale)
    assert bundle.positions(0.3) == [c.position(0.3) for c in curves]
    assert len(bundle) == len(curves)


def test_bundle_keeps_the_shape_of_the_times():
    rng = np.random.default_rng(1)
    bundle = JointCurveBundle([random_curve(rng, n=4), random_curve(rng, n=3)])
    assert bundle(np.zeros((3, 5))).shape == (3, 5, 2)
    assert bundle(0.5).shape == (2,)
    assert bundle(np.array([])).shape == (0, 2)


def test_empty_bundle_is_an_input_error():
    with pytest.raises(InputError, match="no curves"):
        JointCurveBundle([])


def test_rebased_table_evaluates_to_the_same_function():
    rng = np.random.default_rng(3)
    table = random_curve(rng, n=6).piecewise
    assert table is not None
    finer = np.sort(np.concatenate([table.breaks, rng.uniform(table.breaks[0] - 1, table.breaks[-1] + 1, 9)]))
    rebased = table.rebased(finer)
    assert rebased.coefficients.shape[0] == finer.shape[0] + 1
    tq = np.sort(rng.uniform(table.breaks[0] - 2, table.breaks[-1] + 2, 500))
    for d in range(3):
        np.testing.assert_allclose(rebased(tq, d), table(tq, d), rtol=0, atol=1e-11)


def test_unsorted_times_without_the_lookup_grid_and_nan():
    """Keys 1 us apart over 10 s need too many grid cells: the searchsorted fallback must give the same rows."""
    keys = [Key(0.0, 0.0), Key(1e-6, 1e-6), Key(5.0, 2.0), Key(10.0, -1.0)]
    table = JointCurve(keys, tangents="catmull-rom").piecewise
    assert table is not None and table._lookup is None
    rng = np.random.default_rng(0)
    tq = rng.uniform(-1, 11, 1000)
    order = np.argsort(tq)
    np.testing.assert_allclose(table(tq)[order], table(tq[order]), rtol=0, atol=1e-14)
    with_nan = table(np.array([2.0, np.nan, 1.0]))
    assert np.isnan(with_nan[1, 0]) and np.isfinite(with_nan[[0, 2], 0]).all()


def test_table_checks_its_shapes():
    with pytest.raises(InputError, match="coefficients"):
        PiecewiseCubic([0.0, 1.0], [0.0, 0.0], np.zeros((2, 4)))


def test_unsorted_times_spanning_several_chunks_equal_the_sorted_path():
    rng = np.random.default_rng(4)
    bundle = JointCurveBundle([random_curve(rng, n=12), random_curve(rng, n=7, tangents="catmull-rom")])
    tq = rng.uniform(-2, 8, 40_001)  # more than two 16384-sample chunks, with a ragged last one
    order = np.argsort(tq)
    for d in range(3):
        np.testing.assert_allclose(bundle(tq, d)[order], bundle(tq[order], d), rtol=0, atol=1e-12)
