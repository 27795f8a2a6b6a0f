"""Soft-sphere binary collisions: derived parameters, restitution, friction law, invariants.

Reference values: the linear spring-dashpot restitutes exactly eps in a head-on collision
(SPEC section 3, edmd.params.SoftContact); up to the time step error the engine must do so.
Walton's rule (edmd.physics.collide_pair) is the hard model the tangential outcome is
compared with, through the mapping of edmd.engines.soft.engine.sticking_tangential_restitution.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import edmd
from edmd.engines.event.engine import EventEngine
from edmd.engines.soft.engine import (
    SoftEngine,
    repulsive_duration,
    sticking_tangential_restitution,
    tangential_stiffness_for,
)
from edmd.params import INERTIA_FACTOR as Q

BOX = edmd.PeriodicBox(length=0.01, velocity_scale=0.5)     # impact speed 1 m/s


def two_grains(grains, theta, speed=1.0, spin=(0.0, 0.0, 0.0)):
    """Two grains a hair apart along x, relative velocity at angle theta [rad] from the normal."""
    r, c, gap = grains.radius, BOX.length / 2, 1e-9
    pos = np.array([[c - r - gap, c, c], [c + r + gap, c, c]])
    g = speed * np.array([math.cos(theta), math.sin(theta), 0.0])
    vel = np.array([g / 2, -g / 2])
    return pos, vel, np.array([spin, spin], dtype=float)


def outcome(cls, grains, theta, speed=1.0, spin=(0.0, 0.0, 0.0), t_end=2e-4, **options):
    """Collide two grains; return (engine, incoming state, entry normal, exit normal)."""
    pos, vel, om = two_grains(grains, theta, speed, spin)
    eng = cls(BOX, grains, pos, vel, om, **options)
    eng.advance(t_end)
    r = eng.positions[1] - eng.positions[0]
    r -= BOX.length * np.rint(r / BOX.length)
    dv = eng.velocities[1] - eng.velocities[0]
    # back along the free flight to the exit point |r| = 2R
    a, b, c = dv @ dv, -(r @ dv), r @ r - 4 * grains.radius**2
    s = (-b - math.sqrt(b * b - a * c)) / a
    n_exit = (r - dv * s) / (2 * grains.radius)
    return eng, (vel, om), np.array([1.0, 0.0, 0.0]), n_exit


def contact_velocity(vel, om, n, radius):
    """Relative velocity of the contact points, g = v_i - v_j + R (w_i + w_j) x n."""
    return vel[0] - vel[1] + radius * np.cross(om[0] + om[1], n)


def restitutions(vel0, om0, vel1, om1, n, radius):
    """(eps, beta) of a collision measured along the unit normal n."""
    g0, g1 = contact_velocity(vel0, om0, n, radius), contact_velocity(vel1, om1, n, radius)
    gn0, gn1 = g0 @ n, g1 @ n
    gt0, gt1 = g0 - gn0 * n, g1 - gn1 * n
    beta = -(gt1 @ gt0) / (gt0 @ gt0) if gt0 @ gt0 > 0 else math.nan
    return -gn1 / gn0, beta


# -- derived parameters ---------------------------------------------------------------------------
def test_derived_parameters_follow_soft_contact():
    cell = edmd.SpaceGrainsCell()
    grains = edmd.Grains(n_grains=10, restitution=0.8, wall_restitution=0.7)
    sim = edmd.Simulation(cell, grains, seed=3, engine="soft")
    eng = sim.engine
    pair = edmd.SoftContact.from_grains(grains, cell.impact_speed)
    wall = edmd.SoftContact.from_grains(grains, cell.impact_speed, restitution=0.7,
                                        effective_mass=grains.mass)
    assert eng.stiffness == pair.stiffness
    assert eng.damping == pair.damping
    assert eng.wall_damping == wall.damping
    assert eng.contact_duration == pair.contact_duration
    assert eng.wall_contact_duration == wall.contact_duration
    assert eng.time_step == pytest.approx(pair.contact_duration / 50)
    # SPEC defaults table: k_n about 1e4 N/m, t_contact about 2.5e-5 s
    assert 0.9e4 < eng.stiffness < 1.2e4
    assert 2.3e-5 < eng.contact_duration < 2.7e-5
    md = eng.metadata()
    assert md["soft.stiffness"] == eng.stiffness and md["soft.time_step"] == eng.time_step
    # the default tangential relaxation: a tenth of the pair contact
    tau = Q / (1 + Q) * pair.effective_mass / eng.tangential_stiffness
    assert tau == pytest.approx(0.1 * pair.contact_duration)


def test_bad_options_are_rejected():
    grains = edmd.Grains(n_grains=2)
    pos, vel, _ = two_grains(grains, 0.0)
    with pytest.raises(ValueError, match="dt"):
        SoftEngine(BOX, grains, pos, vel, dt=1.0)
    with pytest.raises(ValueError, match="tangential_stiffness"):
        SoftEngine(BOX, grains, pos, vel, tangential_stiffness=-1.0)
    with pytest.raises(ValueError, match="beta0"):
        tangential_stiffness_for(0.35, grains.mass / 2, 1e-5)


def test_mapping_functions_are_inverse():
    m, tc = 1e-6, 2e-5
    for beta0 in (-0.9, -0.3, -1e-3):
        for eps in (1.0, 0.9, 0.5):
            kt = tangential_stiffness_for(beta0, m, tc, eps)
            assert sticking_tangential_restitution(kt, m, tc, eps) == pytest.approx(beta0)
    assert repulsive_duration(tc, 1.0) == tc
    assert repulsive_duration(tc, 0.9) == pytest.approx(0.9787 * tc, rel=1e-4)


# -- normal restitution ---------------------------------------------------------------------------
@pytest.mark.parametrize("eps", [0.5, 0.8, 0.9, 1.0])
def test_head_on_restitution_is_eps(eps):
    grains = edmd.Grains(n_grains=2, restitution=eps)
    eng, (vel0, om0), n, _ = outcome(SoftEngine, grains, 0.0)
    e, _ = restitutions(vel0, om0, eng.velocities, eng.angular_velocities, n, grains.radius)
    print(f"eps = {eps}: soft head-on restitution {e:.6f}")
    assert e == pytest.approx(eps, rel=1e-3)
    assert eng.stats["collisions"] == 1
    assert eng.stats["events"] == pytest.approx(2e-4 / eng.time_step, abs=1)


def test_head_on_converges_with_the_time_step():
    grains = edmd.Grains(n_grains=2, restitution=0.9)
    errs = []
    for spc in (50, 200):
        eng, (vel0, om0), n, _ = outcome(SoftEngine, grains, 0.0, steps_per_contact=spc)
        e, _ = restitutions(vel0, om0, eng.velocities, eng.angular_velocities, n, grains.radius)
        errs.append(abs(e - 0.9))
    assert errs[1] < errs[0] < 1e-3


@pytest.mark.parametrize("angle", [15, 30, 45, 60, 75])
def test_oblique_smooth_restitution_is_eps(angle):
    """Smooth spheres: a central force conserves the relative angular momentum, so the
    tangential relative speed (across the entry normal before, the exit normal after) is
    unchanged, and the normal one is restituted by eps.

    Two errors of the soft model remain: the time step (the dashpot force jumps at the contact
    onset, an error first order in dt: |eps_eff - eps| <= 0.0035 at 50 steps per contact,
    depending on the onset phase within a step) and the centrifugal term g_t^2 / 2R of a
    contact with finite overlap (0.4 % at 45-75 deg, 0.8 % at 85 deg)."""
    grains = edmd.Grains(n_grains=2, restitution=0.9)
    eng, (vel0, _), n_in, n_exit = outcome(SoftEngine, grains, math.radians(angle))
    g0 = vel0[0] - vel0[1]
    g1 = eng.velocities[0] - eng.velocities[1]
    e = -(g1 @ n_exit) / (g0 @ n_in)
    gt_ratio = np.linalg.norm(g1 - (g1 @ n_exit) * n_exit) / np.linalg.norm(g0 - (g0 @ n_in) * n_in)
    turn = math.degrees(math.acos(n_in @ n_exit))
    print(f"{angle} deg: eps {e:.5f}, tangential speed ratio {gt_ratio:.7f}, normal turned "
          f"{turn:.2f} deg during the contact")
    assert e == pytest.approx(0.9, rel=1e-2)
    assert gt_ratio == pytest.approx(1.0, abs=1e-5)
    assert np.all(eng.angular_velocities == 0.0)


@pytest.mark.parametrize("eps", [0.9, 1.0])
def test_restitution_error_over_onset_phases(eps):
    """The contact may begin anywhere within a time step: sample the onset phase."""
    grains = edmd.Grains(n_grains=2, restitution=eps)
    r, c = grains.radius, BOX.length / 2
    errors = []
    for gap in np.linspace(1e-9, 3.2e-7, 8):       # one step is 3.1e-7 s at 1 m/s
        pos = np.array([[c - r - gap, c, c], [c + r + gap, c, c]])
        eng = SoftEngine(BOX, grains, pos, np.array([[0.5, 0, 0], [-0.5, 0, 0]]))
        eng.advance(1e-4)
        errors.append(-(eng.vel[0, 0] - eng.vel[1, 0]) - eps)
    print(f"eps = {eps}: eps_eff - eps in [{min(errors):.2e}, {max(errors):.2e}]")
    assert max(abs(x) for x in errors) < (4e-3 if eps < 1 else 3e-4)


def test_elastic_gas_conserves_energy_and_momentum():
    """eps = 1, mu = 0.5: translational + rotational energy is conserved up to the Verlet
    error of the (conservative) spring, momentum to round-off."""
    box = edmd.PeriodicBox(length=8e-3, velocity_scale=1.0)
    grains = edmd.Grains(n_grains=60, restitution=1.0, friction=0.0)
    sim = edmd.Simulation(box, grains, seed=11, engine="soft")
    e0 = sim.kinetic_energy()
    p0 = sim.velocities.sum(axis=0)
    sim.run(duration=4e-3)
    assert sim.engine.stats["collisions"] > 20
    assert sim.kinetic_energy() == pytest.approx(e0, rel=1e-3)
    assert np.allclose(sim.velocities.sum(axis=0), p0, atol=1e-12)


# -- friction --------------------------------------------------------------------------------------
def walton_beta(mu, eps, beta0, gn, gt):
    """Walton's rule as in edmd.physics.collide_pair."""
    return min(beta0, -1.0 + mu * (1.0 + eps) * (1.0 + 1.0 / Q) * gn / gt)


def test_sticking_limit_matches_the_mapping():
    """A contact that never slides (mu large): beta = -exp(-(1 + 1/q) k_t t_+ / m_eff).

    Measured along the exit normal (the frame in which the tangential force acts last).
    Time-step error at 50 steps per contact: about 0.005 in beta (0.311 at 400 steps)."""
    grains = edmd.Grains(n_grains=2, restitution=0.9, friction=10.0)
    probe = SoftEngine(BOX, grains, *two_grains(grains, 0.0)[:2])
    target = -0.3
    kt = tangential_stiffness_for(target, grains.mass / 2, probe.contact_duration, 0.9)
    for angle in (10, 30):
        eng, (vel0, om0), _, n_exit = outcome(SoftEngine, grains, math.radians(angle),
                                              tangential_stiffness=kt)
        e, beta = restitutions(vel0, om0, eng.velocities, eng.angular_velocities, n_exit,
                               grains.radius)
        print(f"{angle} deg: sticking beta {beta:.4f} (mapping {target}), eps {e:.4f}")
        assert beta == pytest.approx(target, abs=0.02)
        assert e == pytest.approx(0.9, rel=5e-3)


@pytest.mark.parametrize("angle", [10, 30, 50, 60, 66, 70, 75, 80, 85])
def test_rough_collision_against_walton(angle):
    """Default k_t (sticking relaxation t_c / 10, mapped beta0 = -6e-5), mu = 0.3.

    The soft outcome against Walton's rule with the mapped beta0, measured along the bisector
    of the entry and exit normals. Far from the stick-slip crossover (63.4 deg) the two agree
    to better than 0.02 in beta; the soft law is smooth where Walton's has a kink, and the
    normal turns by up to 0.9 deg during a soft contact, which bounds the agreement."""
    mu, eps = 0.3, 0.9
    soft_grains = edmd.Grains(n_grains=2, restitution=eps, friction=mu)
    eng, (vel0, om0), n_in, n_exit = outcome(SoftEngine, soft_grains, math.radians(angle))
    beta0 = eng.sticking_restitution[0]
    n_mid = (n_in + n_exit) / np.linalg.norm(n_in + n_exit)
    e, beta = restitutions(vel0, om0, eng.velocities, eng.angular_velocities, n_mid,
                           soft_grains.radius)
    hard_grains = edmd.Grains(n_grains=2, restitution=eps, friction=mu,
                              tangential_restitution=beta0, tc=0)
    # (a hard collision has one normal: the exit normal is the contact normal)
    hard, (hv0, ho0), _, hn = outcome(EventEngine, hard_grains, math.radians(angle))
    eh, bh = restitutions(hv0, ho0, hard.velocities, hard.angular_velocities, hn,
                          hard_grains.radius)
    expected = walton_beta(mu, eps, beta0, math.cos(math.radians(angle)),
                           math.sin(math.radians(angle)))
    print(f"{angle} deg: soft eps {e:.4f} beta {beta:+.4f} | hard eps {eh:.4f} beta {bh:+.4f} "
          f"| Walton {expected:+.4f}")
    assert eh == pytest.approx(eps, rel=1e-5) and bh == pytest.approx(expected, abs=1e-4)
    assert e == pytest.approx(eps, rel=1e-2)
    crossover = abs(angle - 63.4) < 4
    assert beta == pytest.approx(expected, abs=0.04 if crossover else 0.02)


@settings(max_examples=15, deadline=None)
@given(theta=st.floats(0.0, 1.4), speed=st.floats(0.3, 1.5),
       spin=st.tuples(*[st.floats(-500.0, 500.0)] * 3), mu=st.floats(0.0, 1.0))
def test_collision_conserves_momentum_and_dissipates(theta, speed, spin, mu):
    grains = edmd.Grains(n_grains=2, restitution=0.9, friction=mu)
    eng, (vel0, om0), _, _ = outcome(SoftEngine, grains, theta, speed, spin, t_end=6e-5)
    assert np.allclose(eng.velocities.sum(axis=0), vel0.sum(axis=0), atol=1e-12)
    m, i = grains.mass, Q * grains.mass * grains.radius**2

    def energy(v, w):
        return 0.5 * m * np.sum(v**2) + 0.5 * i * np.sum(w**2)

    assert energy(eng.velocities, eng.angular_velocities) <= energy(vel0, om0) * (1 + 1e-9)
    assert eng.stats["collisions"] == 1


def test_impact_speed_sets_the_stiffness():
    """k_n scales as the square of the impact speed at which the overlap is R/100."""
    cell, grains = edmd.SpaceGrainsCell(), edmd.Grains(n_grains=5)
    base = edmd.Simulation(cell, grains, seed=1, engine="soft").engine
    stiff = edmd.Simulation(cell, grains, seed=1, engine="soft",
                            engine_options={"impact_speed": 2 * cell.impact_speed}).engine
    assert stiff.stiffness == pytest.approx(4 * base.stiffness, rel=1e-12)
    assert stiff.contact_duration == pytest.approx(base.contact_duration / 2, rel=1e-9)
    with pytest.raises(ValueError, match="impact_speed"):
        edmd.Simulation(cell, grains, engine="soft", engine_options={"impact_speed": -1.0})
