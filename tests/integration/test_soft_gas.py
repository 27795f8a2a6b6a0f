"""A freely cooling gas in the periodic box: soft-sphere T(t) against the event-driven engine
and against Haff's law.

Haff's law with the Enskog collision frequency (e.g. Brilliantov & Poeschel, Kinetic Theory
of Granular Gases, 2004, ch. 6, without the Sonine correction, which is below 1 % at
eps = 0.9): with the granular temperature T = m <v^2> / 3,

    dT/dt = -(1 - eps^2) omega_E T / 3,   omega_E = 4 sqrt(pi) n sigma^2 g(sigma) sqrt(T/m),

so T(t) = T0 / (1 + t / tau)^2 with tau = 6 / ((1 - eps^2) omega_E(T0)); g(sigma) is the
Carnahan-Starling contact value (1 - phi/2) / (1 - phi)^3.
"""
import math

import numpy as np
import pytest

import edmd

N_GRAINS, PACKING, EPS = 500, 0.1, 0.9
TIMES = np.linspace(0.0, 0.03, 7)          # [s]: about 10 collisions per grain, T/T0 -> 0.27


def granular_temperature(sim):
    v = sim.velocities
    v = v - v.mean(axis=0)
    return sim.grains.mass * float(np.mean(np.sum(v * v, axis=1))) / 3.0


def cooling(engine, seed):
    grains = edmd.Grains(n_grains=N_GRAINS, restitution=EPS, tc=0)
    box = edmd.PeriodicBox(length=(N_GRAINS * grains.volume / PACKING) ** (1 / 3),
                           velocity_scale=1.0)
    sim = edmd.Simulation(box, grains, seed=seed, engine=engine)
    temps = [granular_temperature(sim)]
    for t in TIMES[1:]:
        sim.run(duration=t - sim.time)
        temps.append(granular_temperature(sim))
    return np.array(temps), sim


def haff(sim, t0_temp):
    g, box = sim.grains, sim.container
    n = g.n_grains / box.volume
    g_contact = (1 - PACKING / 2) / (1 - PACKING) ** 3
    omega = 4 * math.sqrt(math.pi) * n * g.diameter**2 * g_contact * math.sqrt(t0_temp / g.mass)
    tau = 6.0 / ((1 - EPS**2) * omega)
    return 1.0 / (1.0 + TIMES / tau) ** 2, omega


def compare(soft_seeds, event_seeds):
    soft = [cooling("soft", s) for s in soft_seeds]
    hard = [cooling("event", s) for s in event_seeds]
    soft_ratio = np.array([t / t[0] for t, _ in soft])
    hard_ratio = np.array([t / t[0] for t, _ in hard])
    s_mean, h_mean = soft_ratio.mean(0), hard_ratio.mean(0)
    # error of one run's T/T0, from the spread of the (many) hard runs
    sd_one = hard_ratio.std(0, ddof=1)
    err = np.sqrt(sd_one**2 / len(soft_seeds) + sd_one**2 / len(event_seeds))
    theory, omega = haff(hard[0][1], hard[0][0][0])
    coll_soft = np.mean([s.engine.stats["collisions"] for _, s in soft])
    coll_hard = np.mean([s.engine.stats["collisions"] for _, s in hard])
    print(f"\nT/T0 at t = {TIMES.round(3).tolist()} s")
    print(f"soft  ({len(soft_seeds)} seeds): {s_mean.round(4).tolist()}")
    print(f"event ({len(event_seeds)} seeds): {h_mean.round(4).tolist()}")
    print(f"soft/event - 1: {(s_mean / h_mean - 1).round(4).tolist()} +- "
          f"{(err / h_mean).round(4).tolist()} (1 sigma)")
    print(f"Haff: {theory.round(4).tolist()} (omega_E(T0) = {omega:.0f} /s)")
    print(f"grain-grain collisions: soft {coll_soft:.0f}, event {coll_hard:.0f}")
    return s_mean, h_mean, err, theory, coll_soft, coll_hard


def test_cooling_gas_soft_against_event_and_haff():
    """Two soft runs against eight event-driven runs (seeds 1-8).

    Measured: soft/event - 1 of T/T0 = +0.02 to +0.04 (1 sigma 0.01-0.02); the hard gas
    follows Haff within 0.5 %. With 6 soft and 24 event seeds (the slow test) the difference
    is +0.004 to +0.018 +- 0.006-0.013: soft cools at most ~2 % slower, consistent with the
    soft model's own oblique-collision restitution, which exceeds eps by up to 0.004 at
    45-75 deg (the centrifugal term of a contact with finite overlap, test_soft_binary).
    """
    s_mean, h_mean, err, theory, cs, ch = compare([1, 2], range(1, 9))
    rel = np.abs(s_mean / h_mean - 1)
    assert np.all(rel < np.maximum(0.05, 3 * err / h_mean)), rel
    assert np.all(np.abs(h_mean / theory - 1) < 0.05)
    assert np.all(np.abs(s_mean / theory - 1) < 0.06)
    assert cs == pytest.approx(ch, rel=0.03)


@pytest.mark.slow
def test_cooling_gas_soft_against_event_many_seeds():
    s_mean, h_mean, err, theory, cs, ch = compare(range(1, 7), range(1, 25))
    rel = np.abs(s_mean / h_mean - 1)
    assert np.all(rel < np.maximum(0.04, 3 * err / h_mean)), rel
    assert cs == pytest.approx(ch, rel=0.03)
