"""An outside code beside ours: LAMMPS on the decks of :mod:`paper_checks.outside_lammps`.

LAMMPS (``pip install -e '.[lammps]'``: the ``lammps`` and ``mpich`` wheels of PyPI) runs in
the worker's own process through its Python module, on one MPI rank. Its contact law is ours
as the soft engine maps it from the grains (:class:`edmd.engines.soft.engine.SoftEngine`,
built for the run and read, so that the mapping has one source):

- normal: ``pair_style granular`` Hooke with the soft engine's k_n and ``damping
  coeff_restitution`` with eps (pairs) and the wall restitution (``fix wall/gran``): the
  damping LAMMPS derives from them, ``sqrt(4 m_eff k_n / (1 + (pi / ln eps)^2))`` with m_eff
  the pair's reduced mass or a grain's mass at a wall, is the soft engine's gamma_n; neither
  code clips the attractive end of a contact;
- tangential: ``linear_nohistory`` (no spring, as ours) with ``x_gamma_t`` = the soft engine's
  k_t / gamma_n (pairs and walls each), capped at mu times the normal force: LAMMPS caps with
  the normal force's magnitude, ours with max(F_n, 0), so in the attractive end of a contact
  LAMMPS keeps a friction ours drops (what that changes is measured where friction acts);
- the time step: the soft engine's, rounded down so that a sampling interval is a whole
  number of steps; velocity Verlet (``fix nve/sphere``) in both;
- a :class:`edmd.ShakenBox` in its own frame: every wall at rest, the field ``-g + A omega^2
  sin(omega t)`` along z as a ``fix gravity`` with a time-dependent magnitude; a
  :class:`edmd.SpaceGrainsCell`'s pistons as wiggling walls (:func:`cell_commands`);
  partitions with a thickness as region blocks.

The shaken gas is sampled alike in every code (:class:`GasSampler`): at PHASES phases of
every period the heights (a profile) and the kinetic energy, and the contacts with the floor
between samples (the event engine's TC chatter on the floor counted as one contact, as the
soft models have it; LAMMPS' contact flags read every :data:`CONTACT_STRIDE` steps, a tenth
of a wall contact or less). Cells and Eggers' box are sampled alike by :func:`sample_cell`,
LAMMPS seen through :class:`LammpsRun` as our engines are through a Simulation.
"""
from __future__ import annotations

import ctypes
import math
import sys
import time
from pathlib import Path

import numpy as np

#: Samples per period, periods per block of the statistics.
PHASES, BLOCK = 8, 20
#: Height bins of the profile above the floor [m].
HEIGHT_BINS = np.linspace(0.0, 40e-3, 41)
#: LAMMPS steps between two reads of the floor's contact flags.
CONTACT_STRIDE = 5
#: The soft contacts of the decks: the overlap R/100 at this impact speed [m/s] (in place of
#: the box's default, a fall through its whole height, which the gas never makes).
IMPACT_SPEED = 0.5


def lammps_class():
    """The ``lammps.lammps`` class, with the MPI library of the ``mpich`` wheel loaded first
    (it installs ``libmpi.so.12`` into the environment's ``lib``, off the loader's path)."""
    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    if lib.exists():
        ctypes.CDLL(str(lib), ctypes.RTLD_GLOBAL)
    try:
        from lammps import lammps
    except (ImportError, OSError) as exc:
        raise ImportError(f"LAMMPS is not installed here ({exc}): pip install -e '.[lammps]'") from None
    return lammps


def available() -> bool:
    """Whether LAMMPS can run here."""
    try:
        lammps_class()
    except ImportError:
        return False
    return True


def contact_law(soft) -> dict:
    """The LAMMPS contact parameters of a soft engine ``soft`` of one species: ``kn`` [N/m],
    ``eps`` and ``eps_wall``, ``xgt`` and ``xgt_wall`` (k_t / gamma_n), ``mu``, ``dt`` [s]."""
    g = soft.grains
    pair, wall, kt = soft.pair_contact, soft.wall_contact, soft._kt[0][0]

    def ratio(damping):   # LAMMPS' tangential damping is a multiple of the normal one
        if damping > 0:
            return kt / damping
        if g.friction > 0:
            raise ValueError("elastic contacts (eps = 1) with friction have no LAMMPS image: its "
                             "tangential damping is a multiple of the normal one, which is 0")
        return 0.0
    return {"kn": pair.stiffness, "eps": g.restitution, "eps_wall": g.effective_wall_restitution,
            "xgt": ratio(pair.damping), "xgt_wall": ratio(wall.damping), "mu": g.friction, "dt": soft.time_step}


def _model(law: dict, wall: bool) -> str:
    """A granular model's arguments; ``law["clip"]``: LAMMPS' ``limit_damping``, which sets an
    attractive normal force to zero (and so the friction it caps), as neither of our engines does."""
    eps, xgt = (law["eps_wall"], law["xgt_wall"]) if wall else (law["eps"], law["xgt"])
    return (f"hooke {law['kn']!r} {eps!r} damping coeff_restitution "
            f"tangential linear_nohistory {xgt!r} {law['mu']!r}" + (" limit_damping" if law.get("clip") else ""))


def slab_commands(container, law: dict) -> list[str]:
    """A region block and a granular wall on its outer surface (faces, edges and corners, at
    the nearest point as ours) for each slab of ``container`` (a Container or a preset), in
    the frame of its kernel array. LAMMPS has no walls of zero thickness: a slab needs one."""
    from edmd import Container
    slabs = (container if isinstance(container, Container) else container.container()).slabs
    out = []
    for k, s in enumerate(slabs):
        if min(s.thickness) <= 0:
            raise ValueError("LAMMPS holds slabs with a thickness only (partition_thickness > 0)")
        if s.restitution is not None or s.friction is not None:
            raise ValueError("the LAMMPS deck gives slabs the grains' wall material only")
        (x0, y0, z0), (x1, y1, z1) = s.lo, s.hi
        out += [f"region slab{k} block {x0!r} {x1!r} {y0!r} {y1!r} {z0!r} {z1!r} side out units box",
                f"fix slab{k} all wall/gran/region granular {_model(law, True)} region slab{k}"]
    return out


def shaken_box_commands(box, law: dict, dt: float) -> list[str]:
    """The LAMMPS deck of an :class:`edmd.ShakenBox` in its own frame (SI units), before its
    atoms; partitions as slabs (:func:`slab_commands`)."""
    lx, ly = box.extent
    h, w = box.height, box.angular_frequency
    a = box.amplitude * w * w
    gx, gy, gz = box.gravity
    if gx or gy:
        raise ValueError("the LAMMPS deck holds a box under a field along z")
    wall = _model(law, True)
    return [*_common_commands(law, dt, f"0 {lx!r} 0 {ly!r} 0 {h!r}", ordered=True),
            f"variable gz equal {gz!r}+{a!r}*sin({w!r}*time)", "fix field all gravity v_gz vector 0 0 1",
            f"fix sides_x all wall/gran granular {wall} xplane 0 {lx!r}",
            f"fix sides_y all wall/gran granular {wall} yplane 0 {ly!r}",
            f"fix floor all wall/gran granular {wall} zplane 0 NULL contacts",
            f"fix lid all wall/gran granular {wall} zplane NULL {h!r}", *slab_commands(box, law)]


def cell_commands(cell, law: dict, dt: float) -> list[str]:
    """The LAMMPS deck of a :class:`edmd.SpaceGrainsCell` (SI units, z from the pistons'
    mid-plane), before its atoms: the pistons are walls that wiggle, the bottom one at
    -L/2 + A sin(omega t), the top one at L/2 - A sin(omega t) from the atoms' creation;
    partitions as slabs (:func:`slab_commands`). LAMMPS' ``wiggle`` moves a wall from its
    definition as lo + A (1 - cos(omega t)): the deck defines the pistons at -(L/2 + A) and
    L/2 + A and runs a quarter period before the atoms exist (``dt`` must divide it), which
    turns the cosine into our sine."""
    if cell.piston_phase or any(cell.gravity) or math.isfinite(cell.drive_stop):
        raise ValueError("the LAMMPS deck holds a cell without field or stop, its pistons in "
                         "phase opposition")
    lx, ly = cell.extent
    A, T = cell.amplitude, cell.period
    end, reach = cell.piston_distance / 2 + A, cell.z_range[1]
    quarter = T / 4 / dt
    if abs(quarter - round(quarter)) > 1e-6:
        raise ValueError(f"dt = {dt!r} s must divide a quarter period ({T / 4!r} s)")
    wall = _model(law, True)
    return [*_common_commands(law, dt, f"0 {lx!r} 0 {ly!r} {-reach!r} {reach!r}"),
            f"fix sides_x all wall/gran granular {wall} xplane 0 {lx!r}",
            f"fix sides_y all wall/gran granular {wall} yplane 0 {ly!r}",
            f"fix bottom all wall/gran granular {wall} zplane {-end!r} NULL wiggle z {A!r} {T!r}",
            f"fix top all wall/gran granular {wall} zplane NULL {end!r} wiggle z {-A!r} {T!r}",
            *slab_commands(cell, law), f"run {round(quarter)} post no"]


def _common_commands(law: dict, dt: float, extent: str, ordered: bool = False) -> list[str]:
    """The deck's units, atoms, box (``extent``: xlo xhi ylo yhi zlo zhi [m]), pair contacts,
    integrator, neighbour lists and step; ``ordered``: the atoms kept in their order (no
    spatial sorting), so that per-atom arrays read on one rank keep it."""
    return ["units si", "atom_style sphere", "boundary f f f", "newton off", "comm_modify vel yes",
            *(["atom_modify map array sort 0 0"] if ordered else []),
            f"region box block {extent} units box", "create_box 1 box",
            "pair_style granular", f"pair_coeff * * {_model(law, False)}", "fix move all nve/sphere",
            f"neighbor {0.2 * law['radius']!r} bin", "neigh_modify delay 0 every 1 check yes",
            f"timestep {dt!r}"]


class GasSampler:
    """What every code's shaken gas records per period after the warm-up: ``profile`` (P,
    bins) counts of heights over the period's PHASES samples, ``ke`` (P, PHASES) the mean
    kinetic energy of a grain [J] (translation and rotation), ``height`` (P,) the mean height
    [m] and ``floor`` (P,) the floor contacts per grain."""

    def __init__(self, n_periods: int, inertia: float, mass: float):
        self.p = n_periods
        self.mass, self.inertia = mass, inertia
        self.out = {"profile": np.zeros((n_periods, len(HEIGHT_BINS) - 1), np.int32),
                    "ke": np.zeros((n_periods, PHASES)), "height": np.zeros(n_periods),
                    "floor": np.zeros(n_periods)}

    def sample(self, period: int, phase: int, z, v, w) -> None:
        o = self.out
        o["profile"][period] += np.histogram(z, HEIGHT_BINS)[0].astype(np.int32)
        o["ke"][period, phase] = (0.5 * self.mass * np.mean(np.sum(v * v, axis=1))
                                  + 0.5 * self.inertia * np.mean(np.sum(w * w, axis=1)))
        o["height"][period] += np.mean(z) / PHASES

    def contacts(self, period: int, count: int, n: int) -> None:
        self.out["floor"][period] += count / n


def run_ours(sim, engine: str, warmup: int, n_periods: int, sampler: GasSampler, merge: float = 0.0) -> None:
    """Our engine ``engine`` (``sim``'s, the event engine logging its events) through
    ``warmup`` periods and ``n_periods`` sampled ones. The event engine's floor hits are also
    counted with those less than ``merge`` [s] after the grain's previous one left out
    (``floor_merged``: what a soft contact of that duration makes one contact of)."""
    from edmd.physics import EV_PISTON

    from ._records import piston_contacts
    T, n = sim.container.period, sim.grains.n_grains
    sim.engine.advance(warmup * T)
    for p in range(n_periods):
        before = sim.engine.stats["piston_collisions"]
        for q in range(PHASES):
            sim.engine.advance((warmup + p + (q + 1) / PHASES) * T)
            sampler.sample(p, (q + 1) % PHASES, sim.positions[:, 2], sim.velocities,
                           sim.angular_velocities)
        if engine != "event":
            sampler.contacts(p, sim.engine.stats["piston_collisions"] - before, n)
    if engine == "event":
        log = sim.engine.logged_events
        if len(log) >= sim.engine.event_log.shape[0]:
            raise RuntimeError("the event log is too short for the floor contacts")
        floor, tc = log[(log[:, 1] == EV_PISTON) & (log[:, 3] == 0)], sim.engine.metadata()["event.tc"]
        sampler.out["floor_merged"] = np.zeros(n_periods)
        for p in range(n_periods):
            t0, t1 = (warmup + p) * T, (warmup + p + 1) * T
            sampler.contacts(p, piston_contacts(floor, t0, t1, tc), n)
            sampler.out["floor_merged"][p] = piston_contacts(floor, t0, t1, max(merge, tc)) / n


def sampled_step(period: float, dt: float) -> tuple[float, int]:
    """The largest time step [s] <= ``dt`` that makes a sampling interval (``period`` /
    PHASES) a whole number of steps, a multiple of CONTACT_STRIDE, and that number."""
    per_sample = math.ceil(period / PHASES / dt / CONTACT_STRIDE) * CONTACT_STRIDE
    return period / PHASES / per_sample, per_sample


def open_lammps(container, grains, law: dict, dt: float, positions, velocities):
    """A LAMMPS instance (one rank, no log) holding the deck of ``container`` (a ShakenBox
    or a SpaceGrainsCell) with the contact ``law`` and step ``dt`` [s], and the grains
    ``grains`` at ``positions``, ``velocities`` [SI], set up (``run 0``); the caller closes it."""
    from edmd import ShakenBox
    deck = shaken_box_commands if isinstance(container, ShakenBox) else cell_commands
    lmp = lammps_class()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        for c in deck(container, {**law, "radius": grains.radius}, dt):
            lmp.command(c)
        n = grains.n_grains
        lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, np.ravel(positions).tolist(),
                         np.ravel(velocities).tolist())
        lmp.command(f"set type 1 diameter {2 * grains.radius!r}")
        lmp.command(f"set type 1 density {grains.density!r}")
        lmp.command("run 0")
    except Exception:
        lmp.close()
        raise
    return lmp


class LammpsRun:
    """LAMMPS from ``sim``'s state, seen as a :class:`edmd.Simulation` is by the samplers:
    ``container``, ``grains``, ``time``, ``positions``, ``velocities`` and
    ``angular_velocities`` (in the grains' order), and ``engine.advance(t)`` (``t`` [s] a
    whole number of steps ``law["dt"]``). Close it (or use it as a context manager)."""

    def __init__(self, sim, law: dict):
        self.container, self.grains, self.dt = sim.container, sim.grains, law["dt"]
        self.lmp = open_lammps(sim.container, sim.grains, law, self.dt, sim.positions, sim.velocities)
        self.steps = 0

    @property
    def engine(self):            # the view's engine is the run itself
        return self

    @property
    def time(self) -> float:
        return self.steps * self.dt

    def advance(self, t: float) -> None:
        if abs(t / self.dt - round(t / self.dt)) > 1e-6:
            raise ValueError(f"t = {t!r} s is not a whole number of LAMMPS steps of {self.dt!r} s")
        steps = round(t / self.dt) - self.steps
        if steps > 0:
            self.lmp.command(f"run {steps} pre no post no")
            self.steps += steps

    def _atoms(self, name: str) -> np.ndarray:
        n = self.grains.n_grains
        order = np.argsort(self.lmp.numpy.extract_atom("id")[:n])   # LAMMPS sorts its atoms
        return self.lmp.numpy.extract_atom(name)[:n][order].copy()

    positions = property(lambda self: self._atoms("x"))
    velocities = property(lambda self: self._atoms("v"))
    angular_velocities = property(lambda self: self._atoms("omega"))

    def close(self) -> None:
        self.lmp.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_lammps(sim, warmup: int, n_periods: int, sampler: GasSampler, law: dict) -> None:
    """LAMMPS from ``sim``'s initial state through ``warmup`` periods and ``n_periods``
    sampled ones of ``sim``'s shaken box, with the contact ``law`` (``dt`` a sampled step)."""
    T, n = sim.container.period, sim.grains.n_grains
    dt, per_sample = sampled_step(T, law["dt"])
    lmp = open_lammps(sim.container, sim.grains, law, dt, sim.positions, sim.velocities)
    try:
        lmp.command(f"run {warmup * PHASES * per_sample} pre no post no")
        touching = np.zeros(n, bool)
        for p in range(n_periods):
            count = 0
            for q in range(PHASES):
                for _ in range(per_sample // CONTACT_STRIDE):
                    lmp.command(f"run {CONTACT_STRIDE} pre no post no")
                    now = lmp.numpy.extract_fix("floor", 1, 2)[:, 0] > 0
                    count += int(np.sum(now & ~touching))
                    touching = now
                x, v = lmp.numpy.extract_atom("x"), lmp.numpy.extract_atom("v")
                w = lmp.numpy.extract_atom("omega")
                sampler.sample(p, (q + 1) % PHASES, x[:n, 2].copy(), v[:n].copy(), w[:n].copy())
            sampler.contacts(p, count, n)
    finally:
        lmp.close()


def _codes(run, log: bool = False):
    """What a run of every code shares: (engine name, warm-up periods, sampled periods, the
    event engine's Simulation from the seed's initial state (its events logged if ``log``), a
    function making our soft engine's Simulation from that state, the LAMMPS contact law (with
    ``clip``, a run parameter, as :func:`_model` has it; ``finer``, another, divides its step),
    the soft engine; ``friction_cap``, a run parameter, our soft engine's friction bound).
    The soft engine and LAMMPS take the soft engine's contact law (at IMPACT_SPEED in a
    shaken box, at the container's default in a cell) and its time step made a sampled one."""
    import edmd
    from edmd.engines.soft.engine import SoftEngine
    from edmd.simulation import split_parameters
    params = dict(run.params)
    engine, warmup, clip = params.pop("engine", "event"), params.pop("warmup"), params.pop("clip", False)
    finer = params.pop("finer", 1)                 # LAMMPS on a step this many times shorter
    cap = params.pop("friction_cap", "positive")   # our soft engine's friction bound
    container, grains, _e, _o, fillings = split_parameters(params)
    options = {"log_size": 40 * grains.n_grains * run.n_periods} if log else None
    start = edmd.Simulation(container, grains, seed=run.seed, fillings=fillings, engine_options=options)
    impact = IMPACT_SPEED if isinstance(container, edmd.ShakenBox) else None
    soft = SoftEngine(container, grains, start.positions, start.velocities, impact_speed=impact, threads=1)
    law = {**contact_law(soft), "dt": sampled_step(container.period, soft.time_step / finer)[0], "clip": clip}

    def ours_soft():
        return edmd.Simulation(container, grains, engine="soft", positions=start.positions,
                               velocities=start.velocities,
                               engine_options={"impact_speed": impact, "dt": law["dt"], "threads": 1,
                                               "friction_cap": cap})
    return engine, warmup, run.n_periods - warmup, start, ours_soft, law, soft


def shaken_gas_run(run, path: Path) -> None:
    """The record of a ``shaken_gas`` run (its parameters those of a ShakenBox and Grains,
    ``engine`` and ``warmup``, the periods left out): engine ``event``, ``soft`` or ``lammps``,
    all from the same initial state of the seed (:func:`_codes`)."""
    from edmd.params import INERTIA_FACTOR

    from ._records import write_checked
    engine, warmup, periods, start, ours_soft, law, soft = _codes(run, log=True)
    grains = start.grains
    sampler = GasSampler(periods, INERTIA_FACTOR * grains.mass * grains.radius**2, grains.mass)
    c0 = time.process_time()
    if engine == "lammps":
        run_lammps(start, warmup, periods, sampler, law)
    else:
        sim = start if engine == "event" else ours_soft()
        run_ours(sim, engine, warmup, periods, sampler, merge=soft.wall_contact.contact_duration)
    write_checked(path, run.identity(), sampler.out, {"cpu_s": time.process_time() - c0, "dt": law["dt"]},
                  layout=run.layout())


def abs_z_bins(cell) -> np.ndarray:
    """Bins of |z| [m] of 1 mm from the mid-plane of ``cell`` to its pistons' farthest reach."""
    return np.arange(0.0, cell.z_range[1] + 0.5e-3, 1e-3)


def sample_cell(sim, warmup: int, n_periods: int) -> dict:
    """What every code records of a cell or box run ``sim`` (a Simulation or a
    :class:`LammpsRun`) after ``warmup`` periods, for ``n_periods`` periods: at the four
    phases of :data:`paper_checks._records.PHASES` (index order) ``ke`` (P, 4), the mean
    kinetic energy of a grain [J] (translation and rotation); in a SpaceGrainsCell also ``D``
    (P, 4), the KS statistic of the reduced heights, and ``zprof`` (P, 4, bins) counts of |z|
    in :func:`abs_z_bins`; and at the periods' ends ``fillings`` (P + 1, K) and
    ``transitions`` (P, K, K) of the compartments, as a run file has them."""
    from edmd import SpaceGrainsCell
    from edmd.files.record import transition_counts
    from edmd.params import INERTIA_FACTOR

    from ._records import PHASES as Q
    from ._records import heights, ks_statistic, phase_samples
    c, g = sim.container, sim.grains
    K, cell = c.n_compartments, isinstance(c, SpaceGrainsCell)
    inertia = INERTIA_FACTOR * g.mass * g.radius**2
    out = {"ke": np.zeros((n_periods, len(Q))), "fillings": np.zeros((n_periods + 1, K), np.int16),
           "transitions": np.zeros((n_periods, K, K), np.int16)}
    if cell:
        bins = abs_z_bins(c)
        out.update(D=np.zeros((n_periods, len(Q))), zprof=np.zeros((n_periods, len(Q), len(bins) - 1), np.int16))
    sim.engine.advance(warmup * c.period)
    comp = c.compartment_of(sim.positions)
    out["fillings"][0] = np.bincount(comp, minlength=K)
    for k, q in phase_samples(sim, range(warmup, warmup + n_periods)):
        p, pos, v, w = k - warmup, sim.positions, sim.velocities, sim.angular_velocities
        out["ke"][p, q] = (0.5 * g.mass * np.mean(np.sum(v * v, axis=1))
                           + 0.5 * inertia * np.mean(np.sum(w * w, axis=1)))
        if cell:
            out["D"][p, q] = ks_statistic(heights(sim))
            out["zprof"][p, q] = np.histogram(np.abs(pos[:, 2]), bins)[0]
        if q == 0:                                    # the period's end
            new = c.compartment_of(pos)
            out["fillings"][p + 1] = np.bincount(new, minlength=K)
            out["transitions"][p] = transition_counts(comp, new, K)
            comp = new
    return out


def cell_sample_run(run, path: Path) -> None:
    """The record of a ``cell_sample`` run (parameters of a cell or shaken box and Grains,
    ``fillings`` optional, ``engine`` and ``warmup``): :func:`sample_cell` of the event
    engine, the soft engine or LAMMPS, all from the seed's initial state (:func:`_codes`)."""
    from ._records import write_checked
    engine, warmup, periods, start, ours_soft, law, _soft = _codes(run)
    c0 = time.process_time()
    if engine == "lammps":
        with LammpsRun(start, law) as lmp:
            out = sample_cell(lmp, warmup, periods)
    else:
        out = sample_cell(start if engine == "event" else ours_soft(), warmup, periods)
    write_checked(path, run.identity(), out, {"cpu_s": time.process_time() - c0, "dt": law["dt"]},
                  layout=run.layout())
