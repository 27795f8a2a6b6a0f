"""The paper checks ``mixture_cell`` (a binary mixture in the paper's cell) and
``mixture_segregation`` (one compartment, Opsomer et al. 2017). Their measures here;
their quick modes in the slow tier (the full modes' numbers: docs/mixture_cell/)."""
import math

import numpy as np
import pytest

import edmd
from paper_checks import mixture_cell as mc
from paper_checks._common import PAPER_CELL, Context
from paper_checks._records import MIXTURE_BINS, RecordStore, mixture_parameters, spec


def test_counts_fill_the_fraction_half_by_each_species():
    ns, nl = mc.counts(0.05)
    vs, vl = (n * 4 / 3 * math.pi * r ** 3 for n, r in ((ns, mc.SMALL), (nl, mc.LARGE)))
    assert (vs + vl) / (0.03 ** 2 * 0.05) == pytest.approx(0.05, rel=2e-3)   # 30 x 30 x 50 mm
    assert ns == pytest.approx(8 * nl, abs=8)


def test_measures_of_a_sorting_trap():
    # 40 small and 8 large grains: compartment 2 gathers 34 small grains and keeps 1 large one
    sf = np.zeros((61, 4, 2))
    sf[:] = [[10, 2], [10, 2], [10, 2], [10, 2]]
    sf[5:] = [[2, 3], [2, 2], [34, 1], [2, 2]]
    tr = np.zeros((60, 4, 4, 2))
    for t in range(60):
        for s in range(2):
            tr[t, :, :, s] = np.diag(np.minimum(sf[t, :, s], sf[t + 1, :, s]))
    tr[4, 0, 2, 0] = tr[4, 1, 2, 0] = tr[4, 3, 2, 0] = 8         # the moves into the trap
    m = mc.measure({"species_fillings": sf, "species_transitions": tr,
                    "species_profile": np.full((2, MIXTURE_BINS), 1 / MIXTURE_BINS)})
    assert m["regimes"][0] == "one trap" and m["regimes"][1] == "homogeneous"
    assert m["composition"] == pytest.approx((1 / 35, 7 / 13))
    assert m["trap"] == 5.0
    np.testing.assert_allclose(m["middle"], 0.4)
    np.testing.assert_allclose(m["mobility"], 0.0)               # nothing moves in the last third
    assert mc.majority(["a", "b", "b"]) == "b"
    assert mc.mean_err([1.0, 3.0]) == pytest.approx((2.0, 1.0))


def test_a_mixture_cell_record_holds_each_species_profile(tmp_path):
    mix = edmd.Mixture([edmd.Grains.paper(80, radius=mc.SMALL), edmd.Grains.paper(10, radius=mc.LARGE)])
    run = spec("mixture_cell", {**PAPER_CELL, **mixture_parameters(mix)}, 1, 30)
    store = RecordStore(tmp_path)
    assert store.compute([run], jobs=1, echo=lambda *a: None)["failed"] == {}
    rec = store.get(run)
    assert rec["species_fillings"].shape == (31, 4, 2)
    assert rec["species_profile"].shape == (2, MIXTURE_BINS)
    np.testing.assert_allclose(rec["species_profile"].sum(axis=1), 1.0)   # every grain in a bin


@pytest.mark.slow
def test_quick_check(tmp_path):
    rows = mc.run(Context(out=tmp_path, quick=True, jobs=1))
    assert rows[0].passed and rows[0].ours == 2
    assert all(r.status in ("PASS", "INFO") for r in rows)
    layers = [r.ours for r in rows if "middle 40 %" in r.quantity]
    assert len(layers) == 2 and all(0 <= v <= 1 for pair in layers for v in pair)
    assert (tmp_path / "mixture_cell.png").stat().st_size > 0


def test_segregation_indices_of_a_core_of_large_grains():
    from paper_checks import mixture_segregation as ms
    profile = np.full((2, MIXTURE_BINS), 1 / MIXTURE_BINS)
    assert ms.indices(profile, [80, 10]) == pytest.approx((0.4, 0.0))      # mixed and uniform
    profile[1] = 0.0
    profile[1, 4:6] = 0.5                                                 # the large in the core
    cluster, segregation = ms.indices(profile, [80, 10])
    assert segregation == pytest.approx(0.6) and cluster == pytest.approx((80 * 0.4 + 10) / 90)


@pytest.mark.slow
def test_quick_segregation_check(tmp_path):
    from paper_checks import mixture_segregation as ms
    rows = ms.run(Context(out=tmp_path, quick=True, jobs=1))
    assert rows[0].passed and rows[0].ours == 2
    assert all(r.status in ("PASS", "INFO") for r in rows)
    assert (tmp_path / "mixture_segregation.png").stat().st_size > 0


def test_segregation_states_by_clustering_index():
    from paper_checks import mixture_segregation as ms
    assert [ms.regime_of(c) for c in (0.01, 0.3, 0.7)] == ["slabs at the pistons", "gas", "core cluster"]
