"""The container's surfaces, each described once (numba-jittable, SI units).

A container is read from its kernel array (:mod:`edmd.layout`); each surface is named by a
pair (kind, code) of event kind and code:

- side walls, kind ``EV_WALL``: the planes x = 0 and x = Lx (codes 0 and 1), y = 0 and y = Ly
  (codes 2 and 3);
- slabs, the solid axis-aligned boxes of the partitions (code ``SLAB_CODE + i`` for slab i):
  kind ``EV_WALL`` when a grain meets one of their faces, ``EV_EDGE`` for an edge or a corner
  (a partition of zero thickness is a slab of zero extent along its normal: two faces and
  the two end edges);
- pistons, kind ``EV_PISTON``: the planes z = z_b(t) (code 0) and z = z_t(t) (code 1), which
  are the floor and the lid at rest in a box without pistons.

:func:`surface_distance` is the one description of where a surface is: the distance from a
point to it and the unit normal towards it (for a slab: to its nearest point). Everything else
follows from it or is tested against it: the soft engine's overlaps and normals, the event
engine's normals at a contact and its contact times (the first time that distance reaches R:
planes for faces, cylinders for edges and spheres for corners along a straight path, exact
roots or conservative searches along a curved one; the cross-test in
``tests/unit/test_surfaces.py`` holds them to it), the start's clearance and the drawings
(:func:`outline`). A periodic box has no surfaces.
"""
import math
from typing import NamedTuple

import numpy as np

from . import field as fd
from . import layout as lay
from ._jit import jit, jit_inline
from .physics import (
    EV_EDGE,
    EV_HORIZON,
    EV_NONE,
    EV_PISTON,
    EV_WALL,
    INF,
    sphere_contact_time,
)

#: A grain closer than this to a piston counts as touching it [m].
PISTON_TOLERANCE = 1e-12
#: Iterations of the piston root search before it yields a re-prediction ("horizon") event.
PISTON_MAX_ITERATIONS = 64
#: Overlap accepted when looking for the next wall ahead of a grain [m].
WALL_SLACK = 1e-12
#: Flight time, in TC times, between the micro-bounces of a grain the piston carries.
CARRY_FLIGHT = 0.8
#: Code of slab 0 (codes below it are the side walls).
SLAB_CODE = 4


# -- where the surfaces are -----------------------------------------------------------------------
@jit_inline
def _drive_phase(t, side, geom):
    """Phase [rad] of the bottom (side 0) or top (side 1) piston's sine at t [s]: the top one
    lags by the pistons' phase (0: the two in phase opposition)."""
    lag = lay.piston_phase(geom) if side == 1 else 0.0
    return lay.omega(geom) * (t % lay.period(geom)) - lag


@jit_inline
def piston_state(t, side, geom):
    """Position [m] and velocity [m/s] of the bottom (side 0) or top (side 1) piston at t [s]:
    ``z_mid -+ (L/2 - A sin(phase))``."""
    half, mid = 0.5 * lay.piston_distance(geom), lay.z_mid(geom)
    if t >= lay.drive_stop(geom) or lay.amplitude(geom) == 0.0:
        return (mid - half, 0.0) if side == 0 else (mid + half, 0.0)
    amp, w = lay.amplitude(geom), lay.omega(geom)
    phase = _drive_phase(t, side, geom)
    s = amp * math.sin(phase)
    c = amp * w * math.cos(phase)
    if side == 0:
        return mid - half + s, c
    return mid + half - s, -c


@jit_inline
def piston_acceleration_inward(t, side, geom):
    """Acceleration [m/s^2] of the bottom (side 0) or top (side 1) piston towards the cell's
    inside."""
    if t >= lay.drive_stop(geom):
        return 0.0
    w = lay.omega(geom)
    return -lay.amplitude(geom) * w * w * math.sin(_drive_phase(t, side, geom))


@jit
def wall_material(kind, code, geom, restitution, friction):
    """Restitution and friction of a grain's collision with surface (kind, code): a slab's
    own material where it has one, else the grain's wall ``restitution`` and ``friction``."""
    if kind == EV_PISTON or code < SLAB_CODE:
        return restitution, friction
    e, mu = lay.slab_restitution(geom, code - SLAB_CODE), lay.slab_friction(geom, code - SLAB_CODE)
    return (restitution if e < 0.0 else e), (friction if mu < 0.0 else mu)


@jit_inline
def piston_contact_speeds(t, side, geom, tc):
    """Velocity [m/s] of a piston at t [s] and the least speed [m/s] a grain leaves it with, the
    ``v_min`` of :func:`edmd.physics.collide_piston`: ``CARRY_FLIGHT a tc / 2`` while the
    piston accelerates into the cell at a, negative (no effect) otherwise. A grain that leaves
    at v_min comes back after ``2 v_min / a = CARRY_FLIGHT tc``: within the TC time, so a carried
    grain chatters elastically, as one that came to rest on the piston by itself does."""
    press = piston_acceleration_inward(t, side, geom)
    if fd.has_field(geom):                   # the field presses onto the bottom, off the top
        press -= fd.acceleration_z(t, geom) if side == 0 else -fd.acceleration_z(t, geom)
    return piston_state(t, side, geom)[1], 0.5 * CARRY_FLIGHT * press * tc


@jit_inline
def _clamped(u, h):
    """Offset [m] of a coordinate u from the centre of a slab of half-extent h from the slab:
    0 inside it."""
    if u > h:
        return u - h
    if u < -h:
        return u + h
    return 0.0


@jit_inline
def slab_offsets(x, y, z, geom, i):
    """Offsets (ox, oy, oz) [m] of the point (x, y, z) from the nearest point of slab i."""
    cx, cy, cz, hx, hy, hz = lay.slab(geom, i)
    return _clamped(x - cx, hx), _clamped(y - cy, hy), _clamped(z - cz, hz)


@jit
def surface_distance(kind, code, x, y, z, geom, z_bottom, z_top):
    """Distance [m] from the point (x, y, z) to surface (kind, code) and the unit normal from the
    point towards it, with the pistons at ``z_bottom`` and ``z_top`` [m].

    Side walls and pistons are planes: the distance is signed (negative beyond the wall) and the
    normal fixed. A slab is a solid box: the distance is to its nearest point (face, edge or
    corner), 0 on or in it, where the normal is undefined (returned as zero).
    Returns ``(d, nx, ny, nz)``.
    """
    if kind == EV_PISTON:
        if code == 0:
            return z - z_bottom, 0.0, 0.0, -1.0
        return z_top - z, 0.0, 0.0, 1.0
    if code < SLAB_CODE:                     # a side wall
        if code == 0:
            return x, -1.0, 0.0, 0.0
        if code == 1:
            return lay.size_x(geom) - x, 1.0, 0.0, 0.0
        if code == 2:
            return y, 0.0, -1.0, 0.0
        return lay.size_y(geom) - y, 0.0, 1.0, 0.0
    ox, oy, oz = slab_offsets(x, y, z, geom, code - SLAB_CODE)
    d = math.sqrt(ox * ox + oy * oy + oz * oz)
    if d == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    return d, -ox / d, -oy / d, -oz / d


@jit
def clearance(x, y, z, geom, z_bottom, z_top):
    """Distance [m] from the point (x, y, z) to the nearest surface (``inf`` in a box)."""
    if lay.is_box(geom):
        return INF
    best = min(surface_distance(EV_PISTON, 0, x, y, z, geom, z_bottom, z_top)[0],
               surface_distance(EV_PISTON, 1, x, y, z, geom, z_bottom, z_top)[0])
    for code in range(SLAB_CODE + lay.n_slabs(geom)):
        best = min(best, surface_distance(EV_WALL, code, x, y, z, geom, z_bottom, z_top)[0])
    return best


@jit
def clearances(pos, geom, z_bottom, z_top):
    """:func:`clearance` of every point of ``pos`` (n, 3) [m]."""
    out = np.empty(pos.shape[0])
    for i in range(pos.shape[0]):
        out[i] = clearance(pos[i, 0], pos[i, 1], pos[i, 2], geom, z_bottom, z_top)
    return out


class Surface(NamedTuple):
    """One surface as a drawing sees it: kind and code as in :func:`surface_distance`, its
    corners (5, 3) [m] (a closed rectangle) and whether it is a partition (a slab's face)."""
    kind: int
    code: int
    corners: np.ndarray
    partition: bool


def _rectangle(axis, at, lo, hi):
    """The closed rectangle (5, 3) [m] of the plane ``axis = at`` over [lo, hi] of the other
    two axes (lo, hi: 3-vectors, their ``axis`` entries ignored)."""
    b, c = (k for k in range(3) if k != axis)
    out = np.empty((5, 3))
    out[:, axis] = at
    for k, (u, v) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1), (0, 0))):
        out[k, b] = (lo, hi)[u][b]
        out[k, c] = (lo, hi)[v][c]
    return out


def outline(geom) -> list[Surface]:
    """The surfaces of a kernel array as rectangles for drawings, the pistons at their mean
    positions, then every slab face of positive area (one face for a zero thickness). A
    periodic box gives its six faces, with kind and code -1."""
    lx, ly, lz = lay.size_x(geom), lay.size_y(geom), lay.piston_distance(geom)
    box = bool(lay.is_box(geom))
    mid = lay.z_mid(geom)
    z0, z1 = (0.0, lz) if box else (mid - lz / 2, mid + lz / 2)
    lo, hi = np.array([0.0, 0.0, z0]), np.array([lx, ly, z1])
    out = [Surface(-1 if box else EV_PISTON, -1 if box else side, _rectangle(2, z, lo, hi), False)
           for side, z in enumerate((z0, z1))]
    for code, (axis, at) in enumerate(((0, 0.0), (0, lx), (1, 0.0), (1, ly))):
        out.append(Surface(-1 if box else EV_WALL, -1 if box else code, _rectangle(axis, at, lo, hi),
                           False))
    for i in range(0 if box else lay.n_slabs(geom)):
        cx, cy, cz, hx, hy, hz = lay.slab(geom, i)
        c, h = np.array([cx, cy, cz]), np.array([hx, hy, hz])
        for axis in range(3):
            if np.delete(h, axis).min() <= 0:
                continue                     # a face of no area
            for s in ((1.0,) if h[axis] == 0 else (-1.0, 1.0)):
                out.append(Surface(EV_WALL, SLAB_CODE + i,
                                   _rectangle(axis, c[axis] + s * h[axis], c - h, c + h), True))
    return out


# -- when a straight path meets them (the event engine) -------------------------------------------
@jit_inline
def closing_step(f, fp, m):
    """The step [s] of conservative advancement on a gap f [m] closing at rate fp [m/s] with
    |f''| <= m [m/s^2]: the first root of ``f + fp s - m s^2 / 2``, never past the gap's own
    first root."""
    return (fp + math.sqrt(fp * fp + 2.0 * m * max(f, 0.0))) / m


@jit_inline
def touch_step(f, fp, m):
    """Time [s] to the contact of a gap already within tolerance (f <= PISTON_TOLERANCE) and
    closing (fp < 0): the linear ``f / |fp|``, unless |f''| <= m could change the rate by more
    than itself on the way (a grain at the top of a micro-bounce, fp ~ 0, which the linear
    step would send far past the wall): then :func:`closing_step`."""
    s = max(f, 0.0) / -fp
    return s if m * s <= -fp else closing_step(f, fp, m)


@jit
def _piston_gap(t, z0, vz, t0, side, geom, radius):
    """Gap f(t) [m] between grain surface and piston and its rate f'(t) [m/s]."""
    zp, vp = piston_state(t, side, geom)
    z = z0 + vz * (t - t0)
    if side == 0:
        return z - radius - zp, vz - vp
    return zp - z - radius, vp - vz


@jit
def piston_contact_time(z0, vz, t0, side, t_from, horizon, geom, radius):
    """Next contact of a grain (lazy state z0, vz at t0) with a piston, not before ``t_from``.

    Conservative advancement on the gap f(t): since |f''| <= A omega^2, the parabola
    ``f + f' s - A omega^2 s^2 / 2`` bounds f from below, and its first positive root is a step
    that can never skip a root. At a contact f'(t) < 0 is required (approaching), so a grain
    that just left is never predicted to hit again "now". Once the drive has stopped the
    contact time is linear.

    Returns ``(t_event, t_progress, found)``: when found, ``t_event`` is the contact time;
    otherwise no contact exists before ``t_event`` (``inf`` if none ever), which lies beyond
    ``horizon`` or was reached after the iteration budget. ``t_progress`` is the last safe
    iterate, from which a later search may resume and follow exactly the same iterates.
    """
    sgn = 1.0 if side == 0 else -1.0         # direction from the piston into the cell
    if fd.has_field(geom):                   # a curved path: searched from the lazy state
        t, found = z_contact_in_field(z0, vz, t0, sgn, side, 0.0, radius, horizon, geom)
        return t, t0, found
    half = 0.5 * lay.piston_distance(geom)
    amp = lay.amplitude(geom)
    toward = -sgn * vz                       # speed of the grain towards this piston
    reach = half - amp                       # the piston never comes closer to 0 than this
    t = t_from
    # outside the piston's reach: the first possible contact is a linear crossing
    dist = sgn * (z0 - lay.z_mid(geom) + vz * (t - t0)) + reach - radius     # > 0: out of reach
    if dist > PISTON_TOLERANCE:
        if toward <= 0.0:
            return INF, t_from, False
        t = t + dist / toward
    a = amp * lay.omega(geom) ** 2
    for _ in range(PISTON_MAX_ITERATIONS):
        if t > horizon:
            return t, t, False
        if t >= lay.drive_stop(geom) or a == 0.0:
            # pistons at rest at +-L/2 (or +-L/2 -+ 0): linear contact
            zp, _vp = piston_state(t, side, geom)
            if toward <= 0.0:
                return INF, t, False
            gap = sgn * (z0 + vz * (t - t0) - zp) - radius
            return t + max(gap, 0.0) / toward, t, True
        f, fp = _piston_gap(t, z0, vz, t0, side, geom, radius)
        if f <= PISTON_TOLERANCE and fp < 0.0:
            return t + touch_step(f, fp, a), t, True
        s = closing_step(f, fp, a)
        tn = t + max(s, 1e-15 * lay.period(geom))
        if tn <= t:   # a step below the clock's resolution: the next float, so the search moves
            tn = np.nextafter(t, INF)
        if tn >= lay.drive_stop(geom) > t:
            tn = lay.drive_stop(geom)
        t = tn
    return t, t, False


@jit_inline
def _side_wall_hit(u, vu, length, radius):
    """Time [s] from now to the contact with the side wall ahead along one axis (planes u = 0
    and u = length) and the wall's index along it (0 or 1), or (inf, -1)."""
    if vu > 0.0:
        return max((length - radius - u) / vu, 0.0), 1
    if vu < 0.0:
        return max((0.0 + radius - u) / vu, 0.0), 0
    return INF, -1


@jit_inline
def _may_reach(p, v, geom, i, reach, within):
    """Whether a straight path (p, v at time 0) can come within ``reach`` [m] of slab i before
    ``within`` [s]: whether it enters the slab's box grown by ``reach`` on every side (which
    holds every point within reach of it) by then. A cheap bound that lets the search skip
    the slabs out of the way."""
    cx, cy, cz, hx, hy, hz = lay.slab(geom, i)
    enter, leave = 0.0, within
    for a in range(3):
        c, h, u, w = (cx, hx, p[0], v[0]) if a == 0 else ((cy, hy, p[1], v[1]) if a == 1
                                                           else (cz, hz, p[2], v[2]))
        lo, hi = c - h - reach, c + h + reach
        if w == 0.0:
            if u < lo or u > hi:
                return False
            continue
        t1, t2 = (lo - u) / w, (hi - u) / w
        enter = max(enter, min(t1, t2))
        leave = min(leave, max(t1, t2))
    return enter <= leave


@jit
def _slab_hit(p, v, t0, geom, i, radius):
    """Next contact along a straight path (p, v: position [m] and velocity [m/s] 3-tuples at
    t0 [s]) with slab i: its live faces (planes within their rectangles), edges (cylinders
    within their length) and corners (spheres). Returns (absolute time, kind) or (inf, -1)."""
    cx, cy, cz, hx, hy, hz = lay.slab(geom, i)
    c, h = (cx, cy, cz), (hx, hy, hz)
    faces, edges = lay.slab_faces(geom, i), lay.slab_edges(geom, i)
    best, kind = INF, EV_NONE
    for a in range(3):                       # faces: the one the grain moves towards
        va = v[a]
        if va == 0.0:
            continue
        step = 1.0 if va > 0.0 else -1.0
        if not faces & (1 << (2 * a + (0 if va > 0.0 else 1))):
            continue
        plane = c[a] - h[a] if va > 0.0 else c[a] + h[a]
        if step * (plane - p[a]) < radius - WALL_SLACK:
            continue                          # behind the grain's leading side
        dt = max((plane - step * radius - p[a]) / va, 0.0)
        on = True
        for b in range(3):
            if b != a and abs((p[b] - c[b]) + v[b] * dt) > h[b]:
                on = False
        if on and t0 + dt < best:
            best, kind = t0 + dt, EV_WALL
    for a in range(3):                       # edges along axis a
        b = 1 if a == 0 else 0
        e = 1 if a == 2 else 2
        for sb in range(2):
            for se in range(2):
                if not edges & (1 << (4 * a + 2 * sb + se)):
                    continue
                db = (p[b] - c[b]) - (h[b] if sb == 1 else -h[b])
                de = (p[e] - c[e]) - (h[e] if se == 1 else -h[e])
                dt = sphere_contact_time(db * db + de * de - radius * radius,
                                         db * v[b] + de * v[e], v[b] * v[b] + v[e] * v[e])
                if dt < INF and abs((p[a] - c[a]) + v[a] * dt) <= h[a] and t0 + dt < best:
                    best, kind = t0 + dt, EV_EDGE
    for k in range(8):                       # corners
        if not edges & (1 << (12 + k)):
            continue
        dx = (p[0] - cx) - (hx if k & 4 else -hx)
        dy = (p[1] - cy) - (hy if k & 2 else -hy)
        dz = (p[2] - cz) - (hz if k & 1 else -hz)
        dt = sphere_contact_time(dx * dx + dy * dy + dz * dz - radius * radius,
                                 dx * v[0] + dy * v[1] + dz * v[2],
                                 v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if t0 + dt < best:
            best, kind = t0 + dt, EV_EDGE
    return best, kind


@jit
def wall_contact_time(x, y, z, vx, vy, vz, t0, t_stop, geom, radius):
    """Next contact with a side wall or a slab (not the pistons) of a grain with lazy state
    (x, y, z, vx, vy, vz) at t0 [s].

    Returns (absolute time, event kind, code), named as in :func:`surface_distance`. Along a
    straight path the answer does not depend on ``t_stop``; in a field (:func:`_walls_in_field`)
    nothing after ``t_stop`` is looked for, and the kind may be ``EV_HORIZON``.
    """
    if lay.is_box(geom):
        return INF, EV_NONE, -1
    if fd.has_field(geom):
        return _walls_in_field(x, y, z, vx, vy, vz, t0, t_stop, geom, radius)
    dt, j = _side_wall_hit(x, vx, lay.size_x(geom), radius)
    best, kind, code = t0 + dt, EV_WALL, j
    dt, j = _side_wall_hit(y, vy, lay.size_y(geom), radius)
    if t0 + dt < best:
        best, kind, code = t0 + dt, EV_WALL, 2 + j
    p, v = (x, y, z), (vx, vy, vz)
    for i in range(lay.n_slabs(geom)):
        if not _may_reach(p, v, geom, i, radius + WALL_SLACK, (best - t0) * (1.0 + 1e-9)):
            continue
        t, k = _slab_hit(p, v, t0, geom, i, radius)
        if t < best:
            best, kind, code = t, k, SLAB_CODE + i
    return best, kind, code


# -- when a curved path meets them (a grain in a field) ---------------------------------------------
#: Iterations of a conservative search before it gives up with a re-prediction event.
SEARCH_MAX_ITERATIONS = 10_000


@jit_inline
def _exact_in_field(geom, i):
    """Whether the field's path meets slab i only at planes and lines normal to x or y (a
    partition of zero thickness from wall to wall, such as those of the presets): it is then
    met by exact roots (:func:`_thin_slab_in_field`); any other slab by a conservative search
    on its distance (:func:`_slab_in_field`)."""
    _cx, _cy, _cz, hx, hy, _hz = lay.slab(geom, i)
    faces, edges = lay.slab_faces(geom, i), lay.slab_edges(geom, i)
    thin_x = hx == 0.0 and faces == 0b11 and (edges & ~0b11110000) == 0
    thin_y = hy == 0.0 and faces == 0b1100 and (edges & ~0b1111) == 0
    return thin_x or thin_y


@jit
def _walls_in_field(x, y, z, vx, vy, vz, t0, t_stop, geom, radius):
    """:func:`wall_contact_time` along the curved path of a grain in the field.

    Side walls: along x and y the field is constant, so the contact with each plane is a root
    of a quadratic (:func:`edmd.field.approach_time`). Slabs: :func:`_thin_slab_in_field` or
    :func:`_slab_in_field`.
    """
    gx, gy, _gz = lay.gravity(geom)
    best, kind, code = INF, EV_NONE, -1
    for axis in range(2):
        u, vu = (x, vx) if axis == 0 else (y, vy)
        gu = gx if axis == 0 else gy
        length = lay.size_x(geom) if axis == 0 else lay.size_y(geom)
        for j in range(2):
            sig = 1.0 if j == 0 else -1.0
            du = u - (0.0 if j == 0 else length)
            t = t0 + fd.approach_time(sig * du - radius, sig * vu, sig * gu)
            if t < best and t <= t_stop:
                best, kind, code = t, EV_WALL, 2 * axis + j
    for i in range(lay.n_slabs(geom)):
        if _exact_in_field(geom, i):
            t, k = _thin_slab_in_field(x, y, z, vx, vy, vz, t0, min(best, t_stop), geom, i,
                                       radius)
        else:
            t, k = _slab_in_field(x, y, z, vx, vy, vz, t0, min(best, t_stop), geom, i, radius)
        if t < best and t <= t_stop:
            best, kind, code = t, k, SLAB_CODE + i if k != EV_HORIZON else -1
    return best, kind, code


@jit
def _thin_slab_in_field(x, y, z, vx, vy, vz, t0, t_stop, geom, i, radius):
    """Contact of a grain in the field with a partition of zero thickness from wall to wall
    (slab i, its plane normal to x or y): its face as a root of a quadratic, taken from the side
    the grain's centre is on, counted if the grain's height at that time is on it; a grain that
    passes the plane beyond the partition's end and that the field may bring back (``sigma g_u
    > 0``) gets an ``EV_HORIZON`` when its centre crosses the plane, where it is predicted again
    from the other side. Its end edges: :func:`_edge_in_field`. Returns (time, kind)."""
    cx, cy, cz, hx, hy, hz = lay.slab(geom, i)
    gx, gy, _gz = lay.gravity(geom)
    axis = 0 if hx == 0.0 and lay.slab_faces(geom, i) == 0b11 else 1
    u, vu, gu, c = (x, vx, gx, cx) if axis == 0 else (y, vy, gy, cy)
    w, vw, gw, cw, hw = (y, vy, gy, cy, hy) if axis == 0 else (x, vx, gx, cx, hx)
    best, kind = INF, EV_NONE
    du = u - c
    if du > WALL_SLACK or (du >= -WALL_SLACK and vu >= 0.0):
        sig = 1.0
    else:
        sig = -1.0
    t = t0 + fd.approach_time(sig * du - radius, sig * vu, sig * gu)
    if t < best and t <= t_stop:
        s = t - t0
        if abs(fd.z_at(z, vz, t0, t, geom)[0] - cz) <= hz and \
                abs(w + vw * s + 0.5 * gw * s * s - cw) <= hw:
            best, kind = t, EV_WALL
        elif sig * gu > 0.0:
            t = t0 + fd.approach_time(sig * du, sig * vu, sig * gu)
            if t < best and t <= t_stop:
                best, kind = t, EV_HORIZON
    edges = lay.slab_edges(geom, i)
    for top in range(2):
        if not edges & (1 << ((6 if axis == 0 else 2) + top)):
            continue
        ze = cz + hz if top == 1 else cz - hz
        t, found = _edge_in_field(u - c, vu, gu, z - ze, vz, t0, min(best, t_stop), geom, radius)
        if t < best and t <= t_stop:
            best = t
            kind = EV_EDGE if found else EV_HORIZON
    return best, kind


@jit_inline
def _curved_step(t, f, fp, v, amax, sa, radius, geom):
    """One step of the conservative searches on f = d - R along a curved path (the gap f [m],
    its rate fp [m/s] and the speed v [m/s] at t [s]; amax [m/s^2] bounds the field, sa =
    sqrt(amax R)): ``(contact time, True)`` when the grain touches and approaches, else
    ``(next time, False)``, a step that never passes a contact (:func:`_edge_in_field`)."""
    big = 2.0 * v + sa
    m = amax + big * big / radius
    if f <= PISTON_TOLERANCE and fp < 0.0:
        return t + touch_step(f, fp, m), True
    step = closing_step(f, fp, m)
    tn = t + max(min(step, (v + sa) / amax), 1e-15 * lay.period(geom))
    return (tn if tn > t else np.nextafter(t, INF)), False


@jit
def _edge_in_field(du, vu, gu, dz, vz, t0, t_stop, geom, radius):
    """Contact of a grain in the field with an edge (the line at offsets du, dz [m] from the
    grain's lazy centre at t0, in the plane of the partition's normal and z).

    Conservative advancement on f = d - R: while d >= R, ``|f''| <= a + |v|^2 / R``, and over a
    step no longer than ``(v + sqrt(a R)) / a`` the speed stays below ``2 v + sqrt(a R)``, so
    the first root of the parabola ``f + f' s - M s^2 / 2`` never passes a contact. Returns
    ``(t, found)``; not found with ``t <= t_stop``: the search stopped there after
    :data:`SEARCH_MAX_ITERATIONS` (predict again from t).
    """
    az = fd.bound_z(geom)
    amax = math.sqrt(gu * gu + az * az)
    sa = math.sqrt(amax * radius)
    f0 = math.sqrt(du * du + dz * dz) - radius
    v0 = math.sqrt(vu * vu + vz * vz)
    h = t_stop - t0
    if f0 > (v0 + 0.5 * amax * h) * h:          # out of reach before t_stop
        return INF, False
    t = t0
    for _ in range(SEARCH_MAX_ITERATIONS):
        if t > t_stop:
            return t, False
        s = t - t0
        pu, wu = du + vu * s + 0.5 * gu * s * s, vu + gu * s
        pz, wz = fd.z_at(dz, vz, t0, t, geom)
        d = math.sqrt(pu * pu + pz * pz)
        f = d - radius
        fp = (pu * wu + pz * wz) / d
        v = math.sqrt(wu * wu + wz * wz)
        t, touching = _curved_step(t, f, fp, v, amax, sa, radius, geom)
        if touching:
            return t, True
    return t, False


@jit
def _slab_in_field(x, y, z, vx, vy, vz, t0, t_stop, geom, i, radius):
    """Contact of a grain in the field with slab i (any shape): conservative advancement on
    f = d - R, d the distance to the slab. The distance to a convex body has a gradient of
    norm 1 and a curvature of at most 1/d, so while d >= R ``|f''| <= a + |v|^2 / R``, the
    bound of :func:`_edge_in_field`, whose steps this search takes. Returns (time, kind):
    ``EV_WALL`` at a face, ``EV_EDGE`` at an edge or corner, ``EV_HORIZON`` where the search
    stopped after :data:`SEARCH_MAX_ITERATIONS`, or (inf, -1) when out of reach before
    ``t_stop``."""
    gx, gy, _gz = lay.gravity(geom)
    az = fd.bound_z(geom)
    amax = math.sqrt(gx * gx + gy * gy + az * az)
    sa = math.sqrt(amax * radius)
    ox, oy, oz = slab_offsets(x, y, z, geom, i)
    f0 = math.sqrt(ox * ox + oy * oy + oz * oz) - radius
    v0 = math.sqrt(vx * vx + vy * vy + vz * vz)
    h = t_stop - t0
    if f0 > (v0 + 0.5 * amax * h) * h:          # out of reach before t_stop
        return INF, EV_NONE
    t = t0
    for _ in range(SEARCH_MAX_ITERATIONS):
        if t > t_stop:
            return t, EV_NONE
        s = t - t0
        px, wx = x + vx * s + 0.5 * gx * s * s, vx + gx * s
        py, wy = y + vy * s + 0.5 * gy * s * s, vy + gy * s
        pz, wz = fd.z_at(z, vz, t0, t, geom)
        ox, oy, oz = slab_offsets(px, py, pz, geom, i)
        d = math.sqrt(ox * ox + oy * oy + oz * oz)
        f = d - radius
        fp = (ox * wx + oy * wy + oz * wz) / d
        v = math.sqrt(wx * wx + wy * wy + wz * wz)
        t, touching = _curved_step(t, f, fp, v, amax, sa, radius, geom)
        if touching:
            return t, EV_WALL if (ox != 0.0) + (oy != 0.0) + (oz != 0.0) == 1 else EV_EDGE
    return t, EV_HORIZON


@jit
def z_contact_in_field(z0, vz, t0, sgn, side, level, offset, t_stop, geom):
    """First time after t0 [s] at which the gap ``f = sgn (z - z_p) - offset`` [m] of a grain in
    the field (lazy z0, vz at t0) closes while closing: z_p is piston ``side``'s position, or the
    fixed ``level`` [m] when side = -1 (a cell face, with offset 0).

    With the plane at rest and no shaking the gap is a quadratic (exact root); otherwise
    conservative advancement with ``|f''| <= A_p omega^2 + |g_z| + A omega^2``, which never
    passes a root. Returns ``(t, found)``; not found with ``t <= t_stop``: the search stopped
    there after :data:`SEARCH_MAX_ITERATIONS` (predict again from t).
    """
    w = lay.omega(geom)
    moving = side >= 0 and lay.amplitude(geom) > 0.0
    m = fd.bound_z(geom) + (lay.amplitude(geom) * w * w if moving else 0.0)
    t = t0
    for _ in range(SEARCH_MAX_ITERATIONS):
        if t > t_stop:
            return t, False
        z, v = fd.z_at(z0, vz, t0, t, geom)
        zp, vp = piston_state(t, side, geom) if side >= 0 else (level, 0.0)
        f, fp = sgn * (z - zp) - offset, sgn * (v - vp)
        if lay.shaking(geom) == 0.0 and (not moving or t >= lay.drive_stop(geom)):
            t = t + fd.approach_time(f, fp, sgn * lay.gravity(geom)[2])
            return t, t <= t_stop
        if f <= PISTON_TOLERANCE and fp < 0.0:
            return t + touch_step(f, fp, m), True
        s = closing_step(f, fp, m)
        tn = t + max(s, 1e-15 * lay.period(geom))
        if moving and tn >= lay.drive_stop(geom) > t:
            tn = lay.drive_stop(geom)
        t = tn if tn > t else np.nextafter(t, INF)
    return t, False


@jit_inline
def wall_leave_speed(nx, ny, nz, t, geom, tc):
    """The least speed [m/s] a grain leaves a wall or edge with (normal n from the grain) at t
    [s]: ``CARRY_FLIGHT a tc / 2`` with a the acceleration with which the field presses the
    grain onto it (the rule of :func:`piston_contact_speeds`), negative when it pulls away."""
    gx, gy, _gz = lay.gravity(geom)
    press = gx * nx + gy * ny + fd.acceleration_z(t, geom) * nz
    return 0.5 * CARRY_FLIGHT * press * tc


@jit
def wall_normal(x, y, z, kind, code, geom):
    """Unit normal from a grain at (x, y, z) towards the wall or edge ``code`` it touches."""
    _d, nx, ny, nz = surface_distance(kind, code, x, y, z, geom, 0.0, 0.0)
    return nx, ny, nz
