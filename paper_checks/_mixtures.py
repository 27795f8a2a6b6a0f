"""What the mixture checks share: their two species, their two-species flux models measured
from their runs, and the statistics they read them with."""
from __future__ import annotations

import math

import numpy as np

#: Radii [m] of the small and the large species of the size mixtures.
SMALL, LARGE = 0.5e-3, 1.0e-3
#: The middle of the gap between the pistons: the bins of a species profile (of
#: ``_records.MIXTURE_BINS``) counted as its middle 40 %.
MIDDLE = slice(3, 7)

#: The models: Eggers' law with an effective filling fitted to the outflows, and the outflows
#: themselves as a table (no law's form).
MODELS = ("fitted law", "measured table")
#: Bins per species of the outflows (fit and table), and the observations a bin needs.
BINS, MIN_COUNT = 12, 10


def species_laws(records, skip: int) -> dict:
    """{model name: (flux, one line on it)} from the outflows of every record (each species'
    fillings and transitions, after the first ``skip`` periods)."""
    import reduced
    obs = reduced.species_outflows([r["species_fillings"][skip:] for r in records],
                                   [r["species_transitions"][skip:] for r in records])
    edges = [np.linspace(0, obs.n[:, s].max() + 1, BINS + 1) for s in range(obs.n.shape[1])]
    F, err, chi2 = reduced.fit_eggers_mixture_flux(obs, edges, min_count=MIN_COUNT)
    table = reduced.TabulatedSpeciesFlux.from_outflows(obs, edges, min_count=MIN_COUNT)
    fmt = ", ".join
    return {"fitted law": (F, f"a = ({fmt(f'{v:.3g}' for v in F.a)}) +- ({fmt(f'{v:.2g}' for v in err['a'])}), "
                              f"b = ({fmt(f'{v:.3g}' for v in F.b)}), w_l = {F.w[1]:.3g} "
                              f"+- {err['weights'][1]:.2g}, chi2/dof {chi2:.2f}"),
            "measured table": (table, f"{len(table.centres)} bins of >= {MIN_COUNT} observations")}


def realisations(F, C, start, periods: int, n: int, *, seed: int = 1, transitions: bool = False):
    """``n`` realisations of the two-species iterative model with binomial noise from the
    fillings ``start`` (K, S) for ``periods`` steps (``reduced.species_iterate``)."""
    import reduced
    return reduced.species_iterate(F, C, np.stack([np.asarray(start, float)] * n), periods,
                                   noise="binomial", seed=seed, transitions=transitions)


def mean_volume(cell) -> float:
    """The free volume [m^3] between the pistons at their mean positions (the "cell volume" V
    of phi = pi (N_s d_s^3 + N_l d_l^3) / (6 V), Opsomer et al. 2017)."""
    return (cell.max_volume + cell.min_volume) / 2


def counts(fraction: float, cell=None) -> tuple[int, int]:
    """(N_s, N_l) filling ``fraction`` of the :func:`mean_volume` of ``cell`` (default the
    paper's), half by each species."""
    import edmd
    half = fraction * mean_volume(edmd.SpaceGrainsCell() if cell is None else cell) / 2
    return tuple(round(half / (4 / 3 * math.pi * r ** 3)) for r in (SMALL, LARGE))


def majority(values) -> str:
    """The most frequent value (the first of the most frequent in order)."""
    values = list(values)
    return max(values, key=values.count)


def mean_err(values) -> tuple[float, float]:
    """Mean and standard error (0 for a single value) over runs."""
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else 0.0


def nanmedian(values) -> float:
    """The median of the finite values (nan if none)."""
    v = np.asarray(values, dtype=float)
    return float(np.median(v[np.isfinite(v)])) if np.isfinite(v).any() else math.nan
