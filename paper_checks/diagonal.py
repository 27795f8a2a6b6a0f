"""Where the second trap forms: MD against the reduced model, with the same F and C.

The paper says the second trap "mostly forms in the diagonal neighbouring compartment", because
c_diagonal is small. Two measurements settle it for a grain point:

- the iterative model (``reduced.iterate``, binomial outflows) from the uniform start at
  N = 4200 for 1200 periods with the point's fitted F and measured C: the kinds of its
  two-trap finals, as the MD runs are counted;
- the *one-trap phase* (periods where one compartment holds more than 45 % of the grains and
  no other more than 25 %), in MD and in the model: the mean filling of the trap's diagonal
  compartment and of its two side compartments. The compartment that fills up there is the one
  that becomes the second trap.
"""
from __future__ import annotations

import math

import numpy as np

from ._common import pair_kind, regime

#: One-trap phase: the largest share above this, the second largest below ONE_TRAP_SECOND.
ONE_TRAP_FIRST, ONE_TRAP_SECOND = 0.45, 0.25
#: Realisations of the iterative model per point.
MODEL_REALISATIONS = 400


def one_trap_phase(fillings_list) -> dict:
    """Mean fillings [grains] of the trap's diagonal and side compartments over the one-trap
    periods of every (T+1, 4) fillings array of ``fillings_list`` (2 x 2 cell: compartment
    ``ix + 2 iy``, so c and 3 - c are diagonal), with errors from the spread over the arrays
    that have such periods."""
    per_run = []
    for f in fillings_list:
        f = np.asarray(f, dtype=float)
        shares = f / f[0].sum()
        order = np.argsort(shares, axis=1)[:, ::-1]
        rows = np.nonzero((shares[np.arange(len(f)), order[:, 0]] > ONE_TRAP_FIRST)
                          & (shares[np.arange(len(f)), order[:, 1]] < ONE_TRAP_SECOND))[0]
        if len(rows) == 0:
            continue
        trap = order[rows, 0]
        diagonal = f[rows, 3 - trap]
        side = np.concatenate([f[rows, trap ^ 1], f[rows, trap ^ 2]])
        per_run.append((len(rows), diagonal.mean(), side.mean()))
    out = {"periods": int(sum(p[0] for p in per_run)), "runs": len(per_run)}
    if per_run:
        w = np.array([p[0] for p in per_run], float)
        for i, key in ((1, "diagonal_of_trap"), (2, "side_of_trap")):
            values = np.array([p[i] for p in per_run])
            out[key] = float(np.average(values, weights=w))
            out[key + "_err"] = (float(values.std(ddof=1) / math.sqrt(len(values)))
                                 if len(values) > 1 else math.nan)
    return out


def model_runs(flux, c_side: float, n_total: int, n_periods: int, seed: int = 1):
    """Fillings (R, n_periods + 1, 4) of the iterative model from the uniform start."""
    import reduced
    C = reduced.lattice_flux_matrix((2, 2), side=c_side, diagonal=1 - 2 * c_side)
    n0 = np.full(4, n_total // 4)
    n0[: n_total - n0.sum()] += 1
    return reduced.iterate(flux, C, n0, n_steps=n_periods, n_realisations=MODEL_REALISATIONS,
                           noise="binomial", seed=seed).fillings


def final_kinds(fillings) -> dict:
    """Counts of the finals' regimes, two-trap finals by pair kind (diagonal, side-x, side-y)."""
    out = {}
    for f in fillings:
        shares = np.asarray(f[-1], float) / np.sum(f[-1])
        kind = pair_kind(shares) if regime(shares) == "two traps" else regime(shares)
        out[kind] = out.get(kind, 0) + 1
    return out


def diagonal_summary(summary: dict, md_fillings, n_total: int, n_periods: int) -> dict:
    """The point's MD one-trap phase, and the model's finals and one-trap phase."""
    import reduced
    model = model_runs(reduced.PaperFlux(**summary["flux"]), summary["c_side"], n_total,
                       n_periods)
    return {"md_one_trap": one_trap_phase(md_fillings), "model_finals": final_kinds(model),
            "model_one_trap": one_trap_phase(model)}


def diagonal_markdown(summaries) -> str:
    """Per point: pair kinds at N = 4200 in MD and in the model, and the one-trap phase."""
    def phase(p):
        if not p or "diagonal_of_trap" not in p:
            return "-"
        return f"{p['diagonal_of_trap']:.0f} / {p['side_of_trap']:.0f} ({p['periods']} periods)"

    lines = ["| point | MD two-trap finals (diag/side-x/side-y) | model finals of "
             f"{MODEL_REALISATIONS} (diag/side-x/side-y/other) | one-trap phase, mean filling of "
             "the trap's diagonal / side compartments: MD | the same: model |",
             "|---|---|---|---|---|"]
    from .calibrate import point_label
    for s in summaries:
        d = s.get("diagonal")
        if not d:
            continue
        md = s.get("pairs_4200", {})
        m = d["model_finals"]
        other = sum(v for k, v in m.items() if k not in ("diagonal", "side-x", "side-y"))
        lines.append(f"| {point_label(s['point'])} | {md.get('diagonal', 0)}/{md.get('side-x', 0)}/"
                     f"{md.get('side-y', 0)} | {m.get('diagonal', 0)}/{m.get('side-x', 0)}/"
                     f"{m.get('side-y', 0)}/{other} | {phase(d['md_one_trap'])} | "
                     f"{phase(d['model_one_trap'])} |")
    return "\n".join(lines)
