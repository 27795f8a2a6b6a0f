"""The friendly front: a :class:`Simulation` owns a container, grains, an engine and the RNG."""
from __future__ import annotations

import dataclasses
import math
import signal
import sys
import threading
import time as _time
import warnings

import numpy as np

from . import surfaces as sf
from .engines import engine_class
from .engines.warmup import prepare
from .files import Run, grains_fields, transition_counts
from .geometry import CONTAINERS, Container, PeriodicBox, ShakenBox, SpaceGrainsCell, container_fields
from .initial import random_positions, random_velocities
from .params import INERTIA_FACTOR, Grains, Mixture, ParameterError, mixture_of


def split_parameters(parameters):
    """Container, grains, engine name, engine options and fillings from plain named parameters.

    See :meth:`Simulation.from_parameters` for the names; raises ``ValueError`` naming an
    unknown parameter or a value out of range.
    """
    params = dict(parameters)
    kind = params.pop("container", "cell")
    containers = {"cell": SpaceGrainsCell, "shaken-box": ShakenBox, "box": PeriodicBox}
    given = isinstance(kind, tuple(CONTAINERS.values()))      # a container built beforehand
    if not given and kind not in containers:
        raise ParameterError(f"container={kind!r} must be one of {sorted(containers)} or a "
                             "container (e.g. an edmd.Container)")
    ccls = type(kind) if given else containers[kind]
    engine = params.pop("engine", "event")
    engine_options = params.pop("engine_options", None)
    fillings = params.pop("fillings", None)
    built = params.pop("grains", None)                        # a Grains or Mixture built beforehand
    c_names = {f.name for f in dataclasses.fields(ccls)}
    g_names = {f.name for f in dataclasses.fields(Grains)}
    unknown = sorted(set(params) - c_names - g_names)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {unknown}: allowed are {sorted(c_names | g_names)}"
                             " and container, grains, engine, engine_options, fillings")
    g_changes = {k: v for k, v in params.items() if k in g_names}
    if built is not None and not isinstance(built, (Grains, Mixture)):
        raise ParameterError(f"grains={built!r} must be an edmd.Grains or an edmd.Mixture")
    if isinstance(built, Mixture) and g_changes:
        raise ParameterError(f"{sorted(g_changes)} cannot change a Mixture (grains=): give each "
                             "species' Grains instead", fields=("grains", *sorted(g_changes)))
    if built is None and "n_grains" not in params:
        raise ParameterError("n_grains is missing: it must be given (an integer >= 1)")
    if "compartments" in params:
        params["compartments"] = tuple(params["compartments"])
    changes = {k: v for k, v in params.items() if k in c_names}
    container = dataclasses.replace(kind, **changes) if given else ccls(**changes)
    if built is None:
        grains = Grains(**g_changes)
    else:
        grains = dataclasses.replace(built, **g_changes) if g_changes else built
    return container, grains, engine, engine_options, fillings


def _set_counters(engine, counters) -> None:
    """Give ``engine`` the cumulative ``counters`` of a saved state (those of a file written
    before the species' collision counts leave them at 0)."""
    counters = np.asarray(counters)
    engine.counters[:] = 0
    engine.counters[:len(counters)] = counters


def plain_fillings(fillings):
    """Fillings as plain ints: a tuple (K,), or a tuple of tuples (K, n_species) for a mixture."""
    a = np.asarray(fillings)
    return tuple(int(x) for x in a) if a.ndim == 1 else tuple(tuple(int(x) for x in row) for row in a)


def _check_inside(container, grains, positions, time) -> None:
    """Raise ParameterError unless every grain is at least its radius from every wall at ``time``."""
    g = container.kernel_array()
    zb, zt = (sf.piston_state(float(time), side, g)[0] for side in (0, 1))
    radius = mixture_of(grains).per_grain("radius")
    gap = sf.clearances(positions, g, zb, zt) - radius
    bad = np.flatnonzero(~(gap >= -1e-9 * radius))
    if bad.size:
        i = int(bad[0])
        raise ParameterError(
            f"positions: grain {i} at {positions[i].tolist()} m is {-gap[i]:.3g} m too close to a "
            f"wall (or outside): every grain must be at least its radius ({radius[i]:g} m) from "
            f"every wall of the {type(container).__name__} at time={time} s ({bad.size} grains "
            "are not)")


class Simulation:
    """Grains in a container, advanced by an engine.

    Parameters
    ----------
    container : SpaceGrainsCell or PeriodicBox
        The geometry.
    grains : Grains or Mixture
        The grain parameters: identical grains, or several species.
    seed : int or numpy.random.Generator, optional
        Seed of the initial state; if omitted one is drawn from the operating system's entropy
        and kept as :attr:`seed` (and in the run file), so that the run can be repeated.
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

    def __init__(self, container, grains: Grains | Mixture, *, seed=None, engine="event", fillings=None,
                 positions=None, velocities=None, angular_velocities=None, time=0.0,
                 engine_options=None):
        if not isinstance(container, tuple(CONTAINERS.values())):
            raise ParameterError(f"container={container!r} must be one of {sorted(CONTAINERS)}")
        if not isinstance(grains, (Grains, Mixture)):
            raise ParameterError(f"grains={grains!r} must be an edmd.Grains or an edmd.Mixture")
        container.check_grains(grains)
        cls = engine_class(engine)
        if seed is None:   # draw one, so that every run can be repeated from its record
            seed = int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> 1)
        self.container, self.grains, self.seed = container, grains, seed
        self.rng = np.random.default_rng(seed)
        n = grains.n_grains
        if positions is None:
            positions = random_positions(container, grains, self.rng, fillings)
        if velocities is None:
            velocities = random_velocities(
                n, container.velocity_scale, self.rng,
                zero_momentum=isinstance(container, PeriodicBox),
                masses=grains.per_grain("mass") if isinstance(grains, Mixture) else None)
        for name, arr in (("positions", positions), ("velocities", velocities),
                          ("angular_velocities", angular_velocities)):
            if arr is not None and np.shape(arr) != (n, 3):
                raise ParameterError(f"{name} has shape {np.shape(arr)}: it must be ({n}, 3)")
        if not isinstance(container, PeriodicBox):
            _check_inside(container, grains, np.asarray(positions, dtype=float), time)
        self.engine_options = dict(engine_options or {})
        self.initial_fillings = None if fillings is None else plain_fillings(fillings)
        prepare(cls)   # compile time (first use) stays out of the run's rates
        self.engine = cls(container, grains, positions, velocities, angular_velocities,
                          time=time, **self.engine_options)

    @classmethod
    def from_parameters(cls, parameters, *, seed=None) -> "Simulation":
        """A simulation from plain named parameters (SI), as a sweep or the command line gives.

        Parameters
        ----------
        parameters : mapping
            Fields of :class:`Grains` (``n_grains`` required, unless ``grains`` gives a
            :class:`Grains` or :class:`Mixture` built beforehand) and of the container
            (:class:`SpaceGrainsCell`; :class:`ShakenBox` with ``container="shaken-box"``;
            :class:`PeriodicBox` with ``container="box"``), plus
            ``engine`` (name), ``engine_options`` (dict) and ``fillings`` (K integers).
        seed : int, optional
            Seed of the initial state.
        """
        container, grains, engine, engine_options, fillings = split_parameters(parameters)
        return cls(container, grains, seed=seed, engine=engine, fillings=fillings,
                   engine_options=engine_options)

    @classmethod
    def from_file(cls, path) -> "Simulation":
        """The simulation of a run file, restored at its checkpoint (engine state and RNG)."""
        from .files import read_run_file
        return cls._from_record(read_run_file(path), path)

    @classmethod
    def _from_record(cls, rf, path) -> "Simulation":
        from .files import RunFileError, generator_from_state
        c = rf.checkpoint
        if c is None:
            raise RunFileError(f"{path}: the file holds no checkpoint to resume from")
        sim = cls.__new__(cls)
        sim.container, sim.grains, sim.seed = rf.container, rf.grains, rf.seed
        sim.rng = generator_from_state(c.rng_state)
        sim.engine_options = dict(rf.engine_options)
        sim.initial_fillings = rf.initial_fillings
        prepare(engine_class(c.engine))
        try:
            sim.engine = engine_class(c.engine)(rf.container, rf.grains, **c.state,
                                                 **sim.engine_options)
        except TypeError as exc:
            raise RunFileError(f"{path}: the checkpoint does not fit engine {c.engine!r}: "
                               f"{exc}") from None
        _set_counters(sim.engine, c.counters)
        return sim

    @classmethod
    def resume(cls, path, *, n_periods=None, progress=None, callback=None) -> Run:
        """Continue the recording of a run file from its checkpoint, writing to the same file.

        A run killed at any moment and resumed gives exactly the samples of an uninterrupted
        run with the same checkpoint schedule (every checkpoint rebuilds the engine from the
        state it writes, in both cases).

        Parameters
        ----------
        path : str or Path
            The run file.
        n_periods : int, optional
            New total number of periods of the recording (default: the one it was started with;
            a larger value extends a complete run).
        progress, callback
            As in :meth:`run`.

        Returns
        -------
        Run
            The whole recording, from its first sample.
        """
        from .files import read_run_file
        rf = read_run_file(path)
        if n_periods is not None:
            if not (isinstance(n_periods, (int, np.integer)) and n_periods >= rf.periods_done):
                raise ParameterError(f"n_periods={n_periods!r} must be an integer >= the "
                                     f"{rf.periods_done} periods already recorded")
            rf.n_periods = int(n_periods)
        remaining = rf.n_periods - rf.periods_done
        if remaining == 0 and rf.complete:
            return rf.run
        sim = cls._from_record(rf, path)
        return sim._run(remaining, None, progress, callback, path, rf.checkpoint_every,
                        rf.snapshot_every, rf)

    def stop_drive(self) -> None:
        """Stop the pistons now, at a period boundary: they rest at their mean positions from
        :attr:`time` on (the paper's Fig. 1). The engine is rebuilt from its state."""
        period = getattr(self.container, "period", None)
        if not (isinstance(self.container, SpaceGrainsCell) or
                (isinstance(self.container, Container) and self.container.pistons is not None)):
            raise ParameterError("stop_drive needs a container with pistons (SpaceGrainsCell)")
        k = round(self.time / period)
        if abs(self.time - k * period) > 1e-9 * period:
            raise ParameterError(f"stop_drive needs a period boundary (time={self.time} s)")
        self.container = dataclasses.replace(self.container, drive_stop=k * period)
        self.restore(self.engine.state())

    def restore(self, state: dict, counters=None) -> None:
        """Rebuild the engine from ``state`` (a dict of ``engine.state()``) and its cumulative
        ``counters`` (default: the present ones). ``restore(engine.state())`` is what a
        checkpoint does: a run restored from a saved state goes on as the one that saved it."""
        counters = self.engine.counters.copy() if counters is None else counters
        try:
            engine = type(self.engine)(self.container, self.grains, **state, **self.engine_options)
        except TypeError as exc:
            raise ParameterError(f"state does not fit engine {self.engine.name!r}: {exc}") from None
        _set_counters(engine, counters)
        self.engine = engine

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
        g, v, w = self.grains, self.engine.velocities, self.engine.omega
        if isinstance(g, Grains):
            v2, w2 = float(np.sum(v**2)), float(np.sum(w**2))
            return 0.5 * g.mass * v2 + 0.5 * INERTIA_FACTOR * g.mass * g.radius**2 * w2
        m, r = g.per_grain("mass"), g.per_grain("radius")
        return float(0.5 * np.sum(m * np.sum(v**2, axis=1))
                     + 0.5 * INERTIA_FACTOR * np.sum(m * r * r * np.sum(w**2, axis=1)))

    def species_temperatures(self) -> np.ndarray:
        """(n_species,) translational granular temperature m <v^2> / 3 [J] of each species."""
        mix = mixture_of(self.grains)
        e = mix.per_grain("mass") * np.sum(self.engine.velocities**2, axis=1) / 3.0
        return np.bincount(mix.species_index, weights=e) / np.array(mix.counts)

    def metadata(self) -> dict:
        """Parameters of this simulation as plain values."""
        return {"container": type(self.container).__name__,
                **{f"container.{k}": v for k, v in container_fields(self.container).items()},
                **{f"grains.{k}": v for k, v in grains_fields(self.grains).items()},
                "engine": self.engine.name, "seed": self.seed if isinstance(self.seed, int) else None,
                "period": self.container.period, "tc": self.grains.tc_for(self.container.impact_speed),
                **self.engine.metadata()}

    # -- running ---------------------------------------------------------------------------------
    def _sample_times(self, n_periods, duration):
        t0 = self.time
        if (n_periods is None) == (duration is None):
            raise ParameterError("give exactly one of n_periods (int >= 0) and duration (>= 0 s)")
        period = self.container.period
        if n_periods is not None:
            if period is None:
                raise ParameterError("n_periods needs a driven cell; give duration [s] for a box")
            if not (isinstance(n_periods, (int, np.integer)) and n_periods >= 0):
                raise ParameterError(f"n_periods={n_periods!r} must be an integer >= 0")
            k0 = round(t0 / period)
            if abs(t0 - k0 * period) > 1e-9 * period:
                raise ParameterError(f"n_periods needs a start on a period boundary (time={t0} s)")
            return (k0 + np.arange(1, n_periods + 1)) * period, (k0 + n_periods) * period
        if not (math.isfinite(duration) and duration >= 0):
            raise ParameterError(f"duration={duration!r} must be >= 0 [s]")
        t_end = t0 + duration
        if period is None:
            return np.array([t_end]) if duration > 0 else np.empty(0), t_end
        k = np.arange(math.floor(t0 / period + 1e-9) + 1, math.floor(t_end / period + 1e-9) + 1)
        return k * period, t_end

    def run(self, n_periods=None, *, duration=None, progress=None, callback=None, out=None,
            checkpoint_every=0, snapshot_every=0) -> Run:
        """Advance by ``n_periods`` drive periods or by ``duration`` [s], sampling at every
        period boundary (a box samples only at the end).

        Parameters
        ----------
        n_periods : int, optional
            Periods to run (driven cell; the start must be a period boundary).
        duration : float, optional [s]
            Time to run instead (a box, or a cell between arbitrary times).
        progress : bool, optional
            Show a progress bar with events/s and ETA (default: when stderr is a terminal).
        callback : callable, optional
            Called as ``callback(simulation, sample_index)`` after every sample (and after the
            checkpoint of that sample, if any).
        out : str or Path, optional
            Run file to record into (see :mod:`edmd.files`). With ``n_periods`` it is written at
            the start, at every checkpoint and at the end; with ``duration`` at the end only.
        checkpoint_every : int
            Write the run and the full engine state every this many periods (global period
            index; 0: only at the start and the end). Each checkpoint rebuilds the engine from
            the state written, so that a resumed run repeats the uninterrupted one exactly.
        snapshot_every : int
            Store positions and velocities every this many periods (0: never).
        """
        return self._run(n_periods, duration, progress, callback, out, checkpoint_every,
                         snapshot_every, None)

    def _run(self, n_periods, duration, progress, callback, out, checkpoint_every,
             snapshot_every, prior) -> Run:
        samples, t_end = self._sample_times(n_periods, duration)
        for name, every in (("checkpoint_every", checkpoint_every),
                            ("snapshot_every", snapshot_every)):
            if not (isinstance(every, (int, np.integer)) and every >= 0):
                raise ParameterError(f"{name}={every!r} must be an integer >= 0 [periods]")
            if every and n_periods is None:
                raise ParameterError(f"{name} needs n_periods (a driven cell)")
            if every and out is None:
                raise ParameterError(f"{name} needs a run file (out=...)")
        record = _Samples(self, samples, None if prior is None else prior.run)
        recording = None
        if out is not None:
            recording = _Recording(self, out, prior, len(samples) if n_periods is not None else 0,
                                   checkpoint_every, snapshot_every, every_period=n_periods is not None)
            recording.start(record)
        bar = _progress_bar(progress, record.rows - 1, record.first)
        cost = _CostWatch(self, t_end)
        with _CtrlC() as ctrl_c:
            def watch(t):                    # between two engine slices
                ctrl_c.check()
                cost(t)

            for s, t in enumerate(samples):
                self.engine.watch = watch    # (a checkpoint rebuilds the engine)
                self.engine.advance(t)
                self.engine.watch = None
                cost(t, period_done=True)
                record.take()
                if recording is not None:
                    recording.at_period(record, t, last=s + 1 == len(samples))
                if bar is not None:
                    bar.set_postfix(events_per_s=f"{record.events_per_s():.3g}")
                    bar.update()
                if callback is not None:
                    callback(self, s + 1)
                ctrl_c.check()
            if self.time < t_end:
                self.engine.watch = watch
                self.engine.advance(t_end)
                self.engine.watch = None
        if bar is not None:
            bar.close()
        run = record.run(t_end)
        if recording is not None:
            recording.save(run, complete=True)
        return run


class _CtrlC:
    """Ctrl-C stops a run at the next engine slice even when Python drops it: its handler raises
    KeyboardInterrupt wherever the main thread is, and one raised inside a finalizer (a weakref
    callback, a ``__del__``, run by the garbage collector at any moment) is printed and ignored.
    Inside the ``with``, SIGINT's default handler also notes the signal and :meth:`check` raises
    it again. Another handler (the user's, or SIGINT ignored) is left alone."""

    def __enter__(self) -> "_CtrlC":
        self.pending, self.previous = False, None
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self.previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        self.pending = True
        raise KeyboardInterrupt

    def check(self) -> None:
        """Raise KeyboardInterrupt if a Ctrl-C came since the ``with`` began."""
        if self.pending:
            raise KeyboardInterrupt

    def __exit__(self, *exc) -> None:
        self.pending = False             # taken: a watch left on an interrupted engine is quiet
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)


class RunCostWarning(UserWarning):
    """A run that will take long, said after its first period (or its first seconds)."""


#: A run whose estimated wall time exceeds this [s] is said to be long (RunCostWarning).
LONG_RUN_SECONDS = 600.0
#: Wall time [s] between two estimates of a run's cost (the first one: its first period).
LOOK_EVERY_SECONDS = 10.0
#: Soft engine cost per grain and time step [s] on one core (``benchmarks/bench_soft.py``: about
#: 3e7 grain-steps/s), for the estimate of what a soft run would cost instead.
SOFT_SECONDS_PER_GRAIN_STEP = 1 / 3e7


class _CostWatch:
    """Estimates a run's wall time after its first period and then every
    :data:`LOOK_EVERY_SECONDS`, from the pace since the last estimate (a gas that settles or
    clusters slows down), and warns once, saying why, when it exceeds
    :data:`LONG_RUN_SECONDS`. Called by the engine between slices and after each sample."""

    def __init__(self, sim, t_end):
        self.sim, self.t_end, self.t_start = sim, t_end, sim.time
        self.wall_start = _time.perf_counter()
        self.last = (self.wall_start, sim.time, dict(sim.engine.stats))
        self.done = False

    def __call__(self, t, period_done=False) -> None:
        if self.done:
            return
        now = _time.perf_counter()
        wall0, t0, stats0 = self.last
        first = period_done and t0 == self.t_start
        if (now - wall0 < LOOK_EVERY_SECONDS and not first) or t <= t0:
            return
        stats = dict(self.sim.engine.stats)
        self.last = (now, t, stats)
        total = now - self.wall_start + (self.t_end - t) * (now - wall0) / (t - t0)
        if total > LONG_RUN_SECONDS:
            self.done = True
            warnings.warn(self.reason(total, t - t0, now - wall0, stats, stats0), RunCostWarning,
                          stacklevel=3)

    def reason(self, total, span, wall, stats, stats0) -> str:
        """The estimate in words: how long, the events a period lately, what they are, and
        what would be cheaper (``span`` [s] of simulated time took ``wall`` [s])."""
        sim = self.sim
        period = sim.container.period or span
        per = span / period
        events = (stats["events"] - stats0["events"]) / per
        text = (f"this run will take about {_duration(total)} ({wall / per:.3g} s of wall a "
                f"period lately, {events:.3g} {'steps' if sim.engine.name == 'soft' else 'events'}"
                " a period)")
        tc = (stats["tc_collisions"] - stats0["tc_collisions"]) / max(events * per, 1)
        n, t_c = sim.grains.n_grains, sim.grains.tc_for(sim.container.impact_speed)
        if sim.engine.name == "event" and tc > 0.3 and t_c > 0:
            soft = (period / (t_c / 50)) * n * SOFT_SECONDS_PER_GRAIN_STEP
            return text + (f": {100 * tc:.0f} % of the events are collisions made elastic by "
                           f"the TC rule, grains at rest on a wall or in a cluster chattering "
                           f"about every t_c = {t_c:.2g} s; the soft engine (engine='soft', "
                           f"--engine soft) costs about {soft:.3g} s a period here, whatever the "
                           "grains do")
        return text + "; fewer grains or periods are cheaper"


def _duration(seconds: float) -> str:
    """A wall time in words: '50 min', '3.2 h'."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.0f} days"


class _Samples:
    """The observables sampled by one run call (after those of the recording it resumes):
    fillings, transitions, kinetic energy at each sample time, and the call's statistics."""

    def __init__(self, sim, samples, prior=None):
        self.sim, K = sim, sim.container.n_compartments
        mix = mixture_of(sim.grains)
        self.species, ns = mix.species_index, mix.n_species
        P = 0 if prior is None else prior.n_samples
        self.first, self.rows = P, P + len(samples) + 1   # rows taken so far, rows in all
        self.fillings = np.empty((self.rows, K, ns), np.int64)
        self.transitions = np.empty((self.rows - 1, K, K, ns), np.int64)
        self.energy, self.times = np.empty(self.rows), np.empty(self.rows)
        self.comp = sim.compartments()
        if prior is not None:
            self.fillings[:P + 1] = prior.species_fillings
            self.transitions[:P] = prior.species_transitions
            self.energy[:P + 1], self.times[:P + 1] = prior.kinetic_energy, prior.times
            self.prior_stats = prior.stats
        else:
            self.fillings[0] = self._count(self.comp)
            self.energy[0], self.times[0] = sim.kinetic_energy(), sim.time
            self.prior_stats = {}
        self.times[P + 1:] = samples
        self.taken = P + 1
        self.before = dict(sim.engine.stats)
        self.wall0 = _time.perf_counter()

    def _count(self, comp) -> np.ndarray:
        """(K, n_species) grains of each species per compartment."""
        K, ns = self.fillings.shape[1:]
        return np.bincount(comp * ns + self.species, minlength=K * ns).reshape(K, ns)

    def take(self) -> None:
        """Sample the simulation now (it stands at the next sample time)."""
        new, row, K = self.sim.compartments(), self.taken, self.fillings.shape[1]
        self.fillings[row] = self._count(new)
        for s in range(self.fillings.shape[2]):
            mine = self.species == s
            self.transitions[row - 1, ..., s] = transition_counts(self.comp[mine], new[mine], K)
        self.energy[row] = self.sim.kinetic_energy()
        self.comp, self.taken = new, row + 1

    def events_per_s(self) -> float:
        """Events per wall-clock second of this call so far."""
        events = self.sim.engine.stats["events"] - self.before["events"]
        return events / max(_time.perf_counter() - self.wall0, 1e-9)

    def run(self, t_now) -> Run:
        """The :class:`Run` of the samples taken so far, with the clock at ``t_now`` [s]."""
        rows, prior = self.taken, self.prior_stats
        after = self.sim.engine.stats
        stats = {key: prior.get(key, 0) + after[key] - self.before[key] for key in after}
        stats["wall_time_s"] = prior.get("wall_time_s", 0.0) + _time.perf_counter() - self.wall0
        stats["events_per_s"] = (stats["events"] / stats["wall_time_s"]
                                 if stats["wall_time_s"] > 0 else float("nan"))
        stats["simulated_time_s"] = float(t_now - self.times[0])
        mixed = self.fillings.shape[2] > 1
        return Run(fillings=self.fillings[:rows].sum(axis=2),
                   transitions=self.transitions[:rows - 1].sum(axis=3),
                   times=self.times[:rows].copy(), stats=stats,
                   kinetic_energy=self.energy[:rows].copy(), metadata=self.sim.metadata(),
                   species_fillings=self.fillings[:rows].copy() if mixed else None,
                   species_transitions=self.transitions[:rows - 1].copy() if mixed else None)


class _Recording:
    """The run file of one run call: written at the start, at every checkpoint (after which the
    engine is rebuilt from the state written, so that a resumed run repeats this one exactly)
    and at the end, with snapshots every ``snapshot_every`` periods."""

    def __init__(self, sim, path, prior, n_periods, checkpoint_every, snapshot_every,
                 every_period):
        from .files import RunFile, Snapshots
        self.sim, self.path, self.resumed = sim, path, prior is not None
        self.every_period = every_period           # a cell run by periods: files along the way
        self.period = getattr(sim.container, "period", None)
        self.checkpoint_every, self.snapshot_every = checkpoint_every, snapshot_every
        self.rf = prior if prior is not None else RunFile(
            container=sim.container, grains=sim.grains, engine=sim.engine.name, run=None,
            snapshots=Snapshots.empty(sim.grains.n_grains), engine_options=sim.engine_options,
            seed=sim.seed if isinstance(sim.seed, (int, np.integer)) else None,
            n_periods=n_periods, start_period=round(sim.time / self.period) if self.period else 0,
            checkpoint_every=checkpoint_every, snapshot_every=snapshot_every,
            initial_fillings=sim.initial_fillings)

    def _period_index(self) -> int:
        return round(self.sim.time / self.period)

    def _snapshot(self) -> None:
        if self.snapshot_every and self._period_index() % self.snapshot_every == 0:
            self.rf.snapshots.append(self._period_index(), self.sim.time, self.sim.positions,
                                     self.sim.engine.velocities)

    def start(self, samples: _Samples) -> None:
        """The file at the start of a new recording (a resumed one has it already)."""
        if self.every_period and not self.resumed:
            self._snapshot()
            self.save(samples.run(samples.times[samples.first]), complete=False)
            self.sim.restore(self.sim.engine.state())

    def at_period(self, samples: _Samples, t, last: bool) -> None:
        """After each sample: a snapshot and, when due and not the last, a checkpoint."""
        if not self.every_period:
            return
        self._snapshot()
        if not last and self.checkpoint_every and \
                round(t / self.period) % self.checkpoint_every == 0:
            self.save(samples.run(t), complete=False)
            self.sim.restore(self.sim.engine.state())

    def save(self, run: Run, complete: bool) -> None:
        """Write ``run`` and, when the clock is at its last sample, the checkpoint."""
        from .files import Checkpoint, write_run_file
        sim, rf = self.sim, self.rf
        rf.container, rf.run, rf.complete = sim.container, run, complete
        rf.checkpoint = None if sim.time != run.times[-1] else Checkpoint(
            time=sim.time, engine=sim.engine.name,
            period_index=self._period_index() if self.period else 0, state=sim.engine.state(),
            counters=sim.engine.counters.copy(), rng_state=sim.rng.bit_generator.state)
        write_run_file(self.path, rf)


def _progress_bar(progress, total, initial):
    """A tqdm bar over the periods (``progress=None``: when standard error is a terminal)."""
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress or total <= initial:
        return None
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="T", dynamic_ncols=True)
