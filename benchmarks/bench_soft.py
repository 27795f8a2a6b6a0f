"""Both engines side by side on the paper cell: seconds per drive period and their ratio.

    python benchmarks/bench_soft.py [--n 200 1000 4200] [--periods 1]

The soft-sphere reference runs ``--periods`` periods, the event-driven engine ten times as
many (it is that much faster); both from the same uniform start after a warm-up call that
compiles (or loads) the kernels. CPU seconds (``time.process_time``) beside wall seconds.
"""
import argparse
import time

import edmd


def seconds_per_period(engine, n_grains, n_periods, seed=1):
    """(CPU, wall) seconds per period of one engine, and the Simulation."""
    cell = edmd.SpaceGrainsCell()
    grains = edmd.Grains(n_grains=n_grains)
    edmd.Simulation(cell, edmd.Grains(n_grains=20), seed=seed, engine=engine).run(
        duration=1e-3, progress=False)                                 # warm-up
    sim = edmd.Simulation(cell, grains, seed=seed, engine=engine)
    w0, c0 = time.perf_counter(), time.process_time()
    sim.run(n_periods, progress=False)
    return (time.process_time() - c0) / n_periods, (time.perf_counter() - w0) / n_periods, sim


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=1, help="periods of the soft engine")
    ap.add_argument("--n", type=int, nargs="+", default=[200, 1000, 4200])
    args = ap.parse_args()
    print(f"{'N':>6} {'soft s/period':>14} {'event s/period':>15} {'soft / event':>13}   "
          "(CPU; wall in brackets)")
    for n in args.n:
        s_cpu, s_wall, soft = seconds_per_period("soft", n, args.periods)
        e_cpu, e_wall, _ = seconds_per_period("event", n, 10 * args.periods)
        eng = soft.engine
        print(f"{n:>6} {s_cpu:>8.3g} ({s_wall:.3g}) {e_cpu:>8.3g} ({e_wall:.3g}) "
              f"{s_cpu / e_cpu:>9.0f} ({s_wall / e_wall:.0f})   "
              f"soft: dt = {eng.time_step:.3g} s, {eng.neighbour_rebuilds} list rebuilds",
              flush=True)


if __name__ == "__main__":
    main()
