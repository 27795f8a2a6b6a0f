"""The paper check ``ground_competitive``: competitive clustering of small and large grains in
Eggers' box. Its pieces here; its quick mode in the slow tier (the full mode's numbers:
docs/ground_competitive/summary_ground_competitive.md)."""
import math

import numpy as np
import pytest

import edmd
from paper_checks import ground_competitive as gc
from paper_checks._common import Context
from paper_checks._records import RecordStore, mixture_of_parameters, mixture_parameters, spec


def test_mixture_parameters_round_trip_with_every_pair_table():
    mix = edmd.Mixture([edmd.Grains(n_grains=30, radius=0.5e-3, friction=0.2),
                        edmd.Grains(n_grains=4, radius=1e-3, density=1200.0)],
                       pair_restitution={(0, 1): 0.7}, pair_friction={(0, 1): 0.1},
                       pair_tangential_restitution={(1, 1): -0.2})
    params = mixture_parameters(mix)
    assert params["n_grains"] == 34
    back, rest = mixture_of_parameters({**params, "frequency": 40.0})
    assert back == mix and rest == {"frequency": 40.0}
    run = spec("cell", params, 1, 5)
    assert run.identity() == spec("cell", mixture_parameters(back), 1, 5).identity()


def test_a_mixture_cell_record_keeps_each_species(tmp_path):
    ns, nl = 40, 5
    mix = edmd.Mixture([edmd.Grains(n_grains=ns, radius=gc.SMALL), edmd.Grains(n_grains=nl, radius=gc.LARGE)])
    from paper_checks import _ground as gd
    start = gc.starts(ns, nl)["competitive"]
    run = spec("cell", {**gd.geometry(2, 1.25e-3, frequency=50.0), **mixture_parameters(mix),
                        "fillings": start}, 2, 6)
    store = RecordStore(tmp_path)
    assert store.compute([run], jobs=1, echo=lambda *a: None)["failed"] == {}
    rec = store.get(run)
    sf, st = rec["species_fillings"], rec["species_transitions"]
    assert sf.shape == (7, 2, 2) and st.shape == (6, 2, 2, 2)
    np.testing.assert_array_equal(sf[0], np.array(start))          # the start as asked
    np.testing.assert_array_equal(sf.sum(axis=1), [[ns, nl]] * 7)   # no grain lost, per species
    np.testing.assert_array_equal(sf.sum(axis=2), rec["fillings"])
    np.testing.assert_array_equal(st.sum(axis=2), sf[:-1])          # rows: where each grain was
    np.testing.assert_array_equal(st.sum(axis=1), sf[1:])           # columns: where it went


def test_classification_share_and_reversal():
    assert [gc.classify(s) for s in (0.2, 0.5, 0.7)] == ["small side", "none", "large side"]
    # the last third of a run: compartment 1 holds 3 of 4 grains there
    fillings = np.zeros((9, 2, 2))
    fillings[:, 0] = (1, 1)
    fillings[6:, 0] = (2, 1)
    fillings[:, 1] = (2, 0)
    fillings[6:, 1] = (1, 0)
    assert gc.large_side_share(fillings) == pytest.approx(0.75)
    freqs = [30.0, 40.0, 50.0, 60.0]
    assert gc.reversal(freqs, [0.45, 0.2, 0.4, 0.8]) == pytest.approx(52.5)
    assert math.isnan(gc.reversal(freqs, [0.45, 0.55, 0.7, 0.8]))   # never on the small side first
    assert gc.gamma(40.0) == pytest.approx(1.25e-3 * (2 * math.pi * 40) ** 2 / 9.81)


@pytest.mark.slow
def test_quick_check(tmp_path):
    rows = gc.run(Context(out=tmp_path, quick=True, jobs=1))
    assert rows[0].passed and rows[0].ours == 6
    assert all(r.status in ("PASS", "INFO") for r in rows)
    shares = {r.quantity.split("f = ")[1].split(" Hz")[0]: r.ours for r in rows if "f = " in r.quantity}
    assert set(shares) == {"40", "60"}
    md, models = shares["40"]
    assert md[0] < 0.4 and len(models) == 2 and max(models) < 0.4   # weak shaking: the small side
    assert (tmp_path / "ground_competitive.png").stat().st_size > 0
