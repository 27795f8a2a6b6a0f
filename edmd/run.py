"""The result of a simulation call: compartment fillings, transition counts and statistics."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def transition_counts(before: np.ndarray, after: np.ndarray, n_compartments: int) -> np.ndarray:
    """(K, K) counts of grains in compartment i at ``before`` and in j at ``after``."""
    k = n_compartments
    return np.bincount(before * k + after, minlength=k * k).reshape(k, k)


@dataclass(eq=False)
class Run:
    """Sampled observables of one :meth:`Simulation.run` call.

    Attributes
    ----------
    fillings : int array (n_samples + 1, K)
        Grains per compartment at each sample (period boundary); row 0 is the start.
    transitions : int array (n_samples, K, K)
        ``transitions[t, i, j]``: grains in compartment i at sample t and in j at sample t + 1.
    times : float array (n_samples + 1,) [s]
        Sample times.
    stats : dict
        What happened during the call: events, collisions (grain-grain), wall_collisions,
        piston_collisions, tc_collisions, wall_time_s, events_per_s, ...
    kinetic_energy : float array (n_samples + 1,) [J]
        Kinetic energy (translation and rotation) at each sample.
    metadata : dict
        Parameters of the container, grains and engine, seed.
    """

    fillings: np.ndarray
    transitions: np.ndarray
    times: np.ndarray
    stats: dict
    kinetic_energy: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        """Number of samples after the start."""
        return len(self.fillings) - 1

    @property
    def n_compartments(self) -> int:
        """Number K of compartments."""
        return self.fillings.shape[1]

    @property
    def n_grains(self) -> int:
        """Number of grains."""
        return int(self.fillings[0].sum())

    def __repr__(self) -> str:
        return (f"Run(n_grains={self.n_grains}, n_samples={self.n_samples}, "
                f"K={self.n_compartments}, final fillings={self.fillings[-1].tolist()}, "
                f"events={self.stats.get('events')})")

    def save(self, path) -> None:
        """Write this run (no checkpoint, no snapshots) to an HDF5 run file (:mod:`edmd.io`);
        its container, grains, engine and seed come from :attr:`metadata`."""
        from .io import save_run
        save_run(path, self)

    @classmethod
    def load(cls, path) -> "Run":
        """The run recorded in an HDF5 run file (verified; see :func:`edmd.io.read_run_file`)."""
        from .io import load
        return load(path)

    def plot(self, ax=None):
        """Fillings against t / T with the homogeneous filling N / K (:func:`edmd.plot.fillings`);
        returns the Axes."""
        from .plot import fillings
        return fillings(self, ax)
