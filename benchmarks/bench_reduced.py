"""Benchmarks of reduced/: the iterative model and the whole bifurcation diagram.

Run as ``python benchmarks/bench_reduced.py``. Targets (issue 4): 1000 realisations x
12000 steps x 4 compartments in under 2 s; the diagram for N in [1, 16000] in under 5 s.
A warm-up call (numba compilation) is excluded from the timings.
"""

import time

import numpy as np

import reduced


def best_of(function, repeat=3):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    flux, C = reduced.example_paper_flux(), reduced.paper_flux_matrix()
    n0 = np.array([1050, 1050, 1050, 1050])
    R, S = 1000, 12000
    print(f"iterative model, {R} realisations x {S} steps x 4 compartments (target < 2 s)")
    # the exact integer rule draws ~3 binomials per compartment and step (numpy): timed on
    # 100 realisations and scaled to the target size
    for noise, realisations, record_every, repeat in (("gaussian", R, 1, 3), ("gaussian", R, 100, 3), (None, R, 1, 3),
                                                       ("binomial", 100, 100, 1)):
        reduced.iterate(flux, C, n0, n_steps=10, n_realisations=2, noise=noise, seed=0)  # warm-up
        seconds = best_of(lambda: reduced.iterate(flux, C, n0, n_steps=S, n_realisations=realisations, noise=noise,
                                                  seed=0, record_every=record_every), repeat)
        scaled = seconds * R / realisations
        print(f"  noise={noise!s:9} realisations={realisations:<5} record_every={record_every:<4} {seconds:6.2f} s  "
              f"{realisations * S / seconds:10.3g} realisation-steps/s  ratio to target {scaled / 2.0:5.2f}")
    reduced.bifurcation_diagram(flux, C, n_range=(1, 2000))  # warm-up
    seconds = best_of(lambda: reduced.bifurcation_diagram(flux, C, n_range=(1, 16000)))
    diagram = reduced.bifurcation_diagram(flux, C, n_range=(1, 16000))
    print(f"bifurcation diagram N in [1, 16000] (target < 5 s): {seconds:.2f} s, ratio to target {seconds / 5.0:.2f}; {diagram}")


if __name__ == "__main__":
    main()
