"""Measure the flux X_n from runs and fit the paper's flux function, Eqs. (6)-(9) (Fig. 6).

    python examples/measure_flux.py [RUN.h5 ...] [--grains 600,1200,2400,4200]
                                    [--periods 300] [--out measure_flux.png]
                                    [--save-fit flux_fit.json] [--quick]

For every period t and compartment i of a run, the grains that left i are
X_n = n - M_ii(t), with n = n_i(t) the filling at the start of the period and M the
transition counts. Pooling all periods and compartments of several runs (to cover many
fillings) gives <X_n>, the escape probability p_n = <X_n>/n and a binomial test of X_n;
reduced.fit_paper_flux then fits C1, C2, p and N_m of Eqs. (8)-(9).

Give run files (``granular-demon run ... --out run.h5``) to use them; otherwise the script
runs the paper's cell for each N of ``--grains``. ``--save-fit`` writes the fit as JSON,
which ``examples/diagram_from_flux.py --fit`` and ``granular-demon diagram --fit`` read.
``--quick`` runs N = 100 and 200 for 6 periods: the fit of so few fillings is only a
smoke test (and may fail: the script then says so and plots the data alone).
"""
import argparse
import json
import math
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
import reduced  # noqa: E402


def record_runs(grains_list, periods, seed):
    """Run the paper's cell once per N; returns (fillings, transitions) lists and the cell."""
    cell = edmd.SpaceGrainsCell()
    fillings, transitions = [], []
    for n in grains_list:
        run = edmd.Simulation(cell, edmd.Grains.paper(n), seed=seed).run(
            n_periods=periods, progress=False)
        print(run)
        fillings.append(run.fillings)
        transitions.append(run.transitions)
    return fillings, transitions, cell, edmd.Grains(n_grains=1).radius


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="*", help="run files (.h5); none: run the cell here")
    ap.add_argument("--grains", default="600,1200,2400,4200", help="N of each run (comma list)")
    ap.add_argument("--periods", type=int, default=300, help="periods of each run (300)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--save-fit", default=None, help="write the fit as JSON")
    ap.add_argument("--quick", action="store_true", help="N = 100, 200 for 6 periods")
    ap.add_argument("--out", default="measure_flux.png", help="figure file (measure_flux.png)")
    args = ap.parse_args(argv)

    # 1. The data: fillings (S+1, K) and transition counts (S, K, K) of each run.
    if args.files:
        records = [edmd.read_run_file(p) for p in args.files]
        fillings = [rf.run.fillings for rf in records]
        transitions = [rf.run.transitions for rf in records]
        cell, radius = records[0].container, records[0].grains.radius
    else:
        grains_list = [100, 200] if args.quick else [int(x) for x in args.grains.split(",")]
        periods = 6 if args.quick else args.periods
        fillings, transitions, cell, radius = record_runs(grains_list, periods, args.seed)

    # 2. Flux statistics: <X_n>, p_n, standard errors, a binomial test.
    stats = reduced.flux_statistics(fillings, transitions)
    print(stats)
    print(stats.binomial_test(min_observations=20))
    # Where the grains go: the flux matrix, against the paper's 0.46 (sides) / 0.08 (diagonal).
    print(reduced.estimate_flux_matrix(transitions))

    # 3. The fit of Eqs. (8)-(9). s = pi R^2 / Lambda^2 with Lambda the compartment width.
    s = math.pi * radius**2 / min(cell.compartment_size) ** 2
    n, mean, err = stats.n_values, stats.mean_outflow, stats.standard_error
    ok = np.isfinite(err) & (err > 0)
    fit = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # few fillings: the covariance may be undefined
            fit = reduced.fit_paper_flux(n[ok], mean[ok], err[ok], sigma_over_area=s)
        print(f"fit: C1 = {fit.c1:.4g}, C2 = {fit.c2:.4g}, p = {fit.p:.4g}, "
              f"N_m = {fit.capacity:.5g} (paper: N_m = 2849)")
        if args.save_fit:
            values = {"kind": "paper", "c1": fit.c1, "c2": fit.c2, "p": fit.p,
                      "capacity": fit.capacity, "sigma_over_area": fit.sigma_over_area}
            with open(args.save_fit, "w") as fh:
                json.dump(values, fh, indent=1)
            print(f"wrote {args.save_fit}")
    except (RuntimeError, ValueError) as exc:
        print(f"the paper's flux could not be fitted to these data ({exc}): "
              "record more periods or more values of N")

    # 4. The figure: <X_n> with the fit (Fig. 6, top), and p_n.
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    stats.plot(ax=ax1, flux=fit)
    ax1.set_title("mean outflow per period")
    ax2.plot(n, stats.escape_probability, ".", color="k", ms=3, label="$p_n$ measured")
    if fit is not None:
        grid = np.linspace(max(n[0], 1), n[-1], 512)
        ax2.plot(grid, fit.escape_probability(grid), label="$p^*_n$ fitted")
    ax2.set(xlabel="n [grains]", ylabel="$p_n = \\langle X_n\\rangle / n$",
            title="escape probability")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
