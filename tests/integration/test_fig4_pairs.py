"""The paper check ``fig4_pairs`` (issue: Fig. 4's diagonal traps): its measures on synthetic
records with known answers; its quick mode in the slow tier."""
import math

import numpy as np
import pytest

from paper_checks import fig4_pairs as fp
from paper_checks._common import Context


def _record(fillings, transitions):
    return {"fillings": np.asarray(fillings), "transitions": np.asarray(transitions), "stats": {}}


def test_pair_summary_counts_moves_by_the_states_of_source_and_target():
    # 100 grains: compartment 0 a trap (60), 1 and 2 its side neighbours, 3 its diagonal one
    f = np.array([[60, 20, 10, 10], [54, 23, 12, 11]])
    tr = np.zeros((1, 4, 4), int)
    tr[0] = np.diag([54, 20, 10, 10])
    tr[0, 0, 1], tr[0, 0, 2], tr[0, 0, 3] = 3, 2, 1                  # 6 leave the trap
    out = fp.pair_summary(None, _record(f, tr))
    assert out["outflows"].tolist() == [[6, 0, 0, 0]]
    trap, growing, gas = 2, 1, 0
    assert out["moves"][trap, growing, 0] == 3                        # to compartment 1 (0.20)
    assert out["moves"][trap, gas, 0] == 2 and out["moves"][trap, gas, 1] == 1
    assert out["offered"][trap, growing, 0] == 6 and out["offered"][trap, gas, 0] == 6
    assert out["offered"][trap, gas, 1] == 6 and out["moves"].sum() == 6
    shares = fp.conditioned_shares([out])
    assert shares["share"][trap, gas, 1] == pytest.approx(1 / 6)
    assert fp.kind(0, 3) == 1 and fp.kind(1, 2) == 1 and fp.kind(0, 1) == 0


def test_the_variants_change_only_what_they_name(tmp_path):
    """Each variant's runs differ from the paper's cell only in the parameters it names (the
    one-trap start puts half of N in compartment 0 and keeps N), after the paper's cell."""
    ctx = Context(out=tmp_path, quick=False, jobs=1)
    runs = fp.plan(ctx)
    base = {r.seed: r.params for v, n, _s, r in runs if v == fp.BASE and n == fp.FULL["variant_n"]}
    for v, n, s, r in runs:
        if v == fp.BASE:
            assert r.stage == 0
            continue
        assert r.stage == 1 and n == fp.FULL["variant_n"]
        changed = {k for k in set(r.params) | set(base[s]) if r.params.get(k) != base[s].get(k)}
        assert changed == set(fp.VARIANTS[v](n))
    start = fp.VARIANTS["one trap at the start"](4200)["fillings"]
    assert sum(start) == 4200 and start[0] == 2100 and len(set(start[1:])) == 1


def test_wilson_interval():
    lo, hi = fp.wilson(28, 102)
    assert lo == pytest.approx(0.197, abs=2e-3) and hi == pytest.approx(0.368, abs=2e-3)
    assert all(math.isnan(v) for v in fp.wilson(0, 0))


def test_outflow_slopes_find_a_dependence_on_the_neighbours_and_none_where_there_is_none():
    # one N (4000), as in one MD run: the slope is that of a grain moved from the diagonal
    # neighbour to a side one
    rng = np.random.default_rng(2)
    records = []
    for _ in range(12):
        shares = rng.dirichlet([2.0] * 4, size=401)              # side and diagonal vary apart
        f = np.rint(4000 * shares)
        x = np.empty((400, 4))
        for i in range(4):
            side = f[:-1, [j for j in range(4) if j != i and fp.kind(i, j) == 0]].sum(axis=1)
            x[:, i] = rng.poisson(1 + 0.05 * f[:-1, i] - 0.0002 * (side - 2000))   # > 0: side <= 4000
        records.append({"fillings": f, "outflows": x})
    obs = fp.neighbour_observations(records)
    slopes = fp.outflow_slopes(obs, min_obs=500)
    assert len(slopes) >= 5
    for b in slopes:
        assert abs(b["side"][0] + 0.0002) < 4 * b["side"][1] + 5e-5, b
        assert b["own"][0] == pytest.approx(0.05, abs=4 * b["own"][1] + 1e-3)
    # the same without the dependence: no slope
    for rec in records:
        f = rec["fillings"]
        rec["outflows"] = rng.poisson(0.05 * f[:-1]).astype(float)
    for b in fp.outflow_slopes(fp.neighbour_observations(records), min_obs=500):
        assert abs(b["side"][0]) < 4 * b["side"][1] + 5e-5, b
    assert abs(fp.memory(obs)) < 0.05                           # independent draws


@pytest.mark.slow
def test_quick_check(tmp_path):
    rows = fp.run(Context(out=tmp_path, quick=True, jobs=1))
    assert rows[0].passed and rows[0].ours == 2 + len(fp.VARIANTS) - 1
    assert all(r.status in ("PASS", "INFO") for r in rows)
    assert any("taken by one diagonal neighbour" in r.quantity for r in rows)
    assert sum("diagonal pairs among the two-trap finals (MD)" in r.quantity for r in rows) == 1 + len(fp.VARIANTS)
    for name in ("fig4_pairs.png", "fig4_pairs_variants.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_the_models_iteration_keeps_the_grains_and_stays_a_gas_when_the_law_is_one():
    law = lambda n, side: 0.1 * n                                   # noqa: E731 (a gas)
    runs = fp.iterate(law, (0.46, 0.08), 4000, 30, realisations=50, seed=3)
    assert runs.shape == (50, 31, 4)
    np.testing.assert_array_equal(runs.sum(axis=2), 4000)
    assert np.abs(runs[:, -1] / 4000 - 0.25).max() < 0.05          # stays homogeneous
    assert fp.pairs([{"fillings": r} for r in runs]) == (0, 0)
    # shares given by the source's state, all alike, are the shares given once
    same = fp.iterate(law, np.array([[0.46, 0.08]] * 3), 4000, 30, realisations=50, seed=3)
    np.testing.assert_array_equal(same, runs)


def test_the_outflow_table_is_the_measured_outflow():
    rng = np.random.default_rng(4)
    n = rng.uniform(0, 2000, 40000)
    side = rng.uniform(0, 3000, n.size)
    obs = {"n": n, "side": side, "x": 0.01 * n * (1 - side / 6000)}
    own = fp.outflow_table(obs, with_side=False)
    both = fp.outflow_table(obs, with_side=True)
    q = np.array([500.0, 1500.0])
    np.testing.assert_allclose(own(q, np.zeros(2)), 0.01 * q * (1 - 1500 / 6000), rtol=0.03)
    np.testing.assert_allclose(both(q, np.array([600.0, 2400.0])), 0.01 * q * (1 - np.array([0.1, 0.4])),
                               rtol=0.03)
