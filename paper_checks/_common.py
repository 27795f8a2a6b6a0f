"""Shared pieces of the paper checks: check results, the shared sweep, figures, the summary table
(the runs and their records: :mod:`paper_checks._records`).

A check returns a list of :class:`Check` rows. ``status`` is one of

- ``PASS``: ours agrees with the paper within the stated tolerance;
- ``FAIL``: it does not, and nothing known explains it (a bug until shown otherwise);
- ``DIFFERS``: it does not, and the README explains why (our hard-sphere model, eps, mu are
  not the paper's soft-sphere code); counted as not passing (exit code 1), never hidden;
- ``INFO``: a measured number printed beside the paper's without an assertion.
"""
from __future__ import annotations

import math
import os
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from edmd import SpaceGrainsCell

#: The paper's cell (SI; the defaults of edmd.SpaceGrainsCell), as
#: edmd.Simulation.from_parameters names it (geometry only: the grains are the context's,
#: ``edmd.Grains.paper`` unless overridden).
PAPER_CELL = {name: getattr(SpaceGrainsCell(), name) for name in
              ("width", "piston_distance", "amplitude", "frequency", "partition_height", "compartments")}
#: One compartment of the criterion (SPEC section 4): Lambda = 15 mm, L = 25 mm, A = 5 mm, 10 Hz.
ONE_COMPARTMENT = {"width": 15e-3, "piston_distance": 25e-3, "amplitude": 5e-3, "frequency": 10.0,
                   "partition_height": 0.0, "compartments": (1, 1)}
#: Side and diagonal neighbours of the 2 x 2 cell (0-based index ix + 2 iy).
SIDE_PAIRS = ((0, 1), (0, 2), (1, 3), (2, 3))
DIAGONAL_PAIRS = ((0, 3), (1, 2))


@dataclass
class Check:
    """One asserted (or reported) number of a paper check."""

    name: str
    quantity: str
    ours: object
    paper: object
    tolerance: str
    status: str
    note: str = ""
    seconds: float = float("nan")

    @property
    def passed(self) -> bool:
        """True for PASS and INFO rows."""
        return self.status in ("PASS", "INFO")

    def line(self) -> str:
        """'name: quantity: ours vs paper (tolerance): STATUS'."""
        return (f"{self.name}: {self.quantity}: {fmt(self.ours)} vs {fmt(self.paper)} "
                f"({self.tolerance}): {self.status}" + (f"  [{self.note}]" if self.note else ""))


def fmt(x) -> str:
    """A compact text of a number, tuple or string."""
    if isinstance(x, (float, np.floating)):
        return "nan" if not math.isfinite(x) else f"{x:.4g}"
    if isinstance(x, (tuple, list, np.ndarray)):
        return "(" + ", ".join(fmt(v) for v in x) + ")"
    return str(x)


def verdict(ok: bool, *, known_difference: bool = False) -> str:
    """PASS if ``ok``; otherwise DIFFERS when the difference is a documented model difference."""
    return "PASS" if ok else ("DIFFERS" if known_difference else "FAIL")


def within(ours, paper, tol) -> bool:
    """|ours - paper| <= tol (False for NaN)."""
    return bool(np.isfinite(ours) and abs(ours - paper) <= tol)


#: Grain parameters in texts: field, its name in labels and in folder names, its value when
#: absent (None: left out).
_GRAIN_TEXT = (("restitution", "eps", "eps", 0.9), ("friction", "mu", "mu", 0.0),
               ("tangential_restitution", "beta0", "beta", None),
               ("wall_restitution", "eps_w", "epsw", None), ("tc", "t_c", "tc", None))


def grains_text(grains: dict, *, tag: bool = False) -> str:
    """eps and mu, beta0 for rough grains, and any other grain change, as
    ``eps = 0.9, mu = 0.3, beta0 = 0.35`` or, with ``tag``, ``eps0.9_mu0.3_beta0.35``."""
    parts = []
    for key, label, short, absent in _GRAIN_TEXT:
        value = grains.get(key, absent)
        if value is None or (key == "tangential_restitution" and not grains.get("friction", 0.0) > 0):
            continue
        parts.append(f"{short}{value:g}" if tag else f"{label} = {value:g}")
    return ("_" if tag else ", ").join(parts)


@dataclass
class Context:
    """Where and how the checks run; caches runs and measured F and C between checks.

    Parameters
    ----------
    out : Path
        Output folder (figures, summary, ``runs/`` cache of run files).
    quick : bool
        CI-sized runs.
    jobs : int
        Worker processes of the MD sweeps.
    cached : bool
        Report from the runs on record only (the calibration map, soft_clusters).
    regenerate : bool
        Ignore the record tables: every run without a raw record is computed again.
    pack : bool
        Pack the raw records of calibrate and soft_clusters into their tables.
    grains : dict, optional
        Grain parameters of every MD run (SI names of :class:`edmd.Grains`); default
        :data:`edmd.params.PAPER_GRAINS`, the parameters of ``edmd.Grains.paper``.
    """

    out: Path
    quick: bool = False
    jobs: int = 2
    cached: bool = False
    grains: dict = None
    regenerate: bool = False
    pack: bool = False
    cache: dict = field(default_factory=dict)

    def __post_init__(self):
        from edmd.params import PAPER_GRAINS
        self.grains = dict(PAPER_GRAINS if self.grains is None else self.grains)
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "runs").mkdir(exist_ok=True)

    @property
    def mode(self) -> str:
        return "quick" if self.quick else "full"

    @property
    def grain_tag(self) -> str:
        """The grain parameters in a folder name, e.g. ``eps0.9_mu0.3_beta0.35``."""
        return grains_text(self.grains, tag=True)

    @property
    def grain_label(self) -> str:
        """The grain parameters as text for notes and titles."""
        return grains_text(self.grains)

    def parameters(self, geometry: dict, n_grains: int, **changes) -> dict:
        """SI run parameters: ``geometry``, the context's grains (with ``changes``), N."""
        return {**geometry, **self.grains, **changes, "n_grains": int(n_grains)}

    def run_dir(self, group: str) -> Path:
        """Run records of one group, separate for quick and full mode."""
        d = self.out / "runs" / f"{group}-{self.mode}"
        d.mkdir(parents=True, exist_ok=True)
        return d

    def table_path(self, group: str) -> Path:
        """The compact record table of one group (``out/<group>-<mode>-records.npz``)."""
        return self.out / f"{group}-{self.mode}-records.npz"

    def save(self, fig, name: str) -> Path:
        """Save ``fig`` as ``out/name.png`` and close it."""
        import matplotlib.pyplot as plt
        path = self.out / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        return path


def run_cells(ctx: Context, group: str, specs, *, n_periods: int) -> list:
    """Run (or find on record) cell runs of the context through the record store, in parallel.

    Parameters
    ----------
    ctx : Context
    group : str
        Name of the run folder.
    specs : list of (parameters dict, seed)
        One run each (``edmd.Simulation.from_parameters``'s SI parameters).
    n_periods : int

    Returns
    -------
    list of (parameters, seed, record)
        In the order of ``specs``; a rerun skips finished runs and resumes interrupted ones.
        A run that fails raises ``RuntimeError`` naming it.
    """
    from ._records import RecordStore, spec
    store = RecordStore(ctx.run_dir(group))
    runs = [spec("cell", p, s, n_periods) for p, s in specs]
    failed = store.compute(runs, jobs=ctx.jobs, echo=lambda *a: None, label=group)["failed"]
    if failed:
        raise RuntimeError(f"{group}: runs failed: " + "; ".join(f"{k}: {v}" for k, v in failed.items()))
    return [(p, s, store.get(r)) for (p, s), r in zip(specs, runs)]


def recorded(ctx: Context, name: str, plan, *, reduce=None) -> tuple[list, Check]:
    """The runs of check ``name`` on record, and its "runs on record" row. ``plan``: tuples
    whose last entry is the :class:`~paper_checks._records.RunSpec` (the others say what the
    run is, e.g. N and seed); returned are the tuples of the runs on record, in order, with the
    record in place of the RunSpec. The runs are computed unless ``--cached`` (in
    ``out/runs/<name>-<mode>``) and read from the compact table ``out/<name>-<mode>-records.npz``
    when it holds them; ``--pack`` writes that table, keeping ``reduce(run, record)`` of each
    (:func:`~paper_checks._records.keep_all` by default)."""
    from ._records import RecordStore, keep_all, pack_text
    runs = [entry[-1] for entry in plan]
    store = ctx.cache.setdefault(f"{name}_store", RecordStore(
        ctx.run_dir(name), table=ctx.table_path(name), reduce=reduce or keep_all,
        use_table=not ctx.regenerate))
    failed = {} if ctx.cached else store.compute(runs, jobs=ctx.jobs, label=name)["failed"]
    if ctx.pack:
        print(f"{name}: " + pack_text(store.pack(runs)))
    found = [(*entry[:-1], rec) for entry in plan if (rec := store.get(entry[-1])) is not None]
    return found, Check(name, "runs on record", len(found), len(runs), "all",
                        "PASS" if len(found) == len(runs) else "FAIL",
                        note="; ".join(f"{k}: {v}" for k, v in failed.items()))


# -- the shared sweep of the paper's cell (fig4, fig5, fig6, eq10, fig7, fig8) -------------------

def paper_sweep_specs(ctx: Context):
    """The MD runs of the paper's cell shared by fig4-fig8, and their length in periods.

    quick: N = 600 and N = 4200 (uniform starts), one seed, 50 periods (on this shared 2-core
    machine one period of N = 4200 can take seconds of wall time). full: N from 400 to 10000
    (13 values), seeds 1 and 2 (seed 1 only for 8500 and 10000), 1200 periods as in the
    paper (N = 4200, seed 1 is the run of Fig. 4).
    """
    if ctx.quick:
        return [(f"N={n}", ctx.parameters(PAPER_CELL, n), 1) for n in (600, 4200)], 50
    grid = (400, 800, 1200, 1600, 2000, 2800, 3600, 4200, 5000, 6000, 7000, 8500, 10000)
    # two seeds per N, one for the two costliest (8500, 10000: a third of the CPU otherwise)
    return [(f"N={n}", ctx.parameters(PAPER_CELL, n), s) for n in grid
            for s in ((1, 2) if n <= 7000 else (1,))], 1200


def paper_sweep(ctx: Context):
    """The shared runs as a list of dicts: n_grains, seed, label, fillings (T+1, K),
    transitions (T, K, K), wall_time_s; computed once per process and cached in ``ctx``."""
    if "paper_sweep" not in ctx.cache:
        specs, n_periods = paper_sweep_specs(ctx)
        done = run_cells(ctx, f"paper_cell_{ctx.grain_tag}", [(p, s) for _, p, s in specs],
                         n_periods=n_periods)
        runs = []
        for (label, _, _), (p, s, rec) in zip(specs, done):
            runs.append({"n_grains": p["n_grains"], "seed": s, "label": label,
                         "uniform_start": "fillings" not in p, "fillings": rec["fillings"].astype(np.int64),
                         "transitions": rec["transitions"].astype(np.int64),
                         "wall_time_s": rec["stats"].get("wall_time_s", float("nan"))})
        ctx.cache["paper_sweep"] = runs
    return ctx.cache["paper_sweep"]


def fig4_run(ctx: Context):
    """The N = 4200 run of Fig. 4: the shared sweep's N = 4200, seed 1 (quick: 50 periods)."""
    return next(r for r in paper_sweep(ctx) if r["label"] == "N=4200" and r["seed"] == 1)


#: The share of the grains in one compartment from which :func:`regime` calls it a trap.
TRAP_SHARE = 0.4


def regime(shares) -> str:
    """Name of a state from its compartment shares n_i/N (sorted or not).

    ``homogeneous`` (largest share < 0.4), ``one trap`` (largest >= 0.4, second < 0.25),
    ``two traps`` (two largest >= 0.25 each, third < 0.2), ``three traps`` otherwise.
    Thresholds sit halfway between the ideal values (0.25 homogeneous; ~0.9 / 0.03 one trap;
    ~0.45 / 0.05 two traps) and leave room for the noise of a few-hundred-period run.
    """
    s = np.sort(np.asarray(shares, dtype=float))[::-1]
    if s[0] < TRAP_SHARE and s[-1] > 0.1:
        return "homogeneous"
    if s[1] < 0.25:
        return "one trap"
    if s[2] < 0.2:
        return "two traps"
    return "three traps"


def pair_kind(shares) -> str:
    """Which two compartments of the 2 x 2 cell hold the two largest shares: ``diagonal``,
    ``side-x`` (across the partition x = Lambda/2: compartments 0-1 or 2-3) or ``side-y``
    (across y = Lambda/2: 0-2 or 1-3); index ix + 2 iy."""
    a, b = sorted(np.argsort(np.asarray(shares))[-2:].tolist())
    if (a, b) in DIAGONAL_PAIRS:
        return "diagonal"
    return "side-x" if b - a == 1 else "side-y"


def save_shares_figure(ctx: Context, fig, ax, name: str, title: str, **title_kw) -> None:
    """Label an n_i / N against N plot, add its legend and save it as ``name``."""
    ax.set_xlabel("N")
    ax.set_ylabel("n_i / N")
    ax.set_ylim(0, 1)
    ax.legend(fontsize="small")
    ax.set_title(title, **title_kw)
    ctx.save(fig, name)


def final_shares(run, last: int = 50) -> np.ndarray:
    """Compartment shares averaged over the last ``last`` periods of a run."""
    f = np.asarray(run["fillings"], dtype=float)
    tail = f[-min(last, len(f)):]
    return tail.mean(axis=0) / f[0].sum()


def measured_flux(ctx: Context):
    """F fitted (Eqs. 8-9) to <X_n> of the shared sweep, and the FluxStatistics."""
    if "flux" not in ctx.cache:
        ctx.cache["flux"] = fit_flux(paper_sweep(ctx), width=25 if ctx.quick else 50)
    return ctx.cache["flux"]


def flux_statistics(runs, skip: int = 0):
    """:class:`reduced.FluxStatistics` of runs (dicts with ``fillings`` and ``transitions``,
    or the ``outflows`` of a compact record), pooled, the first ``skip`` periods left out."""
    import reduced
    fillings = [np.asarray(r["fillings"], np.int64)[skip:] for r in runs]
    if all("outflows" in r for r in runs):
        return reduced.outflow_statistics(fillings, [np.asarray(r["outflows"], np.int64)[skip:]
                                                     for r in runs])
    return reduced.flux_statistics(fillings, [np.asarray(r["transitions"], np.int64)[skip:]
                                              for r in runs])


def fit_flux(runs, *, width: int):
    """(F, FluxStatistics, (bin centres, means, errors)): Eqs. 8-9 fitted to <X_n> of runs
    (dicts with ``fillings`` and ``transitions`` or ``outflows``), <X_n> pooled in bins of
    ``width`` fillings."""
    import reduced
    stats = flux_statistics(runs)
    n_b, m_b, s_b = bin_flux(stats.n_values, stats.mean_outflow, stats.n_observations, width=width)
    keep = n_b > 0
    F = reduced.fit_paper_flux(n_b[keep], m_b[keep], s_b[keep])
    return F, stats, (n_b, m_b, s_b)


def bin_flux(n, mean, count, *, width: int):
    """Pool <X_n> over bins of ``width`` fillings (weighted by observations).

    Returns bin centres, means and standard errors (the scatter of <X_n> inside the bin over
    sqrt(observations), at least 1/sqrt(observations)).
    """
    n, mean, count = (np.asarray(a, dtype=float) for a in (n, mean, count))
    edges = np.arange(0, n.max() + width + 1, width)
    idx = np.digitize(n, edges) - 1
    centres, means, errs = [], [], []
    for b in np.unique(idx):
        sel = idx == b
        w = count[sel]
        if w.sum() < 3:
            continue
        mu = np.average(mean[sel], weights=w)
        var = np.average((mean[sel] - mu) ** 2, weights=w) + mu  # binomial-ish floor
        centres.append(np.average(n[sel], weights=w))
        means.append(mu)
        errs.append(math.sqrt(var / w.sum()))
    return np.array(centres), np.array(means), np.array(errs)


def measured_matrix(ctx: Context):
    """C estimated from the pooled transition counts of the shared sweep."""
    if "matrix" not in ctx.cache:
        import reduced
        ctx.cache["matrix"] = reduced.estimate_flux_matrix([r["transitions"] for r in paper_sweep(ctx)])
    return ctx.cache["matrix"]


def model_inputs(ctx: Context):
    """(F, C, source text) of the reduced models: measured in full mode; the example flux
    and the paper's Eq. (10) in quick mode (no MD sweep needed)."""
    import reduced
    if ctx.quick:
        return (reduced.example_paper_flux(), reduced.paper_flux_matrix(),
                "example_paper_flux + paper Eq. (10) (quick mode)")
    F, _, _ = measured_flux(ctx)
    # the cell is symmetric under the square's symmetries, so the measured C's asymmetries
    # (about +-0.01) are noise: the models use the symmetrised C built from the mean side and
    # diagonal shares (reduced's continuation also loses branches for a slightly asymmetric C)
    C_sym, side = symmetrised(measured_matrix(ctx))
    return F, C_sym, f"F and C measured from the MD sweep (C symmetrised: side {side:.3f})"


def symmetrised(C) -> tuple[np.ndarray, float]:
    """The 2 x 2 cell's flux matrix with the square's symmetries, from the mean side share s of
    a measured C (diagonal 1 - 2 s), and s."""
    import reduced
    C = np.asarray(C)
    side = float(np.mean([C[i, j] for a, b in SIDE_PAIRS for i, j in ((a, b), (b, a))]))
    return reduced.lattice_flux_matrix((2, 2), side=side, diagonal=1 - 2 * side), side


def summary_markdown(rows, times: dict, ctx: Context) -> str:
    """The summary table as Markdown."""
    lines = [f"# paper_checks summary ({ctx.mode} mode)", "",
             "| check | quantity | ours | paper | tolerance | status | note |",
             "|---|---|---|---|---|---|---|"]
    for c in rows:
        lines.append(f"| {c.name} | {c.quantity} | {fmt(c.ours)} | {fmt(c.paper)} | {c.tolerance} "
                     f"| {c.status} | {c.note} |")
    lines += ["", "| check | seconds (wall) |", "|---|---|"]
    lines += [f"| {k} | {v:.0f} |" for k, v in times.items()]
    lines += [f"| total | {sum(times.values()):.0f} |", "",
              (f"cpus: {os.cpu_count()}, jobs: {ctx.jobs}, load average at the end: "
               f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}"), ""]
    return "\n".join(lines)


class Timer:
    """Wall-clock seconds of a block."""

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.t0


# -- shared by the figure checks and the calibration map ------------------------------------------
def regimes_by_n(runs):
    """{N: majority regime} over the uniform-start runs, and {N: [regimes]}."""
    per_n = {}
    for r in runs:
        if r["uniform_start"]:
            per_n.setdefault(r["n_grains"], []).append(regime(final_shares(r)))
    major = {n: Counter(v).most_common(1)[0][0] for n, v in sorted(per_n.items())}
    return major, per_n


def regime_thresholds(major: dict):
    """N_c, N_2, N_4 from the majority regimes on the grid (NaN where not seen)."""
    grid = sorted(major)
    out = {"N_c": np.nan, "N_2": np.nan, "N_4": np.nan}
    for a, b in zip(grid, grid[1:]):
        ra, rb = major[a], major[b]
        if np.isnan(out["N_c"]) and ra == "homogeneous" and rb != "homogeneous":
            out["N_c"] = 0.5 * (a + b)
        elif (not np.isnan(out["N_c"]) and np.isnan(out["N_2"]) and ra == "one trap"
              and rb in ("two traps", "three traps")):
            out["N_2"] = 0.5 * (a + b)
        elif not np.isnan(out["N_2"]) and np.isnan(out["N_4"]) and ra != "homogeneous" and rb == "homogeneous":
            out["N_4"] = 0.5 * (a + b)
    return out


def plot_md(ax, runs, **kw):
    """MD final shares as black triangles."""
    for r in runs:
        if r["uniform_start"]:
            s = final_shares(r)
            ax.plot([r["n_grains"]] * len(s), s, "k^", ms=4, **kw)
            kw.pop("label", None)


def flux_shares(C):
    """(mean side share, mean diagonal share) of a 2 x 2 flux matrix (both directions)."""
    C = np.asarray(C)
    side = np.mean([C[i, j] for a, b in SIDE_PAIRS for i, j in ((a, b), (b, a))])
    diag = np.mean([C[i, j] for a, b in DIAGONAL_PAIRS for i, j in ((a, b), (b, a))])
    return float(side), float(diag)


#: The N range of the reduced model's continuation: one serves fig8 (shown to 10000) and fig9
#: (to 16000).
DIAGRAM_RANGE = 16000


def states_with_stability(diagram, F, C, n):
    """[(fillings, ODE-stable, map-stable)] where the branches cross N = ``n``.

    The fillings are the branches' states at N, corrected by Newton from the chord between the
    two branch points around N (``BifurcationDiagram.states_at`` with the model). Stability is
    recomputed from the restricted Jacobian there rather than taken from the nearer branch
    point, which can be on the other side of a breakpoint of F when a state sits within one
    step of it.
    """
    import reduced
    out = []
    for f, _ in diagram.states_at(float(n), F, C):
        lam = np.linalg.eigvals(reduced.restricted_jacobian(F, C, f))
        out.append((f, bool(np.all(lam.real < 0)), bool(np.all(np.abs(1 + lam) < 1))))
    return out


def get_diagram(ctx: Context, n_max=DIAGRAM_RANGE):
    """The continuation diagram of the reduced model (cached per N range)."""
    import reduced
    key = ("diagram", n_max)
    if key not in ctx.cache:
        F, C, source = model_inputs(ctx)
        ctx.cache[key] = (reduced.bifurcation_diagram(F, C, n_range=(1, n_max)), F, C, source)
    return ctx.cache[key]
