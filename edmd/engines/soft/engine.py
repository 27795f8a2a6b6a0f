"""The soft-sphere reference engine: the paper's spring-dashpot model behind the engine protocol.

The same containers (:mod:`edmd.geometry`, read through their ``kernel_array``), the same piston
motion (:func:`edmd.surfaces.piston_state`) and the same sampling (:meth:`edmd.Simulation.run`)
as the event-driven engine; only the contact model differs:

.. math::
    F_n = k_n \\delta + \\gamma_n \\dot\\delta \\quad\\text{(Eqs. 1-2)},\\qquad
    F_t = -\\min(k_t, \\mu \\max(F_n, 0) / |v_t|)\\, v_t \\quad\\text{(Eq. 3)}

with k_n and gamma_n from :class:`edmd.SoftContact` (largest overlap R/100 at the container's
impact speed, exact restitution eps in a head-on collision).

Decisions (the paper leaves them open):

- Walls, partition faces and edges and pistons are infinitely massive. They use the same
  stiffness k_n as a grain pair (the paper has one k_n) and the damping that restitutes exactly
  the wall restitution with effective mass m: ``SoftContact.from_grains(grains, v,
  restitution=eps_wall, effective_mass=m)``. A wall contact lasts sqrt(2) times longer than a
  pair contact and its largest overlap at a given impact speed is sqrt(2) times larger.
- The normal force is not clipped at zero: the linear dashpot then restitutes exactly eps
  (clipping its attractive tail would raise the restitution). An attractive normal force
  transmits no friction (the bound is ``mu max(F_n, 0)``; ``friction_cap="absolute"`` makes
  it LAMMPS' ``mu |F_n|``).
- A wall contact is the contact with the nearest point of a wall feature: side wall planes,
  partitions as closed face segments ``|z| <= h/2`` (so that their end edges are part of the
  same feature and the normal turns continuously from the face to the edge), pistons.
- The tangential law has no spring: in a sticking contact the tangential velocity of the
  contact points relaxes exponentially, ``g_t(t) = g_t(0) exp(-k_t (1 + 1/q) t / m_eff)``
  (q = 2/5) while the normal force is repulsive, so the largest tangential restitution is
  ``beta0 = -exp(-(1 + 1/q) k_t t_+ / m_eff)`` in (-1, 0) (t_+ the repulsive part of the
  contact, :func:`repulsive_duration`): it reaches 0 only for an infinite k_t and is never
  positive (:func:`sticking_tangential_restitution`, :func:`tangential_stiffness_for`).
  While the bound holds throughout (sliding), the outcome
  is Walton's sliding branch. The default k_t makes the sticking relaxation time a tenth of the
  pair contact duration (beta0 = -exp(-9.8) = -6e-5 for pairs and -1e-3 for walls with
  eps = 0.9: practically 0, so the hard engine's mapped beta0 is 0 for both).
- Contacts are counted when they begin (overlap from <= 0 to > 0 between two steps), so that
  the counts compare with the hard engine's collisions.
"""
from __future__ import annotations

import contextlib
import math
import time

import numba
import numpy as np

from ... import layout as lay
from ... import physics as ph
from ... import surfaces as sf
from ...params import INERTIA_FACTOR, ParameterError, SoftContact, mixture_of
from .. import cells
from ..base import Engine
from . import kernel as k

#: Default number of time steps per (pair) contact duration.
STEPS_PER_CONTACT = 50
#: Grains from which the engine uses all cores by default (each slice on one thread or on
#: all, :class:`ThreadChoice`): on the 2-core test machine two threads ran 1.18-1.23 times as
#: fast as one at N = 250, 1.37-1.38 at 500, 1.03-1.63 at 1000 and 1.9 at 3000 (25 Dec,
#: ``benchmarks/bench_soft.py``; the spread is the shared machine's); a step's two parallel
#: loops cost about 3 us each to start.
PARALLEL_FROM = 1000
#: Slices between two probes of the thread count not in use (:class:`ThreadChoice`), and the
#: length of a probe in slices (a slice is SLICE_GRAIN_STEPS grain-steps: seconds; the first
#: probes of both counts are short, so that a short run on a busy machine is not spent on
#: the slower one).
PROBE_EVERY, PROBE_SHARE = 16, 1 / 16
#: Default sticking relaxation time of the tangential force, in pair contact durations.
TANGENTIAL_RELAXATION = 0.1
#: Default Verlet-list skin, in grain radii.
SKIN = 0.2
#: The Coulomb bounds of the tangential force: mu max(F_n, 0) (the default), mu |F_n| (LAMMPS).
FRICTION_CAPS = ("positive", "absolute")
#: Grain-steps of one slice of the compiled integrator between two returns to Python (about
#: a third of a second at 3e7 grain-steps/s).
SLICE_GRAIN_STEPS = 10_000_000


def repulsive_duration(contact_duration, restitution):
    r"""Part [s] of a linear spring-dashpot contact during which the normal force is repulsive.

    The dashpot makes the force ``k delta + gamma d(delta)/dt`` attractive in the last part of
    the contact; with b = -ln(eps)/pi (= gamma / (2 m_eff omega)),

    .. math:: t_+ = t_c \left(1 - \arctan\frac{2b}{1 - b^2} / \pi\right)

    (t_+ = t_c for eps = 1; 0.979 t_c for eps = 0.9).
    """
    b = -math.log(restitution) / math.pi
    return contact_duration * (1.0 - math.atan2(2.0 * b, 1.0 - b * b) / math.pi)


def sticking_tangential_restitution(tangential_stiffness, effective_mass, contact_duration,
                                    restitution=1.0):
    r"""Largest tangential restitution beta0 of the no-spring law ``F_t = -k_t v_t``.

    In a contact that never slides the tangential velocity of the contact points relaxes as
    ``exp(-(1 + 1/q) k_t t / m_eff)`` while the normal force is repulsive (friction needs a
    compressive force, see :func:`repulsive_duration`), so

    .. math:: \beta_0 = -\exp\left(-(1 + 1/q)\, k_t t_+ / m_{eff}\right),\quad q = 2/5

    Parameters
    ----------
    tangential_stiffness : float [kg/s]
        k_t.
    effective_mass : float [kg]
        m/2 for a pair of grains, m for a grain against a wall.
    contact_duration : float [s]
        Duration t_c of the contact.
    restitution : float
        Normal restitution eps of the contact.
    """
    q = INERTIA_FACTOR
    t_plus = repulsive_duration(contact_duration, restitution)
    return -math.exp(-(1.0 + 1.0 / q) * tangential_stiffness * t_plus / effective_mass)


def tangential_stiffness_for(beta0, effective_mass, contact_duration, restitution=1.0):
    """k_t [kg/s] whose sticking limit is the tangential restitution ``beta0`` in (-1, 0).

    The inverse of :func:`sticking_tangential_restitution`.
    """
    if not -1.0 < beta0 < 0.0:
        raise ParameterError(f"beta0={beta0!r} is out of range: a soft contact without a tangential "
                             "spring reaches only beta0 in (-1, 0)")
    q = INERTIA_FACTOR
    t_plus = repulsive_duration(contact_duration, restitution)
    return -math.log(-beta0) * effective_mass / ((1.0 + 1.0 / q) * t_plus)


class ThreadChoice:
    """The soft engine's default threads from :data:`PARALLEL_FROM` grains on: each slice of
    steps runs on all threads or on one, whichever ran its latest slice faster per step; both
    are first tried on a short slice (:data:`PROBE_SHARE` of one), and every
    :data:`PROBE_EVERY` slices the other one runs such a short slice, so that the choice
    follows the machine's load. A parallel step waits for its slowest
    thread: with another process on one of the two cores two threads ran 2.6 times slower than
    one (docs/speed.md); on an idle machine they run 1.3-1.45 times faster."""

    def __init__(self, most: int):
        self.options = (int(most), 1)
        self.cost = {}                     # threads -> wall seconds per step, latest slice
        self.slices = 0

    def best(self) -> int:
        """The thread count that ran its latest slice faster (all threads until both ran)."""
        untried = [o for o in self.options if o not in self.cost]
        return untried[0] if untried else min(self.cost, key=self.cost.get)

    def pick(self) -> tuple[int, float]:
        """(threads, share of a full slice) for the next slice."""
        self.slices += 1
        untried = [o for o in self.options if o not in self.cost]
        if untried:
            return untried[0], PROBE_SHARE
        best = self.best()
        if self.slices % PROBE_EVERY == 0:
            return next(o for o in self.options if o != best), PROBE_SHARE
        return best, 1.0

    def took(self, threads: int, seconds_per_step: float) -> None:
        """What the slice just run cost."""
        self.cost[threads] = seconds_per_step


def _default_tangential_stiffness(contact: SoftContact) -> float:
    """The default k_t [kg/s] of a contact: its sticking relaxation time ``q m_eff / ((1 + q)
    k_t)`` is :data:`TANGENTIAL_RELAXATION` of its duration."""
    q = INERTIA_FACTOR
    return (q / (1 + q) * contact.effective_mass
            / (TANGENTIAL_RELAXATION * contact.contact_duration))


def _counter_dict(c: np.ndarray) -> dict:
    return {"events": int(c[k.SC_STEPS]), "collisions": int(c[k.SC_PAIR]),
            "wall_collisions": int(c[k.SC_WALL] + c[k.SC_EDGE]),
            "edge_collisions": int(c[k.SC_EDGE]), "piston_collisions": int(c[k.SC_PISTON]),
            "tc_collisions": 0, "cell_crossings": 0, "stale_events": 0, "horizon_events": 0}


class SoftEngine(Engine):
    """Soft spheres (linear spring-dashpot, regularised Coulomb friction), velocity Verlet.

    Parameters
    ----------
    container : SpaceGrainsCell or PeriodicBox
        The geometry (shared with the event-driven engine).
    grains : Grains
        Grain parameters; ``restitution``, ``effective_wall_restitution``, ``friction``,
        ``radius`` and ``density`` are used (``tangential_restitution`` and ``tc`` are
        hard-sphere parameters and are ignored: see :func:`tangential_stiffness_for`).
    positions, velocities, angular_velocities : (n, 3) arrays [m, m/s, rad/s]
        State at ``time`` [s].
    time : float [s]
        Start time.
    dt : float or None [s]
        Largest time step; ``None`` takes the pair contact duration / ``steps_per_contact``.
        :meth:`advance` shortens the steps slightly so that the clock lands on its target.
    steps_per_contact : int
        Time steps per pair contact duration when ``dt`` is None (default 50).
    tangential_stiffness : float or None [kg/s]
        k_t of Eq. (3); ``None`` makes the sticking relaxation time
        ``q m_eff / ((1 + q) k_t)`` a tenth of the pair contact duration.
    skin : float or None [m]
        Verlet-list skin (default 0.2 R); 0 rebuilds the neighbour list at every step.
    accelerations, angular_accelerations : (n, 3) arrays, optional
        Accelerations at ``time`` from :meth:`state`, to resume a run bit for bit.
    impact_speed : float or None [m/s]
        Impact speed at which the overlap is R/100 (default: the container's, twice the
        piston speed); k_n scales as its square (a stiffness-convergence knob).
    threads : int or None
        Threads of the integrator and the force loop. Each grain adds up its pairs' forces in
        one fixed order, so a run is the same to the last bit on any number of threads.
        Default: below :data:`PARALLEL_FROM` grains one thread (starting the parallel loops
        of a step costs more than they save, ``benchmarks/bench_soft.py``); from there on
        each slice of steps runs on one thread or on all, whichever ran faster lately
        (:class:`ThreadChoice`: a parallel step waits for its slowest thread, so on a machine
        whose other cores are busy one thread is the faster).
    friction_cap : {"positive", "absolute"}
        The Coulomb bound of the tangential force: ``mu max(F_n, 0)`` (default: the attractive
        end of a damped contact transmits no friction) or ``mu |F_n|``, LAMMPS' granular
        bound (to compare with it, ``paper_checks/outside_lammps.py``).

    Examples
    --------
    >>> import edmd
    >>> sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=20), seed=1,
    ...                       engine="soft")
    >>> round(sim.engine.stiffness)          # N/m, the SPEC's "about 1.0e4"
    10335
    >>> round(sim.engine.contact_duration * 1e6, 1)     # microseconds
    25.0
    >>> run = sim.run(0)
    """

    name = "soft"
    _count_names = staticmethod(_counter_dict)

    def __init__(self, container, grains, positions, velocities, angular_velocities=None,
                 time=0.0, dt=None, steps_per_contact=STEPS_PER_CONTACT,
                 tangential_stiffness=None, skin=None, accelerations=None,
                 angular_accelerations=None, impact_speed=None, threads=None, friction_cap="positive"):
        if friction_cap not in FRICTION_CAPS:
            raise ParameterError(f"friction_cap={friction_cap!r} must be one of {', '.join(FRICTION_CAPS)}")
        n = grains.n_grains
        most = numba.config.NUMBA_NUM_THREADS
        #: picks the threads of each slice (the default from PARALLEL_FROM grains on), or None
        self.thread_choice = ThreadChoice(most) if threads is None and n >= PARALLEL_FROM \
            and most > 1 else None
        if threads is None:
            threads = most if n >= PARALLEL_FROM else 1
        if not (isinstance(threads, (int, np.integer)) and 1 <= threads <= most):
            raise ParameterError(f"threads={threads!r} must be an integer in [1, {most}] "
                                 "(numba's threads on this machine)")
        #: the most threads a slice runs on
        self.threads = int(threads)
        self.container, self.grains = container, grains
        self.geom = container.kernel_array()
        v = container.impact_speed if impact_speed is None else float(impact_speed)
        if not v > 0:
            raise ParameterError(f"impact_speed={impact_speed!r} must be > 0 [m/s]")
        mix = mixture_of(grains)
        ns = mix.n_species
        #: the contacts of each ordered pair of species, and of each species with a wall
        self.pair_contacts = [[mix.soft_contact(a, b, v) for b in range(ns)] for a in range(ns)]
        self.wall_contacts = [mix.soft_contact(a, None, v) for a in range(ns)]
        # the shortest pair contact sets the time step (one species: its only one)
        self.pair_contact = min((c for row in self.pair_contacts for c in row),
                                key=lambda c: c.contact_duration)
        self.wall_contact = self.wall_contacts[0]
        if not (isinstance(steps_per_contact, (int, np.integer)) and steps_per_contact >= 4):
            raise ParameterError(f"steps_per_contact={steps_per_contact!r} must be an integer >= 4")
        t_c = self.pair_contact.contact_duration
        if dt is None:
            dt = t_c / steps_per_contact
        if not (math.isfinite(dt) and 0 < dt <= t_c / 4):
            raise ParameterError(f"dt={dt!r} is out of range: dt must be in (0, t_contact/4] = "
                                 f"(0, {t_c / 4:g}] [s]")
        self._dt = float(dt)
        if tangential_stiffness is not None and not (math.isfinite(tangential_stiffness)
                                                     and tangential_stiffness >= 0):
            raise ParameterError(f"tangential_stiffness={tangential_stiffness!r} must be >= 0 [kg/s]")
        self._kt = [[_default_tangential_stiffness(c) if tangential_stiffness is None
                     else float(tangential_stiffness) for c in row] for row in self.pair_contacts]
        r_max = mix.largest_radius
        if skin is None:
            skin = SKIN * r_max
        if not (math.isfinite(skin) and skin >= 0):
            raise ParameterError(f"skin={skin!r} must be >= 0 [m]")
        mu = mix.pair_table("friction")
        n_slabs = lay.n_slabs(self.geom)
        # each slab's (restitution, friction) against each species: the one rule of the engines
        materials = [[sf.wall_material(ph.EV_WALL, sf.SLAB_CODE + i, self.geom, g.effective_wall_restitution,
                                       g.friction) for g in mix.species] for i in range(n_slabs)]
        p = np.zeros(k.S_HEAD + ns * k.SW_SIZE + ns * ns * k.SPP_SIZE + n_slabs * ns * k.SSL_SIZE)
        p[k.S_KN], p[k.S_SKIN], p[k.S_RADIUS] = self.pair_contact.stiffness, skin, r_max
        p[k.S_ROT] = float(mu.max() > 0 or any(g.friction > 0 for g in mix.species)
                           or any(f > 0 for row in materials for _e, f in row))
        p[k.S_SPECIES] = ns
        p[k.S_ABS_CAP] = FRICTION_CAPS.index(friction_cap)      # 0: mu max(F_n, 0), 1: mu |F_n|
        for a, g in enumerate(mix.species):
            r = k.wall_row(p, a)
            p[r + k.SW_GAMMA], p[r + k.SW_MU] = self.wall_contacts[a].damping, g.friction
            p[r + k.SW_KT] = self._kt[a][a]
            for b in range(ns):
                r = k.pair_row(p, a, b)
                p[r + k.SPP_GAMMA], p[r + k.SPP_MU] = self.pair_contacts[a][b].damping, mu[a, b]
                p[r + k.SPP_KT] = self._kt[a][b]
            for i, row in enumerate(materials):
                eps, friction = row[a]
                r = k.slab_row(p, i, a)
                p[r + k.SSL_GAMMA] = mix.soft_contact(a, None, v, restitution=eps).damping
                p[r + k.SSL_MU] = friction
        self.params = p
        radius, mass = mix.per_grain("radius"), mix.per_grain("mass")
        self.props = k.GrainProps(radius, mass, INERTIA_FACTOR * mass * radius**2,
                                  mix.species_index.astype(np.int64))
        self.periodic = lay.is_box(self.geom)
        self.pos = np.array(positions, dtype=np.float64).reshape(n, 3)
        if self.periodic:
            self.pos = np.mod(self.pos, lay.size_x(self.geom))
        self.vel = np.array(velocities, dtype=np.float64).reshape(n, 3)
        self.omega = (np.zeros((n, 3)) if angular_velocities is None
                      else np.array(angular_velocities, dtype=np.float64).reshape(n, 3))
        self.time = float(time)
        self.counters = np.zeros(k.SC_SIZE, np.int64)
        self._setup_cells()
        self.acc = np.zeros((n, 3))
        self.alpha = np.zeros((n, 3))
        self._acc_new = np.zeros((n, 3))
        self._alpha_new = np.zeros((n, 3))
        self._pos_old = self.pos.copy()
        self._vpred = np.zeros((n, 3))
        self._wpred = np.zeros((n, 3))
        self._pos_build = self.pos.copy()
        self._n_pairs = np.array([-1], np.int64)
        self._build()
        with self._threads():
            k.forces(self.time, self.time, self.pos, self.pos, self.vel, self.omega, self.acc,
                     self.alpha, self.geom, self.params, self.props, self.periodic, self._pair_i,
                     self._pair_j, int(self._n_pairs[0]), self.counters, False, self._inc_start,
                     self._inc_pair, self._pair_force, self._touching)
        if accelerations is not None:
            self.acc[:] = np.asarray(accelerations, dtype=np.float64).reshape(n, 3)
        if angular_accelerations is not None:
            self.alpha[:] = np.asarray(angular_accelerations, dtype=np.float64).reshape(n, 3)

    def _setup_cells(self):
        g, n = self.geom, self.pos.shape[0]
        reach = 2 * self.params[k.S_RADIUS] + self.params[k.S_SKIN]
        self.origin, self.ncell, self.cell_size = cells.grid(g, reach)
        self._head = np.full(int(np.prod(self.ncell)), -1, np.int64)
        self._nxt = np.empty(n, np.int64)
        self._gcell = np.empty((n, 3), np.int64)
        self._inc_start = np.zeros(n + 1, np.int64)
        self._pairs(max(64, 4 * n))

    def _pairs(self, cap: int) -> None:
        """The pair list's arrays for ``cap`` pairs: the pairs, each grain's incidence list,
        each pair's contact force and whether it touches."""
        self._pair_i = np.empty(cap, np.int64)
        self._pair_j = np.empty(cap, np.int64)
        self._inc_pair = np.empty(2 * cap, np.int64)
        self._pair_force = np.zeros((cap, 9))
        self._touching = np.zeros(cap, np.bool_)

    def _grow(self):
        self._pairs(2 * self._pair_i.shape[0])

    def _build(self):
        while True:
            m = k.build_pairs(self.pos, self.ncell, self.cell_size, self.origin, self.periodic,
                              lay.size_x(self.geom), 2 * self.params[k.S_RADIUS] + self.params[k.S_SKIN],
                              self._head, self._nxt, self._gcell, self._pair_i, self._pair_j,
                              self._inc_start, self._inc_pair)
            if m >= 0:
                break
            self._grow()
        self._n_pairs[0] = m
        self._pos_build[:] = self.pos

    # -- derived parameters -------------------------------------------------------------------
    @property
    def stiffness(self) -> float:
        """Normal stiffness k_n [N/m] (pairs and walls)."""
        return self.pair_contact.stiffness

    @property
    def damping(self) -> float:
        """Normal damping gamma_n [kg/s] of a grain pair."""
        return self.pair_contact.damping

    @property
    def wall_damping(self) -> float:
        """Normal damping [kg/s] of a grain-wall contact (effective mass m)."""
        return self.wall_contact.damping

    @property
    def tangential_stiffness(self) -> float:
        """k_t [kg/s] of the tangential force -k_t v_t (Eq. 3) between grains of species 0
        (and against the walls); :attr:`tangential_stiffnesses` gives every pair's."""
        return self._kt[0][0]

    @property
    def tangential_stiffnesses(self) -> np.ndarray:
        """(n_species, n_species) k_t [kg/s] of each pair of species."""
        return np.array(self._kt)

    @property
    def contact_duration(self) -> float:
        """Duration of a binary grain contact [s]."""
        return self.pair_contact.contact_duration

    @property
    def wall_contact_duration(self) -> float:
        """Duration of a grain-wall contact [s]."""
        return self.wall_contact.contact_duration

    @property
    def time_step(self) -> float:
        """Largest time step [s]."""
        return self._dt

    @property
    def sticking_restitution(self) -> tuple[float, float]:
        """Largest tangential restitution beta0 of (pair, wall) contacts: the hard model's mapping."""
        kt = self.tangential_stiffness
        g = mixture_of(self.grains).species[0]
        pair = self.pair_contacts[0][0]
        return (sticking_tangential_restitution(kt, pair.effective_mass, pair.contact_duration,
                                                g.restitution),
                sticking_tangential_restitution(kt, g.mass, self.wall_contact_duration,
                                                g.effective_wall_restitution))

    def metadata(self) -> dict:
        """The derived parameters as plain values (SI units)."""
        b_pair, b_wall = self.sticking_restitution
        return {"soft.stiffness": self.stiffness, "soft.damping": self.damping,
                "soft.wall_damping": self.wall_damping,
                "soft.tangential_stiffness": self.tangential_stiffness,
                "soft.contact_duration": self.contact_duration,
                "soft.wall_contact_duration": self.wall_contact_duration,
                "soft.time_step": self.time_step, "soft.skin": float(self.params[k.S_SKIN]),
                "soft.beta0_pair": b_pair, "soft.beta0_wall": b_wall, "soft.threads": self.threads,
                "soft.friction_cap": FRICTION_CAPS[int(self.params[k.S_ABS_CAP])],
                "soft.adaptive_threads": self.thread_choice is not None}

    # -- running ------------------------------------------------------------------------------
    def advance(self, t_end: float) -> None:
        """Integrate up to ``t_end`` [s] with equal steps of at most :attr:`time_step`."""
        span = float(t_end) - self.time
        if span < 0:
            raise ParameterError(f"t_end={t_end!r} is before the engine's time {self.time!r} s")
        if span == 0:
            return
        n_steps = max(1, math.ceil(span / self._dt * (1 - 1e-12)))
        h = span / n_steps
        s = 0
        # slices of about SLICE_GRAIN_STEPS grain-steps (the same steps as one call): between
        # two, Python may take a Ctrl-C and watch the run's cost
        slice_steps = max(1, SLICE_GRAIN_STEPS // self.pos.shape[0])
        choice = self.thread_choice
        with self._threads():
            while s < n_steps:
                if s > 0 and self.watch is not None:
                    self.watch(self.time + s * h)
                end = min(n_steps, s + slice_steps)
                if choice is not None:
                    threads, share = choice.pick()
                    numba.set_num_threads(threads)
                    end = min(n_steps, s + max(1, int(share * slice_steps)))
                    began, wall0 = s, time.perf_counter()
                status, s = k.advance(self.time, h, s, end, self.pos, self.vel, self.omega, self.acc,
                                      self.alpha, self._acc_new, self._alpha_new, self._pos_old,
                                      self._vpred, self._wpred, self._pos_build, self.geom,
                                      self.params, self.props, self.ncell, self.cell_size,
                                      self.origin, self.periodic, self._head, self._nxt, self._gcell,
                                      self._pair_i, self._pair_j, self._n_pairs, self.counters,
                                      self._inc_start, self._inc_pair, self._pair_force,
                                      self._touching)
                if choice is not None and s > began:
                    choice.took(threads, (time.perf_counter() - wall0) / (s - began))
                if status == k.STATUS_OVERFLOW:
                    self._grow()
        self.time = float(t_end)

    @contextlib.contextmanager
    def _threads(self):
        """numba's thread count set to :attr:`threads` for the kernels, then restored."""
        before = numba.get_num_threads()
        numba.set_num_threads(self.threads)
        try:
            yield
        finally:
            numba.set_num_threads(before)

    @property
    def neighbour_rebuilds(self) -> int:
        """Number of Verlet-list rebuilds so far."""
        return int(self.counters[k.SC_REBUILDS])

    def state(self) -> dict:
        """Everything needed to rebuild this engine exactly (keyword arguments of the class)."""
        return {"positions": self.pos.copy(), "velocities": self.vel.copy(),
                "angular_velocities": self.omega.copy(), "time": self.time,
                "accelerations": self.acc.copy(), "angular_accelerations": self.alpha.copy()}
