"""Animation of a run: a GIF of the cell seen from the top and from the side, beside the fillings.

The frames are the snapshots stored in a run file (``Simulation.run(..., out=path,
snapshot_every=k)`` or ``granular-demon run --snapshot-every k``). Each frame shows the
grains to scale [mm] (each with its own radius), coloured by compartment (the colours of
:mod:`edmd.plot`; a mixture of several species by species, with a legend), in a top
view (x, y) and a side view (x, z, seen along y, with the pistons at their positions at
that instant and the partition walls), and the fillings n_i against t / T drawn up to the
frame's time. The GIF is written with matplotlib's ``PillowWriter``.

matplotlib is imported when :func:`animate` is called, not with the module. With a run file
recorded with snapshots (``granular-demon run ... --snapshot-every 5 --out run.h5``)::

    from edmd.animate import animate
    animate("run.h5", out="run.gif", fps=10)      # -> PosixPath('run.gif')
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .geometry import PeriodicBox

__all__ = ["animate"]

from .params import ParameterError
from .surfaces import outline
from .units import MM


def _run_file(run_or_path):
    """The :class:`~edmd.files.RunFile` behind ``run_or_path`` (a path or a RunFile)."""
    from .files import RunFile, read_run_file
    if isinstance(run_or_path, RunFile):
        return run_or_path
    if isinstance(run_or_path, (str, Path)):
        return read_run_file(run_or_path)
    raise ParameterError(f"run_or_path={run_or_path!r} must be a run file path or an "
                         "edmd.files.RunFile: snapshots are stored in run files (record with "
                         "Simulation.run(..., out='run.h5', snapshot_every=k))")


def _frame_indices(frames, n_frames: int) -> list:
    if frames is None:
        return list(range(n_frames))
    idx = [int(i) for i in frames]
    bad = [i for i in idx if not -n_frames <= i < n_frames]
    if bad or not idx:
        raise ParameterError(f"frames={list(frames)!r} must be a non-empty sequence of snapshot "
                             f"indices in [{-n_frames}, {n_frames - 1}] (the file holds "
                             f"{n_frames} snapshots)")
    return [i % n_frames for i in idx]


def animate(run_or_path, out="run.gif", *, fps: float = 10.0, frames=None, dpi: int = 80,
            title: str | None = None, progress: bool | None = None) -> Path:
    """Write a GIF of a recorded run: top and side views of the cell beside the fillings.

    Parameters
    ----------
    run_or_path : str, Path or edmd.files.RunFile
        A run file holding snapshots (or the record read from one by
        :func:`edmd.read_run_file`).
    out : str or Path
        The GIF to write (default ``run.gif``).
    fps : float
        Frames per second of the GIF (> 0).
    frames : sequence of int, optional
        Snapshot indices to draw, in that order (default: all; e.g. ``range(0, 100, 5)``).
    dpi : int
        Resolution of the frames (the figure is 10 x 4.2 inches).
    title : str, optional
        Title above the frames (default: N and the time of each frame in periods).
    progress : bool, optional
        A progress bar over the frames (default: when standard error is a terminal).

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ValueError
        If the run file holds no snapshot (record the run with ``snapshot_every``), or if
        ``fps``, ``dpi`` or ``frames`` are out of range.
    edmd.RunFileError
        If the file is missing or corrupt.
    """
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.animation import PillowWriter
    from matplotlib.collections import EllipseCollection

    from .plot import _Drawing, compartment_colours

    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps={fps!r} must be a number > 0 [frames/s]")
    if not (isinstance(dpi, (int, np.integer)) and dpi >= 10):
        raise ParameterError(f"dpi={dpi!r} must be an integer >= 10")
    rf = _run_file(run_or_path)
    snaps = rf.snapshots
    if len(snaps) == 0:
        raise ParameterError(f"{run_or_path}: the run file holds no snapshots; record the run with "
                             "snapshot_every (Simulation.run(..., out=path, snapshot_every=k) or "
                             "granular-demon run --snapshot-every k) to animate it")
    idx = _frame_indices(frames, len(snaps))
    out = Path(out)
    cell, run = rf.container, rf.run
    drawing = _Drawing(rf.grains, rf.grains.n_grains)
    K = cell.n_compartments
    colours = np.array(compartment_colours(K))
    period = getattr(cell, "period", None)
    box = isinstance(cell, PeriodicBox)
    (lx, ly), (z_lo, z_hi) = cell.extent, cell.z_range

    with matplotlib.rc_context({"font.size": 9}):
        fig = plt.figure(figsize=(10, 4.2))
        grid = fig.add_gridspec(1, 3, width_ratios=(lx / ly, lx / (z_hi - z_lo), 1.7),
                                left=0.05, right=0.98, wspace=0.25,
                                bottom=0.22 if drawing.by_species else None)   # room for the legend
        top, side, fill = (fig.add_subplot(grid[0, i]) for i in range(3))
        d = 2 * drawing.radii / MM
        disks = {}
        for ax, name in ((top, "top"), (side, "side")):
            disks[name] = EllipseCollection(d, d, 0.0, units="xy", offsets=np.zeros((1, 2)),
                                            offset_transform=ax.transData, edgecolors="k",
                                            linewidths=0.15)
            ax.add_collection(disks[name])
        # top view: the cross-section and the partition planes
        top.set(xlim=(0, lx / MM), ylim=(0, ly / MM), aspect="equal", xlabel="x [mm]",
                ylabel="y [mm]", title="top")
        drawing.legend(fig, loc="lower left", ncol=len(drawing.labels or ()), title="species",
                       bbox_to_anchor=(0.05, 0.01))
        pistons = []
        if not box:
            for wall in outline(cell.kernel_array()):
                if wall.partition:     # edge-on: a line; face-on (side view): a shaded band
                    c = wall.corners / MM
                    top.plot(c[:, 0], c[:, 1], color="k", lw=1)
                    side.fill(c[:, 0], c[:, 2], color="0.85", zorder=0, lw=0)
                    side.plot(c[:, 0], c[:, 2], color="k", lw=1.2 if np.ptp(c[:, 0]) == 0 else 0)
            pistons = [side.axhline(0.0, color="0.3", lw=3), side.axhline(0.0, color="0.3", lw=3)]
        side.set(xlim=(0, lx / MM), ylim=(z_lo / MM, z_hi / MM), aspect="equal",
                 xlabel="x [mm]", ylabel="z [mm]", title="side (along y)")
        # fillings: the whole time axis, lines grown frame by frame
        x = run.times / period if period else run.times
        lines = [fill.plot([], [], lw=1.2, color=colours[c], label=f"n{c + 1}")[0]
                 for c in range(K)]
        now = fill.axvline(x[0], color="0.6", lw=0.8, ls=":")
        span = max(float(x[-1] - x[0]), 1e-12)
        fill.set(xlim=(x[0], x[0] + span), ylim=(0, 1.05 * max(int(run.fillings.max()), 1)),
                 xlabel="t / T" if period else "t [s]", ylabel="grains in compartment",
                 title="fillings")
        fill.legend(loc="upper left", fontsize="small", ncol=2)
        heading = fig.suptitle("")
        mixed = f" ({', '.join(drawing.labels)})" if drawing.by_species else ""

        writer = PillowWriter(fps=fps)
        out.parent.mkdir(parents=True, exist_ok=True)
        if progress is None:
            progress = sys.stderr.isatty()
        with writer.saving(fig, str(out), dpi):
            for i in tqdm(idx, unit="frame", disable=not progress, desc=out.name):
                pos, t = snaps.position[i], float(snaps.time[i])
                comp = cell.compartment_of(pos)
                face = colours[comp] if not drawing.by_species else drawing.colours[drawing.species]
                for name, cols in (("top", [0, 1]), ("side", [0, 2])):
                    disks[name].set_offsets(pos[:, cols] / MM)
                    disks[name].set_facecolors(face)
                if pistons:
                    bottom, upper = cell.piston_positions(t)
                    pistons[0].set_ydata([float(bottom) / MM] * 2)
                    pistons[1].set_ydata([float(upper) / MM] * 2)
                row = int(np.clip(np.searchsorted(run.times, t + 1e-12 * max(abs(t), 1.0)),
                                  1, len(run.times)))
                for c in range(K):
                    lines[c].set_data(x[:row], run.fillings[:row, c])
                tx = t / period if period else t
                now.set_xdata([tx, tx])
                when = f"t = {tx:g} T" if period else f"t = {tx:g} s"
                heading.set_text(title if title is not None else
                                 f"N = {rf.grains.n_grains}{mixed}: {when}   fillings "
                                 f"{np.bincount(comp, minlength=K).tolist()}")
                writer.grab_frame()
        plt.close(fig)
    return out
