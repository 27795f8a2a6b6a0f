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
from edmd import physics as ph
from edmd.engines.soft.engine import SoftEngine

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


def piston_contacts(log, t0, t1, tc):
    """Distinct grain-piston contacts in (t0, t1] from an event-engine log: hits of a grain on
    a piston less than ``tc`` after its previous hit on it are left out. Those are the TC rule's
    chatter of a grain resting on the accelerating piston (elastic re-hits just under t_c
    apart, 5.5 % of the hits in this cell, none closer than t_c / 2), one sustained contact of
    the soft model."""
    p = log[log[:, 1] == ph.EV_PISTON]
    order = np.lexsort((p[:, 0], p[:, 3], p[:, 2]))
    t, key = p[order, 0], p[order, 2] * 2 + p[order, 3]
    repeat = np.zeros(len(t), bool)
    repeat[1:] = (key[1:] == key[:-1]) & (np.diff(t) < tc)
    inside = (t > t0) & (t <= t1)
    return int(np.sum(inside & ~repeat))


def driven_observables(engine, seed, grains, engine_options=None):
    """Per-block observables of one driven run after a warm-up.

    Returns a dict of arrays with one row per block of BLOCK periods: T [J] (translational
    granular temperature at phase 0), piston contacts per grain per period (event engine:
    :func:`piston_contacts`), grain-grain collisions per grain per period, the density profile
    along z at phase 0 (fractions in 10 bins between the mean piston positions), and the
    compartment flux (grains that changed compartment per grain per period).
    """
    if engine == "event":
        # about 3 logged events per grain and period; the assertion below guards the size
        engine_options = {**(engine_options or {}), "log_size": 20 * grains.n_grains * (
            WARMUP + MEASURE)}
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

        t0 = sim.time
        run = sim.run(BLOCK, callback=sample)
        off = run.transitions.sum() - np.trace(run.transitions, axis1=1, axis2=2).sum()
        if engine == "event":
            log = sim.engine.logged_events
            assert len(log) < sim.engine.event_log.shape[0], "event log too short"
            contacts = piston_contacts(log, t0, sim.time, sim.engine.metadata()["event.tc"])
        else:
            contacts = run.stats["piston_collisions"]
        out["T"].append(np.mean(temps))
        out["piston"].append(contacts / n / BLOCK)
        out["pairs"].append(run.stats["collisions"] / n / BLOCK)
        out["flux"].append(off / n / BLOCK)
        out["profile"].append(np.mean(profiles, axis=0))
    return {k: np.array(v) for k, v in out.items()}


def pooled(runs):
    """Mean and standard error over all blocks of all runs. Blocks of one run are nearly
    independent: over 400 event-engine seeds the variance of the seed means is 1.19 x (block
    variance / 4) for T and 0.9-1.05 x for the profile bins."""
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


# Seeds: the seed-to-seed spread of T is 1.8 %, so two soft seeds are not enough (seeds 1
# and 2 happen to run 2.6 % and 5 % hot, and made an earlier version of these tests report a
# 4.7 % excess at the paper's stiffness; 12 soft seeds against 400 event seeds give +0.8 +- 0.6 %).
SOFT_SEEDS = range(1, 9)
EVENT_SEEDS = range(1, 49)


@pytest.mark.slow
def test_driven_cell_smooth():
    """The paper's stiffness. Asserted: T, piston contacts, grain-grain collisions and the
    compartment flux within z < 3.5; measured: +0.7 % (z = 1.0), +1.1 % (1.7), +1.6 % (2.0),
    +1.7 % (2.5). Printed, not asserted (a finding): the density profile, chi2 = 21.4 for 10
    bins here; with 12 soft seeds (against 400 event seeds) the soft gas has about 3.5 % fewer
    grains in the centre, chi2 = 30.8, which event-against-event splits of the same sizes
    exceed in 2 % of the cases. With k_n x 4 all of it agrees (next test)."""
    grains = edmd.Grains(n_grains=N_DRIVEN)
    soft, hard, z, chi2 = compare_driven(grains, grains, SOFT_SEEDS, EVENT_SEEDS, "smooth")
    for key in ("T", "piston", "pairs", "flux"):
        assert abs(z[key]) < 3.5, key
    print(f"  finding: profile chi2 = {chi2:.1f} for {len(Z_BINS) - 1} bins at the paper's "
          "stiffness")


@pytest.mark.slow
def test_driven_cell_stiffer_soft_contact_approaches_hard_spheres():
    """With k_n x 4 (overlap R/100 at twice the impact speed) the soft gas is the hard one in
    every observable, the density profile included; measured: T -0.6 % (z = -0.9), piston
    contacts -1.9 % (-2.7), grain-grain collisions -0.1 % (-0.1), flux -0.5 % (-0.8), profile
    chi2 = 14.1 for 10 bins (12 soft seeds against 400 event seeds: 21.0, exceeded by 9 % of
    event-against-event splits)."""
    grains = edmd.Grains(n_grains=N_DRIVEN)
    soft, hard, z, chi2 = compare_driven(grains, grains, SOFT_SEEDS, EVENT_SEEDS,
                                         "smooth, soft k_n x 4",
                                         {"impact_speed": 2 * CELL.impact_speed})
    for key in ("T", "piston", "pairs", "flux"):
        assert abs(z[key]) < 3.5, key
    assert chi2 < 3 * (len(Z_BINS) - 1)


@pytest.mark.slow
def test_driven_cell_with_friction():
    """mu = 0.3; the hard engine gets the soft contact's sticking limit as beta0 (about 0).
    Measured (4 soft seeds): T +0.8 % (z = 0.4), piston contacts +1.4 % (0.8), flux -0.3 %
    (-0.1), grain-grain collisions +1.8 % (1.6), profile chi2 = 6.2 for 10 bins."""
    probe = SoftEngine(CELL, edmd.Grains(n_grains=1, friction=0.3), [[5e-3, 5e-3, 0.0]],
                       [[0.0, 0.0, 0.0]])
    beta0_pair, beta0_wall = probe.sticking_restitution
    print(f"\nmapped beta0: pairs {beta0_pair:.2e}, walls {beta0_wall:.2e} (hard engine: pairs')")
    soft_grains = edmd.Grains(n_grains=N_DRIVEN, friction=0.3)
    hard_grains = edmd.Grains(n_grains=N_DRIVEN, friction=0.3, tangential_restitution=beta0_pair)
    soft, hard, z, chi2 = compare_driven(soft_grains, hard_grains, range(1, 5), EVENT_SEEDS,
                                         "friction mu = 0.3")
    for key in ("T", "piston", "flux"):
        assert abs(z[key]) < 3.5, key
    assert chi2 < 3 * (len(Z_BINS) - 1)


THREADS = """
import json, sys
import numpy as np
import edmd
grains = edmd.Grains(n_grains=500, restitution=0.8, friction=0.3)
box = edmd.PeriodicBox(length=(500 * grains.volume / 0.25) ** (1 / 3))
out = {}
for key, threads in (("one", 1), ("two", 2), ("one again", 1)):
    sim = edmd.Simulation(box, grains, seed=3, engine="soft", engine_options={"threads": threads})
    run = sim.run(duration=1e-3, progress=False)
    out[key] = (np.concatenate([sim.positions, sim.velocities, sim.angular_velocities]).tolist(),
                run.stats["collisions"], run.metadata["soft.threads"])
json.dump(out, sys.stdout)
"""


def test_threads_change_only_the_order_of_the_sums():
    """A dense soft gas (packing 0.25, several contacts per grain) advanced on 1 and 2 threads:
    the same contacts, the same state to 1e-9 (the pair list is cut in two chunks summed in
    another order), one thread repeatable to the last bit, and the thread count recorded. In a
    subprocess: the test process itself never starts OpenMP threads, which a later fork of a
    process pool would inherit badly."""
    import json
    import subprocess
    import sys

    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("this machine gives numba one thread: nothing to compare")
    done = subprocess.run([sys.executable, "-c", THREADS], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    runs = {k: (np.array(v[0]), v[1], v[2]) for k, v in json.loads(done.stdout).items()}
    assert runs["one"][1] > 500 and runs["one"][1] == runs["two"][1]
    np.testing.assert_allclose(runs["two"][0], runs["one"][0], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(runs["one again"][0], runs["one"][0])
    assert (runs["one"][2], runs["two"][2]) == (1, 2)


def test_threads_out_of_range_are_refused():
    grains = edmd.Grains(n_grains=20)
    for bad in (0, 1.5, 10**6):
        with pytest.raises(edmd.params.ParameterError, match=f"threads={bad!r} must be an integer in"):
            edmd.Simulation(edmd.SpaceGrainsCell(), grains, seed=3, engine="soft",
                            engine_options={"threads": bad})
