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
  sin(omega t)`` along z as a ``fix gravity`` with a time-dependent magnitude.

The shaken gas is sampled alike in every code (:class:`GasSampler`): at PHASES phases of
every period the heights (a profile) and the kinetic energy, and the contacts with the floor
between samples (the event engine's TC chatter on the floor counted as one contact, as the
soft models have it; LAMMPS' contact flags read every :data:`CONTACT_STRIDE` steps, a tenth
of a wall contact or less).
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
    eps, xgt = (law["eps_wall"], law["xgt_wall"]) if wall else (law["eps"], law["xgt"])
    return (f"hooke {law['kn']!r} {eps!r} damping coeff_restitution "
            f"tangential linear_nohistory {xgt!r} {law['mu']!r}")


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
    mid-plane), before its atoms: the pistons are walls that wiggle, the bottom one by +A
    sin(omega t), the top one by -A sin(omega t); partitions as slabs (:func:`slab_commands`)."""
    if cell.piston_phase or any(cell.gravity) or math.isfinite(cell.drive_stop):
        raise ValueError("the LAMMPS deck holds a cell without field or stop, its pistons in "
                         "phase opposition")
    lx, ly = cell.extent
    half, reach, T = cell.piston_distance / 2, cell.z_range[1], cell.period
    wall = _model(law, True)
    return [*_common_commands(law, dt, f"0 {lx!r} 0 {ly!r} {-reach!r} {reach!r}"),
            f"fix sides_x all wall/gran granular {wall} xplane 0 {lx!r}",
            f"fix sides_y all wall/gran granular {wall} yplane 0 {ly!r}",
            f"fix bottom all wall/gran granular {wall} zplane {-half!r} NULL wiggle z {cell.amplitude!r} {T!r}",
            f"fix top all wall/gran granular {wall} zplane NULL {half!r} wiggle z {-cell.amplitude!r} {T!r}",
            *slab_commands(cell, law)]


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


def run_lammps(sim, warmup: int, n_periods: int, sampler: GasSampler, law: dict) -> None:
    """LAMMPS from ``sim``'s initial state through ``warmup`` periods and ``n_periods``
    sampled ones of ``sim``'s shaken box, with the contact ``law`` (``dt`` a sampled step)."""
    lammps = lammps_class()
    T, n = sim.container.period, sim.grains.n_grains
    dt, per_sample = sampled_step(T, law["dt"])
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        for c in shaken_box_commands(sim.container, {**law, "radius": sim.grains.radius}, dt):
            lmp.command(c)
        lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, sim.positions.ravel().tolist(),
                         sim.velocities.ravel().tolist())
        g = sim.grains
        lmp.command(f"set type 1 diameter {2 * g.radius!r}")
        lmp.command(f"set type 1 density {g.density!r}")
        lmp.command("run 0")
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


def shaken_gas_run(run, path: Path) -> None:
    """The record of a ``shaken_gas`` run (its parameters those of a ShakenBox and Grains,
    ``engine`` and ``warmup``, the periods left out): engine ``event``, ``soft`` or ``lammps``, all from
    the same initial state of the seed; the soft engine and LAMMPS with the contact law of
    the soft engine at IMPACT_SPEED and its time step made a sampled one."""
    import edmd
    from edmd.engines.soft.engine import SoftEngine
    from edmd.params import INERTIA_FACTOR
    from edmd.simulation import split_parameters

    from ._records import write_checked
    params = dict(run.params)
    engine, warmup = params.pop("engine", "event"), params.pop("warmup")
    container, grains, _e, _o, _f = split_parameters(params)
    periods = run.n_periods - warmup
    start = edmd.Simulation(container, grains, seed=run.seed,
                            engine_options={"log_size": 40 * grains.n_grains * run.n_periods})
    soft = SoftEngine(container, grains, start.positions, start.velocities, impact_speed=IMPACT_SPEED,
                      threads=1)
    law = {**contact_law(soft), "dt": sampled_step(container.period, soft.time_step)[0]}
    sampler = GasSampler(periods, INERTIA_FACTOR * grains.mass * grains.radius**2, grains.mass)
    c0 = time.process_time()
    if engine == "lammps":
        run_lammps(start, warmup, periods, sampler, law)
    else:
        sim = start if engine == "event" else edmd.Simulation(
            container, grains, seed=run.seed, engine="soft",
            engine_options={"impact_speed": IMPACT_SPEED, "dt": law["dt"], "threads": 1})
        run_ours(sim, engine, warmup, periods, sampler, merge=soft.wall_contact.contact_duration)
    write_checked(path, run.identity(), sampler.out, {"cpu_s": time.process_time() - c0, "dt": law["dt"]},
                  layout=run.layout())
