"""What every engine shows of its grains: the state at :attr:`time` and cumulative counts.

Subclasses hold ``pos``, ``vel``, ``omega`` (n, 3) arrays, ``time`` [s], ``counters`` and a
``_count_names`` function turning the counters into the common ``stats`` dict.
"""
from __future__ import annotations

import numpy as np

from . import physics as ph


class Engine:
    """Base of the event-driven, oracle and soft-sphere engines."""

    name = ""

    def _current_positions(self) -> np.ndarray:
        return self.pos.copy()

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) positions at :attr:`time` [m] (folded into the box if periodic)."""
        return self._current_positions()

    @property
    def velocities(self) -> np.ndarray:
        """(n, 3) velocities [m/s]."""
        return self.vel.copy()

    @property
    def angular_velocities(self) -> np.ndarray:
        """(n, 3) angular velocities [rad/s]."""
        return self.omega.copy()

    @property
    def stats(self) -> dict:
        """Cumulative counts since the engine was built."""
        return self._count_names(self.counters)

    def metadata(self) -> dict:
        """The engine's derived parameters as plain values (SI units); none by default."""
        return {}


class LazyEngine(Engine):
    """An event-driven engine: each grain's position is stored at its own update time."""

    def _current_positions(self) -> np.ndarray:
        p = self.pos + self.vel * (self.time - self.t_upd)[:, None]
        return np.mod(p, self.geom[ph.G_LX]) if self.periodic else p
