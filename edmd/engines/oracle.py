"""A small pure-Python event-driven engine: the test oracle of the compiled scheduler.

It keeps a calendar of every predicted event in a :class:`sortedcontainers.SortedList`,
predicts all pairs without cells and invalidates events with collision counters: a scheduler
written independently of :mod:`edmd.engines.event.kernel` but sharing the physics functions of
:mod:`edmd.physics`, so that at small N both produce the same sequence of events.
It is O(N) per event: meant for tens of grains.
"""
from __future__ import annotations

import math

import numpy as np
from sortedcontainers import SortedList

from .. import field as fd
from .. import layout as lay
from .. import physics as ph
from .. import surfaces as sf
from ..params import mixture_of
from .base import LazyEngine
from .event import kernel as k
from .event.engine import StalledRunError, _counter_dict, kernel_params, species_collisions


class OracleEngine(LazyEngine):
    """Same constructor, state and ``advance`` as :class:`~edmd.engines.event.engine.EventEngine`."""

    name = "oracle"
    _count_names = staticmethod(_counter_dict)

    def __init__(self, container, grains, positions, velocities, angular_velocities=None,
                 time=0.0, log_size=0, update_times=None, piston_progress=None,
                 last_collision=None):
        n = grains.n_grains
        self.container, self.grains = container, grains
        self.geom = container.kernel_array()
        mix = mixture_of(grains)
        self.p = kernel_params(grains, container)
        self.radius, self.species = mix.per_grain("radius"), mix.species_index
        self.ns = mix.n_species
        self.periodic = lay.is_box(self.geom)
        self.field = bool(fd.has_field(self.geom))
        self.pos = np.array(positions, dtype=float).reshape(n, 3)
        self.vel = np.array(velocities, dtype=float).reshape(n, 3)
        self.omega = (np.zeros((n, 3)) if angular_velocities is None
                      else np.array(angular_velocities, dtype=float).reshape(n, 3))
        self.time = float(time)
        self.t_upd = (np.full(n, self.time) if update_times is None
                      else np.array(update_times, dtype=float).reshape(n))
        self.t_last = (np.full(n, -math.inf) if last_collision is None
                       else np.array(last_collision, dtype=float).reshape(n))
        self.count = np.zeros(n, np.int64)
        self.pfrom = (np.full((n, 2), self.time) if piston_progress is None
                      else np.array(piston_progress, dtype=float).reshape(n, 2))
        self.counters = np.zeros(k.C_SIZE + self.ns**2, np.int64)
        self.log_size = log_size
        self.log: list[tuple] = []
        self.calendar = SortedList()
        for g in range(n):
            self._predict(g, self.time, pairs_from=g + 1)

    # -- calendar -------------------------------------------------------------------------------
    def _schedule(self, t, kind, i, j, t_now):
        cj = self.count[j] if kind == ph.EV_PAIR else 0
        self.calendar.add((max(t, t_now), kind, i, j, int(self.count[i]), int(cj)))

    def _predict(self, g, t_now, pairs_from=0):
        """Schedule every future event of grain g (pairs with grains >= pairs_from, or all)."""
        p, v, tu = self.pos, self.vel, self.t_upd
        for j in range(pairs_from, len(self.pos)):
            if j != g:
                sigma = self.radius[g] + self.radius[j]
                if self.field:
                    t = fd.pair_contact_time(*p[g], *v[g], tu[g], *p[j], *v[j], tu[j], sigma,
                                             self.geom)
                else:
                    t = ph.pair_contact_time(p, v, tu, g, j, self.geom, sigma, t_now)
                if t < math.inf:
                    self._schedule(t, ph.EV_PAIR, g, j, t_now)
        if self.periodic:
            # the minimum image chosen now is the colliding one for any contact before the
            # pair's separation can change by L/2 - sigma: re-predict before that
            v_rel = 2.0 * 2.0 * np.sqrt((self.vel**2).sum(axis=1).max())
            sigma = 2.0 * self.radius.max()
            dt = (0.5 * lay.size_x(self.geom) - sigma) / max(v_rel, 1e-300)
            self._schedule(t_now + dt, ph.EV_HORIZON, g, -1, t_now)
            return
        x, v, t0 = self.pos[g], self.vel[g], self.t_upd[g]
        stop = self._stop(g)
        if self.field:         # every search ends a drive period after the lazy state
            self._schedule(stop, ph.EV_HORIZON, g, -1, t_now)
        t, kind, code = sf.wall_contact_time(x[0], x[1], x[2], v[0], v[1], v[2], t0, stop,
                                             self.geom, self.radius[g])
        if t < math.inf:
            self._schedule(t, kind, g, code, t_now)
        for side in range(2):
            self._predict_piston(g, side, t_now)

    def _stop(self, g):
        """Where the searches of grain g end: a drive period after its lazy state in a field."""
        return self.t_upd[g] + lay.period(self.geom) if self.field else math.inf

    def _predict_piston(self, g, side, t_now):
        stop = self._stop(g)
        t, progress, found = sf.piston_contact_time(self.pos[g, 2], self.vel[g, 2], self.t_upd[g],
                                                    side, self.pfrom[g, side], stop,
                                                    self.geom, self.radius[g])
        self.pfrom[g, side] = progress
        if t < math.inf and t <= stop:
            self._schedule(t, ph.EV_PISTON if found else ph.EV_HORIZON, g, side, t_now)

    def _touch(self, g, t):
        self.count[g] += 1
        self.t_last[g] = t
        self.pfrom[g] = t

    def _move(self, g, t):
        if self.field:
            state = fd.state_at(*self.pos[g], *self.vel[g], self.t_upd[g], t, self.geom)
            self.pos[g], self.vel[g] = state[:3], state[3:]
        else:
            self.pos[g] += self.vel[g] * (t - self.t_upd[g])
        self.t_upd[g] = t

    def _record(self, t, kind, i, j):
        if len(self.log) < self.log_size:
            self.log.append((t, kind, i, j))

    def _pair(self, a, b):
        """(eps, mu, beta0, tc, share of a) of the ordered species pair (a, b)."""
        r = k.pair_row(self.p, a, b)
        return tuple(float(self.p[r + f]) for f in (k.PP_EPS, k.PP_MU, k.PP_BETA0, k.PP_TC,
                                                     k.PP_SHARE))

    def _walls(self, a):
        """(eps, mu, beta0, tc) of species a against the walls."""
        r = k.species_row(self.p, a)
        return tuple(float(self.p[r + f]) for f in (k.SP_EPS_WALL, k.SP_MU_WALL,
                                                     k.SP_BETA0_WALL, k.SP_TC_WALL))

    @property
    def species_collisions(self) -> np.ndarray:
        """(n_species, n_species) grain-grain collisions between species (symmetric)."""
        return species_collisions(self.counters, self.ns)

    # -- running --------------------------------------------------------------------------------
    def advance(self, t_end: float) -> None:
        """Process every event up to ``t_end`` [s]."""
        still, t_prev = 0, -math.inf
        while self.calendar and self.calendar[0][0] <= t_end:
            t, kind, i, j, ci, cj = self.calendar.pop(0)
            if ci != self.count[i] or (kind == ph.EV_PAIR and cj != self.count[j]):
                continue                                   # stale
            still = still + 1 if t <= t_prev else 0
            t_prev = t
            if still > k.STALL_EVENTS:
                raise StalledRunError(f"oracle run stalled at t = {t:.9g} s")
            self.counters[k.C_EVENTS] += 1
            if kind == ph.EV_HORIZON:
                self.counters[k.C_HORIZON] += 1
                if self.field:                     # predicted again from here on
                    self._move(i, t)
                    self.count[i] += 1
                    self._predict(i, t)
                elif j < 0:
                    self._predict(i, t)            # periodic-image refresh
                else:
                    self._predict_piston(i, j, t)
                continue
            if kind == ph.EV_PAIR:
                self._move(i, t)
                self._move(j, t)
                a, b = self.species[i], self.species[j]
                eps, mu, beta0, tc, share_i = self._pair(a, b)
                share_j = self._pair(b, a)[-1]
                e, elastic = ph.restitution_with_tc(eps, t, self.t_last[i], self.t_last[j], tc)
                n = ph.pair_normal(self.pos, i, j, self.geom)
                if ph.collide_pair(self.vel, self.omega, i, j, *n, e, mu, beta0, self.radius[i],
                                   self.radius[j], share_i, share_j):
                    self.counters[k.C_PAIR] += 1
                    self.counters[k.C_TC] += elastic
                    self.counters[k.C_SIZE + min(a, b) * self.ns + max(a, b)] += 1
                    self._record(t, kind, min(i, j), max(i, j))
                self._touch(i, t)
                self._touch(j, t)
                self._predict(i, t)
                self._predict(j, t)
                continue
            self._move(i, t)
            eps, mu, beta0, tc = self._walls(self.species[i])
            eps, mu = sf.wall_material(kind, j, self.geom, eps, mu)
            e, elastic = ph.restitution_with_tc(eps, t, self.t_last[i], self.t_last[i], tc)
            if kind == ph.EV_PISTON:
                vp, v_min = sf.piston_contact_speeds(t, j, self.geom, tc)
                hit = ph.collide_piston(self.vel, self.omega, i, j, vp, v_min, e, mu, beta0,
                                        self.radius[i])
                self.counters[k.C_PISTON] += hit
            else:
                n = sf.wall_normal(*self.pos[i], kind, j, self.geom)
                hit = ph.collide_wall(self.vel, self.omega, i, *n, 0.0, e, mu, beta0,
                                      self.radius[i])
                if hit and self.field:
                    ph.leave_at_least(self.vel, i, *n, sf.wall_leave_speed(*n, t, self.geom, tc))
                self.counters[k.C_WALL if kind == ph.EV_WALL else k.C_EDGE] += hit
            if hit:
                self.counters[k.C_TC] += elastic
                self._record(t, kind, i, j)
            self._touch(i, t)
            self._predict(i, t)
        self.time = float(t_end)

    @property
    def logged_events(self) -> np.ndarray:
        """(m, 4) array of the recorded physical events: time, type, i, j (or wall code)."""
        return np.array(self.log, dtype=float).reshape(-1, 4)
