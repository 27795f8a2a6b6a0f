"""The event-driven scheduler, compiled with numba.

Each grain holds two pending events: its earliest *main* event (pair, wall, edge, piston or
re-prediction "horizon") and its next cell crossing; its key in the event calendar
(:mod:`edmd.engines.event.queue`, a calendar queue) is the earlier of the two. A popped pair event
whose partner has collided since the prediction (collision counters) is stale and only
triggers a re-prediction. Cell lists (doubly linked head/next/prev arrays) cover the largest
extent of the container, so that piston motion never moves a cell boundary; after a crossing
only the nine cells that entered the neighbourhood are scanned (``C.firsts``, 27 slots, holds
the first grain of each scanned cell). Grain states are lazy (position at the grain's own
update time). All the physics comes from :mod:`edmd.physics`.

State is passed as named tuples of arrays: ``S`` (grains), ``C`` (cells), ``E`` (events) and
``Q`` (the calendar).
"""
from collections import namedtuple

import numba as nb
from numba import types
from numba.extending import intrinsic

from ... import field as fd
from ... import layout as lay
from ... import physics as ph
from ... import surfaces as sf
from ..._jit import jit, jit_inline
from .. import cells
from . import queue as q
from .linked_lists import INDEX, link, unlink

GrainArrays = namedtuple("GrainArrays", "pos vel omega t_upd t_last count pfrom radius species")
CellArrays = namedtuple("CellArrays", "gcell head nxt prv ncell size origin firsts")
EventArrays = namedtuple("EventArrays", "t kind code pc cr_t cr_code")

# the float parameter array: a header, then a row of SP_SIZE numbers for each species (its
# grains against walls), then a row of PP_SIZE numbers for each ordered pair of species (a, b)
P_STALL, P_SPECIES, P_HEAD = range(3)
SP_EPS_WALL, SP_MU_WALL, SP_BETA0_WALL, SP_TC_WALL, SP_SIZE = range(5)
#: PP_SHARE of (a, b): m_b / (m_a + m_b), the part of the pair's relative velocity change
#: that the grain of species a takes (1/2 for equal masses)
PP_EPS, PP_MU, PP_BETA0, PP_TC, PP_SHARE, PP_SIZE = range(6)
# indices of the counters array
(C_EVENTS, C_PAIR, C_WALL, C_EDGE, C_PISTON, C_CELL, C_HORIZON, C_STALE, C_TC,
 C_SIZE) = range(10)
# ... followed by the grain-grain collisions of each pair of species a <= b, at C_SIZE + a n + b
# exit status of advance()
STATUS_OK, STATUS_STALLED, STATUS_BUDGET = 0, 1, 2
#: Default number of consecutive events without the clock moving that declares a stall.
STALL_EVENTS = 1_000_000


@jit_inline
def species_row(params, s):
    """Index in ``params`` of species s's row (walls)."""
    return P_HEAD + s * SP_SIZE


@jit_inline
def pair_row(params, a, b):
    """Index in ``params`` of the row of the ordered species pair (a, b)."""
    ns = int(params[P_SPECIES])
    return P_HEAD + ns * SP_SIZE + (a * ns + b) * PP_SIZE


# -- unowned views: numba reference-counts every array it passes around with atomic
# operations, which cost the event loop two thirds of its time; views built from raw
# pointers carry no reference count (their owners, the arguments of advance(), outlive them).
def _pointer_intrinsic(dtype):
    @intrinsic
    def as_pointer(typingctx, address):
        sig = types.CPointer(dtype)(address)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(dtype)))
        return sig, codegen
    return as_pointer


_f64_pointer = _pointer_intrinsic(types.float64)
_i64_pointer = _pointer_intrinsic(types.int64)
_index_pointer = _pointer_intrinsic(nb.from_dtype(INDEX))


@jit_inline
def _unowned_f(a):
    return nb.carray(_f64_pointer(a.ctypes.data), a.shape)


@jit_inline
def _unowned_i(a):
    return nb.carray(_i64_pointer(a.ctypes.data), a.shape)


@jit_inline
def _unowned_n(a):
    return nb.carray(_index_pointer(a.ctypes.data), a.shape)


@jit_inline
def _unowned_state(S, C, E):
    """The state tuples rebuilt from unowned views of the same (C-contiguous) arrays."""
    S = GrainArrays(_unowned_f(S.pos), _unowned_f(S.vel), _unowned_f(S.omega),
                    _unowned_f(S.t_upd), _unowned_f(S.t_last), _unowned_n(S.count),
                    _unowned_f(S.pfrom), _unowned_f(S.radius), _unowned_n(S.species))
    C = CellArrays(_unowned_n(C.gcell), _unowned_n(C.head), _unowned_n(C.nxt),
                   _unowned_n(C.prv), _unowned_i(C.ncell), _unowned_f(C.size),
                   _unowned_f(C.origin), _unowned_n(C.firsts))
    E = EventArrays(_unowned_f(E.t), _unowned_n(E.kind), _unowned_n(E.code), _unowned_n(E.pc),
                    _unowned_f(E.cr_t), _unowned_n(E.cr_code))
    return S, C, E


@jit_inline
def _unowned_queue(Q):
    return q.QueueArrays(_unowned_f(Q.hkey), _unowned_n(Q.heap), _unowned_n(Q.hpos),
                         _unowned_n(Q.where), _unowned_n(Q.bnext), _unowned_n(Q.bprev),
                         _unowned_n(Q.bhead), _unowned_i(Q.istate), _unowned_f(Q.fstate))


# -- cells ----------------------------------------------------------------------------------------
@jit_inline
def _cell_index(cx, cy, cz, ncell, periodic):
    """Linear index of the (possibly unwrapped) cell coordinates, or -1 outside the grid."""
    if periodic:
        cx, cy, cz = cx % ncell[0], cy % ncell[1], cz % ncell[2]
    elif cx < 0 or cy < 0 or cz < 0 or cx >= ncell[0] or cy >= ncell[1] or cz >= ncell[2]:
        return -1
    return (cz * ncell[1] + cy) * ncell[0] + cx


@jit_inline
def _grain_cell(C, g, periodic):
    return _cell_index(C.gcell[g, 0], C.gcell[g, 1], C.gcell[g, 2], C.ncell, periodic)


@jit
def build_cells(S, C, periodic):
    """Assign every grain to its cell (unwrapped coordinates in a periodic box)."""
    C.head[:] = -1
    for g in range(S.pos.shape[0]):
        for d in range(3):
            C.gcell[g, d] = cells.coordinate(S.pos[g, d], C.origin[d], C.size[d], C.ncell[d],
                                             periodic)
        link(C.head, C.nxt, C.prv, g, _grain_cell(C, g, periodic))


@jit_inline
def _predict_crossing(S, C, E, g, periodic, t_now, geom):
    """Next cell-boundary crossing of grain g; code 2 d + (1 if upwards).

    Branch-free over the three axes (the signs of the velocity are coin tosses for the
    branch predictor); a grid face of a walled container is never crossed."""
    if fd.has_field(geom):
        _predict_crossing_in_field(S, C, E, g, t_now, geom)
        return
    best, code = ph.INF, -1
    for d in range(3):
        v = S.vel[g, d]
        up = v > 0.0
        face = C.gcell[g, d] + up
        t = S.t_upd[g] + (C.origin[d] + face * C.size[d] - S.pos[g, d]) / v
        closed = (v == 0.0) | (not periodic and ((face <= 0) | (face >= C.ncell[d])))
        t = ph.INF if closed else t
        better = t < best
        best = t if better else best
        code = 2 * d + up if better else code
    E.cr_t[g] = max(best, t_now)
    E.cr_code[g] = code


@jit
def _predict_crossing_in_field(S, C, E, g, t_now, geom):
    """:func:`_predict_crossing` along a curved path, looked for up to the grain's main event
    (after which it is predicted again): quadratic roots along x and y (and z without
    shaking), a conservative search along z in a shaken box. Code -1: the search stopped
    early, predict the crossing again then."""
    x, y, z, vx, vy, vz = fd.state_at(S.pos[g, 0], S.pos[g, 1], S.pos[g, 2], S.vel[g, 0],
                                      S.vel[g, 1], S.vel[g, 2], S.t_upd[g], t_now, geom)
    stop = E.t[g]
    best, code = ph.INF, -1
    for d in range(3):
        u, v = (x, vx) if d == 0 else ((y, vy) if d == 1 else (z, vz))
        a = lay.gravity(geom)[d]
        c = C.gcell[g, d]
        lo = C.origin[d] + c * C.size[d]
        hi = C.origin[d] + (c + 1) * C.size[d]
        for up in range(2):
            if (up == 0 and c <= 0) or (up == 1 and c + 1 >= C.ncell[d]):
                continue                            # the grid's outer faces are never crossed
            sgn = -1.0 if up == 1 else 1.0
            if d < 2 or lay.shaking(geom) == 0.0:
                t = t_now + fd.approach_time(u - lo if up == 0 else hi - u, sgn * v, sgn * a)
                found = True
            else:
                t, found = sf.z_contact_in_field(u, v, t_now, sgn, -1, hi if up == 1 else lo,
                                                 0.0, stop, geom)
            if t < best and t <= stop:
                best = t
                code = 2 * d + up if found else -1
    E.cr_t[g] = max(best, t_now)
    E.cr_code[g] = code


# -- prediction -----------------------------------------------------------------------------------
@jit_inline
def _wrap(c, n, periodic):
    """Cell coordinate c folded into [0, n) in a periodic grid (c within one period), or -1."""
    if c < 0:
        return c + n if periodic else -1
    if c >= n:
        return c - n if periodic else -1
    return c


@jit_inline
def _scan_pairs(S, C, E, g, t_now, geom, periodic, x0, x1, y0, y1, z0, z1):
    """Offer grain g every partner in the cell block [x0, x1] x [y0, y1] x [z0, z1], given as
    offsets (-1, 0 or 1) from g's cell (contact at the sum of the two radii)."""
    best, partner = E.t[g], -1
    pos, vel, t_upd, nxt, radius = S.pos, S.vel, S.t_upd, C.nxt, S.radius
    ri = radius[g]
    xi, yi, zi = pos[g, 0], pos[g, 1], pos[g, 2]
    ui, vi, wi, ti = vel[g, 0], vel[g, 1], vel[g, 2], t_upd[g]
    box = lay.size_x(geom) if periodic else 0.0
    inv_box = lay.inverse_box(geom)
    field = fd.has_field(geom)
    n0, n1, n2 = C.ncell[0], C.ncell[1], C.ncell[2]
    b0, b1, b2 = C.gcell[g, 0], C.gcell[g, 1], C.gcell[g, 2]
    if periodic:
        b0, b1, b2 = b0 % n0, b1 % n1, b2 % n2
    # gather the first grain of every cell before walking the lists: the loads of the heads
    # then overlap instead of waiting one by one behind the branch on an empty cell
    firsts, m = C.firsts, 0
    for oz in range(z0, z1 + 1):
        cz = _wrap(b2 + oz, n2, periodic)
        if cz < 0:
            continue
        for oy in range(y0, y1 + 1):
            cy = _wrap(b1 + oy, n1, periodic)
            if cy < 0:
                continue
            row = (cz * n1 + cy) * n0
            for ox in range(x0, x1 + 1):
                cx = _wrap(b0 + ox, n0, periodic)
                if cx < 0:
                    continue
                firsts[m] = C.head[row + cx]
                m += 1
    # two walks, so that the straight-line one (the hot loop) carries no field branch
    if field:
        for i in range(m):
            k = firsts[i]
            while k >= 0:
                if k != g:
                    t = fd.pair_contact_time(
                        xi, yi, zi, ui, vi, wi, ti, pos[k, 0], pos[k, 1], pos[k, 2],
                        vel[k, 0], vel[k, 1], vel[k, 2], t_upd[k], ri + radius[k], geom)
                    if t < best:
                        best, partner = t, k
                k = nxt[k]
    else:
        for i in range(m):
            k = firsts[i]
            while k >= 0:
                if k != g:
                    t = ph.pair_contact_time_scalar(
                        xi, yi, zi, ui, vi, wi, ti, pos[k, 0], pos[k, 1], pos[k, 2],
                        vel[k, 0], vel[k, 1], vel[k, 2], t_upd[k], box, inv_box, ri + radius[k],
                        t_now)
                    if t < best:
                        best, partner = t, k
                k = nxt[k]
    if partner >= 0:
        E.t[g] = best
        E.kind[g] = ph.EV_PAIR
        E.code[g] = partner
        E.pc[g] = S.count[partner]


@jit_inline
def _predict_walls(S, E, g, geom):
    """Offer grain g the side walls, partitions, edges and pistons (a cell, not a box). In a
    field, every search ends a drive period after the lazy state (an ``EV_HORIZON`` there)."""
    t0, radius = S.t_upd[g], S.radius[g]
    if fd.has_field(geom) and t0 + lay.period(geom) < E.t[g]:
        E.t[g], E.kind[g], E.code[g] = t0 + lay.period(geom), ph.EV_HORIZON, -1
    t, wk, wc = sf.wall_contact_time(S.pos[g, 0], S.pos[g, 1], S.pos[g, 2], S.vel[g, 0],
                                     S.vel[g, 1], S.vel[g, 2], t0, E.t[g], geom, radius)
    if t < E.t[g]:
        E.t[g], E.kind[g], E.code[g] = t, wk, wc
    for side in range(2):
        t, progress, found = sf.piston_contact_time(S.pos[g, 2], S.vel[g, 2], t0, side,
                                                     S.pfrom[g, side], E.t[g], geom, radius)
        S.pfrom[g, side] = progress
        if t < E.t[g]:
            E.t[g], E.code[g] = t, side
            E.kind[g] = ph.EV_PISTON if found else ph.EV_HORIZON


@jit_inline
def predict(S, C, E, g, t_now, geom, params, periodic):
    """Find the earliest main event and the next crossing of grain g (heap not updated)."""
    E.t[g] = ph.INF
    E.kind[g] = ph.EV_NONE
    E.code[g] = -1
    _scan_pairs(S, C, E, g, t_now, geom, periodic, -1, 1, -1, 1, -1, 1)
    if not periodic:
        _predict_walls(S, E, g, geom)
    E.t[g] = max(E.t[g], t_now)
    _predict_crossing(S, C, E, g, periodic, t_now, geom)


@jit_inline
def _cross(S, C, E, g, t_now, geom, params, periodic):
    """Move grain g into its next cell and scan the nine cells that entered its neighbourhood
    (code -1: a search that stopped early, only predict the crossing again)."""
    code = E.cr_code[g]
    if code < 0:
        _predict_crossing(S, C, E, g, periodic, t_now, geom)
        return
    unlink(C.head, C.nxt, C.prv, g, _grain_cell(C, g, periodic))
    d = code >> 1
    step = 1 if (code & 1) else -1
    C.gcell[g, d] += step
    link(C.head, C.nxt, C.prv, g, _grain_cell(C, g, periodic))
    lo0, hi0, lo1, hi1, lo2, hi2 = -1, 1, -1, 1, -1, 1
    if d == 0:
        lo0 = hi0 = step
    elif d == 1:
        lo1 = hi1 = step
    else:
        lo2 = hi2 = step
    before = E.t[g]
    _scan_pairs(S, C, E, g, t_now, geom, periodic, lo0, hi0, lo1, hi1, lo2, hi2)
    if E.t[g] < before:
        E.t[g] = max(E.t[g], t_now)
    _predict_crossing(S, C, E, g, periodic, t_now, geom)


@jit_inline
def _move(S, g, t, geom):
    """Bring grain g's lazy state to t [s] (along its parabola in a field)."""
    if fd.has_field(geom):
        (S.pos[g, 0], S.pos[g, 1], S.pos[g, 2], S.vel[g, 0], S.vel[g, 1],
         S.vel[g, 2]) = fd.state_at(S.pos[g, 0], S.pos[g, 1], S.pos[g, 2], S.vel[g, 0],
                                    S.vel[g, 1], S.vel[g, 2], S.t_upd[g], t, geom)
    else:
        dt = t - S.t_upd[g]
        S.pos[g, 0] += S.vel[g, 0] * dt
        S.pos[g, 1] += S.vel[g, 1] * dt
        S.pos[g, 2] += S.vel[g, 2] * dt
    S.t_upd[g] = t


@jit_inline
def _touched(S, g, t, periodic):
    """Bookkeeping after grain g's velocity changed at t (no pistons in a periodic box)."""
    S.count[g] += 1
    S.t_last[g] = t
    if not periodic:
        S.pfrom[g, 0] = t
        S.pfrom[g, 1] = t


@jit_inline
def _log(log, log_len, t, kind, a, b):
    if log_len[0] < log.shape[0]:
        r = log_len[0]
        log[r, 0], log[r, 1], log[r, 2], log[r, 3] = t, kind, a, b
        log_len[0] += 1


@jit
def advance(S, C, E, Q, t_end, geom, params, periodic, counters, log, log_len, budget, fresh):
    """Process every event up to ``t_end`` [s]; returns (status, time reached).

    At most ``budget`` events are processed (STATUS_BUDGET, the clock at the next event's
    time, that event not yet processed): a call with ``fresh = False`` then goes on from the
    calendar as it stands, so that a period advanced in several calls is the same event
    sequence as in one. ``fresh`` rebuilds the calendar first (after the state was changed
    from outside, and at the start of each period). ``log`` (m, 4) receives (time, type, i,
    j or wall code) of the first m physical events (pair, wall, edge, piston): the trace
    compared with the oracle; (0, 4) logs nothing.
    """
    S, C, E = _unowned_state(S, C, E)
    Q = _unowned_queue(Q)
    if fresh:
        q.rebuild(Q, E.t, E.cr_t)
    geom, params, counters = _unowned_f(geom), _unowned_f(params), _unowned_i(counters)
    log, log_len = _unowned_f(log), _unowned_i(log_len)
    ns = int(params[P_SPECIES])
    t_prev = -ph.INF
    still = 0
    stop = counters[C_EVENTS] + budget
    while True:
        g, t = q.top(Q, E.t, E.cr_t)
        if t > t_end:
            return STATUS_OK, t_end
        if counters[C_EVENTS] >= stop:
            return STATUS_BUDGET, t
        if t > t_prev:
            still = 0
            t_prev = t
        else:
            still += 1
            if still > params[P_STALL]:
                return STATUS_STALLED, t
        counters[C_EVENTS] += 1
        if E.cr_t[g] < E.t[g]:
            counters[C_CELL] += 1
            _cross(S, C, E, g, t, geom, params, periodic)
            q.reschedule(Q, g, E.t, E.cr_t)
            continue
        kind = E.kind[g]
        code = E.code[g]
        other = -1                              # a second grain to re-predict
        if kind == ph.EV_PAIR:
            k = code
            if S.count[k] != E.pc[g]:
                counters[C_STALE] += 1          # stale: only re-predict
            else:
                _move(S, g, t, geom)
                _move(S, k, t, geom)
                a, b = S.species[g], S.species[k]
                r, r_back = pair_row(params, a, b), pair_row(params, b, a)
                e, elastic = ph.restitution_with_tc(params[r + PP_EPS], t, S.t_last[g],
                                                    S.t_last[k], params[r + PP_TC])
                nx, ny, nz = ph.pair_normal(S.pos, g, k, geom)
                if ph.collide_pair(S.vel, S.omega, g, k, nx, ny, nz, e, params[r + PP_MU],
                                   params[r + PP_BETA0], S.radius[g], S.radius[k],
                                   params[r + PP_SHARE], params[r_back + PP_SHARE]):
                    counters[C_PAIR] += 1
                    counters[C_TC] += elastic
                    counters[C_SIZE + min(a, b) * ns + max(a, b)] += 1
                    _log(log, log_len, t, kind, min(g, k), max(g, k))
                _touched(S, g, t, periodic)
                _touched(S, k, t, periodic)
                other = k
        elif kind == ph.EV_HORIZON or kind == ph.EV_NONE:
            counters[C_HORIZON] += 1            # only re-predict (in a field: from here on)
            if fd.has_field(geom):
                _move(S, g, t, geom)
                S.count[g] += 1
        else:   # wall, edge or piston
            _move(S, g, t, geom)
            r = species_row(params, S.species[g])
            tc, beta0 = params[r + SP_TC_WALL], params[r + SP_BETA0_WALL]
            radius = S.radius[g]
            eps, mu = sf.wall_material(kind, code, geom, params[r + SP_EPS_WALL], params[r + SP_MU_WALL])
            e, elastic = ph.restitution_with_tc(eps, t, S.t_last[g], S.t_last[g], tc)
            if kind == ph.EV_PISTON:
                vp, v_min = sf.piston_contact_speeds(t, code, geom, tc)
                hit = ph.collide_piston(S.vel, S.omega, g, code, vp, v_min, e, mu, beta0, radius)
                counters[C_PISTON] += hit
            else:
                nx, ny, nz = sf.wall_normal(S.pos[g, 0], S.pos[g, 1], S.pos[g, 2], kind, code,
                                            geom)
                hit = ph.collide_wall(S.vel, S.omega, g, nx, ny, nz, 0.0, e, mu, beta0, radius)
                if hit and fd.has_field(geom):
                    ph.leave_at_least(S.vel, g, nx, ny, nz,
                                      sf.wall_leave_speed(nx, ny, nz, t, geom, tc))
                counters[C_WALL if kind == ph.EV_WALL else C_EDGE] += hit
            if hit:
                counters[C_TC] += elastic
                _log(log, log_len, t, kind, g, code)
            _touched(S, g, t, periodic)
        # one call site of the (inlined) prediction keeps the compiled kernel small
        h = g
        while h >= 0:
            predict(S, C, E, h, t, geom, params, periodic)
            q.reschedule(Q, h, E.t, E.cr_t)
            h, other = other, -1


@jit
def predict_all(S, C, E, t_now, geom, params, periodic):
    """Predict every grain's events (the calendar is filled by :func:`advance`)."""
    for g in range(S.pos.shape[0]):
        predict(S, C, E, g, t_now, geom, params, periodic)
