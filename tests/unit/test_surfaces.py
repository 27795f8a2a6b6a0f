"""The container's surfaces: the piston root finder (property-based), the pistons' motion, and
the cross-test of the one description (surface_distance) against the event engine's contact
times and normals and the soft engine's forces."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import edmd
from edmd import layout as lay
from edmd import physics as ph
from edmd import surfaces as sf

R = 0.5e-3


CELL = edmd.SpaceGrainsCell()
GEOM = CELL.kernel_array()
#: The top piston lagging by 2 rad behind the bottom one's mirror.
LAGGING = edmd.SpaceGrainsCell(piston_phase=2.0)


def _first_root_brute_force(z0, vz, side, t_from, t_max, n=400_001, cell=CELL):
    """First approaching contact by a dense scan and bisection (the reference)."""
    t = np.linspace(t_from, t_max, n)
    zb, zt = cell.piston_positions(t)
    z = z0 + vz * t
    f = (z - R - zb) if side == 0 else (zt - z - R)
    idx = np.nonzero((f[:-1] > 0) & (f[1:] <= 0))[0]
    if len(idx) == 0:
        return math.inf
    a, b = t[idx[0]], t[idx[0] + 1]
    for _ in range(80):
        m = 0.5 * (a + b)
        zb, zt = cell.piston_positions(m)
        zm = z0 + vz * m
        fm = (zm - R - zb) if side == 0 else (zt - zm - R)
        a, b = (m, b) if fm > 0 else (a, m)
    return 0.5 * (a + b)


@pytest.mark.parametrize("cell", [CELL, LAGGING], ids=["opposed", "lagging"])
@settings(max_examples=60, deadline=None)
@given(st.floats(-0.02, 0.02), st.floats(-1.5, 1.5), st.integers(0, 1),
       st.floats(0.0, 0.1))
def test_piston_root_never_missed(cell, z0, vz, side, t_from):
    """The conservative search finds the first root that a dense scan finds (never later,
    never a spurious one), within 1e-9 s, with the pistons in phase opposition and with the
    top one lagging."""
    geom = cell.kernel_array()
    t_max = t_from + 0.15
    zb, zt = cell.piston_positions(t_from)
    z_from = z0 + vz * t_from
    assume(zb + R < z_from < zt - R)
    expected = _first_root_brute_force(z0, vz, side, t_from, t_max, cell=cell)
    t = t_from
    found = False
    for _ in range(1000):                      # resume after each iteration budget
        t_ev, progress, found = sf.piston_contact_time(z0, vz, 0.0, side, t, t_max, geom, R)
        if found or t_ev > t_max:
            break
        t = progress
    if expected == math.inf:
        assert not found or t_ev > t_max - 1e-6
    else:
        assert found
        assert t_ev == pytest.approx(expected, abs=1e-9)
        _, vp = sf.piston_state(t_ev, side, geom)
        assert (vz - vp if side == 0 else vp - vz) < 0      # approaching at contact


@pytest.mark.parametrize("phase", [0.0, 1.0, math.pi])
def test_piston_motion_is_the_cells(phase):
    """The kernels' piston positions are the cell's (``piston_positions``), their velocities
    and inward accelerations its derivatives (central differences), for any lag of the top
    piston; moving together (pi) the pistons keep the cell's length L."""
    cell = edmd.SpaceGrainsCell(piston_phase=phase)
    g, h = cell.kernel_array(), 1e-6
    for t in np.linspace(0.0, 0.2, 17)[1:]:
        for side, sgn in ((0, 1.0), (1, -1.0)):
            z, v = sf.piston_state(t, side, g)
            z_cell = cell.piston_positions(np.array([t - h, t, t + h]))[side]
            assert z == pytest.approx(z_cell[1], abs=1e-15)
            assert v == pytest.approx((z_cell[2] - z_cell[0]) / (2 * h), rel=1e-6, abs=1e-9)
            inward = sgn * (z_cell[2] - 2 * z_cell[1] + z_cell[0]) / h**2
            assert sf.piston_acceleration_inward(t, side, g) == pytest.approx(inward, rel=1e-3, abs=1e-3)
    t = np.linspace(0.0, 0.1, 101)
    zb, zt = cell.piston_positions(t)
    breathing = 2 * cell.amplitude * math.cos(phase / 2) * np.sin(2 * np.pi * cell.frequency * t - phase / 2)
    np.testing.assert_allclose(zt - zb, cell.piston_distance - breathing, rtol=0, atol=1e-15)


def test_piston_not_hit_again_right_after_leaving():
    """A grain that has just bounced off the bottom piston is not predicted to hit it 'now';
    if the accelerating piston catches it up again, that contact is found at the right time."""
    t0 = 0.077                           # phase ~ 3 pi / 2: the piston accelerates upwards
    zb, vb = sf.piston_state(t0, 0, GEOM)
    for leave, catches_up in ((0.45, False), (0.02, True)):
        vz = vb + leave
        z0 = zb + R - vz * t0            # lazy state referred to t = 0
        t, progress, found = sf.piston_contact_time(z0, vz, 0.0, 0, t0, 1.0, GEOM, R)
        assert found == catches_up
        if found:
            assert t > t0 + 1e-4
            expected = _first_root_brute_force(z0, vz, 0, t0 + 1e-7, t0 + 0.1)
            assert t == pytest.approx(expected, abs=1e-9)


def test_piston_contact_speeds():
    """The piston's velocity and v_min = 0.4 a tc: positive while it accelerates into the cell
    (phase 3 pi / 2: a = A omega^2 for both pistons), negative half a period later."""
    tc = 1e-5
    a = CELL.amplitude * CELL.angular_frequency ** 2
    for side in (0, 1):
        vp, v_min = sf.piston_contact_speeds(0.075, side, GEOM, tc)
        assert vp == pytest.approx(0.0, abs=1e-12)
        assert v_min == pytest.approx(0.4 * a * tc, rel=1e-12)
        vp, v_min = sf.piston_contact_speeds(0.025, side, GEOM, tc)
        assert v_min == pytest.approx(-0.4 * a * tc, rel=1e-12)


def test_piston_search_moves_on_at_the_clock_resolution():
    """A grain touching the piston and leaving it at a round-off speed while the piston
    accelerates into it: each step of the search is below the clock's resolution, yet it
    finds the contact instead of returning the same instant (the run used to stall here)."""
    t = 1.2912898324572928               # the stalled run: ulp(t) = 2.2e-16 s > 1e-15 T
    zb, vb = sf.piston_state(t, 0, GEOM)
    assert sf.piston_acceleration_inward(t, 0, GEOM) > 0
    vz = vb + 1e-15
    z0 = zb + R - 3.8e-12 - vz * t
    t_ev, progress, found = sf.piston_contact_time(z0, vz, 0.0, 0, t, t + 1e-3, GEOM, R)
    assert found and t < t_ev < t + 1e-12


# -- the cross-test: one description, both engines ------------------------------------------------
LAYOUTS = {"paper": edmd.SpaceGrainsCell(),
           "3x2": edmd.SpaceGrainsCell(compartments=(3, 2), partition_height=20e-3),
           "plain": edmd.SpaceGrainsCell(partition_height=0.0),
           "thick": edmd.SpaceGrainsCell(partition_thickness=3e-3),
           # a free block: all its faces, edges and corners can be met
           "block": edmd.Container(size=(30e-3, 30e-3, 60e-3), pistons=edmd.Pistons(5e-3, 10.0, 50e-3),
                                   slabs=[edmd.Slab((10e-3, 12e-3, -8e-3), (18e-3, 16e-3, 6e-3))])}


def _all_surfaces(geom):
    """Every (kind, code) of a container: side walls, slabs, pistons."""
    walls = [(ph.EV_WALL, code) for code in range(sf.SLAB_CODE + lay.n_slabs(geom))]
    return walls + [(ph.EV_PISTON, 0), (ph.EV_PISTON, 1)]


def _soft_push(geom, point, t, n, depth=1e-6):
    """The soft engine's wall force on a grain pushed ``depth`` [m] beyond ``point`` along the
    normal n (stiffness 1 N/m, no damping, no friction; the pistons' motion does not enter):
    its acceleration."""
    from edmd.engines.soft import kernel as sk
    params = np.zeros(sk.S_HEAD + sk.SW_SIZE + sk.SPP_SIZE)
    params[sk.S_KN], params[sk.S_RADIUS], params[sk.S_SPECIES] = 1.0, R, 1
    props = sk.GrainProps(np.array([R]), np.ones(1), np.ones(1), np.zeros(1, np.int64))
    pos = (np.asarray(point) + depth * np.asarray(n))[None, :]
    acc, alpha = np.zeros((1, 3)), np.zeros((1, 3))
    vel = np.array([[0.0, 0.0, 0.0]])
    no_pairs = np.zeros(0, np.int64)
    sk.forces(t, t, pos, pos.copy(), vel, np.zeros((1, 3)), acc, alpha, geom, params, props, False,
              no_pairs, no_pairs, 0, np.zeros(sk.SC_SIZE, np.int64), False, np.zeros(2, np.int64),
              no_pairs, np.zeros((0, 9)), np.zeros(0, np.bool_))
    return acc[0]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(LAYOUTS)), st.tuples(*[st.floats(0.0, 1.0)] * 3),
       st.tuples(*[st.floats(-1.0, 1.0)] * 3), st.floats(0.0, 0.1))
def test_event_contacts_and_soft_overlaps_describe_the_same_surfaces(layout, u, v, t0):
    """From a random free point and velocity: the event engine's first contact (walls,
    partition faces and edges, pistons) lies at distance R from that surface as
    surface_distance sees it, no surface is closer than R on the way, the grain approaches
    along the engine's normal, and the soft engine, given the grain 1 um beyond the contact,
    pushes it back along that normal with exactly the overlap's force (where no other surface
    is within 2 um of touching)."""
    cell = LAYOUTS[layout]
    geom = cell.kernel_array()
    lx, ly = cell.extent
    zb, zt = sf.piston_state(t0, 0, geom)[0], sf.piston_state(t0, 1, geom)[0]
    x0 = np.array([u[0] * lx, u[1] * ly, zb + u[2] * (zt - zb)])
    assume(sf.clearance(*x0, geom, zb, zt) > R * 1.001)
    v = np.asarray(v)
    assume(np.linalg.norm(v) > 1e-3)
    t, kind, code = sf.wall_contact_time(*x0, *v, t0, math.inf, geom, R)
    for side in (0, 1):
        t_from, found = t0, False
        while not found:                               # resume after each iteration budget
            tp, t_from, found = sf.piston_contact_time(x0[2], v[2], t0, side, t_from, t, geom, R)
            if tp >= t:                                # beyond the walls' contact (or never)
                break
        if found and tp < t:
            t, kind, code = tp, ph.EV_PISTON, side
    assert math.isfinite(t) and t >= t0
    p = x0 + v * (t - t0)
    zb, zt = sf.piston_state(t, 0, geom)[0], sf.piston_state(t, 1, geom)[0]
    d, *n = sf.surface_distance(kind, code, *p, geom, zb, zt)
    assert d == pytest.approx(R, rel=1e-9)
    for s in np.linspace(t0, t, 41):                   # nothing touched earlier on the way
        q = x0 + v * (s - t0)
        za, zc = sf.piston_state(s, 0, geom)[0], sf.piston_state(s, 1, geom)[0]
        assert sf.clearance(*q, geom, za, zc) >= R * (1 - 1e-9)
    assert all(sf.surface_distance(k, c, *p, geom, zb, zt)[0] >= R * (1 - 1e-9)
               for k, c in _all_surfaces(geom))
    n = np.array(n)
    wall_v = [0.0, 0.0, sf.piston_state(t, code, geom)[1] if kind == ph.EV_PISTON else 0.0]
    assert np.dot(v - wall_v, n) > 0                   # approaching
    if kind != ph.EV_PISTON:
        np.testing.assert_array_equal(sf.wall_normal(*p, kind, code, geom), n)
    # a contact that ties with another surface (a grain touching two partitions where they
    # cross) has no single normal: the soft engine then pushes along both
    assume(sum(sf.surface_distance(k, c, *p, geom, zb, zt)[0] < R + 2e-6
               for k, c in _all_surfaces(geom)) == 1)
    acc = _soft_push(geom, p, t, n)
    np.testing.assert_allclose(acc, -1e-6 * n, rtol=1e-6, atol=1e-15)


def test_the_start_keeps_its_distance_from_every_surface():
    """Random starts in every layout: no grain centre nearer than R to any surface."""
    rng = np.random.default_rng(5)
    for cell in LAYOUTS.values():
        grains = edmd.Grains(n_grains=3000)
        from edmd.initial import random_positions
        pos = random_positions(cell, grains, rng)
        half = lay.piston_distance(cell.kernel_array()) / 2
        assert sf.clearances(pos, cell.kernel_array(), -half, half).min() >= grains.radius


def test_the_periodic_box_images_are_the_same_for_both_engines():
    """Two grains across the box's boundary: the event engine's contact time (minimum image)
    puts their centres 2R apart in the soft engine's minimum image."""
    from edmd.engines.soft import kernel as sk
    box = edmd.PeriodicBox(length=0.01)
    geom = box.kernel_array()
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(400):
        near = rng.random(3) * 4 * R                        # by a corner: images differ
        offset = rng.normal(size=3)
        offset *= rng.uniform(2.1, 4) * R / np.linalg.norm(offset)
        pos = np.mod([near, near + offset], box.length)
        vel = rng.normal(size=(2, 3))
        vel[1] -= 2 * offset / np.linalg.norm(offset)     # mostly approaching
        t = ph.pair_contact_time(pos, vel, np.zeros(2), 0, 1, geom, 2 * R, 0.0)
        if not math.isfinite(t):
            continue
        hits += 1
        p = pos + vel * t
        d = [sk._min_image(p[1, a] - p[0, a], box.length, True) for a in range(3)]   # via ph.min_image
        assert np.linalg.norm(d) == pytest.approx(2 * R, rel=1e-9)
    assert hits > 200
