"""mixture_segregation: a binary mixture in one compartment between two pistons in microgravity.

Published (Opsomer, Noirhomme, Vandewalle, Falcon and Merminod, npj Microgravity 3, 1 (2017),
docs/literature_mixtures.md section 5a): parabolic-flight experiments on dilute binary
mixtures at volume fractions phi = 3-17 % show that clustering can trigger segregation, and
layered structures appear in the bulk. Their four regimes, thresholds, beads and cell could not
be read (NOT FOUND): the form is compared and our numbers are given for theirs.

Setup: one compartment of the criterion (SPEC section 4: Lambda = 15 mm, L = 25 mm, A = 5 mm,
10 Hz, no partition), ``edmd.Grains.paper``'s material, small R = 0.5 mm and large R = 1 mm in
equal volumes, filling :data:`FRACTIONS` of the volume between the pistons at their mean
positions (phi as Opsomer et al. define it with the cell volume); uniform starts, seeds 1-3,
:data:`PERIODS` periods. From position snapshots every 25 periods over the last third, each species' profile along z
(10 bins between the pistons' mean positions):

- the clustering index: the share of all grains in the middle 40 % of the gap (0.4 when
  uniform);
- the segregation index: the large grains' share there minus the small grains' (0 when mixed;
  > 0 with the large in the core, < 0 with them at the pistons);
- the state from the clustering index: a core cluster from 0.6, slabs at the pistons below 0.15
  (named after the full runs: at 5 % every grain sat at the pistons), a gas between.

Criteria, fixed before the full runs (the published form): the mixture clusters at the largest
fractions (clustering index >= 0.6, where a uniform gas gives 0.4) and is a gas at the smallest
(< 0.5); the segregation index is larger where it clusters than in the gas (the largest
fraction's against the smallest's, by more than three standard errors over seeds). The quick
mode (slow tier): 3 and 12 %, one seed, 100 periods, every row INFO.
"""
from __future__ import annotations

import math

import numpy as np

from ._common import ONE_COMPARTMENT, Check, Context, recorded, verdict
from ._mixtures import LARGE, MIDDLE, SMALL, counts, mean_err
from ._records import MIXTURE_BINS, mixture_parameters, spec, species_summary

FRACTIONS = (0.03, 0.05, 0.08, 0.12, 0.17)
SEEDS, PERIODS = (1, 2, 3), 600
QUICK = {"fractions": (0.03, 0.12), "seeds": (1,), "periods": 100}
#: Clustered from this clustering index (uniform: 0.4); a gas below GAS.
CLUSTERED, GAS = 0.6, 0.5
#: Below this clustering index the grains are at the pistons: a slab bouncing between them (the
#: snapshots, every 25 periods, alternate the parity of the period, so both pistons show).
AT_PISTONS = 0.15


def regime_of(cluster: float) -> str:
    """The name of a state from its clustering index."""
    if cluster >= CLUSTERED:
        return "core cluster"
    return "slabs at the pistons" if cluster < AT_PISTONS else "gas"


def plan(ctx: Context) -> list:
    """The runs: (fraction, seed, RunSpec)."""
    import edmd
    q = QUICK if ctx.quick else {"fractions": FRACTIONS, "seeds": SEEDS, "periods": PERIODS}
    cell = edmd.SpaceGrainsCell(**ONE_COMPARTMENT)
    out = []
    for phi in q["fractions"]:
        ns, nl = counts(phi, cell)
        mix = edmd.Mixture([edmd.Grains(n_grains=ns, radius=SMALL, **ctx.grains),
                            edmd.Grains(n_grains=nl, radius=LARGE, **ctx.grains)])
        params = {**ONE_COMPARTMENT, **mixture_parameters(mix)}
        out += [(phi, s, spec("mixture_cell", params, s, q["periods"])) for s in q["seeds"]]
    return out


def indices(profile, counts_) -> tuple[float, float]:
    """(clustering index, segregation index) of a (2, bins) profile of the small and the large
    grains (each species' shares per bin), the species holding ``counts_`` grains."""
    middle = np.asarray(profile)[:, MIDDLE].sum(axis=1)
    return float(middle @ counts_ / np.sum(counts_)), float(middle[1] - middle[0])


def run(ctx: Context) -> list[Check]:
    found, row = recorded(ctx, "mixture_segregation", plan(ctx), reduce=species_summary)
    rows = [row]
    if not found:
        return rows
    cases = {}
    for phi in sorted({phi for phi, *_ in found}):
        recs = [rec for p, _s, rec in found if p == phi]
        counts_ = np.asarray(recs[0]["species_fillings"][0], float).sum(axis=0)
        middle = np.array([np.asarray(r["species_profile"])[:, MIDDLE].sum(axis=1) for r in recs])
        cluster, segregation = zip(*(indices(r["species_profile"], counts_) for r in recs))
        cases[phi] = {"cluster": mean_err(cluster), "segregation": mean_err(segregation),
                      "profile": np.mean([r["species_profile"] for r in recs], axis=0),
                      "counts": counts_}
        rows.append(Check("mixture_segregation", f"phi = {100 * phi:g} % ({int(counts_[0])} + "
                          f"{int(counts_[1])}): clustering index, segregation index",
                          (cases[phi]["cluster"], cases[phi]["segregation"]),
                          "gas, clustering, segregation (Opsomer et al. 2017: thresholds NOT FOUND)",
                          "mean +- standard error over seeds", "INFO",
                          note=f"{regime_of(cases[phi]['cluster'][0])}; middle 40 %: small "
                          f"{middle[:, 0].mean():.3f}, large {middle[:, 1].mean():.3f}"))
    lo, hi = cases[min(cases)], cases[max(cases)]
    info = ctx.quick or len(cases) < 2
    rows.append(Check("mixture_segregation", "clustering index at the smallest and the largest fraction",
                      (lo["cluster"][0], hi["cluster"][0]), f"gas (< {GAS}), clustered (>= {CLUSTERED})",
                      "the published form", "INFO" if info else verdict(
                          lo["cluster"][0] < GAS and hi["cluster"][0] >= CLUSTERED)))
    gap = hi["segregation"][0] - lo["segregation"][0]
    err = math.hypot(hi["segregation"][1], lo["segregation"][1])
    rows.append(Check("mixture_segregation", "segregation index, the largest fraction's minus the "
                      "smallest's", gap, "> 0: clustering triggers segregation",
                      "more than 3 standard errors", "INFO" if info else verdict(gap > 3 * err),
                      note=f"+- {err:.3f}"))
    ctx.save(plot(cases), "mixture_segregation")
    return rows


def plot(cases: dict):
    """The two indices against phi, and each species' profile at every phi; returns the Figure."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.8), layout="constrained")
    phis = sorted(cases)
    x = [100 * p for p in phis]
    ax = axes[0]
    for key, label in (("cluster", "clustering index (all grains in the middle 40 %)"),
                       ("segregation", "segregation index (large - small there)")):
        ax.errorbar(x, [cases[p][key][0] for p in phis], [cases[p][key][1] for p in phis],
                    fmt="o-", capsize=3, label=label)
    ax.axhline(0.4, color="0.6", lw=0.8, ls=":")
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xlabel("volume fraction phi [%]")
    ax.legend(fontsize="x-small")
    ax.set_title("one compartment, small + large in equal volumes", fontsize="small")
    z = (np.arange(MIXTURE_BINS) + 0.5) / MIXTURE_BINS
    for ax, s, name in ((axes[1], 0, "small (R 0.5 mm)"), (axes[2], 1, "large (R 1 mm)")):
        for i, p in enumerate(phis):
            ax.plot(z, cases[p]["profile"][s], "o-", ms=3, color=plt.cm.viridis(i / max(len(phis) - 1, 1)),
                    label=f"phi {100 * p:g} %")
        ax.set_xlabel("height between the pistons (0 to 1)")
        ax.set_ylabel("share of the species per bin")
        ax.set_title(name, fontsize="small")
        ax.legend(fontsize="x-small")
    return fig
