"""mixture_cell: a binary mixture in the paper's four-compartment cell: does the trap sort?

Published: nothing. The microgravity campaigns filled their cells to 3-17 % by volume with
binary mixtures (Opsomer et al., npj Microgravity 3, 1 (2017), one compartment), and no
compartmentalised binary mixture in microgravity is reported (docs/literature_mixtures.md):
every number here is a prediction, for a parabolic-flight cell to test.

Setup: the paper's cell (``edmd.SpaceGrainsCell``) with ``edmd.Grains.paper``'s material, small
grains R = 0.5 mm and large ones R = 1 mm in equal volumes (N_s = 8 N_l), filling
:data:`FRACTIONS` of the volume between the pistons at their mean positions; uniform
starts, seeds 1-3, :data:`PERIODS` periods.

Measured in MD, per fraction (means over seeds with their standard errors):
1. each species' regime over the last 50 periods (``regime`` of its own shares);
2. the composition: the large grains' share of the grains in the fullest compartment against
   in the three others (a sorting trap makes them differ);
3. each species' mobility: the grains of the species that change compartment per grain and
   period, over the last third;
4. the layering: each species' share in the middle 40 % of the gap between the pistons, from
   position snapshots every 25 periods over the last third (``species_profile``);
5. the time to trap: the first period where one compartment holds 0.4 of the small grains.

The models (``paper_checks._mixtures``): ``reduced.EggersMixtureFlux`` fitted to the outflows
of every run pooled (after the first :data:`SETTLE` periods), and the same outflows as a table
(``reduced.TabulatedSpeciesFlux``: no law's form); the flux matrix C measured from the runs'
transitions (symmetrised as for one species); the two-species iterative model (binomial,
:data:`REALISATIONS` realisations) from the uniform start for MD's periods, read the same way.

Criteria, fixed before the full runs: the fitted law gives the small grains' majority regime of
MD at no fewer than all but one of the fractions (the table, added after the MD runs and before
its numbers were seen, is held to the same); every other row is INFO (a prediction). The quick
mode (slow tier): 2 and 5 %, one seed, 60 periods, every row INFO.
"""
from __future__ import annotations

import math

import numpy as np

from ._common import PAPER_CELL, TRAP_SHARE, Check, Context, fmt, recorded, regime, symmetrised, verdict
from ._mixtures import LARGE, MIDDLE, MODELS, SMALL, counts, majority, mean_err, nanmedian, realisations, species_laws
from ._records import MIXTURE_BINS, mixture_parameters, spec, species_summary

#: Filled fractions of the cell's volume (the small and the large grains half each).
FRACTIONS = (0.02, 0.03, 0.05, 0.08, 0.1)
SEEDS, PERIODS = (1, 2, 3), 1200
QUICK = {"fractions": (0.02, 0.05), "seeds": (1,), "periods": 60}
#: Periods left out of the flux fit (the start's relaxation).
SETTLE = 20
REALISATIONS = 100


def plan(ctx: Context) -> list:
    """The runs: (fraction, seed, RunSpec)."""
    import edmd
    q = QUICK if ctx.quick else {"fractions": FRACTIONS, "seeds": SEEDS, "periods": PERIODS}
    out = []
    for phi in q["fractions"]:
        ns, nl = counts(phi)
        mix = edmd.Mixture([edmd.Grains(n_grains=ns, radius=SMALL, **ctx.grains),
                            edmd.Grains(n_grains=nl, radius=LARGE, **ctx.grains)])
        params = {**PAPER_CELL, **mixture_parameters(mix)}
        out += [(phi, s, spec("mixture_cell", params, s, q["periods"])) for s in q["seeds"]]
    return out


def species_shares(species_fillings, last: int = 50) -> np.ndarray:
    """(K, S) shares of each species per compartment, averaged over the last ``last`` periods."""
    f = np.asarray(species_fillings, dtype=float)
    tail = f[-min(last, len(f)):].mean(axis=0)
    return tail / f[0].sum(axis=0)


def composition(species_fillings, last: int = 50) -> tuple[float, float]:
    """The large grains' share of the grains (by number) in the fullest compartment and in the
    others, over the last ``last`` periods."""
    tail = np.asarray(species_fillings, dtype=float)[-min(last, len(species_fillings)):].mean(axis=0)
    full = int(np.argmax(tail.sum(axis=1)))
    rest = np.delete(tail, full, axis=0).sum(axis=0)
    return float(tail[full, 1] / tail[full].sum()), float(rest[1] / rest.sum())


def mobility(species_fillings, species_transitions) -> np.ndarray:
    """(S,) grains of each species changing compartment per grain and period, last third."""
    tr = np.asarray(species_transitions, dtype=float)
    tr = tr[-max(1, len(tr) // 3):]
    moved = tr.sum(axis=(1, 2)) - np.einsum("tkks->ts", tr)
    return moved.mean(axis=0) / np.asarray(species_fillings[0], float).sum(axis=0)


def trap_period(species_fillings, species: int = 0) -> float:
    """The first period where one compartment holds TRAP_SHARE of the species (nan: never)."""
    f = np.asarray(species_fillings, dtype=float)[:, :, species]
    hit = np.flatnonzero(f.max(axis=1) >= TRAP_SHARE * f[0].sum())
    return float(hit[0]) if hit.size else math.nan


def measure(rec) -> dict:
    """The measures of one run (a mixture_cell record) or one model realisation (with
    ``species_fillings`` and ``species_transitions``; ``species_profile`` if recorded)."""
    sf, st = rec["species_fillings"], rec["species_transitions"]
    shares = species_shares(sf)
    out = {"regimes": [regime(shares[:, s]) for s in range(shares.shape[1])],
           "composition": composition(sf), "mobility": mobility(sf, st),
           "trap": trap_period(sf), "shares": np.sort(shares, axis=0)[::-1]}
    if "species_profile" in rec:
        out["profile"] = np.asarray(rec["species_profile"])
        out["middle"] = out["profile"][:, MIDDLE].sum(axis=1)
    return out


def flux_matrix(records):
    """C from the records' transitions (all species), symmetrised as for one species."""
    import reduced
    return symmetrised(reduced.estimate_flux_matrix([np.asarray(r["species_transitions"]).sum(axis=-1)
                                                     for r in records]))[0]


def model_runs(F, C, start, periods: int) -> list[dict]:
    """The iterative model's realisations from ``start`` (K, S) as records."""
    fill, trans = realisations(F, C, start, periods, REALISATIONS, transitions=True)
    return [{"species_fillings": f, "species_transitions": t} for f, t in zip(fill, trans)]


def run(ctx: Context) -> list[Check]:
    found, row = recorded(ctx, "mixture_cell", plan(ctx), reduce=species_summary)
    rows = [row]
    if not found:
        return rows
    periods = len(found[0][2]["species_fillings"]) - 1
    laws = species_laws([rec for *_, rec in found], min(SETTLE, periods // 3))
    C = flux_matrix([rec for *_, rec in found])
    for name, (_F, text) in laws.items():
        rows.append(Check("mixture_cell", f"the two-species model, {name}, from every run", text,
                          "NOT FOUND (no published cell)", "measured", "INFO",
                          note=f"C side share {C[0, 1] / -C[0, 0]:.3f}"))
    info = ctx.quick
    cases, agree = {}, {name: [] for name in MODELS}
    for phi in sorted({phi for phi, *_ in found}):
        md = [measure(rec) for p, _s, rec in found if p == phi]
        ns, nl = counts(phi)
        start = np.rint(np.array([[ns / 4, nl / 4]] * 4))
        models = {name: [measure(r) for r in model_runs(F, C, start, periods)]
                  for name, (F, _t) in laws.items()}
        cases[phi] = {"md": md, "models": models}
        tag = f"phi = {100 * phi:g} % ({ns} + {nl})"

        def said(text):
            return "; ".join(f"{name}: {text(ms)}" for name, ms in models.items())

        for name, ms in models.items():
            agree[name].append(majority(m["regimes"][0] for m in md) == majority(m["regimes"][0] for m in ms))
        rows.append(Check("mixture_cell", f"{tag}: regime of the small, of the large grains (MD seeds)",
                          "; ".join(f"{a} / {b}" for a, b in (m["regimes"] for m in md)),
                          "NOT FOUND (a prediction)", "last 50 periods", "INFO",
                          note=said(lambda ms: f"{majority(m['regimes'][0] for m in ms)} / "
                                    f"{majority(m['regimes'][1] for m in ms)}")
                          + f" (majorities of {REALISATIONS})"))
        rows.append(Check("mixture_cell", f"{tag}: large grains' share in the fullest compartment, "
                          "in the others", (mean_err([m["composition"][0] for m in md]),
                                            mean_err([m["composition"][1] for m in md])),
                          f"{nl / (ns + nl):.3f} overall", "mean +- standard error over seeds", "INFO",
                          note=said(lambda ms: fmt(tuple(np.mean(
                              [m["composition"] for m in ms], axis=0))))))
        rows.append(Check("mixture_cell", f"{tag}: grains changing compartment per grain and period, "
                          "small and large (last third)",
                          tuple(np.mean([m["mobility"] for m in md], axis=0)), "NOT FOUND",
                          "mean over seeds", "INFO",
                          note=said(lambda ms: fmt(tuple(np.mean([m["mobility"] for m in ms],
                                                                             axis=0))))))
        rows.append(Check("mixture_cell", f"{tag}: share in the middle 40 % between the pistons, small "
                          "and large", tuple(np.mean([m["middle"] for m in md], axis=0)),
                          "0.4 each if unlayered", "mean over seeds (snapshots of the last third)", "INFO"))
        rows.append(Check("mixture_cell", f"{tag}: first period with {TRAP_SHARE} of the small grains "
                          "in one compartment", tuple(m["trap"] for m in md), "NOT FOUND",
                          "per seed (nan: never)", "INFO",
                          note=said(lambda ms: "median " + fmt(nanmedian([m["trap"] for m in ms])))))
    for name in MODELS:
        a = agree[name]
        rows.append(Check("mixture_cell", f"fractions where the {name} gives MD's regime of the small grains",
                          f"{sum(a)} of {len(a)}", f">= {len(a) - 1}",
                          "fixed before the runs" if name == MODELS[0] else
                          "the same (this model added after the MD runs, before its numbers)",
                          "INFO" if info else verdict(sum(a) >= len(a) - 1)))
    ctx.save(plot(cases, periods), "mixture_cell")
    return rows


def plot(cases: dict, periods: int):
    """Each species' sorted shares against the filled fraction (MD seeds, model), the large
    grains' share in the fullest compartment against in the others, and each species' profile
    between the pistons at the largest fraction; returns the Figure."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8), layout="constrained")
    phis = sorted(cases)
    x = [100 * p for p in phis]
    for s, (ax, name) in enumerate(zip(axes[:2], ("small (R 0.5 mm)", "large (R 1 mm)"))):
        for k in range(4):
            md = [[m["shares"][k, s] for m in cases[p]["md"]] for p in phis]
            for xi, vals in zip(x, md):
                ax.plot([xi] * len(vals), vals, "o", color=f"C{k}", ms=4, alpha=0.7,
                        label=f"MD, {k + 1}. fullest" if xi == x[0] else None)
            for model, ls in zip(MODELS, ("--", ":")):
                ax.plot(x, [np.mean([m["shares"][k, s] for m in cases[p]["models"][model]]) for p in phis],
                        ls, color=f"C{k}", lw=1)
        ax.set_ylim(0, 1)
        ax.set_xlabel("filled fraction of the cell [%]")
        ax.set_ylabel(f"share of the {name.split()[0]} grains")
        ax.set_title(f"{name}: MD (dots), fitted law (dashed), table (dotted)", fontsize="small")
        ax.legend(fontsize="x-small")
    ax = axes[2]
    for j, (label, marker) in enumerate((("fullest compartment", "o"), ("the others", "s"))):
        vals = [mean_err([m["composition"][j] for m in cases[p]["md"]]) for p in phis]
        ax.errorbar(x, [v[0] for v in vals], [v[1] for v in vals], fmt=marker + "-",
                    label=f"MD, {label}", capsize=3)
        for name, ls in zip(MODELS, ("--", ":")):
            ax.plot(x, [np.mean([m["composition"][j] for m in cases[p]["models"][name]]) for p in phis],
                    marker + ls, mfc="none", color=f"C{j}", label=f"{name}, {label}")
    ax.set_xlabel("filled fraction of the cell [%]")
    ax.set_ylabel("large grains' share by number")
    ax.set_title(f"does the trap sort? (last 50 of {periods} periods)", fontsize="small")
    ax.legend(fontsize="x-small")
    ax = axes[3]
    top = phis[-1]
    z = (np.arange(MIXTURE_BINS) + 0.5) / MIXTURE_BINS
    profile = np.mean([m["profile"] for m in cases[top]["md"]], axis=0)
    for s, name in enumerate(("small", "large")):
        ax.plot(z, profile[s], "o-", label=f"{name} ({profile[s, MIDDLE].sum():.2f} in the middle 40 %)")
    ax.set_xlabel("height between the pistons (0 to 1)")
    ax.set_ylabel("share of the species per bin")
    ax.set_title(f"profiles at {100 * top:g} % (MD, last third)", fontsize="small")
    ax.legend(fontsize="x-small")
    return fig
