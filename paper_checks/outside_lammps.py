"""outside_lammps: an independent code, LAMMPS, beside our two engines on the same decks.

Our ground experiments and rough-sphere results were checked only against our own soft
engine, which shares our geometry and habits. Here LAMMPS (``pip install -e '.[lammps]'``)
runs the same deck with our soft contact law mapped onto its granular models
(:mod:`paper_checks._outside` says how, and what does not map exactly).

The gas above a shaken floor: an :class:`edmd.ShakenBox` of 25 x 25 mm, 100 mm high, no
partitions, 600 smooth grains (R 0.5 mm, eps 0.8, 0.4 of a monolayer), shaken at 40 Hz
with Gamma = 4 and 8, in the box's frame (every wall at rest, the field -g + A omega^2
sin(omega t)). Each code from the same initial states (seeds), 40 periods left out (the
mean height settles in 20-40), then 80 sampled at 8 phases of every period: the mean
height, the kinetic energy of a grain and the floor contacts per grain and period, and the
height profile (0-40 mm).

Tolerances, written before the runs: every scalar as a mean over blocks of 20 periods of all
seeds, its standard error from the blocks' spread, z = (ours - LAMMPS) / hypot(errors);
PASS while |z| < 3.5 (the criterion of ``soft_gas``), for our soft engine (the same
contact law: the codes differ in their integrators' details only) and for our event engine
(hard spheres: the soft contact's finite stiffness may show; a failure is reported with its
size, not loosened). The profile: chi2 of the bins' z per bin, PASS below 3.

The quick mode (slow tier): 100 grains, Gamma = 8, one seed per code, 4 sampled periods
after 4 of warm-up; without LAMMPS installed its rows say so (FAIL in the full mode).
"""
from __future__ import annotations

import math

import numpy as np

from ._common import Check, Context, recorded, verdict
from ._outside import BLOCK, HEIGHT_BINS, PHASES, available
from ._records import spec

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
#: The scalars compared: name -> (label, unit factor, unit).
SCALARS = {"height": ("mean height", 1e3, "mm"), "ke": ("kinetic energy of a grain", 1e9, "nJ"),
           "floor": ("floor contacts per grain and period", 1.0, "")}


def amplitude(gamma: float) -> float:
    """The amplitude [m] of the shaking of strength Gamma at the box's frequency (g = 9.81)."""
    return gamma * 9.81 / (2 * math.pi * BOX["frequency"]) ** 2


def plan(ctx: Context) -> list:
    """The runs: (Gamma, engine, seed, RunSpec)."""
    q = QUICK if ctx.quick else FULL
    engines = [e for e in ENGINES if e != "lammps" or available()]
    return [(gamma, e, s, spec("shaken_gas", {**BOX, **GRAINS, "amplitude": amplitude(gamma), "n_grains": q["n"],
                                              "engine": e, "warmup": q["warmup"]}, s,
                               q["warmup"] + q["periods"]))
            for gamma in q["gammas"] for e in engines for s in range(1, q["seeds"][e] + 1)]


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


def run(ctx: Context) -> list[Check]:
    found, row = recorded(ctx, "outside_lammps", plan(ctx))
    rows = [row]
    if not available():
        rows.append(Check("outside_lammps", "LAMMPS installed", "no", "yes", "pip install -e '.[lammps]'",
                          "INFO" if ctx.quick else "FAIL"))
    measured = {}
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
                (a, ea), (b, eb) = mean_err(ours[key]), mean_err(ref[key])
                z = (a - b) / math.hypot(ea, eb) if ea > 0 and eb > 0 else math.nan
                rows.append(Check("outside_lammps", f"Gamma = {gamma:g}: {label}, our {e} engine against "
                                  "LAMMPS" + (f" [{unit}]" if unit else ""), round(a * factor, 4),
                                  round(b * factor, 4), f"|z| < {Z_MAX}",
                                  verdict(abs(z) < Z_MAX) if math.isfinite(z) else "INFO",
                                  note=f"z = {z:+.2f}; {100 * (a / b - 1):+.2f} %; +- {ea * factor:.2g} "
                                  f"and {eb * factor:.2g} ({len(ours[key])} and {len(ref[key])} blocks)"))
            if len(ours["floor_merged"]):
                (a, ea), (b, eb) = mean_err(ours["floor_merged"]), mean_err(ref["floor"])
                z = (a - b) / math.hypot(ea, eb) if ea > 0 and eb > 0 else math.nan
                rows.append(Check("outside_lammps", f"Gamma = {gamma:g}: floor contacts per grain and period, "
                                  f"our {e} engine's hits less than a soft wall contact apart as one, against "
                                  "LAMMPS", round(a, 4), round(b, 4), f"|z| < {Z_MAX}",
                                  verdict(abs(z) < Z_MAX) if math.isfinite(z) else "INFO",
                                  note=f"z = {z:+.2f}; {100 * (a / b - 1):+.2f} %: a hard grain hit again "
                                  "within the soft contact's duration is one soft contact"))
            chi2, bins = profile_chi2(ours["profile"], ref["profile"])
            rows.append(Check("outside_lammps", f"Gamma = {gamma:g}: height profile, our {e} engine against "
                              "LAMMPS (chi2 per bin)", round(chi2, 3), 1.0, f"< {CHI2_MAX}",
                              verdict(chi2 < CHI2_MAX) if math.isfinite(chi2) else "INFO",
                              note=f"{bins} bins of {1e3 * (HEIGHT_BINS[1] - HEIGHT_BINS[0]):g} mm"))
    if measured:
        ctx.save(plot(measured), "outside_lammps")
    return rows


def plot(measured):
    """Height profiles and the kinetic energy at each phase, per Gamma and code; the Figure."""
    import matplotlib.pyplot as plt
    gammas = sorted({g for g, _e in measured})
    fig, axes = plt.subplots(2, len(gammas), figsize=(5.5 * len(gammas), 7), layout="constrained",
                             squeeze=False)
    z = 0.5 * (HEIGHT_BINS[1:] + HEIGHT_BINS[:-1]) * 1e3
    style = {"event": ("k", "-"), "soft": ("C0", "--"), "lammps": ("C3", ":")}
    for j, gamma in enumerate(gammas):
        ax, bx = axes[0, j], axes[1, j]
        for e in ENGINES:
            m = measured.get((gamma, e))
            if m is None:
                continue
            c, ls = style[e]
            ax.plot(z, m["profile"].mean(axis=0) / (z[1] - z[0]), color=c, ls=ls, label=f"{e} ({len(m['ke'])} blocks)")
            bx.plot(np.arange(PHASES) / PHASES, 1e9 * m["ke_phase"], color=c, ls=ls, marker="o", ms=3, label=e)
        ax.set_xlabel("height above the floor [mm]")
        ax.set_ylabel("share of the grains per mm")
        ax.set_title(f"Gamma = {gamma:g}, 40 Hz", fontsize="small")
        ax.legend(fontsize="x-small")
        bx.set_xlabel("phase of the shaking [periods]")
        bx.set_ylabel("kinetic energy of a grain [nJ]")
        bx.legend(fontsize="x-small")
    return fig
