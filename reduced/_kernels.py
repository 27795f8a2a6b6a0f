"""Numba kernels: the paper's flux formula (Eqs. 8-9) and the steps of the iterative model.

Kernels take arrays and scalars and write into preallocated outputs. They never seed or
create random generators: the stochastic kernels take the caller's
``numpy.random.Generator`` (numba supports Generator objects in nopython mode) and draw
from it in a documented order, the same order as the numpy code of the generic path.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _mirror(n, capacity):
    """Reduced filling m with p*_n = p_m, and dm/dn (Eq. 9 symmetrisation, held beyond 2 N_m)."""
    if n <= capacity:
        return n, 1.0
    if n <= 2.0 * capacity:
        return 2.0 * capacity - n, -1.0
    return 0.0, 0.0


@numba.njit(cache=True)
def paper_flux_value(n, c1, c2, rate_gas, rate_cluster, capacity):
    """F(n) = n p*_n with p_m = c1 exp(-rate_gas m) + c2 exp(-rate_cluster m)."""
    m, _ = _mirror(n, capacity)
    return n * (c1 * math.exp(-rate_gas * m) + c2 * math.exp(-rate_cluster * m))


@numba.njit(cache=True)
def paper_flux_derivative(n, c1, c2, rate_gas, rate_cluster, capacity):
    """F'(n) = p*_n + n dp*_n/dn (the left derivative at the breakpoints)."""
    m, dm = _mirror(n, capacity)
    gas = c1 * math.exp(-rate_gas * m)
    cluster = c2 * math.exp(-rate_cluster * m)
    return gas + cluster - n * dm * (rate_gas * gas + rate_cluster * cluster)


paper_flux_ufunc = numba.vectorize(["float64(float64, float64, float64, float64, float64, float64)"], cache=True)(
    paper_flux_value.py_func
)
paper_flux_derivative_ufunc = numba.vectorize(
    ["float64(float64, float64, float64, float64, float64, float64)"], cache=True
)(paper_flux_derivative.py_func)


# -- the iterative model ----------------------------------------------------------------
# A float64 exp that LLVM can vectorise (libm's exp is an opaque call): Cody-Waite range
# reduction x = k ln2 + r, |r| <= ln2/2, the Taylor polynomial of degree 13 (truncation
# error < 3e-16 relative), and 2^k built from its exponent bits. Within 1 ulp of libm's
# exp on [-708, 709].
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_FAST = {"nnan", "ninf", "nsz", "contract"}  # no reassociation: results do not depend on vector width


@numba.njit(cache=True, inline="always")
def _exp_polynomial(r):
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    return p * r + 1.0


@numba.njit(cache=True, fastmath=_FAST)
def exp_block(x, out, bits):
    """out[i] = exp(x[i]) for a 1-D block (vectorised); ``bits`` is int64 scratch of x's size."""
    for i in range(x.size):
        xi = min(max(x[i], -708.0), 709.0)
        k = math.floor(xi * _LOG2E + 0.5)
        out[i] = _exp_polynomial((xi - k * _LN2_HI) - k * _LN2_LO)
        bits[i] = (np.int64(k) + 1023) << 52
    scale = bits.view(np.float64)
    for i in range(x.size):
        out[i] *= scale[i]


@numba.njit(cache=True, fastmath=_FAST)
def _paper_flux_block(flat, flux_params, reduced_filling, gas, cluster, bits, out):
    """out = F(flat) (Eqs. 8-9) for a flat block of fillings, through :func:`exp_block`."""
    c1, c2, rate_gas, rate_cluster, capacity = flux_params
    for i in range(flat.size):
        m, _ = _mirror(flat[i], capacity)
        reduced_filling[i] = m
        gas[i] = -rate_gas * m
        cluster[i] = -rate_cluster * m
    exp_block(gas, gas, bits)
    exp_block(cluster, cluster, bits)
    for i in range(flat.size):
        out[i] = flat[i] * (c1 * gas[i] + c2 * cluster[i])


@numba.njit(cache=True, fastmath=_FAST)
def _apply_outflow(n, C, outflow):
    """n[r, i] += sum_j C[j, i] outflow[r, j]: Eq. (11) for every realisation."""
    R, K = n.shape
    for r in range(R):
        for i in range(K):
            inflow = 0.0
            for j in range(K):
                inflow += C[j, i] * outflow[r, j]
            n[r, i] += inflow


@numba.njit(cache=True, fastmath=_FAST)
def gaussian_outflow(n, flux, zeta, noisy, out):
    """Eq. (12): out = F + zeta sqrt(F (1 - F/n)) (variance clipped at 0), clipped to [0, n].

    All arrays have the same shape (C-contiguous); ``zeta`` holds standard normals and is
    read only if ``noisy`` (else out = F clipped).
    """
    flat_n, flat_f, flat_out, flat_z = n.reshape(-1), flux.reshape(-1), out.reshape(-1), zeta.reshape(-1)
    for i in range(flat_n.size):
        ni, f = flat_n[i], flat_f[i]
        if noisy and ni > 0.0:
            f += flat_z[i] * math.sqrt(max(f * (1.0 - f / ni), 0.0))
        flat_out[i] = min(max(f, 0.0), ni)


@numba.njit(cache=True)
def fill_standard_normal(rng, out):
    """Fill ``out`` (C order) with standard normals from the caller's ``numpy.random.Generator``.

    Draws the same numbers as ``rng.standard_normal(out.shape)``.
    """
    flat = out.reshape(-1)
    for i in range(flat.size):
        flat[i] = rng.standard_normal()


@numba.njit(cache=True)
def paper_real_steps(n, C, rng, noisy, flux_params, records, record_every, n_steps):
    """Advance ``n`` (R, K) in place by ``n_steps`` steps of Eqs. (11)-(12) with the paper's flux.

    ``rng`` is the caller's ``numpy.random.Generator`` (never seeded here). If ``noisy``,
    each step first draws the R x K standard normals of that step in C order (the numbers
    of ``rng.standard_normal((R, K))``), then applies Eq. (12) with the outflow clipped to
    [0, n_j]. Step t (1-based) is written to ``records[:, t // record_every]`` when
    ``t % record_every == 0``.
    """
    R, K = n.shape
    flat = n.reshape(-1)
    size = flat.size
    reduced_filling, gas, cluster = np.empty(size), np.empty(size), np.empty(size)
    bits = np.empty(size, np.int64)
    flux = np.empty((R, K))
    outflow = np.empty((R, K))
    zeta = np.zeros((R, K))
    for s in range(n_steps):
        _paper_flux_block(flat, flux_params, reduced_filling, gas, cluster, bits, flux.reshape(-1))
        if noisy:
            fill_standard_normal(rng, zeta)
        gaussian_outflow(n, flux, zeta, noisy, outflow)
        _apply_outflow(n, C, outflow)
        t = s + 1
        if t % record_every == 0:
            records[:, t // record_every] = n


@numba.njit(cache=True)
def binomial_split(counts, escape, conditional, rng, out):
    """One exact integer step: X_j ~ B(n_j, p_j), split among the targets by conditional binomials.

    ``counts`` (R, K) int64 fillings, ``escape`` (R, K) p_j in [0, 1], ``conditional``
    (K, K - 1) the share of what is left of X_j that goes to target j + 1 + k (mod K).
    Draw order (from the caller's Generator): all R x K outflows in C order, then for each
    k < K - 2 all R x K conditional binomials: the numbers of the numpy rule
    ``rng.binomial(counts, p)`` followed by ``rng.binomial(remaining, conditional[:, k])``.
    Writes the new fillings to ``out`` (R, K) int64.
    """
    R, K = counts.shape
    remaining = np.empty((R, K), np.int64)
    for r in range(R):
        for j in range(K):
            remaining[r, j] = rng.binomial(counts[r, j], escape[r, j])
            out[r, j] = counts[r, j] - remaining[r, j]
    for k in range(K - 1):
        for r in range(R):
            for j in range(K):
                if k == K - 2:
                    moved = remaining[r, j]
                else:
                    moved = rng.binomial(remaining[r, j], conditional[j, k])
                remaining[r, j] -= moved
                out[r, (j + 1 + k) % K] += moved


@numba.njit(cache=True)
def paper_binomial_steps(counts, C, conditional, rng, flux_params, records, record_every, n_steps):
    """``n_steps`` exact integer steps with the paper's flux; ``counts`` (R, K) int64 in place."""
    R, K = counts.shape
    size = R * K
    reduced_filling, gas, cluster = np.empty(size), np.empty(size), np.empty(size)
    bits = np.empty(size, np.int64)
    filling = np.empty((R, K))
    escape = np.empty((R, K))
    new = np.empty((R, K), np.int64)
    for s in range(n_steps):
        for r in range(R):
            for j in range(K):
                filling[r, j] = counts[r, j]
        _paper_flux_block(filling.reshape(-1), flux_params, reduced_filling, gas, cluster, bits, escape.reshape(-1))
        for r in range(R):
            for j in range(K):
                nj = filling[r, j]
                escape[r, j] = min(max(escape[r, j] / nj, 0.0), 1.0) if nj > 0.0 else 0.0
        binomial_split(counts, escape, conditional, rng, new)
        counts[:] = new
        t = s + 1
        if t % record_every == 0:
            for r in range(R):
                for j in range(K):
                    records[r, t // record_every, j] = counts[r, j]
