"""fig4_fillings: N = 4200, 1200 periods: MD fillings against time, the iterative model and the
asymptotic states on the same plot (paper Fig. 4: two traps, in diagonal compartments).

MD: the paper's cell from a uniform random start (full: 1200 periods; quick: the 50-period
run of the shared sweep). The iterative model starts from the MD's initial fillings; the
asymptotic states are the stable stationary states at N = 4200. F and C: measured (full) or
the example flux and Eq. (10) (quick).
"""
from __future__ import annotations

import numpy as np

from ._common import DIAGONAL_PAIRS, Check, Context, fig4_run, final_shares, model_inputs, regime, verdict


def run(ctx: Context) -> list[Check]:
    import matplotlib.pyplot as plt

    import reduced
    md = fig4_run(ctx)
    f = md["fillings"]
    n = int(f[0].sum())
    F, C, source = model_inputs(ctx)
    it = reduced.iterate(F, C, f[0].astype(float), n_steps=len(f) - 1, seed=4)
    stable = [s for s in reduced.stationary_states(F, C, float(n)) if s.stable]
    levels = sorted({round(float(x), 1) for s in stable for x in s.fillings})
    rows = []
    ok = bool(np.all(f.sum(axis=1) == n))
    rows.append(Check("fig4_fillings", "MD fillings sum to N at every period", ok, True, "exact", verdict(ok)))
    md_reg = regime(final_shares(md))
    it_reg = regime(it.fillings[0, -50:].mean(axis=0) / n)
    two_diag = [s for s in stable if regime(s.fillings / n) == "two traps"
                and tuple(sorted(np.argsort(s.fillings)[-2:].tolist())) in DIAGONAL_PAIRS]
    if ctx.quick:
        rows.append(Check("fig4_fillings", "MD regime after 50 periods", md_reg, "two traps",
                          "info (quick: 50 of 1200 periods)", "INFO"))
        rows.append(Check("fig4_fillings", "stable states at N=4200", len(stable), "two diagonal traps",
                          "info", "INFO", note=f"{source}: levels {levels}"))
    else:
        top = tuple(sorted(np.argsort(final_shares(md))[-2:].tolist()))
        ok = md_reg == "two traps" and top in DIAGONAL_PAIRS
        rows.append(Check("fig4_fillings", "MD final state (last 50 of 1200 periods)", f"{md_reg} {top}",
                          "two traps, diagonal", "regime and pair", verdict(ok, known_difference=True)))
        rows.append(Check("fig4_fillings", "theory at N=4200 has stable two diagonal traps", len(two_diag) > 0,
                          True, "exists", verdict(len(two_diag) > 0, known_difference=True), note=source))
        rows.append(Check("fig4_fillings", "iterative model regime after 1200 steps", it_reg, md_reg,
                          "info", "INFO"))
    fig, ax = plt.subplots(figsize=(7, 4))
    t = np.arange(len(f))
    for c in range(f.shape[1]):
        ax.plot(t, f[:, c], color="k", lw=1, label="MD" if c == 0 else None)
        ax.plot(t, it.fillings[0, :, c], color="0.75", lw=1, label="IT" if c == 0 else None)
    for k, lv in enumerate(levels):
        ax.axhline(lv, color="0.35", lw=2, alpha=0.7, label="TH (stable)" if k == 0 else None)
    ax.set_xlabel("t / T")
    ax.set_ylabel("n_i")
    ax.legend(fontsize="small")
    ax.set_title(f"N = {n} ({source})", fontsize="small")
    ctx.save(fig, "fig4_fillings")
    return rows
