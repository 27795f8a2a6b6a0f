"""A 3 x 3 lattice of compartments (the paper's "perspectives") and its reduced model.

    python examples/lattice_3x3.py [--grains 2700] [--periods 200] [--out lattice_3x3.png]
                                   [--quick]

The cell is 45 x 45 mm with partition walls at x, y = 15 and 30 mm, so that each of the nine
compartments has the paper's 15 x 15 mm cross-section (compartments=(3, 3); index
ix + 3 iy, so 4 is the centre). The event-driven run gives the fillings and the transition
counts, from which the flux matrix C is estimated; the geometric C of
``reduced.lattice_flux_matrix(shape=(3, 3))`` (0.46 to a side neighbour, 0.08 to a
diagonal one, each row normalised) is printed beside it. With that C and the example flux,
the reduced model is iterated (Eqs. 11-12, Gaussian noise, 20 realisations) and its
stationary states at the same N are found from the sum functions, with their stability.
A corner has 3 neighbours, an edge 5, the centre 8: the stationary state is not uniform
even without clustering.

``--quick``: 270 grains for 4 periods (the reduced model at N = 270 has one monotone
piece of F, so its stationary states are found at once).
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
import reduced  # noqa: E402
from edmd import plot  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grains", type=int, default=2700, help="number of grains N (2700)")
    ap.add_argument("--periods", type=int, default=200, help="drive periods (200)")
    ap.add_argument("--steps", type=int, default=2000, help="steps of the iterative model")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="270 grains, 4 periods, 200 steps")
    ap.add_argument("--out", default="lattice_3x3.png", help="figure file (lattice_3x3.png)")
    args = ap.parse_args(argv)
    if args.quick:
        args.grains, args.periods, args.steps = 270, 4, 200

    # 1. The molecular-dynamics run on the 3 x 3 cell.
    cell = edmd.SpaceGrainsCell(width=45e-3, compartments=(3, 3))
    sim = edmd.Simulation(cell, edmd.Grains.paper(args.grains), seed=args.seed)
    run = sim.run(n_periods=args.periods, progress=False)
    print(run)

    # 2. The flux matrix: measured from the transition counts, and from geometry.
    C = reduced.lattice_flux_matrix(shape=(3, 3), side=0.46, diagonal=0.08)
    np.set_printoptions(precision=3, suppress=True, linewidth=120)
    print("geometric C (rows: from, columns: to):\n", C)
    try:
        print("measured C:\n", reduced.estimate_flux_matrix(run.transitions).matrix)
    except ValueError as exc:  # a compartment that never lost a grain in a short run
        print(f"C cannot be estimated from this run: {exc}")

    # 3. The reduced model: the iterative map from the uniform start, and the stationary states.
    flux = reduced.example_paper_flux()
    N = args.grains
    it = reduced.iterate(flux, C, [N / 9] * 9, n_steps=args.steps, n_realisations=20,
                         noise="gaussian", seed=args.seed, record_every=max(1, args.steps // 200))
    print(it)
    states = reduced.stationary_states(flux, C, n_total=N)
    stable = [s for s in states if s.stable]
    for s in states:
        print(s)
    print(f"{len(states)} stationary states at N = {N}, {len(stable)} stable")

    # 4. The figure: MD fillings, the iterative model, the stable state(s) as 3 x 3 maps.
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    plot.fillings(run, ax=axes[0])
    axes[0].set_title(f"MD, N = {N}")
    it.plot(ax=axes[1], realisations=(0,))
    axes[1].get_legend().remove()
    axes[1].set_title("iterative model (one realisation)")
    best = stable[0] if stable else states[0]
    image = axes[2].imshow(best.fillings.reshape(3, 3) / N, origin="lower", cmap="viridis")
    for c, value in enumerate(best.fillings):
        axes[2].text(c % 3, c // 3, f"{value:.0f}", ha="center", va="center", color="w")
    axes[2].set(xticks=range(3), yticks=range(3), xlabel="ix", ylabel="iy",
                title=f"{'stable' if best.stable else 'unstable'} stationary state")
    fig.colorbar(image, ax=axes[2], label="$n_i/N$")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
