"""The two-species flux models of the mixture checks, measured from their runs."""
from __future__ import annotations

import numpy as np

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
