"""Mixtures in every engine: the oracle follows the event engine event for event, no grain ever
overlaps another or a wall at its own radius, elastic rough mixtures keep their energy, the
soft engine restitutes the same unequal collision, and a run reports each species."""
import math

import numpy as np
import pytest

import edmd
from edmd import surfaces as sf

SMALL = edmd.Grains.paper(24, radius=0.5e-3)
LARGE = edmd.Grains.paper(8, radius=1.0e-3, density=1200.0, restitution=0.7, friction=0.1)
MIX = edmd.Mixture([SMALL, LARGE], pair_restitution={(0, 1): 0.8})


def _min_gaps(sim):
    """(smallest pair gap, smallest wall gap) [m] at the simulation's time, each grain at its
    own radius."""
    mix = sim.grains
    r = mix.per_grain("radius")
    p = sim.positions
    d = np.linalg.norm(p[:, None] - p[None], axis=2) - (r[:, None] + r[None])
    np.fill_diagonal(d, np.inf)
    g = sim.container.kernel_array()
    zb, zt = (sf.piston_state(sim.time, side, g)[0] for side in (0, 1))
    return d.min(), (sf.clearances(p, g, zb, zt) - r).min()


def _mix(n_small, n_large):
    return edmd.Mixture([edmd.Grains.paper(n_small, radius=0.5e-3),
                         edmd.Grains.paper(n_large, radius=1.0e-3, density=1200.0, restitution=0.7,
                                           friction=0.1)], pair_restitution={(0, 1): 0.8})


@pytest.mark.parametrize("container, mix, periods", [
    (edmd.SpaceGrainsCell(partition_thickness=2e-3), _mix(24, 8), 6),
    (edmd.ShakenBox(partition_gap=5e-3, partition_height=30e-3), _mix(60, 15), 20),
], ids=["thick-cell", "shaken-box"])
def test_oracle_follows_the_event_engine_for_a_mixture(container, mix, periods):
    """Two species of different radius, density and material (pair restitution given, wall
    restitution and friction per species): the oracle's physical events are the event
    engine's to the last bit (the cell with 2 mm partitions; a shaken box under gravity,
    whose field curves every path)."""
    logs = []
    for engine in ("event", "oracle"):
        sim = edmd.Simulation(container, mix, seed=4, engine=engine,
                              engine_options={"log_size": 4000})
        sim.run(periods)
        logs.append((sim.engine.logged_events, sim.engine.species_collisions))
    (a, ca), (b, cb) = logs
    assert len(a) > 300 and (ca > 0).all()              # every pair kind collided
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ca, cb)


def test_no_grain_overlaps_another_or_a_wall_at_its_own_radius():
    """A size ratio 3 mixture driven in the cell with thick partitions: at every sample no
    pair is closer than the sum of its radii and no grain closer to a surface than its radius
    (beyond round-off)."""
    mix = edmd.Mixture([edmd.Grains.paper(150, radius=0.4e-3), edmd.Grains.paper(20, radius=1.2e-3)])
    sim = edmd.Simulation(edmd.SpaceGrainsCell(partition_thickness=3e-3), mix, seed=2)
    worst_pair = worst_wall = math.inf
    for _ in range(6):
        sim.run(1)
        pair, wall = _min_gaps(sim)
        worst_pair, worst_wall = min(worst_pair, pair), min(worst_wall, wall)
    assert sim.engine.species_collisions.min() > 0
    assert worst_pair > -1e-12 and worst_wall > -1e-12, (worst_pair, worst_wall)


def test_elastic_perfectly_rough_mixture_keeps_its_energy():
    """eps = 1 and beta0 = 1 with a large mu (every contact sticks and reverses the contact
    points' tangential velocity): unequal spheres exchange spin and translation without loss,
    energy and momentum kept to round-off over ~10^4 collisions."""
    rough = {"restitution": 1.0, "friction": 100.0, "tangential_restitution": 1.0}
    mix = edmd.Mixture([edmd.Grains(n_grains=300, radius=0.5e-3, **rough),
                        edmd.Grains(n_grains=60, radius=1e-3, density=800.0, **rough)])
    sim = edmd.Simulation(edmd.PeriodicBox(length=0.02), mix, seed=1,
                          angular_velocities=np.random.default_rng(1).normal(0, 300, (360, 3)))
    m = mix.per_grain("mass")
    e0, p0 = sim.kinetic_energy(), (m[:, None] * sim.velocities).sum(axis=0)
    sim.run(duration=0.2)
    assert sim.engine.stats["collisions"] > 5000
    assert sim.kinetic_energy() / e0 - 1 == pytest.approx(0, abs=1e-12)
    np.testing.assert_allclose((m[:, None] * sim.velocities).sum(axis=0), p0, atol=1e-12 * m.sum())


def test_soft_engine_restitutes_an_unequal_head_on_collision():
    """A small grain hits a large, lighter-per-volume one head-on: both engines conserve
    momentum; the event engine restitutes eps exactly, the soft one within 0.5 % (50 steps a
    contact; its damping is set with the pair's reduced mass)."""
    mix = edmd.Mixture([edmd.Grains(n_grains=1, radius=0.5e-3, restitution=0.8),
                        edmd.Grains(n_grains=1, radius=1e-3, density=1500.0, restitution=0.8)])
    pos, vel = [[0.005, 0.01, 0.01], [0.008, 0.01, 0.01]], [[0.3, 0.0, 0.0], [-0.1, 0.0, 0.0]]
    m = mix.per_grain("mass")
    for engine, tol in (("event", 1e-12), ("soft", 5e-3)):
        sim = edmd.Simulation(edmd.PeriodicBox(length=0.02), mix, positions=pos, velocities=vel,
                              engine=engine)
        sim.run(duration=0.02)
        v = sim.velocities[:, 0]
        assert (m * v).sum() == pytest.approx((m * np.array([0.3, -0.1])).sum(), rel=1e-12)
        assert (v[1] - v[0]) / 0.4 == pytest.approx(0.8, rel=tol)


def test_a_mixture_run_reports_each_species():
    """species_fillings (periods x compartments x species) add up to the fillings and keep
    each species' count; species_transitions add up to the transitions; a start with given
    fillings per compartment and species is honoured."""
    start = np.array([[24, 0], [0, 8], [0, 0], [0, 0]])
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), MIX, seed=3, fillings=start)
    run = sim.run(4)
    assert run.species_fillings.shape == (5, 4, 2)
    np.testing.assert_array_equal(run.species_fillings[0], start)
    np.testing.assert_array_equal(run.species_fillings.sum(axis=2), run.fillings)
    np.testing.assert_array_equal(run.species_fillings.sum(axis=1), [[24, 8]] * 5)
    np.testing.assert_array_equal(run.species_transitions.sum(axis=3), run.transitions)
    np.testing.assert_array_equal(run.species_transitions.sum(axis=2), run.species_fillings[:-1])
    one = edmd.Simulation(edmd.SpaceGrainsCell(), SMALL, seed=3).run(2)
    np.testing.assert_array_equal(one.species_fillings[..., 0], one.fillings)


def test_random_start_places_a_dense_mixture_largest_first():
    """17 % by volume in the paper's cell (the top of the microgravity campaigns' range), a
    size ratio 2 at equal volumes of the two species: placed without overlap."""
    cell = edmd.SpaceGrainsCell()
    big, small = 1e-3, 0.5e-3
    volume = 0.17 * cell.container().min_volume / 2
    n_big = int(volume / (4 / 3 * math.pi * big**3))
    mix = edmd.Mixture([edmd.Grains.paper(8 * n_big, radius=small), edmd.Grains.paper(n_big, radius=big)])
    sim = edmd.Simulation(cell, mix, seed=5, engine="oracle")     # (no kernel compile)
    pair, wall = _min_gaps(sim)
    assert pair >= 0 and wall >= 0


def test_mixture_parameters_are_refused_by_name():
    with pytest.raises(ValueError, match="species"):
        edmd.Mixture([])
    with pytest.raises(ValueError, match="pair_restitution"):
        edmd.Mixture([SMALL, LARGE], pair_restitution={(0, 2): 0.5})
    with pytest.raises(ValueError, match="pair_friction"):
        edmd.Mixture([SMALL, LARGE], pair_friction={(0, 1): -0.1})
    with pytest.raises(ValueError, match="pair_restitution"):
        edmd.Mixture([SMALL, LARGE], pair_restitution={(0, 1): 0.5, (1, 0): 0.6})
    with pytest.raises(ValueError, match="fillings"):
        edmd.Simulation(edmd.SpaceGrainsCell(), MIX, fillings=[8, 8, 8, 8])
    with pytest.raises(ValueError, match="radius"):       # the large species must fit the gaps
        edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Mixture([SMALL, edmd.Grains(n_grains=2, radius=4e-3)]))


def test_random_start_of_a_mixture_in_a_box_has_no_momentum():
    mix = edmd.Mixture([edmd.Grains(n_grains=300), edmd.Grains(n_grains=40, radius=1e-3)])
    sim = edmd.Simulation(edmd.PeriodicBox(length=0.02), mix, seed=2, engine="oracle")
    m = mix.per_grain("mass")
    p = (m[:, None] * sim.velocities).sum(axis=0)
    assert np.abs(p).max() < 1e-14 * m.sum() * np.abs(sim.velocities).max()
