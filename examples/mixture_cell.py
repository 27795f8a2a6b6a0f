"""A binary mixture in the paper's cell: where each species goes, and whether the trap sorts them.

    python examples/mixture_cell.py [--small 2400] [--large 300] [--ratio 2] [--periods 300]
                                    [--seed 1] [--out mixture_cell.png] [--quick]

Small grains (R = 0.5 mm) and large ones (``--ratio`` times larger, same glass) with the
material of ``edmd.Grains.paper``, from a uniform start: each species' share per compartment
against time (``edmd.plot.species_fillings``), the top view at the end coloured by species,
and, printed, the composition of the fullest compartment against the others'. The defaults
fill the cell to about 5 % by volume (the microgravity campaigns ran 3-17 %), equal volumes of
the two species. ``--quick``: 300 + 40 grains for 5 periods.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
from edmd import plot  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--small", type=int, default=2400, help="small grains (R = 0.5 mm)")
    ap.add_argument("--large", type=int, default=300, help="large grains")
    ap.add_argument("--ratio", type=float, default=2.0, help="radius of the large / the small (2)")
    ap.add_argument("--periods", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="300 + 40 grains for 5 periods")
    ap.add_argument("--out", default="mixture_cell.png", help="figure file (mixture_cell.png)")
    args = ap.parse_args(argv)
    small, large, periods = (300, 40, 5) if args.quick else (args.small, args.large, args.periods)

    cell = edmd.SpaceGrainsCell()
    mix = edmd.Mixture([edmd.Grains.paper(small, radius=0.5e-3),
                        edmd.Grains.paper(large, radius=args.ratio * 0.5e-3)])
    print(f"{cell.summary()}\n{small} + {large} grains, {100 * mix.volume / cell.max_volume:.1f} % "
          "of the cell by volume")
    sim = edmd.Simulation(cell, mix, seed=args.seed)
    run = sim.run(periods)
    print(run)

    # the composition of the fullest compartment (a trap, if one formed) against the others
    last = run.species_fillings[-max(1, periods // 5):].mean(axis=0)        # (K, species)
    full = int(np.argmax(last.sum(axis=1)))
    rest = np.delete(last, full, axis=0).sum(axis=0)
    share_large = (last[full, 1] / last[full].sum(), rest[1] / max(rest.sum(), 1e-9))
    print(f"compartment {full + 1} holds {last[full].sum() / mix.n_grains:.0%} of the grains over "
          f"the last fifth of the run; large grains are {share_large[0]:.1%} of them there, "
          f"{share_large[1]:.1%} in the other compartments ({large / mix.n_grains:.1%} overall)")

    fig = plt.figure(figsize=(11, 4.2), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1])
    plot.species_fillings(run, left.subplots())
    plot.topview(sim.positions, cell, mix, fig=right,
                 title=f"t = {periods} T: {small} x R 0.5 mm, {large} x R {args.ratio * 0.5:g} mm")
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
