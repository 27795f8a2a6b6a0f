"""soft_gas: the event engine against the paper's own model (soft spheres) in the driven gas.

The paper's cell with :data:`N_GAS` grains (a gas: no compartment traps), :data:`PERIODS`
periods of which the first ``GAS_WARMUP`` settle, measured in blocks of ``GAS_BLOCK`` periods
(:mod:`paper_checks._records`, kind ``gas``: every run a record the moment it ends). Per
variant, both engines from many seeds; each observable's mean over all blocks of all seeds
with its standard error (blocks of one run are nearly independent: over 400 event seeds the
variance of the seed means is 1.19 x the block variance / 4 for T, 0.9-1.05 x for the profile
bins), and z = (soft - event) / hypot(errors):

- granular temperature T at phase 0, piston contacts (the event engine's TC chatter on the
  accelerating piston counted as one contact, as the soft model has it), grain-grain
  collisions and the compartment flux per grain and period: PASS while |z| < 3.5;
- the density profile along z (10 bins between the pistons): chi2 of the bins' z, PASS below
  3 per bin, except at the paper's stiffness, where it is reported (INFO: the soft gas has
  about 3.5 % fewer grains in the middle, a finite-stiffness effect that k_n x 4 removes).

Variants: smooth spheres at the paper's stiffness; k_n x 4 (the soft engine's overlap R/100
set at twice the piston speed); mu = 0.3, the event engine given the soft contact's sticking
limit as beta0 (about 0). Seeds: the seed-to-seed spread of T is 1.8 %, so two soft seeds are
not a measurement (seeds 1 and 2 happen to run 2.6 % and 5 % hot, and made a first version
report a 4.7 % excess at the paper's stiffness; 12 soft seeds against 400 event seeds give
+0.8 +- 0.6 %). The full mode runs 8 soft seeds (4 with friction) against 48 event seeds; the
quick mode (the slow test tier) 4 against 16, without the stiffer variant: the same criteria,
less power. The grains
are the variants' own: the command line's grain options do not apply.
"""
from __future__ import annotations

import math

import numpy as np

from edmd import SpaceGrainsCell

from ._common import PAPER_CELL, Check, Context, verdict
from ._records import GAS_BINS, RecordStore, RunSpec

N_GAS = 250
PERIODS = 25
#: Variant -> (grain parameters of both engines, soft options, soft seeds (full, quick)). The
#: quick mode's 4 soft seeds against 16 event seeds: event-against-event splits of those sizes
#: (400 seeds) pass |z| < 3.5 in 99.4 % and chi2 < 30 in 99.7 % of the cases, 2 soft seeds in
#: 97.7 % and 98.1 %; the 4 x stiffer contact (twice the steps) runs in the full mode only.
VARIANTS = {
    "smooth": ({}, {}, (8, 4)),
    "soft k_n x 4": ({}, {"impact_speed": 2 * SpaceGrainsCell().impact_speed}, (8, 0)),
    "friction mu = 0.3": ({"friction": 0.3}, {}, (4, 4)),
}
EVENT_SEEDS = (48, 16)
OBSERVABLES = ("T", "piston", "pairs", "flux")
Z_MAX = 3.5


def sticking_beta0(friction: float, grains=None, container=None) -> float:
    """The tangential restitution of the soft contact's sticking limit (its Eq. 3 with k_t)
    for grain pairs of ``grains`` (default: ``edmd.Grains`` with this ``friction``) in
    ``container`` (default: the paper's cell): what the event engine is given to compare with
    the soft one."""
    import dataclasses

    import edmd
    from edmd.engines.soft.engine import SoftEngine
    one = edmd.Grains(n_grains=1, friction=friction) if grains is None else dataclasses.replace(grains, n_grains=1)
    probe = SoftEngine(edmd.SpaceGrainsCell() if container is None else container, one,
                       [[5e-3, 5e-3, 0.0]], [[0.0, 0.0, 0.0]])
    return float(probe.sticking_restitution[0])


def _grains(variant: str, engine: str) -> dict:
    """Grain parameters of one engine in a variant (the default grains otherwise)."""
    g = {"restitution": 0.9, "friction": 0.0, **VARIANTS[variant][0]}
    if engine == "event" and g["friction"] > 0:
        g["tangential_restitution"] = sticking_beta0(g["friction"])
    return g


def plan(quick: bool) -> dict:
    """Variant -> engine -> runs."""
    mode = 1 if quick else 0
    out = {}
    for variant, (_, options, soft_seeds) in VARIANTS.items():
        if not soft_seeds[mode]:
            continue
        out[variant] = {}
        for engine, seeds in (("soft", soft_seeds[mode]), ("event", EVENT_SEEDS[mode])):
            params = {**PAPER_CELL, **_grains(variant, engine), "n_grains": N_GAS}
            if engine == "soft":
                opts = {"threads": 1, **options}
                params.update(engine="soft", engine_options=tuple(sorted(opts.items())))
            parameters = tuple(sorted((k, v) for k, v in params.items()))
            out[variant][engine] = [RunSpec("gas", parameters, s, PERIODS,
                                            stage=0 if engine == "event" else 1)
                                    for s in range(1, seeds + 1)]
    return out


def pooled(records) -> dict:
    """Observable -> (mean, standard error) over all blocks of all records."""
    res = {}
    for key in (*OBSERVABLES, "profile"):
        blocks = np.concatenate([r[key] for r in records])
        res[key] = (blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / math.sqrt(len(blocks)))
    return res


def compare(soft: dict, event: dict) -> tuple[dict, np.ndarray, float]:
    """z of each observable, the profile bins' z and their chi2."""
    z = {k: (soft[k][0] - event[k][0]) / math.hypot(soft[k][1], event[k][1])
         for k in OBSERVABLES}
    zp = (soft["profile"][0] - event["profile"][0]) / np.hypot(soft["profile"][1],
                                                               event["profile"][1])
    return z, zp, float(np.sum(zp ** 2))


def run(ctx: Context) -> list:
    """Compute what is missing, then compare the engines per variant (rows, one figure)."""
    store = RecordStore(ctx.run_dir("soft_gas"))
    runs = plan(ctx.quick)
    # (the event runs of the smooth and the stiffer variant are the same runs)
    every = list(dict.fromkeys(r for by_engine in runs.values() for rs in by_engine.values()
                               for r in rs))
    failed = store.compute(every, jobs=ctx.jobs, label="soft_gas")["failed"]
    records = {r: store.get(r) for r in every}
    done = [r for r, rec in records.items() if rec is not None]
    cpu = {e: sum(records[r]["stats"]["cpu_s"] for r in done if r.engine == e) for e in
           ("soft", "event")}
    rows = [Check("soft_gas", "runs on record", len(done), len(every), "all",
                  verdict(len(done) == len(every)),
                  note=f"CPU: soft {cpu['soft'] / 60:.1f} min, event {cpu['event'] / 60:.1f} min")]
    if failed:
        rows.append(Check("soft_gas", "runs that failed", len(failed), 0, "none", "FAIL",
                          note="; ".join(f"{k}: {v}" for k, v in failed.items())[:600]))
        return rows
    profiles = {}
    for variant, by_engine in runs.items():
        soft = pooled([records[r] for r in by_engine["soft"]])
        event = pooled([records[r] for r in by_engine["event"]])
        z, zp, chi2 = compare(soft, event)
        seeds = f"{len(by_engine['soft'])} soft against {len(by_engine['event'])} event seeds"
        for key in OBSERVABLES:
            (ms, es), (me, ee) = soft[key], event[key]
            rows.append(Check("soft_gas", f"{variant}: {key} soft / event - 1", ms / me - 1, 0.0,
                              f"|z| < {Z_MAX}", verdict(abs(z[key]) < Z_MAX),
                              note=f"z = {z[key]:+.2f}; soft {ms:.4g} +- {es:.2g}, event "
                                   f"{me:.4g} +- {ee:.2g}; {seeds}"))
        stiff = variant != "smooth"
        rows.append(Check("soft_gas", f"{variant}: density profile chi2 ({GAS_BINS} bins)", chi2,
                          0.0, f"< {3 * GAS_BINS}" if stiff else "reported",
                          verdict(chi2 < 3 * GAS_BINS) if stiff else "INFO",
                          note=f"bins' z {np.round(zp, 1).tolist()}"))
        profiles[variant] = (soft["profile"], event["profile"])
    ctx.save(_plot(profiles), "soft_gas_profiles")
    return rows


def _plot(profiles: dict):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(profiles), figsize=(4.2 * len(profiles), 3.4), sharey=True)
    half = PAPER_CELL["piston_distance"] / 2 * 1e3
    centres = np.linspace(-half, half, GAS_BINS + 1)
    centres = (centres[1:] + centres[:-1]) / 2
    for ax, (variant, (soft, event)) in zip(np.atleast_1d(axes), profiles.items()):
        ax.errorbar(centres, event[0], yerr=event[1], fmt="o-", ms=3, label="event-driven")
        ax.errorbar(centres, soft[0], yerr=soft[1], fmt="s--", ms=3, label="soft spheres")
        ax.set_title(variant, fontsize=10)
        ax.set_xlabel("z between the pistons' mean positions [mm]")
    np.atleast_1d(axes)[0].set_ylabel("fraction of the grains per bin")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.suptitle(f"The driven gas, N = {N_GAS}, phase 0: event engine against soft spheres",
                 fontsize=10, y=1.03)
    return fig
