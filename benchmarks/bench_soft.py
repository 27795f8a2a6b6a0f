"""Both engines side by side on the paper cell: the soft engine on one thread and on all of
numba's, grain-steps per second and seconds per drive period, and the event engine's.

    python benchmarks/bench_soft.py [--n 1000 4200] [--periods 0.2]

The soft-sphere reference runs ``--periods`` periods (one and all threads, alternating twice,
the better of each kept: the host's speed drifts), the event-driven engine fifty times as
many; all from the same uniform start after a warm-up call that compiles (or loads) the
kernels. Wall seconds (the point of threads); the event engine's CPU seconds in brackets.
"""
import argparse
import time

import numba

import edmd


def _run(engine, n_grains, n_periods, options=None, seed=1):
    """(wall, CPU) seconds per period of one engine, and the Simulation."""
    cell = edmd.SpaceGrainsCell()
    edmd.Simulation(cell, edmd.Grains(n_grains=20), seed=seed, engine=engine,
                    engine_options=options).run(duration=1e-3, progress=False)   # warm-up
    sim = edmd.Simulation(cell, edmd.Grains(n_grains=n_grains), seed=seed, engine=engine,
                          engine_options=options)
    w0, c0 = time.perf_counter(), time.process_time()
    sim.run(duration=n_periods / cell.frequency, progress=False)
    return (time.perf_counter() - w0) / n_periods, (time.process_time() - c0) / n_periods, sim


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=float, default=0.2, help="periods of the soft engine")
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 4200])
    args = ap.parse_args()
    most = numba.config.NUMBA_NUM_THREADS
    print(f"soft engine on 1 and {most} threads (wall s per period, grain-steps/s), "
          "event engine (wall s per period, CPU in brackets)")
    print(f"{'N':>6} {'soft, 1 thread':>24} {f'soft, {most} threads':>24} {'speed-up':>9} "
          f"{'event':>16} {'soft/event':>11}")
    for n in args.n:
        best = {}
        for _ in range(2):
            for threads in (1, most):
                wall, _cpu, sim = _run("soft", n, args.periods, {"threads": threads})
                rate = n * sim.engine.stats["events"] / (wall * args.periods)
                if threads not in best or wall < best[threads][0]:
                    best[threads] = (wall, rate)
        e_wall, e_cpu, _ = _run("event", n, 50 * args.periods)
        (w1, r1), (wk, rk) = best[1], best[most]
        print(f"{n:>6} {w1:>10.3g} s {r1:>10.3g}/s {wk:>10.3g} s {rk:>10.3g}/s {w1 / wk:>8.2f}x "
              f"{e_wall:>7.3g} ({e_cpu:.3g}) {wk / e_wall:>10.0f}", flush=True)


if __name__ == "__main__":
    main()
