"""The soft-sphere integrator (velocity Verlet, spring-dashpot contacts), compiled with numba.

The paper's Eqs. (1)-(3): a Hooke repulsion ``k_n delta``, a viscous normal damping
``gamma_n d(delta)/dt`` and a regularised Coulomb tangential force ``-k_t v_t`` bounded by
``mu F_n``, for grain-grain and grain-wall contacts (walls, partition faces and their end
edges, pistons: the geometry of :mod:`edmd.physics`, read from the container's kernel array),
and the uniform field of :mod:`edmd.field` (gravity, a shaken box's frame).

Integration scheme (per step of length h)::

    x(t+h)  = x + v h + a h^2 / 2
    v*      = v + a h                       (predictor, only for the velocity-dependent forces)
    a(t+h)  = F(x(t+h), v*, w*, t+h) / m
    v(t+h)  = v + (a + a(t+h)) h / 2        (and the same for the spins)

The predictor is second-order accurate, so the damping and the tangential force see the
velocity at t+h up to O(h^2) and the scheme keeps the global O(h^2) error of velocity Verlet.

Neighbours: a Verlet list of pairs closer than ``2R + skin`` (R the largest radius), built from
cell lists (cells at least ``2R + skin`` wide, covering the largest extent of the container, O(N) per build) and
rebuilt whenever a grain has moved more than ``skin / 2`` since the last build, so that no
pair can reach contact unlisted. ``skin = 0`` rebuilds at every step (plain cell lists).

Kernels take arrays and scalars only and write into preallocated outputs. Grains carry their
own radius, mass, moment of inertia and species (:data:`GrainProps`); the contact laws of
each species against the walls and of each pair of species are rows of the float parameter
array.
"""
import math
from collections import namedtuple

import numpy as np
from numba import prange

from ... import field as fd
from ... import layout as lay
from ... import physics as ph
from ... import surfaces as sf
from ..._jit import jit, jit_inline, jit_parallel
from .. import cells

#: :func:`edmd.surfaces.surface_distance` inlined: a call would count references to the
#: container's array, one count that every thread of the grain loop would write.
_surface_distance = jit_inline(sf.surface_distance.py_func)

#: Each grain's radius [m], mass [kg], moment of inertia [kg m^2] (float arrays) and species (int).
GrainProps = namedtuple("GrainProps", "radius mass inertia species")

# the float parameter array: a header (one stiffness for every contact, the Verlet skin, the
# largest radius, whether any contact has friction, the number of species, 1 where friction
# is bounded by mu |F_n| instead of mu max(F_n, 0)), then a row of
# SW_SIZE numbers for each species against the walls, then a row of SPP_SIZE numbers for each
# ordered pair of species, then a row of SSL_SIZE numbers for each slab and species (the
# slab's material, or copies of the species' wall row)
S_KN, S_SKIN, S_RADIUS, S_ROT, S_SPECIES, S_ABS_CAP, S_HEAD = range(7)
SW_GAMMA, SW_MU, SW_KT, SW_SIZE = range(4)
SPP_GAMMA, SPP_MU, SPP_KT, SPP_SIZE = range(4)
SSL_GAMMA, SSL_MU, SSL_SIZE = range(3)
# indices of the counters array
(SC_STEPS, SC_PAIR, SC_WALL, SC_EDGE, SC_PISTON, SC_REBUILDS, SC_SIZE) = range(7)
# exit status of advance()
STATUS_OK, STATUS_OVERFLOW = 0, 1


@jit_inline
def wall_row(params, s):
    """Index in ``params`` of species s's row (walls)."""
    return S_HEAD + s * SW_SIZE


@jit_inline
def pair_row(params, a, b):
    """Index in ``params`` of the row of the ordered species pair (a, b)."""
    ns = int(params[S_SPECIES])
    return S_HEAD + ns * SW_SIZE + (a * ns + b) * SPP_SIZE


@jit_inline
def slab_row(params, k, s):
    """Index in ``params`` of the row of slab k against species s."""
    ns = int(params[S_SPECIES])
    return S_HEAD + ns * SW_SIZE + ns * ns * SPP_SIZE + (k * ns + s) * SSL_SIZE


# -- cells and the Verlet list -------------------------------------------------------------------
@jit_inline
def _min_image(dx, box, periodic):
    """:func:`edmd.physics.min_image` in a periodic box, dx itself otherwise."""
    if periodic:
        return ph.min_image(dx, box, 1.0 / box)
    return dx


@jit
def build_pairs(pos, ncell, cell_size, origin, periodic, box, reach, head, nxt, gcell,
                pair_i, pair_j, inc_start, inc_pair):
    """All pairs (i < j) closer than ``reach`` [m] into ``pair_i``, ``pair_j``, and each
    grain's pairs in ascending order (its incidence list: ``inc_pair[inc_start[g]:
    inc_start[g + 1]]``, ``inc_pair`` twice as long as ``pair_i``).

    Returns the number of pairs, or -1 when the arrays are too small. ``head`` must be all -1
    on entry and is left all -1 (only the cells in use are touched: O(N)).
    """
    n = pos.shape[0]
    for g in range(n):
        cx = cells.coordinate(pos[g, 0], origin[0], cell_size[0], ncell[0],
                              periodic) % ncell[0]
        cy = cells.coordinate(pos[g, 1], origin[1], cell_size[1], ncell[1],
                              periodic) % ncell[1]
        cz = cells.coordinate(pos[g, 2], origin[2], cell_size[2], ncell[2],
                              periodic) % ncell[2]
        gcell[g, 0], gcell[g, 1], gcell[g, 2] = cx, cy, cz
        idx = (cz * ncell[1] + cy) * ncell[0] + cx
        nxt[g] = head[idx]
        head[idx] = g
    # offsets: in a periodic direction with fewer than 3 cells, visit each cell once
    lo_off = np.empty(3, np.int64)
    hi_off = np.empty(3, np.int64)
    for d in range(3):
        if periodic and ncell[d] == 1:
            lo_off[d], hi_off[d] = 0, 0
        elif periodic and ncell[d] == 2:
            lo_off[d], hi_off[d] = 0, 1
        else:
            lo_off[d], hi_off[d] = -1, 1
    r2 = reach * reach
    m = 0
    overflow = False
    cap = pair_i.shape[0]
    for g in range(n):
        for oz in range(lo_off[2], hi_off[2] + 1):
            cz = gcell[g, 2] + oz
            if periodic:
                cz = cz % ncell[2]
            elif cz < 0 or cz >= ncell[2]:
                continue
            for oy in range(lo_off[1], hi_off[1] + 1):
                cy = gcell[g, 1] + oy
                if periodic:
                    cy = cy % ncell[1]
                elif cy < 0 or cy >= ncell[1]:
                    continue
                for ox in range(lo_off[0], hi_off[0] + 1):
                    cx = gcell[g, 0] + ox
                    if periodic:
                        cx = cx % ncell[0]
                    elif cx < 0 or cx >= ncell[0]:
                        continue
                    k = head[(cz * ncell[1] + cy) * ncell[0] + cx]
                    while k >= 0:
                        if k > g:
                            dx = _min_image(pos[k, 0] - pos[g, 0], box, periodic)
                            dy = _min_image(pos[k, 1] - pos[g, 1], box, periodic)
                            dz = _min_image(pos[k, 2] - pos[g, 2], box, periodic)
                            if dx * dx + dy * dy + dz * dz < r2:
                                if m < cap:
                                    pair_i[m] = g
                                    pair_j[m] = k
                                else:
                                    overflow = True
                                m += 1
                        k = nxt[k]
    for g in range(n):
        head[(gcell[g, 2] * ncell[1] + gcell[g, 1]) * ncell[0] + gcell[g, 0]] = -1
    if overflow:
        return -1
    # incidence lists, each in ascending pair order (nxt, free again, counts the places)
    for g in range(n + 1):
        inc_start[g] = 0
    for q in range(m):
        inc_start[pair_i[q] + 1] += 1
        inc_start[pair_j[q] + 1] += 1
    for g in range(n):
        inc_start[g + 1] += inc_start[g]
        nxt[g] = inc_start[g]
    for q in range(m):
        a, b = pair_i[q], pair_j[q]
        inc_pair[nxt[a]] = q
        nxt[a] += 1
        inc_pair[nxt[b]] = q
        nxt[b] += 1
    return m


# -- contact forces -------------------------------------------------------------------------------
@jit
def _tangential(gx, gy, gz, nx, ny, nz, fn, kt, mu, absolute):
    """Tangential force (on the body whose contact point moves with g) and its magnitude law.

    ``F_t = -k_t g_t``, bounded by ``mu max(F_n, 0)`` (an attractive dashpot tail transmits no
    friction), or with ``absolute`` by ``mu |F_n|`` (LAMMPS' granular bound); g_t is the part
    of g normal to n.
    """
    gn = gx * nx + gy * ny + gz * nz
    tx, ty, tz = gx - gn * nx, gy - gn * ny, gz - gn * nz
    gt = math.sqrt(tx * tx + ty * ty + tz * tz)
    if gt == 0.0:
        return 0.0, 0.0, 0.0
    cap = mu * (abs(fn) if absolute else max(fn, 0.0))
    c = kt
    if kt * gt > cap:
        c = cap / gt
    return -c * tx, -c * ty, -c * tz


@jit
def _wall_force(nx, ny, nz, overlap, ux, uy, uz, wx, wy, wz, kn, gam, kt, mu, radius, rot, absolute):
    """Force and torque of a wall touched with ``overlap`` > 0 [m]; n points from grain to wall.

    (ux, uy, uz) is the grain's velocity relative to the wall, (wx, wy, wz) its spin; ``rot``
    whether it has friction, ``absolute`` its bound (:func:`_tangential`). Returns
    (F_x, F_y, F_z, T_x, T_y, T_z) [N, N m]. Scalars only (no array arguments in the hot loop).
    """
    vn = ux * nx + uy * ny + uz * nz                      # approach speed = d(overlap)/dt
    fn = kn * overlap + gam * vn
    fx, fy, fz = -fn * nx, -fn * ny, -fn * nz
    qx = qy = qz = 0.0
    if rot:
        gx = ux + radius * (wy * nz - wz * ny)
        gy = uy + radius * (wz * nx - wx * nz)
        gz = uz + radius * (wx * ny - wy * nx)
        tx, ty, tz = _tangential(gx, gy, gz, nx, ny, nz, fn, kt, mu, absolute)
        fx += tx
        fy += ty
        fz += tz
        qx = radius * (ny * tz - nz * ty)                  # torque R n x F_t
        qy = radius * (nz * tx - nx * tz)
        qz = radius * (nx * ty - ny * tx)
    return fx, fy, fz, qx, qy, qz


@jit_inline
def _wall_force_on(i, pistons, pos, pos_old, vel, omega, geom, params, props, count):
    """Force and torque [N, N m] of the side walls, the slabs (faces, edges and corners) and
    the pistons on grain i, and the contacts that began this step (walls, edges, pistons).

    ``pistons`` holds (z, v_z) of the bottom and top pistons at the force time and their
    positions at the previous step's time: (z0, v0, z1, v1, z0_old, z1_old). Overlaps and
    normals are those of :func:`edmd.surfaces.surface_distance`; a slab contact whose normal
    has more than one non-zero component is an edge (or corner) contact.
    """
    radius = props.radius[i]
    r = wall_row(params, props.species[i])
    kn, gam = params[S_KN], params[r + SW_GAMMA]
    kt, mu_walls = params[r + SW_KT], params[r + SW_MU]
    lx, ly = lay.size_x(geom), lay.size_y(geom)
    n_slabs = lay.n_slabs(geom)
    zb, zt, zb_old, zt_old = pistons[0], pistons[2], pistons[4], pistons[5]
    fx = fy = fz = qx = qy = qz = 0.0
    n_wall = n_edge = n_piston = 0        # contacts that began this step
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    # fast exit: most grains touch nothing
    near = (x < radius or lx - x < radius or y < radius or ly - y < radius or z - zb < radius
            or zt - z < radius)
    r2 = radius * radius
    for k in range(n_slabs):
        if not near:
            ox, oy, oz = sf.slab_offsets(x, y, z, geom, k)
            near = ox * ox + oy * oy + oz * oz < r2
    if not near:
        return fx, fy, fz, qx, qy, qz, n_wall, n_edge, n_piston
    vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
    wx, wy, wz = omega[i, 0], omega[i, 1], omega[i, 2]
    # the 4 side walls, the slabs, the 2 pistons
    for f in range(4 + n_slabs + 2):
        kind, code, counter, wall_vz = ph.EV_WALL, f, 0, 0.0
        if f >= 4 + n_slabs:
            kind, code, counter = ph.EV_PISTON, f - 4 - n_slabs, 2
            wall_vz = pistons[1] if code == 0 else pistons[3]
        d, nx, ny, nz = _surface_distance(kind, code, x, y, z, geom, zb, zt)
        overlap = radius - d
        if overlap <= 0.0 or (nx == 0.0 and ny == 0.0 and nz == 0.0):
            continue                     # apart, or the centre on a slab: no normal
        g_f, mu = gam, mu_walls
        if kind == ph.EV_WALL and code >= sf.SLAB_CODE:
            q = slab_row(params, code - sf.SLAB_CODE, props.species[i])
            g_f, mu = params[q + SSL_GAMMA], params[q + SSL_MU]
            if (nx != 0.0) + (ny != 0.0) + (nz != 0.0) > 1:
                counter = 1
        ax, ay, az, bx, by, bz = _wall_force(nx, ny, nz, overlap, vx, vy, vz - wall_vz,
                                             wx, wy, wz, kn, g_f, kt, mu, radius, mu > 0.0,
                                             params[S_ABS_CAP] != 0.0)
        fx += ax
        fy += ay
        fz += az
        qx += bx
        qy += by
        qz += bz
        if count:   # a contact that started this step
            d_old = _surface_distance(kind, code, pos_old[i, 0], pos_old[i, 1],
                                        pos_old[i, 2], geom, zb_old, zt_old)[0]
            if d_old >= radius:
                n_wall += counter == 0
                n_edge += counter == 1
                n_piston += counter == 2
    return fx, fy, fz, qx, qy, qz, n_wall, n_edge, n_piston


@jit_inline
def _pair_force(i, j, pos, vel, omega, params, props, box, periodic):
    """(touching, force on i [N] (minus that on j), torques on i and on j [N m]) of the pair
    (i, j); zeros when they are apart."""
    r = pair_row(params, props.species[i], props.species[j])
    kn, gam = params[S_KN], params[r + SPP_GAMMA]
    kt, mu = params[r + SPP_KT], params[r + SPP_MU]
    ri, rj = props.radius[i], props.radius[j]
    sigma = ri + rj
    dx = _min_image(pos[j, 0] - pos[i, 0], box, periodic)
    dy = _min_image(pos[j, 1] - pos[i, 1], box, periodic)
    dz = _min_image(pos[j, 2] - pos[i, 2], box, periodic)
    r2 = dx * dx + dy * dy + dz * dz
    if r2 >= sigma * sigma:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d = math.sqrt(r2)
    nx, ny, nz = dx / d, dy / d, dz / d              # from i to j
    delta = sigma - d
    rvx = vel[i, 0] - vel[j, 0]
    rvy = vel[i, 1] - vel[j, 1]
    rvz = vel[i, 2] - vel[j, 2]
    vn = rvx * nx + rvy * ny + rvz * nz               # approach speed = d(delta)/dt
    fn = kn * delta + gam * vn
    fx, fy, fz = -fn * nx, -fn * ny, -fn * nz         # force on i
    qx = qy = qz = 0.0
    ux = uy = uz = 0.0
    if mu > 0.0:
        # contact points' relative velocity v_i - v_j + (R_i w_i + R_j w_j) x n
        c = rj / ri
        wx = omega[i, 0] + c * omega[j, 0]
        wy = omega[i, 1] + c * omega[j, 1]
        wz = omega[i, 2] + c * omega[j, 2]
        gx = rvx + ri * (wy * nz - wz * ny)
        gy = rvy + ri * (wz * nx - wx * nz)
        gz = rvz + ri * (wx * ny - wy * nx)
        tx, ty, tz = _tangential(gx, gy, gz, nx, ny, nz, fn, kt, mu, params[S_ABS_CAP] != 0.0)
        fx += tx
        fy += ty
        fz += tz
        cx, cy, cz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        qx, qy, qz = ri * cx, ri * cy, ri * cz        # torques R n x F_t(on i), same sense on j
        ux, uy, uz = rj * cx, rj * cy, rj * cz
    return True, fx, fy, fz, qx, qy, qz, ux, uy, uz


@jit_parallel
def _pair_forces(pos, pos_old, vel, omega, params, props, geom, periodic, pair_i, pair_j,
                 n_pairs, count, pair_force, touching):
    """Each listed pair's contact, in parallel over the pairs: ``touching[p]`` and, if so,
    ``pair_force[p]`` = (F on i [N], torque on i, torque on j [N m]); with ``count``, the
    number of contacts begun since ``pos_old``. Each grain adds its pairs up later, in its
    incidence list's order (:func:`_grain_acceleration`): the sums are the serial loop's,
    whatever the number of threads."""
    radius = props.radius
    box = lay.size_x(geom)
    begun = 0
    for p in prange(n_pairs):
        i, j = pair_i[p], pair_j[p]
        touch, fx, fy, fz, qx, qy, qz, ux, uy, uz = _pair_force(
            i, j, pos, vel, omega, params, props, box, periodic)
        touching[p] = touch
        if not touch:
            continue
        f = pair_force[p]
        f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8] = fx, fy, fz, qx, qy, qz, ux, uy, uz
        if count:
            ox = _min_image(pos_old[j, 0] - pos_old[i, 0], box, periodic)
            oy = _min_image(pos_old[j, 1] - pos_old[i, 1], box, periodic)
            oz = _min_image(pos_old[j, 2] - pos_old[i, 2], box, periodic)
            sigma = radius[i] + radius[j]
            if ox * ox + oy * oy + oz * oz >= sigma * sigma:
                begun += 1
    return begun


@jit_inline
def _surroundings(t, t_old, geom):
    """What acts on every grain at time t [s] besides its neighbours: the pistons' (z, v_z)
    at t and z at the previous step's t_old (see :func:`_wall_force_on`), and the field."""
    pistons = np.zeros(6)
    if not lay.is_box(geom):
        pistons[0], pistons[1] = sf.piston_state(t, 0, geom)
        pistons[2], pistons[3] = sf.piston_state(t, 1, geom)
        pistons[4] = sf.piston_state(t_old, 0, geom)[0]
        pistons[5] = sf.piston_state(t_old, 1, geom)[0]
    gx, gy, _gz = lay.gravity(geom)
    return pistons, gx, gy, fd.acceleration_z(t, geom)


@jit_inline
def _grain_acceleration(i, pistons, gx, gy, gz, pos, pos_old, vel, omega, acc, alpha, geom,
                        params, props, count, pair_i, inc_start, inc_pair, pair_force, touching):
    """Grain i's acceleration and angular acceleration into ``acc[i]``, ``alpha[i]``: its
    touching pairs added in ascending order, then the walls' forces and the field; returns
    the wall, edge and piston contacts begun this step."""
    m, inertia = props.mass[i], props.inertia[i]
    rot = params[S_ROT] > 0.0
    ax = ay = az = wx = wy = wz = 0.0
    for k in range(inc_start[i], inc_start[i + 1]):
        p = inc_pair[k]
        if not touching[p]:
            continue
        f = pair_force[p]
        if pair_i[p] == i:
            ax += f[0] / m
            ay += f[1] / m
            az += f[2] / m
            if rot:
                wx += f[3] / inertia
                wy += f[4] / inertia
                wz += f[5] / inertia
        else:
            ax -= f[0] / m
            ay -= f[1] / m
            az -= f[2] / m
            if rot:
                wx += f[6] / inertia
                wy += f[7] / inertia
                wz += f[8] / inertia
    acc[i, 0], acc[i, 1], acc[i, 2] = ax, ay, az
    alpha[i, 0], alpha[i, 1], alpha[i, 2] = wx, wy, wz
    nw = ne = npi = 0
    if not lay.is_box(geom):
        fx, fy, fz, qx, qy, qz, nw, ne, npi = _wall_force_on(i, pistons, pos, pos_old, vel,
                                                             omega, geom, params, props, count)
        acc[i, 0] += fx / m
        acc[i, 1] += fy / m
        acc[i, 2] += fz / m
        if rot:
            alpha[i, 0] += qx / inertia
            alpha[i, 1] += qy / inertia
            alpha[i, 2] += qz / inertia
    if fd.has_field(geom):
        acc[i, 0] += gx
        acc[i, 1] += gy
        acc[i, 2] += gz
    return nw, ne, npi


@jit_parallel
def forces(t, t_old, pos, pos_old, vel, omega, acc, alpha, geom, params, props, periodic,
           pair_i, pair_j, n_pairs, counters, count, inc_start, inc_pair, pair_force, touching):
    """Accelerations ``acc`` and angular accelerations ``alpha`` at time t [s].

    ``vel``, ``omega`` are the (predicted) velocities at t. With ``count``, contacts that have
    begun since the positions ``pos_old`` at ``t_old`` are counted. No two threads write the
    same number, and the result is the serial loop's to the last bit on any number of threads.
    """
    counters[SC_PAIR] += _pair_forces(pos, pos_old, vel, omega, params, props, geom, periodic,
                                      pair_i, pair_j, n_pairs, count, pair_force, touching)
    pistons, gx, gy, gz = _surroundings(t, t_old, geom)
    walls = edges = piston_contacts = 0
    for i in prange(pos.shape[0]):
        nw, ne, npi = _grain_acceleration(i, pistons, gx, gy, gz, pos, pos_old, vel, omega, acc,
                                          alpha, geom, params, props, count, pair_i, inc_start,
                                          inc_pair, pair_force, touching)
        walls += nw
        edges += ne
        piston_contacts += npi
    counters[SC_WALL] += walls
    counters[SC_EDGE] += edges
    counters[SC_PISTON] += piston_contacts


# -- the integrator -------------------------------------------------------------------------------
@jit_inline
def _drift(i, h, pos, vel, omega, acc, alpha, pos_old, vpred, wpred, pos_build, box, periodic,
           rot, lim2):
    """Grain i's position a step h [s] on, and its predicted velocities; 1 if it has moved
    more than half the skin (``lim2`` is its square) since the last build of the list."""
    hh = 0.5 * h * h
    for d in range(3):
        x = pos[i, d]
        pos_old[i, d] = x
        x += vel[i, d] * h + acc[i, d] * hh
        if periodic:
            if x >= box:
                x -= box
            elif x < 0.0:
                x += box
        pos[i, d] = x
        vpred[i, d] = vel[i, d] + acc[i, d] * h
        if rot:
            wpred[i, d] = omega[i, d] + alpha[i, d] * h
    ex = _min_image(pos[i, 0] - pos_build[i, 0], box, periodic)
    ey = _min_image(pos[i, 1] - pos_build[i, 1], box, periodic)
    ez = _min_image(pos[i, 2] - pos_build[i, 2], box, periodic)
    return 1 if ex * ex + ey * ey + ez * ez >= lim2 else 0


@jit_parallel
def advance(t_start, h, s_begin, s_end, pos, vel, omega, acc, alpha, acc_new, alpha_new,
            pos_old, vpred, wpred, pos_build, geom, params, props, ncell, cell_size, origin,
            periodic, head, nxt, gcell, pair_i, pair_j, n_pairs, counters, inc_start, inc_pair,
            pair_force, touching):
    """Velocity-Verlet steps s_begin..s_end-1 of length h [s]; step s ends at t_start + (s+1) h.

    ``n_pairs[0]`` is the current length of the Verlet list (-1: rebuild at the next step).
    Returns (status, next step): STATUS_OVERFLOW when the pair arrays are too small (grow them
    and call again from the returned step, which has not been taken).

    Two parallel loops a step (starting one with these arrays costs about 3 us): the pairs, then one
    pass over the grains that adds up each grain's force, kicks it and drifts it into the
    next step.
    """
    n = pos.shape[0]
    radius = params[S_RADIUS]
    skin = params[S_SKIN]
    reach = 2.0 * radius + skin
    lim2 = 0.25 * skin * skin
    rot = params[S_ROT] > 0.0
    box = lay.size_x(geom)
    moved = 0                         # grains beyond half the skin since the last build
    for i in prange(n):
        moved += _drift(i, h, pos, vel, omega, acc, alpha, pos_old, vpred, wpred, pos_build,
                        box, periodic, rot, lim2)
    for s in range(s_begin, s_end):
        t_old = t_start + s * h
        t = t_start + (s + 1) * h
        if n_pairs[0] < 0 or moved > 0:
            m = build_pairs(pos, ncell, cell_size, origin, periodic, box, reach, head, nxt,
                            gcell, pair_i, pair_j, inc_start, inc_pair)
            if m < 0:
                # undo this step's drift and report
                for i in range(n):
                    for d in range(3):
                        pos[i, d] = pos_old[i, d]
                n_pairs[0] = -1
                return STATUS_OVERFLOW, s
            n_pairs[0] = m
            counters[SC_REBUILDS] += 1
            for i in range(n):
                for d in range(3):
                    pos_build[i, d] = pos[i, d]
        counters[SC_PAIR] += _pair_forces(pos, pos_old, vpred, wpred, params, props, geom,
                                          periodic, pair_i, pair_j, n_pairs[0], True, pair_force,
                                          touching)
        pistons, gx, gy, gz = _surroundings(t, t_old, geom)
        drift = s + 1 < s_end
        moved = walls = edges = piston_contacts = 0
        for i in prange(n):
            nw, ne, npi = _grain_acceleration(i, pistons, gx, gy, gz, pos, pos_old, vpred, wpred,
                                              acc_new, alpha_new, geom, params, props, True,
                                              pair_i, inc_start, inc_pair, pair_force, touching)
            walls += nw
            edges += ne
            piston_contacts += npi
            for d in range(3):
                vel[i, d] += 0.5 * h * (acc[i, d] + acc_new[i, d])
                acc[i, d] = acc_new[i, d]
                if rot:
                    omega[i, d] += 0.5 * h * (alpha[i, d] + alpha_new[i, d])
                    alpha[i, d] = alpha_new[i, d]
            if drift:
                moved += _drift(i, h, pos, vel, omega, acc, alpha, pos_old, vpred, wpred,
                                pos_build, box, periodic, rot, lim2)
        counters[SC_WALL] += walls
        counters[SC_EDGE] += edges
        counters[SC_PISTON] += piston_contacts
        counters[SC_STEPS] += 1
    return STATUS_OK, s_end
