"""The one library of runs and records of the paper checks: identity-checked, atomic, resumable.

Every MD run a check needs is a :class:`RunSpec` (its kind, its plain SI parameters, seed and
length); a :class:`RecordStore` runs the missing ones on a process pool and keeps each as a
small ``.npz`` record the moment it ends. Three kinds of run:

- ``cell``: any container from a uniform start or given fillings, recorded through
  ``edmd.sweep``'s worker (an HDF5 run file with checkpoints while it runs, so an interrupted
  run resumes); when it ends its fillings, transition counts and counters go to the record
  and the HDF5 file is deleted.
- ``onset``: one compartment (no partitions), sampled at the four phases 0, pi/2, pi, 3 pi/2
  of every period (:func:`phase_samples`, the one "D at four phases" loop): the KS statistic
  D and the centre of mass of the heights between the pistons, the histogram of those
  heights, the summed squared speeds and velocities in each height bin (per block of
  :data:`KE_BLOCK` periods, even and odd periods apart: a slab bouncing with period 2 T is
  there in one and not the other), the fractions of grains overlapping one and two others,
  and the engine's cumulative counts (``Engine.stats``, named in the record) after each
  period. A soft-sphere onset run checkpoints every :data:`ONSET_CHECKPOINT` periods
  (``<record>.partial.npz``) and an interrupted one resumes there; an event-driven one starts
  again (it takes seconds).
- ``gas``: the driven gas of a few hundred grains, after :data:`GAS_WARMUP` periods measured
  in blocks of :data:`GAS_BLOCK` periods: granular temperature, piston contacts, grain-grain
  collisions and compartment flux per grain and period, and the density profile along z.
- ``mixture_gas``: the same driven gas of several species (parameter ``species``: each
  species' :class:`edmd.Grains` fields as pairs, ``pair_restitution``: (i, j, value)
  triples; ``n_grains`` their total), after :data:`GAS_WARMUP` periods sampled at every
  period's end, per species: granular temperature, density profile along z, compartment
  flux per grain; grain-grain collisions in the period (all pairs; per species pair from the
  event engine, -1 from the soft engine, which does not count them per species).

A record is trusted only if it is this run's: it holds the run's identity (JSON of kind,
parameters, seed and periods: container, grains, engine and engine options are parameters),
the layout of its kind (:meth:`RunSpec.layout`: the phases, bins and blocks it was sampled
with) and a SHA-256 checksum of those and of every array; a record of another run or layout,
a damaged one or any other file in the folder is not read, and the run is computed again.
Every file is written atomically (a temporary in the same folder, flushed and fsync'ed, then
``os.replace``), so an interrupted write leaves the old file or none, never half of one.

A finished map is packed into one compact :class:`RecordTable` (one ``.npz`` file,
LZMA-compressed, checksummed): for every run its identity and the reduced arrays the check's
rows and figures read (the check's ``reduce`` function), so that the repository keeps a
table of a few MB instead of a thousand raw records. A store reads a run from its raw record
when there is one, from the table otherwise; :meth:`RecordStore.pack` rebuilds the table
from the raw records.
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import sys
import time
import warnings
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from edmd.files.atomic import write_atomically
from edmd.sweep import process_pool

#: Bins of the reduced height u = (z - z_bottom) / gap in [0, 1] of the onset profiles.
PROFILE_BINS = 25
#: Sampling phases of the onset runs (fractions of a period); index 0 is phase 0 (the period end).
PHASES = (0.0, 0.25, 0.5, 0.75)
#: Periods per block of the summed squared speeds and velocities per height bin (``v2_sum``
#: [m^2/s^2], ``v_sum`` [m/s], shaped (block, parity of the period, phase, bin[, axis])).
KE_BLOCK = 10
#: The gas runs: warm-up periods, periods per block, bins of the profile between the pistons.
GAS_WARMUP, GAS_BLOCK, GAS_BINS = 5, 5, 10
#: Periods between the checkpoints of a soft-sphere onset run (an event-driven one takes seconds).
ONSET_CHECKPOINT = 10
#: Periods between the checkpoints of a cell run's HDF5 file: event-driven, soft spheres.
CELL_CHECKPOINT = {"event": 50, "soft": 5}
#: The mixture cell runs: periods between the position snapshots, bins of each species' profile
#: along z between the pistons' mean positions (averaged over the snapshots of the last third).
MIXTURE_SNAPSHOT, MIXTURE_BINS = 25, 10
#: Relative cost of a soft-sphere run (our soft engine, LAMMPS) against an event-driven one
#: (load balancing only).
SOFT_COST = 400.0
#: Format of the record tables (a table of another format is not read).
TABLE_FORMAT = "paper_checks record table 3"
#: Integer fields a table stores as differences between successive rows (their first row
#: kept): fillings change by a few grains a period, and differences compress a third better
#: (integer differences and their cumulative sum are exact, overflow included).
DELTA_FIELDS = ("fillings", "species_fillings")


# -- what a run is ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class RunSpec:
    """One recorded run.

    Attributes
    ----------
    kind : {"cell", "mixture_cell", "gas", "mixture_gas", "onset"}
    parameters : tuple of (str, value)
        SI parameters of :meth:`edmd.Simulation.from_parameters` (``n_grains`` included; the
        container, grains, engine and its options, initial fillings).
    seed, n_periods : int
    stage : int
        Order of computation: lower stages first (a stopped map is complete up to a stage);
        not part of the run's identity.
    """

    kind: str
    parameters: tuple
    seed: int
    n_periods: int
    stage: int = field(default=0, compare=False)   # when it runs, not what it is

    def __post_init__(self):
        if self.kind not in _WORKERS:
            raise ValueError(f"kind={self.kind!r} must be one of {sorted(_WORKERS)}")
        if not (int(self.n_periods) == self.n_periods and self.n_periods >= 1):
            raise ValueError(f"n_periods={self.n_periods!r} must be an integer >= 1")

    @property
    def params(self) -> dict:
        return dict(self.parameters)

    @property
    def engine(self) -> str:
        return self.params.get("engine", "event")

    @property
    def n_grains(self) -> int:
        return int(self.params["n_grains"])

    @property
    def name(self) -> str:
        """Readable file stem: kind, grain parameters, N, seed and length (a label: the key
        of a record is its identity)."""
        p = self.params
        parts = [self.kind] + ([self.engine] if self.engine != "event" else [])
        if "species" in p:          # a mixture: each species' count, radius [mm], density, eps
            species = [dict(g) for g in p["species"]]
            parts.append("+".join(f"{g['n_grains']}r{g['radius'] * 1e3:g}mm" for g in species))
            for key, short, absent in (("density", "rho", 2500.0), ("restitution", "eps", 0.9)):
                parts.append(f"{short}=" + "+".join(f"{g.get(key, absent):g}" for g in species))
            parts += [f"eps{i}{j}={v:g}" for i, j, v in p.get("pair_restitution", ())]
        else:
            parts += [f"eps={p.get('restitution', 0.9):g}", f"mu={p.get('friction', 0.0):g}"]
        for key, short in (("tangential_restitution", "beta0"), ("wall_restitution", "epsw"),
                           ("tc", "tc")):
            if p.get(key) is not None:
                parts.append(f"{short}={p[key]:g}")
        parts += [f"{key}={value:g}" for key, value in p.get("engine_options", ())
                  if key != "threads"]
        if p.get("partition_thickness"):
            parts.append(f"thick={p['partition_thickness'] * 1e3:g}mm")
        if p.get("piston_phase"):
            parts.append(f"phase={p['piston_phase']:.3g}")
        for key, short in (("partition_restitution", "epsp"), ("partition_friction", "mup")):
            if p.get(key) is not None:
                parts.append(f"{short}={p[key]:g}")
        if p.get("fillings"):
            parts.append("start=" + "-".join(str(k) for k in p["fillings"]))
        parts += [f"N={self.n_grains}", f"seed={self.seed}", f"T={self.n_periods}"]
        return "_".join(parts)

    def identity(self) -> str:
        """JSON of everything that defines the run (stored in its record and its table row)."""
        return json.dumps({"kind": self.kind, "parameters": _plain(self.params), "seed": self.seed,
                           "n_periods": self.n_periods}, sort_keys=True)

    def layout(self) -> str:
        """JSON of the sampling constants that shape this kind's record (phases, bins,
        blocks); stored in the record, and a record of another layout is not read."""
        constants = {"onset": {"phases": PHASES, "profile_bins": PROFILE_BINS, "ke_block": KE_BLOCK},
                     "gas": {"warmup": GAS_WARMUP, "block": GAS_BLOCK, "bins": GAS_BINS},
                     "mixture_gas": {"warmup": GAS_WARMUP, "bins": GAS_BINS},
                     "mixture_cell": {"snapshot_every": MIXTURE_SNAPSHOT, "bins": MIXTURE_BINS}}
        if self.kind == "shaken_gas":
            from . import _outside as o
            constants["shaken_gas"] = {"phases": o.PHASES, "bins": o.HEIGHT_BINS.tolist(),
                                       "stride": o.CONTACT_STRIDE, "impact_speed": o.IMPACT_SPEED}
        return json.dumps(constants.get(self.kind, {}), sort_keys=True)

    @property
    def key(self) -> str:
        """The first 12 hex digits of the SHA-256 of :meth:`identity` (in the file name)."""
        return hashlib.sha256(self.identity().encode()).hexdigest()[:12]

    @property
    def cost(self) -> float:
        """Rough relative CPU cost (grain-periods), for load balancing."""
        return float(self.n_grains * self.n_periods) * (SOFT_COST if self.engine in ("soft", "lammps") else 1.0)


def _plain(p: dict) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in p.items()}


def spec(kind: str, parameters: dict, seed: int, n_periods: int, stage: int = 0) -> RunSpec:
    """A :class:`RunSpec` from a parameter dict (sorted into its tuple)."""
    return RunSpec(kind, tuple(sorted(parameters.items())), int(seed), int(n_periods), stage)


# -- checksummed, atomic files ------------------------------------------------------------------
def checksum(arrays: dict) -> str:
    """SHA-256 of named arrays: names, dtypes, shapes and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.asarray(arrays[name])
        a = a if a.flags.c_contiguous else a.copy(order="C")
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_checked(path: Path, identity: str, arrays: dict, stats: dict | None = None, *,
                  layout: str | None = None) -> None:
    """``arrays`` (and ``stats`` as JSON, the record's ``layout``) with ``identity`` and their
    checksum, into the compressed ``.npz`` file ``path``, atomically."""
    body = {"identity": np.array(identity), **arrays}
    if layout is not None:
        body["layout"] = np.array(layout)
    if stats is not None:
        body["stats"] = np.array(json.dumps(stats, sort_keys=True))
    body["checksum"] = np.array(checksum(body))
    write_atomically(path, lambda f: np.savez_compressed(f, **body))


def _read_npz(path):
    """The arrays of the ``.npz`` file ``path`` (nothing unpickled), None if it is absent or
    not a readable one."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def read_checked(path: Path, identity: str, *, layout: str | None = None, legacy: bool = False):
    """The arrays of ``path`` (``stats`` decoded) if it holds ``identity`` (and ``layout``,
    when given) and its checksum matches, else None (absent, damaged, another run's or
    layout's, or not a record).

    ``legacy``: also accept a record written before records had checksums (same identity; the
    zip's own CRC still guards its bytes). Only :meth:`RecordStore.pack` asks for that.
    """
    body = _read_npz(path)
    if body is None or "identity" not in body or str(body["identity"]) != identity:
        return None
    stored = body.pop("checksum", None)
    if stored is None:
        if not legacy:
            return None
    elif str(stored) != checksum(body):
        return None
    elif layout is not None and str(body.get("layout", "")) != layout:
        return None
    out = {k: v for k, v in body.items() if k not in ("identity", "stats", "layout")}
    out["stats"] = json.loads(str(body["stats"])) if "stats" in body else {}
    return out


# -- the one "D at four phases" loop -------------------------------------------------------------
def phase_samples(sim, periods, n_phases: int = len(PHASES)):
    """Advance ``sim`` to each sampling phase of each period in ``periods``, in time order.

    Yields ``(k, q)`` with ``sim`` at t = k T + q T / n_phases for q = 1, ..., n_phases - 1,
    then at the period's end (k + 1) T as q = 0 (phase 0 closes the period), the index
    order of :data:`PHASES`. Every sampling of grains at the phases of the drive (the onset
    records, ``fig1_ks``) goes through it.
    """
    T = sim.container.period
    order = tuple(range(1, n_phases)) + (0,)
    for k in periods:
        for q in order:
            sim.engine.advance(k * T + (q if q else n_phases) * T / n_phases)
            yield k, q


def heights(sim) -> np.ndarray:
    """Reduced heights u = (z - z_bottom) / gap in [0, 1) of ``sim``'s grains now."""
    from edmd.analysis import reduced_heights
    return np.clip(reduced_heights(sim.positions, sim.time, sim.container), 0.0, 1.0 - 1e-12)


def ks_statistic(u) -> float:
    """The raw KS statistic D of reduced heights against the uniform law (edmd.analysis)."""
    from edmd.analysis import ks_uniform_statistic
    return ks_uniform_statistic(u)


# -- the workers: one run into its record --------------------------------------------------------
def _stats_of(stats: dict) -> dict:
    return {k: (float(v) if isinstance(v, (float, np.floating)) else int(v))
            for k, v in stats.items() if isinstance(v, (int, float, np.integer, np.floating))}


def _cell_run(run: RunSpec, path: Path) -> None:
    import edmd
    from edmd.sweep import SweepTask, run_task
    h5 = path.with_suffix(".h5")
    parameters = run.parameters
    if "species" in run.params:                 # a mixture: its Mixture in place of the fields
        mix, rest = mixture_of_parameters(run.params)
        parameters = tuple(sorted({**rest, "grains": mix}.items()))
    profile = run.kind == "mixture_cell"
    # a soft-sphere period takes seconds: checkpoints every few periods (an interrupted run resumes)
    task = SweepTask(parameters=parameters, seed=run.seed, n_periods=run.n_periods,
                     path=str(h5), checkpoint_every=CELL_CHECKPOINT.get(run.engine, 50),
                     snapshot_every=MIXTURE_SNAPSHOT if profile else 0)
    t0 = time.process_time()
    run_task(task)
    r = edmd.load(h5)
    stats = _stats_of(r.stats)
    stats["cpu_s_this_call"] = time.process_time() - t0
    counts = np.int16 if run.n_grains <= np.iinfo(np.int16).max else np.int32
    arrays = {"fillings": r.fillings.astype(counts), "transitions": r.transitions.astype(counts)}
    if r.n_species > 1:
        arrays.update(species_fillings=r.species_fillings.astype(counts),
                      species_transitions=r.species_transitions.astype(counts))
    if profile:
        arrays["species_profile"] = species_profile(h5, run.n_periods)
    write_checked(path, run.identity(), arrays, stats, layout=run.layout())
    h5.unlink()


def species_profile(h5, n_periods: int) -> np.ndarray:
    """(species, MIXTURE_BINS) share of each species' grains per bin of z between the pistons'
    mean positions, averaged over the run file's snapshots in the last third of its periods."""
    from edmd.files import read_run_file
    rf = read_run_file(h5)
    snaps = rf.snapshots
    late = snaps.step >= n_periods - n_periods // 3
    species = rf.grains.species_index
    half = rf.container.piston_distance / 2
    edges = np.linspace(-half, half, MIXTURE_BINS + 1)
    z = snaps.position[late][:, :, 2]
    out = np.empty((rf.grains.n_species, MIXTURE_BINS))
    for a in range(rf.grains.n_species):
        out[a] = np.histogram(z[:, species == a], edges)[0] / z[:, species == a].size
    return out


def _onset_run(run: RunSpec, path: Path) -> None:
    import edmd
    sim = edmd.Simulation.from_parameters(run.params, seed=run.seed)
    P, Q, B = run.n_periods, len(PHASES), PROFILE_BINS
    names = tuple(sim.engine.stats)       # the engines' common counts
    blocks = (P + KE_BLOCK - 1) // KE_BLOCK
    a = {"D": np.empty((P, Q), np.float32), "mean_height": np.empty((P, Q), np.float32),
         "hist": np.empty((P, Q, B), np.int16), "v2_sum": np.zeros((blocks, 2, Q, B)),
         "v_sum": np.zeros((blocks, 2, Q, B, 3)), "counters": np.empty((P, len(names)), np.int64),
         "contacts": np.empty((P, Q, 2), np.float32)}
    partial = path.with_name(path.stem + ".partial.npz")
    start, cpu = _resume_onset(partial, run, sim, a)
    every = ONSET_CHECKPOINT if run.engine == "soft" else 0
    t0 = time.process_time()
    for k, q in phase_samples(sim, range(start, P)):
        u = heights(sim)
        a["D"][k, q] = ks_statistic(u)
        a["mean_height"][k, q] = u.mean() - 0.5
        b = (u * B).astype(np.int64)
        a["hist"][k, q] = np.bincount(b, minlength=B)
        vel = sim.velocities
        v2 = (vel ** 2).sum(axis=1)
        a["v2_sum"][k // KE_BLOCK, k % 2, q] += np.bincount(b, weights=v2, minlength=B)
        for d in range(3):
            a["v_sum"][k // KE_BLOCK, k % 2, q, :, d] += np.bincount(b, weights=vel[:, d],
                                                                      minlength=B)
        a["contacts"][k, q] = contact_fractions(sim.positions, sim.grains.radius)
        if q:
            continue
        stats = sim.engine.stats                       # the period is complete
        a["counters"][k] = [stats[name] for name in names]
        if every and (k + 1) % every == 0 and k + 1 < P:
            state = sim.engine.state()
            saved = {"done": np.array(k + 1), "cpu_s": np.array(cpu + time.process_time() - t0),
                     "engine_counters": sim.engine.counters, **a,
                     **{f"state_{key}": np.asarray(v) for key, v in state.items()}}
            write_checked(partial, run.identity(), saved, layout=run.layout())
            sim.restore(state)            # an interrupted run and this one go on alike
    stats = {**{k: int(v) for k, v in sim.engine.stats.items() if isinstance(v, (int, np.integer))},
             "cpu_s": cpu + time.process_time() - t0, "counter_names": list(names)}
    a["v2_sum"], a["v_sum"] = a["v2_sum"].astype(np.float32), a["v_sum"].astype(np.float32)
    _save_record(path, run, stats, a)
    partial.unlink(missing_ok=True)


def _save_record(path: Path, run: RunSpec, stats: dict, arrays: dict) -> None:
    write_checked(path, run.identity(), arrays, stats, layout=run.layout())


def _resume_onset(partial: Path, run: RunSpec, sim, arrays: dict) -> tuple[int, float]:
    """(periods done, CPU seconds spent) of the checkpoint of an interrupted onset run,
    restoring ``sim`` and filling ``arrays`` from it; (0, 0) without a valid one of this run."""
    saved = read_checked(partial, run.identity(), layout=run.layout())
    if saved is None:
        return 0, 0.0
    for key, arr in arrays.items():
        arr[...] = saved[key]
    state = {key.removeprefix("state_"): (saved[key].item() if saved[key].ndim == 0 else saved[key])
             for key in saved if key.startswith("state_")}
    sim.restore(state, saved["engine_counters"])
    return int(saved["done"]), float(saved["cpu_s"])


def piston_contacts(log, t0: float, t1: float, tc: float) -> int:
    """Distinct grain-piston contacts in (t0, t1] [s] from an event-engine log: hits of a grain
    on a piston less than ``tc`` after its previous hit on it are left out. Those are the TC
    rule's chatter of a grain resting on the accelerating piston (elastic re-hits just under
    t_c apart, 5.5 % of the hits in the paper's cell, none closer than t_c / 2), one sustained
    contact of the soft model."""
    from edmd.physics import EV_PISTON
    p = log[log[:, 1] == EV_PISTON]
    order = np.lexsort((p[:, 0], p[:, 3], p[:, 2]))
    t, key = p[order, 0], p[order, 2] * 2 + p[order, 3]
    repeat = np.zeros(len(t), bool)
    repeat[1:] = (key[1:] == key[:-1]) & (np.diff(t) < tc)
    inside = (t > t0) & (t <= t1)
    return int(np.sum(inside & ~repeat))


def _gas_run(run: RunSpec, path: Path) -> None:
    import edmd
    params = run.params
    n, blocks = run.n_grains, (run.n_periods - GAS_WARMUP) // GAS_BLOCK
    if run.engine == "event":
        # about 3 logged events per grain and period; checked below
        params["engine_options"] = {**dict(params.get("engine_options", ())),
                                    "log_size": 20 * n * run.n_periods}
    sim = edmd.Simulation.from_parameters(params, seed=run.seed)
    half = sim.container.piston_distance / 2
    bins = np.linspace(-half, half, GAS_BINS + 1)
    out = {"T": np.empty(blocks), "piston": np.empty(blocks), "pairs": np.empty(blocks),
           "flux": np.empty(blocks), "profile": np.empty((blocks, GAS_BINS))}
    c0 = time.process_time()
    sim.run(GAS_WARMUP, progress=False)
    for b in range(blocks):
        temps, profiles = [], []

        def sample(s, _k):
            v = s.velocities
            temps.append(s.grains.mass * float(np.mean(np.sum(v * v, axis=1))) / 3)
            profiles.append(np.histogram(s.positions[:, 2], bins)[0] / n)

        t0 = sim.time
        r = sim.run(GAS_BLOCK, callback=sample, progress=False)
        moved = r.transitions.sum() - np.trace(r.transitions, axis1=1, axis2=2).sum()
        if run.engine == "event":
            log = sim.engine.logged_events
            if len(log) >= sim.engine.event_log.shape[0]:
                raise RuntimeError("the event log is too short for the piston contacts")
            contacts = piston_contacts(log, t0, sim.time, sim.engine.metadata()["event.tc"])
        else:
            contacts = r.stats["piston_collisions"]
        out["T"][b] = np.mean(temps)
        out["piston"][b] = contacts / n / GAS_BLOCK
        out["pairs"][b] = r.stats["collisions"] / n / GAS_BLOCK
        out["flux"][b] = moved / n / GAS_BLOCK
        out["profile"][b] = np.mean(profiles, axis=0)
    _save_record(path, run, {"cpu_s": time.process_time() - c0}, out)


def mixture_parameters(mix) -> dict:
    """The parameters of :class:`edmd.Mixture` ``mix`` as plain values for a :class:`RunSpec`:
    ``species`` (each species' :class:`edmd.Grains` fields), each pair table given (rows i, j,
    value) and ``n_grains``; :func:`mixture_of_parameters` reads them back."""
    from edmd.params import PAIR_TABLES
    out = {"species": tuple(tuple(sorted(asdict(g).items())) for g in mix.species),
           "n_grains": mix.n_grains}
    for keyword in PAIR_TABLES.values():
        if getattr(mix, keyword):
            out[keyword] = tuple((i, j, float(v)) for (i, j), v in sorted(getattr(mix, keyword).items()))
    return out


def mixture_of_parameters(params: dict):
    """The :class:`edmd.Mixture` of a run's parameters (``species`` and the pair tables, as
    :func:`mixture_parameters` writes them) and the remaining parameters (``n_grains``
    dropped)."""
    import edmd
    from edmd.params import PAIR_TABLES
    params = dict(params)
    species = [edmd.Grains(**dict(g)) for g in params.pop("species")]
    tables = {keyword: {(int(i), int(j)): float(v) for i, j, v in params.pop(keyword, ())} or None
              for keyword in PAIR_TABLES.values()}
    params.pop("n_grains")
    return edmd.Mixture(species, **tables), params


def _mixture_gas_run(run: RunSpec, path: Path) -> None:
    import edmd
    mix, params = mixture_of_parameters(run.params)
    sim = edmd.Simulation.from_parameters({**params, "grains": mix}, seed=run.seed)
    P, S, counts = run.n_periods - GAS_WARMUP, mix.n_species, np.array(mix.counts)
    half = sim.container.piston_distance / 2
    bins = np.linspace(-half, half, GAS_BINS + 1)
    species = mix.species_index
    out = {"T": np.empty((P, S)), "profile": np.empty((P, S, GAS_BINS), np.float32),
           "collisions": np.empty(P, np.int64), "species_collisions": np.full((P, S, S), -1, np.int64)}
    c0 = time.process_time()
    sim.run(GAS_WARMUP, progress=False)
    event = run.engine == "event"
    last = [sim.engine.stats["collisions"], sim.engine.species_collisions if event else None]

    def sample(s, k):
        out["T"][k - 1] = s.species_temperatures()
        z = s.positions[:, 2]
        for a in range(S):
            out["profile"][k - 1, a] = np.histogram(z[species == a], bins)[0] / counts[a]
        now = s.engine.stats["collisions"]
        out["collisions"][k - 1], last[0] = now - last[0], now
        if event:
            now = s.engine.species_collisions
            out["species_collisions"][k - 1], last[1] = now - last[1], now

    r = sim.run(P, callback=sample, progress=False)
    tr = r.species_transitions                                  # (P, K, K, S)
    moved = tr.sum(axis=(1, 2)) - np.trace(tr, axis1=1, axis2=2)
    out["flux"] = moved / counts                                # (P, S) per grain and period
    _save_record(path, run, {"cpu_s": time.process_time() - c0}, out)


def contact_fractions(positions, radius: float) -> tuple[float, float]:
    """Fractions of the grains overlapping at least one and at least two others (soft spheres
    in contact; hard spheres only touch at a collision instant)."""
    from scipy.spatial import cKDTree
    pairs = cKDTree(positions).query_pairs(2.0 * radius, output_type="ndarray")
    touching = np.bincount(pairs.ravel(), minlength=len(positions))
    return float(np.mean(touching >= 1)), float(np.mean(touching >= 2))


def _shaken_gas_run(run: RunSpec, path: Path) -> None:
    from ._outside import shaken_gas_run
    shaken_gas_run(run, path)


def _cell_sample_run(run: RunSpec, path: Path) -> None:
    from ._outside import cell_sample_run
    cell_sample_run(run, path)


_WORKERS = {"cell": _cell_run, "mixture_cell": _cell_run, "gas": _gas_run, "mixture_gas": _mixture_gas_run,
            "onset": _onset_run, "shaken_gas": _shaken_gas_run,
            "cell_sample": _cell_sample_run}


def _work(run: RunSpec, path: str) -> tuple[str, float]:
    t0 = time.perf_counter()
    _WORKERS[run.kind](run, Path(path))
    return run.name, time.perf_counter() - t0


# -- the compact table of a finished map ----------------------------------------------------------
class RecordTable:
    """The reduced records of many runs in one checksummed, LZMA-compressed ``.npz`` file.

    Members: ``format``; ``identity``, ``layout`` (:meth:`RunSpec.layout`) and ``stats`` (R,)
    JSON texts; for each array
    field ``f`` of the rows, ``f`` (the rows' arrays flattened and concatenated, one dtype;
    those of :data:`DELTA_FIELDS` as differences along their first axis), ``f@rows`` (R + 1,)
    offsets into it and ``f@shape`` (R,) JSON shapes (``null``: the row has no ``f``);
    ``checksum``, the SHA-256 of all the others. A table whose checksum or format does not
    match is not read.
    """

    def __init__(self, rows: dict):
        #: identity -> reduced record (arrays and ``stats``)
        self.rows = dict(rows)

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        return f"RecordTable({len(self.rows)} runs)"

    def get(self, identity: str, layout: str | None = None):
        """The row of ``identity`` (None if absent, or of another ``layout`` when given)."""
        row = self.rows.get(identity)
        if row is None or (layout is not None and row.get("layout") != layout):
            return None
        return {k: v for k, v in row.items() if k != "layout"}

    def arrays(self) -> dict:
        """The members of the table file (without ``checksum``)."""
        ids = list(self.rows)
        fields = sorted({k for rec in self.rows.values() for k in rec if k not in ("stats", "layout")})
        out = {"format": np.array(TABLE_FORMAT), "identity": np.array(ids, dtype=str),
               "layout": np.array([self.rows[i].get("layout", "") for i in ids], dtype=str),
               "stats": np.array([json.dumps(self.rows[i].get("stats", {}), sort_keys=True)
                                  for i in ids], dtype=str)}
        for f in fields:
            vals = [np.asarray(self.rows[i][f]) if f in self.rows[i] else None for i in ids]
            dtypes = {v.dtype for v in vals if v is not None}
            if len(dtypes) != 1:
                raise ValueError(f"field {f!r}: the rows disagree in dtype ({sorted(map(str, dtypes))})")
            out[f] = np.concatenate([_encode(f, v).ravel() for v in vals if v is not None])
            out[f"{f}@rows"] = np.concatenate(
                [[0], np.cumsum([0 if v is None else v.size for v in vals])]).astype(np.int64)
            out[f"{f}@shape"] = np.array([json.dumps(None if v is None else list(v.shape))
                                          for v in vals], dtype=str)
        return out

    def save(self, path) -> Path:
        """Write the table to ``path`` atomically; returns the path."""
        body = self.arrays()
        body["checksum"] = np.array(checksum(body))

        def write(f):
            with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_LZMA) as zf:
                for name, arr in body.items():
                    with zf.open(f"{name}.npy", "w", force_zip64=True) as member:
                        np.lib.format.write_array(member, np.asarray(arr), allow_pickle=False)
        write_atomically(path, write)
        return Path(path)

    @classmethod
    def load(cls, path):
        """The table of ``path``; None if absent, damaged, of another format or checksum."""
        body = _read_npz(path)
        if body is None:
            return None
        stored = body.pop("checksum", None)
        if stored is None or str(stored) != checksum(body) or str(body.get("format")) != TABLE_FORMAT:
            return None
        ids = [str(i) for i in body["identity"]]
        rows = {i: {"stats": json.loads(str(s)), "layout": str(lay)}
                for i, s, lay in zip(ids, body["stats"], body["layout"])}
        for name in body:
            if "@" in name or name in ("format", "identity", "stats", "layout"):
                continue
            offsets, shapes = body[f"{name}@rows"], body[f"{name}@shape"]
            for r, i in enumerate(ids):
                shape = json.loads(str(shapes[r]))
                if shape is not None:
                    rows[i][name] = _decode(name, body[name][offsets[r]:offsets[r + 1]].reshape(shape))
        return cls(rows)


def cell_summary(run: RunSpec, rec: dict) -> dict:
    """The compact form of a cell record (a row of a record table): ``fillings`` (T + 1, K),
    ``outflows`` (T, K) = fillings - the grains that stayed (what the flux statistics X_n
    read, :func:`reduced.outflow_statistics`), ``flows`` (K, K) the transition counts summed
    over the run (what ``reduced.estimate_flux_matrix`` reads), and ``stats``."""
    fillings = np.asarray(rec["fillings"])
    transitions = np.asarray(rec["transitions"])
    stay = np.diagonal(transitions, axis1=1, axis2=2)
    return {"fillings": fillings, "outflows": (fillings[:-1] - stay).astype(fillings.dtype),
            "flows": transitions.sum(axis=0, dtype=np.int64), "stats": rec["stats"]}


def _encode(name: str, value: np.ndarray) -> np.ndarray:
    if name in DELTA_FIELDS and value.ndim and len(value) and np.issubdtype(value.dtype, np.integer):
        return np.concatenate([value[:1], np.diff(value, axis=0)]).astype(value.dtype)
    return value


def _decode(name: str, value: np.ndarray) -> np.ndarray:
    if name in DELTA_FIELDS and value.ndim and len(value) and np.issubdtype(value.dtype, np.integer):
        return np.cumsum(value, axis=0, dtype=value.dtype)
    return value


# -- the store ------------------------------------------------------------------------------------
def species_summary(run: RunSpec, rec: dict) -> dict:
    """The compact form of a mixture's cell record: each species' fillings and transitions
    (and profile, if recorded) and ``stats``; the totals over species are their sums."""
    return {k: v for k, v in rec.items() if k not in ("fillings", "transitions")}


def keep_all(run: RunSpec, rec: dict) -> dict:
    """The default reduction: the raw record itself."""
    return rec


class RecordStore:
    """The records of one group of runs: a folder of raw records and, optionally, its table.

    Parameters
    ----------
    folder : path
        Raw records (``<name>_<key>.npz``; a cell run's HDF5 file with its checkpoints while
        it runs, an onset run's ``.partial.npz``).
    table : path, optional
        The group's :class:`RecordTable` (read if it exists and checks out).
    reduce : callable, optional
        ``reduce(run, raw record) -> record``: what the check reads of a run (and what the
        table keeps); default the raw record.
    use_table : bool
        False: ignore the table (regenerate every raw record).
    """

    def __init__(self, folder, *, table=None, reduce=keep_all, use_table: bool = True):
        self.folder = Path(folder)
        self.table_path = None if table is None else Path(table)
        self.reduce = reduce
        self.use_table = use_table
        self._table = None

    def __repr__(self) -> str:
        return f"RecordStore({str(self.folder)!r}, table={str(self.table_path)!r})"

    def path(self, run: RunSpec) -> Path:
        """The raw record of ``run``: its readable name and the key of its identity."""
        return self.folder / f"{run.name}_{run.key}.npz"

    @property
    def table(self) -> RecordTable | None:
        """The group's table (empty if there is none; a table that does not check out is
        ignored with a warning), None without a table path or with ``use_table=False``."""
        if self._table is None and self.use_table and self.table_path is not None:
            self._table = RecordTable.load(self.table_path)
            if self._table is None:
                if self.table_path.exists():
                    warnings.warn(f"{self.table_path}: not a record table of this format, or its "
                                  "checksum does not match: ignored", stacklevel=2)
                self._table = RecordTable({})
        return self._table

    def raw(self, run: RunSpec, *, legacy: bool = False):
        """The raw record of ``run`` (checked), None without a valid one. ``legacy``: also a
        record of the format before checksums, under its former name ``<name>.npz``."""
        rec = read_checked(self.path(run), run.identity(), layout=run.layout())
        if rec is None and legacy:
            rec = read_checked(self.folder / f"{run.name}.npz", run.identity(), legacy=True)
        return rec

    def put(self, run: RunSpec, arrays: dict, stats: dict | None = None) -> Path:
        """Write ``arrays`` and ``stats`` as the raw record of ``run`` (atomically, with its
        identity, layout and checksum); the workers' records are written the same way."""
        self.folder.mkdir(parents=True, exist_ok=True)
        write_checked(self.path(run), run.identity(), arrays, stats or {}, layout=run.layout())
        return self.path(run)

    def get(self, run: RunSpec):
        """The (reduced) record of ``run``: from its raw record, else from the table; None."""
        rec = self.raw(run)
        if rec is not None:
            return self.reduce(run, rec)
        table = self.table
        return None if table is None else table.get(run.identity(), run.layout())

    def records(self, runs) -> dict:
        """{run: record} of the runs on record."""
        return {r: rec for r in dict.fromkeys(runs) if (rec := self.get(r)) is not None}

    def compute(self, runs, *, jobs: int = 2, echo=print, label: str = "runs") -> dict:
        """Run every run that is not on record yet, lower stages first, on ``jobs`` processes.

        Records are written the moment a run ends, so an interrupted call loses at most the
        runs in progress (a cell run resumes from its last checkpoint, a soft onset run from
        its partial record). A run that fails is reported and the others go on (a rerun tries
        it again). Returns ``{"made": count, "failed": {name: error}}``.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        runs = list(dict.fromkeys(runs))        # a run planned twice (two stages) runs once
        todo = [r for r in runs if self.get(r) is None]
        # lower stages first; inside a stage the costliest first (the pool stays busy)
        todo.sort(key=lambda r: (r.stage, -r.cost))
        failed = {}
        if not todo:
            return {"made": 0, "failed": failed}
        echo(f"{label}: {len(runs) - len(todo)} of {len(runs)} runs on record, "
             f"{len(todo)} to run in {self.folder}")
        t0 = time.perf_counter()

        def report(i, run, outcome):
            if isinstance(outcome, Exception):
                failed[run.name] = f"{type(outcome).__name__}: {outcome}"
                echo(f"  [{i}/{len(todo)}] {run.name} FAILED: {failed[run.name]}")
            else:
                echo(f"  [{i}/{len(todo)}] {run.name}: {outcome:.0f} s "
                     f"(elapsed {time.perf_counter() - t0:.0f} s)")
            sys.stdout.flush()

        if jobs <= 1 or len(todo) == 1:
            for i, r in enumerate(todo, 1):
                try:
                    outcome = _work(r, str(self.path(r)))[1]
                except Exception as exc:  # noqa: BLE001 - reported, the others go on
                    outcome = exc
                report(i, r, outcome)
        else:
            with process_pool(min(jobs, len(todo))) as ex:
                futures = {ex.submit(_work, r, str(self.path(r))): r for r in todo}
                for i, f in enumerate(cf.as_completed(futures), 1):
                    exc = f.exception()
                    report(i, futures[f], exc if exc is not None else f.result()[1])
        return {"made": len(todo) - len(failed), "failed": failed}

    def pack(self, runs) -> dict:
        """Rebuild the table from the raw records of ``runs`` (records of the format before
        checksums included), keeping the table's rows of runs that have no raw record.
        Returns ``{"rows", "from_records", "path", "bytes"}``."""
        if self.table_path is None:
            raise ValueError("this store has no table path")
        old = RecordTable.load(self.table_path) or RecordTable({})
        rows, fresh = {}, 0
        for r in dict.fromkeys(runs):
            raw = self.raw(r, legacy=True)
            if raw is not None:
                rows[r.identity()] = {**self.reduce(r, raw), "layout": r.layout()}
                fresh += 1
            elif (kept := old.get(r.identity(), r.layout())) is not None:
                rows[r.identity()] = {**kept, "layout": r.layout()}
        path = RecordTable(rows).save(self.table_path)
        self._table = None
        return {"rows": len(rows), "from_records": fresh, "path": path, "bytes": path.stat().st_size}


def pack_text(packed: dict) -> str:
    """One line on a :meth:`RecordStore.pack`: rows, where from, the table and its size."""
    return (f"{packed['rows']} runs in the table {packed['path']} ({packed['from_records']} "
            f"from raw records; {packed['bytes'] / 1e6:.2f} MB)")


__all__ = ["CELL_CHECKPOINT", "GAS_BINS", "KE_BLOCK", "PHASES", "PROFILE_BINS", "RecordStore",
           "RecordTable", "RunSpec", "cell_summary", "checksum", "contact_fractions", "heights",
           "ks_statistic", "mixture_of_parameters", "pack_text", "phase_samples", "piston_contacts",
           "read_checked", "spec", "write_checked"]
