"""Contact times and collision rules: the physics shared by every scheduler (numba-jittable).

All functions are pure and work on plain floats and arrays, in SI units. The event-driven
kernel, the pure-Python oracle and the tests call exactly these functions, so each rule
exists once. Positions are "lazy": a grain's state is its position at its own update time
``t_upd``, and its position at ``t`` is ``x + v (t - t_upd)``. Every prediction is a function
of the lazy states alone (never of the caller's clock), which makes two schedulers that share
these functions produce bit-identical event sequences.
"""
import math

from . import layout as lay
from ._jit import jit, jit_inline
from .params import INERTIA_FACTOR

# -- event types -----------------------------------------------------------------------------
EV_NONE, EV_PAIR, EV_WALL, EV_EDGE, EV_PISTON, EV_CELL, EV_HORIZON = range(7)
EVENT_NAMES = ("none", "pair", "wall", "edge", "piston", "cell", "horizon")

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
    box = lay.size_x(geom) if lay.is_box(geom) else 0.0
    return pair_contact_time_scalar(
        pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2], t_upd[i],
        pos[j, 0], pos[j, 1], pos[j, 2], vel[j, 0], vel[j, 1], vel[j, 2], t_upd[j],
        box, lay.inverse_box(geom), sigma, t_image)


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
def min_image(dx, box, inv_box):
    """Separation dx [m] taken to its nearest periodic image in a box of edge ``box`` [m]
    (``inv_box`` = 1 / box): the one minimum image of every engine and of the start."""
    return dx - box * _nearest_image(dx * inv_box)


@jit_inline
def pair_normal(pos, i, j, geom):
    """Unit vector from grain i to grain j (grains at a common time), minimum image in a box."""
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    if lay.is_box(geom):
        box, inv = lay.size_x(geom), lay.inverse_box(geom)
        dx = min_image(dx, box, inv)
        dy = min_image(dy, box, inv)
        dz = min_image(dz, box, inv)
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
def collide_pair(vel, omega, i, j, nx, ny, nz, eps, mu, beta0, ri, rj, share_i, share_j):
    """Binary collision of spheres i and j (radii ``ri``, ``rj`` [m]) with unit normal n from i to j.

    ``share_i`` = m_j / (m_i + m_j) and ``share_j`` = m_i / (m_i + m_j) are the parts of the
    relative velocity's change that each grain takes (both 1/2 for equal masses). The normal
    relative velocity is reversed and scaled by ``eps``; with friction ``mu > 0`` the tangential
    relative velocity of the contact points follows Walton's rule (``g_t' = -beta g_t``,
    ``beta = min(beta0, -1 + mu (1 + eps)(1 + 1/q) |g_n|/|g_t|)``, q = 2/5, the same for any
    masses and radii since every sphere's moment of inertia is q m R^2). Momentum is conserved
    exactly and, with friction, angular momentum about the contact point. Returns False (and
    changes nothing) for a receding pair.
    """
    vn = (vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny + (vel[i, 2] - vel[j, 2]) * nz
    if vn <= 0.0:
        return False
    # impulse J on i per unit mass of i (p) and of j (r, applied with the opposite sign):
    # J / m = -share (1 + eps) vn n - share q/(1+q) (1+beta) g_t
    a = share_i * (1.0 + eps) * vn
    b = share_j * (1.0 + eps) * vn
    px, py, pz = -a * nx, -a * ny, -a * nz
    rx, ry, rz = -b * nx, -b * ny, -b * nz
    if mu > 0.0:     # smooth spheres never read their spins (one cache line less per grain)
        # relative velocity of the contact points: g = v_i - v_j + (R_i w_i + R_j w_j) x n
        c = rj / ri
        wx = omega[i, 0] + c * omega[j, 0]
        wy = omega[i, 1] + c * omega[j, 1]
        wz = omega[i, 2] + c * omega[j, 2]
        gx = vel[i, 0] - vel[j, 0] + ri * (wy * nz - wz * ny)
        gy = vel[i, 1] - vel[j, 1] + ri * (wz * nx - wx * nz)
        gz = vel[i, 2] - vel[j, 2] + ri * (wx * ny - wy * nx)
        gtx, gty, gtz = gx - vn * nx, gy - vn * ny, gz - vn * nz
        gt = math.sqrt(gtx * gtx + gty * gty + gtz * gtz)
        ft = _tangential_factor(mu, beta0, eps, vn, gt)
        if ft > 0.0:
            q = INERTIA_FACTOR
            s = share_i * q / (1.0 + q) * ft
            px -= s * gtx
            py -= s * gty
            pz -= s * gtz
            s = share_j * q / (1.0 + q) * ft
            rx -= s * gtx
            ry -= s * gty
            rz -= s * gtz
            # spin changes R (n x J) / (q m R^2) of each sphere
            k = 1.0 / (q * ri)
            omega[i, 0] += k * (ny * pz - nz * py)
            omega[i, 1] += k * (nz * px - nx * pz)
            omega[i, 2] += k * (nx * py - ny * px)
            k = 1.0 / (q * rj)
            omega[j, 0] += k * (ny * rz - nz * ry)
            omega[j, 1] += k * (nz * rx - nx * rz)
            omega[j, 2] += k * (nx * ry - ny * rx)
    vel[i, 0] += px
    vel[i, 1] += py
    vel[i, 2] += pz
    vel[j, 0] -= rx
    vel[j, 1] -= ry
    vel[j, 2] -= rz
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


@jit_inline
def leave_at_least(vel, i, nx, ny, nz, v_min):
    """After a collision with a surface at rest (normal n from grain i to it), make grain i leave
    it at least ``v_min`` [m/s] fast: the micro-bounce rule of :func:`collide_piston` for a grain
    that a field presses onto a wall (nothing changes for v_min <= 0)."""
    leave = -(vel[i, 0] * nx + vel[i, 1] * ny + vel[i, 2] * nz)
    if leave < v_min:
        d = v_min - leave
        vel[i, 0] -= d * nx
        vel[i, 1] -= d * ny
        vel[i, 2] -= d * nz


# -- pistons -----------------------------------------------------------------------------------
@jit_inline
def collide_piston(vel, omega, i, side, piston_vz, v_min, eps, mu, beta0, radius):
    """Collide grain i with the bottom (side 0) or top (side 1) piston moving at ``piston_vz``.

    :func:`collide_wall` in the piston's frame, then one rule for a grain the piston carries:
    the grain leaves at least ``v_min`` [m/s] faster than the piston (the engines pass
    :func:`edmd.surfaces.piston_contact_speeds`'s), so that a grain at rest on the piston rides
    it in elastic micro-bounces within the TC time instead of bounces at a relative speed of
    round-off, which no clock resolves. Returns whether a collision happened.
    """
    sgn = 1.0 if side == 0 else -1.0
    if not collide_wall(vel, omega, i, 0.0, 0.0, -sgn, piston_vz, eps, mu, beta0, radius):
        return False
    if sgn * (vel[i, 2] - piston_vz) < v_min:
        vel[i, 2] = piston_vz + sgn * v_min
    return True


@jit_inline
def restitution_with_tc(eps, t, t_last_a, t_last_b, tc):
    """The TC rule: the collision at t is elastic if a partner collided less than tc ago.

    Returns the restitution to use and whether the rule changed it.
    """
    if eps < 1.0 and (t - t_last_a < tc or t - t_last_b < tc):
        return 1.0, True
    return eps, False
