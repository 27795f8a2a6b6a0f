"""Initial states: uniform random non-overlapping positions and isotropic velocities."""
from __future__ import annotations

import math

import numpy as np

from . import layout as lay
from . import physics as ph
from . import surfaces as sf
from ._jit import jit
from .params import ParameterError, mixture_of


@jit
def _accept_non_overlapping(cand, radius, kind, wanted, lo, cell, ncell, periodic, box, out):
    """Random sequential addition: accept candidates in order unless they overlap an accepted
    one (contact at the sum of the two radii ``radius`` [m]) or their kind has its ``wanted``
    number already.

    Returns the number accepted (<= wanted.sum()) written to ``out``.
    """
    head = np.full(ncell[0] * ncell[1] * ncell[2], -1, np.int64)
    nxt = np.full(cand.shape[0], -1, np.int64)
    need = wanted.copy()
    n, n_wanted = 0, wanted.sum()
    for c in range(cand.shape[0]):
        if n == n_wanted:
            break
        if need[kind[c]] == 0:
            continue
        ci = np.empty(3, np.int64)
        for d in range(3):
            ci[d] = min(int((cand[c, d] - lo[d]) / cell[d]), ncell[d] - 1)
        ok = True
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    a, b, e = ci[0] + ox, ci[1] + oy, ci[2] + oz
                    if periodic:
                        a, b, e = a % ncell[0], b % ncell[1], e % ncell[2]
                    elif a < 0 or b < 0 or e < 0 or a >= ncell[0] or b >= ncell[1] or e >= ncell[2]:
                        continue
                    k = head[(e * ncell[1] + b) * ncell[0] + a]
                    while k >= 0 and ok:
                        dx = cand[k, 0] - cand[c, 0]
                        dy = cand[k, 1] - cand[c, 1]
                        dz = cand[k, 2] - cand[c, 2]
                        if periodic:
                            dx = ph.min_image(dx, box, 1.0 / box)
                            dy = ph.min_image(dy, box, 1.0 / box)
                            dz = ph.min_image(dz, box, 1.0 / box)
                        sigma = radius[c] + radius[k]
                        if dx * dx + dy * dy + dz * dz < sigma * sigma:
                            ok = False
                        k = nxt[k]
        if ok:
            idx = (ci[2] * ncell[1] + ci[1]) * ncell[0] + ci[0]
            nxt[c] = head[idx]
            head[idx] = c
            out[n] = c
            n += 1
            need[kind[c]] -= 1
    return n


def _free_points(container, radius, rng, n, region):
    """n uniform points of ``region`` ((lo, hi) boxes) at least a radius from every surface
    (pistons at their mean positions: a start is at a period boundary)."""
    lo, hi = region
    pts = np.empty((0, 3))
    g = container.kernel_array()
    half, mid = lay.piston_distance(g) / 2, lay.z_mid(g)
    while len(pts) < n:
        p = lo + (hi - lo) * rng.random((2 * n + 16, 3))
        p = p[sf.clearances(p, g, mid - half, mid + half) >= radius * (1 + 1e-9)]
        pts = np.concatenate([pts, p])
    return pts[:n]


def random_positions(container, grains, rng, fillings=None) -> np.ndarray:
    """Uniform random non-overlapping positions (n, 3) [m] at a period boundary (phase 0).

    ``grains`` is a Grains or a Mixture: the species are placed largest first (random
    sequential addition), and the positions returned in the grains' order (species by
    species). ``fillings`` gives the number of grains in each compartment: (K,) for one
    species, (K, n_species) for a mixture; ``None`` spreads them uniformly over the whole
    container.
    """
    mix = mixture_of(grains)
    ns, r_max = mix.n_species, mix.largest_radius
    g = container.kernel_array()
    margin = r_max * (1 + 1e-9)
    counts = np.array(mix.counts)
    if lay.is_box(g):
        regions = [((np.zeros(3), np.full(3, lay.size_x(g))), counts)]
    else:
        half, mid = lay.piston_distance(g) / 2 - margin, lay.z_mid(g)
        if fillings is None:
            lx, ly = container.extent
            regions = [((np.array([margin, margin, mid - half]),
                         np.array([lx - margin, ly - margin, mid + half])), counts)]
        else:
            K = container.n_compartments
            given = np.asarray(fillings)
            if given.shape == (K,) and ns == 1:
                given = given[:, None]
            if given.shape != (K, ns) or (given < 0).any() or \
                    (given.sum(axis=0) != counts).any():
                shape = f"{K}" if ns == 1 else f"{K} x {ns} (compartments x species)"
                raise ParameterError(f"fillings={np.asarray(fillings).tolist()} must be {shape} "
                                     f"non-negative integers summing to the counts {mix.counts}")
            regions = []
            for (lo, hi), m in zip(container.compartment_boxes, given):
                regions.append(((np.array([lo[0] + margin, lo[1] + margin, max(lo[2], mid - half)]),
                                 np.array([hi[0] - margin, hi[1] - margin, min(hi[2], mid + half)])),
                                m.astype(np.int64)))
    order = sorted(range(ns), key=lambda s: -mix.species[s].radius)      # largest first
    radii = np.array([sp.radius for sp in mix.species])
    out = [[] for _ in range(ns)]
    for region, wanted in regions:
        m = int(wanted.sum())
        if m == 0:
            continue
        lo, hi = region
        cell = np.full(3, 2 * r_max)
        ncell = np.maximum(((hi - lo) // cell).astype(np.int64), 1)
        cell = (hi - lo) / ncell
        periodic = lay.is_box(g)
        chosen = None
        for attempt in range(8):
            blocks = [(s, _free_points(container, radii[s], rng, 4 * int(wanted[s]) * (attempt + 1),
                                       region)) for s in order if wanted[s] > 0]
            cand = np.concatenate([b for _, b in blocks])
            kind = np.concatenate([np.full(len(b), s, np.int64) for s, b in blocks])
            idx = np.empty(m, np.int64)
            got = _accept_non_overlapping(cand, radii[kind], kind, wanted.astype(np.int64), lo,
                                          cell, ncell, periodic, lay.size_x(g), idx)
            if got == m:
                chosen = idx
                break
        if chosen is None:
            raise ParameterError(f"could not place {m} grains without overlap; lower n_grains")
        for s in range(ns):
            out[s].append(cand[chosen[kind[chosen] == s]])
    return np.concatenate([p for s in range(ns) for p in out[s]])


def random_velocities(n, scale, rng, zero_momentum=False, masses=None) -> np.ndarray:
    """Isotropic Gaussian velocities (n, 3) [m/s] with rms speed ``scale``, the same
    distribution for every grain (in a mixture the temperatures m <v^2>/3 of the species then
    start in the ratio of their masses). ``zero_momentum`` removes the centre-of-mass velocity
    (weighted by ``masses`` [kg], (n,), when given: a mixture's)."""
    v = rng.normal(0.0, scale / math.sqrt(3.0), size=(n, 3))
    if zero_momentum and n > 1:
        if masses is None:
            v -= v.mean(axis=0)
        else:
            m = np.asarray(masses, dtype=float)
            v -= (m[:, None] * v).sum(axis=0) / m.sum()
    return v
