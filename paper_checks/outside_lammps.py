"""outside_lammps: an independent code, LAMMPS, beside our two engines on the same decks.

Our ground experiments and rough-sphere results were checked only against our own soft
engine, which shares our geometry and habits. Here LAMMPS (``pip install -e '.[lammps]'``)
runs the same deck with our soft contact law mapped onto its granular models
(:mod:`paper_checks._outside` says how, and what does not map exactly). Four decks:

1. The gas above a shaken floor: an :class:`edmd.ShakenBox` of 25 x 25 mm, 100 mm high, no
   partitions, 600 smooth grains (R 0.5 mm, eps 0.8, 0.4 of a monolayer), shaken at 40 Hz
   with Gamma = 4 and 8, in the box's frame (every wall at rest, the field -g + A omega^2
   sin(omega t)). Each code from the same initial states (seeds), 40 periods left out (the
   mean height settles in 20-40), then 80 sampled at 8 phases of every period: the mean
   height, the kinetic energy of a grain and the floor contacts per grain and period, and
   the height profile (0-40 mm).
2. Eggers' box (``ground_eggers``' at A = 1.25 mm, Gamma 8, with ``Grains.paper``): the flux
   F(n), the grains leaving a compartment per period at filling n, from all grains falling
   out of a full compartment (N = 200-1000) and from uniform starts (300, 500), 100 periods,
   our event engine and LAMMPS; Eggers' F = a n^2 exp(-b n^2) fitted to each code's runs, a
   and b with jackknife errors over the runs.
3. The paper's cell at a gas N (600 grains, ``Grains.paper``): the kinetic energy of a grain
   at the four phases of the pistons and the |z| profile, 30 periods after 10, our event
   engine (4 seeds), our soft engine and LAMMPS (2 each).
4. One compartment past the onset (soft_clusters' compartment, N = 800, twice the onset of
   eps 0.85): D (the KS statistic of the heights), the |z| profile at each phase and the
   kinetic energy, 40 periods after 20 (a cluster from period 10-20 on), the same seeds; and
   LAMMPS with ``limit_damping`` (one seed), which zeroes an attractive normal force and so
   the friction it caps: the one part of the contact law LAMMPS cannot map (it caps friction
   with |F_n|, ours with max(F_n, 0)), measured by what zeroing the attractive end changes.

Partitions are 1 mm thick in every code where there are partitions (LAMMPS has no walls of
zero thickness). Tolerances, written before the runs: every scalar as a mean over blocks of
periods (20 in the gas and Eggers' box, 5 in the cell, 10 in the compartment) of all seeds,
its standard error from the blocks' spread, z = (ours - LAMMPS) / hypot(errors); PASS while
|z| < 3.5 (the criterion of ``soft_gas``; at four phases, at every phase), for our soft
engine (the same contact law: the codes differ in their integrators' details only) and for
our event engine (hard spheres: the soft contact's finite stiffness may show; a failure is
reported with its size, not loosened). Profiles: chi2 of the bins' z per bin, PASS below 3.
Eggers' a and b: z from the jackknife errors, |z| < 3.5.

The quick mode (slow tier): the gas with 100 grains at Gamma = 8 (8 periods), Eggers' box with
200 grains (12 periods), the cell and the compartment with 100 grains (3 periods), one seed
per code; its comparisons inform (INFO); without LAMMPS installed its rows say so (FAIL in the
full mode).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ._common import PAPER_CELL, Check, Context, recorded, verdict
from ._ground import SETTLE, flux_points, geometry
from ._outside import BLOCK, HEIGHT_BINS, PHASES, available
from ._records import spec
from .soft_clusters import COMPARTMENT

#: The box: 40 Hz, 25 x 25 x 100 mm, no partitions.
BOX = {"container": "shaken-box", "width": 25e-3, "depth": 25e-3, "height": 100e-3, "frequency": 40.0,
       "partition_height": 0.0, "compartments": (1, 1)}
GRAINS = {"radius": 0.5e-3, "restitution": 0.8}
ENGINES = ("event", "soft", "lammps")
#: Grains, seeds per code, periods left out (the mean height settles in 20-40 at N = 600) and
#: sampled.
FULL = {"n": 600, "gammas": (4.0, 8.0), "seeds": {"event": 6, "soft": 3, "lammps": 3}, "warmup": 40,
        "periods": 80}
QUICK = {"n": 100, "gammas": (8.0,), "seeds": {"event": 1, "soft": 1, "lammps": 1}, "warmup": 4,
         "periods": 4}
Z_MAX, CHI2_MAX = 3.5, 3.0
#: LAMMPS with ``limit_damping`` (an attractive normal force, and the friction it caps, set
#: to zero): what the unmappable friction cap is worth, measured.
CLIPPED = "lammps-clipped"
#: Our event engine with the soft contact law's tangential restitution (its sticking limit,
#: about 0: a viscous tangential force without a spring cannot give Grains.paper's beta0 =
#: 0.35): what separates hard from soft rough grains, measured (added after the first full
#: run, whose event engine was 6-12 % warmer than LAMMPS and our soft engine).
STICKING = "event-sticking"
#: LAMMPS on half the time step: what its first-order restitution error (0.697 for 0.7 at our
#: step) is worth in the cell's gas (added after the full run, whose soft engine sat 2-3 %
#: above LAMMPS at every phase, each within its error).
FINE = "lammps-fine"
#: Our soft engine with LAMMPS' friction bound mu |F_n| (ours: mu max(F_n, 0)), the one law
#: difference left between the two: what it is worth (added after the full run, whose soft
#: engine sat 2-5 % above LAMMPS at every phase, each within its error).
BOUND = "soft-lammps-bound"
#: Each code's line in the figures (in this order) and its label.
STYLE = {"lammps": ("C3", ":"), "soft": ("C0", "--"), "event": ("k", "-"), STICKING: ("0.55", (0, (5, 1))),
         CLIPPED: ("C2", "-."), FINE: ("C1", ":"), BOUND: ("C0", ":")}
LABEL = {STICKING: "event, the soft law's beta0", CLIPPED: "LAMMPS, attractive end clipped",
         FINE: "LAMMPS, half the step", BOUND: "soft, LAMMPS' friction bound"}
#: The other decks, Grains.paper (rough, eps 0.85, mu 0.3), partitions 1 mm thick where there
#: are partitions (LAMMPS has no walls of zero thickness). ``runs``: (N, start), the start
#: ``uniform`` or ``full`` (all grains in the first compartment); ``seeds`` per code;
#: ``block``: periods per block of the statistics.
CELLS = {
    # Eggers' box of ground_eggers at A = 1.25 mm (Gamma 8): the flux F(n) over 100-1000 grains
    # in a compartment, from the grains falling out of a full one and from uniform starts (the
    # second seed and N = 700 added after the first full run, whose 7 runs left b +- 37 %)
    "eggers": {"geometry": geometry(2, 1.25e-3, partition_thickness=1e-3),
               "runs": [(n, "full") for n in (200, 400, 600, 800, 1000)]
               + [(n, "uniform") for n in (300, 500, 700)],
               "seeds": {"event": 2, "lammps": 2}, "warmup": 0, "periods": 100, "block": 20},
    # the paper's cell at a gas N (150 grains a compartment; the trap forms from about 2000)
    "cell": {"geometry": {**PAPER_CELL, "partition_thickness": 1e-3}, "runs": [(600, "uniform")],
             "seeds": {"event": 4, "soft": 2, "lammps": 2, STICKING: 4, FINE: 2, BOUND: 2}, "warmup": 10, "periods": 30,
             "block": 5},
    # one compartment past the onset (soft_clusters' compartment: N_c1 = 375 at eps 0.85), a
    # cluster from period 10-20 on (seeds 3-4 of soft, LAMMPS and the bound added with the bound,
    # whose 2 seeds put the cluster 9 % below our soft engine and 6 % below LAMMPS, z -1.8)
    "compartment": {"geometry": COMPARTMENT, "runs": [(800, "uniform")],
                    "seeds": {"event": 4, "soft": 4, "lammps": 4, CLIPPED: 1, STICKING: 4, BOUND: 4}, "warmup": 20,
                    "periods": 40,
                    "block": 10},
}
QUICK_CELLS = {
    "eggers": {**CELLS["eggers"], "runs": [(200, "full"), (200, "uniform")], "seeds": {"event": 1, "lammps": 1},
               "periods": 12, "block": 4},
    "cell": {**CELLS["cell"], "runs": [(100, "uniform")],
             "seeds": {"event": 1, "soft": 1, "lammps": 1, STICKING: 1, BOUND: 1},
             "warmup": 1, "periods": 2, "block": 1},
    "compartment": {**CELLS["compartment"], "runs": [(100, "uniform")], "seeds": {"event": 1, "lammps": 1},
                    "warmup": 1, "periods": 2, "block": 1},
}
#: The scalars compared: name -> (label, unit factor, unit).
SCALARS = {"height": ("mean height", 1e3, "mm"), "ke": ("kinetic energy of a grain", 1e9, "nJ"),
           "floor": ("floor contacts per grain and period", 1.0, "")}


def amplitude(gamma: float) -> float:
    """The amplitude [m] of the shaking of strength Gamma at the box's frequency (g = 9.81)."""
    return gamma * 9.81 / (2 * math.pi * BOX["frequency"]) ** 2


def gas_plan(ctx: Context) -> list:
    """The shaken gas's runs: (Gamma, engine, seed, RunSpec)."""
    q = QUICK if ctx.quick else FULL
    engines = [e for e in ENGINES if e != "lammps" or available()]
    return [(gamma, e, s, spec("shaken_gas", {**BOX, **GRAINS, "amplitude": amplitude(gamma), "n_grains": q["n"],
                                              "engine": e, "warmup": q["warmup"]}, s,
                               q["warmup"] + q["periods"]))
            for gamma in q["gammas"] for e in engines for s in range(1, q["seeds"][e] + 1)]


def _code(engine: str, params: dict) -> dict:
    """A code's run parameters: ``engine`` and, for LAMMPS' clipped contacts, ``clip``; for
    LAMMPS on a shorter step, ``finer``; for our soft engine with LAMMPS' friction bound,
    ``friction_cap``; for the sticking event engine, the soft law's tangential restitution of
    these grains here."""
    if engine == CLIPPED:
        return {"engine": "lammps", "clip": True}
    if engine == FINE:
        return {"engine": "lammps", "finer": 2}
    if engine == BOUND:
        return {"engine": "soft", "friction_cap": "absolute"}
    if engine == STICKING:
        return {"engine": "event", "tangential_restitution": sticking_beta0(params)}
    return {"engine": engine}


def sticking_beta0(params: dict) -> float:
    """The sticking limit of the soft engine's pair contacts (its largest tangential
    restitution, :func:`paper_checks.soft_gas.sticking_beta0`) for the grains and container
    of run parameters ``params``."""
    from edmd.simulation import split_parameters

    from .soft_gas import sticking_beta0 as soft_sticking
    container, grains, *_ = split_parameters({k: v for k, v in params.items() if k != "fillings"})
    return round(soft_sticking(grains.friction, grains, container), 9)


def cell_plan(ctx: Context) -> list:
    """The runs of the cells and of Eggers' box: (part, N, start, engine, seed, RunSpec)."""
    out = []
    for part, setup in (QUICK_CELLS if ctx.quick else CELLS).items():
        for n, start in setup["runs"]:
            fill = {"fillings": (n,) + (0,) * (setup["geometry"]["compartments"][0] - 1)} if start == "full" else {}
            for e, seeds in setup["seeds"].items():
                if e != "event" and not available():
                    continue
                for s in range(1, seeds + 1):
                    base = ctx.parameters(setup["geometry"], n)
                    params = {**base, **fill, **_code(e, base), "warmup": setup["warmup"]}
                    length = setup["warmup"] + setup["periods"]
                    out.append((part, n, start, e, s, spec("cell_sample", params, s, length)))
    return out


def plan(ctx: Context) -> list:
    """Every run of the check: the shaken gas's (``gas_plan``) and the cells' (``cell_plan``)."""
    return [("gas", *entry) for entry in gas_plan(ctx)] + [("cells", *entry) for entry in cell_plan(ctx)]


def blocks(records) -> dict:
    """Per observable, the values of every block of BLOCK periods (a quarter of a short run) of
    the records: ``height``, ``ke`` (mean over the phases), ``floor``, ``profile`` (the share of
    the heights in each bin), and ``ke_phase`` (the mean over all periods at each phase)."""
    out = {k: [] for k in ("height", "ke", "floor", "floor_merged", "profile")}
    for rec in records:
        p = len(rec["height"])
        size = max(1, min(BLOCK, p // 4))
        for b in range(p // size):
            sl = slice(b * size, (b + 1) * size)
            out["height"].append(rec["height"][sl].mean())
            out["ke"].append(rec["ke"][sl].mean())
            out["floor"].append(rec["floor"][sl].mean())
            if "floor_merged" in rec:
                out["floor_merged"].append(rec["floor_merged"][sl].mean())
            prof = rec["profile"][sl].sum(axis=0).astype(float)
            out["profile"].append(prof / max(prof.sum(), 1))
    res = {k: np.array(v) for k, v in out.items()}
    res["ke_phase"] = np.mean([rec["ke"].mean(axis=0) for rec in records], axis=0)
    return res


def mean_err(values) -> tuple[float, float]:
    """Mean and standard error of block values (nan error for one block)."""
    v = np.asarray(values, float)
    return float(v.mean(axis=0).item() if v.ndim == 1 else v.mean()), (
        float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan)


def profile_chi2(a, b) -> tuple[float, int]:
    """chi2 per bin of two codes' block profiles (bins holding 0.2 % or more of the heights)."""
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    ea = a.std(axis=0, ddof=1) / math.sqrt(len(a)) if len(a) > 1 else np.full(ma.shape, np.nan)
    eb = b.std(axis=0, ddof=1) / math.sqrt(len(b)) if len(b) > 1 else np.full(mb.shape, np.nan)
    use = (0.5 * (ma + mb) >= 2e-3) & (np.hypot(ea, eb) > 0)
    z = (ma - mb)[use] / np.hypot(ea, eb)[use]
    return float(np.mean(z * z)) if z.size else math.nan, int(use.sum())


def z_score(ours, ref) -> tuple[float, float, float, float, float]:
    """(mean, error) of both block sets and z = (ours - ref) / hypot(errors) (nan if an error
    is missing)."""
    (a, ea), (b, eb) = mean_err(ours), mean_err(ref)
    return a, ea, b, eb, (a - b) / math.hypot(ea, eb) if ea > 0 and eb > 0 else math.nan


def compared(quantity: str, ours, ref, factor: float = 1.0, why: str = "", against: str = "LAMMPS") -> Check:
    """The row comparing the block values ``ours`` with ``ref`` (|z| < Z_MAX), in units of
    ``factor``."""
    a, ea, b, eb, z = z_score(ours, ref)
    return Check("outside_lammps", quantity, round(a * factor, 4), round(b * factor, 4), f"|z| < {Z_MAX}",
                 verdict(abs(z) < Z_MAX) if math.isfinite(z) else "INFO",
                 note=f"z = {z:+.2f}; {100 * (a / b - 1):+.2f} %; +- {ea * factor:.2g} and {eb * factor:.2g} "
                 f"({len(ours)} and {len(ref)} blocks{', ' + against if against != 'LAMMPS' else ''})" + why)


def compared_phases(quantity: str, ours, ref, factor: float) -> Check:
    """The row comparing block values at the four phases (columns), PASS while every phase's
    |z| < Z_MAX."""
    scores = [z_score(ours[:, q], ref[:, q]) for q in range(ours.shape[1])]
    zs = np.array([sc[4] for sc in scores])
    return Check("outside_lammps", quantity, tuple(round(sc[0] * factor, 3) for sc in scores),
                 tuple(round(sc[2] * factor, 3) for sc in scores), f"|z| < {Z_MAX} at every phase",
                 verdict(bool(np.all(np.abs(zs) < Z_MAX))) if np.all(np.isfinite(zs)) else "INFO",
                 note="z = " + ", ".join(f"{z:+.2f}" for z in zs) + f" at phases 0, 1/4, 1/2, 3/4 "
                 f"({len(ours)} and {len(ref)} blocks)")


def profile_row(quantity: str, ours, ref, unit: str) -> Check:
    """The row comparing two codes' block profiles (chi2 per bin < CHI2_MAX)."""
    chi2, bins = profile_chi2(ours, ref)
    return Check("outside_lammps", quantity, round(chi2, 3), 1.0, f"< {CHI2_MAX}",
                 verdict(chi2 < CHI2_MAX) if math.isfinite(chi2) else "INFO", note=f"{bins} bins of {unit}")


def gas_rows(found) -> tuple[list[Check], dict]:
    """The shaken gas's rows, and its block values per (Gamma, engine)."""
    rows, measured = [], {}
    for gamma in sorted({g for g, *_ in found}):
        for e in ENGINES:
            recs = [rec for g, ee, _s, rec in found if g == gamma and ee == e]
            if recs:
                measured[(gamma, e)] = blocks(recs)
        ref = measured.get((gamma, "lammps"))
        for e in ("soft", "event"):
            ours = measured.get((gamma, e))
            if ours is None or ref is None:
                continue
            for key, (label, factor, unit) in SCALARS.items():
                rows.append(compared(f"Gamma = {gamma:g}: {label}, our {e} engine against LAMMPS"
                                     + (f" [{unit}]" if unit else ""), ours[key], ref[key], factor))
            if len(ours["floor_merged"]):
                rows.append(compared(f"Gamma = {gamma:g}: floor contacts per grain and period, our {e} "
                                     "engine's hits less than a soft wall contact apart as one, against LAMMPS",
                                     ours["floor_merged"], ref["floor"],
                                     why=": a hard grain hit again within the soft contact's duration is one "
                                     "soft contact"))
            rows.append(profile_row(f"Gamma = {gamma:g}: height profile, our {e} engine against LAMMPS "
                                    "(chi2 per bin)", ours["profile"], ref["profile"],
                                    f"{1e3 * (HEIGHT_BINS[1] - HEIGHT_BINS[0]):g} mm"))
    return rows, measured


def cell_blocks(records, block: int) -> dict:
    """Block values of ``cell_sample`` records: ``ke`` (blocks, 4) and, in a cell, ``D``
    (blocks,), ``profile`` (blocks, bins) the share of |z| per bin over the four phases and
    ``phase_profile`` (4, blocks, bins) at each phase."""
    out = {"ke": [], "D": [], "profile": [], "phase_profile": []}
    for rec in records:
        for b in range(len(rec["ke"]) // block):
            sl = slice(b * block, (b + 1) * block)
            out["ke"].append(rec["ke"][sl].mean(axis=0))
            if "D" in rec:
                out["D"].append(rec["D"][sl].mean())
                prof = rec["zprof"][sl].sum(axis=0).astype(float)                   # (4, bins)
                out["phase_profile"].append(prof / prof.sum(axis=1, keepdims=True))
                out["profile"].append(prof.sum(axis=0) / prof.sum())
    res = {k: np.array(v) for k, v in out.items()}
    if len(res["phase_profile"]):
        res["phase_profile"] = res["phase_profile"].transpose(1, 0, 2)
    return res


def _flux_runs(records) -> list[dict]:
    """The fillings and transitions of ``cell_sample`` records, as ground_eggers' runs."""
    return [{"fillings": np.asarray(r["fillings"], np.int64), "transitions": np.asarray(r["transitions"], np.int64)}
            for r in records]


def _fit(runs):
    import reduced
    return reduced.fit_eggers_flux(*flux_points(runs, width=20))


def _jackknife(values) -> np.ndarray:
    """The jackknife standard error of leave-one-out estimates ``values`` (R, ...)."""
    v = np.asarray(values, float)
    r = len(v)
    return np.sqrt((r - 1) / r * np.sum((v - v.mean(axis=0)) ** 2, axis=0))


def eggers_flux(records) -> dict:
    """Eggers' F = a n^2 exp(-b n^2) fitted to the outflow of ``records`` (runs pooled as in
    ground_eggers: 20 grains a bin, each run's first periods left out), with the errors of a
    and b from a jackknife over the runs (periods are correlated: the fit's own errors are
    too small); ``points`` (n, <X_n>, error), ``F`` and the leave-one-out fits' (a, b), ``loo``."""
    runs = _flux_runs(records)
    F = _fit(runs)
    out = {"points": flux_points(runs, width=20), "F": F, "a": F.a, "b": F.b, "runs": len(runs),
           "err_a": math.nan, "err_b": math.nan}
    if len(runs) > 2:
        out["loo"] = np.array([(f.a, f.b) for f in (_fit(runs[:i] + runs[i + 1:]) for i in range(len(runs)))])
        out["err_a"], out["err_b"] = _jackknife(out["loo"])
    return out


def eggers_rows(found, quick: bool) -> tuple[list[Check], dict]:
    """Eggers' box: each code's F(n) and its b and a, our event engine against LAMMPS; b's
    difference with the paired jackknife, and <X_n> bin by bin."""
    from .cluster_measures import matched_outflow, outflow_statistics
    by = {e: {(n, start, s): rec for n, start, ee, s, rec in found if ee == e} for e in ("event", "lammps")}
    rows, fits = [], {}
    for e, recs in by.items():
        if recs:
            try:
                fits[e] = eggers_flux([recs[k] for k in sorted(recs)])
            except (ValueError, RuntimeError) as exc:
                rows.append(Check("outside_lammps", f"Eggers' box: fit of F from the {e} runs",
                                  f"{type(exc).__name__}: {exc}", "converges", "-", "INFO" if quick else "FAIL"))
    if not {"event", "lammps"} <= set(fits):
        return rows, fits
    ours, ref = fits["event"], fits["lammps"]
    for key, label, unit in (("b", "b", 1e5), ("a", "a", 1e4)):
        za = (ours[key] - ref[key]) / math.hypot(ours[f"err_{key}"], ref[f"err_{key}"])
        rows.append(Check("outside_lammps", f"Eggers' box (A = 1.25 mm, 1 mm partition): {label} of F = a n^2 "
                          f"exp(-b n^2), our event engine against LAMMPS [1e-{'5' if key == 'b' else '4'}]",
                          round(ours[key] * unit, 4), round(ref[key] * unit, 4), f"|z| < {Z_MAX}",
                          verdict(abs(za) < Z_MAX) if math.isfinite(za) else "INFO",
                          note=f"z = {za:+.2f}; {100 * (ours[key] / ref[key] - 1):+.2f} %; jackknife errors "
                          f"+- {ours[f'err_{key}'] * unit:.2g} and {ref[f'err_{key}'] * unit:.2g} over "
                          f"{ours['runs']} and {ref['runs']} runs"))
    keys = sorted(by["event"])
    if keys == sorted(by["lammps"]) and "loo" in ours:
        # each code's error is mostly the spread of the runs' fillings, which both codes share
        # (the same starts): the difference's own error leaves the same run out of both
        err = float(_jackknife(ours["loo"][:, 1] - ref["loo"][:, 1]))
        z = (ours["b"] - ref["b"]) / err if err > 0 else math.nan
        rows.append(Check("outside_lammps", "Eggers' box: b, our event engine minus LAMMPS, with the paired "
                          "jackknife [1e-5]", round((ours["b"] - ref["b"]) * 1e5, 4), 0.0, f"|z| < {Z_MAX}",
                          verdict(abs(z) < Z_MAX) if math.isfinite(z) else "INFO",
                          note=f"z = {z:+.2f}; +- {err * 1e5:.2g} (the same run left out of both codes, "
                          f"{len(keys)} runs; added after the first full run)"))
        stats = {e: outflow_statistics([by[e][k] for k in keys], skip=SETTLE) for e in by}
        bins = matched_outflow(stats["event"], stats["lammps"], width=20)
        z2 = [(ma - mb) ** 2 / (ea ** 2 + eb ** 2) for ma, ea, mb, eb, _ca, _cb in bins.values() if ea > 0 and eb > 0]
        rows.append(Check("outside_lammps", "Eggers' box: <X_n> bin by bin, our event engine against LAMMPS "
                          "(chi2 per bin)", round(float(np.mean(z2)), 3) if z2 else math.nan, 1.0,
                          "info (errors from the scatter of single periods: correlated periods make it larger)",
                          "INFO", note=f"{len(z2)} bins of 20 grains, the same fillings in both"))
    rows.append(Check("outside_lammps", "Eggers' box: the flux model's pitchfork N_c = 2 / sqrt(b), our "
                      "event engine against LAMMPS [grains]", round(ours["F"].pitchfork_n, 1),
                      round(ref["F"].pitchfork_n, 1), "follows b", "INFO"))
    return rows, fits


def cell_rows(found, setup: dict, part: str, label: str) -> tuple[list[Check], dict]:
    """The paper's cell at a gas N or one compartment past the onset: each code's kinetic
    energy at the four phases, |z| profile (and in the compartment D and the profile at each
    phase) against LAMMPS; the clipped LAMMPS against LAMMPS. ``setup``: the part's entry of
    CELLS (or QUICK_CELLS)."""
    codes = {ee for _n, _st, ee, _s, _r in found}
    measured = {e: cell_blocks([rec for _n, _st, ee, _s, rec in found if ee == e], setup["block"])
                for e in STYLE if e in codes}
    ref, rows = measured.get("lammps"), []
    if ref is None:
        return rows, measured
    for e in ("soft", "event", STICKING, BOUND, CLIPPED, FINE):
        ours = measured.get(e)
        if ours is None or not len(ours["ke"]):
            continue
        who = {CLIPPED: "LAMMPS with clipped contacts", STICKING: "our event engine with the soft law's "
               "beta0", FINE: "LAMMPS on half the step",
               BOUND: "our soft engine with LAMMPS' friction bound"}.get(e, f"our {e} engine")
        mine = [compared_phases(f"{label}: kinetic energy of a grain at four phases, {who} against LAMMPS [nJ]",
                                ours["ke"], ref["ke"], 1e9),
                profile_row(f"{label}: |z| profile over the four phases, {who} against LAMMPS (chi2 per bin)",
                            ours["profile"], ref["profile"], "1 mm")]
        if part == "compartment":
            mine.append(compared(f"{label}: D (KS statistic of the heights), {who} against LAMMPS",
                                 ours["D"], ref["D"]))
            chi = [profile_chi2(ours["phase_profile"][q], ref["phase_profile"][q])[0] for q in range(4)]
            mine.append(Check("outside_lammps", f"{label}: |z| profile at each of four phases, {who} against "
                              "LAMMPS (largest chi2 per bin)", round(max(chi), 3), 1.0, f"< {CHI2_MAX}",
                              verdict(max(chi) < CHI2_MAX) if all(map(math.isfinite, chi)) else "INFO",
                              note="chi2 per bin " + ", ".join(f"{c:.2f}" for c in chi)
                              + " at phases 0, 1/4, 1/2, 3/4"))
        if e in (CLIPPED, FINE):    # not a comparison of codes: what the attractive end, the step is worth
            what = "the contacts' attractive end" if e == CLIPPED else "LAMMPS' step"
            mine = [dataclasses.replace(r, status="INFO", note=r.note + f"; a measured effect of {what}, not a "
                                        "code comparison") for r in mine]
        rows += mine
    if BOUND in measured and "soft" in measured:    # the bound's effect, one law against the other
        rows.append(dataclasses.replace(
            compared_phases(f"{label}: kinetic energy of a grain at four phases, our soft engine with LAMMPS' "
                            "friction bound against ours [nJ]", measured[BOUND]["ke"], measured["soft"]["ke"], 1e9),
            status="INFO"))
    return rows, measured


def run(ctx: Context) -> list[Check]:
    found, row = recorded(ctx, "outside_lammps", plan(ctx))
    rows = [row]
    if not available():
        rows.append(Check("outside_lammps", "LAMMPS installed", "no", "yes", "pip install -e '.[lammps]'",
                          "INFO" if ctx.quick else "FAIL"))
    gas, measured = gas_rows([entry[1:] for entry in found if entry[0] == "gas"])
    rows += gas
    cells = [entry[1:] for entry in found if entry[0] == "cells"]
    eggers, fits = eggers_rows([c[1:] for c in cells if c[0] == "eggers"], ctx.quick)
    rows += eggers
    parts, setups = {}, QUICK_CELLS if ctx.quick else CELLS
    for part, label in (("cell", "the paper's cell, gas"), ("compartment", "one compartment past the onset")):
        found_part = [c[1:] for c in cells if c[0] == part]
        n = found_part[0][0] if found_part else 0
        more, parts[part] = cell_rows(found_part, setups[part], part, f"{label} (N = {n})")
        rows += more
    if measured:
        ctx.save(plot(measured), "outside_lammps")
    if fits or any(parts.values()):
        ctx.save(plot_cells(fits, parts), "outside_lammps_cells")
    if ctx.quick:          # a few periods test nothing: the quick mode's comparisons inform
        rows[1:] = [dataclasses.replace(r, status="INFO") if r.status in ("PASS", "FAIL") else r for r in rows[1:]]
    return rows


def plot(measured):
    """Height profiles and the kinetic energy at each phase, per Gamma and code; the Figure."""
    import matplotlib.pyplot as plt
    gammas = sorted({g for g, _e in measured})
    fig, axes = plt.subplots(2, len(gammas), figsize=(5.5 * len(gammas), 7), layout="constrained",
                             squeeze=False)
    z = 0.5 * (HEIGHT_BINS[1:] + HEIGHT_BINS[:-1]) * 1e3
    for j, gamma in enumerate(gammas):
        ax, bx = axes[0, j], axes[1, j]
        for e in ENGINES:
            m = measured.get((gamma, e))
            if m is None:
                continue
            c, ls = STYLE[e]
            ax.plot(z, m["profile"].mean(axis=0) / (z[1] - z[0]), color=c, ls=ls, label=f"{e} ({len(m['ke'])} blocks)")
            bx.plot(np.arange(PHASES) / PHASES, 1e9 * m["ke_phase"], color=c, ls=ls, marker="o", ms=3, label=e)
        ax.set_xlabel("height above the floor [mm]")
        ax.set_ylabel("share of the grains per mm")
        ax.set_title(f"Gamma = {gamma:g}, 40 Hz", fontsize="small")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="x-small")
        bx.set_xlabel("phase of the shaking [periods]")
        bx.set_ylabel("kinetic energy of a grain [nJ]")
        bx.legend(fontsize="x-small")
    return fig



def plot_cells(fits: dict, parts: dict):
    """Eggers' F(n) from both codes with their fits; the paper's cell's kinetic energy at the
    four phases and |z| profile; one compartment's |z| profile at each phase; the Figure."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5), layout="constrained")
    ax = axes[0, 0]
    for e, f in fits.items():
        c, _ls = STYLE[e]
        n, m, s = f["points"]
        ax.errorbar(n, m, s, fmt="o", ms=3, color=c, label=f"{e}: b = {f['b'] * 1e5:.3f}e-5 +- {f['err_b'] * 1e5:.2g}")
        grid = np.linspace(0, max(n.max(), 1), 300)
        ax.plot(grid, f["F"](grid), color=c, lw=1)
    ax.set(xlabel="grains in the compartment n", ylabel="<X_n> [grains per period]",
           title="Eggers' box, A = 1.25 mm, 40 Hz, 1 mm partition")
    ax.legend(fontsize="x-small")
    cell, comp = parts.get("cell", {}), parts.get("compartment", {})
    phases = np.arange(4) / 4
    for ax, m, title in ((axes[0, 1], cell, "the paper's cell, gas"), (axes[1, 0], comp, "one compartment, cluster")):
        for e, b in m.items():
            if len(b["ke"]):
                c, ls = STYLE[e]
                err = b["ke"].std(axis=0, ddof=1) / np.sqrt(len(b["ke"])) if len(b["ke"]) > 1 else None
                ax.errorbar(phases, 1e9 * b["ke"].mean(axis=0), None if err is None else 1e9 * err, color=c, ls=ls,
                            marker="o", ms=3, capsize=2, label=LABEL.get(e, e))
        ax.set(xlabel="phase of the pistons [periods]", ylabel="kinetic energy of a grain [nJ]", title=title)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="x-small")
    for ax, m, title in ((axes[0, 2], cell, "the paper's cell, gas: |z| over the phases"),):
        for e, b in m.items():
            if len(b["profile"]):
                c, ls = STYLE[e]
                ax.plot(np.arange(b["profile"].shape[1]) + 0.5, b["profile"].mean(axis=0), color=c, ls=ls,
                        label=LABEL.get(e, e))
        ax.set(xlabel="|z| from the mid-plane [mm]", ylabel="share of the grains per mm", title=title)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="x-small")
    for k, (ax, qs) in enumerate(((axes[1, 1], (0, 1)), (axes[1, 2], (2, 3)))):
        for q in qs:
            for e, b in comp.items():
                if len(b["phase_profile"]):
                    c, ls = STYLE[e]
                    ax.plot(np.arange(b["phase_profile"].shape[2]) + 0.5, b["phase_profile"][q].mean(axis=0),
                            color=c, ls=ls, alpha=1.0 if q == qs[0] else 0.5,
                            label=f"{LABEL.get(e, e)}, phase {q}/4" if e in ("event", "lammps") or q == qs[0]
                            else None)
        ax.set(xlabel="|z| from the mid-plane [mm]", ylabel="share of the grains per mm",
               title=f"one compartment, cluster: phases {qs[0]}/4 (dark) and {qs[1]}/4 (light)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="x-small")
    return fig
