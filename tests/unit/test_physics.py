"""Exact binary-collision results and the piston root finder (property-based)."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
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
