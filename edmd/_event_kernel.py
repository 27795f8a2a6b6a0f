"""The event-driven scheduler, compiled with numba.

One event per grain (its earliest), kept in an array-based binary min-heap over grains;
a popped pair event whose partner has collided since the prediction (collision counters) is
stale and only triggers a re-prediction. Cell lists (doubly linked, head/next/prev arrays)
with cell-crossing events limit the pair predictions to the 27 neighbouring cells; the cells
cover the largest extent of the container so that piston motion never moves a boundary.
Grain states are lazy (position at the grain's own update time). All physics comes from
:mod:`edmd.physics`.
"""
import math

import numpy as np

from . import physics as ph
from .physics import jit

# indices of the float parameter array
P_EPS, P_EPS_WALL, P_MU, P_BETA0, P_RADIUS, P_TC, P_STALL, P_SIZE = range(8)
# indices of the counters array
(C_EVENTS, C_PAIR, C_WALL, C_EDGE, C_PISTON, C_CELL, C_HORIZON, C_STALE, C_TC,
 C_SIZE) = range(10)
# exit status of advance()
STATUS_OK, STATUS_STALLED = 0, 1
#: Default number of consecutive events without the clock moving that declares a stall.
STALL_EVENTS = 1_000_000


# -- binary heap over grains keyed by ev_t --------------------------------------------------------
@jit
def _sift_up(heap, hpos, ev_t, k):
    g = heap[k]
    t = ev_t[g]
    while k > 0:
        parent = (k - 1) >> 1
        p = heap[parent]
        if ev_t[p] <= t:
            break
        heap[k] = p
        hpos[p] = k
        k = parent
    heap[k] = g
    hpos[g] = k


@jit
def _sift_down(heap, hpos, ev_t, k):
    n = heap.shape[0]
    g = heap[k]
    t = ev_t[g]
    while True:
        c = 2 * k + 1
        if c >= n:
            break
        if c + 1 < n and ev_t[heap[c + 1]] < ev_t[heap[c]]:
            c += 1
        h = heap[c]
        if ev_t[h] >= t:
            break
        heap[k] = h
        hpos[h] = k
        k = c
    heap[k] = g
    hpos[g] = k


@jit
def _heap_update(heap, hpos, ev_t, g):
    k = hpos[g]
    _sift_up(heap, hpos, ev_t, k)
    _sift_down(heap, hpos, ev_t, hpos[g])


@jit
def build_heap(heap, hpos, ev_t):
    """Order ``heap`` (a permutation of the grains) by event time."""
    n = heap.shape[0]
    for k in range(n):
        heap[k] = k
        hpos[k] = k
    for k in range(n // 2 - 1, -1, -1):
        _sift_down(heap, hpos, ev_t, k)


# -- cells ----------------------------------------------------------------------------------------
@jit
def _cell_index(c, ncell, periodic):
    """Linear cell index of the (possibly unwrapped) cell coordinates c, or -1 outside."""
    idx = 0
    for d in range(2, -1, -1):
        cd = c[d]
        if periodic:
            cd = cd % ncell[d]
        elif cd < 0 or cd >= ncell[d]:
            return -1
        idx = idx * ncell[d] + cd
    return idx


@jit
def _cell_insert(head, nxt, prv, g, idx):
    nxt[g] = head[idx]
    prv[g] = -1
    if head[idx] >= 0:
        prv[head[idx]] = g
    head[idx] = g


@jit
def _cell_remove(head, nxt, prv, g, idx):
    if prv[g] >= 0:
        nxt[prv[g]] = nxt[g]
    else:
        head[idx] = nxt[g]
    if nxt[g] >= 0:
        prv[nxt[g]] = prv[g]


@jit
def build_cells(pos, gcell, head, nxt, prv, ncell, cell_size, origin, periodic):
    """Assign every grain to its cell (unwrapped coordinates in a periodic box)."""
    head[:] = -1
    n = pos.shape[0]
    for g in range(n):
        for d in range(3):
            c = int(math.floor((pos[g, d] - origin[d]) / cell_size[d]))
            if not periodic:
                c = min(max(c, 0), ncell[d] - 1)
            gcell[g, d] = c
        _cell_insert(head, nxt, prv, g, _cell_index(gcell[g], ncell, periodic))


@jit
def _cell_crossing(pos, vel, t_upd, g, gcell, ncell, cell_size, origin, periodic, t_now):
    """Time of the next cell-boundary crossing of grain g and its code 2 d + (1 if upwards)."""
    best, code = ph.INF, -1
    for d in range(3):
        v = vel[g, d]
        if v > 0.0:
            if not periodic and gcell[g, d] + 1 >= ncell[d]:
                continue
            bound = origin[d] + (gcell[g, d] + 1) * cell_size[d]
            up = 1
        elif v < 0.0:
            if not periodic and gcell[g, d] <= 0:
                continue
            bound = origin[d] + gcell[g, d] * cell_size[d]
            up = 0
        else:
            continue
        t = t_upd[g] + (bound - pos[g, d]) / v
        if t < best:
            best, code = t, 2 * d + up
    return max(best, t_now), code


# -- prediction -----------------------------------------------------------------------------------
@jit
def predict(g, t_now, pos, vel, t_upd, count, pfrom, geom, params, gcell, head, nxt, ncell,
            cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc):
    """Find the earliest event of grain g and store it (the heap is updated by the caller)."""
    radius = params[P_RADIUS]
    sigma = 2.0 * radius
    best, code = _cell_crossing(pos, vel, t_upd, g, gcell, ncell, cell_size, origin,
                                periodic, t_now)
    kind = ph.EV_CELL
    partner_count = 0
    # pairs in the 27 neighbouring cells
    c = np.empty(3, np.int64)
    for ox in range(-1, 2):
        for oy in range(-1, 2):
            for oz in range(-1, 2):
                c[0] = gcell[g, 0] + ox
                c[1] = gcell[g, 1] + oy
                c[2] = gcell[g, 2] + oz
                idx = _cell_index(c, ncell, periodic)
                if idx < 0:
                    continue
                k = head[idx]
                while k >= 0:
                    if k != g:
                        t = ph.pair_contact_time(pos, vel, t_upd, g, k, geom, sigma, t_now)
                        if t < best:
                            best, kind, code, partner_count = t, ph.EV_PAIR, k, count[k]
                    k = nxt[k]
    if geom[ph.G_KIND] == ph.KIND_CELL:
        t0 = t_upd[g]
        t, wk, wc = ph.wall_contact_time(pos[g, 0], pos[g, 1], pos[g, 2], vel[g, 0], vel[g, 1],
                                         vel[g, 2], t0, geom, radius)
        if t < best:
            best, kind, code = t, wk, wc
        for side in range(2):
            t, progress, found = ph.piston_contact_time(pos[g, 2], vel[g, 2], t0, side,
                                                         pfrom[g, side], best, geom, radius)
            pfrom[g, side] = progress
            if t < best:
                best, code = t, side
                kind = ph.EV_PISTON if found else ph.EV_HORIZON
    ev_t[g] = max(best, t_now)
    ev_type[g] = kind
    ev_code[g] = code
    ev_pc[g] = partner_count


@jit
def _move(pos, vel, t_upd, g, t):
    dt = t - t_upd[g]
    pos[g, 0] += vel[g, 0] * dt
    pos[g, 1] += vel[g, 1] * dt
    pos[g, 2] += vel[g, 2] * dt
    t_upd[g] = t


@jit
def _touched(g, t, count, t_last, pfrom):
    """Bookkeeping after grain g's velocity changed at t."""
    count[g] += 1
    t_last[g] = t
    pfrom[g, 0] = t
    pfrom[g, 1] = t


@jit
def advance(t_end, pos, vel, omega, t_upd, t_last, count, pfrom, geom, params, gcell, head,
            nxt, prv, ncell, cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc, heap,
            hpos, counters, log, log_len):
    """Process every event up to ``t_end`` [s]; returns (status, time reached).

    ``log`` (m, 4) float array receives (time, type, i, j) of the first physical events
    (pair, wall, edge, piston) while ``log_len[0] < m``: it is the trace compared with the
    oracle; pass a (0, 4) array to log nothing.
    """
    eps, eps_wall = params[P_EPS], params[P_EPS_WALL]
    mu, beta0, radius, tc = params[P_MU], params[P_BETA0], params[P_RADIUS], params[P_TC]
    t_prev = -ph.INF
    still = 0
    while True:
        g = heap[0]
        t = ev_t[g]
        if t > t_end:
            return STATUS_OK, t_end
        if t > t_prev:
            still = 0
            t_prev = t
        else:
            still += 1
            if still > params[P_STALL]:
                return STATUS_STALLED, t
        counters[C_EVENTS] += 1
        kind = ev_type[g]
        code = ev_code[g]
        if kind == ph.EV_PAIR:
            k = code
            if count[k] != ev_pc[g]:
                counters[C_STALE] += 1
                predict(g, t, pos, vel, t_upd, count, pfrom, geom, params, gcell, head, nxt,
                        ncell, cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc)
                _heap_update(heap, hpos, ev_t, g)
                continue
            _move(pos, vel, t_upd, g, t)
            _move(pos, vel, t_upd, k, t)
            e, elastic = ph.restitution_with_tc(eps, t, t_last[g], t_last[k], tc)
            nx, ny, nz = ph.pair_normal(pos, g, k, geom)
            if ph.collide_pair(vel, omega, g, k, nx, ny, nz, e, mu, beta0, radius):
                counters[C_PAIR] += 1
                counters[C_TC] += elastic
                if log_len[0] < log.shape[0]:
                    r = log_len[0]
                    log[r, 0], log[r, 1] = t, kind
                    log[r, 2], log[r, 3] = min(g, k), max(g, k)
                    log_len[0] += 1
            _touched(g, t, count, t_last, pfrom)
            _touched(k, t, count, t_last, pfrom)
            for h in (g, k):
                predict(h, t, pos, vel, t_upd, count, pfrom, geom, params, gcell, head, nxt,
                        ncell, cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc)
                _heap_update(heap, hpos, ev_t, h)
            continue
        if kind == ph.EV_CELL:
            counters[C_CELL] += 1
            idx = _cell_index(gcell[g], ncell, periodic)
            _cell_remove(head, nxt, prv, g, idx)
            d = code >> 1
            gcell[g, d] += 1 if (code & 1) else -1
            _cell_insert(head, nxt, prv, g, _cell_index(gcell[g], ncell, periodic))
        elif kind == ph.EV_HORIZON:
            counters[C_HORIZON] += 1
        elif kind == ph.EV_NONE:
            return STATUS_OK, t_end
        else:   # wall, edge or piston
            _move(pos, vel, t_upd, g, t)
            e, elastic = ph.restitution_with_tc(eps_wall, t, t_last[g], t_last[g], tc)
            if kind == ph.EV_PISTON:
                zp, vp = ph.piston_state(t, code, geom)
                nz = -1.0 if code == 0 else 1.0
                hit = ph.collide_wall(vel, omega, g, 0.0, 0.0, nz, vp, e, mu, beta0, radius)
                counters[C_PISTON] += hit
            else:
                nx, ny, nz = ph.wall_normal(pos[g, 0], pos[g, 1], pos[g, 2], kind, code, geom)
                hit = ph.collide_wall(vel, omega, g, nx, ny, nz, 0.0, e, mu, beta0, radius)
                counters[C_WALL if kind == ph.EV_WALL else C_EDGE] += hit
            if hit:
                counters[C_TC] += elastic
                if log_len[0] < log.shape[0]:
                    r = log_len[0]
                    log[r, 0], log[r, 1], log[r, 2], log[r, 3] = t, kind, g, code
                    log_len[0] += 1
            _touched(g, t, count, t_last, pfrom)
        predict(g, t, pos, vel, t_upd, count, pfrom, geom, params, gcell, head, nxt, ncell,
                cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc)
        _heap_update(heap, hpos, ev_t, g)


@jit
def predict_all(t_now, pos, vel, t_upd, count, pfrom, geom, params, gcell, head, nxt, ncell,
                cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc, heap, hpos):
    """Predict every grain's event and build the heap."""
    for g in range(pos.shape[0]):
        predict(g, t_now, pos, vel, t_upd, count, pfrom, geom, params, gcell, head, nxt, ncell,
                cell_size, origin, periodic, ev_t, ev_type, ev_code, ev_pc)
    build_heap(heap, hpos, ev_t)
