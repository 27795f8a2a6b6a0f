"""Exact binary-collision results and the piston root finder (property-based)."""
import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

import edmd
from edmd import physics as ph
from edmd.params import INERTIA_FACTOR

R = 0.5e-3
finite = st.floats(-2.0, 2.0, allow_nan=False)
vec = st.tuples(finite, finite, finite)


def _unit(v):
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-6 else np.array([1.0, 0.0, 0.0])


def _collide(v1, v2, w1, w2, n, eps, mu=0.0, beta0=0.35):
    vel = np.array([v1, v2], float)
    omega = np.array([w1, w2], float)
    done = ph.collide_pair(vel, omega, 0, 1, *n, eps, mu, beta0, R, R, 0.5, 0.5)
    return done, vel, omega


@settings(max_examples=200, deadline=None)
@given(vec, vec, vec, st.floats(0.05, 1.0))
def test_smooth_collision_momentum_and_energy(v1, v2, nraw, eps):
    n = _unit(nraw)
    done, vel, _ = _collide(v1, v2, (0, 0, 0), (0, 0, 0), n, eps)
    g_n = (np.subtract(v1, v2)) @ n
    # a grazing pair (g_n = 0 up to round-off) may fall either side, depending on the order of
    # the additions: e.g. v1 = (1.5, 0, 0), v2 = (0, 1.5, 0), n along (1, 1, 0)
    assume(abs(g_n) > 1e-12)
    if g_n <= 0:
        assert not done
        return
    assert done
    np.testing.assert_allclose(vel.sum(axis=0), np.add(v1, v2), atol=1e-13)
    # the normal relative velocity is reversed and scaled by eps
    assert (vel[0] - vel[1]) @ n == pytest.approx(-eps * g_n, rel=1e-12, abs=1e-13)
    # energy loss is the (1 - eps^2) share of the normal relative energy (m = 1, m_eff = 1/2)
    e0 = 0.5 * (np.dot(v1, v1) + np.dot(v2, v2))
    e1 = 0.5 * np.sum(vel**2)
    assert e0 - e1 == pytest.approx((1 - eps**2) * 0.25 * g_n**2, rel=1e-10, abs=1e-13)
    # tangential velocities unchanged
    t0 = np.subtract(v1, v2) - g_n * n
    t1 = (vel[0] - vel[1]) - ((vel[0] - vel[1]) @ n) * n
    np.testing.assert_allclose(t1, t0, atol=1e-12)


def _angular_momentum(pos, vel, omega):
    """Total angular momentum about the origin per unit mass (m = 1, I = q R^2)."""
    return np.cross(pos, vel).sum(axis=0) + INERTIA_FACTOR * R**2 * omega.sum(axis=0)


@settings(max_examples=200, deadline=None)
@given(vec, vec, vec, vec, vec, st.floats(0.1, 1.0), st.floats(0.0, 1.0), st.floats(-1, 1))
def test_rough_collision_walton(v1, v2, w1, w2, nraw, eps, mu, beta0):
    n = _unit(nraw)
    w1 = np.multiply(w1, 1e3)
    w2 = np.multiply(w2, 1e3)
    pos = np.array([np.zeros(3), 2 * R * n]) + np.array([0.3, -0.2, 0.1])
    done, vel, omega = _collide(v1, v2, w1, w2, n, eps, mu, beta0)
    assume(done)       # receding pairs do not collide (tested in the smooth case)
    np.testing.assert_allclose(vel.sum(axis=0), np.add(v1, v2), atol=1e-12)
    l0 = _angular_momentum(pos, np.array([v1, v2], float), np.array([w1, w2]))
    l1 = _angular_momentum(pos, vel, omega)
    np.testing.assert_allclose(l1, l0, atol=1e-12)
    # energy never increases; Coulomb bound |P_t| <= mu |P_n| holds
    e0 = 0.5 * (np.dot(v1, v1) + np.dot(v2, v2)) + 0.5 * INERTIA_FACTOR * R**2 * (w1 @ w1 + w2 @ w2)
    e1 = 0.5 * np.sum(vel**2) + 0.5 * INERTIA_FACTOR * R**2 * np.sum(omega**2)
    assert e1 <= e0 * (1 + 1e-12) + 1e-15
    p = vel[0] - np.asarray(v1)
    p_n = p @ n
    p_t = np.linalg.norm(p - p_n * n)
    assert p_t <= mu * abs(p_n) * (1 + 1e-9) + 1e-13


def test_rough_sticking_collision_reverses_tangential_velocity_by_beta0():
    """A grazing-free contact with large mu sticks: g_t' = -beta0 g_t (Walton)."""
    n = np.array([1.0, 0, 0])
    v1, v2 = np.array([1.0, 0.1, 0]), np.zeros(3)
    done, vel, omega = _collide(v1, v2, np.zeros(3), np.zeros(3), n, 0.9, mu=10.0, beta0=0.4)
    g = vel[0] - vel[1] + R * np.cross(omega[0] + omega[1], n)
    assert g[1] == pytest.approx(-0.4 * 0.1, rel=1e-12)


def test_wall_collision_with_moving_piston():
    vel, omega = np.array([[0.3, 0.0, -1.0]]), np.zeros((1, 3))
    # bottom piston moving up at 0.2 m/s; normal from grain to wall is -z
    assert ph.collide_wall(vel, omega, 0, 0.0, 0.0, -1.0, 0.2, 0.8, 0.0, 0.35, R)
    # relative normal velocity -1.2 becomes +0.96: v_z = 0.2 + 0.96
    np.testing.assert_allclose(vel[0], [0.3, 0.0, 0.2 + 0.8 * 1.2])
    assert not ph.collide_wall(vel, omega, 0, 0.0, 0.0, -1.0, 0.2, 0.8, 0.0, 0.35, R)


def test_pair_contact_time_analytic():
    pos = np.array([[0.0, 0, 0], [5e-3, 0, 0]])
    vel = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    t_upd = np.zeros(2)
    geom = edmd.PeriodicBox(length=0.1).kernel_array()
    t = ph.pair_contact_time(pos, vel, t_upd, 0, 1, geom, 2 * R, 0.0)
    assert t == pytest.approx((5e-3 - 2 * R) / 2.0, rel=1e-14)
    # minimum image: the same pair seen across the boundary
    pos2 = np.array([[0.0, 0, 0], [0.1 - 5e-3, 0, 0]])
    vel2 = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    assert ph.pair_contact_time(pos2, vel2, t_upd, 0, 1, geom, 2 * R, 0.0) == pytest.approx(t)
    # receding pair: never
    assert ph.pair_contact_time(pos, -vel, t_upd, 0, 1, geom, 2 * R, 0.0) == math.inf
    # round-off overlap while approaching: at once
    pos3 = np.array([[0.0, 0, 0], [2 * R * (1 - 1e-12), 0, 0]])
    assert ph.pair_contact_time(pos3, vel, t_upd, 0, 1, geom, 2 * R, 0.0) == 0.0


def test_collide_piston_lets_a_carried_grain_leave_at_v_min():
    """A grain at the piston's speed leaves v_min faster than the piston; a real bounce is
    collide_wall's alone; a negative v_min (piston decelerating) changes nothing."""
    for side, vp in ((0, 0.2), (1, -0.3)):
        sgn = 1.0 if side == 0 else -1.0
        vel, omega = np.array([[0.1, 0.0, vp - sgn * 1e-15]]), np.zeros((1, 3))
        assert ph.collide_piston(vel, omega, 0, side, vp, 2e-4, 0.9, 0.3, 0.35, R)
        assert sgn * (vel[0, 2] - vp) == pytest.approx(2e-4, rel=1e-12)
        bounce = np.array([[0.3, 0.0, vp - sgn * 1.2]])
        ref = bounce.copy()
        assert ph.collide_piston(bounce, np.zeros((1, 3)), 0, side, vp, 2e-4, 0.8, 0.0, 0.35, R)
        assert ph.collide_wall(ref, np.zeros((1, 3)), 0, 0, 0, -sgn, vp, 0.8, 0.0, 0.35, R)
        np.testing.assert_array_equal(bounce, ref)
        vel = np.array([[0.0, 0.0, vp - sgn * 1e-15]])
        assert ph.collide_piston(vel, np.zeros((1, 3)), 0, side, vp, -2e-4, 0.9, 0.0, 0.35, R)
        assert abs(vel[0, 2] - vp) < 1e-14


def test_tc_rule():
    assert ph.restitution_with_tc(0.8, 1.0, 0.99999, -math.inf, 1e-4) == (1.0, True)
    assert ph.restitution_with_tc(0.8, 1.0, 0.5, 0.9, 1e-4) == (0.8, False)


# -- unequal spheres (mixtures) ----------------------------------------------------------------
masses = st.floats(0.05, 20.0)
radii = st.floats(0.2e-3, 2e-3)


def _collide_unequal(v1, v2, w1, w2, n, eps, mu, beta0, m1, m2, r1, r2):
    vel = np.array([v1, v2], float)
    omega = np.array([w1, w2], float)
    done = ph.collide_pair(vel, omega, 0, 1, *n, eps, mu, beta0, r1, r2, m2 / (m1 + m2),
                           m1 / (m1 + m2))
    return done, vel, omega


@settings(max_examples=300, deadline=None)
@given(vec, vec, vec, vec, vec, st.floats(0.05, 1.0), st.floats(0.0, 2.0), st.floats(-1, 1),
       masses, masses, radii, radii)
@example(v1=(0.0, 1.0, 0.0), v2=(0.0, -1.0, 0.0), w1=(0.0, 0.0, 0.0), w2=(0.0, 0.0, 0.0),
         nraw=(0.0, 6.220191400838161e-14, 0.0001), eps=1.0, mu=1.0, beta0=0.0, m1=1.0, m2=1.0,
         r1=0.001953125, r2=0.001953125)          # grazing and sliding: p_n ~ 1e-9 of m |v|
def test_unequal_collision_conserves_momentum_and_angular_momentum_about_the_contact(
        v1, v2, w1, w2, nraw, eps, mu, beta0, m1, m2, r1, r2):
    """Momentum, and each sphere's angular momentum about the contact point (the impulse acts
    there), to round-off; the normal relative velocity -eps times its value; the energy lost
    is (1 - e^2) m_ab g_n^2 / 2 plus Walton's tangential loss (1 - beta^2) m_ab q/(1+q) g_t^2 / 2
    with the reduced mass m_ab = m1 m2 / (m1 + m2); |P_t| <= mu |P_n|."""
    n = _unit(nraw)
    w1, w2 = np.multiply(w1, 1e3), np.multiply(w2, 1e3)
    v = np.array([v1, v2], float)
    w = np.array([w1, w2], float)
    done, vel, omega = _collide_unequal(v1, v2, w1, w2, n, eps, mu, beta0, m1, m2, r1, r2)
    g_n = (v[0] - v[1]) @ n
    assume(abs(g_n) > 1e-9)
    if g_n <= 0:
        assert not done
        return
    assert done
    m = np.array([m1, m2])
    inertia = INERTIA_FACTOR * m * np.array([r1, r2]) ** 2
    np.testing.assert_allclose((m[:, None] * vel).sum(axis=0), (m[:, None] * v).sum(axis=0),
                               atol=1e-12 * m.sum())
    contact = r1 * n                      # sphere 0 at the origin, sphere 1 at (r1 + r2) n
    centres = np.array([np.zeros(3), (r1 + r2) * n])
    for k in range(2):
        before = m[k] * np.cross(centres[k] - contact, v[k]) + inertia[k] * w[k]
        after = m[k] * np.cross(centres[k] - contact, vel[k]) + inertia[k] * omega[k]
        np.testing.assert_allclose(after, before, atol=1e-12 * m[k] * (1 + np.abs(before).max()))
    assert (vel[0] - vel[1]) @ n == pytest.approx(-eps * g_n, rel=1e-10, abs=1e-12)
    # the tangential velocity of the contact points: g_t' = -beta g_t
    q = INERTIA_FACTOR

    def contact_velocity(v_, w_):
        g = v_[0] - v_[1] + np.cross(r1 * w_[0] + r2 * w_[1], n)
        return g - (g @ n) * n
    gt0, gt1 = contact_velocity(v, w), contact_velocity(vel, omega)
    gt = np.linalg.norm(gt0)
    m_ab = m1 * m2 / (m1 + m2)

    def energy(v_, w_):
        return 0.5 * np.sum(m * np.sum(v_**2, axis=1)) + 0.5 * np.sum(inertia * np.sum(w_**2, axis=1))
    e0 = energy(v, w)
    lost = e0 - energy(vel, omega)
    normal_loss = 0.5 * (1 - eps**2) * m_ab * g_n**2
    if mu == 0.0 or gt == 0.0:
        np.testing.assert_allclose(gt1, gt0, atol=1e-12 * (1 + gt))
        assert lost == pytest.approx(normal_loss, rel=1e-9, abs=1e-13 * e0)
        return
    beta = min(beta0, -1 + mu * (1 + eps) * (1 + 1 / q) * g_n / gt)
    np.testing.assert_allclose(gt1, -beta * gt0, atol=1e-10 * (1 + gt))
    tangential_loss = 0.5 * (1 - beta**2) * m_ab * q / (1 + q) * gt**2
    assert lost == pytest.approx(normal_loss + tangential_loss, rel=1e-9, abs=1e-13 * e0)
    p = m1 * (vel[0] - v[0])
    p_n = p @ n
    # p is a difference of velocities: its rounding is of the order of eps_machine m1 |v|, which
    # a grazing contact (p_n ~ 1e-9 m1 |v|) does not dwarf
    rounding = 1e-14 * m1 * (1 + np.abs(v).max())
    assert np.linalg.norm(p - p_n * n) <= mu * abs(p_n) * (1 + 1e-9) + 1e-13 * np.linalg.norm(p) + rounding


def test_equal_masses_take_the_arithmetic_of_identical_grains():
    """Shares of 1/2 and equal radii give the very bits of before (the fingerprints of
    tests/data depend on it): m / (m + m) is exactly 1/2 and R_j / R_i exactly 1."""
    m = edmd.Grains.paper(1).mass
    assert m / (m + m) == 0.5
    n = _unit((0.3, -0.4, 0.5))
    a = _collide_unequal((1, 0.2, 0), (0, 0, 0.1), (10, 0, 0), (0, -30, 0), n, 0.85, 0.3, 0.35,
                         m, m, R, R)
    b = _collide((1, 0.2, 0), (0, 0, 0.1), (10, 0, 0), (0, -30, 0), n, 0.85, 0.3, 0.35)
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])
