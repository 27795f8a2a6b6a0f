"""Speed and memory of the event-driven engine (printed figures, not a test).

    python benchmarks/bench_engine.py            # everything (about 20 min)
    python benchmarks/bench_engine.py --quick    # small sizes only (about 2 min)
    python benchmarks/bench_engine.py --paper    # the paper's run: N = 4200, 1200 periods
    python benchmarks/bench_engine.py --large    # the box at N = 256000 and 1e6 (about 8 min)
    python benchmarks/bench_engine.py --flat     # rate against N, alternating (about 2 min)
    python benchmarks/bench_engine.py --against "./md {n} {phi} {collisions}" --sizes 4000,62500
                                                 # another code, alternating with this one
    python benchmarks/bench_engine.py --versus ../old   # another checkout of this project
                                                 # (git worktree add ../old COMMIT), alternating
    python benchmarks/bench_engine.py --mixture  # a size ratio 2 mixture against one species
                                                 # at the same packing fraction (about 3 min)

CPU seconds (``time.process_time``) are reported beside wall seconds: on a shared machine
they are the fairer measure of the engine itself. The first call of each kernel (numba
compilation or cache load) is excluded by a warm-up run.
"""
from __future__ import annotations

import argparse
import math
import platform
import re
import resource
import shlex
import subprocess
import time
from collections import namedtuple

import numpy as np

import edmd
from edmd._jit import jit
from edmd.engines.event import kernel as k
from edmd.engines.event import queue as q
from edmd.engines.event.huge_pages import on_huge_pages

TARGET_COLLISIONS_PER_S = 600_000       # issue 2: periodic elastic gas, N = 4000, phi = 0.1
TARGET_PAPER_RUN_S = 180.0              # issue 2: N = 4200 x 1200 periods


def box_for(n, phi, radius=0.5e-3):
    """Periodic cube holding n grains at packing fraction phi."""
    return edmd.PeriodicBox(length=(n * 4 / 3 * math.pi * radius**3 / phi) ** (1 / 3))


def lattice_start(box, n, radius, rng):
    """Simple cubic lattice with a small jitter (random sequential addition jams above ~0.3)."""
    m = math.ceil(n ** (1 / 3))
    a = box.length / m
    if a < 2 * radius * 1.001:
        raise ValueError("packing fraction too high for a cubic lattice start")
    idx = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n]
    jitter = (a - 2 * radius) * 0.45 * (rng.random((n, 3)) - 0.5)
    return (idx + 0.5) * a + jitter


def timed(sim, **run_kw):
    w0, c0 = time.perf_counter(), time.process_time()
    run = sim.run(**run_kw, progress=False)
    return run, time.perf_counter() - w0, time.process_time() - c0


def equilibrated_box(n, phi):
    """An elastic gas of n grains at packing fraction phi, its lattice start melted, and the
    Enskog collision frequency per grain [1/s] (Carnahan-Starling contact value)."""
    rng = np.random.default_rng(1)
    box = box_for(n, phi)
    grains = edmd.Grains(n_grains=n, restitution=1.0)
    sim = edmd.Simulation(box, grains, positions=lattice_start(box, n, grains.radius, rng),
                          seed=1)
    kt_m = np.mean(np.sum(sim.velocities**2, axis=1)) / 3
    g_contact = (1 - phi / 2) / (1 - phi) ** 3
    omega = 4 * n / box.volume * grains.diameter**2 * g_contact * math.sqrt(math.pi * kt_m)
    timed(sim, duration=5 / omega)
    return sim, omega


def duration_for(n, omega, collisions):
    """Time [s] in which n grains colliding omega times per second each make ``collisions``
    pair collisions."""
    return 2 * collisions / (n * omega)


def bench_box(n, phi, collisions_per_grain=20, repeats=3):
    """Collision rates of ``repeats`` consecutive segments of an equilibrated elastic gas.

    Returns (stats of the last segment, best and median CPU rate, best wall rate) [1/s]. On a
    shared virtual machine single timings scatter by tens of per cent; the best of a few
    repeats is the usual measure of what the code does (``timeit``'s convention)."""
    sim, omega = equilibrated_box(n, phi)
    cpu_rates, wall_rates = [], []
    for _ in range(repeats):
        run, wall, cpu = timed(sim, duration=collisions_per_grain / omega)
        cpu_rates.append(run.stats["collisions"] / cpu)
        wall_rates.append(run.stats["collisions"] / wall)
    return run.stats, max(cpu_rates), float(np.median(cpu_rates)), max(wall_rates)


def bench_cell(n, n_periods, grains=None):
    """The paper's cell from a uniform start (compiled before the clock starts: edmd.engines.warmup),
    smooth grains unless ``grains`` is given."""
    grains = edmd.Grains(n_grains=n) if grains is None else grains
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), grains, seed=1)
    run, wall, cpu = timed(sim, n_periods=n_periods)
    return run.stats, wall, cpu, run


def memory_box(n):
    """Peak resident memory [GB] of building an engine with n grains in a phi = 0.1 box."""
    rng = np.random.default_rng(0)
    box = box_for(n, 0.1)
    grains = edmd.Grains(n_grains=n, restitution=1.0)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sim = edmd.Simulation(box, grains, positions=lattice_start(box, n, grains.radius, rng))
    sim.run(duration=1e-6, progress=False)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return after / 1e6, (after - before) / 1e6


def flatness(sizes=(4000, 16000, 64000), phi=0.1, rounds=10, collisions=40_000):
    """CPU seconds per event at several N in one process, in alternating segments of
    ``collisions`` collisions each, so that the host's drift hits every N alike.

    Returns the (rounds, len(sizes)) seconds per event and the engines' bytes per grain
    (every array the kernel works on)."""
    boxes = [equilibrated_box(n, phi) for n in sizes]
    per_event = np.empty((rounds, len(sizes)))
    for r in range(rounds):
        for i, (sim, omega) in enumerate(boxes):
            run, _, cpu = timed(sim, duration=duration_for(sizes[i], omega, collisions))
            per_event[r, i] = cpu / run.stats["events"]
    per_grain = [sum(a.nbytes for grp in (e.S, e.C, e.E, e.Q) for a in grp
                     if isinstance(a, np.ndarray)) / n
                 for n, e in zip(sizes, (sim.engine for sim, _ in boxes))]
    return per_event, per_grain


def other_code_rate(command, n, phi, collisions):
    """Collisions/s that another code reports for ``command`` (a format string of n, phi and
    collisions) on its last line holding ``collisions_per_s <number>``."""
    argv = shlex.split(command.format(n=n, phi=phi, collisions=collisions))
    out = subprocess.run(argv, capture_output=True, text=True, check=True).stdout
    found = re.findall(r"collisions_per_s\s+([0-9.eE+-]+)", out)
    if not found:
        raise ValueError(f"--against: {argv[0]} printed no 'collisions_per_s <number>' for "
                         f"n = {n}, phi = {phi}; its output ends: {out[-300:]!r}")
    return float(found[-1])


def against(command, sizes=(4000, 16384, 62500), phi=0.1, rounds=6, collisions=2_000_000):
    """Collisions/s of another code (see :func:`other_code_rate`) and of this one (an
    equilibrated elastic gas, CPU seconds), alternating at each N, ``rounds`` times.

    Returns two (rounds, len(sizes)) arrays: the other code's rates and ours."""
    boxes = [equilibrated_box(n, phi) for n in sizes]
    theirs, ours = np.empty((rounds, len(sizes))), np.empty((rounds, len(sizes)))
    for r in range(rounds):
        for i, (n, (sim, omega)) in enumerate(zip(sizes, boxes)):
            theirs[r, i] = other_code_rate(command, n, phi, collisions)
            run, _, cpu = timed(sim, duration=duration_for(n, omega, collisions))
            ours[r, i] = run.stats["collisions"] / cpu
    return theirs, ours


def print_against(command, sizes, phi, rounds=6, collisions=2_000_000):
    theirs, ours = against(command, sizes, phi, rounds, collisions)
    t, o = np.median(theirs, axis=0), np.median(ours, axis=0)
    ratio = ours / theirs
    print(f"\nagainst {command!r}: phi = {phi}, {rounds} rounds alternating at each N, "
          f"{collisions:.0e} collisions each (collisions/s, medians)")
    print(f"{'N':>7} {'other':>9} {'edmd':>9} {'edmd/other':>11} {'range':>11} "
          f"{'other/other(N0)':>16} {'edmd/edmd(N0)':>14}")
    for i, n in enumerate(sizes):
        print(f"{n:>7} {t[i]:>9.3g} {o[i]:>9.3g} {np.median(ratio[:, i]):>11.2f} "
              f"{ratio[:, i].min():>5.2f}-{ratio[:, i].max():<5.2f} {t[i] / t[0]:>16.2f} "
              f"{o[i] / o[0]:>14.2f}", flush=True)


Lines = namedtuple("Lines", "next")


@jit
def _chase(nxt, steps):
    i = 0
    for _ in range(steps):
        i = nxt[i]
    return i


def random_cycle(nbytes):
    """One int64 per 64-byte line of ``nbytes`` of memory on huge pages, each giving the index
    of the next line to read, in a random cycle through all the lines."""
    m = max(nbytes // 64, 2)
    (lines,) = on_huge_pages(Lines(np.zeros(8 * m, np.int64)))
    order = np.random.default_rng(0).permutation(m) * 8
    lines.next[order] = np.roll(order, -1)
    return lines.next


def load_latency_ns(nbytes, steps=4_000_000):
    """ns per dependent read at random in ``nbytes`` of memory (following
    :func:`random_cycle`): what a cache miss costs at that working set on this machine."""
    nxt = random_cycle(nbytes)
    _chase(nxt, 1000)
    c0 = time.process_time()
    _chase(nxt, steps)
    return (time.process_time() - c0) / steps * 1e9


@jit
def _queue_loop(Q, t, cr, reps):
    """Pop the earliest grain and give it a new key up to one window later, ``reps`` times."""
    Q, t, cr = k._unowned_queue(Q), k._unowned_f(t), k._unowned_f(cr)
    x = 12345
    for _ in range(reps):
        g, key = q.top(Q, t, cr)
        x = (x * 6364136223846793005 + 1442695040888963407) & 0x7FFFFFFFFFFFFFFF
        t[g] = key + (x >> 11) * (1.0 / 4503599627370496.0)
        q.reschedule(Q, g, t, cr)
    return x


def queue_ns_per_event(n, reps=2_000_000):
    """ns per pop + reschedule of the event calendar alone, keys uniform over one window."""
    rng = np.random.default_rng(0)
    t, cr = rng.random(n), np.full(n, np.inf)
    Q = q.new_queue(n)
    q.rebuild(Q, t, cr)
    _queue_loop(Q, t, cr, 10)
    c0 = time.process_time()
    _queue_loop(Q, t, cr, reps)
    return (time.process_time() - c0) / reps * 1e9


def print_flatness(sizes=(4000, 16000, 64000)):
    per_event, per_grain = flatness(sizes)
    rel = per_event[:, :1] / per_event                   # rate relative to the first N
    t = np.median(per_event, axis=0)
    load = [load_latency_ns(int(n * b)) for n, b in zip(sizes, per_grain)]
    print("\nrate against N (phi = 0.1, alternating segments of 40 000 collisions, 10 rounds; "
          "issue: nearly flat, cost per event O(log N) or better)")
    print(f"{'N':>7} {'rate/rate(4000)':>16} {'quartiles':>11} {'O(log N)':>9} {'ns/event':>9} "
          f"{'bytes/grain':>12} {'working set':>12} {'random load':>12} {'extra/load':>11}")
    for i, (n, b) in enumerate(zip(sizes, per_grain)):
        lo, med, hi = np.percentile(rel[:, i], [25, 50, 75])
        waits = (t[i] - t[0]) * 1e9 / (load[i] - load[0]) if i else 0.0
        print(f"{n:>7} {med:>16.2f} {lo:>5.2f}-{hi:<5.2f} {math.log(sizes[0]) / math.log(n):>9.2f} "
              f"{t[i] * 1e9:>9.0f} {b:>12.0f} {n * b / 2**20:>9.1f} MB {load[i]:>9.1f} ns "
              f"{waits:>11.1f}", flush=True)
    print("O(log N): the rate ratio of a code whose cost per event is proportional to log N.\n"
          "random load: one dependent read at random in a working set of that size (huge pages);\n"
          "extra/load: the extra ns per event over N = 4000 divided by the extra ns per random\n"
          "read: how many reads each event waits for one after the other, if memory is the whole\n"
          "difference (a neighbour scan alone has three: the grain, the heads of its neighbour\n"
          "cells, the grains listed there).")


#: The paper's cell, or an elastic gas in the periodic box (N = 4000, packing fraction 0.1), in a
#: subprocess that imports ``edmd`` from another checkout: explicit grains (not
#: ``Grains.paper``, which may differ between versions), warm-up, then CPU seconds.
_RATE = """
import math, sys, time, edmd
kind, n, periods = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
if kind == "cell":
    grains = edmd.Grains(n_grains=n, restitution=0.9, friction=0.3, tangential_restitution=0.35)
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), grains, seed=1)
    sim.run(n_periods=5, progress=False)
    span = {"n_periods": periods}
else:
    grains = edmd.Grains(n_grains=n, restitution=1.0)
    box = edmd.PeriodicBox(length=(n * 4 / 3 * math.pi * grains.radius**3 / 0.1) ** (1 / 3))
    sim = edmd.Simulation(box, grains, seed=1)
    sim.run(duration=0.02, progress=False)
    span = {"duration": 0.02 * periods}
t0 = time.process_time()
run = sim.run(**span, progress=False)
print("events", run.stats["events"], "events_per_s", run.stats["events"] / (time.process_time() - t0),
      "package", edmd.__file__)
"""


def run_checkout(source, script: str, *args) -> list[str]:
    """The words ``script`` (Python source) prints, run with ``args`` in a subprocess that
    imports ``edmd`` from checkout ``source`` (a folder holding ``edmd/``; None: this one);
    the script prints ``package`` and ``edmd.__file__`` last, which is checked."""
    import os
    import sys
    env = dict(os.environ)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    source = os.path.abspath(source) if source is not None else None
    env["PYTHONPATH"] = str(source or here)        # ``python -c`` also puts its cwd first
    out = subprocess.run([sys.executable, "-c", script, *map(str, args)], env=env,
                         cwd=source or here, capture_output=True, text=True,
                         check=True).stdout.split()
    package = out[out.index("package") + 1]
    if not os.path.abspath(package).startswith(os.path.join(source or here, "")):
        raise RuntimeError(f"the run imported {package}, not the edmd of {source or here}")
    return out


def cell_rate(source, n=4200, periods=40, kind="cell"):
    """(events, events per CPU second) of the paper's cell (``kind="cell"``, ``periods``
    periods) or the periodic gas (``"box"``, 0.02 s a period) run by the ``edmd`` of checkout
    ``source`` (a folder holding ``edmd/``; None: this one) in a subprocess."""
    out = run_checkout(source, _RATE, kind, n, periods)
    return int(out[out.index("events") + 1]), float(out[out.index("events_per_s") + 1])


def print_versus(source, rounds=6):
    """This checkout against another one on the paper's cell (N = 4200, 40 periods) and the
    periodic gas (N = 4000, 0.8 s), alternating ``rounds`` times."""
    import os
    if not os.path.isdir(os.path.join(source, "edmd")):
        raise SystemExit(f"--versus {source}: no edmd/ package there")
    for kind, n, periods, what in (("cell", 4200, 40, "the paper's cell, N = 4200, 40 periods "
                                    "after 5 (rough grains eps = 0.9, mu = 0.3)"),
                                   ("box", 4000, 40, "the periodic box, N = 4000, packing "
                                    "fraction 0.1, elastic, 0.8 s after 0.02 s")):
        cell_rate(source, n, 1, kind)            # compiles the other version's kernels once
        rates = np.empty((rounds, 2))
        events = set()
        for r in range(rounds):
            for j, src in enumerate((None, source)):
                e, rates[r, j] = cell_rate(src, n, periods, kind)
                events.add((j, e))
        ratio = rates[:, 0] / rates[:, 1]
        print(f"\n{what}, {rounds} alternating rounds, events per CPU second:")
        print(f"  this checkout {np.median(rates[:, 0]):.3g} (best {rates[:, 0].max():.3g}), "
              f"{source}: {np.median(rates[:, 1]):.3g} (best {rates[:, 1].max():.3g})")
        print(f"  ratio this / other: median {np.median(ratio):.3f}, range {ratio.min():.3f}-"
              f"{ratio.max():.3f}, best against best {rates[:, 0].max() / rates[:, 1].max():.3f}")
        same = len({e for _, e in events}) == 1
        print(f"  events per run: {sorted({e for _, e in events})} "
              f"({'the same trajectory' if same else 'DIFFERENT trajectories'})")


def mixture_gas(n, phi, size_ratio):
    """An elastic periodic gas of n grains at packing fraction phi: one species (R = 0.5 mm)
    for ``size_ratio`` 1, else two species of equal density filling phi/2 each, the large one
    ``size_ratio`` times the small's radius (0.5 mm); melted from a random start for about
    five collisions per grain. Returns the simulation and a duration [s] of about 20
    collisions per grain."""
    r = 0.5e-3
    if size_ratio == 1:
        grains = edmd.Grains(n_grains=n, restitution=1.0, radius=r)
    else:
        n_large = round(n / (1 + size_ratio**3))
        grains = edmd.Mixture([edmd.Grains(n_grains=n - n_large, restitution=1.0, radius=r),
                               edmd.Grains(n_grains=n_large, restitution=1.0,
                                           radius=size_ratio * r)])
    box = edmd.PeriodicBox(length=(edmd.params.mixture_of(grains).volume / phi) ** (1 / 3))
    sim = edmd.Simulation(box, grains, seed=1)        # random start, the largest species first
    run, _, _ = timed(sim, duration=1e-3)
    rate = 2 * run.stats["collisions"] / (n * 1e-3)           # collisions per grain per second
    timed(sim, duration=5 / rate)
    return sim, 20 / rate


def print_mixture_cost(n=4000, phi=0.1, rounds=4):
    """Events and collisions per CPU second of a size ratio 2 mixture against one species at
    the same packing fraction (periodic elastic gas), alternating ``rounds`` segments."""
    sims = {ratio: mixture_gas(n, phi, ratio) for ratio in (1, 2)}
    rates = {ratio: [] for ratio in sims}
    for _ in range(rounds):
        for ratio, (sim, duration) in sims.items():
            run, _, cpu = timed(sim, duration=duration)
            rates[ratio].append((run.stats["events"] / cpu, run.stats["collisions"] / cpu,
                                 run.stats["events"] / run.stats["collisions"]))
    print(f"\nperiodic elastic gas, N = {n}, packing fraction {phi}: one species (R = 0.5 mm) "
          f"against a size ratio 2 mixture (0.5 and 1 mm, phi/2 each), {rounds} alternating "
          "segments of ~20 collisions per grain, per CPU second (median):")
    med = {ratio: np.median(np.array(v), axis=0) for ratio, v in rates.items()}
    for ratio, label in ((1, "one species"), (2, "size ratio 2")):
        e, c, epc = med[ratio]
        print(f"  {label:>13}: events/s {e:.3g}, collisions/s {c:.3g}, events/collision {epc:.2f}")
    print(f"  mixture / one species: events/s {med[2][0] / med[1][0]:.3f}, collisions/s "
          f"{med[2][1] / med[1][1]:.3f}")


def _grain_numbers(text):
    try:
        sizes = [int(v) for v in text.split(",")]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: comma-separated grain numbers, each >= 2")
    return sizes


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--paper", action="store_true", help="only the paper's full run")
    ap.add_argument("--large", action="store_true",
                    help="only the periodic gas at N = 256000 and 1e6 (one segment each)")
    ap.add_argument("--flat", action="store_true",
                    help="only the rate against N in alternating segments (about 2 min)")
    ap.add_argument("--against", metavar="COMMAND",
                    help="only a side-by-side run with another code: COMMAND, a format string "
                    "of {n}, {phi} and {collisions}, must print 'collisions_per_s <number>'")
    ap.add_argument("--versus", metavar="CHECKOUT",
                    help="only the paper's cell against another checkout of this project (a "
                    "folder with edmd/, e.g. a git worktree of an older commit), alternating")
    ap.add_argument("--mixture", action="store_true",
                    help="only a size ratio 2 mixture against one species at the same packing "
                    "fraction (periodic elastic gas, alternating)")
    ap.add_argument("--sizes", default="4000,16384,62500", type=_grain_numbers,
                    help="grain numbers for --against, comma-separated (default %(default)s)")
    ap.add_argument("--phi", type=float, default=0.1, help="packing fraction for --against")
    ap.add_argument("--rounds", type=int, default=6, help="rounds for --against")
    args = ap.parse_args()
    if args.against and not (0 < args.phi < 0.5 and args.rounds >= 1):
        ap.error(f"--phi={args.phi} must be in (0, 0.5), --rounds={args.rounds} at least 1")
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    # warm-up: compile or load every kernel
    edmd.Simulation(box_for(200, 0.1), edmd.Grains(n_grains=200), seed=0).run(duration=1e-4)
    edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=50), seed=0).run(n_periods=1)

    if args.against:
        print_against(args.against, args.sizes, args.phi, args.rounds)
        return
    if args.versus:
        print_versus(args.versus, args.rounds)
        return
    if args.mixture:
        print_mixture_cost()
        return
    if args.flat or not (args.quick or args.paper or args.large):
        print_flatness()
        if args.flat:
            return
    if args.large:
        print("\nperiodic elastic gas, phi = 0.1, one segment of 20 collisions per grain")
        for n in (256_000, 1_000_000):
            st, best, _, _ = bench_box(n, 0.1, repeats=1)
            print(f"{n:>8} coll/s {best:.3g} (cpu), {st['events'] / st['collisions']:.2f} "
                  "events/coll", flush=True)
        return
    if not args.paper:
        print("\nperiodic elastic gas (3 segments of 20 collisions per grain: best and median)")
        print(f"{'N':>7} {'phi':>5} {'coll/s best':>12} {'median (cpu)':>13} "
              f"{'best (wall)':>12} {'events/coll':>12}")
        sizes = (1000, 4000) if args.quick else (1000, 4000, 16000, 64000)
        for phi in (0.1, 0.3):
            for n in sizes:
                st, best, median, wall = bench_box(n, phi)
                line = (f"{n:>7} {phi:>5} {best:>12.3g} {median:>13.3g} {wall:>12.3g} "
                        f"{st['events'] / st['collisions']:>12.2f}")
                if n == 4000 and phi == 0.1:
                    line += (f"   target {TARGET_COLLISIONS_PER_S:.0f}: ratio "
                             f"{best / TARGET_COLLISIONS_PER_S:.2f} (median "
                             f"{median / TARGET_COLLISIONS_PER_S:.2f})")
                print(line, flush=True)
        print("\nevent calendar alone (pop + reschedule, ns):  " + "  ".join(
            f"N = {n}: {queue_ns_per_event(n):.0f}" for n in (sizes + (10**6,))), flush=True)
        print("\npaper cell (2 x 2, L = 50 mm, A = 5 mm, f = 10 Hz, gas state from a uniform start)")
        print(f"{'N':>7} {'s/period (cpu)':>15} {'s/period (wall)':>16} {'events/period':>14}")
        for n in ((1000, 4200) if args.quick else (1000, 4200, 10000)):
            st, wall, cpu, _ = bench_cell(n, 5 if args.quick else 10)
            k = 5 if args.quick else 10
            print(f"{n:>7} {cpu / k:>15.3f} {wall / k:>16.3f} {st['events'] / k:>14.3g}", flush=True)
        if not args.quick:
            total, delta = memory_box(1_000_000)
            print(f"\nN = 1e6 grains in a periodic box: peak RSS {total:.2f} GB "
                  f"(+{delta:.2f} GB for the engine; target 2 GB)")
    if args.paper or not args.quick:
        for label, grains in (("Grains.paper", edmd.Grains.paper(4200)), ("smooth, eps = 0.9", None)):
            st, wall, cpu, run = bench_cell(4200, 1200, grains)
            print(f"\npaper run N = 4200 x 1200 periods ({label}): {wall:.0f} s wall, {cpu:.0f} s cpu "
                  f"(target {TARGET_PAPER_RUN_S:.0f} s: ratio {cpu / TARGET_PAPER_RUN_S:.2f}); "
                  f"{st['events'] / 1200:.3g} events/period, fillings after 1200 periods "
                  f"{run.fillings[-1].tolist()}", flush=True)


if __name__ == "__main__":
    main()
