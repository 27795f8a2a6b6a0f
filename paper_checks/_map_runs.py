"""The runs of the calibration map and of the engine cross-checks, each kept as a small ``.npz``
record the moment it ends.

Three kinds of run, all of plain SI parameters (``engine`` among them: event-driven unless
``"soft"``):

- ``cell``: the paper's 2 x 2 cell from a uniform start, recorded through ``edmd.sweep``'s
  worker (an HDF5 file with checkpoints while it runs, so an interrupted run resumes); when it
  ends its fillings, transition counts and counters go to the record and the HDF5 file is
  deleted.
- ``gas``: the driven gas of a few hundred grains, after :data:`GAS_WARMUP` periods measured in
  blocks of :data:`GAS_BLOCK` periods: granular temperature, piston contacts, grain-grain
  collisions and compartment flux per grain and period, and the density profile along z.
- ``onset``: one compartment (no partitions), sampled at the four phases 0, pi/2, pi, 3 pi/2
  of every period: the KS statistic D and the centre of mass of the heights between the
  pistons, the histogram of those heights, the summed squared speeds and velocities in each
  height bin (per block of ``KE_BLOCK`` periods, even and odd periods apart: a slab bouncing
  with period 2 T is there in one and not the other), the fractions of grains overlapping one
  and two others, so
  that any clustering criterion can be computed afterwards from the profiles, and the
  engine's cumulative counts (``Engine.stats``, named in the record) after each period. A
  soft-sphere onset run checkpoints every :data:`ONSET_CHECKPOINT` periods (``<name>.partial.npz``
  beside the records) and an interrupted one resumes there; an event-driven one starts again.

A record holds the parameters it was made with (JSON) and is read only if they match, so a
changed map never reuses a run of other parameters. A rerun skips every finished record.
"""
from __future__ import annotations

import concurrent.futures as cf
import json
import os
import sys
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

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
#: Relative cost of a soft-sphere run against an event-driven one (load balancing only).
SOFT_COST = 400.0


@dataclass(frozen=True, slots=True)
class MapRun:
    """One run of the map.

    Attributes
    ----------
    kind : {"cell", "gas", "onset"}
    parameters : tuple of (str, value)
        SI parameters of :meth:`edmd.Simulation.from_parameters` (``n_grains`` included).
    seed, n_periods : int
    stage : int
        Order of computation: lower stages first (a stopped map is complete up to a stage).
    """

    kind: str
    parameters: tuple
    seed: int
    n_periods: int
    stage: int = field(default=0, compare=False)   # when it runs, not what it is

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
        """File stem: kind, grain parameters, N, seed and length."""
        p = self.params
        parts = [self.kind] + ([self.engine] if self.engine != "event" else [])
        parts += [f"eps={p.get('restitution', 0.9):g}", f"mu={p.get('friction', 0.0):g}"]
        for key, short in (("tangential_restitution", "beta0"), ("wall_restitution", "epsw"),
                           ("tc", "tc")):
            if p.get(key) is not None:
                parts.append(f"{short}={p[key]:g}")
        parts += [f"{key}={value:g}" for key, value in p.get("engine_options", ())
                  if key != "threads"]
        parts += [f"N={self.n_grains}", f"seed={self.seed}", f"T={self.n_periods}"]
        return "_".join(parts)

    def identity(self) -> str:
        """JSON of everything that defines the run (stored in its record)."""
        return json.dumps({"kind": self.kind, "parameters": _plain(self.params), "seed": self.seed,
                           "n_periods": self.n_periods}, sort_keys=True)

    @property
    def cost(self) -> float:
        """Rough relative CPU cost (grain-periods), for load balancing."""
        return float(self.n_grains * self.n_periods) * (SOFT_COST if self.engine == "soft" else 1.0)


def _plain(p: dict) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in p.items()}


def record_path(folder: Path, run: MapRun) -> Path:
    return Path(folder) / f"{run.name}.npz"


def load_record(folder: Path, run: MapRun):
    """The record of ``run`` as a dict of arrays (plus ``stats``), None if absent or made with
    other parameters."""
    path = record_path(folder, run)
    if not path.exists():
        return None
    try:
        with np.load(path) as f:
            if str(f["identity"]) != run.identity():
                return None
            rec = {k: f[k] for k in f.files if k not in ("identity", "stats")}
            rec["stats"] = json.loads(str(f["stats"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):   # damaged: redo it
        return None
    return rec


def _write_npz(path: Path, run: MapRun, **arrays) -> None:
    """``arrays`` and the run's identity into ``path``, atomically (a temporary, then a rename)."""
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, identity=np.array(run.identity()), **arrays)
    os.replace(tmp, path)


def _save_record(path: Path, run: MapRun, stats: dict, **arrays) -> None:
    _write_npz(path, run, stats=np.array(json.dumps(stats)), **arrays)


def _cell_run(run: MapRun, folder: Path) -> None:
    import edmd
    from edmd.sweep import SweepTask, run_task
    h5 = Path(folder) / f"{run.name}.h5"
    # a soft-sphere period takes seconds: checkpoints every few periods (an interrupted run resumes)
    task = SweepTask(parameters=run.parameters, seed=run.seed, n_periods=run.n_periods,
                     path=str(h5), checkpoint_every=5 if run.engine == "soft" else 100)
    t0 = time.process_time()
    run_task(task)
    r = edmd.load(h5)
    stats = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in r.stats.items()
             if isinstance(v, (int, float, np.integer, np.floating))}
    stats["cpu_s_this_call"] = time.process_time() - t0
    _save_record(record_path(folder, run), run, stats,
                 fillings=r.fillings.astype(np.int16), transitions=r.transitions.astype(np.int16))
    h5.unlink()


def _onset_run(run: MapRun, folder: Path) -> None:
    import edmd
    from edmd.analysis import ks_uniform_statistic, reduced_heights
    sim = edmd.Simulation.from_parameters(run.params, seed=run.seed)
    cell = sim.container
    T = cell.period
    P, Q, B = run.n_periods, len(PHASES), PROFILE_BINS
    names = tuple(sim.engine.stats)       # the engines' common counts
    blocks = (P + KE_BLOCK - 1) // KE_BLOCK
    a = {"D": np.empty((P, Q), np.float32), "mean_height": np.empty((P, Q), np.float32),
         "hist": np.empty((P, Q, B), np.int16), "v2_sum": np.zeros((blocks, 2, Q, B)),
         "v_sum": np.zeros((blocks, 2, Q, B, 3)), "counters": np.empty((P, len(names)), np.int64),
         "contacts": np.empty((P, Q, 2), np.float32)}
    partial = Path(folder) / f"{run.name}.partial.npz"
    start, cpu = _resume_onset(partial, run, sim, a)
    every = ONSET_CHECKPOINT if run.engine == "soft" else 0
    t0 = time.process_time()
    for k in range(start, P):
        for q in (1, 2, 3, 0):
            sim.engine.advance(k * T + (q if q else Q) * T / Q)
            pos = sim.positions
            u = np.clip(reduced_heights(pos, sim.time, cell), 0.0, 1.0 - 1e-12)
            a["D"][k, q] = ks_uniform_statistic(u)
            a["mean_height"][k, q] = u.mean() - 0.5
            b = (u * B).astype(np.int64)
            a["hist"][k, q] = np.bincount(b, minlength=B)
            vel = sim.velocities
            v2 = (vel ** 2).sum(axis=1)
            a["v2_sum"][k // KE_BLOCK, k % 2, q] += np.bincount(b, weights=v2, minlength=B)
            for d in range(3):
                a["v_sum"][k // KE_BLOCK, k % 2, q, :, d] += np.bincount(b, weights=vel[:, d],
                                                                          minlength=B)
            a["contacts"][k, q] = contact_fractions(pos, sim.grains.radius)
        stats = sim.engine.stats
        a["counters"][k] = [stats[name] for name in names]
        if every and (k + 1) % every == 0 and k + 1 < P:
            state = sim.engine.state()
            _write_npz(partial, run, done=k + 1, cpu_s=cpu + time.process_time() - t0,
                       engine_counters=sim.engine.counters, **a,
                       **{f"state_{key}": v for key, v in state.items()})
            sim.restore(state)            # an interrupted run and this one go on alike
    stats = {**{k: int(v) for k, v in sim.engine.stats.items() if isinstance(v, (int, np.integer))},
             "cpu_s": cpu + time.process_time() - t0, "counter_names": list(names)}
    a["v2_sum"], a["v_sum"] = a["v2_sum"].astype(np.float32), a["v_sum"].astype(np.float32)
    _save_record(record_path(folder, run), run, stats, **a)
    partial.unlink(missing_ok=True)


def _resume_onset(partial: Path, run: MapRun, sim, arrays: dict) -> tuple[int, float]:
    """(periods done, CPU seconds spent) of the checkpoint of an interrupted onset run,
    restoring ``sim`` and filling ``arrays`` from it; (0, 0) without one of this run."""
    if not partial.exists():
        return 0, 0.0
    with np.load(partial) as saved:
        if str(saved["identity"]) != run.identity():
            return 0, 0.0
        for key, arr in arrays.items():
            arr[...] = saved[key]
        state = {key.removeprefix("state_"): (saved[key].item() if saved[key].ndim == 0
                                              else saved[key])
                 for key in saved.files if key.startswith("state_")}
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


def _gas_run(run: MapRun, folder: Path) -> None:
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
    _save_record(record_path(folder, run), run, {"cpu_s": time.process_time() - c0}, **out)


def contact_fractions(positions, radius: float) -> tuple[float, float]:
    """Fractions of the grains overlapping at least one and at least two others (soft spheres
    in contact; hard spheres only touch at a collision instant)."""
    from scipy.spatial import cKDTree
    pairs = cKDTree(positions).query_pairs(2.0 * radius, output_type="ndarray")
    touching = np.bincount(pairs.ravel(), minlength=len(positions))
    return float(np.mean(touching >= 1)), float(np.mean(touching >= 2))


def _work(run: MapRun, folder: str) -> tuple[str, float]:
    t0 = time.perf_counter()
    {"cell": _cell_run, "gas": _gas_run, "onset": _onset_run}[run.kind](run, Path(folder))
    return run.name, time.perf_counter() - t0


def compute(runs, folder, *, jobs: int = 2, echo=print, label: str = "calibration map") -> dict:
    """Run every map run that has no record in ``folder`` yet, lower stages first.

    Records are written the moment a run ends, so an interrupted call loses at most the runs in
    progress (a cell run resumes from its last checkpoint). A run that fails is reported and
    the others go on (a rerun tries it again). Returns ``{"made": count, "failed": {name:
    error}}``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    runs = list(dict.fromkeys(runs))        # a run planned twice (two stages) runs once
    todo = [r for r in runs if load_record(folder, r) is None]
    # lower stages first; inside a stage the costliest first (the pool stays busy)
    todo.sort(key=lambda r: (r.stage, -r.cost))
    failed = {}
    if not todo:
        return {"made": 0, "failed": failed}
    echo(f"{label}: {len(runs) - len(todo)} of {len(runs)} runs on record, "
         f"{len(todo)} to run in {folder}")
    t0 = time.perf_counter()

    def report(i, run, outcome):
        if isinstance(outcome, Exception):
            failed[run.name] = f"{type(outcome).__name__}: {outcome}"
            echo(f"  [{i}/{len(todo)}] {run.name} FAILED: {failed[run.name]}")
        else:
            echo(f"  [{i}/{len(todo)}] {run.name}: {outcome:.0f} s "
                 f"(elapsed {time.perf_counter() - t0:.0f} s)")
        sys.stdout.flush()

    if jobs <= 1:
        for i, r in enumerate(todo, 1):
            try:
                outcome = _work(r, str(folder))[1]
            except Exception as exc:  # noqa: BLE001 - reported, the others go on
                outcome = exc
            report(i, r, outcome)
    else:
        with process_pool(jobs) as ex:
            futures = {ex.submit(_work, r, str(folder)): r for r in todo}
            for i, f in enumerate(cf.as_completed(futures), 1):
                exc = f.exception()
                report(i, futures[f], exc if exc is not None else f.result()[1])
    return {"made": len(todo) - len(failed), "failed": failed}
