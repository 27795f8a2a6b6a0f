"""Analyses of grain configurations: the Kolmogorov-Smirnov clustering test (paper Fig. 1).

The paper detects clustering with a Kolmogorov-Smirnov (KS) test of the grain positions along
the piston axis against a uniform law. Here the law is uniform between the two pistons'
positions *at that instant*: z is mapped to u = (z - z_bottom(t)) / (z_top(t) - z_bottom(t))
and D = sup |F_n(u) - u| is the one-sample KS statistic.

The textbook critical value 1.36 / sqrt(n) (5 %) rejects even a driven gas in this cell (at
phase 0 both pistons move inward at full speed and push dense layers ahead of them), so the
raw D is used with a threshold, :data:`DEFAULT_THRESHOLD` = 0.2, between the driven gas of
smooth spheres (D = 0.09-0.15, up to 0.175 at eps = 0.8 and a few hundred grains) and the two
kinds of cluster: a slab bouncing between the pistons (D = 0.5-0.8) and a cluster resting in
the middle of the gap, which rough grains form (D = 0.24-0.35); with friction the gas turns
into the resting cluster continuously and 0.2 is the middle of that crossover. Measured over
eps = 0.8-0.95, mu = 0-0.5 in one compartment (``paper_checks/onset.py`` gives the numbers;
the former 0.3 lay inside the resting cluster's range and missed it).

A one-compartment cluster can be a dense slab bouncing between the pistons with period 2T
rather than a cluster resting in the middle; the mean |<z>| at phase 0 (the centre of mass of
the grains, in units of the gap) tells them apart: about 0 for a central cluster or a gas,
large for a slab near a piston.

>>> import numpy as np
>>> import edmd
>>> cell = edmd.SpaceGrainsCell(width=15e-3, piston_distance=25e-3, partition_height=0,
...                             compartments=(1, 1))
>>> rng = np.random.default_rng(0)
>>> pos = np.column_stack([rng.uniform(0, 15e-3, 2000), rng.uniform(0, 15e-3, 2000),
...                        rng.uniform(-12.5e-3, 12.5e-3, 2000)])
>>> ks = KSClustering().compute(pos, 0.0, cell)
>>> ks.statistic < 0.05, ks.clustered
(True, False)
"""
from __future__ import annotations

import numpy as np

from .params import ParameterError

__all__ = ["DEFAULT_THRESHOLD", "KSClustering", "ks_uniform_statistic", "mean_abs_height", "reduced_heights"]

#: Threshold on the raw KS statistic D between a driven gas (0.09-0.175) and a cluster
#: (resting: 0.24-0.35, bouncing slab: 0.5-0.8); see the module docstring.
DEFAULT_THRESHOLD = 0.2


def ks_uniform_statistic(u) -> float:
    """One-sample KS statistic D of samples ``u`` against the uniform law on [0, 1].

    Parameters
    ----------
    u : array_like
        Samples (dimensionless); values outside [0, 1] are clipped.

    Returns
    -------
    float
        D = sup_x |F_n(x) - x|, NaN for an empty sample.

    >>> round(ks_uniform_statistic([0.5]), 3)
    0.5
    """
    u = np.sort(np.clip(np.asarray(u, dtype=float).ravel(), 0.0, 1.0))
    n = u.size
    if n == 0:
        return float("nan")
    k = np.arange(1, n + 1)
    return float(max(np.max(k / n - u), np.max(u - (k - 1) / n)))


def reduced_heights(positions, time: float, cell) -> np.ndarray:
    """u = (z - z_bottom(t)) / (z_top(t) - z_bottom(t)) of each grain (dimensionless).

    Parameters
    ----------
    positions : (n, 3) array [m]
    time : float [s]
        Time of the configuration (sets the piston positions).
    cell : SpaceGrainsCell
    """
    zb, zt = cell.piston_positions(time)
    return (np.asarray(positions)[:, 2] - float(zb)) / (float(zt) - float(zb))


class KSClustering:
    """KS clustering test of one configuration, per compartment and for the whole cell.

    Parameters
    ----------
    threshold : float
        Raw D above which a set of grains counts as clustered (dimensionless); default
        :data:`DEFAULT_THRESHOLD`.
    min_grains : int
        Compartments with fewer grains get D = NaN (too few for a meaningful test).

    Examples
    --------
    See the module docstring.
    """

    def __init__(self, threshold: float = DEFAULT_THRESHOLD, min_grains: int = 20):
        if not 0 < threshold < 1:
            raise ParameterError(f"threshold={threshold!r} must lie in (0, 1)")
        if not (int(min_grains) == min_grains and min_grains >= 1):
            raise ParameterError(f"min_grains={min_grains!r} must be an integer >= 1")
        self.threshold = float(threshold)
        self.min_grains = int(min_grains)
        self._result = None

    def compute(self, positions, time: float, cell) -> "KSClustering":
        """Compute D and the centre of mass for ``positions`` [m] at ``time`` [s]; returns self."""
        positions = np.asarray(positions, dtype=float)
        u = reduced_heights(positions, time, cell)
        comp = cell.compartment_of(positions)
        K = cell.n_compartments
        d_comp = np.full(K, np.nan)
        z_comp = np.full(K, np.nan)
        for c in range(K):
            uc = u[comp == c]
            if uc.size >= self.min_grains:
                d_comp[c] = ks_uniform_statistic(uc)
                z_comp[c] = float(np.mean(uc) - 0.5)
        self._result = {"statistic": ks_uniform_statistic(u), "compartment_statistics": d_comp,
                        "mean_height": float(np.mean(u) - 0.5) if u.size else float("nan"),
                        "compartment_mean_heights": z_comp, "time": float(time)}
        return self

    def _get(self, key):
        if self._result is None:
            raise AttributeError("call compute(positions, time, cell) first")
        return self._result[key]

    @property
    def statistic(self) -> float:
        """D of all grains of the cell (dimensionless)."""
        return self._get("statistic")

    @property
    def compartment_statistics(self) -> np.ndarray:
        """D of each compartment, (K,), NaN where fewer than ``min_grains`` grains."""
        return self._get("compartment_statistics")

    @property
    def mean_height(self) -> float:
        """<u> - 1/2: centre of mass along z in units of the gap (dimensionless, in [-1/2, 1/2])."""
        return self._get("mean_height")

    @property
    def compartment_mean_heights(self) -> np.ndarray:
        """<u> - 1/2 of each compartment, (K,)."""
        return self._get("compartment_mean_heights")

    @property
    def clustered(self) -> bool:
        """Whether the whole-cell D is above the threshold."""
        return bool(self.statistic > self.threshold)

    @property
    def clustered_compartments(self) -> np.ndarray:
        """(K,) bool: compartments whose D is above the threshold."""
        with np.errstate(invalid="ignore"):
            return self.compartment_statistics > self.threshold

    def __repr__(self) -> str:
        if self._result is None:
            return f"KSClustering(threshold={self.threshold}, not computed)"
        return (f"KSClustering(D={self.statistic:.3f}, threshold={self.threshold}, "
                f"clustered={self.clustered}, mean height={self.mean_height:+.3f})")


def mean_abs_height(snapshots_u) -> float:
    """Mean over frames of |<u> - 1/2|, from a list of reduced-height arrays (dimensionless)."""
    return float(np.mean([abs(np.mean(u) - 0.5) for u in snapshots_u]))
