"""The paper check ``soft_mixture``: soft spheres against the event engine in a driven binary
mixture (per species: temperature, density profile, flux). Its pieces here; its quick mode in
the slow tier (the full mode's numbers: docs/soft_mixture/summary_soft_mixture.md)."""
import numpy as np
import pytest

import edmd
from paper_checks import soft_mixture
from paper_checks._common import Context
from paper_checks._records import RecordStore, mixture_of_parameters, spec


def test_plan_builds_each_variants_mixture_and_engines():
    runs = soft_mixture.plan(quick=False)
    assert {v: {e: len(rs) for e, rs in by.items()} for v, by in runs.items()} == {
        "sizes": {"soft": 10, "event": 96}, "materials": {"soft": 6, "event": 96}}
    quick = soft_mixture.plan(quick=True)
    assert list(quick) == ["sizes"] and len(quick["sizes"]["soft"]) == 2
    assert {r.n_periods for r in quick["sizes"]["event"]} == {soft_mixture.QUICK_PERIODS}
    mix, rest = mixture_of_parameters(runs["materials"]["soft"][0].params)
    assert mix.counts == (160, 20) and rest["engine"] == "soft"
    assert mix.pair_table("restitution").tolist() == [[0.95, 0.85], [0.85, 0.8]]
    assert mix.species[1].mass / mix.species[0].mass == pytest.approx(4.0)
    assert "n_grains" not in rest and "species" not in rest
    names = {r.name for by in runs.values() for rs in by.values() for r in rs}
    assert len(names) == 10 + 6 + 2 * 96    # the event runs of the two variants differ by their grains
    assert "160r0.5mm+20r1mm_rho=2500+1250_eps=0.95+0.8_eps01=0.85" in runs["materials"]["soft"][0].name


def test_mixture_gas_record_of_the_event_engine(tmp_path):
    params = dict(soft_mixture.parameters("sizes", "event"))
    run = spec("mixture_gas", params, 3, 8)
    store = RecordStore(tmp_path)
    assert store.compute([run], jobs=1, echo=lambda *a: None)["failed"] == {}
    rec = store.get(run)
    assert rec["T"].shape == (3, 2) and rec["flux"].shape == (3, 2)
    assert rec["profile"].shape == (3, 2, 10)
    np.testing.assert_allclose(rec["profile"].sum(axis=2), 1.0, atol=1e-6)   # every grain in a bin
    assert np.all((rec["flux"] >= 0) & (rec["flux"] <= 1))
    # the species pairs add up to all collisions (each unlike pair counted once)
    pairs = rec["species_collisions"]
    np.testing.assert_array_equal(pairs[:, 0, 0] + pairs[:, 0, 1] + pairs[:, 1, 1], rec["collisions"])
    # the same run again gives the same record (seeded), and the temperatures are m <v^2> / 3
    sim = edmd.Simulation.from_parameters({**mixture_of_parameters(params)[1],
                                           "grains": mixture_of_parameters(params)[0]}, seed=3)
    sim.run(8, progress=False)
    assert rec["T"][-1] == pytest.approx(sim.species_temperatures())


def _records(rng, n, periods=10, shift=0.0):
    """Synthetic records: every period's values independent around 1 (+ shift)."""
    out = []
    for _ in range(n):
        out.append({"T": rng.normal(1.0 + shift, 0.05, (periods, 2)),
                    "flux": rng.normal(0.4, 0.05, (periods, 2)),
                    "collisions": rng.poisson(20000, periods),
                    "profile": rng.normal(0.1, 0.01, (periods, 2, 10))})
    return out


def test_errors_z_and_criteria_from_seeds():
    rng = np.random.default_rng(2)
    event = _records(rng, 96)
    c = soft_mixture.compare(_records(rng, 10), event)
    ok = soft_mixture.passes(c)
    assert all(ok.values()) and len(ok) == 7
    # the error of the mean of 10 independent periods of sd 0.05, for 10 and 96 seeds
    assert c["T"]["event_err"] == pytest.approx(0.05 / np.sqrt(960), rel=0.25)
    assert c["T"]["soft_err"] == pytest.approx(0.05 / np.sqrt(100), rel=0.25)
    hot = soft_mixture.compare(_records(rng, 10, shift=0.03), event)   # 3 % hot: 6 sigma
    assert min(hot["T"]["z"]) > 4 and not soft_mixture.passes(hot)["T small"]
    # correlated periods: the seed spread sees what the period-to-period spread misses
    slow = _records(rng, 96)
    for r in slow:
        r["T"] += rng.normal(0, 0.05, 2)           # a run's own offset
    c = soft_mixture.compare(slow[:10], slow[10:])
    assert c["T"]["event_err"][0] > 2 * 0.05 / np.sqrt(860)


def test_false_alarms_of_event_splits_are_rare():
    rng = np.random.default_rng(5)
    alarms = soft_mixture.false_alarms(_records(rng, 48), 4, splits=100)
    assert set(alarms) == {"T small", "T large", "flux small", "flux large", "collisions",
                           "profile small", "profile large", "any"}
    assert alarms["any"] < 0.05


@pytest.mark.slow
def test_soft_mixture_quick_check(tmp_path):
    """``paper_checks soft_mixture --quick``: 180 grains (160 of 0.5 mm, 20 of 1 mm), 2 soft
    seeds of 15 periods against 48 event seeds: every run on record, every criterion of the
    full mode met (event-against-event splits of these sizes fail one in 0.6-2.6 % of cases)."""
    rows = soft_mixture.run(Context(out=tmp_path, quick=True, jobs=2))
    for row in rows:
        print(row.line())
    assert len(rows) == 1 + 9 + 1
    assert [row.line() for row in rows if not row.passed] == []
    assert (tmp_path / "soft_mixture_profiles.png").stat().st_size > 10_000
