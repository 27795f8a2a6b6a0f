"""The record of a run: :class:`Run` (the sampled observables) and its HDF5 run file
(:class:`RunFile`: the run, its parameters, its latest checkpoint and snapshots), written
and read with checksums.

One file holds one recording and is rewritten atomically (write ``<path>.tmp`` in the same
folder, flush, fsync, ``os.replace``) at every checkpoint, so a file on disk is always a
complete, consistent one. Layout (``SCHEMA_VERSION`` 2; a file of one :class:`Grains` is
written as schema 1, which is schema 2 without the mixture's parts, so that it reads as before)::

    /                       attrs: format, schema_version, complete, checksum (sha256)
    /h5md                   attrs: version = (1, 1); /h5md/author, /h5md/creator (name, version)
    /parameters             attrs: container_type, engine, seed, package_version, n_periods,
                                   start_period, checkpoint_every, snapshot_every, initial_fillings
    /parameters/container   attrs: the container's fields [SI]
    /parameters/grains      attrs: the Grains fields [SI]; for a Mixture (schema 2): species (its
                                   number n_s of species) and its pair tables pair_restitution,
                                   pair_friction, pair_tangential_restitution, each an (m, 3)
                                   array of rows (i, j, value) with i <= j, or empty (not given)
    /parameters/grains/species_<s>  (a Mixture, s = 0 .. n_s - 1) attrs: the Grains fields of species s
    /parameters/engine_options attrs: extra engine arguments
    /run                    datasets: fillings (S+1, K), transitions (S, K, K), times (S+1,) [s],
                                      kinetic_energy (S+1,) [J]; for a Mixture also
                                      species_fillings (S+1, K, n_s), species_transitions
                                      (S, K, K, n_s)
    /run/stats, /run/metadata  attrs: Run.stats, Run.metadata
    /checkpoint             attrs: time [s], period_index, engine, rng_state (JSON text)
                            datasets: counters and every array of ``engine.state()``
    /particles/all/box      attrs: dimension, boundary; dataset edges [m]
    /particles/all/{position,velocity}/{step,time,value}   H5MD time series [m, m/s]

Every attribute is a plain number, string or numeric array (``None`` is an empty
attribute); nothing is pickled or evaluated on load. The checksum covers every dataset and
attribute, so a corrupt, truncated or half-written file raises :class:`RunFileError` rather
than being used.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..geometry import CONTAINERS, PeriodicBox, container_fields, container_from_fields
from ..params import PAIR_TABLES, Grains, Mixture, ParameterError
from ._attrs import from_attr, read_attrs, to_attr, write_attrs
from .atomic import write_atomically

SCHEMA_VERSION = 2
#: The schema versions read: 1 (one Grains) and 2 (a Mixture too).
SCHEMA_VERSIONS = (1, 2)
FORMAT = "granular-demon run"
_CONTAINERS = CONTAINERS
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "Philox", "SFC64")
_RUN_DATASETS = ("fillings", "transitions", "times", "kinetic_energy")


class RunFileError(ValueError):
    """A run file that is missing, unreadable, truncated, corrupt or of another schema."""


# -- the run ---------------------------------------------------------------------------------------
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
    species_fillings : int array (n_samples + 1, K, n_species)
        Grains of each species per compartment (a one-species run: ``fillings[..., None]``);
        summed over the species, :attr:`fillings`.
    species_transitions : int array (n_samples, K, K, n_species)
        :attr:`transitions` species by species.
    """

    fillings: np.ndarray
    transitions: np.ndarray
    times: np.ndarray
    stats: dict
    kinetic_energy: np.ndarray
    metadata: dict = field(default_factory=dict)
    species_fillings: np.ndarray | None = None
    species_transitions: np.ndarray | None = None

    def __post_init__(self):
        if self.species_fillings is None:
            self.species_fillings = np.asarray(self.fillings)[..., None]
        if self.species_transitions is None:
            self.species_transitions = np.asarray(self.transitions)[..., None]

    @property
    def n_species(self) -> int:
        """Number of species."""
        return self.species_fillings.shape[2]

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
        """Write this run (no checkpoint, no snapshots) to an HDF5 run file (:mod:`edmd.files`);
        its container, grains, engine and seed come from :attr:`metadata`."""
        save_run(path, self)

    @classmethod
    def load(cls, path) -> "Run":
        """The run recorded in an HDF5 run file (verified; see :func:`read_run_file`)."""
        return load(path)

    def plot(self, ax=None):
        """Fillings against t / T with the homogeneous filling N / K (:func:`edmd.plot.fillings`);
        returns the Axes."""
        from ..plot import fillings
        return fillings(self, ax)


# -- grains as plain values --------------------------------------------------------------------------
def _pair_rows(table) -> tuple | None:
    """A Mixture's pair table as rows (i, j, value), i <= j, in order (None: not given)."""
    if table is None:
        return None
    return tuple((i, j, v) for (i, j), v in sorted(table.items()))


def _pair_table(rows, name: str) -> dict | None:
    """The pair table of rows (i, j, value) or of their numbers in a row (None: not given)."""
    if rows is None:
        return None
    arr = np.asarray(rows, dtype=float)
    if arr.size % 3:
        raise ParameterError(f"{name}={rows!r} must be rows (i, j, value): a multiple of 3 numbers",
                             fields=(name,))
    table = {}
    for i, j, value in arr.reshape(-1, 3):
        if not (i == int(i) and j == int(j)):
            raise ParameterError(f"{name}: ({i}, {j}) must be integer species indices",
                                 fields=(name,))
        table[(int(i), int(j))] = float(value)
    return table


def grains_fields(grains) -> dict:
    """The grains of a run as flat plain values (what a run's metadata records under
    ``grains.``): the :class:`Grains` fields, or for a :class:`Mixture` ``species`` (the number
    of species), ``<s>.<field>`` for the fields of species s, and each pair table
    (``pair_restitution``, ...) as the numbers i, j, value of its rows in a row (``None``: not
    given). :func:`grains_from_fields` rebuilds them.

    Examples
    --------
    >>> mix = Mixture([Grains(n_grains=20), Grains(n_grains=5, radius=1e-3)],
    ...               pair_restitution={(0, 1): 0.8})
    >>> fields = grains_fields(mix)
    >>> fields["species"], fields["1.radius"], fields["pair_restitution"], fields["pair_friction"]
    (2, 0.001, (0, 1, 0.8), None)
    >>> grains_from_fields(fields) == mix
    True
    """
    if isinstance(grains, Grains):
        return dataclasses.asdict(grains)
    if not isinstance(grains, Mixture):
        raise ParameterError(f"grains={grains!r} must be an edmd.Grains or an edmd.Mixture",
                             fields=("grains",))
    out = {"species": grains.n_species}
    for s, g in enumerate(grains.species):
        out.update({f"{s}.{k}": v for k, v in dataclasses.asdict(g).items()})
    for keyword in PAIR_TABLES.values():
        rows = _pair_rows(getattr(grains, keyword))
        out[keyword] = None if rows is None else tuple(x for row in rows for x in row)
    return out


def grains_from_fields(values: dict):
    """The :class:`Grains` or :class:`Mixture` that :func:`grains_fields` describes."""
    values = dict(values)
    if "species" not in values:
        return Grains(**values)
    n = values.pop("species")
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ParameterError(f"species={n!r} must be an integer >= 1 (the number of species)",
                             fields=("species",))
    tables = {k: _pair_table(values.pop(k), k) for k in PAIR_TABLES.values() if k in values}
    species = []
    for s in range(n):
        prefix = f"{s}."
        species.append(Grains(**{k[len(prefix):]: values.pop(k) for k in list(values)
                                 if k.startswith(prefix)}))
    if values:
        raise ParameterError(f"unknown mixture fields {sorted(values)}: allowed are species, "
                             f"<s>.<Grains field> for s in 0..{n - 1} and "
                             f"{', '.join(PAIR_TABLES.values())}", fields=sorted(values))
    return Mixture(species, **tables)


def _write_grains(group, grains) -> None:
    """/parameters/grains: the Grains fields, or a Mixture's species and pair tables."""
    if isinstance(grains, Grains):
        write_attrs(group, dataclasses.asdict(grains))
        return
    write_attrs(group, {"species": grains.n_species})
    for keyword in PAIR_TABLES.values():
        rows = _pair_rows(getattr(grains, keyword))
        group.attrs[keyword] = to_attr(keyword, None if rows is None else
                                       np.array(rows, dtype=float).reshape(-1, 3))
    for s, g in enumerate(grains.species):
        write_attrs(group.create_group(f"species_{s}"), dataclasses.asdict(g))


def _read_grains(group, where: str):
    """The Grains or Mixture of /parameters/grains."""
    values = read_attrs(group)
    if "species" not in values:
        if len(group):
            raise RunFileError(f"{where}: /parameters/grains holds groups {sorted(group)} but "
                               "no species count")
        return _dataclass_from_attrs(Grains, values, where)
    n = values.pop("species")
    names = [f"species_{s}" for s in range(n)] if isinstance(n, int) and n >= 1 else None
    if names is None or sorted(group) != sorted(names):
        raise RunFileError(f"{where}: /parameters/grains says species={n!r} and holds groups "
                           f"{sorted(group)}: a mixture of n species holds species_0 .. "
                           "species_<n-1>")
    unknown = set(values) - set(PAIR_TABLES.values())
    if unknown:
        raise RunFileError(f"{where}: unknown fields {sorted(unknown)} for a Mixture")
    species = [_dataclass_from_attrs(Grains, read_attrs(group[name]), where) for name in names]
    return Mixture(species, **{k: _pair_table(v, k) for k, v in values.items()})


# -- the run file ---------------------------------------------------------------------------------
def _dataclass_from_attrs(cls, values: dict, where: str):
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(values) - names
    if unknown:
        raise RunFileError(f"{where}: unknown fields {sorted(unknown)} for {cls.__name__}")
    kwargs = {k: (tuple(x.item() if hasattr(x, "item") else x for x in v)
                  if isinstance(v, tuple) else v) for k, v in values.items()}
    return cls(**kwargs)


@dataclass(eq=False)
class Checkpoint:
    """The full engine state at a period boundary.

    Attributes
    ----------
    time : float [s]
        Clock of the state.
    period_index : int
        ``round(time / period)`` (0 for a box).
    engine : str
        Engine name ("event", "soft", ...).
    state : dict
        Keyword arguments that rebuild the engine (arrays, plus ``time``).
    counters : int array
        The engine's cumulative event counters.
    rng_state : dict
        ``numpy.random.Generator.bit_generator.state`` of the simulation's generator.
    """

    time: float
    period_index: int
    engine: str
    state: dict
    counters: np.ndarray
    rng_state: dict


@dataclass(eq=False)
class Snapshots:
    """Grain positions and velocities at some period boundaries.

    Attributes
    ----------
    step : int array (F,)
        Period index of each frame.
    time : float array (F,) [s]
    position : float array (F, n, 3) [m]
    velocity : float array (F, n, 3) [m/s]
    """

    step: np.ndarray
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray

    @classmethod
    def empty(cls, n_grains: int) -> "Snapshots":
        """No frame yet."""
        return cls(np.empty(0, np.int64), np.empty(0), np.empty((0, n_grains, 3)),
                   np.empty((0, n_grains, 3)))

    def append(self, step: int, time: float, position, velocity) -> None:
        """Add one frame."""
        self.step = np.append(self.step, np.int64(step))
        self.time = np.append(self.time, float(time))
        self.position = np.concatenate([self.position, np.asarray(position)[None]])
        self.velocity = np.concatenate([self.velocity, np.asarray(velocity)[None]])

    def __len__(self) -> int:
        return len(self.step)


@dataclass(eq=False)
class RunFile:
    """Everything a run file holds (see the module docstring for the layout).

    Attributes
    ----------
    container, grains
        The geometry and grain parameters (a :class:`Grains` or a :class:`Mixture`).
    engine : str
        Engine name.
    engine_options : dict
        Extra engine arguments (plain values).
    seed : int or None
        Seed of the initial state.
    n_periods : int
        Periods requested for the whole recording (the target of a resume).
    start_period : int
        Period index of the first sample.
    checkpoint_every, snapshot_every : int
        Periods between checkpoints and between snapshots (0: none).
    initial_fillings : tuple of int, tuple of tuples of int, or None
        Fillings requested for the start (of a mixture: K tuples of one count per species).
    run : Run
        The samples so far.
    checkpoint : Checkpoint or None
        The latest engine state.
    snapshots : Snapshots
        Frames so far.
    complete : bool
        True once all ``n_periods`` are recorded.
    package_version : str
    """

    container: object
    grains: Grains | Mixture
    engine: str
    run: Run
    snapshots: Snapshots
    engine_options: dict = field(default_factory=dict)
    seed: int | None = None
    n_periods: int = 0
    start_period: int = 0
    checkpoint_every: int = 0
    snapshot_every: int = 0
    initial_fillings: tuple | None = None
    checkpoint: Checkpoint | None = None
    complete: bool = False
    package_version: str = ""

    @property
    def schema_version(self) -> int:
        """The schema of this file: 1 for one :class:`Grains`, 2 for a :class:`Mixture`."""
        return 2 if isinstance(self.grains, Mixture) else 1

    @property
    def periods_done(self) -> int:
        """Number of samples recorded after the start."""
        return self.run.n_samples

    def positions_at_checkpoint(self) -> np.ndarray:
        """(n, 3) grain positions [m] at the checkpoint time (lazy positions moved to the clock)."""
        c = self.checkpoint
        if c is None:
            raise RunFileError("the file holds no checkpoint")
        pos = np.asarray(c.state["positions"])
        if "update_times" in c.state:
            pos = pos + np.asarray(c.state["velocities"]) * (c.time - c.state["update_times"])[:, None]
        if isinstance(self.container, PeriodicBox):
            pos = self.container.wrap(pos)
        return pos


# -- checksum ----------------------------------------------------------------------------------------
def _digest(f) -> tuple[str, dict]:
    """sha256 over every attribute (but the checksum) and dataset of an open file, in name
    order, and the datasets read."""
    h = hashlib.sha256()
    datasets = {}
    names = []
    f.visit(names.append)
    for name in ["", *sorted(names)]:
        obj = f[name] if name else f
        attrs = {k: from_attr(obj.attrs[k]) for k in obj.attrs if name or k != "checksum"}
        h.update(f"{name}|{sorted(attrs.items())!r}|".encode())
        if isinstance(obj, h5py.Dataset):
            arr = np.ascontiguousarray(obj[()])
            datasets[name] = arr
            h.update(f"{arr.dtype.str}|{arr.shape}|".encode())
            h.update(arr.tobytes())
    return h.hexdigest(), datasets


def _datasets_of(rf: RunFile) -> dict:
    r = rf.run
    out = {"run/fillings": np.asarray(r.fillings, np.int64),
           "run/transitions": np.asarray(r.transitions, np.int64),
           "run/times": np.asarray(r.times, np.float64),
           "run/kinetic_energy": np.asarray(r.kinetic_energy, np.float64)}
    if isinstance(rf.grains, Mixture):
        out["run/species_fillings"] = np.asarray(r.species_fillings, np.int64)
        out["run/species_transitions"] = np.asarray(r.species_transitions, np.int64)
        if r.n_species != rf.grains.n_species:
            raise ParameterError(f"run.species_fillings has {r.n_species} species and the grains "
                                 f"{rf.grains.n_species}: a run of a mixture must give the fillings "
                                 "and transitions of each species", fields=("species_fillings",))
    if rf.checkpoint is not None:
        out["checkpoint/counters"] = np.asarray(rf.checkpoint.counters, np.int64)
        for key, value in rf.checkpoint.state.items():
            if key != "time":
                out[f"checkpoint/state/{key}"] = np.asarray(value, np.float64)
    s = rf.snapshots
    out["particles/all/position/step"] = np.asarray(s.step, np.int64)
    out["particles/all/position/time"] = np.asarray(s.time, np.float64)
    out["particles/all/position/value"] = np.asarray(s.position, np.float64)
    out["particles/all/velocity/step"] = np.asarray(s.step, np.int64)
    out["particles/all/velocity/time"] = np.asarray(s.time, np.float64)
    out["particles/all/velocity/value"] = np.asarray(s.velocity, np.float64)
    return out


# -- writing -------------------------------------------------------------------------------------------
def write_run_file(path, rf: RunFile) -> None:
    """Write ``rf`` to ``path`` atomically (``<path>.tmp``, fsync, ``os.replace``).

    Raises
    ------
    OSError
        If the folder does not exist or is not writable.
    """
    from .. import __version__
    datasets = _datasets_of(rf)

    def write(fh):
        with h5py.File(fh, "w") as f:
            _fill(f, rf, datasets, __version__)
    write_atomically(path, write, mode="w+b")


def _fill(f, rf: RunFile, datasets: dict, version: str) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["schema_version"] = rf.schema_version
    f.attrs["complete"] = bool(rf.complete)
    h5md = f.create_group("h5md")
    h5md.attrs["version"] = np.array([1, 1])
    h5md.create_group("author").attrs["name"] = "granular-demon"
    creator = h5md.create_group("creator")
    creator.attrs["name"] = "granular-demon"
    creator.attrs["version"] = version
    par = f.create_group("parameters")
    write_attrs(par, {"container_type": type(rf.container).__name__, "engine": rf.engine,
                       "seed": rf.seed, "package_version": version,
                       "n_periods": int(rf.n_periods), "start_period": int(rf.start_period),
                       "checkpoint_every": int(rf.checkpoint_every),
                       "snapshot_every": int(rf.snapshot_every),
                       "initial_fillings": rf.initial_fillings})
    write_attrs(par.create_group("container"), container_fields(rf.container))
    _write_grains(par.create_group("grains"), rf.grains)
    write_attrs(par.create_group("engine_options"), rf.engine_options)
    for path, arr in datasets.items():
        f.create_dataset(path, data=arr)
    write_attrs(f["run"].create_group("stats"), rf.run.stats)
    write_attrs(f["run"].create_group("metadata"), rf.run.metadata)
    f["run/times"].attrs["unit"] = "s"
    f["run/kinetic_energy"].attrs["unit"] = "J"
    if rf.checkpoint is not None:
        c = rf.checkpoint
        write_attrs(f["checkpoint"], {"time": float(c.time), "period_index": int(c.period_index),
                                       "engine": c.engine,
                                       "rng_state": json.dumps(_plain_rng_state(c.rng_state))})
    box = f["particles/all"].create_group("box")
    box.attrs["dimension"] = 3
    box.attrs["boundary"] = np.array([b.encode() for b in _boundary(rf.container)])
    box.create_dataset("edges", data=edges(rf.container))
    for name, unit in (("position", "m"), ("velocity", "m s-1")):
        f[f"particles/all/{name}/value"].attrs["unit"] = unit
        f[f"particles/all/{name}/time"].attrs["unit"] = "s"
    f.flush()
    f.attrs["checksum"] = _digest(f)[0]


def _boundary(container) -> tuple:
    return ("periodic",) * 3 if isinstance(container, PeriodicBox) else ("none",) * 3


def edges(container) -> np.ndarray:
    """The container's largest extents (x, y, z) [m]: the H5MD box edges."""
    (lx, ly), (lo, hi) = container.extent, container.z_range
    return np.array([lx, ly, hi - lo])


def _plain_rng_state(state: dict) -> dict:
    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
        return v
    return plain(state)


def generator_from_state(state: dict) -> np.random.Generator:
    """A ``numpy.random.Generator`` restored from a stored bit-generator state."""
    name = state.get("bit_generator") if isinstance(state, dict) else None
    if name not in _BIT_GENERATORS:
        raise RunFileError(f"rng_state: bit_generator={name!r} must be one of {_BIT_GENERATORS}")
    bg = getattr(np.random, name)()
    bg.state = state
    return np.random.Generator(bg)


# -- reading --------------------------------------------------------------------------------------------
def _open(path):
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"{path}: no such run file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise RunFileError(f"{path}: not a readable HDF5 run file (truncated or corrupt): "
                           f"{exc}") from None


def read_run_file(path) -> RunFile:
    """Read and verify a run file.

    Raises
    ------
    RunFileError
        If the file is missing, not HDF5, truncated, of another format or schema version, has
        missing or inconsistent datasets, or fails its checksum.
    """
    with _open(path) as f:
        try:
            return _read(f, Path(path))
        except RunFileError:
            raise
        except (KeyError, OSError, ValueError, TypeError, json.JSONDecodeError) as exc:
            raise RunFileError(f"{path}: corrupt run file ({type(exc).__name__}: {exc})") from None


def _read(f, path: Path) -> RunFile:
    if from_attr(f.attrs.get("format", b"")) != FORMAT:
        raise RunFileError(f"{path}: not a {FORMAT} file")
    version = from_attr(f.attrs.get("schema_version", -1))
    if version not in SCHEMA_VERSIONS:
        raise RunFileError(f"{path}: schema_version={version!r} is not supported: it must be "
                           f"one of {SCHEMA_VERSIONS}")
    digest, datasets = _digest(f)
    if digest != from_attr(f.attrs.get("checksum", "")):
        raise RunFileError(f"{path}: checksum mismatch: the file is corrupt")
    par = read_attrs(f["parameters"])
    ctype = par["container_type"]
    if ctype not in _CONTAINERS:
        raise RunFileError(f"{path}: container_type={ctype!r} must be one of {sorted(_CONTAINERS)}")
    try:
        container = container_from_fields(_CONTAINERS[ctype], read_attrs(f["parameters/container"]))
    except (TypeError, ValueError) as exc:
        raise RunFileError(f"{path}: its container cannot be rebuilt ({exc})") from None
    grains = _read_grains(f["parameters/grains"], str(path))
    fill, trans = datasets["run/fillings"], datasets["run/transitions"]
    times, energy = datasets["run/times"], datasets["run/kinetic_energy"]
    s = len(fill) - 1
    K = container.n_compartments
    if fill.shape != (s + 1, K) or trans.shape != (s, K, K) or times.shape != (s + 1,) or \
            energy.shape != (s + 1,) or (s >= 0 and fill.sum(axis=1).tolist() !=
                                         [grains.n_grains] * (s + 1)):
        raise RunFileError(f"{path}: inconsistent /run datasets")
    species_fill, species_trans = _species_datasets(datasets, grains, fill, trans, path)
    run = Run(fillings=fill, transitions=trans, times=times, kinetic_energy=energy,
              stats=read_attrs(f["run/stats"]), metadata=read_attrs(f["run/metadata"]),
              species_fillings=species_fill, species_transitions=species_trans)
    checkpoint = None
    if "checkpoint" in f:
        c = read_attrs(f["checkpoint"])
        state = {key[len("checkpoint/state/"):]: arr for key, arr in datasets.items()
                 if key.startswith("checkpoint/state/")}
        state["time"] = float(c["time"])
        checkpoint = Checkpoint(time=float(c["time"]), period_index=int(c["period_index"]),
                                engine=c["engine"], state=state,
                                counters=datasets["checkpoint/counters"],
                                rng_state=json.loads(c["rng_state"]))
        if checkpoint.time != times[-1]:
            raise RunFileError(f"{path}: the checkpoint time is not the last sample time")
    n = grains.n_grains
    pos = datasets["particles/all/position/value"]
    vel = datasets["particles/all/velocity/value"]
    step = datasets["particles/all/position/step"]
    if pos.shape != (len(step), n, 3) or vel.shape != pos.shape:
        raise RunFileError(f"{path}: inconsistent /particles datasets")
    snapshots = Snapshots(step, datasets["particles/all/position/time"], pos, vel)
    fillings0 = par["initial_fillings"]
    return RunFile(container=container, grains=grains, engine=par["engine"], run=run,
                   snapshots=snapshots, engine_options=read_attrs(f["parameters/engine_options"]),
                   seed=par["seed"], n_periods=int(par["n_periods"]),
                   start_period=int(par["start_period"]),
                   checkpoint_every=int(par["checkpoint_every"]),
                   snapshot_every=int(par["snapshot_every"]),
                   initial_fillings=None if fillings0 is None else _integers(fillings0),
                   checkpoint=checkpoint, complete=bool(from_attr(f.attrs["complete"])),
                   package_version=str(par["package_version"]))


def _species_datasets(datasets, grains, fill, trans, path):
    """A mixture's /run/species_fillings and species_transitions, checked against the totals
    and the species' counts (None, None for one Grains)."""
    names = ("run/species_fillings", "run/species_transitions")
    if not isinstance(grains, Mixture):
        if any(name in datasets for name in names):
            raise RunFileError(f"{path}: species datasets in a run file of one species")
        return None, None
    missing = [name for name in names if name not in datasets]
    if missing:
        raise RunFileError(f"{path}: a run file of a mixture without /{missing[0]}")
    sf, st = (datasets[name] for name in names)
    ns = grains.n_species
    if sf.shape != (*fill.shape, ns) or st.shape != (*trans.shape, ns) or \
            not np.array_equal(sf.sum(axis=2), fill) or not np.array_equal(st.sum(axis=3), trans) \
            or not (sf.sum(axis=1) == np.array(grains.counts)).all():
        raise RunFileError(f"{path}: inconsistent /run species datasets (they must have a species "
                           f"axis of {ns}, sum to the fillings and transitions and keep the "
                           f"counts {list(grains.counts)})")
    return sf, st


def _integers(values) -> tuple:
    """Nested sequences of numbers as nested tuples of int (the fillings of a mixture:
    compartments x species)."""
    return tuple(_integers(x) if isinstance(x, (list, tuple)) else int(x) for x in values)


def load(path) -> Run:
    """The :class:`~edmd.Run` recorded in a run file (verified; see :func:`read_run_file`),
    e.g. ``edmd.load("run.h5").fillings``."""
    return read_run_file(path).run


def save_run(path, run: Run) -> None:
    """Write a :class:`~edmd.Run` alone (no checkpoint, no snapshots) to a run file; the
    container, grains, engine and seed are the ones its metadata records."""
    container, grains = _objects_of(run.metadata)
    seed = run.metadata.get("seed")
    rf = RunFile(container=container, grains=grains, engine=run.metadata["engine"], run=run,
                 snapshots=Snapshots.empty(grains.n_grains),
                 seed=seed if isinstance(seed, (int, np.integer)) else None,
                 n_periods=run.n_samples, complete=True)
    write_run_file(path, rf)


def _objects_of(metadata: dict):
    """The container and grains a run's metadata describes."""
    kinds = CONTAINERS
    if metadata.get("container") not in kinds or "engine" not in metadata:
        raise ParameterError("the run's metadata does not say its container and engine: save it "
                             "with Simulation.run(..., out=path) instead")
    def fields(prefix):
        return {k[len(prefix):]: v for k, v in metadata.items() if k.startswith(prefix)}
    return (container_from_fields(kinds[metadata["container"]], fields("container.")),
            grains_from_fields(fields("grains.")))
