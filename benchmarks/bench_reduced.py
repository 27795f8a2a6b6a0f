"""Benchmarks of reduced/: the iterative model and the whole bifurcation diagram.

Run as ``python benchmarks/bench_reduced.py``. Targets (issue 4): 1000 realisations x
12000 steps x 4 compartments in under 2 s; the diagram for N in [1, 16000] in under 5 s.
A warm-up call (numba compilation) is excluded from the timings. Each figure is the best
of a few repeats, in wall-clock seconds and in CPU seconds of this process
(``time.process_time``, all threads): the machine is shared, so the wall time can be
several times the CPU time; the CPU time is what the code costs.
"""

import time

import numpy as np

import reduced


def best_of(function, repeat=3):
    """(best wall seconds, best CPU seconds, last result) over ``repeat`` calls."""
    walls, cpus = [], []
    for _ in range(repeat):
        wall, cpu = time.perf_counter(), time.process_time()
        result = function()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return min(walls), min(cpus), result


def main():
    flux, C = reduced.example_paper_flux(), reduced.paper_flux_matrix()
    n0 = np.array([1050, 1050, 1050, 1050])
    R, S = 1000, 12000
    print(f"iterative model, {R} realisations x {S} steps x 4 compartments (target < 2 s)")
    # the exact integer rule (3 binomial draws per compartment and step) is timed on 100
    # realisations and scaled to the target size
    for noise, realisations, record_every in (("gaussian", R, 1), ("gaussian", R, 100), (None, R, 1), (None, R, 100),
                                               ("binomial", 100, 100)):
        reduced.iterate(flux, C, n0, n_steps=10, n_realisations=2, noise=noise, seed=0)  # warm-up
        wall, cpu, _ = best_of(lambda: reduced.iterate(flux, C, n0, n_steps=S, n_realisations=realisations, noise=noise,
                                                       seed=0, record_every=record_every), 2)
        scale = R / realisations
        print(f"  noise={noise!s:9} realisations={realisations:<5} record_every={record_every:<4} wall {wall:6.2f} s  "
              f"cpu {cpu:6.2f} s  {realisations * S / cpu:9.3g} realisation-steps per cpu-s  "
              f"ratio to target (scaled to {R}) wall {scale * wall / 2.0:5.2f} cpu {scale * cpu / 2.0:5.2f}")
    reduced.bifurcation_diagram(flux, C, n_range=(1, 2000))  # warm-up
    wall, cpu, diagram = best_of(lambda: reduced.bifurcation_diagram(flux, C, n_range=(1, 16000)))
    print(f"bifurcation diagram N in [1, 16000] (target < 5 s): wall {wall:.2f} s, cpu {cpu:.2f} s, "
          f"ratio to target wall {wall / 5.0:.2f} cpu {cpu / 5.0:.2f}")
    located = sum(p.located for p in diagram.special_points)
    print(f"  {diagram}; {located}/{len(diagram.special_points)} special points located to tolerance")


if __name__ == "__main__":
    main()
