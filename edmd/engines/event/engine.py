"""The event-driven engine: arrays, cells and the compiled scheduler behind a small Python class."""
from __future__ import annotations

import math

import numpy as np

from ... import layout as lay
from ... import physics as ph
from ...params import ParameterError, mixture_of
from .. import cells
from ..base import LazyEngine
from . import kernel as k
from .huge_pages import on_huge_pages
from .linked_lists import INDEX
from .queue import new_queue

#: Events of one slice of the compiled loop (a fraction of a second) between two returns to
#: Python, where a Ctrl-C is taken and a long run's cost is watched.
SLICE_EVENTS = 1 << 21

#: Cell coordinate (in cells from the origin) beyond which a grain in a periodic box is moved
#: back by whole boxes: positions and cells are unwrapped, and cells are INDEX (int32).
FOLD_CELLS = int(np.iinfo(INDEX).max // 2)


class StalledRunError(RuntimeError):
    """Events keep coming without the clock moving (e.g. a collapse the TC rule cannot stop)."""


def _counter_dict(c: np.ndarray) -> dict:
    """The common ``stats`` of the event-driven engines' counters."""
    return {"events": int(c[k.C_EVENTS]), "collisions": int(c[k.C_PAIR]),
            "wall_collisions": int(c[k.C_WALL] + c[k.C_EDGE]),
            "edge_collisions": int(c[k.C_EDGE]), "piston_collisions": int(c[k.C_PISTON]),
            "tc_collisions": int(c[k.C_TC]), "cell_crossings": int(c[k.C_CELL]),
            "stale_events": int(c[k.C_STALE]), "horizon_events": int(c[k.C_HORIZON])}


def kernel_params(grains, container, stall_events=k.STALL_EVENTS) -> np.ndarray:
    """The float parameter array of the kernels: the number of events without the clock
    moving that declares a stall, each species' wall material and TC time, and each pair of
    species' restitution, friction, TC time and mass shares (``grains``: Grains or Mixture)."""
    mix = mixture_of(grains)
    ns = mix.n_species
    tc = mix.tc_table(container.impact_speed)
    eps, mu, beta0 = (mix.pair_table(name) for name in ("restitution", "friction",
                                                        "tangential_restitution"))
    p = np.zeros(k.P_HEAD + ns * k.SP_SIZE + ns * ns * k.PP_SIZE)
    p[k.P_STALL], p[k.P_SPECIES] = stall_events, ns
    for a, g in enumerate(mix.species):
        r = k.species_row(p, a)
        p[r + k.SP_EPS_WALL] = g.effective_wall_restitution
        p[r + k.SP_MU_WALL] = g.friction
        p[r + k.SP_BETA0_WALL] = g.tangential_restitution
        p[r + k.SP_TC_WALL] = tc[a, a]
        for b, h in enumerate(mix.species):
            r = k.pair_row(p, a, b)
            p[r + k.PP_EPS], p[r + k.PP_MU], p[r + k.PP_BETA0] = eps[a, b], mu[a, b], beta0[a, b]
            p[r + k.PP_TC] = tc[a, b]
            p[r + k.PP_SHARE] = h.mass / (g.mass + h.mass)
    return p


def species_collisions(counters: np.ndarray, n_species: int) -> np.ndarray:
    """(n_species, n_species) symmetric grain-grain collision counts between species from an
    event engine's counters."""
    upper = counters[k.C_SIZE:k.C_SIZE + n_species * n_species].reshape(n_species, n_species)
    return upper + np.triu(upper, 1).T


class EventEngine(LazyEngine):
    """Event-driven hard spheres in a :class:`~edmd.SpaceGrainsCell` or :class:`~edmd.PeriodicBox`.

    Parameters
    ----------
    container, grains
        Geometry and grain parameters.
    positions, velocities, angular_velocities : (n, 3) arrays [m, m/s, rad/s]
        State at ``time`` [s] (or, with ``update_times``, the lazy positions at those times).
    log_size : int
        Number of physical events (time, type, i, j) to record in :attr:`logged_events`.
    cell_factor : float
        Width of the cells in grain diameters (>= 1).
    stall_events : int
        Consecutive events without the clock moving after which :meth:`advance` raises
        :class:`StalledRunError`.
    """

    name = "event"
    _count_names = staticmethod(_counter_dict)

    def __init__(self, container, grains, positions, velocities, angular_velocities=None,
                 time=0.0, log_size=0, update_times=None, piston_progress=None,
                 last_collision=None, stall_events=k.STALL_EVENTS, cell_factor=1.0):
        n = grains.n_grains
        if n > np.iinfo(INDEX).max:
            raise ParameterError(f"n_grains={n} must be <= {np.iinfo(INDEX).max} for the event "
                                 "engine (grain numbers are 32-bit)")
        if not cell_factor >= 1.0:
            raise ParameterError(f"cell_factor={cell_factor!r} must be >= 1 (cells of one diameter)")
        self.cell_factor = float(cell_factor)
        self.container, self.grains = container, grains
        mix = mixture_of(grains)
        self.geom = container.kernel_array()
        self.params = kernel_params(grains, container, stall_events)
        # C-contiguous copies, moved below into one huge-page block: the kernel works on raw
        # views of them
        self.pos = np.array(positions, dtype=np.float64, order="C").reshape(n, 3)
        self.vel = np.array(velocities, dtype=np.float64, order="C").reshape(n, 3)
        self.omega = (np.zeros((n, 3)) if angular_velocities is None
                      else np.array(angular_velocities, dtype=np.float64, order="C").reshape(n, 3))
        self.time = float(time)
        self.t_upd = (np.full(n, self.time) if update_times is None
                      else np.array(update_times, dtype=np.float64, order="C").reshape(n))
        self.t_last = (np.full(n, -math.inf) if last_collision is None
                       else np.array(last_collision, dtype=np.float64, order="C"))
        self.count = np.zeros(n, INDEX)
        self.pfrom = (np.full((n, 2), self.time) if piston_progress is None
                      else np.array(piston_progress, dtype=np.float64, order="C").reshape(n, 2))
        self.counters = np.zeros(k.C_SIZE + mix.n_species**2, np.int64)
        self.event_log = np.zeros((log_size, 4))
        self._log_len = np.zeros(1, np.int64)
        self.radius = np.ascontiguousarray(mix.per_grain("radius"))
        self.species = mix.species_index.astype(INDEX)
        self.S = k.GrainArrays(self.pos, self.vel, self.omega, self.t_upd, self.t_last,
                               self.count, self.pfrom, self.radius, self.species)
        self.periodic = bool(lay.is_box(self.geom))
        self.C = self._make_cells()
        k.build_cells(self.S, self.C, self.periodic)
        self.E = k.EventArrays(np.empty(n), np.empty(n, INDEX), np.empty(n, INDEX),
                               np.empty(n, INDEX), np.empty(n), np.empty(n, INDEX))
        self.S, self.C, self.E, self.Q = on_huge_pages(self.S, self.C, self.E, new_queue(n))
        (self.pos, self.vel, self.omega, self.t_upd, self.t_last, self.count, self.pfrom,
         self.radius, self.species) = self.S
        k.predict_all(self.S, self.C, self.E, self.time, self.geom, self.params, self.periodic)

    def _make_cells(self) -> k.CellArrays:
        """Cells at least the largest diameter wide covering the container's largest extent."""
        g, sigma, n = self.geom, 2 * mixture_of(self.grains).largest_radius, self.pos.shape[0]
        # a periodic box needs five cells per axis: the 27 scanned cells are then distinct
        lo, ncell, size = cells.grid(g, self.cell_factor * sigma, 5 if self.periodic else 1)
        if self.periodic and np.any(size < sigma):
            raise ParameterError(f"length={lay.size_x(g)!r} must be >= five (largest) grain "
                                 "diameters")
        return k.CellArrays(np.empty((n, 3), INDEX), np.empty(int(np.prod(ncell)), INDEX),
                            np.empty(n, INDEX), np.empty(n, INDEX), ncell, size, lo,
                            np.empty(27, INDEX))

    def _fold_far_grains(self) -> None:
        """Move the grains of a periodic box that went further than FOLD_CELLS cells back by
        whole boxes (positions and cells together: their events stay valid)."""
        far = np.flatnonzero(np.abs(self.C.gcell).max(axis=1) > FOLD_CELLS)
        if far.size:
            boxes = self.C.gcell[far] // self.C.ncell
            self.C.gcell[far] -= (boxes * self.C.ncell).astype(INDEX)
            self.pos[far] -= boxes * lay.size_x(self.geom)

    def advance(self, t_end: float) -> None:
        """Process every event up to ``t_end`` [s] and stop the clock there.

        The kernel runs in slices of :data:`SLICE_EVENTS` events (the same event sequence as
        one call): between two slices Python may take a Ctrl-C, and :attr:`watch` (if set)
        is called with the time reached."""
        if self.periodic:
            self._fold_far_grains()
        fresh = True
        while True:
            status, t = k.advance(self.S, self.C, self.E, self.Q, float(t_end), self.geom,
                                  self.params, self.periodic, self.counters, self.event_log,
                                  self._log_len, SLICE_EVENTS, fresh)
            if status != k.STATUS_BUDGET:
                break
            fresh = False
            if self.watch is not None:
                self.watch(t)
        if status == k.STATUS_STALLED:
            g = int(self.Q.heap[0])
            raise StalledRunError(
                f"run stalled at t = {t:.9g} s: {int(self.params[k.P_STALL])} events without "
                f"the clock moving (grain {g}, event '{ph.EVENT_NAMES[self.E.kind[g]]}')")
        self.time = float(t_end)

    @property
    def species_collisions(self) -> np.ndarray:
        """(n_species, n_species) grain-grain collisions between species since the engine
        was built (symmetric)."""
        return species_collisions(self.counters, mixture_of(self.grains).n_species)

    @property
    def logged_events(self) -> np.ndarray:
        """(m, 4) array of the recorded physical events: time, type, i, j (or wall code)."""
        return self.event_log[: self._log_len[0]].copy()

    def metadata(self) -> dict:
        """The engine's derived parameters as plain values (SI units)."""
        return {"event.tc": mixture_of(self.grains).tc_for(self.container.impact_speed),
                "event.cell_factor": self.cell_factor,
                "event.cells": tuple(int(c) for c in self.C.ncell)}

