"""The friendly front: a :class:`Simulation` owns a container, grains, an engine and the RNG."""
from __future__ import annotations

import dataclasses
import math
import sys
import time as _time

import numpy as np

from .geometry import PeriodicBox, SpaceGrainsCell
from .initial import random_positions, random_velocities
from .params import INERTIA_FACTOR, Grains
from .run import Run, transition_counts


def _engine_class(engine):
    if not isinstance(engine, str):
        return engine
    if engine == "event":
        from .event_engine import EventEngine
        return EventEngine
    if engine == "oracle":
        from .oracle import OracleEngine
        return OracleEngine
    if engine == "soft":
        from .soft_engine import SoftEngine
        return SoftEngine
    raise ValueError(f"engine={engine!r} is not known: engine must be 'event', 'soft' or "
                     "'oracle' (or an engine class)")


class Simulation:
    """Grains in a container, advanced by an engine.

    Parameters
    ----------
    container : SpaceGrainsCell or PeriodicBox
        The geometry.
    grains : Grains
        The grain parameters.
    seed : int or numpy.random.Generator, optional
        Seed of the initial state.
    engine : {"event", "soft", "oracle"} or class
        "event" (default) is the event-driven hard-sphere engine, "soft" the soft-sphere
        reference, "oracle" the small pure-Python event-driven engine used in tests.
    fillings : sequence of int, optional
        Grains per compartment at the start (default: uniform over the whole container).
    positions, velocities, angular_velocities : (n, 3) arrays, optional
        An explicit start [m, m/s, rad/s] instead of the random one.
    time : float [s]
        Start time (a period boundary for a random start).
    engine_options : dict
        Extra keyword arguments of the engine class.
    """

    def __init__(self, container, grains: Grains, *, seed=None, engine="event", fillings=None,
                 positions=None, velocities=None, angular_velocities=None, time=0.0,
                 engine_options=None):
        if not isinstance(container, (SpaceGrainsCell, PeriodicBox)):
            raise ValueError(f"container={container!r} must be a SpaceGrainsCell or PeriodicBox")
        if not isinstance(grains, Grains):
            raise ValueError(f"grains={grains!r} must be an edmd.Grains")
        container.check_grains(grains)
        cls = _engine_class(engine)
        self.container, self.grains, self.seed = container, grains, seed
        self.rng = np.random.default_rng(seed)
        n = grains.n_grains
        if positions is None:
            positions = random_positions(container, grains, self.rng, fillings)
        if velocities is None:
            velocities = random_velocities(n, container.velocity_scale, self.rng,
                                           zero_momentum=isinstance(container, PeriodicBox))
        for name, arr in (("positions", positions), ("velocities", velocities),
                          ("angular_velocities", angular_velocities)):
            if arr is not None and np.shape(arr) != (n, 3):
                raise ValueError(f"{name} has shape {np.shape(arr)}: it must be ({n}, 3)")
        self.engine = cls(container, grains, positions, velocities, angular_velocities,
                          time=time, **(engine_options or {}))

    # -- state -----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Current time [s]."""
        return self.engine.time

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) positions at :attr:`time` [m]."""
        return self.engine.positions

    @property
    def velocities(self) -> np.ndarray:
        """(n, 3) velocities at :attr:`time` [m/s]."""
        return self.engine.velocities

    @property
    def angular_velocities(self) -> np.ndarray:
        """(n, 3) angular velocities at :attr:`time` [rad/s]."""
        return self.engine.angular_velocities

    def compartments(self) -> np.ndarray:
        """Compartment index of every grain at :attr:`time`."""
        return self.container.compartment_of(self.positions)

    def fillings(self) -> np.ndarray:
        """Grains per compartment at :attr:`time`."""
        return np.bincount(self.compartments(), minlength=self.container.n_compartments)

    def kinetic_energy(self) -> float:
        """Kinetic energy of translation and rotation [J]."""
        g = self.grains
        v2 = float(np.sum(self.engine.vel**2))
        w2 = float(np.sum(self.engine.omega**2))
        return 0.5 * g.mass * v2 + 0.5 * INERTIA_FACTOR * g.mass * g.radius**2 * w2

    def metadata(self) -> dict:
        """Parameters of this simulation as plain values."""
        return {"container": type(self.container).__name__,
                **{f"container.{k}": v for k, v in dataclasses.asdict(self.container).items()},
                **{f"grains.{k}": v for k, v in dataclasses.asdict(self.grains).items()},
                "engine": self.engine.name, "seed": self.seed if isinstance(self.seed, int) else None,
                "period": self.container.period, "tc": self.grains.tc_for(self.container.impact_speed)}

    # -- running ---------------------------------------------------------------------------------
    def _sample_times(self, n_periods, duration):
        t0 = self.time
        if (n_periods is None) == (duration is None):
            raise ValueError("give exactly one of n_periods (int >= 0) and duration (>= 0 s)")
        period = self.container.period
        if n_periods is not None:
            if period is None:
                raise ValueError("n_periods needs a driven cell; give duration [s] for a box")
            if not (isinstance(n_periods, (int, np.integer)) and n_periods >= 0):
                raise ValueError(f"n_periods={n_periods!r} must be an integer >= 0")
            k0 = round(t0 / period)
            if abs(t0 - k0 * period) > 1e-9 * period:
                raise ValueError(f"n_periods needs a start on a period boundary (time={t0} s)")
            return (k0 + np.arange(1, n_periods + 1)) * period, (k0 + n_periods) * period
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration={duration!r} must be >= 0 [s]")
        t_end = t0 + duration
        if period is None:
            return np.array([t_end]) if duration > 0 else np.empty(0), t_end
        k = np.arange(math.floor(t0 / period + 1e-9) + 1, math.floor(t_end / period + 1e-9) + 1)
        return k * period, t_end

    def run(self, n_periods=None, *, duration=None, progress=None, callback=None) -> Run:
        """Advance by ``n_periods`` drive periods or by ``duration`` [s], sampling at every
        period boundary (a box samples only at the end).

        ``progress``: show a progress bar (default: when stderr is a terminal). ``callback``:
        called as ``callback(simulation, sample_index)`` after every sample.
        """
        samples, t_end = self._sample_times(n_periods, duration)
        K = self.container.n_compartments
        fillings = np.empty((len(samples) + 1, K), np.int64)
        transitions = np.empty((len(samples), K, K), np.int64)
        energy = np.empty(len(samples) + 1)
        times = np.concatenate([[self.time], samples])
        comp = self.compartments()
        fillings[0] = np.bincount(comp, minlength=K)
        energy[0] = self.kinetic_energy()
        before = dict(self.engine.stats)
        if progress is None:
            progress = sys.stderr.isatty()
        bar = None
        if progress and len(samples):
            from tqdm import tqdm
            bar = tqdm(total=len(samples), unit="T", dynamic_ncols=True)
        wall0 = _time.perf_counter()
        for s, t in enumerate(samples):
            self.engine.advance(t)
            new = self.compartments()
            fillings[s + 1] = np.bincount(new, minlength=K)
            transitions[s] = transition_counts(comp, new, K)
            energy[s + 1] = self.kinetic_energy()
            comp = new
            if bar is not None:
                ev = self.engine.stats["events"] - before["events"]
                bar.set_postfix(events_per_s=f"{ev / max(_time.perf_counter() - wall0, 1e-9):.3g}")
                bar.update()
            if callback is not None:
                callback(self, s + 1)
        if self.time < t_end:
            self.engine.advance(t_end)
        if bar is not None:
            bar.close()
        wall = _time.perf_counter() - wall0
        after = self.engine.stats
        stats = {key: after[key] - before[key] for key in after}
        stats["wall_time_s"] = wall
        stats["events_per_s"] = stats["events"] / wall if wall > 0 else float("nan")
        stats["simulated_time_s"] = float(t_end - times[0])
        return Run(fillings=fillings, transitions=transitions, times=times, stats=stats,
                   kinetic_energy=energy, metadata=self.metadata())
