"""Contact times and collision rules: the physics shared by every scheduler (numba-jittable).

All functions are pure and work on plain floats and arrays, in SI units. The event-driven
kernel, the pure-Python oracle and the tests call exactly these functions, so each rule
exists once. Positions are "lazy": a grain's state is its position at its own update time
``t_upd``, and its position at ``t`` is ``x + v (t - t_upd)``. Every prediction is a function
of the lazy states alone (never of the caller's clock), which makes two schedulers that share
these functions produce bit-identical event sequences.
"""
import math

import numpy as np

from ._jit import jit, jit_inline
from .params import INERTIA_FACTOR

# -- layout of the geometry array (built by edmd.geometry) ---------------------------------
G_KIND, G_LX, G_LY, G_LZ, G_AMP, G_OMEGA, G_PERIOD, G_HALF_H, G_KX, G_KY, G_DRIVE_STOP, \
    G_ZMIN, G_ZMAX, G_INV_LX, G_SIZE = range(15)
KIND_CELL, KIND_BOX = 0, 1

# -- event types -----------------------------------------------------------------------------
EV_NONE, EV_PAIR, EV_WALL, EV_EDGE, EV_PISTON, EV_CELL, EV_HORIZON = range(7)
EVENT_NAMES = ("none", "pair", "wall", "edge", "piston", "cell", "horizon")

#: A grain closer than this to a piston counts as touching it [m].
PISTON_TOLERANCE = 1e-12
#: Iterations of the piston root search before it yields a re-prediction ("horizon") event.
PISTON_MAX_ITERATIONS = 64
#: Overlap accepted when looking for the next wall ahead of a grain [m].
WALL_SLACK = 1e-12

INF = math.inf


@jit_inline
def sphere_contact_time(c, b, a):
    """First time [s] at which |r + v t| reaches the contact distance.

    With ``c = |r|^2 - d^2``, ``b = r . v`` and ``a = |v|^2`` (r the separation from the
    obstacle, v the relative velocity), solve ``a t^2 + 2 b t + c = 0``. Receding or missing
    pairs give ``inf``; an approaching pair already in contact (round-off overlap) gives 0, so
    that it is collided at once rather than missed.
    """
    # branch-free (selects, no jumps): in a neighbour scan the outcome is a coin toss for
    # the branch predictor. b < 0 and c <= 0 imply disc > 0 and give 0 / (positive) = 0.
    disc = b * b - a * c
    dt = max(c, 0.0) / (math.sqrt(max(disc, 0.0)) - b)
    return dt if (b < 0.0) & (disc > 0.0) else INF


@jit_inline
def pair_contact_time(pos, vel, t_upd, i, j, geom, sigma, t_image):
    """Absolute time [s] of the next contact of grains i and j (centres ``sigma`` [m] apart).

    Both lazy states are brought to the later of their update times. In the periodic box the
    pair is taken in its minimum image at time ``t_image`` (the caller's clock); the image only
    selects a lattice shift, so the arithmetic, and the time found, do not depend on it as long
    as the chosen image is the one that collides.
    """
    box = geom[G_LX] if geom[G_KIND] == KIND_BOX else 0.0
    return pair_contact_time_scalar(
        pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2], t_upd[i],
        pos[j, 0], pos[j, 1], pos[j, 2], vel[j, 0], vel[j, 1], vel[j, 2], t_upd[j],
        box, geom[G_INV_LX], sigma, t_image)


@jit_inline
def pair_contact_time_scalar(xi, yi, zi, uxi, uyi, uzi, ti, xj, yj, zj, uxj, uyj, uzj, tj,
                             box, inv_box, sigma, t_image):
    """:func:`pair_contact_time` on plain numbers (``box`` = 0: no periodic images)."""
    t_ref = max(ti, tj)
    dti = t_ref - ti
    dtj = t_ref - tj
    dvx = uxj - uxi
    dvy = uyj - uyi
    dvz = uzj - uzi
    dx = (xj + uxj * dtj) - (xi + uxi * dti)
    dy = (yj + uyj * dtj) - (yi + uyi * dti)
    dz = (zj + uzj * dtj) - (zi + uzi * dti)
    if box > 0.0:
        s = t_image - t_ref
        dx -= box * _nearest_image((dx + dvx * s) * inv_box)
        dy -= box * _nearest_image((dy + dvy * s) * inv_box)
        dz -= box * _nearest_image((dz + dvz * s) * inv_box)
    b = dx * dvx + dy * dvy + dz * dvz
    dt = sphere_contact_time(dx * dx + dy * dy + dz * dz - sigma * sigma, b,
                             dvx * dvx + dvy * dvy + dvz * dvz)
    return t_ref + dt


@jit_inline
def _nearest_image(u):
    """Nearest integer of u (a separation in box lengths)."""
    return math.floor(u + 0.5)


@jit_inline
def pair_normal(pos, i, j, geom):
    """Unit vector from grain i to grain j (grains at a common time), minimum image in a box."""
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    if geom[G_KIND] == KIND_BOX:
        box, inv = geom[G_LX], geom[G_INV_LX]
        dx -= box * _nearest_image(dx * inv)
        dy -= box * _nearest_image(dy * inv)
        dz -= box * _nearest_image(dz * inv)
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    return dx / r, dy / r, dz / r


@jit
def _tangential_factor(mu, beta0, eps, gn, gt):
    """(1 + beta) of Walton's rule: sticking (beta0) or sliding (Coulomb) contact."""
    if mu <= 0.0 or gt <= 0.0:
        return 0.0
    q = INERTIA_FACTOR
    beta = min(beta0, -1.0 + mu * (1.0 + eps) * (1.0 + 1.0 / q) * gn / gt)
    return 1.0 + beta


@jit
def collide_pair(vel, omega, i, j, nx, ny, nz, eps, mu, beta0, radius):
    """Binary collision of equal spheres i and j with unit normal n from i to j.

    The normal relative velocity is reversed and scaled by ``eps``; with friction ``mu > 0``
    the tangential relative velocity of the contact points follows Walton's rule
    (``g_t' = -beta g_t``, ``beta = min(beta0, -1 + mu (1 + eps)(1 + 1/q) |g_n|/|g_t|)``,
    q = 2/5). Momentum is conserved exactly and, with friction, angular momentum about the
    contact point. Returns False (and changes nothing) for a receding pair.
    """
    vn = (vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny + (vel[i, 2] - vel[j, 2]) * nz
    if vn <= 0.0:
        return False
    # impulse on i per unit mass: p = -(1+eps)/2 vn n - q/(1+q) (1+beta)/2 g_t
    a = 0.5 * (1.0 + eps) * vn
    px, py, pz = -a * nx, -a * ny, -a * nz
    if mu > 0.0:     # smooth spheres never read their spins (one cache line less per grain)
        # relative velocity of the contact points: g = v_i - v_j + R (w_i + w_j) x n
        wx = omega[i, 0] + omega[j, 0]
        wy = omega[i, 1] + omega[j, 1]
        wz = omega[i, 2] + omega[j, 2]
        gx = vel[i, 0] - vel[j, 0] + radius * (wy * nz - wz * ny)
        gy = vel[i, 1] - vel[j, 1] + radius * (wz * nx - wx * nz)
        gz = vel[i, 2] - vel[j, 2] + radius * (wx * ny - wy * nx)
        gtx, gty, gtz = gx - vn * nx, gy - vn * ny, gz - vn * nz
        gt = math.sqrt(gtx * gtx + gty * gty + gtz * gtz)
        ft = _tangential_factor(mu, beta0, eps, vn, gt)
        if ft > 0.0:
            q = INERTIA_FACTOR
            s = 0.5 * q / (1.0 + q) * ft
            px -= s * gtx
            py -= s * gty
            pz -= s * gtz
            # both spheres get the same spin change: R (n x p) / (q R^2)
            k = 1.0 / (q * radius)
            dwx = k * (ny * pz - nz * py)
            dwy = k * (nz * px - nx * pz)
            dwz = k * (nx * py - ny * px)
            omega[i, 0] += dwx
            omega[i, 1] += dwy
            omega[i, 2] += dwz
            omega[j, 0] += dwx
            omega[j, 1] += dwy
            omega[j, 2] += dwz
    vel[i, 0] += px
    vel[i, 1] += py
    vel[i, 2] += pz
    vel[j, 0] -= px
    vel[j, 1] -= py
    vel[j, 2] -= pz
    return True


@jit
def collide_wall(vel, omega, i, nx, ny, nz, wall_vz, eps, mu, beta0, radius):
    """Collision of grain i with an infinitely massive wall; n points from the grain to the wall.

    The wall may move along z with ``wall_vz`` [m/s] (a piston). The normal velocity relative to
    the wall is reversed and scaled by ``eps``; friction as in :func:`collide_pair`. Returns
    False for a grain that is not approaching the wall.
    """
    ux, uy, uz = vel[i, 0], vel[i, 1], vel[i, 2] - wall_vz
    vn = ux * nx + uy * ny + uz * nz
    if vn <= 0.0:
        return False
    a = (1.0 + eps) * vn
    px, py, pz = -a * nx, -a * ny, -a * nz
    if mu > 0.0:
        wx, wy, wz = omega[i, 0], omega[i, 1], omega[i, 2]
        gtx = ux + radius * (wy * nz - wz * ny) - vn * nx
        gty = uy + radius * (wz * nx - wx * nz) - vn * ny
        gtz = uz + radius * (wx * ny - wy * nx) - vn * nz
        gt = math.sqrt(gtx * gtx + gty * gty + gtz * gtz)
        ft = _tangential_factor(mu, beta0, eps, vn, gt)
        if ft > 0.0:
            q = INERTIA_FACTOR
            s = q / (1.0 + q) * ft
            px -= s * gtx
            py -= s * gty
            pz -= s * gtz
            k = 1.0 / (q * radius)
            omega[i, 0] += k * (ny * pz - nz * py)
            omega[i, 1] += k * (nz * px - nx * pz)
            omega[i, 2] += k * (nx * py - ny * px)
    vel[i, 0] += px
    vel[i, 1] += py
    vel[i, 2] += pz
    return True


# -- pistons -----------------------------------------------------------------------------------
@jit_inline
def piston_state(t, side, geom):
    """Position [m] and velocity [m/s] of the bottom (side 0) or top (side 1) piston at t [s]."""
    half = 0.5 * geom[G_LZ]
    if t >= geom[G_DRIVE_STOP]:
        return (-half, 0.0) if side == 0 else (half, 0.0)
    amp, w = geom[G_AMP], geom[G_OMEGA]
    phase = w * (t % geom[G_PERIOD])
    s = amp * math.sin(phase)
    c = amp * w * math.cos(phase)
    if side == 0:
        return -half + s, c
    return half - s, -c


@jit_inline
def piston_acceleration_inward(t, geom):
    """Acceleration [m/s^2] of either piston towards the cell's inside (both move in mirror)."""
    if t >= geom[G_DRIVE_STOP]:
        return 0.0
    w = geom[G_OMEGA]
    return -geom[G_AMP] * w * w * math.sin(w * (t % geom[G_PERIOD]))


@jit_inline
def collide_piston(vel, omega, i, side, t, geom, eps, mu, beta0, radius, tc):
    """Collide grain i with the bottom (side 0) or top (side 1) piston at t [s].

    :func:`collide_wall` in the piston's frame, then one rule for a grain the piston carries:
    while the piston accelerates into the cell (at ``a`` [m/s^2]), the grain leaves at least
    ``a tc`` faster than the piston, the speed a contact of duration ``tc`` [s] gives it. A grain
    at rest on the piston then rides it in elastic micro-bounces (the TC rule), about one per
    ``2 tc``, instead of bounces at a relative speed of round-off, which no clock resolves.
    Returns whether the grain was approaching the piston (a collision happened).
    """
    _zp, vp = piston_state(t, side, geom)
    sgn = 1.0 if side == 0 else -1.0
    if not collide_wall(vel, omega, i, 0.0, 0.0, -sgn, vp, eps, mu, beta0, radius):
        return False
    v_min = piston_acceleration_inward(t, geom) * tc
    if sgn * (vel[i, 2] - vp) < v_min:
        vel[i, 2] = vp + sgn * v_min
    return True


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
    half = 0.5 * geom[G_LZ]
    amp = geom[G_AMP]
    sgn = 1.0 if side == 0 else -1.0         # direction from the piston into the cell
    toward = -sgn * vz                       # speed of the grain towards this piston
    reach = half - amp                       # the piston never comes closer to 0 than this
    t = t_from
    # outside the piston's reach: the first possible contact is a linear crossing
    dist = sgn * (z0 + vz * (t - t0)) + reach - radius     # > 0: out of reach
    if dist > PISTON_TOLERANCE:
        if toward <= 0.0:
            return INF, t_from, False
        t = t + dist / toward
    a = amp * geom[G_OMEGA] ** 2
    for _ in range(PISTON_MAX_ITERATIONS):
        if t > horizon:
            return t, t, False
        if t >= geom[G_DRIVE_STOP] or a == 0.0:
            # pistons at rest at +-L/2 (or +-L/2 -+ 0): linear contact
            zp, _vp = piston_state(t, side, geom)
            if toward <= 0.0:
                return INF, t, False
            gap = sgn * (z0 + vz * (t - t0) - zp) - radius
            return t + max(gap, 0.0) / toward, t, True
        f, fp = _piston_gap(t, z0, vz, t0, side, geom, radius)
        if f <= PISTON_TOLERANCE and fp < 0.0:
            return t - max(f, 0.0) / fp, t, True
        s = (fp + math.sqrt(fp * fp + 2.0 * a * max(f, 0.0))) / a
        tn = t + max(s, 1e-15 * geom[G_PERIOD])
        if tn <= t:   # a step below the clock's resolution: the next float, so the search moves
            tn = np.nextafter(t, INF)
        if tn >= geom[G_DRIVE_STOP] > t:
            tn = geom[G_DRIVE_STOP]
        t = tn
    return t, t, False


# -- side walls, partition faces and partition end edges -------------------------------------
@jit
def _plane_hit(x0, vx, z0, vz, t0, n_planes, spacing, half_h, radius):
    """Next face hit along one axis: planes at j * spacing, j = 0..n_planes (outer ones full).

    Inner planes are partition faces that exist only for |z| <= half_h (none if half_h < 0).
    Returns (absolute time, plane index j) or (inf, -1).
    """
    if vx == 0.0:
        return INF, -1
    if vx > 0.0:
        j = int(math.ceil((x0 + radius - WALL_SLACK) / spacing))
        step = 1
    else:
        j = int(math.floor((x0 - radius + WALL_SLACK) / spacing))
        step = -1
    j = min(max(j, 0), n_planes)
    while True:
        xw = j * spacing
        dt = max((xw - step * radius - x0) / vx, 0.0)
        outer = j == 0 or j == n_planes
        if outer or (half_h >= 0.0 and abs(z0 + vz * dt) <= half_h):
            return t0 + dt, j
        j += step


@jit
def _edge_hit(x0, vx, z0, vz, t0, n_planes, spacing, half_h, radius):
    """Next hit of an end edge (lines x = j spacing, z = +-half_h, 0 < j < n_planes).

    Returns (absolute time, code) with code = 2 j + (1 if top edge) or (inf, -1).
    """
    best, code = INF, -1
    for j in range(1, n_planes):
        dx = x0 - j * spacing
        for top in range(2):
            dz = z0 - (half_h if top == 1 else -half_h)
            dt = sphere_contact_time(dx * dx + dz * dz - radius * radius,
                                     dx * vx + dz * vz, vx * vx + vz * vz)
            if dt < best:
                best, code = dt, 2 * j + top
    return t0 + best, code


@jit
def wall_contact_time(x, y, z, vx, vy, vz, t0, geom, radius):
    """Next contact with a side wall, partition face or partition edge (not the pistons).

    Returns (absolute time, event type, code). Wall codes: x-planes j = 0..kx, y-planes
    kx + 1 + j; edge codes: 2 j + top for x-partitions, 2 (kx + 1) + 2 j + top for y-ones.
    """
    if geom[G_KIND] == KIND_BOX:
        return INF, EV_NONE, -1
    kx, ky = int(geom[G_KX]), int(geom[G_KY])
    sx, sy = geom[G_LX] / kx, geom[G_LY] / ky
    half_h = geom[G_HALF_H]
    nx_planes = kx if half_h >= 0.0 else 1
    ny_planes = ky if half_h >= 0.0 else 1
    spx = sx if half_h >= 0.0 else geom[G_LX]
    spy = sy if half_h >= 0.0 else geom[G_LY]
    t, j = _plane_hit(x, vx, z, vz, t0, nx_planes, spx, half_h, radius)
    best, kind, code = t, EV_WALL, j
    t, j = _plane_hit(y, vy, z, vz, t0, ny_planes, spy, half_h, radius)
    if t < best:
        best, kind, code = t, EV_WALL, kx + 1 + j
    if half_h >= 0.0:
        t, c = _edge_hit(x, vx, z, vz, t0, kx, sx, half_h, radius)
        if t < best:
            best, kind, code = t, EV_EDGE, c
        t, c = _edge_hit(y, vy, z, vz, t0, ky, sy, half_h, radius)
        if t < best:
            best, kind, code = t, EV_EDGE, 2 * (kx + 1) + c
    return best, kind, code


@jit
def wall_normal(x, y, z, kind, code, geom):
    """Unit normal from a grain at (x, y, z) towards the wall or edge ``code`` it touches."""
    kx, ky = int(geom[G_KX]), int(geom[G_KY])
    half_h = geom[G_HALF_H]
    if kind == EV_WALL:
        if code <= kx:
            n_planes = kx if half_h >= 0.0 else 1
            xw = code * geom[G_LX] / n_planes
            return (1.0 if xw > x else -1.0), 0.0, 0.0
        n_planes = ky if half_h >= 0.0 else 1
        yw = (code - kx - 1) * geom[G_LY] / n_planes
        return 0.0, (1.0 if yw > y else -1.0), 0.0
    # edge: a line along y (x-partition) or along x (y-partition)
    if code < 2 * (kx + 1):
        j, top = code // 2, code % 2
        dx = j * geom[G_LX] / kx - x
        dz = (half_h if top == 1 else -half_h) - z
        r = math.sqrt(dx * dx + dz * dz)
        return dx / r, 0.0, dz / r
    c = code - 2 * (kx + 1)
    j, top = c // 2, c % 2
    dy = j * geom[G_LY] / ky - y
    dz = (half_h if top == 1 else -half_h) - z
    r = math.sqrt(dy * dy + dz * dz)
    return 0.0, dy / r, dz / r


@jit_inline
def restitution_with_tc(eps, t, t_last_a, t_last_b, tc):
    """The TC rule: the collision at t is elastic if a partner collided less than tc ago.

    Returns the restitution to use and whether the rule changed it.
    """
    if eps < 1.0 and (t - t_last_a < tc or t - t_last_b < tc):
        return 1.0, True
    return eps, False
