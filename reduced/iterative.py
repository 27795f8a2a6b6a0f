r"""The iterative model of the paper's Sec. V, Eqs. (11)-(12), for many realisations at once.

One step (one period) of

.. math:: n_i(t+1) = n_i(t) + \sum_j c_{ji} X_j(t),

with the outflow X_j of compartment j drawn by one of three rules (``noise``):

``"gaussian"``
    The paper's Eq. (12): X_j = F(n_j) + zeta sqrt(F(n_j) (1 - F(n_j)/n_j)), zeta a
    standard normal (variance clipped at 0). X_j is then clipped to [0, n_j], so a
    compartment never gives more grains than it holds and fillings never go negative;
    the clipping biases the mean slightly where F is within a few standard deviations of
    0 or n. Fillings are real numbers; the sum is conserved to rounding.
``"binomial"``
    Exact integers: X_j ~ B(n_j, F(n_j)/n_j), split among the targets k by a multinomial
    draw with probabilities c_jk (as successive conditional binomials). Fillings stay
    non-negative integers and their sum is conserved exactly. With more than two
    compartments the split adds variance that the Gaussian rule, which splits X_j
    deterministically, does not have.
``None``
    X_j = F(n_j) (clipped to [0, n_j]): the deterministic map, the Euler step of Eq. (11).

Randomness comes from one ``numpy.random.Generator`` built from ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _kernels
from .flux import PaperFlux, as_flux
from .matrices import validate_flux_matrix

__all__ = ["IterationResult", "iterate"]

_NOISES = ("gaussian", "binomial", None)
_CHUNK = 256  # steps of Gaussian numbers drawn at once


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class IterationResult:
    """Fillings of every realisation of the iterative model.

    Attributes
    ----------
    fillings : numpy.ndarray, (n_realisations, n_records, K), float
        Recorded fillings [grains]; record r is step ``r * record_every``, record 0 the start.
    noise : str or None
        The outflow rule used.
    record_every : int
        Steps between records.
    seed : int or None
        Seed of the generator.
    """

    fillings: np.ndarray
    noise: str | None
    record_every: int = 1
    seed: int | None = None

    @property
    def final(self) -> np.ndarray:
        """Last recorded fillings, (n_realisations, K) [grains]."""
        return self.fillings[:, -1]

    @property
    def steps(self) -> np.ndarray:
        """Step number of each record (periods)."""
        return np.arange(self.fillings.shape[1]) * self.record_every

    @property
    def n_total(self) -> np.ndarray:
        """Total grains of each realisation, (n_realisations,) [grains]."""
        return self.fillings[:, 0].sum(axis=1)

    def __repr__(self) -> str:
        r, m, k = self.fillings.shape
        return (
            f"IterationResult({r} realisations x {self.steps[-1]} steps x {k} compartments, "
            f"noise={self.noise!r}, seed={self.seed!r})"
        )

    def save(self, path) -> None:
        """Write to an ``.npz`` file."""
        np.savez(
            Path(path),
            fillings=self.fillings,
            noise=np.array("none" if self.noise is None else self.noise),
            record_every=self.record_every,
            seed=np.array(-1 if self.seed is None else self.seed),
        )

    @classmethod
    def load(cls, path) -> IterationResult:
        """Read a file written by :meth:`save`."""
        with np.load(Path(path)) as data:
            noise = str(data["noise"])
            seed = int(data["seed"])
            return cls(
                fillings=data["fillings"],
                noise=None if noise == "none" else noise,
                record_every=int(data["record_every"]),
                seed=None if seed < 0 else seed,
            )

    def plot(self, ax=None, *, realisations=(0,)):
        """n_i/N against time for some realisations (as the paper's Fig. 4).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
        realisations : sequence of int
            Which realisations to draw.

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        ax = plt.gca() if ax is None else ax
        for r in realisations:
            share = self.fillings[r] / self.fillings[r, 0].sum()
            for i in range(share.shape[1]):
                ax.plot(self.steps, share[:, i], lw=0.8, color=f"C{i}", label=f"n_{i}/N" if r == realisations[0] else None)
        ax.set_xlabel("t [periods]")
        ax.set_ylabel("$n_i/N$")
        ax.legend()
        return ax


def iterate(
    flux,
    flux_matrix,
    n0,
    *,
    n_steps: int,
    n_realisations: int = 1,
    noise: str | None = "gaussian",
    seed=None,
    record_every: int = 1,
) -> IterationResult:
    """Run the iterative model, Eqs. (11)-(12), vectorised over realisations.

    Parameters
    ----------
    flux : FluxFunction
        F(n) [grains/period].
    flux_matrix : array_like, (K, K)
        C (validated: c_ii = -1, shares >= 0, rows sum to 0).
    n0 : array_like, (K,) or (n_realisations, K)
        Initial fillings [grains]; one row is used for every realisation. Must be
        non-negative (integers for ``noise="binomial"``).
    n_steps : int
        Number of steps (periods).
    n_realisations : int
        Number of independent realisations.
    noise : {"gaussian", "binomial", None}
        Outflow rule, see the module docstring.
    seed : int, numpy.random.Generator or None
        Seed of (or) the random generator.
    record_every : int
        Keep every ``record_every``-th step (memory: ``8 n_realisations K n_steps /
        record_every`` bytes).

    Returns
    -------
    IterationResult

    Examples
    --------
    >>> import reduced
    >>> runs = reduced.iterate(reduced.example_paper_flux(), reduced.paper_flux_matrix(), [1050] * 4,
    ...                        n_steps=100, n_realisations=3, seed=0)
    >>> runs.fillings.shape
    (3, 101, 4)
    """
    flux = as_flux(flux)
    C = validate_flux_matrix(flux_matrix)
    K = C.shape[0]
    if noise not in _NOISES:
        raise ValueError(f"noise must be one of {_NOISES}, got {noise!r}")
    for name, value in (("n_steps", n_steps), ("n_realisations", n_realisations), ("record_every", record_every)):
        if int(value) != value or value < (0 if name == "n_steps" else 1):
            raise ValueError(f"{name} must be an integer >= {0 if name == 'n_steps' else 1}, got {value!r}")
    n = np.array(np.broadcast_to(np.asarray(n0, dtype=float), (n_realisations, K)))
    if np.any(n < 0) or not np.all(np.isfinite(n)):
        raise ValueError(f"n0 must be finite and >= 0, got {np.asarray(n0)}")
    if noise == "binomial" and not np.array_equal(n, np.round(n)):
        raise ValueError("n0 must hold integers for noise='binomial'")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    seed_value = seed if isinstance(seed, int) else None

    records = np.empty((n_realisations, n_steps // record_every + 1, K))
    records[:, 0] = n
    if noise != "binomial" and isinstance(flux, PaperFlux):
        _paper_real_steps(flux, C, n, rng, noise, n_steps, records, record_every)
    else:
        step = _binomial_step(flux, C, rng) if noise == "binomial" else _real_step(flux, C, rng, noise, n_realisations, n_steps)
        for t in range(1, n_steps + 1):
            n = step(n, t)
            if t % record_every == 0:
                records[:, t // record_every] = n
    return IterationResult(fillings=records, noise=noise, record_every=record_every, seed=seed_value)


def _paper_real_steps(flux, C, n, rng, noise, n_steps, records, record_every):
    """Fast path for :class:`PaperFlux`: the numba kernel, Gaussian numbers drawn in chunks."""
    zeta = np.empty((n.shape[0], min(_CHUNK, n_steps), n.shape[1]) if noise == "gaussian" else (0, 0, 0))
    for t0 in range(0, n_steps, _CHUNK):
        steps = min(_CHUNK, n_steps - t0)
        if noise == "gaussian":
            _kernels.fill_standard_normal(rng, zeta)
        _kernels.paper_real_steps(n, C, zeta, noise == "gaussian", flux.kernel_params, records, record_every, t0, steps)


def _real_step(flux, C, rng, noise, n_realisations, n_steps):
    """Step of the real-valued rules for any flux (numpy); same random stream as the kernel."""
    K = C.shape[0]
    zeta = np.empty((n_realisations, min(_CHUNK, n_steps), K) if noise == "gaussian" else (0, 0, 0))

    def step(n, t):
        outflow = flux(n)
        if noise == "gaussian":
            if (t - 1) % _CHUNK == 0:
                _kernels.fill_standard_normal(rng, zeta)
            with np.errstate(invalid="ignore", divide="ignore"):
                variance = np.where(n > 0, outflow * (1.0 - outflow / n), 0.0)
            outflow = outflow + zeta[:, (t - 1) % _CHUNK] * np.sqrt(np.maximum(variance, 0.0))
        np.clip(outflow, 0.0, n, out=outflow)
        return n + outflow @ C

    return step


def _binomial_step(flux, C, rng):
    """Step of the exact integer rule: binomial outflow, multinomial split."""
    K = C.shape[0]
    # Targets of compartment j in the order j + 1, j + 2, ... (mod K); conditional shares.
    offsets = np.arange(1, K)
    shares = C[np.arange(K)[:, None], (np.arange(K)[:, None] + offsets[None, :]) % K]  # (K, K - 1)
    remaining_share = np.cumsum(shares[:, ::-1], axis=1)[:, ::-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        conditional = np.where(remaining_share > 0, shares / remaining_share, 0.0).clip(0.0, 1.0)

    def step(n, t):
        with np.errstate(invalid="ignore", divide="ignore"):
            p = np.where(n > 0, flux(n) / n, 0.0).clip(0.0, 1.0)
        counts = n.astype(np.int64)
        remaining = rng.binomial(counts, p)
        new = counts - remaining
        for k, offset in enumerate(offsets):
            moved = remaining if k == K - 2 else rng.binomial(remaining, conditional[:, k])
            remaining = remaining - moved
            new += np.roll(moved, offset, axis=1)
        return new.astype(float)

    return step
