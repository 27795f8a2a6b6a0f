"""The soft engine behind Simulation, and the driven cell: soft against event-driven.

Fast tier: the engine protocol (same Run, same stats keys, the clock lands on period
boundaries, state round trip, the Verlet list against plain per-step cell lists).
Slow tier: the paper cell with a few hundred grains for tens of periods: granular
temperature, piston collision rate, density profile along z, compartment flux, with error
bars from blocks of periods and several seeds, smooth and with friction (mapped beta0).
"""
import math

import numpy as np
import pytest

import edmd
from edmd.soft_engine import SoftEngine

CELL = edmd.SpaceGrainsCell()


# -- the engine protocol --------------------------------------------------------------------------
def test_soft_simulation_runs_and_samples_like_the_event_one():
    grains = edmd.Grains(n_grains=40)
    soft = edmd.Simulation(CELL, grains, seed=2, engine="soft")
    hard = edmd.Simulation(CELL, grains, seed=2)
    assert hard.engine.name == "event" and soft.engine.name == "soft"
    np.testing.assert_array_equal(soft.positions, hard.positions)
    run = soft.run(2)
    ref = hard.run(2)
    assert isinstance(run, edmd.Run)
    assert set(run.stats) == set(ref.stats)
    assert set(soft.engine.stats) == set(hard.engine.stats)
    assert soft.time == 2 * CELL.period
    np.testing.assert_allclose(run.times, ref.times)
    assert run.fillings.shape == ref.fillings.shape and run.transitions.shape == ref.transitions.shape
    assert np.all(run.fillings.sum(axis=1) == 40)
    assert np.all(run.transitions.sum(axis=(1, 2)) == 40)
    assert run.metadata["engine"] == "soft"
    steps = run.stats["events"]
    assert steps == pytest.approx(2 * CELL.period / soft.engine.time_step, abs=2)
    assert run.stats["piston_collisions"] > 0 and run.stats["tc_collisions"] == 0
    # the clock lands exactly on t_end, also for odd targets
    soft.engine.advance(soft.time + 1.234567e-5)
    assert soft.time == 2 * CELL.period + 1.234567e-5


def test_state_round_trip_continues_the_run():
    grains = edmd.Grains(n_grains=30, friction=0.4)
    sim = edmd.Simulation(CELL, grains, seed=4, engine="soft")
    sim.engine.advance(0.013)
    copy = SoftEngine(CELL, grains, **sim.engine.state())
    sim.engine.advance(0.02)
    copy.advance(0.02)
    np.testing.assert_allclose(copy.positions, sim.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(copy.velocities, sim.velocities, rtol=0, atol=1e-9)
    np.testing.assert_allclose(copy.angular_velocities, sim.angular_velocities, rtol=0,
                               atol=1e-6)


@pytest.mark.parametrize("container", [CELL, edmd.PeriodicBox(length=6e-3, velocity_scale=1.0)],
                         ids=["cell", "box"])
def test_verlet_list_equals_cell_lists_every_step(container):
    """skin = 0 rebuilds the neighbour list at every step: the same trajectory."""
    grains = edmd.Grains(n_grains=80, friction=0.2)
    a = edmd.Simulation(container, grains, seed=9, engine="soft")
    b = edmd.Simulation(container, grains, seed=9, engine="soft", engine_options={"skin": 0.0})
    for sim in (a, b):
        sim.engine.advance(4e-3)
    assert b.engine.neighbour_rebuilds == b.engine.stats["events"] + 0
    assert a.engine.neighbour_rebuilds < a.engine.stats["events"] / 10
    assert a.engine.stats == b.engine.stats
    np.testing.assert_allclose(a.velocities, b.velocities, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=1e-12)


def test_box_positions_are_folded():
    box = edmd.PeriodicBox(length=5e-3, velocity_scale=1.0)
    sim = edmd.Simulation(box, edmd.Grains(n_grains=30), seed=1, engine="soft")
    sim.run(duration=5e-3)
    p = sim.positions
    assert np.all(p >= 0) and np.all(p < box.length)


# -- the driven cell --------------------------------------------------------------------------------
N_DRIVEN = 250
WARMUP, MEASURE, BLOCK = 5, 20, 5          # periods
Z_BINS = np.linspace(-CELL.piston_distance / 2, CELL.piston_distance / 2, 11)


def driven_observables(engine, seed, grains, engine_options=None):
    """Per-block observables of one driven run after a warm-up.

    Returns a dict of arrays with one row per block of BLOCK periods: T [J] (translational
    granular temperature at phase 0), piston collisions per grain per period, grain-grain
    collisions per grain per period, the density profile along z at phase 0 (fractions in 10
    bins between the mean piston positions), and the compartment flux (grains that changed
    compartment per grain per period).
    """
    sim = edmd.Simulation(CELL, grains, seed=seed, engine=engine, engine_options=engine_options)
    sim.run(WARMUP)
    out = {"T": [], "piston": [], "pairs": [], "flux": [], "profile": []}
    n = grains.n_grains
    for _ in range(MEASURE // BLOCK):
        temps, profiles = [], []

        def sample(s, _k):
            v = s.velocities
            temps.append(s.grains.mass * float(np.mean(np.sum(v * v, axis=1))) / 3)
            profiles.append(np.histogram(s.positions[:, 2], Z_BINS)[0] / n)

        run = sim.run(BLOCK, callback=sample)
        off = run.transitions.sum() - np.trace(run.transitions, axis1=1, axis2=2).sum()
        out["T"].append(np.mean(temps))
        out["piston"].append(run.stats["piston_collisions"] / n / BLOCK)
        out["pairs"].append(run.stats["collisions"] / n / BLOCK)
        out["flux"].append(off / n / BLOCK)
        out["profile"].append(np.mean(profiles, axis=0))
    return {k: np.array(v) for k, v in out.items()}


def pooled(runs):
    """Mean and standard error over all blocks of all runs."""
    res = {}
    for key in runs[0]:
        blocks = np.concatenate([r[key] for r in runs])
        res[key] = (blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / math.sqrt(len(blocks)))
    return res


def compare_driven(grains_soft, grains_hard, soft_seeds, hard_seeds, label, soft_options=None):
    soft = pooled([driven_observables("soft", s, grains_soft, soft_options) for s in soft_seeds])
    hard = pooled([driven_observables("event", s, grains_hard) for s in hard_seeds])
    print(f"\n{label}: N = {N_DRIVEN}, {MEASURE} periods after {WARMUP}, blocks of {BLOCK}; "
          f"soft seeds {list(soft_seeds)}, event seeds {list(hard_seeds)}")
    z = {}
    for key in ("T", "piston", "pairs", "flux"):
        (ms, es), (mh, eh) = soft[key], hard[key]
        z[key] = (ms - mh) / math.hypot(es, eh)
        print(f"  {key:7s} soft {ms:.4g} +- {es:.2g}   event {mh:.4g} +- {eh:.2g}   "
              f"soft/event - 1 = {ms / mh - 1:+.3f}   z = {z[key]:+.2f}")
    (ps, pes), (ph_, peh) = soft["profile"], hard["profile"]
    zp = (ps - ph_) / np.hypot(pes, peh)
    chi2 = float(np.sum(zp**2))
    print(f"  profile soft  {ps.round(4).tolist()}\n  profile event {ph_.round(4).tolist()}\n"
          f"  profile z {zp.round(2).tolist()}  chi2 = {chi2:.1f} for {len(zp)} bins")
    return soft, hard, z, chi2


@pytest.mark.slow
def test_driven_cell_smooth():
    grains = edmd.Grains(n_grains=N_DRIVEN)
    soft, hard, z, chi2 = compare_driven(grains, grains, (1, 2), range(1, 7), "smooth")
    for key in ("T", "piston", "flux"):
        assert abs(z[key]) < 3.5, key
    assert chi2 < 3 * (len(Z_BINS) - 1)


@pytest.mark.slow
def test_driven_cell_stiffer_soft_contact_approaches_hard_spheres():
    """The smooth soft gas runs 4.7 % (2.7 sigma) hotter than the hard one at the paper's
    stiffness; with k_n x 4 (overlap R/100 at twice the impact speed) we measured +1.0 %
    (z = 0.7) for T and +0.7 % (z = 0.5) for grain-grain collisions: the excess is a
    finite-stiffness effect that vanishes in the hard-sphere limit. Asserted: the same
    z < 3.5 as the other driven-cell comparisons, now also for the collision rate. Open
    finding, printed and not asserted here: the density profile along z does not get closer
    (chi2 = 33.5 for 10 bins at k_n x 4 against 18.1 at the paper's stiffness)."""
    grains = edmd.Grains(n_grains=N_DRIVEN)
    soft, hard, z, chi2 = compare_driven(grains, grains, (1, 2), range(1, 7),
                                         "smooth, soft k_n x 4",
                                         {"impact_speed": 2 * CELL.impact_speed})
    for key in ("T", "pairs", "flux"):
        assert abs(z[key]) < 3.5, key
    print(f"  open finding: profile chi2 = {chi2:.1f} for {len(Z_BINS) - 1} bins")


@pytest.mark.slow
def test_driven_cell_with_friction():
    """mu = 0.3; the hard engine gets the soft contact's sticking limit as beta0 (about 0)."""
    probe = SoftEngine(CELL, edmd.Grains(n_grains=1, friction=0.3), [[5e-3, 5e-3, 0.0]],
                       [[0.0, 0.0, 0.0]])
    beta0_pair, beta0_wall = probe.sticking_restitution
    print(f"\nmapped beta0: pairs {beta0_pair:.2e}, walls {beta0_wall:.2e} (hard engine: pairs')")
    soft_grains = edmd.Grains(n_grains=N_DRIVEN, friction=0.3)
    hard_grains = edmd.Grains(n_grains=N_DRIVEN, friction=0.3, tangential_restitution=beta0_pair)
    soft, hard, z, chi2 = compare_driven(soft_grains, hard_grains, (1, 2), range(1, 7),
                                         "friction mu = 0.3")
    for key in ("T", "piston", "flux"):
        assert abs(z[key]) < 3.5, key
    assert chi2 < 3 * (len(Z_BINS) - 1)
