"""The engine's arrays moved into one huge-page block: same values, disjoint, aligned, C order."""
from collections import namedtuple

import numpy as np

import edmd
from edmd.engines.event.huge_pages import HUGE_PAGE, on_huge_pages

Pair = namedtuple("Pair", "a b n")


def _check_block(n):
    rng = np.random.default_rng(n)
    first = Pair(rng.random((n, 3)), rng.integers(0, 9, n), 7)
    second = Pair(rng.random(n), np.full(2 * n + 1, -1, np.int64), "x")
    moved = on_huge_pages(first, second)
    assert [type(g) for g in moved] == [Pair, Pair]
    arrays = []
    for old, new in zip((first, second), moved):
        assert new.n == old.n
        for a, b in zip(old[:2], new[:2]):
            assert b.dtype == a.dtype and b.shape == a.shape and b.flags.c_contiguous
            assert b.flags.writeable and b.ctypes.data % 64 == 0
            np.testing.assert_array_equal(a, b)
            arrays.append(b)
    for i, a in enumerate(arrays):          # disjoint: writing one leaves the others intact
        before = [b.copy() for b in arrays]
        a[...] = 3
        for j, b in enumerate(arrays):
            if j != i:
                np.testing.assert_array_equal(b, before[j])
    return arrays


def test_small_and_large_blocks():
    _check_block(10)
    arrays = _check_block(HUGE_PAGE // 8)          # a block of several huge pages
    assert arrays[0].ctypes.data % HUGE_PAGE == 0


def test_engine_arrays_live_in_the_block():
    sim = edmd.Simulation(edmd.PeriodicBox(length=0.01), edmd.Grains(n_grains=50), seed=3)
    eng = sim.engine
    assert eng.pos is eng.S.pos and eng.vel is eng.S.vel and eng.t_upd is eng.S.t_upd
    starts = sorted(a.ctypes.data for grp in (eng.S, eng.C, eng.E, eng.Q) for a in grp)
    assert starts[-1] - starts[0] < 1 << 20        # one block, not scattered allocations
    e0 = sim.kinetic_energy()
    sim.run(duration=0.01, progress=False)
    assert sim.kinetic_energy() < e0                # inelastic gas cools
