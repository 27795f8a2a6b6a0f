"""The ``granular-demon`` command line: paper units (mm, Hz, periods) here, SI inside.

Subcommands: ``run``, ``resume``, ``info``, ``sweep``, ``flux``, ``diagram``, ``plot``,
``animate``, ``xyz``, ``compile``.
A user mistake (a value out of range, a missing or unwritable file) prints one line
``granular-demon: error: ...`` and exits with code 2, without a traceback.

Examples
--------
::

    granular-demon run --grains 300 --periods 40 --seed 1 --checkpoint-every 5 --out run.h5
    granular-demon resume run.h5
    granular-demon info run.h5
    granular-demon run --mixture 2000:0.5,250:1.0 --periods 40 --out mix.h5   # two species
    granular-demon plot species mix.h5 --out species.png
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import itertools
import json
import math
import os
import sys
import warnings
from pathlib import Path

from .files import RunFileError
from .params import PAPER_GRAINS, ParameterError
from .units import MM

PROG = "granular-demon"


class UserError(ValueError):
    """A mistake of the user, reported in one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UserError(f"{message} (see '{self.prog} --help')")


# -- argument types ------------------------------------------------------------------------------
def _layout(text: str) -> tuple[int, int]:
    try:
        k, m = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must look like 2x2 (columns x rows)") from None
    if k < 1 or m < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must have at least one column and one row")
    return (k, m)


def _counting(minimum: int):
    """An argparse type: an integer >= ``minimum``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} is out of range: it must be >= {minimum}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


def _int_list(text: str) -> list[int]:
    try:
        values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be integers separated by commas") from None
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be integers >= 0 separated by commas")
    return values


def _fillings(text: str) -> list[list[int]]:
    """``--fillings``: one list of integers per species, separated by '/'."""
    return [_int_list(part) for part in text.split("/")]


def _float_pair(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be two numbers 'lo,hi'") from None
    if not (0 <= lo < hi < math.inf):
        raise argparse.ArgumentTypeError(f"{text!r} must be 'lo,hi' with 0 <= lo < hi")
    return (lo, hi)


def _gravity(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be g or gx,gy,gz [m/s^2]") from None
    if len(values) not in (1, 3) or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be g or gx,gy,gz [m/s^2] (finite)")
    from .geometry import MAX_GRAVITY
    if math.hypot(*values) > MAX_GRAVITY:
        raise argparse.ArgumentTypeError(f"{text!r} is out of range: |g| must be <= "
                                         f"{MAX_GRAVITY:g} m/s^2 (about 100 Earth gravities)")
    return values


#: The form of ``--mixture``, quoted by its errors.
MIXTURE_FORM = ("COUNT:RADIUS[:DENSITY] for each species, separated by commas, e.g. "
                "2000:0.5,250:1.0 (grains, radius [mm], density [kg/m^3], default 2500)")


def _mixture(text: str) -> tuple:
    """``--mixture``: ``"2000:0.5,250:1.0:3000"`` -> ((2000, 0.5, None), (250, 1.0, 3000.0)),
    counts, radii [mm] and densities [kg/m^3] (None: the Grains default) of the species."""
    species = []
    for item in text.split(","):
        parts = item.strip().split(":")
        try:
            if len(parts) not in (2, 3):
                raise ValueError
            count, radius = int(parts[0]), float(parts[1])
            density = float(parts[2]) if len(parts) == 3 else None
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} must be {MIXTURE_FORM}") from None
        if count < 1 or not (math.isfinite(radius) and radius > 0) or \
                (density is not None and not (math.isfinite(density) and density > 0)):
            raise argparse.ArgumentTypeError(
                f"{text!r}: species {item.strip()!r} is out of range: COUNT must be an integer "
                f">= 1, RADIUS > 0 [mm] and DENSITY > 0 [kg/m^3]; the form: {MIXTURE_FORM}")
        species.append((count, radius, density))
    return tuple(species)


def _mixture_text(species) -> str:
    """``--mixture`` as typed (normalised)."""
    return ",".join(f"{n}:{r:g}" + ("" if d is None else f":{d:g}") for n, r, d in species)


def _add_simulation_options(p, *, sweep=False) -> None:
    g = p.add_argument_group("container (paper units; defaults: the paper's cell, or those of "
                             "edmd.ShakenBox)")
    g.add_argument("--container", choices=("cell", "shaken-box"), default="cell",
                   help="cell: the SpaceGrains cell with its pistons (default); shaken-box: a "
                        "closed box shaken as a whole under gravity (ground experiments)")
    g.add_argument("--width", type=float, default=None, help="width [mm] (cell: 30; shaken-box: 50)")
    g.add_argument("--depth", type=float, default=None, help="depth [mm] (cell: = width; shaken-box: 25)")
    g.add_argument("--piston-distance", type=float, default=None,
                   help="cell: mean piston distance L [mm] (50)")
    g.add_argument("--height", type=float, default=None, help="shaken-box: floor to lid [mm] (200)")
    g.add_argument("--amplitude", type=float, default=None,
                   help="piston or box amplitude A [mm] (cell: 5; shaken-box: 1.25)")
    g.add_argument("--frequency", type=float, default=None,
                   help="drive frequency f [Hz] (cell: 10; shaken-box: 40)")
    g.add_argument("--partition-height", type=float, default=None,
                   help="cell: partition height h [mm] (30); shaken-box: top of the partitions "
                        "above the floor (30)")
    g.add_argument("--partition-thickness", type=float, default=None,
                   help="thickness of the partitions [mm] (0: walls of no thickness)")
    g.add_argument("--partition-restitution", type=float, default=None,
                   help="restitution of every collision with a partition (default: the grains' "
                        "wall restitution)")
    g.add_argument("--partition-friction", type=float, default=None,
                   help="friction coefficient of the partitions (default: the grains')")
    g.add_argument("--partition-gap", type=float, default=None,
                   help="shaken-box: bottom of the partitions above the floor [mm] (0)")
    g.add_argument("--compartments", type=_layout, default=None,
                   help="layout k x m (cell: 2x2; shaken-box: 2x1)")
    g.add_argument("--gravity", type=_gravity, default=None,
                   help="g [m/s^2] along -z, or gx,gy,gz, e.g. --gravity=-9.81,0,0 "
                        "(cell: none; shaken-box: 9.81)")
    g.add_argument("--piston-phase", type=float, default=None,
                   help="cell: lag of the top piston behind the bottom one's mirror [degrees], "
                        "0-180 (0: phase opposition, the paper's; 180: the pistons move together)")
    g.add_argument("--stop-drive-at", type=_counting(0), default=None,
                   help="cell: stop the pistons after this many periods (they rest at mean "
                        "positions)")
    g = p.add_argument_group("grains")
    one = g.add_mutually_exclusive_group(required=True)
    if sweep:
        one.add_argument("--grains", type=_int_list, help="numbers of grains to sweep, e.g. 300,600,900")
    else:
        one.add_argument("--grains", type=_counting(1), help="number of grains")
    one.add_argument("--mixture", type=_mixture, metavar="COUNT:RADIUS[:DENSITY],...",
                     action="append" if sweep else "store",
                     help="grains of several species instead: the count, radius [mm] and "
                          "optionally density [kg/m^3] of each, e.g. 2000:0.5,250:1.0; the "
                          "other grain options apply to every species"
                          + ("; given several times, the mixtures are swept" if sweep else ""))
    g.add_argument("--radius", type=float, default=None, help="grain radius [mm] (0.5)")
    paper = ", ".join(f"{k} {v:g}" for k, v in PAPER_GRAINS.items())
    g.add_argument("--restitution", type=float, default=None,
                   help="grain-grain restitution eps (default: edmd.Grains.paper's)")
    g.add_argument("--wall-restitution", type=float, default=None,
                   help="grain-wall restitution (= restitution)")
    g.add_argument("--friction", type=float, default=None,
                   help="Coulomb friction mu (default: edmd.Grains.paper's)")
    g.add_argument("--tangential-restitution", type=float, default=None,
                   help=f"Walton's beta0 of rough grains (default: edmd.Grains.paper's; {paper})")
    g.add_argument("--fillings", type=_fillings, default=None,
                   help="grains per compartment at the start, e.g. 100,50,50,100; with --mixture "
                        "one list per species separated by '/', e.g. 30,10,10,10/8,1,1,0")
    g = p.add_argument_group("run")
    g.add_argument("--periods", type=_counting(1), required=True, help="number of drive periods")
    g.add_argument("--engine", choices=("event", "soft"), default="event",
                   help="event: the event-driven hard-sphere engine (default); soft: the "
                        "soft-sphere reference (about 500 times slower)")
    g.add_argument("--checkpoint-every", type=_counting(0), default=10,
                   help="periods between checkpoints (10; 0: start and end only)")
    g.add_argument("--snapshot-every", type=_counting(0), default=0,
                   help="periods between position snapshots (0: none)")


#: Container options of one kind only: option -> the container it belongs to.
_ONLY = {"piston_distance": "cell", "stop_drive_at": "cell", "piston_phase": "cell", "height": "shaken-box",
         "partition_gap": "shaken-box"}


def _parameters(a) -> dict:
    """SI parameters (keyword names of Grains and the container) from the parsed options; the
    container's own defaults fill what is not given."""
    for name, kind in _ONLY.items():
        if getattr(a, name) is not None and a.container != kind:
            raise UserError(f"--{name.replace('_', '-')} is an option of --container {kind}, "
                            f"not of --container {a.container}")
    params = {"container": a.container, "radius": (0.5 if a.radius is None else a.radius) * MM, **PAPER_GRAINS,
              "engine": a.engine}
    for name in ("width", "depth", "piston_distance", "height", "amplitude", "partition_height",
                 "partition_gap", "partition_thickness"):
        if getattr(a, name) is not None:
            params[name] = getattr(a, name) * MM
    for name in ("frequency", "compartments", "restitution", "friction",
                 "tangential_restitution", "wall_restitution", "partition_restitution", "partition_friction"):
        if getattr(a, name) is not None:
            params[name] = getattr(a, name)
    if a.gravity is not None:
        params["gravity"] = (0.0, 0.0, 0.0 - a.gravity[0]) if len(a.gravity) == 1 else a.gravity
    if a.piston_phase is not None:
        params["piston_phase"] = math.radians(a.piston_phase)
    if a.stop_drive_at is not None:
        from .geometry import SpaceGrainsCell
        f = a.frequency if a.frequency is not None else SpaceGrainsCell().frequency
        params["drive_stop"] = a.stop_drive_at / f
    mixtures = _mixtures(a)
    if a.fillings is not None:
        n_species = {len(m) for m in mixtures} or {1}
        lists = a.fillings if mixtures or isinstance(a.fillings[0], list) else [a.fillings]
        if len(n_species) > 1 or len(lists) != n_species.pop() or len({len(x) for x in lists}) != 1:
            raise UserError(f"--fillings={'/'.join(','.join(map(str, x)) for x in lists)} must be "
                            + ("one list of grains per compartment, e.g. 100,50,50,100"
                               if not mixtures else
                               "one list of grains per compartment for each species of "
                               "--mixture, separated by '/', e.g. 30,10,10,10/8,1,1,0"))
        params["fillings"] = tuple(lists[0]) if not mixtures else tuple(zip(*lists))
    if mixtures and a.radius is not None:
        raise UserError("--radius is not an option with --mixture: give each species' radius "
                        f"there, {MIXTURE_FORM}")
    return params


def _mixtures(a) -> list:
    """The species of each ``--mixture`` given (a run: at most one; a sweep: any number)."""
    given = getattr(a, "mixture", None)
    if given is None:
        return []
    return given if isinstance(given, list) else [given]


def _mixture_of(params: dict, species):
    """The :class:`edmd.Mixture` of ``--mixture``'s species (count, radius [mm], density), the
    other grain fields of the SI parameters ``params`` applying to every species."""
    from .params import Grains, Mixture
    g_names = {f.name for f in dataclasses.fields(Grains)}
    common = Grains(**{k: v for k, v in params.items() if k in g_names and k != "radius"},
                    n_grains=1)
    return Mixture([dataclasses.replace(common, n_grains=n, radius=r * MM,
                                        **({} if d is None else {"density": d}))
                    for n, r, d in species])


def _without_grain_fields(params: dict) -> dict:
    """The parameters but the grain fields (a Mixture, grains=, holds them)."""
    from .params import Grains
    g_names = {f.name for f in dataclasses.fields(Grains)}
    return {k: v for k, v in params.items() if k not in g_names}


#: Cell and grain options given in mm: SI field name -> option.
_MM_OPTIONS = {"width": "width", "depth": "depth", "piston_distance": "piston-distance",
               "height": "height", "amplitude": "amplitude", "partition_height": "partition-height",
               "partition_gap": "partition-gap", "partition_thickness": "partition-thickness",
               "radius": "radius"}


@contextlib.contextmanager
def _in_paper_units(a, species=None):
    """Quote an out-of-range cell or grain value as the user typed it (mm; a layout) before
    the SI text, naming an option the user gave among those the range involves (a mixture's:
    ``--mixture``, or the one of ``species``)."""
    try:
        yield
    except ValueError as exc:
        fields = getattr(exc, "fields", ()) or (str(exc).split("=", 1)[0],)
        mixture = species if species is not None else getattr(a, "mixture", None)
        if isinstance(mixture, list) and len(mixture) == 1:
            mixture = mixture[0]
        if mixture is not None and set(fields) & {"n_grains", "radius", "density", "grains"}:
            named = (f"--mixture={_mixture_text(mixture)}" if isinstance(mixture, tuple) else
                     "one of the --mixture")
            raise UserError(f"{named} is out of range ({exc})") from None
        for field in fields:
            value = getattr(a, field, None)
            if value is None:
                continue              # not typed: the container's default
            if field == "compartments":
                raise UserError(f"--compartments={value[0]}x{value[1]} is out of range "
                                f"({exc})") from None
            if field == "piston_phase":
                raise UserError(f"--piston-phase={value:g} degrees is out of range: it must be "
                                f"in [0, 180] ({exc})") from None
            if field in _MM_OPTIONS:
                raise UserError(f"--{_MM_OPTIONS[field]}={value:g} mm is out of range "
                                f"({exc})") from None
            break
        raise


#: What each kind of output file may be called.
RUN_SUFFIXES = (".h5", ".hdf5")
GIF_SUFFIXES = (".gif",)
XYZ_SUFFIXES = (".xyz", ".extxyz")
JSON_SUFFIXES = (".json",)
TABLE_SUFFIXES = (".tsv", ".txt", ".dat")
DIAGRAM_SUFFIXES = (".npz",)


def _figure_suffixes() -> tuple[str, ...]:
    """The file types matplotlib writes here (.png, .pdf, .svg, ...)."""
    from matplotlib.figure import Figure
    return tuple(f".{kind}" for kind in Figure().canvas.get_supported_filetypes())


def _output(text, option: str, suffixes, *, inputs=(), overwrite=False, hint="") -> Path:
    """The path of a file a command is about to write, or a UserError before any work: the
    name must end in one of ``suffixes``, its folder must exist, it must not be one of the
    command's ``inputs``, and it must not exist unless ``overwrite``."""
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        named = (" or ".join(suffixes) if len(suffixes) <= 4 else
                 ", ".join(x for x in (".png", ".pdf", ".svg") if x in suffixes)
                 + " or another type matplotlib writes")
        raise UserError(f"{option}={path}: the file must end in {named}")
    for source in map(Path, inputs):
        if path.resolve() == source.resolve() or (path.exists() and source.exists()
                                                  and path.samefile(source)):
            raise UserError(f"{option}={path} is also an input of this command: it would be "
                            "destroyed; write to another file")
    if path.exists() and not overwrite:
        raise UserError(f"{option}={path} exists: {hint or 'choose another name'} or pass "
                        "--overwrite to replace it")
    if not path.parent.is_dir():
        raise UserError(f"{option}={path}: folder {path.parent} does not exist")
    return path


# -- subcommands -----------------------------------------------------------------------------------
def cmd_run(a) -> int:
    from .simulation import Simulation
    out = _output(a.out, "--out", RUN_SUFFIXES, overwrite=a.overwrite,
                  hint=f"resume it with 'granular-demon resume {a.out}'")
    a.interrupt_hint = f"resume with '{PROG} resume {out}'"
    params = _parameters(a)
    with _in_paper_units(a):
        if a.mixture is None:
            params["n_grains"] = a.grains
        else:
            params = {**_without_grain_fields(params), "grains": _mixture_of(params, a.mixture)}
        sim = Simulation.from_parameters(params, seed=a.seed)
    if a.seed is None:
        print(f"seed {sim.seed} (repeat this run with --seed {sim.seed})")
    run = sim.run(a.periods, out=out, checkpoint_every=a.checkpoint_every,
                  snapshot_every=a.snapshot_every, progress=not a.quiet)
    print(f"{out}: {run.n_samples} periods, final fillings {run.fillings[-1].tolist()}"
          + _species_text(run) + f", {run.stats['events_per_s']:.3g} events/s")
    return 0


def _species_text(run) -> str:
    """The final fillings of each species of a mixture (nothing for one species)."""
    if run.n_species == 1:
        return ""
    last = run.species_fillings[-1]
    return " (" + "; ".join(f"species {s + 1}: {last[:, s].tolist()}"
                            for s in range(run.n_species)) + ")"


def cmd_resume(a) -> int:
    from .files import read_run_file
    from .simulation import Simulation
    rf = read_run_file(a.file)
    if rf.complete and (a.periods is None or a.periods == rf.periods_done):
        print(f"{a.file}: already complete ({rf.periods_done} periods)")
        return 0
    a.interrupt_hint = f"resume with '{PROG} resume {a.file}'"
    run = Simulation.resume(a.file, n_periods=a.periods, progress=not a.quiet)
    print(f"{a.file}: {run.n_samples} periods, final fillings {run.fillings[-1].tolist()}"
          + _species_text(run))
    return 0


def cmd_info(a) -> int:
    from .files import describe, read_run_file
    print(describe(read_run_file(a.file)))
    return 0


#: Options a sweep may vary: option name -> (SI parameter, factor from paper units).
VARIABLE = {"width": ("width", MM), "depth": ("depth", MM),
            "piston-distance": ("piston_distance", MM), "amplitude": ("amplitude", MM),
            "frequency": ("frequency", 1.0), "partition-height": ("partition_height", MM),
            "partition-thickness": ("partition_thickness", MM),
            "partition-restitution": ("partition_restitution", 1.0),
            "partition-friction": ("partition_friction", 1.0),
            "radius": ("radius", MM), "restitution": ("restitution", 1.0),
            "wall-restitution": ("wall_restitution", 1.0), "friction": ("friction", 1.0),
            "tangential-restitution": ("tangential_restitution", 1.0)}


def _vary(items) -> dict:
    """``["restitution=0.8,0.9", ...]`` -> SI values by parameter name."""
    out = {}
    for item in items:
        name, _, values = item.partition("=")
        if name not in VARIABLE or not values:
            raise UserError(f"--vary={item!r} must be NAME=v1,v2,... with NAME one of "
                            f"{', '.join(VARIABLE)}")
        key, factor = VARIABLE[name]
        try:
            out[key] = [float(v) * factor for v in values.split(",")]
        except ValueError:
            raise UserError(f"--vary={item!r}: the values must be numbers") from None
    return out


def cmd_sweep(a) -> int:
    from .params import Grains
    from .simulation import split_parameters
    from .sweep import process_pool, sweep
    params = _parameters(a)
    vary = _vary(a.vary)
    if a.mixture is None:
        vary = {"n_grains": a.grains, **vary}
    else:     # the mixtures are swept (their file names give each species' count and radius)
        fixed = {f.name for f in dataclasses.fields(Grains)} & set(vary)
        if fixed:
            name = next(o for o, (key, _) in VARIABLE.items() if key in fixed)
            raise UserError(f"--vary {name} is not an option with --mixture: a sweep of mixtures "
                            "varies the mixtures (--mixture given once for each) and the cell's "
                            f"options; --{name} gives every species its value")
        mixtures = []
        for species in a.mixture:
            with _in_paper_units(a, species):
                mixtures.append(_mixture_of(params, species))
        params, vary = _without_grain_fields(params), {"grains": mixtures, **vary}
    with _in_paper_units(a):   # every run's parameters checked before the sweep starts
        options = {key: (name, factor) for name, (key, factor) in VARIABLE.items()}
        for combo in itertools.product(*vary.values()):
            values = dict(zip(vary, combo))
            species = (a.mixture[vary["grains"].index(values["grains"])] if "grains" in values
                       else None)
            try:
                with _in_paper_units(a, species):       # a mixture's range: --mixture's
                    container, grains, *_ = split_parameters({**params, **values})
                    container.check_grains(grains)
            except UserError:
                raise
            except ValueError as exc:
                if not set(vary) - {"n_grains", "grains"}:
                    raise
                run = ", ".join(f"{options[k][0]}={v / options[k][1]:g}" for k, v in zip(vary, combo)
                                if k in options)
                raise UserError(f"--vary: the run with {run} is out of range ({exc})") from None
    executor = client = None
    if a.dask is not None:
        from dask.distributed import Client, LocalCluster
        if a.dask == "local":
            client = Client(LocalCluster(n_workers=a.workers or 2, threads_per_worker=1,
                                         processes=True, dashboard_address=None))
        else:
            client = Client(a.dask)
        executor = client
    elif a.workers:
        executor = process_pool(a.workers)
    try:
        result = sweep(params, vary=vary, seeds=a.seeds, n_periods=a.periods,
                       out_dir=a.out_dir, executor=executor, retries=a.retries,
                       checkpoint_every=a.checkpoint_every, snapshot_every=a.snapshot_every,
                       progress=not a.quiet)
    finally:
        if client is not None:
            client.close()
        elif executor is not None:
            executor.shutdown()
    print(result.format_table())
    for fail in result.failed:
        print(f"failed: {fail.path.name}: {fail.error}", file=sys.stderr)
    return 1 if result.failed else 0


def _run_files(paths) -> list:
    from .files import read_run_file
    return [read_run_file(p) for p in paths]


def _pooled_flux(paths):
    """The run files of one cell and their pooled flux statistics."""
    import reduced
    files = _run_files(paths)
    for f, path in zip(files[1:], paths[1:]):
        if f.container != files[0].container:
            raise UserError(f"{path} is a run of another cell than {paths[0]} "
                            f"({_cell_text(f.container)} against {_cell_text(files[0].container)}): "
                            "flux statistics pool runs of one cell only")
    stats = reduced.flux_statistics([f.run.fillings for f in files],
                                    [f.run.transitions for f in files])
    return files, stats


#: Rows of the flux table printed in full; more are printed in bins (the whole table: --out).
MAX_PRINTED_ROWS = 40


def cmd_flux(a) -> int:
    import numpy as np

    import reduced
    save_fit = a.save_fit and _output(a.save_fit, "--save-fit", JSON_SUFFIXES, inputs=a.files,
                                      overwrite=a.overwrite)
    out = a.out and _output(a.out, "--out", TABLE_SUFFIXES, inputs=a.files, overwrite=a.overwrite)
    if save_fit and not a.fit:
        raise UserError("--save-fit needs --fit (the fit to save)")
    files, stats = _pooled_flux(a.files)
    n, count, mean = stats.n_values, stats.n_observations, stats.mean_outflow
    header = "# n  observations  <X_n>  p_n"
    table = [f"{row[0]:d} {row[1]:d} {row[2]:.6g} {row[3]:.6g}"
             for row in zip(n, count, mean, stats.escape_probability)]
    if out:
        out.write_text("\n".join([header, *table]) + "\n")
    if len(table) <= MAX_PRINTED_ROWS:
        print("\n".join([header, *table]))
    else:
        width = max(1, math.ceil((n[-1] + 1) / 20))
        low, observations, mean_n, mean_x = stats.binned(width)
        print(f"# {len(table)} fillings observed, in bins of {width} here"
              + (f" (each filling in {out})" if out else " (each filling: --out FLUX.tsv)")
              + f"; a figure: '{PROG} plot flux RUNS --out flux.png'")
        print("# n_from n_to  observations  mean_n  <X>  <X>/mean_n")
        for lo, c, m, x in zip(low, observations, mean_n, mean_x):
            print(f"{lo:d} {lo + width - 1:d} {c:d} {m:.6g} {x:.6g} {x / m if m else math.nan:.6g}")
    test = stats.binomial_test()
    print(f"# binomial test of X_n ~ B(n, p_n): {test.n_values.size} fillings seen >= 50 times, "
          f"chi2 = {test.total_statistic:.4g} for {test.total_dof} dof, p = {test.total_pvalue:.3g}"
          " (periods are correlated: a check of the law's shape, not a calibrated test)")
    C = None
    try:
        C = reduced.estimate_flux_matrix([f.run.transitions for f in files])
        print("# flux matrix C (c_ij: share of i's outflow found in j; +- multinomial error)")
        for row, err in zip(C.matrix, C.standard_error):
            print("# " + "  ".join(f"{c:+.4f} +- {e:.4f}" for c, e in zip(row, err)))
    except ValueError as exc:
        print(f"# flux matrix C: not estimated ({exc})")
    if a.fit:
        cell, grains = files[0].container, files[0].grains
        lam = min(cell.compartment_size) if hasattr(cell, "compartment_size") else cell.length
        s = _cross_section(grains) / lam**2
        sigma = stats.standard_error
        ok = np.isfinite(sigma) & (sigma > 0)
        try:
            fit = reduced.fit_paper_flux(n[ok], mean[ok], sigma[ok], sigma_over_area=s)
        except (RuntimeError, ValueError) as exc:
            raise UserError(f"the paper flux cannot be fitted to these runs ({exc}); record "
                            "more periods or more fillings") from None
        values = {"kind": "paper", "c1": fit.c1, "c2": fit.c2, "p": fit.p,
                  "capacity": fit.capacity, "sigma_over_area": fit.sigma_over_area}
        print("# fit of Eqs. (8)-(9), +- one standard error: " + ", ".join(
            f"{k} = {values[k]:.6g} +- {fit.uncertainty[k]:.2g}" for k in ("c1", "c2", "p", "capacity"))
            + f", sigma_over_area = {fit.sigma_over_area:.6g} (fixed)")
        for warning in _fit_warnings(fit, n[ok]):
            print(f"# warning: {warning}")
        if save_fit:
            if C is not None:      # the shares measured with the fit, for 'diagram --fit'
                values["flux_matrix"] = C.matrix.tolist()
                values["compartments"] = list(getattr(cell, "compartments", (1, 1)))
            values["runs"] = [str(p) for p in a.files]
            save_fit.write_text(json.dumps(values, indent=1))
            print(f"wrote {save_fit}")
    return 0


def _cross_section(grains) -> float:
    """pi R^2 of a grain [m^2]; of a mixture, its mean over the grains."""
    from .params import mixture_of
    mix = mixture_of(grains)
    return sum(n * math.pi * g.radius**2 for n, g in zip(mix.counts, mix.species)) / mix.n_grains


def _fit_warnings(fit, n) -> list[str]:
    """What makes a fit of Eqs. (8)-(9) untrustworthy: a parameter at the edge of the data or
    of its bounds, or one its standard error does not resolve."""
    out = []
    if fit.capacity >= 0.98 * n.max():
        out.append(f"capacity = {fit.capacity:.4g} sits at the largest filling measured "
                   f"({n.max():d}): N_m is not determined by these runs (record fuller compartments)")
    for k in ("c1", "c2", "p", "capacity"):
        value, err = getattr(fit, k), fit.uncertainty[k]
        if not math.isfinite(err) or err > abs(value):
            out.append(f"{k} = {value:.3g} +- {err:.2g} is not resolved by these runs")
        elif k in ("c1", "c2") and value < 1e-6:
            out.append(f"{k} = {value:.2g} is degenerate (at its bound 0): the law has one term")
    return out


def _cell_text(container) -> str:
    """A container in a few words (paper units)."""
    k, m = getattr(container, "compartments", (1, 1))
    width = getattr(container, "width", getattr(container, "length", math.nan))
    return f"{type(container).__name__} {width / MM:g} mm, {k} x {m}"


def _read_fit(path) -> dict:
    """The numbers of a flux fit written by ``flux --fit --save-fit``."""
    try:
        values = json.loads(Path(path).read_text())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise UserError(f"--fit={path} is not a JSON flux fit (write one with "
                        "'granular-demon flux RUN.h5 ... --fit --save-fit FIT.json')") from None
    if not isinstance(values, dict) or values.get("kind") != "paper":
        raise UserError(f"--fit={path} is not a flux fit written by 'granular-demon flux'")
    keys = ("c1", "c2", "p", "capacity", "sigma_over_area")
    if not all(isinstance(values.get(k), (int, float)) for k in keys):
        raise UserError(f"--fit={path} must hold the numbers {', '.join(keys)}")
    return values


def _flux_from_args(a):
    """The flux law of the diagram command and, for a fit, what else its file holds."""
    import reduced
    from reduced.expression import check_finite, parse_flux, shorten
    if a.flux not in (None, "paper"):
        try:
            flux = reduced.SympyFlux(*parse_flux(a.flux, name="--flux"))
            check_finite(flux, a.n_range, label=f"--flux={shorten(a.flux)!r}")
        except ValueError as exc:
            raise UserError(str(exc)) from None
        return flux, {}
    if a.fit:
        values = _read_fit(a.fit)
        keys = ("c1", "c2", "p", "capacity", "sigma_over_area")
        try:
            return reduced.PaperFlux(**{k: float(values[k]) for k in keys}), values
        except ValueError as exc:
            raise UserError(f"--fit={a.fit}: {exc}") from None
    return reduced.example_paper_flux(), {}


def _flux_matrix(a, fitted: dict):
    """C of the diagram command and where it comes from: the matrix measured with a fit
    (``flux --save-fit``) unless shares or a layout are given, else the paper's Eq. (10) for
    2 x 2, or a lattice of the given shares."""
    import numpy as np

    import reduced
    for name in ("side", "diagonal"):
        v = getattr(a, name)
        if v is not None and not 0.0 <= v <= 1.0:
            raise UserError(f"--{name}={v:g} is out of range: a flux share lies in [0, 1]")
    side, diagonal = a.side, a.diagonal
    measured = fitted.get("flux_matrix")
    if measured is not None and side is None and diagonal is None and a.compartments is None:
        C = np.asarray(measured, dtype=float)
        K = C.shape[0]
        if C.shape != (K, K) or not np.allclose(C.sum(axis=1), 0.0, atol=1e-9):
            raise UserError(f"--fit={a.fit}: its flux_matrix is not a K x K matrix with rows "
                            "summing to 0")
        return C, f"C measured with the fit ({a.fit}, {K} compartments)"
    layout = (2, 2) if a.compartments is None else tuple(a.compartments)
    if layout == (2, 2):
        # a grain leaving one of four compartments goes to one of two side neighbours or to
        # the diagonal one: 2 side + diagonal = 1, so one share fixes the other
        if side is None and diagonal is None:
            return reduced.paper_flux_matrix(), "C of the paper's Eq. (10): side 0.46, diagonal 0.08"
        if side is None:
            side = (1.0 - diagonal) / 2.0
        elif diagonal is None:
            if side > 0.5:
                raise UserError(f"--side={side:g} is out of range: in the 2 x 2 cell two side "
                                "shares and the diagonal one sum to 1, so --side <= 0.5")
            diagonal = 1.0 - 2.0 * side
        elif abs(2.0 * side + diagonal - 1.0) > 1e-9:
            raise UserError(f"--side={side:g} and --diagonal={diagonal:g} do not fit the 2 x 2 "
                            "cell: 2 x side + diagonal must be 1 (give one of them)")
    from reduced.matrices import PAPER_DIAGONAL_SHARE, PAPER_SIDE_SHARE
    side = PAPER_SIDE_SHARE if side is None else side
    diagonal = PAPER_DIAGONAL_SHARE if diagonal is None else diagonal
    try:
        C = reduced.lattice_flux_matrix(layout, side=side, diagonal=diagonal)
    except ValueError as exc:      # a layout or shares reduced cannot build a matrix from
        raise UserError(f"--compartments={layout[0]}x{layout[1]}: {exc}") from None
    return C, f"C of a {layout[0]} x {layout[1]} lattice: side {side:g}, diagonal {diagonal:g}"


def _coarse_range_warning(diagram, n_range) -> str | None:
    """Why a diagram's N range may be too wide for its flux: the continuation's steps grow to
    a fraction of the range (``ContinuationOptions.max_step``) and can step over the special
    points of a flux whose features lie far below the range's top."""
    from reduced.continuation import ContinuationOptions
    points = diagram.unique_points()
    if not points:
        return None
    first = min(p.n_total for p in points)
    step = ContinuationOptions().max_step * (n_range[1] - n_range[0])
    if step <= first:
        return None
    return (f"--n-range={n_range[0]:g},{n_range[1]:g} is wide for this flux: the steps grow to "
            f"{step:.3g} grains, more than the N = {first:.4g} of the first special point found, "
            f"so special points can be stepped over; narrow it (e.g. --n-range="
            f"{n_range[0]:g},{20 * first:.3g})")


def cmd_diagram(a) -> int:
    out = a.out and _output(a.out, "--out", DIAGRAM_SUFFIXES, overwrite=a.overwrite)
    figure = a.plot and _output(a.plot, "--plot", _figure_suffixes(), overwrite=a.overwrite)
    flux, fitted = _flux_from_args(a)
    import reduced
    C, source = _flux_matrix(a, fitted)
    d = reduced.bifurcation_diagram(flux, C, n_range=a.n_range)
    print(repr(d))
    print(f"# {source}")
    print(d.format_points())
    coarse = _coarse_range_warning(d, a.n_range)
    if coarse:
        warnings.warn(coarse, stacklevel=1)
    if out:
        d.save(out)
    if figure:
        _save_figure(d.plot().figure, figure)
    return 0


def _save_figure(fig, path) -> None:
    fig.savefig(path, dpi=150, bbox_inches="tight")
    print(f"wrote {path}")


def cmd_plot(a) -> int:
    import matplotlib
    matplotlib.use("Agg")
    from . import plot
    inputs = list(a.files) + ([a.fit] if a.fit else [])
    out = _output(a.out, "--out", _figure_suffixes(), inputs=inputs, overwrite=a.overwrite)
    if a.fit and a.kind != "flux":
        raise UserError(f"--fit is an option of 'plot flux', not of 'plot {a.kind}'")
    if a.kind == "diagram":
        import reduced
        try:
            diagram = reduced.BifurcationDiagram.load(a.files[0])
        except (ValueError, KeyError, OSError) as exc:
            if isinstance(exc, FileNotFoundError):
                raise UserError(f"{a.files[0]}: no such diagram file") from None
            raise UserError(f"{a.files[0]} is not a diagram file (expected the .npz that "
                            "'granular-demon diagram --out' writes)") from None
        fig = diagram.plot().figure
    elif a.kind == "fillings":
        fig = plot.fillings([rf.run for rf in _run_files(a.files)]).figure
    elif a.kind == "species":
        if len(a.files) > 1:
            raise UserError("'plot species' draws one run file: give one")
        fig = plot.species_fillings(_run_files(a.files)[0].run).figure
    elif a.kind == "flux":
        import reduced
        _files, stats = _pooled_flux(a.files)
        flux = None
        if a.fit:
            values = _read_fit(a.fit)
            keys = ("c1", "c2", "p", "capacity", "sigma_over_area")
            flux = reduced.PaperFlux(**{k: float(values[k]) for k in keys})
        ax = stats.plot(flux=flux)
        ax.set_title(f"outflow of {len(a.files)} run file(s)" + (f", fit {a.fit}" if a.fit else ""))
        fig = ax.figure
    else:
        rf = _run_files(a.files[:1])[0]
        positions, label = plot.frame(rf, a.frame)
        if a.kind == "topview":
            fig = plot.topview(positions, rf.container, rf.grains, title=label)[0, 0].figure
        elif a.kind == "snapshot3d":
            fig = plot.snapshot3d(positions, rf.container, title=label, grains=rf.grains).figure
        else:
            fig = plot.cell_picture(positions, rf.container, rf.grains, title=label)
    _save_figure(fig, out)
    return 0


def cmd_animate(a) -> int:
    import matplotlib
    matplotlib.use("Agg")
    from .animate import animate
    out = _output(a.out, "--out", GIF_SUFFIXES, inputs=[a.file], overwrite=a.overwrite)
    print(f"wrote {animate(a.file, out, fps=a.fps, dpi=a.dpi, progress=not a.quiet)}")
    return 0


def cmd_compile(a) -> int:
    from .engines.warmup import compile_all
    compile_all()
    return 0


def cmd_xyz(a) -> int:
    from .files import export_xyz
    out = _output(a.out, "--out", XYZ_SUFFIXES, inputs=[a.file], overwrite=a.overwrite)
    n = export_xyz(a.file, out)
    print(f"wrote {n} frame(s) to {a.out}")
    return 0


# -- the parser ------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``granular-demon``."""
    from . import __version__
    p = _Parser(prog=PROG, description="Event-driven simulations of vibrated grains in the "
                "compartmentalised SpaceGrains cell, and their reduced models.")
    p.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="one simulation to a run file")
    _add_simulation_options(r)
    r.add_argument("--seed", type=_counting(0), default=None,
                   help="seed of the initial state (default: drawn, recorded and printed)")
    r.add_argument("--out", required=True, help="run file (.h5) to write")
    r.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    r = sub.add_parser("resume", help="continue a run file from its checkpoint")
    r.add_argument("file", help="run file (.h5) written by 'run' or 'sweep'")
    r.add_argument("--periods", type=_counting(1), default=None,
                   help="new total number of periods (extends a complete run)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_resume)

    r = sub.add_parser("info", help="what a run file holds")
    r.add_argument("file", help="run file (.h5)")
    r.set_defaults(func=cmd_info)

    r = sub.add_parser("sweep", help="runs over numbers of grains and seeds")
    _add_simulation_options(r, sweep=True)
    r.add_argument("--seeds", type=_int_list, default=[1], help="seeds, e.g. 1,2,3")
    r.add_argument("--out-dir", required=True, help="folder of the run files")
    r.add_argument("--workers", type=_counting(1), default=None,
                   help="worker processes (default: all cores)")
    r.add_argument("--dask", default=None,
                   help="'local' for a local Dask cluster, or a scheduler address")
    r.add_argument("--retries", type=_counting(0), default=1, help="retries of a failed run (1)")
    r.add_argument("--vary", action="append", default=[], metavar="NAME=v1,v2",
                   help="also sweep a cell or grain option (paper units), e.g. restitution=0.8,0.9")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_sweep)

    r = sub.add_parser("flux", help="flux statistics (and the paper's fit) from run files")
    r.add_argument("files", nargs="+", help="run files (.h5) of one cell")
    r.add_argument("--fit", action="store_true", help="fit the paper's flux, Eqs. (8)-(9)")
    r.add_argument("--save-fit", default=None,
                   help="JSON file for the fit and the measured C (for 'diagram --fit')")
    r.add_argument("--out", default=None,
                   help="table of every observed filling (.tsv); the screen shows at most "
                        f"{MAX_PRINTED_ROWS} rows, in bins beyond that")
    r.add_argument("--overwrite", action="store_true", help="replace existing output files")
    r.set_defaults(func=cmd_flux)

    r = sub.add_parser("diagram", help="bifurcation diagram of the reduced model")
    src = r.add_mutually_exclusive_group()
    src.add_argument("--fit", default=None, help="flux fit (JSON) from 'granular-demon flux'")
    src.add_argument("--flux", default=None,
                     help="'paper' (default) or F as an expression in n, e.g. 'n*exp(-n/500)'")
    r.add_argument("--compartments", type=_layout, default=None,
                   help="layout k x m of the compartments (2x2, or the fit's measured C)")
    r.add_argument("--side", type=float, default=None,
                   help="flux share to a side neighbour, in [0, 1] (default: the paper's 0.46)")
    r.add_argument("--diagonal", type=float, default=None,
                   help="flux share to a diagonal neighbour, in [0, 1] (default: the paper's 0.08;"
                        " in the 2 x 2 cell 2 side + diagonal = 1, so one fixes the other)")
    r.add_argument("--n-range", type=_float_pair, default=(1.0, 16000.0), help="lo,hi [grains]")
    r.add_argument("--out", default=None, help="diagram file (.npz)")
    r.add_argument("--plot", default=None, help="figure (.png or .pdf)")
    r.add_argument("--overwrite", action="store_true", help="replace existing output files")
    r.set_defaults(func=cmd_diagram)

    r = sub.add_parser("plot", help="figures to PNG/PDF")
    r.add_argument("kind", choices=("fillings", "species", "flux", "topview", "snapshot3d", "cell",
                                    "diagram"),
                   help="species: the fillings of each species of a mixture (shares of its grains)")
    r.add_argument("files", nargs="+", help="run files (a diagram .npz for 'diagram')")
    r.add_argument("--frame", type=int, default=-1,
                   help="snapshot index (-1: last; the checkpoint if none)")
    r.add_argument("--fit", default=None, help="flux: draw this fit (JSON of 'flux --save-fit')")
    r.add_argument("--out", required=True, help="figure file (.png, .pdf, .svg)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    r.set_defaults(func=cmd_plot)

    r = sub.add_parser("animate", help="GIF of a run's snapshots (top and side views, fillings)")
    r.add_argument("file", help="run file written with --snapshot-every")
    r.add_argument("--out", default="run.gif", help="GIF file (default run.gif)")
    r.add_argument("--fps", type=float, default=10.0, help="frames per second (10)")
    r.add_argument("--dpi", type=_counting(10), default=80, help="resolution of the frames (80)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_animate)

    r = sub.add_parser("compile", help="compile the engines now (else the first run does, "
                       "about a minute per engine, once per installation)")
    r.set_defaults(func=cmd_compile)

    r = sub.add_parser("xyz", help="export snapshots to extended XYZ (OVITO, ASE)")
    r.add_argument("file", help="run file (.h5) with snapshots")
    r.add_argument("--out", required=True, help="XYZ file to write (.xyz)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    r.set_defaults(func=cmd_xyz)
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library warning (a long run, a coarse diagram) as one line of the command line."""
    print(f"{PROG}: warning: {message}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    """Entry point of the console script; returns the exit code."""
    a = None
    try:
        a = build_parser().parse_args(argv)
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return a.func(a)
    except (UserError, ParameterError, RunFileError, OSError) as exc:
        # the user's mistakes in one line; anything else is a bug and keeps its traceback
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, OSError) and exc.filename is not None and str(exc.filename) not in message:
            message = f"{exc.filename}: {message}"
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return 2
    except BrokenPipeError:        # the reader of the output went away (e.g. '| head')
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        hint = getattr(a, "interrupt_hint", None) if a is not None else None
        print(f"{PROG}: interrupted" + (f" ({hint})" if hint else ""), file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
