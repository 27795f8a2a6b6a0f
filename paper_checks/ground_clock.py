"""ground_clock: two kinds of grains of one size in Eggers' box: do the compartments oscillate?

Published (Hou, Tu, Liu, Li, Lu, Lai and Chan, PRL 100, 068001 (2008), abstract only:
docs/literature_mixtures.md section 4): a granular clock in a vertically vibrated
two-compartment gas of two kinds of grains of the same size, driven by the asymmetric collision
properties of the two kinds; in experiment and in their flux model the homogeneous state turns
oscillatory through a Hopf bifurcation. Their grains, numbers, shaking, period and onset could
not be read (NOT FOUND); Costantini et al. (Physica A 347, 411 (2005)) report populations
switching back and forth once the mass ratio of the two kinds exceeds a threshold.

Setup, chosen by pilot runs (20 configurations, docs/literature_mixtures.md section 4): Eggers'
box (``edmd.ShakenBox``, A = 1.25 mm), R = 0.5 mm, frictionless; 600 light lossy grains
(2500 kg/m^3, eps 0.7) and 300 heavy elastic ones (7800 kg/m^3, steel, eps 0.95), eps 0.7
between the kinds; f = :data:`FREQUENCIES`, uniform starts, two seeds, :data:`PERIODS`
periods. The observable is x(t), the heavy grains' share in compartment 1 (its first
:data:`SKIP` periods left out).

1. MD: the amplitude (standard deviation of x, against the binomial sqrt(1/(4 N_h)) of
   independent grains), the autocorrelation of x and its first minimum; an oscillation when
   that minimum is below -:data:`DIP` (a quasi-cycle: noise-driven or a limit cycle), its
   period twice the lag of the minimum.
2. The models (``paper_checks._mixtures``): ``reduced.EggersMixtureFlux`` fitted at each f to
   that f's outflows, and those outflows as a table (``reduced.TabulatedSpeciesFlux``, no
   law's form; added after the mixture checks showed the law's failures, before these runs); the
   restricted Jacobian at the symmetric state (its eigenvalues lambda per period: a complex
   pair means a focus, a period 2 pi / |Im lambda|, unstable for Re lambda > 0: the Hopf point
   where Re crosses 0); and the iterative model with binomial noise for MD's periods, read
   by the same autocorrelation as MD.

Criteria, fixed before the full runs: MD oscillates (the dip) at one frequency at least; where
it does, the noisy model's period within 30 % of MD's. The Hopf point of the fitted model and
MD's onset are reported (INFO). The quick mode (slow tier): 40 Hz, one seed, 600 periods,
every row INFO.
"""
from __future__ import annotations

import math

import numpy as np

from edmd import ShakenBox

from . import _ground as gd
from ._common import Check, Context, recorded, verdict
from ._mixtures import MODELS, nanmedian, realisations, species_laws
from ._records import mixture_parameters, spec, species_summary

FREQUENCIES = (30.0, 35.0, 40.0, 45.0, 50.0, 60.0)
SEEDS, PERIODS = (1, 2), 6000
QUICK = {"frequencies": (40.0,), "seeds": (1,), "periods": 600}
#: (count, density [kg/m^3], restitution) of the light lossy and the heavy elastic kind.
LIGHT, HEAVY = (600, 2500.0, 0.7), (300, 7800.0, 0.95)
PAIR_RESTITUTION = 0.7
RADIUS = 0.5e-3
SKIP = 200
#: An oscillation: the autocorrelation of x dips below -DIP.
DIP = 0.15
#: Periods left out of the flux fit (the start settles).
SETTLE = 20
REALISATIONS = 20


def mixture():
    """The two kinds of grains (light lossy first)."""
    import edmd
    return edmd.Mixture([edmd.Grains(n_grains=n, radius=RADIUS, density=rho, restitution=eps)
                         for n, rho, eps in (LIGHT, HEAVY)],
                        pair_restitution={(0, 1): PAIR_RESTITUTION})


def plan(ctx: Context) -> list:
    """The runs: (f, seed, RunSpec). The grains are the check's own (no grain options)."""
    q = QUICK if ctx.quick else {"frequencies": FREQUENCIES, "seeds": SEEDS, "periods": PERIODS}
    params = mixture_parameters(mixture())
    return [(f, s, spec("cell", {**gd.geometry(2, ShakenBox().amplitude, frequency=f), **params},
                        s, q["periods"]))
            for f in q["frequencies"] for s in q["seeds"]]


def heavy_share(species_fillings) -> np.ndarray:
    """x(t): the heavy grains' share in compartment 1, every period."""
    f = np.asarray(species_fillings, dtype=float)
    return f[:, 0, 1] / f[0, :, 1].sum()


def autocorrelation(x, max_lag: int) -> np.ndarray:
    """The autocorrelation of the series x (its mean removed) at lags 0..max_lag."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = len(x)
    spec_ = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(spec_ * np.conj(spec_))[:max_lag + 1]
    return ac / ac[0]


def oscillation(x) -> dict:
    """Amplitude (std), the autocorrelation's first minimum (value, lag) and the period (twice
    that lag; nan when the minimum is not below -DIP) of a series x."""
    x = np.asarray(x, dtype=float)
    ac = autocorrelation(x, len(x) // 3)
    # the first minimum: the lowest point before the autocorrelation first rises above 0 again
    neg = np.flatnonzero(ac < 0)
    if neg.size == 0:
        return {"amplitude": float(x.std()), "dip": float(ac.min()), "lag": math.nan,
                "period": math.nan}
    start = neg[0]
    back = np.flatnonzero(ac[start:] > 0)
    end = start + (back[0] if back.size else len(ac) - start)
    lag = start + int(np.argmin(ac[start:end]))
    dip = float(ac[lag])
    return {"amplitude": float(x.std()), "dip": dip, "lag": float(lag),
            "period": 2.0 * lag if dip < -DIP else math.nan}


def eigenvalues(F) -> np.ndarray:
    """The restricted Jacobian's eigenvalues (per period) at the symmetric state."""
    from reduced.species import species_jacobian
    half = np.array([[LIGHT[0] / 2, HEAVY[0] / 2]] * 2)
    return np.linalg.eigvals(species_jacobian(F, gd.flux_matrix(2), half))


def model_series(F, periods: int, seed: int = 1) -> list[np.ndarray]:
    """x(t) of the iterative model with binomial noise from the uniform start."""
    start = np.array([[LIGHT[0] / 2, HEAVY[0] / 2]] * 2)
    runs = realisations(F, gd.flux_matrix(2), start, periods, REALISATIONS, seed=seed)
    return [heavy_share(r) for r in runs]


def hopf(freqs, lams) -> float:
    """The frequency where the leading eigenvalue's real part crosses 0 between grid points
    whose unstable side has a complex leading pair (a focus turning unstable: a Hopf point,
    linear between the points; the other side may already be a node); nan if none."""
    lead = [lam[np.argmax(lam.real)] for lam in lams]
    for k in range(1, len(freqs)):
        a, b = lead[k - 1], lead[k]
        unstable = a if a.real > 0 else b
        if (a.real < 0) != (b.real < 0) and abs(unstable.imag) > 0:
            return float(freqs[k - 1] + (0 - a.real) * (freqs[k] - freqs[k - 1]) / (b.real - a.real))
    return math.nan


def run(ctx: Context) -> list[Check]:
    found, row = recorded(ctx, "ground_clock", plan(ctx), reduce=species_summary)
    rows = [row]
    if not found:
        return rows
    info = ctx.quick
    binomial = math.sqrt(1 / (4 * HEAVY[0]))
    cases = {}
    for f in sorted({f for f, *_ in found}):
        recs = [rec for ff, _s, rec in found if ff == f]
        md = [oscillation(heavy_share(r["species_fillings"])[SKIP:]) for r in recs]
        periods = len(recs[0]["species_fillings"]) - 1
        laws = species_laws(recs, SETTLE)
        models = {}
        for name, (F, text) in laws.items():
            noisy = [oscillation(x[SKIP:]) for x in model_series(F, periods)]
            models[name] = {"lam": eigenvalues(F), "noisy": noisy, "text": text}
        cases[f] = {"md": md, "models": models}

        def said(name, m):
            lead = m["lam"][np.argmax(m["lam"].real)]
            values = {k: [o[k] for o in m["noisy"]] for k in ("amplitude", "dip", "period")}
            return (f"{name} (noisy, medians of {REALISATIONS}): amplitude "
                    f"{np.median(values['amplitude']):.3f}, dip {np.median(values['dip']):.2f}, period "
                    f"{nanmedian(values['period']):.0f}; leading eigenvalue {lead.real:.2e} "
                    f"{lead.imag:+.2e}i per period; {m['text']}")

        rows.append(Check("ground_clock", f"f = {f:g} Hz (Gamma {gd.gamma(ShakenBox().amplitude, f):.1f}): "
                          "MD's amplitude, autocorrelation dip and period [periods] (seeds)",
                          tuple((m["amplitude"], m["dip"], m["period"]) for m in md),
                          "NOT FOUND (Hou et al. 2008)", f"an oscillation: dip below -{DIP}", "INFO",
                          note=f"independent grains' amplitude {binomial:.3f}; "
                          + "; ".join(said(name, m) for name, m in models.items())))
    freqs = sorted(cases)
    oscillating = [f for f in freqs if all(np.isfinite(m["period"]) for m in cases[f]["md"])]
    rows.append(Check("ground_clock", "frequencies where MD oscillates in every seed [Hz]",
                      tuple(oscillating), "an oscillatory state (Hou et al. 2008)", "at least one",
                      "INFO" if info else verdict(bool(oscillating))))
    for f in oscillating:
        p_md = float(np.mean([m["period"] for m in cases[f]["md"]]))
        for name in MODELS:
            p_model = nanmedian([o["period"] for o in cases[f]["models"][name]["noisy"]])
            rows.append(Check("ground_clock", f"f = {f:g} Hz: period [periods], MD and the noisy {name}",
                              (p_md, p_model), "NOT FOUND", "within 30 %" + (
                                  "" if name == MODELS[0] else " (the same for this model, added "
                                  "after the MD runs)"), "INFO" if info else verdict(
                                  math.isfinite(p_model) and abs(p_model / p_md - 1) <= 0.3)))
    seeds = {f: sum(np.isfinite(m["period"]) for m in cases[f]["md"]) for f in freqs}
    for name in MODELS:
        rows.append(Check("ground_clock", f"Hopf point of the {name} [Hz]",
                          hopf(freqs, [cases[f]["models"][name]["lam"] for f in freqs]),
                          "a Hopf bifurcation (Hou et al. 2008)", "reported", "INFO",
                          note="MD's seeds oscillating: " + ", ".join(
                              f"{f:g} Hz {seeds[f]}/{len(cases[f]['md'])}" for f in freqs)))
    ctx.save(plot(cases, found), "ground_clock")
    return rows


def plot(cases: dict, found):
    """x(t) of one seed at each frequency; amplitude against f; the leading eigenvalue against
    f; returns the Figure."""
    import matplotlib.pyplot as plt
    freqs = sorted(cases)
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), layout="constrained")
    ax = axes[0]
    for i, f in enumerate(freqs):
        rec = next(rec for ff, _s, rec in found if ff == f)
        ax.plot(heavy_share(rec["species_fillings"]) + i, lw=0.5, color=f"C{i}", label=f"{f:g} Hz")
    ax.set_xlabel("period")
    ax.set_ylabel("heavy grains' share in compartment 1 (+ offset)")
    ax.legend(fontsize="x-small", ncol=6, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    ax = axes[1]
    for f in freqs:
        ax.plot([f] * len(cases[f]["md"]), [m["amplitude"] for m in cases[f]["md"]], "o", color="C0",
                label="MD (each seed)" if f == freqs[0] else None)
    for name, style, colour in zip(MODELS, ("s--", "^:"), ("C3", "C2")):
        ax.plot(freqs, [np.median([o["amplitude"] for o in cases[f]["models"][name]["noisy"]])
                        for f in freqs], style, color=colour, label=f"noisy {name} (median)")
    ax.axhline(math.sqrt(1 / (4 * HEAVY[0])), color="0.5", ls=":", label="independent grains")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("amplitude of x (std)")
    ax.legend(fontsize="x-small")
    ax = axes[2]
    for name, colour in zip(MODELS, ("C3", "C2")):
        lead = [cases[f]["models"][name]["lam"][np.argmax(cases[f]["models"][name]["lam"].real)]
                for f in freqs]
        ax.plot(freqs, [v.real for v in lead], "o-", color=colour, label=f"{name}: Re (per period)")
        ax.plot(freqs, [abs(v.imag) for v in lead], "s--", color=colour, mfc="none",
                label=f"{name}: |Im| (2 pi / period)")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("leading eigenvalue at the symmetric state")
    ax.legend(fontsize="x-small")
    return fig
