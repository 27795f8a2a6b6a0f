"""fig6_flux: <X_n> and p_n from the MD runs, the binomial law, the fit of Eqs. (8)-(9), N_m.

Pools the outflow X_n of every compartment and period of the shared sweep
(``reduced.flux_statistics``), bins <X_n> in fillings (50 grains; 25 in quick mode) and fits
the paper's flux function (``reduced.fit_paper_flux``, gamma_g = 0.86, gamma_c = 0.14,
sigma/Lambda^2 of the 15 mm compartment). Paper: N_m = 2849, "a packing fraction of 19 %".
"""
from __future__ import annotations

import math

import numpy as np

from ._common import Check, Context, measured_flux, verdict, within

PAPER_NM = 2849
GRAIN_VOLUME = 4 / 3 * math.pi * 0.5e-3**3
COMPARTMENT_VOLUME = 15e-3 * 15e-3 * (50e-3 + 2 * 5e-3)  # Lambda^2 (L + 2A), one compartment


def pooled_dispersion(stats, *, width: int) -> float:
    """Binomial dispersion index pooled over bins of ``width`` fillings.

    In each bin p = sum X / sum n; the index is sum (X - n p)^2 / sum n p (1 - p) over every
    observed (n, X): 1 for binomial outflows, > 1 for correlated departures, < 1 for
    anti-correlated ones. Needs no filling to be seen many times (quick runs).
    """
    n = stats.pair_n.astype(float)
    x = stats.pair_x.astype(float)
    c = stats.pair_count.astype(float)
    keep = n > 0
    n, x, c = n[keep], x[keep], c[keep]
    b = (n // width).astype(int)
    sx = np.bincount(b, weights=c * x)
    sn = np.bincount(b, weights=c * n)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(sn > 0, sx / sn, np.nan)[b]
    num = np.sum(c * (x - n * p) ** 2)
    den = np.sum(c * n * p * (1 - p))
    return float(num / den) if den > 0 else float("nan")


def run(ctx: Context) -> list[Check]:
    import matplotlib.pyplot as plt
    rows = []
    try:
        F, stats, (n_b, m_b, s_b) = measured_flux(ctx)
    except Exception as exc:  # too little data for a fit
        F, stats = None, None
        err = f"{type(exc).__name__}: {exc}"
    if stats is None:
        rows.append(Check("fig6_flux", "fit of Eqs. 8-9", err, "converges", "-",
                          "INFO" if ctx.quick else "FAIL"))
        return rows
    n, p, cnt = stats.n_values, stats.escape_probability, stats.n_observations
    ok = bool(np.all((p[n > 0] >= 0) & (p[n > 0] <= 1)))
    rows.append(Check("fig6_flux", "0 <= p_n <= 1 for all n", ok, True, "exact", verdict(ok)))
    # Eq. (8): p_n decreases with n (denser compartments let a smaller share of their grains out)
    dil, dense = (n > 0) & (n < 400), n > 900
    if dil.any() and dense.any():
        pd = float(np.average(p[dil], weights=cnt[dil]))
        pc = float(np.average(p[dense], weights=cnt[dense]))
        rows.append(Check("fig6_flux", "p_n (n < 400) / p_n (n > 900)", pd / pc, "> 1",
                          "> 1 (p_n decreasing)", verdict(pd > pc)))
    bt = stats.binomial_test(min_observations=50)
    med = pooled_dispersion(stats, width=25 if ctx.quick else 50)
    # "roughly binomial": the variance of X_n has the binomial order of magnitude; the index
    # var / (n p (1-p)) within a factor 2 of 1 (correlated departures of a cluster widen it).
    # Asserted on the full runs only: the quick runs are the first 50 periods after a uniform
    # start, when rough grains gather into clusters together (calibration map, eps = 0.9,
    # mu = 0.3, N = 7500: 8.9 over periods 1-50, 0.96 over periods 600-1200; smooth: 2.0, 1.08)
    quantity = "dispersion sum (X - n p)^2 / sum n p (1-p), bins of n"
    note = repr(bt).replace("|", "/")[:120]
    if ctx.quick:
        rows.append(Check("fig6_flux", quantity, med, 1.0, "info (quick: the first 50 periods, a "
                          "transient)", "INFO", note=note))
    else:
        rows.append(Check("fig6_flux", quantity, med, 1.0, "0.5-2 (roughly binomial)",
                          verdict(0.5 <= med <= 2.0), note=note))
    u = F.uncertainty or {}
    phi = F.capacity * GRAIN_VOLUME / COMPARTMENT_VOLUME
    note = (f"C1={F.c1:.3g} C2={F.c2:.3g} p={F.p:.3g} +-{u.get('p', float('nan')):.2g}; "
            f"N_m +-{u.get('capacity', float('nan')):.0f} (fit)")
    if ctx.quick:
        rows.append(Check("fig6_flux", "N_m (fit)", F.capacity, PAPER_NM,
                          "info (quick: 2 runs, 50 periods, fillings <= ~1200)",
                          "INFO", note=note))
    else:
        # +-25 %: the minimum of F sits on a long, nearly flat plateau, so N_m is ill-conditioned
        # (the fit's own standard error is of this order) and fillings near N_m are seen only
        # in the few runs with N > 3000
        ok = within(F.capacity, PAPER_NM, 0.25 * PAPER_NM)
        rows.append(Check("fig6_flux", "N_m (fit)", F.capacity, PAPER_NM, "+-25 %",
                          verdict(ok, known_difference=True), note=note))
    rows.append(Check("fig6_flux", "packing fraction of N_m in Lambda^2 (L+2A) = 15x15x60 mm^3", phi, 0.19,
                      "info", "INFO", note="the paper's 19 % matches 15x15x35 mm^3 (L = 25 mm); "
                      "2849 grains in 15x15x60 mm^3 is 11 %"))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    sel = cnt >= 5
    a1.plot(n[sel], stats.mean_outflow[sel], "k.", ms=2, label="<X_n> (MD)")
    # the fit drawn over the measured fillings and a little beyond (past 2 N_m it is the
    # paper's unmeasured extrapolation, which would squash the data)
    x = np.linspace(1, max(1.15 * n[sel].max(), 1.1 * F.capacity), 800)
    a1.plot(x, F(x), color="tab:blue", label="fit F(n), Eqs. 8-9")
    a1.axvline(F.capacity, color="grey", ls="--", lw=0.8, label=f"N_m = {F.capacity:.0f}")
    a1.set_ylabel("<X_n> [grains/period]")
    a1.legend(fontsize="small")
    a2.plot(n[sel], p[sel], "k.", ms=2, label="p_n (MD)")
    a2.plot(x, F.escape_probability(x), color="tab:green", label="fit p*_n")
    a2.set_xlabel("n")
    a2.set_xlim(0, x[-1])
    a2.set_ylabel("p_n")
    a2.legend(fontsize="small")
    ctx.save(fig, "fig6_flux")
    return rows
