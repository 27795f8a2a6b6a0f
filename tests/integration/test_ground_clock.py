"""The paper check ``ground_clock``: two kinds of grains of one size in Eggers' box. Its
measures here; its quick mode in the slow tier (the full mode's numbers:
docs/ground_clock/summary_ground_clock.md)."""
import math

import numpy as np
import pytest

from paper_checks import ground_clock as gc
from paper_checks._common import Context


def test_the_oscillation_of_a_noisy_cycle_and_of_noise():
    rng = np.random.default_rng(1)
    t = np.arange(6000)
    cycle = 0.5 + 0.2 * np.sin(2 * np.pi * t / 400) + rng.normal(0, 0.03, t.size)
    m = gc.oscillation(cycle)
    assert m["period"] == pytest.approx(400, rel=0.05)
    assert m["dip"] < -0.8 and m["amplitude"] == pytest.approx(math.sqrt(0.02 + 0.0009), rel=0.05)
    noise = gc.oscillation(rng.normal(0.5, 0.03, t.size))
    assert math.isnan(noise["period"]) and noise["dip"] > -gc.DIP
    ac = gc.autocorrelation(np.sin(2 * np.pi * t / 100), 100)
    assert ac[0] == pytest.approx(1.0) and ac[50] == pytest.approx(-1.0, abs=0.02)


def test_hopf_point_between_grid_frequencies():
    stable = np.array([-0.02 + 0.01j, -0.02 - 0.01j])
    unstable = np.array([0.02 + 0.01j, 0.02 - 0.01j])
    assert gc.hopf([30.0, 40.0], [stable, unstable]) == pytest.approx(35.0)
    node = np.array([-0.01, -0.03])
    assert gc.hopf([30.0, 40.0], [unstable, node]) == pytest.approx(30 + 10 * 2 / 3)   # focus to node
    real = np.array([0.01, -0.03])
    assert math.isnan(gc.hopf([30.0, 40.0], [node, real]))                  # a real crossing


def test_the_mixture_and_the_heavy_share():
    mix = gc.mixture()
    assert mix.counts == (gc.LIGHT[0], gc.HEAVY[0])
    assert mix.species[1].mass / mix.species[0].mass == pytest.approx(7800 / 2500)
    assert mix.pair_table("restitution")[0, 1] == gc.PAIR_RESTITUTION
    sf = np.zeros((3, 2, 2))
    sf[:, :, 1] = [[150, 150], [200, 100], [75, 225]]
    np.testing.assert_allclose(gc.heavy_share(sf), [0.5, 2 / 3, 0.25])


@pytest.mark.slow
def test_quick_check(tmp_path):
    rows = gc.run(Context(out=tmp_path, quick=True, jobs=1))
    assert rows[0].passed and rows[0].ours == 1
    assert all(r.status in ("PASS", "INFO") for r in rows)
    (amplitude, dip, _period), = rows[1].ours
    assert 0 < amplitude < 0.5 and -1 <= dip <= 1
    assert (tmp_path / "ground_clock.png").stat().st_size > 0
