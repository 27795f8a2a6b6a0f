"""The event calendar of the scheduler: a calendar queue over grains, compiled with numba.

Every grain holds one key, the time of its next event (the earlier of its main event and its
next cell crossing). Keys fall into buckets of ``width`` seconds: bucket ``b = floor(key /
width)``. The grains of the current bucket sit in a small 4-ary min-heap; those of the next
``nbuckets - 1`` buckets in doubly linked lists (one per bucket, circular indexing); later or
infinite keys in an overflow list, redistributed once per turn of the calendar. With a few
events per bucket every operation costs O(1) instead of a heap's O(log N) cache misses; the
order of the events is exactly the order of their keys (ties: heap order).

``rebuild`` fills the calendar from scratch and tunes the width to the current event rate
(about one event per bucket); the scheduler calls it at the start of every ``advance``.
"""
import math
from collections import namedtuple

import numpy as np

from ..._jit import jit, jit_inline
from ...physics import INF
from .linked_lists import INDEX, link, unlink

#: Arrays of the calendar: heap slots (``hkey``, ``heap``) and each grain's slot ``hpos``;
#: ``where[g]`` = -1 (in the heap) or the list g is in (a bucket, or ``nbuckets``: overflow);
#: ``bnext``/``bprev`` link the lists, ``bhead`` their heads; ``istate`` = (current bucket,
#: heap size, grains in bucket lists, grains in the overflow); ``fstate`` = (1 / width,).
QueueArrays = namedtuple("QueueArrays", "hkey heap hpos where bnext bprev bhead istate fstate")
Q_CURRENT, Q_HEAP_SIZE, Q_LISTED, Q_FAR = range(4)
IN_HEAP = -1
#: Mean number of events per bucket aimed at by :func:`rebuild`.
EVENTS_PER_BUCKET = 1.0
_FAR = 1 << 62                          # bucket number of keys too late to count in buckets


def new_queue(n: int) -> QueueArrays:
    """An empty calendar for n grains (nbuckets: the power of two at or above n)."""
    nb = 1 << max(int(n - 1).bit_length(), 1)
    return QueueArrays(np.empty(n), np.empty(n, INDEX), np.empty(n, INDEX), np.empty(n, INDEX),
                       np.empty(n, INDEX), np.empty(n, INDEX), np.full(nb + 1, -1, INDEX),
                       np.zeros(4, np.int64), np.ones(1))


# -- the heap of the current bucket ---------------------------------------------------------------
@jit_inline
def _place(Q, k, g, t):
    Q.heap[k] = g
    Q.hkey[k] = t
    Q.hpos[g] = k


@jit_inline
def _sift_up(Q, k, g, t):
    """Move grain g with key t from heap slot k towards the root."""
    while k > 0:
        p = (k - 1) >> 2
        if Q.hkey[p] <= t:
            break
        _place(Q, k, Q.heap[p], Q.hkey[p])
        k = p
    _place(Q, k, g, t)


@jit_inline
def _sift_down(Q, k, g, t):
    """Move grain g with key t from heap slot k towards the leaves."""
    n = Q.istate[Q_HEAP_SIZE]
    hkey = Q.hkey
    while True:
        c = 4 * k + 1
        if c >= n:
            break
        m, km = c, hkey[c]
        if c + 3 < n:                   # a full node: three selects, no jumps
            m1, k1 = (c + 1, hkey[c + 1]) if hkey[c + 1] < km else (m, km)
            m2, k2 = (c + 3, hkey[c + 3]) if hkey[c + 3] < hkey[c + 2] else (c + 2, hkey[c + 2])
            m, km = (m2, k2) if k2 < k1 else (m1, k1)
        else:
            for j in range(c + 1, n):
                if hkey[j] < km:
                    m, km = j, hkey[j]
        if km >= t:
            break
        _place(Q, k, Q.heap[m], km)
        k = m
    _place(Q, k, g, t)


@jit_inline
def _heap_push(Q, g, t):
    k = Q.istate[Q_HEAP_SIZE]
    Q.istate[Q_HEAP_SIZE] = k + 1
    Q.where[g] = IN_HEAP
    _sift_up(Q, k, g, t)


@jit_inline
def _heap_remove(Q, g):
    k = Q.hpos[g]
    n = Q.istate[Q_HEAP_SIZE] - 1
    Q.istate[Q_HEAP_SIZE] = n
    if k < n:
        last, t = Q.heap[n], Q.hkey[n]
        if t < Q.hkey[k]:
            _sift_up(Q, k, last, t)
        else:
            _sift_down(Q, k, last, t)


@jit_inline
def _key(keys_t, keys_cr, g):
    """Grain g's key: the earlier of its main event and its next cell crossing [s]."""
    return min(keys_t[g], keys_cr[g])


# -- bucket lists -----------------------------------------------------------------------------------
@jit_inline
def _bucket(Q, t):
    x = t * Q.fstate[0]
    return int(math.floor(x)) if x < 4e18 else _FAR


@jit_inline
def _list_insert(Q, g, b):
    link(Q.bhead, Q.bnext, Q.bprev, g, b)
    Q.where[g] = b
    Q.istate[Q_FAR if b == Q.bhead.shape[0] - 1 else Q_LISTED] += 1


@jit_inline
def _list_remove(Q, g):
    b = Q.where[g]
    unlink(Q.bhead, Q.bnext, Q.bprev, g, b)
    Q.istate[Q_FAR if b == Q.bhead.shape[0] - 1 else Q_LISTED] -= 1


@jit_inline
def _insert(Q, g, t):
    b = _bucket(Q, t)
    cur = Q.istate[Q_CURRENT]
    nb = Q.bhead.shape[0] - 1
    if b <= cur:
        _heap_push(Q, g, t)
    elif b - cur < nb:
        _list_insert(Q, g, b & (nb - 1))
    else:
        _list_insert(Q, g, nb)


@jit_inline
def _reinsert_list(Q, b, keys_t, keys_cr):
    """Detach list b and insert its grains anew (keys min(t, cr_t) of each)."""
    g = Q.bhead[b]
    Q.bhead[b] = -1
    while g >= 0:
        nxt = Q.bnext[g]
        Q.istate[Q_FAR if b == Q.bhead.shape[0] - 1 else Q_LISTED] -= 1
        _insert(Q, g, _key(keys_t, keys_cr, g))
        g = nxt


# -- the scheduler's interface -----------------------------------------------------------------------
@jit_inline
def reschedule(Q, g, keys_t, keys_cr):
    """Grain g's events changed: its key is now min(keys_t[g], keys_cr[g]) [s], never
    earlier than the clock."""
    key = _key(keys_t, keys_cr, g)
    if Q.where[g] == IN_HEAP:
        if _bucket(Q, key) <= Q.istate[Q_CURRENT]:
            k = Q.hpos[g]
            if key < Q.hkey[k]:
                _sift_up(Q, k, g, key)
            elif key > Q.hkey[k]:
                _sift_down(Q, k, g, key)
            return
        _heap_remove(Q, g)
    else:
        _list_remove(Q, g)
    _insert(Q, g, key)


@jit_inline
def top(Q, keys_t, keys_cr):
    """(grain, key) of the earliest event; (-1, inf) when no grain has an event."""
    nb = Q.bhead.shape[0] - 1
    while Q.istate[Q_HEAP_SIZE] == 0:
        if Q.istate[Q_LISTED] == 0:
            # only far keys left (if any): jump the calendar to the earliest of them
            g, first = Q.bhead[nb], INF
            while g >= 0:
                first = min(first, _key(keys_t, keys_cr, g))
                g = Q.bnext[g]
            if first == INF:
                return -1, INF
            Q.istate[Q_CURRENT] = _bucket(Q, first)
            _reinsert_list(Q, nb, keys_t, keys_cr)
            continue
        cur = Q.istate[Q_CURRENT] + 1
        Q.istate[Q_CURRENT] = cur
        if cur & (nb - 1) == 0:
            _reinsert_list(Q, nb, keys_t, keys_cr)
        _reinsert_list(Q, cur & (nb - 1), keys_t, keys_cr)
    return Q.heap[0], Q.hkey[0]


@jit
def rebuild(Q, keys_t, keys_cr):
    """Refill the calendar with every grain, key min(t, cr_t), width tuned to the event rate.

    The keys of N grains spread over about one mean time between two events of a grain,
    tau (twice their mean distance to the earliest): N events per tau, and the width is
    EVENTS_PER_BUCKET tau / N."""
    n = keys_t.shape[0]
    first, total, finite = INF, 0.0, 0
    for g in range(n):
        key = _key(keys_t, keys_cr, g)
        if key < INF:
            first = min(first, key)
            total += key
            finite += 1
    width = 0.0
    if finite > 0:
        width = EVENTS_PER_BUCKET * 2.0 * (total / finite - first) / finite
    Q.fstate[0] = 1.0 / width if width > 0.0 and 1.0 / width < INF else 1.0
    Q.bhead[:] = -1
    Q.istate[:] = 0
    Q.istate[Q_CURRENT] = _bucket(Q, first) if finite > 0 else 0
    for g in range(n):
        _insert(Q, g, _key(keys_t, keys_cr, g))
