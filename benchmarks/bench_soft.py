"""Throughput of the soft-sphere reference engine in the paper cell.

    python benchmarks/bench_soft.py [--periods 1] [--n 300 1000]

Prints time steps per second, grain-steps per second and wall seconds per drive period, after
a warm-up call (numba compilation) that is excluded from the timings.
"""
import argparse
import time

import edmd


def bench(n_grains, n_periods, seed=1):
    cell = edmd.SpaceGrainsCell()
    sim = edmd.Simulation(cell, edmd.Grains(n_grains=n_grains), seed=seed, engine="soft")
    sim.engine.advance(sim.time + 100 * sim.engine.time_step)       # warm-up (compilation)
    sim = edmd.Simulation(cell, edmd.Grains(n_grains=n_grains), seed=seed, engine="soft")
    t0 = time.perf_counter()
    run = sim.run(n_periods)
    wall = time.perf_counter() - t0
    steps = run.stats["events"]
    eng = sim.engine
    print(f"N = {n_grains:5d}: {steps / wall:9.0f} steps/s, {steps * n_grains / wall:.3g} "
          f"grain-steps/s, {wall / n_periods:.2f} s per period "
          f"(dt = {eng.time_step:.3g} s, {steps // n_periods} steps per period, "
          f"{eng.neighbour_rebuilds} list rebuilds)")
    return wall / n_periods


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=1)
    ap.add_argument("--n", type=int, nargs="+", default=[300, 1000])
    args = ap.parse_args()
    for n in args.n:
        bench(n, args.periods)


if __name__ == "__main__":
    main()
