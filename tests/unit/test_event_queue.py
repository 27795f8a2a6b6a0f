"""The calendar queue of the event scheduler against a plain minimum over all keys."""
import numpy as np
import pytest

from edmd.engines.event import queue as q


def keyed(n, rng, now):
    """Keys of n grains after ``now``: mostly near, some far (overflow), some infinite."""
    t = now + rng.exponential(1.0, n)
    far = rng.random(n) < 0.05
    t[far] = now + 1e3 * (1 + rng.random(far.sum()))
    t[rng.random(n) < 0.02] = np.inf
    cr = np.full(n, np.inf)
    return t, cr


@pytest.mark.parametrize("n", [1, 2, 7, 64, 1000])
def test_top_is_always_the_earliest_key(n):
    rng = np.random.default_rng(n)
    t, cr = keyed(n, rng, 0.0)
    Q = q.new_queue(n)
    q.rebuild(Q, t, cr)
    now = 0.0
    for step in range(3000):
        g, key = q.top(Q, t, cr)
        keys = np.minimum(t, cr)
        assert key == keys.min()
        if g < 0:                                  # no grain has an event left
            assert np.all(np.isinf(keys))
            break
        assert keys[g] == key and key >= now
        now = key
        # the popped grain gets a new key; now and then a crossing key or an infinite one
        u = rng.random()
        if u < 0.3:
            cr[g], t[g] = now + rng.exponential(0.2), np.inf
        elif u < 0.33:
            t[g], cr[g] = np.inf, np.inf
        elif u < 0.4:
            t[g], cr[g] = now + 1e3 * rng.random(), np.inf
        else:
            t[g], cr[g] = now + rng.exponential(1.0), np.inf
        q.reschedule(Q, g, t, cr)
        # another grain's event changes too (a collision partner): any slot, any new key
        h = int(rng.integers(n))
        t[h] = now + (0.0 if rng.random() < 0.1 else rng.exponential(1.0))
        q.reschedule(Q, h, t, cr)
        if step % 500 == 499:                      # the width is retuned between advances
            q.rebuild(Q, t, cr)
        size, listed, far = (Q.istate[q.Q_HEAP_SIZE], Q.istate[q.Q_LISTED],
                             Q.istate[q.Q_FAR])
        assert size + listed + far == n


def test_queue_of_infinite_keys_is_empty():
    t, cr = np.full(5, np.inf), np.full(5, np.inf)
    Q = q.new_queue(5)
    q.rebuild(Q, t, cr)
    assert q.top(Q, t, cr) == (-1, np.inf)
