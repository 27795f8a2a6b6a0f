"""Shared pieces of the ground experiments (``ground_*``): a box shaken under gravity.

Every experiment runs the same plan: MD at several N from a uniform start and from all grains in
one compartment (resumable run files), the flux function measured in those runs (the grains
that leave a compartment per period at filling n, pooled), its fit, and the reduced model's
stable states with that F against the MD's final states. A state is summed up by its largest
compartment share s (the mean over the last half of a run of max_i n_i / N).
"""
from __future__ import annotations

import math

import numpy as np

from edmd import ShakenBox

from ._common import Context, bin_flux, run_cells

#: The box of the ground experiments, edmd.ShakenBox's defaults: compartments 25 x 25 mm side by
#: side along x, 200 mm high, shaken at 40 Hz; partitions 30 mm high from the floor (SI).
BOX = {"container": "shaken-box", **{name: getattr(ShakenBox(), name) for name in
                                     ("depth", "height", "frequency", "partition_height")}}
#: Compartment width along x [m].
COMPARTMENT = ShakenBox().compartment_size[0]
G = 9.81


def geometry(k: int, amplitude: float, **changes) -> dict:
    """The box with k compartments in a row, shaken at ``amplitude`` [m]."""
    return {**BOX, "width": k * COMPARTMENT, "compartments": (k, 1), "amplitude": amplitude,
            **changes}


def gamma(amplitude: float, frequency: float = BOX["frequency"]) -> float:
    """Gamma = A omega^2 / g of the box at ``amplitude`` [m] and ``frequency`` [Hz]."""
    return amplitude * (2 * math.pi * frequency) ** 2 / G


def runs(ctx: Context, group: str, geo: dict, ns, seeds, periods: int) -> list[dict]:
    """Runs at every N in ``ns`` and seed, from the uniform and the full start (all grains in
    compartment 0), as dicts: n, seed, start, fillings, transitions, share, seconds (records
    of :mod:`paper_checks._records`)."""
    k = geo["compartments"][0]
    specs = []
    for n in ns:
        p = ctx.parameters(geo, n)
        for s in seeds:
            specs.append((p, s))
            specs.append(({**p, "fillings": (n,) + (0,) * (k - 1)}, s))
    out = []
    for p, s, rec in run_cells(ctx, group, specs, n_periods=periods):
        f = np.asarray(rec["fillings"], dtype=float)
        out.append({"n": p["n_grains"], "seed": s, "start": "full" if "fillings" in p else "uniform",
                    "fillings": rec["fillings"].astype(np.int64),
                    "transitions": rec["transitions"].astype(np.int64),
                    "share": float(np.mean(f[len(f) // 2:].max(axis=1)) / p["n_grains"]),
                    "seconds": rec["stats"].get("wall_time_s", math.nan)})
    return out


#: Periods left out of the flux statistics at the start of every run: the start fills its
#: compartments up to the lid (200 mm), and grains fall for about 8 periods; those above the
#: partition fly over in the first periods, an outflow of the start, not of the gas.
SETTLE = 20


def flux_points(runs, width: int, weights=None):
    """<X_n> per opening pooled over ``runs`` (after the first SETTLE periods, at most a third
    of a run) in bins of ``width`` fillings: (n, mean, standard error). ``weights`` [w_i]: the
    openings of each compartment (a row's middle has two), whose outflow is divided by them
    (default: one each). A bin where no grain ever left gets the smallest error seen (it has
    no scatter)."""
    import reduced
    k = runs[0]["fillings"].shape[1]
    skip = min(SETTLE, (len(runs[0]["fillings"]) - 1) // 3)
    weights = np.ones(k) if weights is None else np.asarray(weights, dtype=float)
    n_all, sum_all, count_all = [], [], []
    for w in np.unique(weights):
        stats = reduced.flux_statistics([r["fillings"][skip:] for r in runs],
                                        [r["transitions"][skip:] for r in runs],
                                        compartments=np.flatnonzero(weights == w).tolist())
        n_all.append(stats.n_values)
        sum_all.append(stats.mean_outflow / w * stats.n_observations)
        count_all.append(stats.n_observations)
    n_all, sum_all, count_all = (np.concatenate(a) for a in (n_all, sum_all, count_all))
    ns = np.unique(n_all)
    counts = np.array([count_all[n_all == n].sum() for n in ns])
    means = np.array([sum_all[n_all == n].sum() for n in ns]) / np.maximum(counts, 1)
    n_b, m_b, s_b = bin_flux(ns, means, counts, width=width)
    s_b = np.where(s_b > 0, s_b, s_b[s_b > 0].min() if (s_b > 0).any() else 1.0)
    return n_b, m_b, s_b


def flux_matrix(k: int):
    """The row of k compartments, each partition passing F(n) of its side (per opening)."""
    import reduced
    return reduced.lattice_flux_matrix((1, k), per_opening=True)


def model_shares(F, k: int, ns) -> list[list[float]]:
    """The largest share of every stable state of the reduced model (flux F per partition, k
    compartments in a row) at each N, sorted."""
    import reduced
    C = flux_matrix(k)
    out = []
    for n in ns:
        states = [s for s in reduced.stationary_states(F, C, float(n)) if s.stable]
        out.append(sorted({round(float(s.fillings.max() / n), 6) for s in states}))
    return out


#: Normalised asymmetry (s - 1/K) / (1 - 1/K) above which a state counts as clustered (the
#: noise of an equal filling is about 0.8 / sqrt(N): 0.08 at N = 100).
CLEAR = 0.2


def asymmetry(share: float, k: int) -> float:
    """(s - 1/k) / (1 - 1/k): 0 for equal fillings, 1 for all grains in one compartment
    (|n_1 - n_2| / N for two)."""
    return (share - 1 / k) / (1 - 1 / k)


def md_brackets(runs, k: int) -> dict:
    """Where MD's states change along the N grid, as brackets (last N before, first N after):
    ``onset`` (the uniform start clusters from there), ``restable`` (it stays equal again from
    there), ``cluster`` (the full start keeps its cluster from there), ``fold`` (it no longer
    keeps it from there); a state is clustered when the
    asymmetry of its mean share over seeds is >= CLEAR (as in :func:`agreement`); nan brackets
    where the change is not seen."""
    ns = sorted({r["n"] for r in runs})

    def clustered(start):
        return [n for n in ns if asymmetry(np.mean([r["share"] for r in runs if r["n"] == n and
                                                    r["start"] == start]), k) >= CLEAR]
    u, f = clustered("uniform"), clustered("full")
    nan = (math.nan, math.nan)

    def before(n):
        i = ns.index(n)
        return ns[i - 1] if i > 0 else math.nan

    def after(n):
        i = ns.index(n)
        return ns[i + 1] if i + 1 < len(ns) else math.nan
    return {"onset": (before(u[0]), u[0]) if u else nan,
            "restable": (u[-1], after(u[-1])) if u else nan,
            "cluster": (before(f[0]), f[0]) if f else nan,
            "fold": (f[-1], after(f[-1])) if f else nan}


def model_points(F, k: int, top: float) -> dict:
    """The reduced model's N_1 (first branch point: equal fillings lose stability), N_2 (the
    next one: they regain it) and N_f (the first fold beyond N_2: the clustered states end),
    by continuation up to ``top`` grains; nan where absent."""
    import reduced
    d = reduced.bifurcation_diagram(F, flux_matrix(k), n_range=(10.0, top))
    branch = sorted(float(p.fillings.sum()) for p in d.special_points if p.kind == "branch")
    n1 = branch[0] if branch else math.nan
    n2 = branch[1] if len(branch) > 1 else math.nan
    folds = sorted(float(p.fillings.sum()) for p in d.special_points
                   if p.kind == "fold" and (not math.isfinite(n2) or p.fillings.sum() > n2))
    return {"onset": n1, "restable": n2, "fold": folds[0] if folds else math.nan}


#: A model point agrees with MD when it lies in MD's bracket widened by this share of its ends.
BRACKET_SLACK = 0.25


def in_bracket(value: float, bracket) -> bool:
    """``value`` within the bracket (lo, hi) widened by BRACKET_SLACK (an open end: only the
    known one counts)."""
    lo, hi = bracket
    if not math.isfinite(value) or not (math.isfinite(lo) or math.isfinite(hi)):
        return False
    return ((not math.isfinite(lo) or value >= lo * (1 - BRACKET_SLACK)) and
            (not math.isfinite(hi) or value <= hi * (1 + BRACKET_SLACK)))


def transition_rows(name: str, tag: str, F, runs, k: int, quick: bool) -> list:
    """Rows comparing the model's N_1, N_2, N_f with MD's brackets (see md_brackets)."""
    from ._common import Check, verdict
    md = md_brackets(runs, k)
    model = model_points(F, k, 4.0 * max(r["n"] for r in runs))
    text = {"onset": "N_1, equal fillings unstable (MD: the uniform start clusters)",
            "restable": "N_2, equal fillings stable again (MD: the uniform start stays equal)",
            "fold": "N_f, the clusters' fold (MD: the full start keeps its cluster up to)"}
    return [Check(name, f"{tag}: model {text[key]}", model[key], md[key],
                  f"in MD's bracket +- {BRACKET_SLACK:.0%}",
                  "INFO" if quick else verdict(in_bracket(model[key], md[key])))
            for key in ("onset", "restable", "fold")]


#: Share of the (N, start) cells on which the iterative model must class the state as MD does.
AGREEMENT = 0.75
#: Realisations of the iterative model per N and start.
REALISATIONS = 10


def iterative_runs(F, k: int, runs, seed: int = 1) -> list[dict]:
    """The iterative model (binomial outflows, ``reduced.iterate``) from MD's starts for MD's
    periods, REALISATIONS times at every N and start: dicts n, start, share (as ``runs``)."""
    import reduced
    C = flux_matrix(k)
    periods = len(runs[0]["fillings"]) - 1
    out = []
    for n in sorted({r["n"] for r in runs}):
        starts = {"full": [n] + [0] * (k - 1), "uniform": [n // k + (i < n % k) for i in range(k)]}
        for start, n0 in starts.items():
            f = reduced.iterate(F, C, n0, n_steps=periods, n_realisations=REALISATIONS,
                                noise="binomial", seed=seed).fillings
            shares = f[:, periods // 2:].max(axis=2).mean(axis=1) / n
            out += [{"n": n, "start": start, "share": float(x), "seed": i + 1}
                    for i, x in enumerate(shares)]
    return out


def agreement(md, model, k: int) -> tuple[float, list]:
    """Share of the (N, start) cells where the model's and MD's states (clustered: asymmetry of
    the mean share >= CLEAR) are the same, and the cells where they differ."""
    def state(rs, n, start):
        return asymmetry(np.mean([r["share"] for r in rs if r["n"] == n and r["start"] == start]),
                         k) >= CLEAR
    cells = sorted({(r["n"], r["start"]) for r in md})
    bad = [c for c in cells if state(md, *c) != state(model, *c)]
    return 1 - len(bad) / len(cells), bad


def agreement_row(name: str, tag: str, runs, model_runs, k: int, quick: bool):
    """The row of :func:`agreement`: the iterative model classes the (N, start) cells as MD."""
    from ._common import Check, verdict
    share, bad = agreement(runs, model_runs, k)
    return Check(name, f"{tag}: iterative model (binomial, this F, MD's starts and periods) "
                 "classes the (N, start) cells as MD", share, 1.0, f">= {AGREEMENT:.0%}",
                 "INFO" if quick else verdict(share >= AGREEMENT),
                 note="differ: " + ", ".join(f"{n} {s}" for n, s in bad) if bad else "")


def runtime_row(name: str, seconds: float):
    """The row of the MD runs' summed wall time."""
    from ._common import Check
    return Check(name, "MD run time (wall, summed over runs) [s]", seconds, "-", "-", "INFO")


def no_hysteresis_gap(runs) -> float:
    """Largest difference of the two starts' final shares at an N and seed."""
    gaps = []
    for n in {r["n"] for r in runs}:
        for s in {r["seed"] for r in runs}:
            e = {r["start"]: r["share"] for r in runs if r["n"] == n and r["seed"] == s}
            if len(e) == 2:
                gaps.append(abs(e["full"] - e["uniform"]))
    return max(gaps) if gaps else math.nan


def plot(ctx: Context, name: str, cases: list[dict], k: int, title: str) -> None:
    """Flux function (points and fit) and largest share against N (MD points from both starts,
    the model's stable states as small dots, the iterative model's mean from each start as
    crosses) of each case (dicts: tag, F, points, runs, optionally model_runs)."""
    import matplotlib.pyplot as plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, c in enumerate(cases):
        col = f"C{i}"
        n_b, m_b, s_b = c["points"]
        ax.errorbar(n_b, m_b, s_b, fmt="o", ms=3, color=col, label=c["tag"])
        n = np.linspace(0, n_b.max() * 1.05, 300)
        ax.plot(n, c["F"](n), color=col, lw=1)
        for start, mk in (("uniform", "o"), ("full", "s")):
            rs = [r for r in c["runs"] if r["start"] == start]
            bx.plot([r["n"] for r in rs], [r["share"] for r in rs], mk, ms=4, color=col,
                    mfc=col if start == "uniform" else "none",
                    label=f"MD, {start} start" if i == 0 else None)
        for start, mk in (("uniform", "x"), ("full", "+")):
            rs = [r for r in c.get("model_runs", []) if r["start"] == start]
            ns = sorted({r["n"] for r in rs})
            bx.plot(ns, [np.mean([r["share"] for r in rs if r["n"] == n]) for n in ns], mk,
                    ms=6, color=col, label=f"iterative model, {start} start" if i == 0 and ns
                    else None)
        ns = np.linspace(10, max(r["n"] for r in c["runs"]), 160)
        pts = [(x, s) for x, ss in zip(ns, model_shares(c["F"], k, ns)) for s in ss]
        if pts:
            bx.plot(*np.array(pts).T, ".", ms=1.5, color=col)
    ax.set_xlabel("filling n")
    ax.set_ylabel("<X_n> [grains / period]")
    ax.set_title("flux function: MD (points) and fit", fontsize="medium")
    ax.legend(fontsize="small")
    bx.set_xlabel("N")
    bx.set_ylabel("largest share max n_i / N")
    bx.set_ylim(1 / k - 0.05, 1.02)
    bx.set_title("MD, the iterative model, and the model's stable states (dots)",
                 fontsize="medium")
    bx.legend(fontsize="small")
    fig.suptitle(title, fontsize="medium")
    ctx.save(fig, name)
