"""Parameter sweeps on any ``concurrent.futures.Executor`` (or a ``dask.distributed.Client``).

Each task is a :class:`SweepTask` of plain parameters (never code); the worker,
:func:`run_task`, builds the simulation, records it with checkpoints into its own run file and
returns a small summary. A rerun skips the runs whose file is complete and resumes the ones
that were interrupted; a failed run is retried and reported, never stopping the sweep.
"""
from __future__ import annotations

import concurrent.futures as cf
import itertools
import math
import multiprocessing
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import RunFileError, read_run_file
from .params import Grains, Mixture, ParameterError
from .simulation import Simulation, plain_fillings, split_parameters


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepTask:
    """One run of a sweep: plain SI parameters (see :meth:`Simulation.from_parameters`).

    Attributes
    ----------
    parameters : tuple of (str, value)
        Named parameters of the run.
    seed : int
    n_periods : int
    path : str
        Run file of this task.
    checkpoint_every, snapshot_every : int
        Periods between checkpoints and snapshots.
    """

    parameters: tuple
    seed: int
    n_periods: int
    path: str
    checkpoint_every: int = 10
    snapshot_every: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepRecord:
    """Summary of one finished run.

    Attributes
    ----------
    parameters : dict
        The task's parameters (SI).
    seed : int
    path : Path
        Its run file.
    status : {"done", "resumed", "skipped"}
        Computed now from the start, continued from a checkpoint, or found complete.
    final_fillings : tuple of int
        Fillings at the last period.
    mean_fillings : tuple of float
        Fillings averaged over the second half of the run.
    events : int
        Events processed (whole run).
    wall_time_s : float [s]
        Wall time of the whole run.
    """

    parameters: dict
    seed: int
    path: Path
    status: str
    final_fillings: tuple
    mean_fillings: tuple
    events: int
    wall_time_s: float

    def load(self):
        """The :class:`~edmd.Run` of this record."""
        from .files import load
        return load(self.path)


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepFailure:
    """A run that failed all its attempts: its task, the last error and the attempts made."""

    task: SweepTask
    error: str
    attempts: int

    @property
    def path(self) -> Path:
        """Run file the task was writing."""
        return Path(self.task.path)


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepResult:
    """Finished and failed runs of a sweep, in task order.

    Attributes
    ----------
    runs : tuple of SweepRecord
    failed : tuple of SweepFailure
    varied : tuple of str
        Names of the swept parameters.
    """

    runs: tuple
    failed: tuple
    varied: tuple

    def table(self) -> dict:
        """Columns: each varied parameter, ``seed``, ``final_fillings`` (R, K),
        ``mean_fillings`` (R, K), ``events``, ``wall_time_s``, ``path``."""
        cols = {name: np.array([r.parameters[name] for r in self.runs]) for name in self.varied}
        cols["seed"] = np.array([r.seed for r in self.runs], dtype=np.int64)
        cols["final_fillings"] = np.array([r.final_fillings for r in self.runs], dtype=np.int64)
        cols["mean_fillings"] = np.array([r.mean_fillings for r in self.runs], dtype=float)
        cols["events"] = np.array([r.events for r in self.runs], dtype=np.int64)
        cols["wall_time_s"] = np.array([r.wall_time_s for r in self.runs])
        cols["path"] = [str(r.path) for r in self.runs]
        return cols

    def format_table(self) -> str:
        """The table as aligned text, one run a line."""
        head = [*self.varied, "seed", "status", "final fillings", "mean fillings (2nd half)"]
        rows = [[*(_label(r.parameters[n]) for n in self.varied), str(r.seed), r.status,
                 " ".join(map(str, r.final_fillings)),
                 " ".join(f"{x:.1f}" for x in r.mean_fillings)] for r in self.runs]
        widths = [max(len(x) for x in col) for col in zip(head, *rows)]
        return "\n".join("  ".join(x.ljust(w) for x, w in zip(line, widths)).rstrip()
                         for line in [head, *rows])

    def __repr__(self) -> str:
        return f"SweepResult({len(self.runs)} runs, {len(self.failed)} failed, varied={self.varied})"


def process_pool(max_workers: int | None = None) -> cf.ProcessPoolExecutor:
    """A pool of worker processes that start from a fresh interpreter ("spawn").

    Forked workers inherit the parent's OpenMP runtime, and a soft-engine run in a worker forked
    from a process that has already run the parallel soft kernel is killed by numba's threading
    layer ("fork() called from a process already using GNU OpenMP"). Spawned workers are safe
    whatever the parent did, at the cost of importing ``edmd`` once per worker (about a second).
    A script that uses it needs the usual ``if __name__ == "__main__":`` guard.
    """
    return cf.ProcessPoolExecutor(max_workers=max_workers,
                                  mp_context=multiprocessing.get_context("spawn"))


def _summary(rf, task: SweepTask, status: str) -> SweepRecord:
    f = rf.run.fillings
    half = f[len(f) // 2:]
    return SweepRecord(parameters=dict(task.parameters), seed=task.seed, path=Path(task.path),
                       status=status, final_fillings=tuple(int(x) for x in f[-1]),
                       mean_fillings=tuple(float(x) for x in half.mean(axis=0)),
                       events=int(rf.run.stats.get("events", 0)),
                       wall_time_s=float(rf.run.stats.get("wall_time_s", math.nan)))


def _matches(rf, task: SweepTask) -> bool:
    container, grains, engine, options, fillings = split_parameters(dict(task.parameters))
    return (rf.container == container and rf.grains == grains and rf.engine == engine
            and rf.seed == task.seed and rf.n_periods == task.n_periods
            and rf.engine_options == dict(options or {})
            and rf.initial_fillings == (None if fillings is None else plain_fillings(fillings)))


def _existing(task: SweepTask):
    """The task's complete or resumable run file, None if absent; ``ValueError`` if the file
    holds another run (it is never overwritten)."""
    path = Path(task.path)
    if not path.exists():
        return None
    try:
        rf = read_run_file(path)
    except RunFileError:
        return None
    if not _matches(rf, task):
        raise ParameterError(f"{path} holds a different run than this task: move it away")
    return rf


def run_task(task: SweepTask) -> SweepRecord:
    """Worker of a sweep: run (or resume, or skip) one task into its own run file."""
    rf = _existing(task)
    if rf is not None and rf.complete:
        return _summary(rf, task, "skipped")
    if rf is not None and rf.checkpoint is not None:
        Simulation.resume(task.path, progress=False)
        status = "resumed"
    else:
        sim = Simulation.from_parameters(dict(task.parameters), seed=task.seed)
        sim.run(task.n_periods, out=task.path, checkpoint_every=task.checkpoint_every,
                snapshot_every=task.snapshot_every, progress=False)
        status = "done"
    return _summary(read_run_file(task.path), task, status)


def _label(v) -> str:
    """A parameter value in a few characters (file names, tables): numbers with %g, sequences
    joined by x, grains as each species' count and radius [mm]."""
    if isinstance(v, (tuple, list)):
        return "x".join(_label(x) for x in v)
    if isinstance(v, (Grains, Mixture)):
        species = v.species if isinstance(v, Mixture) else (v,)
        return "+".join(f"{g.n_grains}r{g.radius * 1e3:g}mm" for g in species)
    return f"{v:g}" if isinstance(v, float) else str(v)


def _file_name(values: dict, seed: int) -> str:
    parts = [f"{k}={_label(v)}" for k, v in values.items()] + [f"seed={seed}"]
    return re.sub(r"[^A-Za-z0-9=._+-]", "_", "_".join(parts)) + ".h5"


def sweep(base: dict, vary: dict, *, seeds=(1,), n_periods: int, out_dir, executor=None,
          retries: int = 1, checkpoint_every: int = 10, snapshot_every: int = 0,
          progress: bool = True) -> SweepResult:
    """Run every combination of the ``vary`` values with every seed, each into its own file.

    Parameters
    ----------
    base : dict
        Fixed parameters (SI names of :meth:`Simulation.from_parameters`).
    vary : dict of str -> sequence
        Swept parameters and their values, e.g. ``{"n_grains": [300, 600]}`` or ``{"grains":
        [mixture_a, mixture_b]}`` (edmd.Mixture); the tasks are their Cartesian product times
        ``seeds``.
    seeds : sequence of int
    n_periods : int
        Periods of each run.
    out_dir : str or Path
        Folder of the run files (created if missing); one file per task, named after its
        varied values and seed.
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where the runs go (default: :func:`process_pool` over all cores, shut down after).
    retries : int
        Extra attempts for a failed run.
    checkpoint_every, snapshot_every : int
        Periods between checkpoints and snapshots of each run.
    progress : bool
        Show a progress bar over runs.

    Returns
    -------
    SweepResult
        Complete runs (including those found already done) and failures.

    Examples
    --------
    Two numbers of grains, two seeds each, into the folder ``sweep`` (a rerun skips them)::

        import edmd
        res = edmd.sweep({}, {"n_grains": [100, 200]}, seeds=[1, 2], n_periods=20,
                         out_dir="sweep")
        res.table()["mean_fillings"]
    """
    if not vary or any(len(v) == 0 for v in vary.values()):
        raise ParameterError(f"vary={vary!r} must name at least one parameter with values")
    if not (isinstance(retries, int) and retries >= 0):
        raise ParameterError(f"retries={retries!r} must be an integer >= 0")
    if not (isinstance(n_periods, (int, np.integer)) and n_periods >= 1):
        raise ParameterError(f"n_periods={n_periods!r} must be an integer >= 1")
    seeds = list(seeds)
    if not seeds:
        raise ParameterError("seeds must hold at least one seed")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = tuple(vary)
    tasks = []
    for combo in itertools.product(*(vary[n] for n in names)):
        values = dict(zip(names, combo))
        params = {**base, **values}
        split_parameters(params)
        for seed in seeds:
            tasks.append(SweepTask(parameters=tuple(params.items()), seed=int(seed),
                                   n_periods=int(n_periods),
                                   path=str(out_dir / _file_name(values, seed)),
                                   checkpoint_every=checkpoint_every,
                                   snapshot_every=snapshot_every))
    records, failures, todo = {}, {}, []
    for i, task in enumerate(tasks):
        try:
            rf = _existing(task)
        except ValueError as exc:
            failures[i] = SweepFailure(task=task, error=str(exc), attempts=0)
            continue
        if rf is not None and rf.complete:
            records[i] = _summary(rf, task, "skipped")
        else:
            todo.append(i)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="run")
    owned = executor is None
    if owned:
        executor = process_pool()
    elif hasattr(executor, "get_executor"):
        executor = executor.get_executor(pure=False)
    attempts = dict.fromkeys(todo, 0)
    try:
        pending = {}

        def submit(i):
            attempts[i] += 1
            pending[executor.submit(run_task, tasks[i])] = (i, executor)

        for i in todo:
            submit(i)
        while pending:
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                i, source = pending.pop(fut)
                try:
                    records[i] = fut.result()
                except Exception as exc:
                    if isinstance(exc, cf.BrokenExecutor) and owned and source is executor:
                        executor.shutdown(cancel_futures=True)
                        executor = process_pool()
                    if attempts[i] <= retries:
                        submit(i)
                        continue
                    failures[i] = SweepFailure(task=tasks[i], attempts=attempts[i],
                                               error=f"{type(exc).__name__}: {exc}")
                if bar is not None:
                    bar.update()
    finally:
        if owned:
            executor.shutdown()
        if bar is not None:
            bar.close()
    return SweepResult(runs=tuple(records[i] for i in sorted(records)),
                       failed=tuple(failures[i] for i in sorted(failures)), varied=names)
