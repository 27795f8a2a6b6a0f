"""Both engines side by side on the paper cell: the soft engine on one thread and on all of
numba's, grain-steps per second and seconds per drive period, and the event engine's.

    python benchmarks/bench_soft.py [--n 1000 4200] [--periods 0.2]
    python benchmarks/bench_soft.py --loaded [--n 4200]   # the default against 1 and all threads,
                                                          # idle and beside a busy process
    python benchmarks/bench_soft.py --layout [--n 4200 20000]  # grains in cell order or not
    python benchmarks/bench_soft.py --versus ../old [--n 1000 4200]  # against another checkout

The soft-sphere reference runs ``--periods`` periods (one and all threads, alternating twice,
the better of each kept: the host's speed drifts), the event-driven engine fifty times as
many; all from the same uniform start after a warm-up call that compiles (or loads) the
kernels. Wall seconds (the point of threads); the event engine's CPU seconds in brackets.
"""
import argparse
import multiprocessing
import time

import numba
import numpy as np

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


def _spin(stop):
    """A busy process: one core's worth of load until ``stop`` is set."""
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x += 1


def print_loaded(sizes, n_periods, rounds=2):
    """Wall seconds per period of the soft engine's default (adaptive threads), one thread and
    all threads, on the idle machine and beside one busy process (a core taken), alternating."""
    most = numba.config.NUMBA_NUM_THREADS
    variants = (("default", None), ("1 thread", {"threads": 1}), (f"{most} threads", {"threads": most}))
    print(f"soft engine, wall s per period ({n_periods} periods a run, best of {rounds}), idle and "
          "with one busy process beside it")
    print(f"{'N':>6} {'machine':>8} " + " ".join(f"{name:>12}" for name, _ in variants))
    ctx = multiprocessing.get_context("spawn")
    for n in sizes:
        for load in ("idle", "1 busy"):
            stop, busy = ctx.Event(), None
            if load != "idle":
                busy = ctx.Process(target=_spin, args=(stop,), daemon=True)
                busy.start()
            best = {}
            try:
                for _ in range(rounds):
                    for name, options in variants:
                        wall = _run("soft", n, n_periods, options)[0]
                        best[name] = min(best.get(name, wall), wall)
            finally:
                stop.set()
                if busy is not None:
                    busy.join()
            print(f"{n:>6} {load:>8} " + " ".join(f"{best[name]:>10.3g} s" for name, _ in variants),
                  flush=True)


def print_layout(sizes, steps=20000, rounds=2):
    """Wall microseconds per grain-step of the soft engine (1 and all threads) from our
    uniform start with its grains in random order (as a run has them) and sorted along the
    cell grid (the order a cell-ordered layout would keep at every rebuild), over ``steps``
    steps after a tenth as many untimed, best of ``rounds``: what the layout could give."""
    from edmd.engines import cells
    from edmd.engines.soft.engine import SKIN, SoftEngine
    most = numba.config.NUMBA_NUM_THREADS
    cell = edmd.SpaceGrainsCell(partition_height=0.0, compartments=(1, 1))
    print(f"soft engine, the paper's cell without partitions, us per grain-step ({steps} steps, best of {rounds})")
    print(f"{'N':>6} {'threads':>7} {'random order':>13} {'cell order':>11} {'gain':>6}")
    for n in sizes:
        sim = edmd.Simulation(cell, edmd.Grains.paper(n), seed=1)
        pos, vel = sim.positions, sim.velocities
        origin, ncell, size = cells.grid(cell.kernel_array(), 2 * (1 + SKIN / 2) * sim.grains.radius)
        c = np.floor((pos - origin) / size).astype(int)
        order = np.lexsort((c[:, 0], c[:, 1], c[:, 2]))
        for threads in (1, most):
            best = {}
            for _ in range(rounds):
                for name, idx in (("random", np.arange(n)), ("cell", order)):
                    soft = SoftEngine(cell, sim.grains, pos[idx], vel[idx], threads=threads)
                    dt = soft.time_step
                    soft.advance(steps // 10 * dt)
                    t0 = time.perf_counter()
                    soft.advance(soft.time + steps * dt)
                    cost = (time.perf_counter() - t0) / (n * steps)
                    best[name] = min(best.get(name, cost), cost)
            print(f"{n:>6} {threads:>7} {1e6 * best['random']:>13.4f} {1e6 * best['cell']:>11.4f} "
                  f"{best['random'] / best['cell']:>5.2f}x", flush=True)


#: The soft engine in the paper's cell without partitions (bench_lammps' deck: explicit
#: Grains.paper values), from our uniform start, in a subprocess: wall us per grain-step and a
#: digest of the final state.
_SOFT_RATE = """
import hashlib, sys, time, edmd
from edmd.engines.soft.engine import SoftEngine
n, threads, steps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
cell = edmd.SpaceGrainsCell(partition_height=0.0, compartments=(1, 1))
grains = edmd.Grains(n_grains=n, restitution=0.85, friction=0.3, tangential_restitution=0.35)
sim = edmd.Simulation(cell, grains, seed=1)
soft = SoftEngine(cell, grains, sim.positions, sim.velocities, threads=threads)
dt = soft.time_step
soft.advance(steps // 10 * dt)
t0 = time.perf_counter()
soft.advance(soft.time + steps * dt)
cost = (time.perf_counter() - t0) / (n * steps)
print("us", 1e6 * cost, "state", hashlib.sha256(soft.pos.tobytes() + soft.vel.tobytes()).hexdigest()[:12],
      "package", edmd.__file__)
"""


def print_versus(source, ns, rounds=3):
    """This checkout's soft engine against checkout ``source``'s on one thread and all, in
    alternating rounds: us per grain-step (best of the rounds) and whether both end in the
    same state, to the last bit."""
    from bench_engine import run_checkout
    most = numba.config.NUMBA_NUM_THREADS
    print(f"soft engine, the paper's cell without partitions, Grains.paper: this checkout against {source}")
    print(f"{'N':>6} {'threads':>7} {'this [us]':>10} {'other [us]':>11} {'this/other':>10}  same state")
    for n in ns:
        steps = max(2000, int(6e7 / n))
        for threads in (1, most):
            best, states = [np.inf, np.inf], [set(), set()]
            for _ in range(rounds):
                for j, src in enumerate((None, source)):
                    out = run_checkout(src, _SOFT_RATE, n, threads, steps)
                    best[j] = min(best[j], float(out[out.index("us") + 1]))
                    states[j].add(out[out.index("state") + 1])
            print(f"{n:>6} {threads:>7} {best[0]:>10.4f} {best[1]:>11.4f} {best[0] / best[1]:>10.3f}  "
                  f"{'yes' if states[0] == states[1] and len(states[0]) == 1 else 'NO'}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=float, default=0.2, help="periods of the soft engine")
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 4200])
    ap.add_argument("--loaded", action="store_true",
                    help="the default threads against 1 and all, idle and beside a busy process")
    ap.add_argument("--layout", action="store_true",
                    help="grains in random order against sorted along the cell grid")
    ap.add_argument("--versus", metavar="CHECKOUT", help="against another checkout of this project")
    args = ap.parse_args()
    if args.versus:
        print_versus(args.versus, args.n)
        return
    if args.layout:
        print_layout(args.n)
        return
    if args.loaded:
        from edmd.engines.soft.engine import PARALLEL_FROM
        print_loaded([n for n in args.n if n >= PARALLEL_FROM] or [4200], args.periods / 4)
        return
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
