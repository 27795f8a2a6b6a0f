"""soft_mixture: the soft-sphere engine against the event engine in a driven binary mixture.

The paper's cell holding a gas of two species (no compartment traps): :data:`SMALL` grains of
0.5 mm and :data:`LARGE` of 1 mm radius, :data:`PERIODS` periods of which the first
``GAS_WARMUP`` settle, sampled at the end of every period (:mod:`paper_checks._records`, kind
``mixture_gas``: every run a record the moment it ends). The soft contact has one stiffness,
the heaviest pair's (overlap R/100 at the impact speed), and each pair's damping from its
reduced mass and restitution (``edmd.Mixture.soft_contact``). Per variant, both engines from
many seeds; per species, each observable's mean over all periods of all seeds with its
standard error (:func:`errors`: from the spread of the event seeds' means, the periods of a
run being correlated), and z = (soft - event) / hypot(errors), with criteria fixed before the
runs:

- granular temperature m <v^2> / 3 at phase 0 and the flux between compartments per grain
  and period (from the species' transition counts): PASS while |z| < :data:`Z_MAX`;
- the density profile along z (10 bins between the pistons' mean positions, each species
  normalised to its own count): chi2 of the bins' z, PASS below 3 per bin;
- grain-grain collisions per grain and period, all pairs together: |z| < :data:`Z_MAX`; per
  species pair the event engine's counts are reported (INFO): the soft engine counts the
  contacts of all pairs together only.

Variants: ``sizes`` (smooth, eps = 0.9 for every pair, one density: mass ratio 8) and
``materials`` (the large grains half as dense, mass ratio 4; eps 0.95 small, 0.8 large, the
unlike pair 0.85 given as a pair restitution). The false alarms of the criteria are measured
on the event engine alone (:func:`false_alarms`): random splits of the ``sizes`` event seeds
into two disjoint groups of the sizes compared, every criterion applied to each.

The full mode runs 10 soft seeds (``sizes``) and 6 (``materials``) against 96 event seeds
each (a soft run: about 160 s of CPU, an event run 0.1 s); the quick mode (the slow test
tier) ``sizes`` only, 2 soft seeds of :data:`QUICK_PERIODS` periods against 48 event seeds:
the same criteria, less power. Splits of those sizes fail some criterion in 1 % (full) and
0.6-2.6 % (quick) of the cases (measured on the full mode's event seeds before the soft runs).
"""
from __future__ import annotations

import math

import numpy as np

from ._common import PAPER_CELL, Check, Context, verdict
from ._records import GAS_BINS, RecordStore, RunSpec, pack_text

SMALL, LARGE = 160, 20
PERIODS, QUICK_PERIODS = 25, 15
Z_MAX = 3.5
CHI2_PER_BIN = 3.0
#: Variant -> (species' Grains fields, pair restitutions (i, j, eps), soft seeds (full, quick)).
VARIANTS = {
    "sizes": (({"n_grains": SMALL, "radius": 0.5e-3, "restitution": 0.9},
               {"n_grains": LARGE, "radius": 1.0e-3, "restitution": 0.9}), (), (10, 2)),
    "materials": (({"n_grains": SMALL, "radius": 0.5e-3, "restitution": 0.95},
                   {"n_grains": LARGE, "radius": 1.0e-3, "density": 1250.0, "restitution": 0.8}),
                  ((0, 1, 0.85),), (6, 0)),
}
EVENT_SEEDS = (96, 48)
SPECIES = ("small", "large")
#: Observables compared by |z| (per species, except ``collisions``).
OBSERVABLES = ("T", "flux", "collisions")


def parameters(variant: str, engine: str) -> dict:
    """Plain SI parameters of a ``mixture_gas`` run of one engine in a variant."""
    species, pairs, _ = VARIANTS[variant]
    grains = tuple(tuple(sorted({"friction": 0.0, **g}.items())) for g in species)
    params = {**PAPER_CELL, "species": grains, "pair_restitution": tuple(pairs),
              "n_grains": sum(g["n_grains"] for g in species)}
    if engine == "soft":
        params.update(engine="soft", engine_options=(("threads", 1),))
    return params


def plan(quick: bool) -> dict:
    """Variant -> engine -> runs."""
    mode = 1 if quick else 0
    periods = QUICK_PERIODS if quick else PERIODS
    out = {}
    for variant, (_, _, soft_seeds) in VARIANTS.items():
        if not soft_seeds[mode]:
            continue
        out[variant] = {}
        for engine, seeds in (("soft", soft_seeds[mode]), ("event", EVENT_SEEDS[mode])):
            p = parameters(variant, engine)
            out[variant][engine] = [RunSpec("mixture_gas", tuple(sorted(p.items())), s, periods,
                                            stage=0 if engine == "event" else 1)
                                    for s in range(1, seeds + 1)]
    return out


# -- the statistics ---------------------------------------------------------------------------------
def series(records, key: str) -> np.ndarray:
    """(runs, periods, values) of one observable: ``T`` and ``flux`` (.., species),
    ``collisions`` per grain and period (.., 1), ``profile`` (.., species x bins)."""
    x = np.array([np.asarray(r[key], float) for r in records])
    if key == "collisions":
        return x[..., None] / (SMALL + LARGE)
    return x.reshape(x.shape[0], x.shape[1], -1)


def errors(soft: np.ndarray, event: np.ndarray) -> dict:
    """Means and standard errors of the soft and the event runs of one observable, each
    (runs, periods, values), and their z.

    The periods of a run are correlated (the variance of a run's mean is up to 2.4 x its
    period-to-period variance / periods): the event engine's error is the spread of its seeds'
    means / sqrt(seeds); the soft engine's, with few seeds, the event engine's seed spread
    scaled by the ratio of the engines' period-to-period spreads (the same correlation, which
    the null hypothesis gives both) / sqrt(soft seeds)."""
    def within(x):
        return x.var(axis=1, ddof=1).mean(axis=0)
    seed_sd = event.mean(axis=1).std(axis=0, ddof=1)
    ratio = np.maximum(1.0, np.sqrt(within(soft) / np.where(within(event) > 0, within(event), np.inf)))
    ms, me = soft.mean(axis=(0, 1)), event.mean(axis=(0, 1))
    es = np.where(within(event) > 0, seed_sd * ratio, 0.0) / math.sqrt(len(soft))
    ee = seed_sd / math.sqrt(len(event))
    se = np.hypot(es, ee)
    z = np.where(se > 0, (ms - me) / np.where(se > 0, se, 1.0), 0.0)
    return {"soft": ms, "soft_err": es, "event": me, "event_err": ee, "z": z}


def compare(soft_records, event_records) -> dict:
    """Observable -> :func:`errors` (``profile`` also with ``chi2`` per species)."""
    out = {}
    for key in (*OBSERVABLES, "profile"):
        out[key] = errors(series(soft_records, key), series(event_records, key))
    zp = out["profile"]["z"].reshape(len(SPECIES), GAS_BINS)
    out["profile"]["chi2"] = np.sum(zp ** 2, axis=1)
    return out


def passes(c: dict) -> dict:
    """Criterion -> passed, of one comparison."""
    ok = {f"{key} {SPECIES[i]}": abs(z) < Z_MAX for key in ("T", "flux")
          for i, z in enumerate(c[key]["z"])}
    ok["collisions"] = abs(c["collisions"]["z"][0]) < Z_MAX
    ok.update({f"profile {name}": chi2 < CHI2_PER_BIN * GAS_BINS
               for name, chi2 in zip(SPECIES, c["profile"]["chi2"])})
    return ok


def false_alarms(event_records, n_soft: int, *, splits: int = 2000, seed: int = 0) -> dict:
    """Criterion -> fraction of random splits of the event runs into two disjoint groups
    (``n_soft`` against the rest) that fail it; ``"any"``: that fail at least one."""
    rng = np.random.default_rng(seed)
    n = len(event_records)
    fails = []
    for _ in range(splits):
        order = rng.permutation(n)
        a = [event_records[i] for i in order[:n_soft]]
        b = [event_records[i] for i in order[n_soft:]]
        fails.append({k: not v for k, v in passes(compare(a, b)).items()})
    out = {k: float(np.mean([f[k] for f in fails])) for k in fails[0]}
    out["any"] = float(np.mean([any(f.values()) for f in fails]))
    return out


# -- the check --------------------------------------------------------------------------------------
def store(ctx: Context) -> RecordStore:
    """The records (raw in ``runs/``, the compact table ``soft_mixture-<mode>-records.npz``)."""
    return RecordStore(ctx.run_dir("soft_mixture"), table=ctx.table_path("soft_mixture"),
                       use_table=not ctx.regenerate)


def _value(c: dict, i: int) -> str:
    return (f"soft {c['soft'][i]:.4g} +- {c['soft_err'][i]:.2g}, event {c['event'][i]:.4g} "
            f"+- {c['event_err'][i]:.2g}")


def run(ctx: Context) -> list:
    """Compute what is missing, then compare the engines per variant (rows, one figure)."""
    records_of = store(ctx)
    runs = plan(ctx.quick)
    every = list(dict.fromkeys(r for by in runs.values() for rs in by.values() for r in rs))
    failed = {} if ctx.cached else records_of.compute(every, jobs=ctx.jobs,
                                                      label="soft_mixture")["failed"]
    records = {r: records_of.get(r) for r in every}
    done = [r for r, rec in records.items() if rec is not None]
    if len(done) == len(every) and any(records_of.raw(r) is not None for r in every) and not ctx.quick:
        print("soft_mixture: " + pack_text(records_of.pack(every)))
    cpu = {e: sum(records[r]["stats"]["cpu_s"] for r in done if r.engine == e) for e in ("soft", "event")}
    rows = [Check("soft_mixture", "runs on record", len(done), len(every), "all",
                  verdict(len(done) == len(every)),
                  note=f"CPU: soft {cpu['soft'] / 60:.1f} min, event {cpu['event'] / 60:.1f} min")]
    if failed or len(done) < len(every):
        if failed:
            rows.append(Check("soft_mixture", "runs that failed", len(failed), 0, "none", "FAIL",
                              note="; ".join(f"{k}: {v}" for k, v in failed.items())[:600]))
        return rows
    figure = {}
    for variant, by_engine in runs.items():
        soft = [records[r] for r in by_engine["soft"]]
        event = [records[r] for r in by_engine["event"]]
        c = compare(soft, event)
        ok = passes(c)
        seeds = f"{len(soft)} soft against {len(event)} event seeds"
        for key, label in (("T", "granular temperature"), ("flux", "flux per grain and period")):
            for i, name in enumerate(SPECIES):
                z = c[key]["z"][i]
                rows.append(Check("soft_mixture", f"{variant}: {label}, {name}: soft / event - 1",
                                  c[key]["soft"][i] / c[key]["event"][i] - 1, 0.0, f"|z| < {Z_MAX}",
                                  verdict(ok[f"{key} {name}"]),
                                  note=f"z = {z:+.2f}; {_value(c[key], i)}; {seeds}"))
        k = c["collisions"]
        rows.append(Check("soft_mixture", f"{variant}: grain-grain collisions per grain and period "
                          "(all pairs): soft / event - 1", k["soft"][0] / k["event"][0] - 1, 0.0,
                          f"|z| < {Z_MAX}", verdict(ok["collisions"]),
                          note=f"z = {k['z'][0]:+.2f}; {_value(k, 0)}; {seeds}"))
        zp = c["profile"]["z"].reshape(len(SPECIES), GAS_BINS)
        for i, name in enumerate(SPECIES):
            rows.append(Check("soft_mixture", f"{variant}: density profile, {name} ({GAS_BINS} bins): chi2",
                              float(c["profile"]["chi2"][i]), 0.0, f"< {CHI2_PER_BIN * GAS_BINS:g}",
                              verdict(ok[f"profile {name}"]),
                              note=f"bins' z {np.round(zp[i], 1).tolist()}"))
        ratio = {e: c["T"][e][1] / c["T"][e][0] for e in ("soft", "event")}
        rows.append(Check("soft_mixture", f"{variant}: T large / T small (soft, event)",
                          (ratio["soft"], ratio["event"]), "equipartition: 1", "reported", "INFO"))
        pairs = np.sum([r["species_collisions"].sum(axis=0) for r in event], axis=0)
        per = pairs / (len(event) * len(event[0]["collisions"]))
        rows.append(Check("soft_mixture", f"{variant}: event collisions per period, small-small, "
                          "small-large, large-large", (per[0, 0], per[0, 1], per[1, 1]), "-", "reported",
                          "INFO", note="the soft engine does not count its contacts per species pair"))
        figure[variant] = c
    sizes = runs["sizes"]
    alarms = false_alarms([records[r] for r in sizes["event"]], len(sizes["soft"]),
                          splits=500 if ctx.quick else 2000)
    worst = max((v, k) for k, v in alarms.items() if k != "any")
    rows.append(Check("soft_mixture", "false alarms: event against event splits failing any criterion",
                      alarms["any"], 0.0, "reported", "INFO",
                      note=f"splits of the {len(sizes['event'])} event seeds of 'sizes' into "
                           f"{len(sizes['soft'])} against {len(sizes['event']) - len(sizes['soft'])}; "
                           f"the criterion failed most: {worst[1]} ({worst[0]:.1%})"))
    ctx.save(plot(figure), "soft_mixture_profiles")
    return rows


def plot(comparisons: dict):
    """Per variant and species: the density profiles of both engines (top) and the bins' z
    (below); returns the Figure."""
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(8.4, 3.9 * len(comparisons)), layout="constrained")
    grid = fig.add_gridspec(2 * len(comparisons), len(SPECIES),
                            height_ratios=[3, 1.2] * len(comparisons))
    half = PAPER_CELL["piston_distance"] / 2 * 1e3
    edges = np.linspace(-half, half, GAS_BINS + 1)
    centres = (edges[1:] + edges[:-1]) / 2
    for v, (variant, c) in enumerate(comparisons.items()):
        p = {k: np.asarray(c["profile"][k]).reshape(len(SPECIES), GAS_BINS)
             for k in ("soft", "soft_err", "event", "event_err", "z")}
        for i, name in enumerate(SPECIES):
            ax = fig.add_subplot(grid[2 * v, i])
            zax = fig.add_subplot(grid[2 * v + 1, i], sharex=ax)
            ax.errorbar(centres, p["event"][i], yerr=p["event_err"][i], fmt="o-", ms=3,
                        capsize=2, label="event-driven")
            ax.errorbar(centres, p["soft"][i], yerr=p["soft_err"][i], fmt="s--", ms=3,
                        capsize=2, label="soft spheres")
            ax.set_title(f"{variant}: {name} grains (chi2 = {c['profile']['chi2'][i]:.1f}, "
                         f"{GAS_BINS} bins)", fontsize=9)
            ax.set_ylabel("fraction of the species per bin", fontsize=8)
            ax.tick_params(labelbottom=False, labelsize=8)
            zax.bar(centres, p["z"][i], width=0.8 * (edges[1] - edges[0]), color="C2")
            for level in (-Z_MAX, Z_MAX):
                zax.axhline(level, color="k", lw=0.6, ls=":")
            zax.axhline(0, color="k", lw=0.6)
            zax.set_ylim(-4.5, 4.5)
            zax.set_ylabel("z-score of the bin", fontsize=8)
            zax.set_xlabel("height z between the pistons' mean positions [mm]", fontsize=8)
            zax.tick_params(labelsize=8)
            if v == 0 and i == 0:
                ax.legend(fontsize=8)
    fig.suptitle(f"Driven binary mixture ({SMALL} x 0.5 mm + {LARGE} x 1 mm), phase 0: "
                 "soft spheres against the event engine", fontsize=10)
    return fig
