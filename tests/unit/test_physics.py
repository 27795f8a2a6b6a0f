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
    done = ph.collide_pair(vel, omega, 0, 1, *n, eps, mu, beta0, R)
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


CELL = edmd.SpaceGrainsCell()
GEOM = CELL.kernel_array()


def _first_root_brute_force(z0, vz, side, t_from, t_max, n=400_001):
    """First approaching contact by a dense scan and bisection (the reference)."""
    t = np.linspace(t_from, t_max, n)
    zb, zt = CELL.piston_positions(t)
    z = z0 + vz * t
    f = (z - R - zb) if side == 0 else (zt - z - R)
    idx = np.nonzero((f[:-1] > 0) & (f[1:] <= 0))[0]
    if len(idx) == 0:
        return math.inf
    a, b = t[idx[0]], t[idx[0] + 1]
    for _ in range(80):
        m = 0.5 * (a + b)
        zb, zt = CELL.piston_positions(m)
        zm = z0 + vz * m
        fm = (zm - R - zb) if side == 0 else (zt - zm - R)
        a, b = (m, b) if fm > 0 else (a, m)
    return 0.5 * (a + b)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.02, 0.02), st.floats(-1.5, 1.5), st.integers(0, 1),
       st.floats(0.0, 0.1))
def test_piston_root_never_missed(z0, vz, side, t_from):
    """The conservative search finds the first root that a dense scan finds (never later,
    never a spurious one), within 1e-9 s."""
    t_max = t_from + 0.15
    zb, zt = CELL.piston_positions(t_from)
    z_from = z0 + vz * t_from
    assume(zb + R < z_from < zt - R)
    expected = _first_root_brute_force(z0, vz, side, t_from, t_max)
    t = t_from
    found = False
    for _ in range(1000):                      # resume after each iteration budget
        t_ev, progress, found = ph.piston_contact_time(z0, vz, 0.0, side, t, t_max, GEOM, R)
        if found or t_ev > t_max:
            break
        t = progress
    if expected == math.inf:
        assert not found or t_ev > t_max - 1e-6
    else:
        assert found
        assert t_ev == pytest.approx(expected, abs=1e-9)
        _, vp = ph.piston_state(t_ev, side, GEOM)
        assert (vz - vp if side == 0 else vp - vz) < 0      # approaching at contact


def test_piston_not_hit_again_right_after_leaving():
    """A grain that has just bounced off the bottom piston is not predicted to hit it 'now';
    if the accelerating piston catches it up again, that contact is found at the right time."""
    t0 = 0.077                           # phase ~ 3 pi / 2: the piston accelerates upwards
    zb, vb = ph.piston_state(t0, 0, GEOM)
    for leave, catches_up in ((0.45, False), (0.02, True)):
        vz = vb + leave
        z0 = zb + R - vz * t0            # lazy state referred to t = 0
        t, progress, found = ph.piston_contact_time(z0, vz, 0.0, 0, t0, 1.0, GEOM, R)
        assert found == catches_up
        if found:
            assert t > t0 + 1e-4
            expected = _first_root_brute_force(z0, vz, 0, t0 + 1e-7, t0 + 0.1)
            assert t == pytest.approx(expected, abs=1e-9)


def test_piston_carries_a_grain_at_rest_on_it():
    """A grain at the piston's speed while the piston accelerates into the cell leaves
    a tc faster than the piston (the carry rule); a real bounce is collide_wall's alone."""
    t, tc = 0.075, 1e-5                  # phase 3 pi / 2: the bottom piston accelerates up most
    a = ph.piston_acceleration_inward(t, GEOM)
    assert a == pytest.approx(CELL.amplitude * (2 * math.pi * CELL.frequency) ** 2, rel=1e-12)
    for side in (0, 1):
        _, vp = ph.piston_state(t, side, GEOM)
        sgn = 1.0 if side == 0 else -1.0
        vel, omega = np.array([[0.1, 0.0, vp - sgn * 1e-15]]), np.zeros((1, 3))
        assert ph.collide_piston(vel, omega, 0, side, t, GEOM, 0.9, 0.3, 0.35, R, tc)
        assert sgn * (vel[0, 2] - vp) == pytest.approx(a * tc, rel=1e-12)
        bounce = np.array([[0.3, 0.0, vp - sgn * 1.2]])
        ref = bounce.copy()
        assert ph.collide_piston(bounce, np.zeros((1, 3)), 0, side, t, GEOM, 0.8, 0.0, 0.35, R, tc)
        assert ph.collide_wall(ref, np.zeros((1, 3)), 0, 0, 0, -sgn, vp, 0.8, 0.0, 0.35, R)
        np.testing.assert_array_equal(bounce, ref)
    # piston decelerating (phase ~ pi / 2): no carry, the grain keeps its round-off speed
    _, vp = ph.piston_state(0.027, 0, GEOM)
    vel = np.array([[0.0, 0.0, vp - 1e-15]])
    assert ph.collide_piston(vel, np.zeros((1, 3)), 0, 0, 0.027, GEOM, 0.9, 0.0, 0.35, R, tc)
    assert abs(vel[0, 2] - vp) < 1e-14


def test_piston_search_moves_on_at_the_clock_resolution():
    """A grain touching the piston and leaving it at a round-off speed while the piston
    accelerates into it: each step of the search is below the clock's resolution, yet it
    finds the contact instead of returning the same instant (the run used to stall here)."""
    t = 1.2912898324572928               # the stalled run: ulp(t) = 2.2e-16 s > 1e-15 T
    zb, vb = ph.piston_state(t, 0, GEOM)
    assert ph.piston_acceleration_inward(t, GEOM) > 0
    vz = vb + 1e-15
    z0 = zb + R - 3.8e-12 - vz * t
    t_ev, progress, found = ph.piston_contact_time(z0, vz, 0.0, 0, t, t + 1e-3, GEOM, R)
    assert found and t < t_ev < t + 1e-12


def test_tc_rule():
    assert ph.restitution_with_tc(0.8, 1.0, 0.99999, -math.inf, 1e-4) == (1.0, True)
    assert ph.restitution_with_tc(0.8, 1.0, 0.5, 0.9, 1e-4) == (0.8, False)
