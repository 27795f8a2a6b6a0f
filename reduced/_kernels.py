"""Numba kernels: the paper's flux formula (Eqs. 8-9) and the real-valued iterative step.

Kernels take arrays and scalars, write into preallocated outputs and draw no random
numbers: the Gaussian variates are drawn by the caller's ``numpy.random.Generator``.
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


@numba.njit(cache=True)
def fill_standard_normal(rng, out):
    """Fill ``out`` with standard normals from the caller's ``numpy.random.Generator``."""
    flat = out.reshape(-1)
    for i in range(flat.size):
        flat[i] = rng.standard_normal()


@numba.njit(cache=True, parallel=True)
def paper_real_steps(n, C, zeta, noisy, flux_params, records, record_every, t0, n_steps):
    """Advance ``n`` (R, K) in place by ``n_steps`` steps of Eqs. (11)-(12) with the paper's flux.

    If ``noisy``, ``zeta[r, s, j]`` (standard normals, shape (R, >= n_steps, K)) perturbs the
    outflow of compartment j at step s (Eq. 12); the outflow is clipped to [0, n_j].
    Step ``t = t0 + s + 1`` is written to ``records[:, t // record_every]`` when
    ``t % record_every == 0``. Realisations run in parallel threads.
    """
    c1, c2, rate_gas, rate_cluster, capacity = flux_params
    n_realisations, K = n.shape
    for r in numba.prange(n_realisations):
        outflow = np.empty(K)
        state = n[r].copy()
        for s in range(n_steps):
            for j in range(K):
                nj = state[j]
                f = paper_flux_value(nj, c1, c2, rate_gas, rate_cluster, capacity)
                if noisy and nj > 0.0:
                    v = f * (1.0 - f / nj)
                    if v > 0.0:
                        f += zeta[r, s, j] * math.sqrt(v)
                outflow[j] = min(max(f, 0.0), nj)
            for i in range(K):
                inflow = 0.0
                for j in range(K):
                    inflow += C[j, i] * outflow[j]
                state[i] += inflow
            t = t0 + s + 1
            if t % record_every == 0:
                records[r, t // record_every] = state
        n[r] = state
