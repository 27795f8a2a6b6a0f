"""Run files seen from outside: a description in words (the ``info`` subcommand) and the
snapshots as extended XYZ (OVITO, ASE)."""
from __future__ import annotations

import numpy as np

from ..geometry import PeriodicBox
from ..params import PAIR_TABLES, Mixture
from ..units import MM
from .atomic import write_atomically
from .record import RunFile, RunFileError, edges, read_run_file

#: The symbols of the pair tables in a description.
_PAIR_SYMBOLS = {"restitution": "eps", "friction": "mu", "tangential_restitution": "beta0"}


def _grains_text(g, tc: float) -> str:
    """One species' parameters in a few words (R [mm], t_c [s])."""
    return (f"R = {g.radius / MM:g} mm, density = {g.density:g} kg/m^3, "
            f"eps = {g.restitution:g}, wall eps = {g.effective_wall_restitution:g}, "
            f"mu = {g.friction:g}, beta0 = {g.tangential_restitution:g}, t_c = {tc:.3g} s"
            + (" (the soft contact duration)" if g.tc is None else ""))


def _mixture_lines(mix: Mixture, impact_speed: float) -> list:
    """A mixture's species, one line each, and the pair values given for pairs of species."""
    tc = mix.tc_table(impact_speed)
    lines = [f"grains: {mix.n_grains} of {mix.n_species} species "
             f"({', '.join(f'{n} x {g.radius / MM:g} mm' for n, g in zip(mix.counts, mix.species))})"]
    lines += [f"  species {s + 1}: {g.n_grains}, {_grains_text(g, tc[s, s])}"
              for s, g in enumerate(mix.species)]
    for name, keyword in PAIR_TABLES.items():
        table = getattr(mix, keyword)
        if table:
            pairs = ", ".join(f"{i + 1}-{j + 1} {v:g}" for (i, j), v in sorted(table.items()))
            lines.append(f"  pair {_PAIR_SYMBOLS[name]} (given): {pairs}")
    if mix.n_species > 1:
        ns = mix.n_species
        lines.append("  pair t_c [s]: " + ", ".join(f"{i + 1}-{j + 1} {tc[i, j]:.3g}"
                                                  for i in range(ns) for j in range(i + 1, ns)))
    return lines


def describe(rf: RunFile) -> str:
    """A few lines on what a run file holds (the ``info`` subcommand); a mixture's species
    one line each (count, radius, density, materials) and their fillings."""
    r, c, g = rf.run, rf.container, rf.grains
    lines = [f"run file, schema {rf.schema_version}, written by granular-demon {rf.package_version}",
             f"status: {'complete' if rf.complete else 'incomplete'} "
             f"({rf.periods_done} of {rf.n_periods} periods)"]
    lines.append(c.summary())
    if isinstance(g, Mixture):
        lines += _mixture_lines(g, c.impact_speed)
    else:
        lines.append(f"grains: {g.n_grains}, {_grains_text(g, g.tc_for(c.impact_speed))}")
    lines.append(f"engine: {rf.engine} {rf.engine_options or ''}".rstrip()
                 + f", seed: {rf.seed}")
    lines.append(f"fillings: start {r.fillings[0].tolist()}, last {r.fillings[-1].tolist()}")
    if isinstance(g, Mixture) and g.n_species > 1:
        lines += [f"  species {s + 1}: start {r.species_fillings[0, :, s].tolist()}, "
                  f"last {r.species_fillings[-1, :, s].tolist()}" for s in range(g.n_species)]
    lines.append(f"time: {r.times[0]:g} .. {r.times[-1]:g} s")
    ev = r.stats.get("events")
    if ev is not None:
        lines.append(f"events: {ev}, events/s: {r.stats.get('events_per_s', float('nan')):.3g}")
    if rf.checkpoint is not None:
        lines.append(f"checkpoint: period {rf.checkpoint.period_index} "
                     f"(t = {rf.checkpoint.time:g} s), every {rf.checkpoint_every or '-'} periods")
    lines.append(f"snapshots: {len(rf.snapshots)}"
                 + (f" (every {rf.snapshot_every} periods)" if rf.snapshot_every else ""))
    return "\n".join(lines)


def export_xyz(path, out, *, frames=None) -> int:
    """Write the snapshots of a run file as extended XYZ, which OVITO and ASE open.

    One frame per snapshot, in one unit of length: positions [mm], velocities [mm/s], radius
    [mm] and the 1-based compartment of each grain; time [s]. The species is "X" (ASE's dummy
    element: a grain is no atom); the lattice is the cell's largest extent [mm] with its
    ``Origin`` at the lowest piston reach.

    The grains of a :class:`~edmd.Mixture` are named by species, ``species1``, ``species2``,
    ... (OVITO makes one particle type of each, coloured apart, and sizes every grain by its
    ``radius``), with their 1-based ``species_id`` and an atomic number ``Z`` of 0, ASE's
    dummy, which ASE reads instead of the names; the comment line lists the species
    (``mixture="species1:2000:R=0.5mm:rho=2500,..."``).

    Parameters
    ----------
    path : str or Path
        The run file.
    out : str or Path
        The ``.xyz`` file to write.
    frames : sequence of int, optional
        Frame indices (default all; the checkpoint state if there is no snapshot).

    Returns
    -------
    int
        Number of frames written.
    """
    rf = read_run_file(path)
    s = rf.snapshots
    if len(s):
        idx = range(len(s)) if frames is None else frames
        data = [(int(s.step[i]), float(s.time[i]), s.position[i], s.velocity[i]) for i in idx]
    else:
        c = rf.checkpoint
        if c is None:
            raise RunFileError(f"{path}: no snapshot and no checkpoint to export")
        data = [(c.period_index, c.time, rf.positions_at_checkpoint(), np.asarray(c.state["velocities"]))]
    comp = rf.container.compartment_of
    ex, ey, ez = edges(rf.container) / MM
    z0 = rf.container.z_range[0] / MM
    pbc = "T T T" if isinstance(rf.container, PeriodicBox) else "F F F"
    g = rf.grains
    if isinstance(g, Mixture):
        index = g.species_index
        names = [f"species{s + 1}" for s in range(g.n_species)]
        heads = [f"{names[s]} 0" for s in index]                 # name and Z = 0
        tails = [f" {s + 1}" for s in index]
        radius_mm = g.per_grain("radius") / MM
        properties = "species:S:1:Z:I:1:pos:R:3:vel:R:3:radius:R:1:compartment:I:1:species_id:I:1"
        extra = ' mixture="' + ",".join(
            f"{name}:{sp.n_grains}:R={sp.radius / MM:g}mm:rho={sp.density:g}"
            for name, sp in zip(names, g.species)) + '"'
    else:
        heads, tails = ["X"] * g.n_grains, [""] * g.n_grains
        radius_mm = np.full(g.n_grains, g.radius / MM)
        properties, extra = "species:S:1:pos:R:3:vel:R:3:radius:R:1:compartment:I:1", ""

    def write(fh):
        for step, t, pos, vel in data:
            fh.write(f"{len(pos)}\n")
            fh.write(f'Lattice="{ex:.6g} 0 0 0 {ey:.6g} 0 0 0 {ez:.6g}" Origin="0 0 {z0:.6g}" '
                     f'Properties={properties} '
                     f'Time={t:.9g} Step={step} pbc="{pbc}" units="pos:mm vel:mm/s radius:mm '
                     f'time:s"{extra}\n')
            for head, p, v, r, c, tail in zip(heads, pos / MM, vel / MM, radius_mm, comp(pos), tails):
                fh.write(f"{head} {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} {v[0]:.6g} {v[1]:.6g} "
                         f"{v[2]:.6g} {r:g} {int(c) + 1}{tail}\n")
    write_atomically(out, write, mode="w")
    return len(data)
