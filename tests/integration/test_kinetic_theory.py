"""The periodic box against kinetic theory: Enskog collision frequency and Haff's cooling law.

Reference: the Enskog collision frequency of hard spheres (diameter sigma, number density n,
temperature k T = m <v^2> / 3),

.. math:: \\omega_E = 4 n \\sigma^2 g(\\sigma) \\sqrt{\\pi k T / m},

with the Carnahan-Starling contact value g(sigma) = (1 - phi/2) / (1 - phi)^3; and, for a
freely cooling gas of smooth inelastic spheres, Haff's law T(t) = T0 / (1 + t / tau)^2 with
1/tau = (1 - eps^2) omega_E(T0) / 6 (each collision dissipates (1 - eps^2) k T on average in a
Maxwellian gas; corrections from the non-Gaussian cumulant a2 are below 0.5 % at eps = 0.9).
"""
import math

import numpy as np
import pytest

import edmd

PHI, N = 0.1, 2000


def _box():
    r = 0.5e-3
    return edmd.PeriodicBox(length=(N * 4 / 3 * math.pi * r**3 / PHI) ** (1 / 3))


def _enskog_rate(sim):
    g = sim.grains
    n = g.n_grains / sim.container.volume
    kt_over_m = np.mean(np.sum(sim.velocities**2, axis=1)) / 3
    g_contact = (1 - PHI / 2) / (1 - PHI) ** 3
    return 4 * n * g.diameter**2 * g_contact * math.sqrt(math.pi * kt_over_m)


def _equilibrated(seed):
    """An elastic gas relaxed for ~10 collisions per grain from the random start."""
    sim = edmd.Simulation(_box(), edmd.Grains(n_grains=N, restitution=1.0), seed=seed)
    rate = _enskog_rate(sim)
    sim.run(duration=10 / rate)
    return sim


def test_elastic_collision_frequency_is_enskog():
    """Measured collisions per grain per second against Enskog + Carnahan-Starling, within
    3 % (Enskog's molecular chaos is accurate to about 1-2 % at phi = 0.1; the statistical
    error of ~60 000 collisions is 0.4 %)."""
    sim = _equilibrated(seed=1)
    rate = _enskog_rate(sim)
    duration = 60 / rate
    run = sim.run(duration=duration)
    measured = 2 * run.stats["collisions"] / (N * duration)
    print(f"collision frequency: measured {measured:.5g} /s, Enskog {rate:.5g} /s, "
          f"ratio {measured / rate:.4f}")
    assert measured / rate == pytest.approx(1.0, abs=0.03)


def test_inelastic_gas_cools_by_haffs_law():
    """T(t)/T0 of a freely cooling gas (eps = 0.9, no TC rule) against Haff's law at
    t = tau/2, tau, 2 tau, within 5 %. Haff's law with the Enskog rate assumes molecular
    chaos; in the homogeneous cooling state at phi = 0.1, pre-collision velocity correlations
    lower the mean dissipation per collision: we measure T/T0 2-3.5 % above Haff at t = tau
    (two seeds) while the collision count matches Enskog within 1 %, which is the size of
    the known ring corrections at this density and restitution."""
    eq = _equilibrated(seed=2)
    grains = edmd.Grains(n_grains=N, restitution=0.9, tc=0.0)
    sim = edmd.Simulation(eq.container, grains, positions=eq.positions, velocities=eq.velocities)
    t0 = sim.kinetic_energy()
    tau = 6 / ((1 - 0.9**2) * _enskog_rate(sim))
    elapsed = 0.0
    for t in (0.5 * tau, tau, 2 * tau):
        sim.run(duration=t - elapsed)
        elapsed = t
        ratio = sim.kinetic_energy() / t0
        haff = 1 / (1 + t / tau) ** 2
        print(f"t/tau = {t / tau:.1f}: T/T0 = {ratio:.4f}, Haff {haff:.4f}")
        assert ratio == pytest.approx(haff, rel=0.05)
