"""Tests of the KS clustering analysis (edmd.analysis)."""
import numpy as np
import pytest

import edmd
from edmd.analysis import KSClustering, ks_uniform_statistic, mean_abs_height, reduced_heights


def _cell(**kw):
    return edmd.SpaceGrainsCell(width=15e-3, piston_distance=25e-3, partition_height=0,
                                compartments=(1, 1), **kw)


def test_ks_statistic_analytic():
    # one point at x: D = max(x, 1 - x)
    assert ks_uniform_statistic([0.2]) == pytest.approx(0.8)
    # evenly spaced midpoints (k - 1/2)/n: D = 1/(2n)
    n = 50
    assert ks_uniform_statistic((np.arange(n) + 0.5) / n) == pytest.approx(0.5 / n)
    # all grains at one height: D = max(x, 1 - x)
    assert ks_uniform_statistic(np.full(100, 0.5)) == pytest.approx(0.5 + 0.0, abs=1e-12)
    assert np.isnan(ks_uniform_statistic([]))


def test_ks_statistic_agrees_with_scipy():
    from scipy import stats
    u = np.random.default_rng(3).beta(2, 3, 500)
    assert ks_uniform_statistic(u) == pytest.approx(stats.kstest(u, "uniform").statistic, rel=1e-12)


def test_reduced_heights_follow_the_pistons():
    cell = _cell()
    t = cell.period / 4  # pistons at their innermost positions
    zb, zt = cell.piston_positions(t)
    pos = np.array([[1e-3, 1e-3, float(zb)], [1e-3, 1e-3, float(zt)], [1e-3, 1e-3, 0.0]])
    assert reduced_heights(pos, t, cell) == pytest.approx([0.0, 1.0, 0.5])


def test_uniform_gas_is_not_clustered_and_a_slab_is():
    cell = _cell()
    rng = np.random.default_rng(0)
    n = 1000
    xy = rng.uniform(0, 15e-3, (n, 2))
    gas = np.column_stack([xy, rng.uniform(-12.5e-3, 12.5e-3, n)])
    ks = KSClustering().compute(gas, 0.0, cell)
    assert not ks.clustered and ks.statistic < 0.1
    centre = np.column_stack([xy, rng.normal(0, 1e-3, n)])
    ks = KSClustering().compute(centre, 0.0, cell)
    assert ks.clustered and abs(ks.mean_height) < 0.02
    slab = np.column_stack([xy, rng.normal(-9e-3, 0.7e-3, n)])
    ks = KSClustering().compute(slab, 0.0, cell)
    assert ks.clustered and ks.mean_height < -0.3
    assert mean_abs_height([reduced_heights(slab, 0.0, cell)]) > 0.3


def test_per_compartment_statistics():
    cell = edmd.SpaceGrainsCell()  # 2 x 2
    rng = np.random.default_rng(1)
    n = 400
    # compartment 0 (x, y < 15 mm) clustered at z = 0, compartment 3 a uniform gas, 1 and 2 empty
    a = np.column_stack([rng.uniform(0, 15e-3, (n, 2)), rng.normal(0, 1e-3, n)])
    b = np.column_stack([rng.uniform(15e-3, 30e-3, (n, 2)), rng.uniform(-25e-3, 25e-3, n)])
    ks = KSClustering(min_grains=20).compute(np.vstack([a, b]), 0.0, cell)
    d = ks.compartment_statistics
    assert d[0] > 0.3 and d[3] < 0.15 and np.isnan(d[1]) and np.isnan(d[2])
    assert ks.clustered_compartments.tolist() == [True, False, False, False]


def test_results_raise_until_computed_and_bad_parameters():
    ks = KSClustering()
    with pytest.raises(AttributeError):
        ks.statistic
    assert "not computed" in repr(ks)
    with pytest.raises(ValueError, match="threshold"):
        KSClustering(threshold=1.5)
    with pytest.raises(ValueError, match="min_grains"):
        KSClustering(min_grains=0)
