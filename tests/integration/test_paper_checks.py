"""Tests of paper_checks: the cheap checks' quick mode in-process, the summary table, helpers.

The MD-based checks are behind the ``slow`` marker (minutes each on two cores).
"""
import numpy as np
import pytest

from paper_checks import CHECKS
from paper_checks.__main__ import main, run_checks
from paper_checks._common import Check, Context, bin_flux, regime, summary_markdown


def test_regime_names():
    assert regime([0.25, 0.25, 0.25, 0.25]) == "homogeneous"
    assert regime([0.9, 0.03, 0.04, 0.03]) == "one trap"
    assert regime([0.46, 0.04, 0.04, 0.46]) == "two traps"
    assert regime([0.31, 0.31, 0.31, 0.07]) == "three traps"


def test_check_lines_and_summary(tmp_path):
    ctx = Context(out=tmp_path, quick=True)
    rows = [Check("x", "q", 1.23456, 1.2, "+-0.1", "PASS"), Check("x", "r", float("nan"), 3, "-", "DIFFERS")]
    assert rows[0].passed and not rows[1].passed
    assert rows[0].line() == "x: q: 1.235 vs 1.2 (+-0.1): PASS"
    text = summary_markdown(rows, {"x": 1.0}, ctx)
    assert "| x | q | 1.235 | 1.2 | +-0.1 | PASS |" in text and "DIFFERS" in text


def test_bin_flux_pools_observations():
    n = np.array([10, 11, 12, 60, 61])
    m = np.array([1.0, 2.0, 3.0, 5.0, 5.0])
    c = np.array([1, 1, 1, 2, 2])
    centres, means, errs = bin_flux(n, m, c, width=50)
    assert centres.tolist() == pytest.approx([11.0, 60.5])
    assert means.tolist() == pytest.approx([2.0, 5.0])
    assert np.all(errs > 0)


def test_theory_and_convergence_quick_in_process(tmp_path):
    ctx = Context(out=tmp_path, quick=True)
    rows, times = run_checks(["fig8_theory", "fig9_convergence"], ctx, echo=lambda s: None)
    failed = [r.line() for r in rows if not r.passed]
    assert not failed, failed
    assert {"fig8_theory", "fig9_convergence"} == set(times)
    for name in ("fig8_theory", "fig9_convergence"):
        assert (tmp_path / f"{name}.png").stat().st_size > 0


def test_eq10_on_synthetic_transitions(tmp_path):
    """eq10 on a small synthetic sweep: grains hop with the paper's shares."""
    import reduced
    from paper_checks import eq10_flux_matrix
    rng = np.random.default_rng(0)
    C = reduced.paper_flux_matrix()
    runs = []
    for n in (400, 800):
        fill = np.full(4, n // 4)
        fills, trans = [fill.copy()], []
        for _ in range(50):
            t = np.zeros((4, 4), np.int64)
            for i in range(4):
                out = rng.binomial(fill[i], 0.2)
                t[i] += rng.multinomial(out, np.where(np.arange(4) == i, 0, C[i]).clip(0))
                t[i, i] += fill[i] - out
            fill = t.sum(axis=0)
            fills.append(fill.copy())
            trans.append(t)
        runs.append({"n_grains": n, "seed": 1, "label": f"N={n}", "uniform_start": True,
                     "fillings": np.array(fills), "transitions": np.array(trans)})
    ctx = Context(out=tmp_path, quick=False)
    ctx.cache["paper_sweep"] = runs
    rows = eq10_flux_matrix.run(ctx)
    status = {r.quantity: r.status for r in rows}
    assert status["side share > diagonal share"] == "PASS"
    assert status["c_side"] == "PASS" and status["c_diagonal"] == "PASS"
    assert (tmp_path / "eq10_flux_matrix.txt").exists()


def test_command_line_writes_summary(tmp_path, capsys):
    code = main(["fig7_iterative", "--quick", "--out", str(tmp_path)])
    assert code == 0
    assert "fig7_iterative" in (tmp_path / "summary_fig7_iterative.md").read_text()
    assert "PASS" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["nonsense"])
    with pytest.raises(SystemExit):          # only the checks with records report from them
        main(["fig7_iterative", "--cached", "--out", str(tmp_path)])


def test_all_names_are_modules():
    import importlib
    for name in CHECKS:
        assert callable(importlib.import_module(f"paper_checks.{name}").run)


@pytest.mark.slow
def test_all_quick(tmp_path):
    """The whole quick mode (a few minutes on two cores)."""
    assert main(["all", "--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "summary.md").exists()


def test_pooled_dispersion_is_one_for_binomial_outflows():
    from paper_checks.fig6_flux import pooled_dispersion
    from reduced.statistics import FluxStatistics
    rng = np.random.default_rng(0)
    n = rng.integers(100, 1000, 20000)
    x = rng.binomial(n, 0.1)
    pairs, counts = np.unique(np.stack([n, x]), axis=1, return_counts=True)
    st = FluxStatistics(pair_n=pairs[0], pair_x=pairs[1], pair_count=counts)
    assert pooled_dispersion(st, width=25) == pytest.approx(1.0, abs=0.05)
    x2 = np.where(rng.random(n.size) < 0.5, 0, 2 * x)  # all-or-nothing departures: overdispersed
    pairs, counts = np.unique(np.stack([n, x2]), axis=1, return_counts=True)
    st = FluxStatistics(pair_n=pairs[0], pair_x=pairs[1], pair_count=counts)
    assert pooled_dispersion(st, width=25) > 5
