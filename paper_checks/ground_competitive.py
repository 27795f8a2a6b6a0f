"""ground_competitive: competitive clustering of small and large grains in Eggers' box.

Published (Mikkelsen, van der Meer, van der Weele and Lohse, PRL 89, 214301 (2002): abstract
and the authors' pages, docs/literature_mixtures.md section 3): a bidisperse gas in two
compartments clusters competitively; at strong (moderate) shaking the cluster forms in the
compartment that initially holds mainly the large particles, at weak (mild) shaking in the one
that holds mainly the small ones, and a flux model explains it. Their beads, numbers, shaking
and the reversal point could not be read (NOT FOUND): the form is compared, and our numbers
are given for theirs to be set beside.

Setup: ``edmd.ShakenBox``'s defaults (two 25 x 25 mm compartments side by side, 200 mm high, a
partition 30 mm high, A = 1.25 mm) shaken at f = 30-120 Hz (Gamma = A (2 pi f)^2 / g from 4.5
to 72); glass grains of ``edmd.Grains.paper``'s material, small R = 0.5 mm and large R = 1 mm,
equal volumes of the two (N_s = 8 N_l): (N_s, N_l) = (600, 75) and (900, 112). The start: the
"large side" (compartment 1) holds every large grain and a quarter of the small ones, the
"small side" (compartment 2) the other three quarters.

1. MD: three seeds, :data:`PERIODS` periods; the state is the large side's share s_L of all
   grains over the last third: the cluster is on the large side for s_L > 0.6, on the small
   side below 0.4, none between.
2. The flux of each species, F_s(n_s, n_l) and F_l(n_s, n_l), measured at each f from those
   runs and from two more starts (all grains on the small side; uniform), pooled after the
   first 20 periods (``reduced.species_outflows``), binned in (n_s, n_l); two models of it
   (``paper_checks._mixtures``): ``reduced.EggersMixtureFlux`` fitted, and the binned
   outflows as a table (``reduced.TabulatedSpeciesFlux``, no law's form, added after the
   full MD runs and held to the same criteria); the two-species iterative model (binomial,
   200 realisations) from MD's start for MD's periods, classified the same way.
3. The reversal: the shaking where s_L crosses 1/2 from below, from MD and from the model.

Criteria, fixed before the full runs: MD shows the published reversal (the small side at the
weakest shaking where a cluster forms, the large side at a stronger one) for both compositions;
the model classes at least 75 % of the (f, composition) cases as MD does; its reversal within
one step of the frequency grid of MD's. The quick mode (slow tier): (600, 75) at f = 40 and
60 Hz, one seed, 150 periods, every row INFO.
"""
from __future__ import annotations

import math

import numpy as np

from edmd import ShakenBox

from . import _ground as gd
from ._common import Check, Context, recorded, verdict
from ._mixtures import LARGE, MODELS, SMALL, realisations, species_laws
from ._records import mixture_parameters, spec, species_summary

FREQUENCIES = (30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 120.0)
COMPOSITIONS = ((600, 75), (900, 112))
SEEDS, PERIODS = (1, 2, 3), 900
QUICK = {"frequencies": (40.0, 60.0), "compositions": ((600, 75),), "seeds": (1,), "periods": 150}
#: The large side's share of the grains above which the cluster is there (below 1 - CLUSTER:
#: on the small side).
CLUSTER = 0.6
REALISATIONS = 200


def gamma(frequency: float) -> float:
    """Gamma = A (2 pi f)^2 / g of the box at ``frequency`` [Hz]."""
    return gd.gamma(ShakenBox().amplitude, frequency)


def starts(ns: int, nl: int) -> dict:
    """The starts (compartments x species): MD's competitive start and the flux runs' two."""
    return {"competitive": ((ns // 4, nl), (ns - ns // 4, 0)), "small side": ((0, 0), (ns, nl)),
            "uniform": None}


def plan(ctx: Context) -> list:
    """The runs: (f, composition, start, seed, RunSpec)."""
    q = QUICK if ctx.quick else {"frequencies": FREQUENCIES, "compositions": COMPOSITIONS,
                                  "seeds": SEEDS, "periods": PERIODS}
    import edmd
    out = []
    for f in q["frequencies"]:
        for ns, nl in q["compositions"]:
            mix = edmd.Mixture([edmd.Grains(n_grains=ns, radius=SMALL, **ctx.grains),
                                edmd.Grains(n_grains=nl, radius=LARGE, **ctx.grains)])
            base = {**gd.geometry(2, ShakenBox().amplitude, frequency=f), **mixture_parameters(mix)}
            for name, fill in starts(ns, nl).items():
                seeds = q["seeds"] if name == "competitive" else q["seeds"][:1]
                p = base if fill is None else {**base, "fillings": fill}
                out += [(f, (ns, nl), name, s, spec("cell", p, s, q["periods"])) for s in seeds]
    return out


def classify(share_large_side: float) -> str:
    """Where the cluster is from the large side's share of all grains."""
    if share_large_side > CLUSTER:
        return "large side"
    if share_large_side < 1 - CLUSTER:
        return "small side"
    return "none"


def large_side_share(species_fillings) -> float:
    """Mean share of all grains on the large side (compartment 1) over the last third."""
    f = np.asarray(species_fillings, dtype=float).sum(axis=-1)
    last = f[-max(1, len(f) // 3):]
    return float(np.mean(last[:, 0] / last.sum(axis=1)))


def model_share(F, start, periods: int, seed: int = 1) -> tuple[float, float]:
    """(mean, spread over realisations) of the large side's share in the two-species
    iterative model from ``start`` (K, S) for ``periods`` periods."""
    runs = realisations(F, gd.flux_matrix(2), start, periods, REALISATIONS, seed=seed)
    shares = np.array([large_side_share(r) for r in runs])
    return float(shares.mean()), float(shares.std())


def reversal(freqs, shares) -> float:
    """The frequency where the large side's share first crosses 1/2 upwards after having been
    below 1 - CLUSTER (a cluster on the small side), linear between grid points; nan if none."""
    seen_small = False
    for k in range(len(freqs)):
        if shares[k] < 1 - CLUSTER:
            seen_small = True
        if seen_small and k > 0 and shares[k - 1] < 0.5 <= shares[k]:
            a, b = shares[k - 1], shares[k]
            return float(freqs[k - 1] + (0.5 - a) * (freqs[k] - freqs[k - 1]) / (b - a))
    return math.nan


def run(ctx: Context) -> list[Check]:
    found, row = recorded(ctx, "ground_competitive", plan(ctx), reduce=species_summary)
    rows = [row]
    info = ctx.quick
    cases, agree = {}, {name: [] for name in MODELS}
    for (f, comp) in sorted({(f, c) for f, c, *_ in found}):
        mine = [rec for ff, c, _n, _s, rec in found if (ff, c) == (f, comp)]
        md = [large_side_share(rec["species_fillings"]) for ff, c, name, _s, rec in found
              if (ff, c, name) == (f, comp, "competitive")]
        laws = species_laws(mine, gd.SETTLE)
        start = np.array(starts(*comp)["competitive"], float)
        periods = len(mine[0]["species_fillings"]) - 1
        models = {name: model_share(F, start, periods) for name, (F, _t) in laws.items()}
        cases[(f, comp)] = {"md": md, "models": {name: m[0] for name, m in models.items()}}
        for name, (share, _spread) in models.items():
            agree[name].append(classify(float(np.mean(md))) == classify(share))
        rows.append(Check("ground_competitive",
                          f"N = {comp[0]} + {comp[1]}, f = {f:g} Hz (Gamma {gamma(f):.1f}): the large "
                          "side's share, MD (seeds) and the two-species models",
                          (tuple(md), tuple(m[0] for m in models.values())),
                          "small side at weak, large side at strong shaking",
                          f"cluster beyond {CLUSTER} / {1 - CLUSTER:.1f}", "INFO",
                          note=f"MD: {classify(float(np.mean(md)))} (seeds: "
                          f"{', '.join(classify(x) for x in md)}); " + "; ".join(
                              f"{name}: {classify(share)} (+- {spread:.2f} over {REALISATIONS}; "
                              f"{laws[name][1]})" for name, (share, spread) in models.items())))
    for comp in sorted({c for _f, c in cases}):
        freqs = [f for f, c in sorted(cases) if c == comp]
        md = [float(np.mean(cases[(f, comp)]["md"])) for f in freqs]
        classes = [classify(s) for s in md]
        shown = "small side" in classes and "large side" in classes[classes.index("small side"):]
        rows.append(Check("ground_competitive", f"N = {comp[0]} + {comp[1]}: MD's cluster from weak "
                          "to strong shaking", ", ".join(classes),
                          "small side, then large side (Mikkelsen et al. 2002)",
                          "the order of the published reversal",
                          "INFO" if info else verdict(shown, known_difference=True),
                          note="seeds on the large side: " + ", ".join(
                              f"{f:g} Hz {sum(classify(x) == 'large side' for x in cases[(f, comp)]['md'])}"
                              f"/{len(cases[(f, comp)]['md'])}" for f in freqs)))
        step = max(np.diff(freqs)) if len(freqs) > 1 else math.nan
        r_md = reversal(freqs, md)
        for name in MODELS:
            r_model = reversal(freqs, [cases[(f, comp)]["models"][name] for f in freqs])
            rows.append(Check("ground_competitive", f"N = {comp[0]} + {comp[1]}: the reversal [Hz], MD "
                              f"and the {name}", (r_md, r_model), "NOT FOUND (the paper's value)",
                              f"within {step:g} Hz of MD", "INFO" if info else verdict(
                                  math.isfinite(r_md) and math.isfinite(r_model)
                                  and abs(r_md - r_model) <= step),
                              note=f"Gamma {gamma(r_md):.1f} (MD)" if math.isfinite(r_md) else ""))
    for name in MODELS:
        a = agree[name]
        rows.append(Check("ground_competitive", f"cases the {name} classes as MD does",
                          sum(a) / len(a), ">= 0.75", "fixed before the runs" if name == MODELS[0] else
                          "the same (this model added after the MD runs, before its numbers)",
                          "INFO" if info else verdict(sum(a) / len(a) >= 0.75)))
    ctx.save(plot(cases), "ground_competitive")
    return rows


def plot(cases: dict):
    """The large side's share against the shaking frequency, MD seeds and the model, per
    composition; returns the Figure."""
    import matplotlib.pyplot as plt
    comps = sorted({c for _f, c in cases})
    fig, axes = plt.subplots(1, len(comps), figsize=(4.6 * len(comps), 3.6), squeeze=False,
                             layout="constrained")
    for ax, comp in zip(axes[0], comps):
        freqs = [f for f, c in sorted(cases) if c == comp]
        for f in freqs:
            md = cases[(f, comp)]["md"]
            ax.plot([f] * len(md), md, "o", color="C0", ms=4, alpha=0.7,
                    label="MD (each seed)" if f == freqs[0] else None)
        for name, style, colour in zip(MODELS, ("s--", "^:"), ("C3", "C2")):
            ax.plot(freqs, [cases[(f, comp)]["models"][name] for f in freqs], style, color=colour,
                    label=f"two-species model, {name}")
        for y in (CLUSTER, 1 - CLUSTER):
            ax.axhline(y, color="0.6", lw=0.8, ls=":")
        ax.axhline(0.5, color="0.3", lw=0.8)
        ax.set_ylim(0, 1)
        ax.set_xlabel("shaking frequency f [Hz] (A = 1.25 mm)")
        ax.set_ylabel("share of all grains on the large side")
        ax.set_title(f"{comp[0]} small (R 0.5 mm) + {comp[1]} large (R 1 mm)", fontsize="small")
        ax.legend(fontsize="x-small", loc="center left")
    return fig
