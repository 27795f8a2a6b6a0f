"""fig4_pairs: which pairs of compartments hold the two traps of Fig. 4, and which assumption
of the reduced model fails where MD and the model disagree.

The paper (Fig. 4) says the second trap "mostly forms in the diagonal neighbouring
compartment"; over the calibration map our MD's two-trap finals at N = 4200 are diagonal
pairs 28 times in 102 (a random pair's third), while the iterative model with the measured F
and C ends in diagonal pairs 88 % of the time (paper_checks/README.md). This check measures, in
MD at ``edmd.Grains.paper`` (the paper's cell, uniform starts, 1200 periods, N = 3200 and 4200,
:data:`FULL` seeds), what the model assumes:

1. the pairs: the share of diagonal pairs among the two-trap finals, with its Wilson 95 %
   interval, per N;
2. that a compartment's outflow depends on its own filling only: in bins of n_i, the slope of
   the outflow X_i against the filling of its two side neighbours (summed) at fixed N, i.e.
   for a grain moved from the diagonal neighbour to a side one (least squares in each bin,
   errors from resampling whole runs);
3. that the shares c_ij of the outflow are fixed: the share going to one side neighbour and to
   the diagonal one, by the states of source and target (gas below 0.15 of N, growing up to
   0.35, a trap beyond), from each period's transitions (summed in each run as
   ``moves`` and ``offered``, so the table stays small), errors from the spread of the runs;
4. that the exchange is memoryless: the correlation of successive outflows of a compartment
   about their mean at its filling (0 for the model's binomial draws).

Then three models built from these MD runs only, iterated from uniform starts
(:data:`REALISATIONS` realisations, MD's periods; binomial outflows): the outflow per grain
measured against n_i alone (the reduced model's assumption), against n_i and the side
neighbours' filling, and the latter with the shares measured for each state of the source;
their diagonal share among two-trap finals against MD's Wilson interval (the issue's goal),
asserted once MD has :data:`MIN_FINALS` two-trap finals at that N; beside it the regimes of
their finals against MD's (whether the thresholds move), and the emptied stage (one
compartment below 8 %, :func:`paper_checks.diagonal.emptied_stage`): the mean filling of
the emptied compartment's diagonal and side neighbours, MD against each model.

What in the physics or the geometry makes MD prefer a pair: :data:`VARIANTS` of the cell at
N = 4200 (partitions 4 mm thick, smooth elastic partitions, the pistons moving together, a
start with half of the grains in one compartment), the diagonal share of each with its
interval (a second figure, with the emptied stage). The measurements are INFO.
The quick mode (slow tier): N = 1200, seeds 1-2, 60 periods (bins of 50 observations), one
run of each variant.
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ._common import DIAGONAL_PAIRS, PAPER_CELL, Check, Context, final_shares, pair_kind, recorded, regime, verdict
from ._records import cell_summary, spec
from .diagonal import emptied_stage

FULL = {"n": (3200, 4200), "seeds": tuple(range(1, 151)), "periods": 1200,
        "variant_n": 4200, "variant_seeds": tuple(range(1, 46))}
QUICK = {"n": (1200,), "seeds": (1, 2), "periods": 60, "variant_n": 1200, "variant_seeds": (1,)}
#: The paper's cell, then what each variant changes in it (a function of N: the run's
#: parameters); the variants run at one N, after the paper's cell (a later stage).
BASE = "paper cell"
VARIANTS = {
    BASE: lambda n: {},
    "partitions 4 mm thick": lambda n: {"partition_thickness": 4e-3},
    "pistons moving together": lambda n: {"piston_phase": math.pi},
    "smooth elastic partitions": lambda n: {"partition_restitution": 1.0, "partition_friction": 0.0},
    "one trap at the start": lambda n: {"fillings": (n - 3 * (n // 6), n // 6, n // 6, n // 6)},
}
#: Compartment states by their share of N: gas below GROWING, a trap from TRAP.
STATES = ("gas", "growing", "trap")
GROWING, TRAP = 0.15, 0.35
#: Target kinds of a compartment's outflow: a side neighbour, the diagonal one.
KINDS = ("side", "diagonal")
#: Periods left out at the start of every run (the uniform start's relaxation).
SKIP = 20
#: Width of the bins of n_i for the outflow slopes [grains], and the observations a bin needs.
BIN, MIN_OBS = 100, 2000
RESAMPLES = 100


def plan(ctx: Context) -> list:
    """The runs: (variant, N, seed, RunSpec), the paper's cell at every N of the mode, each
    other variant at its ``variant_n``."""
    q = QUICK if ctx.quick else FULL
    base = [(BASE, n, s, spec("cell", ctx.parameters(PAPER_CELL, n), s, q["periods"]))
            for n in q["n"] for s in q["seeds"]]
    n = q["variant_n"]
    return base + [(v, n, s, spec("cell", ctx.parameters(PAPER_CELL, n, **change(n)), s, q["periods"],
                                  stage=1))
                   for s in q["variant_seeds"] for v, change in VARIANTS.items() if v != BASE]


def states(fillings) -> np.ndarray:
    """The state index (0 gas, 1 growing, 2 trap) of every compartment at every period."""
    f = np.asarray(fillings, dtype=float)
    return np.digitize(f / f[0].sum(), [GROWING, TRAP])


def kind(i: int, j: int) -> int:
    """0 when compartments i and j of the 2 x 2 cell are side neighbours, 1 when diagonal."""
    return int(tuple(sorted((i, j))) in DIAGONAL_PAIRS)


def pair_summary(run, rec: dict) -> dict:
    """:func:`~paper_checks._records.cell_summary` and the shares' statistics of every period:
    ``moves`` (3, 3, 2), grains moved from a source in state a to a target in state b of each
    kind, and ``offered`` (3, 3, 2), the source's whole outflow summed over the same (period,
    source, target) triples (so moves / offered is the share of a source's outflow that one
    target of that kind takes)."""
    out = cell_summary(run, rec)
    f = np.asarray(rec["fillings"])
    tr = np.asarray(rec["transitions"], dtype=np.int64)
    st = states(f[:-1])
    outflow = f[:-1] - np.diagonal(tr, axis1=1, axis2=2)
    moves, offered = np.zeros((3, 3, 2), np.int64), np.zeros((3, 3, 2), np.int64)
    K = f.shape[1]
    for i in range(K):
        for j in range(K):
            if i != j:
                np.add.at(moves, (st[:, i], st[:, j], kind(i, j)), tr[:, i, j])
                np.add.at(offered, (st[:, i], st[:, j], kind(i, j)), outflow[:, i])
    return {**out, "moves": moves, "offered": offered}


def wilson(k: int, n: int) -> tuple[float, float]:
    """The Wilson score 95 % interval of a binomial share k / n (nan for n = 0)."""
    from scipy.stats import binomtest
    if n == 0:
        return (math.nan, math.nan)
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def pairs(records) -> tuple[int, int]:
    """(diagonal pairs, two-trap finals) of the records (regimes over the last 50 periods)."""
    two = [final_shares(r) for r in records if regime(final_shares(r)) == "two traps"]
    return sum(pair_kind(s) == "diagonal" for s in two), len(two)


def neighbour_observations(records) -> dict:
    """Per (period, compartment) after SKIP: n_i, X_i, the side neighbours' fillings summed,
    the diagonal neighbour's filling, the run's index and the series' (run and compartment)."""
    cols = {k: [] for k in ("n", "x", "side", "diagonal", "run", "series")}
    for r, rec in enumerate(records):
        f = np.asarray(rec["fillings"], dtype=float)[SKIP:-1]
        x = np.asarray(rec["outflows"], dtype=float)[SKIP:]
        K = f.shape[1]
        for i in range(K):
            side = [j for j in range(K) if j != i and kind(i, j) == 0]
            diag = [j for j in range(K) if j != i and kind(i, j) == 1]
            cols["n"].append(f[:, i])
            cols["x"].append(x[:, i])
            cols["side"].append(f[:, side].sum(axis=1))
            cols["diagonal"].append(f[:, diag].sum(axis=1))
            cols["run"].append(np.full(len(f), r))
            cols["series"].append(np.full(len(f), r * K + i))
    return {k: np.concatenate(v) for k, v in cols.items()}


def _slopes(obs, idx):
    """(mean X, dX/dn_i, dX/dn_side) by least squares at fixed N (its column only where the
    observations hold several N): the side slope is that of a grain moved from the diagonal
    neighbour to a side one, since n_i + side + diagonal = N."""
    cols = [np.ones(idx.size)] + [obs[k][idx] - obs[k][idx].mean() for k in ("n", "side")]
    total = obs["n"][idx] + obs["side"][idx] + obs["diagonal"][idx]
    if np.ptp(total) > 0:
        cols.append(total - total.mean())
    return np.linalg.lstsq(np.column_stack(cols), obs["x"][idx], rcond=None)[0][:3]


def outflow_slopes(obs, *, min_obs: int = MIN_OBS, seed: int = 1) -> list[dict]:
    """In bins of n_i (BIN wide, ``min_obs`` observations or more): the mean outflow and the
    least-squares slopes of X_i against n_i and against the side neighbours' fillings at fixed
    N (:func:`_slopes`), each with its standard error from RESAMPLES resamplings of whole
    runs, and the spread of the side fillings in the bin."""
    rng = np.random.default_rng(seed)
    out = []
    for lo in np.arange(0, obs["n"].max() + BIN, BIN):
        sel = np.flatnonzero((obs["n"] >= lo) & (obs["n"] < lo + BIN))
        if sel.size < min_obs:
            continue
        coef = _slopes(obs, sel)
        runs = obs["run"][sel]
        ids = np.unique(runs)
        if ids.size < 2:
            continue
        by_run = {r: sel[runs == r] for r in ids}
        boot = np.array([_slopes(obs, np.concatenate([by_run[r] for r in rng.choice(ids, ids.size)]))
                         for _ in range(RESAMPLES)])
        err = boot.std(axis=0)
        out.append({"bin": (float(lo), float(lo + BIN)), "count": int(sel.size), "mean": float(coef[0]),
                    "own": (float(coef[1]), float(err[1])), "side": (float(coef[2]), float(err[2])),
                    "spread": float(obs["side"][sel].std())})
    return out


def conditioned_shares(records) -> dict:
    """(share, standard error over runs, grains moved) of a source's outflow taken by one target,
    per (source state, target state, kind), from the records' ``moves`` and ``offered``."""
    moves = np.array([r["moves"] for r in records], dtype=float)
    offered = np.array([r["offered"] for r in records], dtype=float)
    total = moves.sum(axis=0) / np.maximum(offered.sum(axis=0), 1)
    each = np.where(offered > 0, moves / np.maximum(offered, 1), np.nan)
    n = np.sum(offered > 0, axis=0)
    err = np.full(total.shape, np.nan)
    for idx in zip(*np.nonzero(n >= 2)):
        v = each[(slice(None),) + idx]
        err[idx] = np.nanstd(v, ddof=1) / math.sqrt(n[idx])
    return {"share": total, "error": err, "moved": moves.sum(axis=0)}


def memory(obs) -> float:
    """The correlation of successive outflows of one compartment about the mean outflow at its
    filling (bins of BIN grains), over successive periods of one compartment's series."""
    key = (obs["n"] // BIN).astype(int)
    mean = {b: obs["x"][key == b].mean() for b in np.unique(key)}
    resid = obs["x"] - np.array([mean[b] for b in key])
    same = obs["series"][1:] == obs["series"][:-1]
    a, b = resid[:-1][same], resid[1:][same]
    return float(np.corrcoef(a, b)[0, 1])


#: The models, from the MD runs only: the outflow per grain measured against n_i alone (the
#: reduced model's assumption), against n_i and the side neighbours' filling, and the latter
#: with the shares of the outflow measured for each state of the source.
MODELS = ("own filling", "own and side fillings", "own and side fillings, shares by state",
          "own and side fillings, shares by state, memory")
#: The models' names in the figures.
SHORT = dict(zip(MODELS, ("own filling", "+ side filling", "+ shares by state", "+ memory")))
#: Windows [periods] over which the outflow's residuals are summed (:func:`memory_growth`).
WINDOWS = (1, 10, 50, 100, 200)
#: Bins of the model tables [grains]: n_i, and the side neighbours' filling.
TABLE_BINS = (50, 200)
REALISATIONS = 1000
#: MD's two-trap finals from which the models are held to MD's interval (the issue's 100).
MIN_FINALS = 100


def outflow_table(obs, with_side: bool):
    """The measured outflow as a law: (n_i, side) -> X_i, from a table of the outflow per
    grain in bins of n_i (and of the side filling), linear between the bins
    (``reduced.TabulatedSpeciesFlux``, the side filling standing for a second "species" that
    never leaves)."""
    import reduced
    from reduced.species import SpeciesOutflows
    if with_side:
        n = np.column_stack([obs["n"], obs["side"]])
        x = np.column_stack([obs["x"], np.zeros_like(obs["x"])])
        edges = [np.arange(0, n[:, k].max() + w, w) for k, w in enumerate(TABLE_BINS)]
    else:
        n, x = obs["n"][:, None], obs["x"][:, None]
        edges = [np.arange(0, n.max() + TABLE_BINS[0], TABLE_BINS[0])]
    table = reduced.TabulatedSpeciesFlux.from_outflows(SpeciesOutflows(n=n, x=x), edges, min_count=20)

    def law(n_i, side):
        q = np.column_stack([n_i, side]) if with_side else np.asarray(n_i, float)[:, None]
        return table(q)[:, 0]

    return law


def memory_growth(obs, law, windows=WINDOWS) -> np.ndarray:
    """R(K): the variance of a compartment's outflow residuals (X_i - law(n_i, side_i))
    summed over K successive periods, over K times that of one period, for each K of
    ``windows`` (1 for memoryless draws at every K; nan where no series is K long)."""
    resid = obs["x"] - law(obs["n"], obs["side"])
    series = [resid[obs["series"] == s] for s in np.unique(obs["series"])]
    out = []
    for k in windows:
        sums = [r[:len(r) // k * k].reshape(-1, k).sum(axis=1) for r in series if len(r) >= k]
        out.append(np.concatenate(sums).var() / (k * resid.var()) if sums else math.nan)
    return np.array(out)


def fit_memory(growth, mean_outflow: float, one_period_var: float, windows=WINDOWS) -> tuple[float, float]:
    """(a, sigma) of a slow modulation of the outflow, X_i (1 + eta_i) with eta_i an AR(1)
    process of step correlation a and standard deviation sigma, whose R(K) is
    ``1 + c (f(K) - 1)``, f(K) = (1/K) sum_{s,t<K} a^|s-t| and c = (X sigma)^2 / var(one
    period): least squares on the measured R(K) (its finite values; no memory, (0, 0), from
    fewer than three)."""
    from scipy.optimize import least_squares
    growth = np.asarray(growth, float)
    ok = np.isfinite(growth)
    if ok.sum() < 3:
        return 0.0, 0.0
    k, growth = np.asarray(windows, float)[ok], growth[ok]

    def f(a):
        return (1 + a) / (1 - a) - 2 * a * (1 - a**k) / (k * (1 - a) ** 2)

    def residual(q):
        a, c = 1 - math.exp(q[0]), 1 / (1 + math.exp(-q[1]))
        return 1 + c * (f(a) - 1) - growth
    q = least_squares(residual, [math.log(0.01), -3.0]).x
    a, c = 1 - math.exp(q[0]), 1 / (1 + math.exp(-q[1]))
    return a, math.sqrt(c * one_period_var) / mean_outflow


def iterate(law, shares, n_grains: int, periods: int, *, realisations: int = REALISATIONS,
            seed: int = 1, memory: tuple[float, float] | None = None) -> np.ndarray:
    """(realisations, periods + 1, 4) fillings of the 2 x 2 cell from uniform random starts:
    each period compartment i sends X_i ~ B(n_i, law(n_i, side_i) (1 + eta_i) / n_i) grains,
    split among its two side neighbours and its diagonal one in ``shares`` (side, diagonal)
    of one neighbour each, or (3, 2) such shares by the source's state (a multinomial draw);
    eta_i = 0, or with ``memory`` = (a, sigma) an AR(1) process of each compartment
    (:func:`fit_memory`), from its stationary law."""
    rng = np.random.default_rng(seed)
    side_of = [[j for j in range(4) if j != i and kind(i, j) == 0] for i in range(4)]
    targets = [side_of[i] + [3 - i] for i in range(4)]
    shares = np.broadcast_to(np.asarray(shares, float), (3, 2))
    split = np.column_stack([shares[:, 0], shares[:, 0], shares[:, 1]])
    split /= split.sum(axis=1, keepdims=True)                       # (state, target)
    n = rng.multinomial(n_grains, [0.25] * 4, size=realisations)
    a, sigma = memory if memory is not None else (0.0, 0.0)
    eta = sigma * rng.standard_normal(n.shape)
    out = np.empty((realisations, periods + 1, 4), np.int32)
    out[:, 0] = n
    for t in range(periods):
        side = np.stack([n[:, side_of[i]].sum(axis=1) for i in range(4)], axis=1)
        x = law(n.ravel().astype(float), side.ravel().astype(float)).reshape(n.shape) * (1 + eta)
        p = np.divide(x, n, out=np.zeros_like(x), where=n > 0)
        leave = rng.binomial(n, np.clip(p, 0.0, 1.0))
        state = np.digitize(n / n_grains, [GROWING, TRAP])
        new = n - leave
        for i in range(4):
            moved = rng.multinomial(leave[:, i], split[state[:, i]])
            for k, j in enumerate(targets[i]):
                new[:, j] += moved[:, k]
        n = new
        if sigma:
            eta = a * eta + math.sqrt(1 - a * a) * sigma * rng.standard_normal(n.shape)
        out[:, t + 1] = n
    return out


#: Periods at which the share of runs in three traps is read (means over the 50 before).
THREE_AT = (250, 500, 750, 1000, 1200)


def three_trap_share(fillings_list, at=THREE_AT) -> np.ndarray:
    """The share of the (T+1, 4) fillings arrays in three traps over the 50 periods before
    each period of ``at`` (within the arrays' length)."""
    out = []
    for t in at:
        tt = min(t, len(fillings_list[0]) - 1)
        out.append(np.mean([regime(np.asarray(f[max(tt - 50, 0):tt + 1], float).mean(axis=0) / np.sum(f[0]))
                            == "three traps" for f in fillings_list]))
    return np.array(out)


def regime_counts(records) -> dict:
    """{regime: number of the records whose last 50 periods are in it}."""
    return dict(Counter(regime(final_shares(r)) for r in records))


def regimes_text(counts: dict) -> str:
    total = sum(counts.values())
    return ", ".join(f"{r} {c / total:.2f}" for r, c in sorted(counts.items())) if total else "none"


def variant_rows(found, n: int) -> list[Check]:
    """Per variant at N = ``n``: the diagonal share of the two-trap finals (Wilson interval)
    and the regimes of the finals."""
    rows = []
    for v in VARIANTS:
        recs = [rec for vv, nn, _s, rec in found if vv == v and nn == n]
        if not recs:
            continue
        k, total = pairs(recs)
        lo, hi = wilson(k, total)
        counts = regime_counts(recs)
        rows.append(Check("fig4_pairs", f"N = {n}, {v}: diagonal pairs among the two-trap finals (MD)",
                          (k, total), "mostly diagonal (Fig. 4)", "Wilson 95 % interval", "INFO",
                          note=f"share {k / total if total else math.nan:.2f} ({lo:.2f}-{hi:.2f}); "
                          f"{len(recs)} runs: " + ", ".join(f"{c} {r}" for r, c in sorted(counts.items()))))
    return rows


def run(ctx: Context) -> list[Check]:
    every, row = recorded(ctx, "fig4_pairs", plan(ctx), reduce=pair_summary)
    rows = [row]
    if not every:
        return rows
    found = [(n, s, rec) for v, n, s, rec in every if v == BASE]
    ns = sorted({n for n, *_ in found})
    for n in ns:
        recs = [rec for nn, _s, rec in found if nn == n]
        k, total = pairs(recs)
        lo, hi = wilson(k, total)
        rows.append(Check("fig4_pairs", f"N = {n}: diagonal pairs among the two-trap finals (MD)",
                          (k, total), "mostly diagonal (Fig. 4)", "Wilson 95 % interval", "INFO",
                          note=f"share {k / total if total else math.nan:.2f} ({lo:.2f}-{hi:.2f}); a "
                          f"random pair 1/3; {len(recs)} runs"))
    all_recs = [rec for *_, rec in found]
    obs = neighbour_observations(all_recs)
    slopes = outflow_slopes(obs, min_obs=50 if ctx.quick else MIN_OBS)
    for b in slopes:
        rows.append(Check("fig4_pairs", f"outflow X_i at n_i = {b['bin'][0]:g}-{b['bin'][1]:g}: slope "
                          "against the side neighbours' filling at fixed N [1e-3 per grain]",
                          1e3 * b["side"][0], "0 (the model: X_i = F(n_i))",
                          "standard error from resampling runs", "INFO",
                          note=f"+- {1e3 * b['side'][1]:.2f}; <X_i> {b['mean']:.2f}; the side fillings' "
                          f"spread ({b['spread']:.0f}) moves X_i by "
                          f"{100 * b['side'][0] * b['spread'] / b['mean']:+.1f} %; {b['count']} observations"))
    shares = conditioned_shares(all_recs)
    for a in range(3):
        for kd, name in enumerate(KINDS):
            values = [(STATES[b], shares["share"][a, b, kd], shares["error"][a, b, kd])
                      for b in range(3) if shares["moved"][a, b, kd] >= 100]
            if values:
                rows.append(Check("fig4_pairs", f"share of a {STATES[a]} compartment's outflow "
                                  f"taken by one {name} neighbour, by its state",
                                  "; ".join(f"{s}: {v:.3f} +- {e:.3f}" for s, v, e in values),
                                  "0.46 side, 0.08 diagonal (Eq. 10), fixed", "errors from the runs",
                                  "INFO"))
    moved = shares["moved"]
    offered = np.sum([np.asarray(r["offered"], float) for r in all_recs], axis=0)
    overall = moved.sum(axis=(0, 1)) / offered.sum(axis=(0, 1))              # (kind,)
    by_state = moved.sum(axis=1) / np.maximum(offered.sum(axis=1), 1)       # (source state, kind)
    by_state = np.where(offered.sum(axis=1) > 0, by_state, overall)
    periods = len(found[0][2]["fillings"]) - 1
    tables = {False: outflow_table(obs, False), True: outflow_table(obs, True)}
    growth = memory_growth(obs, tables[True])
    resid = obs["x"] - tables[True](obs["n"], obs["side"])
    a, sigma = fit_memory(growth, float(obs["x"].mean()), float(resid.var()))
    rows.append(Check("fig4_pairs", "memory: variance of the outflow's residuals summed over K periods, "
                      "over K times one period's", "; ".join(f"K = {k}: {g:.2f}" for k, g in zip(WINDOWS, growth)),
                      "1 at every K (the model's independent draws)",
                      "residuals from the law of the own and side fillings", "INFO",
                      note=f"fitted: a slow modulation of the outflow by {100 * sigma:.1f} % with a correlation "
                      f"time of {1 / (1 - a):.0f} periods (AR(1), a = {a:.4f})"))
    specs = {MODELS[0]: (False, overall, None), MODELS[1]: (True, overall, None),
             MODELS[2]: (True, by_state, None), MODELS[3]: (True, by_state, (a, sigma))}
    model, emptied, threes = {}, {}, {}
    for n in ns:
        md = [rec for nn, _s, rec in found if nn == n]
        md_k, md_total = pairs(md)
        md_lo, md_hi = wilson(md_k, md_total)
        emptied[("MD", n)] = emptied_stage([r["fillings"] for r in md])
        md_regimes = regime_counts(md)
        threes[("MD", n)] = three_trap_share([r["fillings"] for r in md])
        for name, (with_side, split, mem) in specs.items():
            runs = iterate(tables[with_side], split, n, periods, memory=mem)
            threes[(name, n)] = three_trap_share(runs)
            k, total = model[(name, n)] = pairs([{"fillings": r} for r in runs])
            rows.append(Check("fig4_pairs", f"N = {n}: regimes of the finals, the model of the {name} "
                              "against MD", regimes_text(regime_counts([{"fillings": r} for r in runs])),
                              regimes_text(md_regimes), "shares of the runs (the thresholds)", "INFO",
                              note=f"{REALISATIONS} realisations; {len(md)} MD runs"))
            emptied[(name, n)] = emptied_stage(runs)
            lo, hi = wilson(k, total)
            enough = md_total >= MIN_FINALS and total > 0
            rows.append(Check("fig4_pairs", f"N = {n}: diagonal pairs among the two-trap finals, the "
                              f"model of the {name} against MD", (k, total), (md_k, md_total),
                              f"the model's share inside MD's Wilson 95 % interval (from {MIN_FINALS} "
                              "MD finals)", verdict(md_lo <= k / total <= md_hi) if enough else "INFO",
                              note=f"model {k / total if total else math.nan:.2f} ({lo:.2f}-{hi:.2f}) of "
                              f"{REALISATIONS} realisations; MD {md_k / md_total if md_total else math.nan:.2f} "
                              f"({md_lo:.2f}-{md_hi:.2f}); shares (side, diagonal) "
                              + ("; ".join(f"{STATES[a]} {split[a][0]:.3f}, {split[a][1]:.3f}" for a in range(3))
                                 if np.ndim(split) == 2 else f"{split[0]:.3f}, {split[1]:.3f}")))
        for name in ("MD", *MODELS):
            e = emptied[(name, n)]
            if e["periods"]:
                rows.append(Check("fig4_pairs", f"N = {n}, emptied stage ({name}): the emptied "
                                  "compartment's diagonal neighbour against its side neighbours [grains]",
                                  (round(e["diagonal_of_emptied"]), round(e["side_of_emptied"])),
                                  "the fuller keeps its trap", "means over the stage's periods", "INFO",
                                  note=f"+- {e['diagonal_of_emptied_err']:.0f}, {e['side_of_emptied_err']:.0f} "
                                  f"(spread of the runs); {e['periods']} periods of {e['runs']} runs"))
    for n in ns:
        rows.append(Check("fig4_pairs", f"N = {n}: share of the runs in three traps at periods "
                          + ", ".join(str(t) for t in THREE_AT), "; ".join(
                              f"{name}: " + ", ".join(f"{v:.2f}" for v in threes[(name, n)]) for name in MODELS),
                          ", ".join(f"{v:.2f}" for v in threes[("MD", n)]), "MD's path", "INFO"))
    rows.append(Check("fig4_pairs", "correlation of successive outflows about their mean at the filling",
                      memory(obs), "0 (the model's binomial draws)", "one compartment, successive periods",
                      "INFO"))
    vn = (QUICK if ctx.quick else FULL)["variant_n"]
    rows += variant_rows(every, vn)
    ctx.save(plot(found, slopes, shares, model), "fig4_pairs")
    ctx.save(plot_pairs(every, vn, emptied, threes), "fig4_pairs_variants")
    return rows


def plot_pairs(every, n, emptied, threes):
    """The diagonal share with its interval per variant (MD); the emptied stage: the mean
    filling of the emptied compartment's diagonal and side neighbours, MD against the models;
    the share of the runs in three traps over time; returns the Figure."""
    import matplotlib.pyplot as plt
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(18, 4.6), layout="constrained")
    for x, v in enumerate(VARIANTS):
        recs = [rec for vv, nn, _s, rec in every if vv == v and nn == n]
        k, total = pairs(recs)
        if total:
            lo, hi = wilson(k, total)
            ax.errorbar([x], [k / total], [[k / total - lo], [hi - k / total]], fmt="o", capsize=4, color="k")
            ax.annotate(f"{k} of {total}\n({len(recs)} runs)", (x, lo), textcoords="offset points",
                        xytext=(0, -4), ha="center", va="top", fontsize="x-small")
    ax.axhline(1 / 3, color="0.5", ls=":", label="a random pair")
    ax.set_xticks(range(len(VARIANTS)), list(VARIANTS), rotation=15, fontsize="small")
    ax.set_ylim(0, 1)
    ax.set_ylabel("diagonal pairs among two-trap finals")
    ax.set_title(f"MD at N = {n}, 95 % intervals", fontsize="small")
    ax.legend(fontsize="x-small")
    names = ("MD", *MODELS)
    ns = sorted({nn for _name, nn in emptied})
    width = 0.8 / len(ns)
    for j, nn in enumerate(ns):
        for kd, (key, label) in enumerate((("diagonal_of_emptied", "diagonal neighbour"),
                                           ("side_of_emptied", "side neighbours"))):
            e = [emptied[(name, nn)] for name in names]
            x = np.arange(len(names)) + (j - (len(ns) - 1) / 2) * width + (kd - 0.5) * width / 2
            y = [d.get(key, math.nan) for d in e]
            err = [d.get(key + "_err", math.nan) for d in e]
            bx.bar(x, y, width / 2, yerr=err, capsize=2, color=f"C{kd}", alpha=0.5 + 0.5 * (j == len(ns) - 1),
                   label=f"{label}, N = {nn}")
    bx.set_xticks(range(len(names)), ["MD", *(f"model: {SHORT[m]}" for m in MODELS)], fontsize="x-small",
                  rotation=12, ha="right")
    bx.set_ylabel("mean filling in the emptied stage [grains]")
    bx.set_title("one compartment emptied: which neighbour is fuller?", fontsize="small")
    bx.legend(fontsize="x-small")
    for j, nn in enumerate(ns):
        for m, name in enumerate(names):
            cx.plot(THREE_AT, threes[(name, nn)], marker="o" if name == "MD" else "s", ms=4,
                    color="k" if name == "MD" else f"C{m - 1}", ls="-" if j == len(ns) - 1 else ":",
                    label=(name if name == "MD" else f"model: {SHORT[name]}") + f", N = {nn}")
    cx.set_xlabel("period")
    cx.set_ylabel("share of the runs in three traps")
    cx.set_title("the path: three traps on the way to two", fontsize="small")
    cx.legend(fontsize="xx-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def plot(found, slopes, shares, model):
    """The diagonal share per N with its interval (MD and the models), the outflow slopes
    against n_i and the conditioned shares; returns the Figure."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8), layout="constrained")
    ax = axes[0]
    ns = sorted({n for n, *_ in found})
    for n in ns:
        first = n == ns[0]
        k, total = pairs([rec for nn, _s, rec in found if nn == n])
        if total:
            lo, hi = wilson(k, total)
            ax.errorbar([n], [k / total], [[k / total - lo], [hi - k / total]], fmt="o", capsize=4,
                        color="k", label="MD" if first else None)
            ax.annotate(f"{k} of {total}", (n, hi), textcoords="offset points", xytext=(0, 4),
                        ha="center", fontsize="x-small")
        for m, name in enumerate(MODELS):
            k, total = model.get((name, n), (0, 0))
            if total:
                lo, hi = wilson(k, total)
                ax.errorbar([n + 60 * (m + 1)], [k / total], [[k / total - lo], [hi - k / total]],
                            fmt="s", ms=4, capsize=3, color=f"C{m}",
                            label=f"model: {SHORT[name]}" if first else None)
    ax.axhline(1 / 3, color="0.5", ls=":", label="a random pair")
    ax.set_ylim(0, 1)
    ax.set_xlabel("N")
    ax.set_ylabel("diagonal pairs among two-trap finals")
    ax.legend(fontsize="x-small")
    ax = axes[1]
    x = [np.mean(b["bin"]) for b in slopes]
    ax.errorbar(x, [1e3 * b["side"][0] for b in slopes], [1e3 * b["side"][1] for b in slopes], fmt="o-",
                ms=3, capsize=2, label="a grain from the diagonal to a side neighbour")
    ax.axhline(0, color="0.3", lw=0.8)
    sharp = [1e3 * b["side"][0] for b in slopes if b["side"][1] < 2e-4]     # bins measured to 0.2e-3
    if sharp:
        ax.set_ylim(min(min(sharp) - 0.3, -0.1), max(max(sharp) + 0.3, 0.1))
    ax.set_xlabel("n_i (bins of 100)")
    ax.set_ylabel("dX_i / dn_side at fixed N [1e-3]")
    ax.set_title("does the outflow see the neighbours?", fontsize="small")
    ax.legend(fontsize="x-small")
    ax = axes[2]
    for kd, (name, marker) in enumerate(zip(KINDS, ("o", "s"))):
        for a in range(3):
            ok = [b for b in range(3) if shares["moved"][a, b, kd] >= 100]
            ax.errorbar([b + 0.08 * a for b in ok], [shares["share"][a, b, kd] for b in ok],
                        [shares["error"][a, b, kd] for b in ok], fmt=marker + "-", color=f"C{a}",
                        mfc="none" if kd else None, capsize=2,
                        label=f"from a {STATES[a]} compartment to a {name} one")
    ax.set_xticks(range(3), [f"target {s}" for s in STATES])
    ax.set_ylabel("share of the source's outflow")
    ax.legend(fontsize="xx-small")
    return fig
