"""Pictures of runs and of the cell: fillings against time (of each species of a mixture too),
top views of the compartments (the paper's Fig. 3), a 3D snapshot and a front view, coloured
by compartment, or by species for a :class:`~edmd.Mixture` of several. Paper units (mm,
periods).

The pictures of grains take them as ``radius``: one radius [m], a radius per grain [m], or
the :class:`~edmd.Grains` or :class:`~edmd.Mixture` drawn (each grain to scale with its own
radius, coloured by species when there are several, with a legend naming each species'
count and radius).

matplotlib is imported when a function is called, not with the module.
"""
from __future__ import annotations

import math

import numpy as np

from .params import ParameterError
from .surfaces import outline
from .units import MM


def compartment_colours(n_compartments: int) -> list:
    """One colour per compartment (matplotlib's tab10/tab20 cycle)."""
    import matplotlib
    cmap = matplotlib.colormaps["tab10" if n_compartments <= 10 else "tab20"]
    return [cmap(c % cmap.N) for c in range(n_compartments)]


def species_colours(n_species: int) -> list:
    """One colour per species of a mixture (matplotlib's Dark2 cycle: apart from the
    compartments' colours)."""
    import matplotlib
    cmap = matplotlib.colormaps["Dark2"]
    return [cmap(s % cmap.N) for s in range(n_species)]


def species_labels(mixture) -> list:
    """One legend label per species: its count and radius [mm] ("2000 x R 0.5 mm")."""
    return [f"{g.n_grains} x R {g.radius / MM:g} mm" for g in mixture.species]


class _Drawing:
    """How the grains of a picture are drawn: a radius [m] and a species per grain, and the
    species' colours and labels (``species`` None: coloured by compartment)."""

    def __init__(self, grains, n_grains: int):
        from .params import Grains, Mixture
        self.species = self.colours = self.labels = None
        if isinstance(grains, Mixture):
            self.radii = grains.per_grain("radius")
            if grains.n_species > 1:
                self.species = grains.species_index
                self.colours = np.array(species_colours(grains.n_species))
                self.labels = species_labels(grains)
        elif isinstance(grains, Grains):
            self.radii = np.full(n_grains, grains.radius)
        else:
            radii = np.asarray(grains, dtype=float)
            self.radii = np.full(n_grains, float(radii)) if radii.ndim == 0 else radii
        if self.radii.shape != (n_grains,):
            raise ParameterError(f"radius: {self.radii.shape[0]} radii (or grains) for "
                                 f"{n_grains} positions: it must be one radius [m], one per "
                                 "grain, or the edmd.Grains / edmd.Mixture of the positions")

    @property
    def by_species(self) -> bool:
        return self.species is not None

    def faces(self, pick, compartment_colour):
        """Face colours of the grains ``pick`` (one colour, or one per grain by species)."""
        if self.species is None:
            return [compartment_colour]
        return self.colours[self.species[pick]]

    def legend(self, where, **kwargs):
        """A legend of the species on an Axes or a Figure (none for one species)."""
        if self.species is None:
            return None
        from matplotlib.patches import Patch
        handles = [Patch(facecolor=c, edgecolor="k", lw=0.3, label=label)
                   for c, label in zip(self.colours, self.labels)]
        return where.legend(handles=handles, fontsize="small", **kwargs)


def fillings(runs, ax=None, *, labels=None, reference: bool = True):
    """Fillings n_i against t / T of one or several runs; returns the Axes.

    Colours are compartments; several runs are told apart by their line style (and
    ``labels``, default "run 1", "run 2", ... or the runs' seeds). With ``reference`` a dotted
    line marks N / K, the filling of a homogeneous state.
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    runs = [runs] if hasattr(runs, "fillings") else list(runs)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    colours = compartment_colours(runs[0].n_compartments)
    styles = ("-", "--", ":", "-.")
    if labels is None:
        seeds = [run.metadata.get("seed") for run in runs]
        labels = ([f"seed {s}" for s in seeds] if None not in seeds and len(set(seeds)) == len(runs)
                  else [f"run {r + 1}" for r in range(len(runs))])
    for r, run in enumerate(runs):
        period = run.metadata.get("period")
        x = run.times / period if period else run.times
        for c in range(run.n_compartments):
            ax.plot(x, run.fillings[:, c], lw=1, color=colours[c], ls=styles[r % len(styles)],
                    label=f"n{c + 1}" if r == 0 else None)
    if reference:
        level = runs[0].n_grains / runs[0].n_compartments
        ax.axhline(level, color="0.5", lw=0.8, ls=":", label=f"N/K = {level:g}")
    handles, _ = ax.get_legend_handles_labels()
    if len(runs) > 1:
        handles += [Line2D([], [], color="k", lw=1, ls=styles[r % len(styles)], label=labels[r])
                    for r in range(len(runs))]
    ax.set_xlabel("t / T" if runs[0].metadata.get("period") else "t [s]")
    ax.set_ylabel("grains in compartment")
    ax.legend(handles=handles, loc="best", fontsize="small", ncol=2)
    return ax


def species_fillings(run, ax=None, *, share: bool = True, reference: bool = True):
    """Fillings of each species of a mixture per compartment against t / T; returns the Axes.

    Colours are compartments, line styles species (the legend names each species' count and
    radius when the run's metadata records them). With ``share`` (default) each species'
    fillings are divided by its number of grains, so that species of different counts share
    one scale, and the dotted line marks 1 / K, a homogeneous state; else they are counts and
    the dotted lines mark each species' N_s / K.
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    sf = np.asarray(run.species_fillings)
    K, ns = sf.shape[1], sf.shape[2]
    counts = sf[0].sum(axis=0)
    colours = compartment_colours(K)
    styles = ("-", "--", ":", "-.")
    period = run.metadata.get("period")
    x = run.times / period if period else run.times
    y = sf / np.maximum(counts, 1) if share else sf
    for s in range(ns):
        for c in range(K):
            ax.plot(x, y[:, c, s], lw=1, color=colours[c], ls=styles[s % len(styles)],
                    label=f"n{c + 1}" if s == 0 else None)
    if reference:
        for level in ([1.0 / K] if share else sorted(set((counts / K).tolist()))):
            ax.axhline(level, color="0.5", lw=0.6, ls=(0, (1, 3)))
    handles, _ = ax.get_legend_handles_labels()
    names = _species_names(run.metadata, counts)
    handles += [Line2D([], [], color="k", lw=1, ls=styles[s % len(styles)], label=names[s])
                for s in range(ns)]
    ax.set_xlabel("t / T" if period else "t [s]")
    ax.set_ylabel("share of the species in compartment" if share else "grains in compartment")
    ax.legend(handles=handles, loc="best", fontsize="small", ncol=2)
    return ax


def _species_names(metadata: dict, counts) -> list:
    """Legend labels of the species of a run: count and radius [mm] from its metadata
    (``grains.<s>.radius``), else "species s: count"."""
    names = []
    for s, n in enumerate(counts):
        radius = metadata.get(f"grains.{s}.radius")
        if radius is None and len(counts) == 1:
            radius = metadata.get("grains.radius")
        names.append(f"species {s + 1}: {int(n)} x R {radius / MM:g} mm" if radius is not None
                     else f"species {s + 1}: {int(n)}")
    return names


def frame(rf, index: int = -1):
    """Positions (n, 3) [m] of snapshot ``index`` of a run file (the checkpoint state when it
    has no snapshot) and a label with the time in periods."""
    period = getattr(rf.container, "period", None)
    s = rf.snapshots
    if len(s):
        if not -len(s) <= index < len(s):
            raise ParameterError(f"frame={index} is out of range: the file holds {len(s)} "
                                 f"snapshots (frame in [{-len(s)}, {len(s) - 1}])")
        pos, t = s.position[index], float(s.time[index])
    else:
        pos, t = rf.positions_at_checkpoint(), rf.checkpoint.time
    label = f"t = {t / period:g} T" if period else f"t = {t:g} s"
    return pos, label


def _disks(ax, xy, radii, faces):
    """Disks of radii [m] (one per grain) at ``xy`` [m], with face colours ``faces``."""
    from matplotlib.collections import EllipseCollection
    d = 2 * np.asarray(radii) / MM
    ax.add_collection(EllipseCollection(d, d, 0.0, units="xy", offsets=xy / MM,
                                        offset_transform=ax.transData, facecolors=faces,
                                        edgecolors="k", linewidths=0.2))


def topview(positions, container, radius, fig=None, title=None):
    """Top view (x, y) of each compartment, the paper's Fig. 3: one panel per compartment in
    the cell's layout, grains drawn to scale [mm] and coloured by compartment (by species, with
    a legend and the counts of each species in the panels' titles, for a mixture of several).

    Parameters
    ----------
    positions : (n, 3) array [m]
    container
        The container.
    radius : float [m], (n,) array [m], edmd.Grains or edmd.Mixture
        The grains' radius, their radii, or the grains themselves.

    Returns the (m, k) array of Axes (row 0 at the top, i.e. the largest y).
    """
    import matplotlib.pyplot as plt
    positions = np.asarray(positions)
    drawing = _Drawing(radius, len(positions))
    k, m = panel_layout(container)
    K = container.n_compartments
    if fig is None:   # constrained: titles never run into the ticks of the row above
        fig = plt.figure(figsize=(2.6 * k, 2.6 * m + 0.3 + 0.3 * drawing.by_species),
                         layout="constrained")
    axes = np.array(fig.subplots(m, k, squeeze=False))
    comp = container.compartment_of(positions)
    colours = compartment_colours(K)
    (lx, ly), slabs = container.extent, _slabs(container)
    for c, (lo, hi) in enumerate(container.compartment_boxes):
        ax = axes[m - 1 - c // k, c % k]
        for slab in slabs:                    # the partitions' footprints
            ax.add_patch(plt.Rectangle((slab.lo[0] / MM, slab.lo[1] / MM),
                                       (slab.hi[0] - slab.lo[0]) / MM,
                                       (slab.hi[1] - slab.lo[1]) / MM, color="0.8", lw=0.5))
        pick = np.flatnonzero(comp == c)
        _disks(ax, positions[pick, :2], drawing.radii[pick], drawing.faces(pick, colours[c]))
        ax.set_xlim(max(lo[0], 0.0) / MM, min(hi[0], lx) / MM)
        ax.set_ylim(max(lo[1], 0.0) / MM, min(hi[1], ly) / MM)
        ax.set_aspect("equal")
        heading = f"compartment {c + 1}: {len(pick)}"
        if drawing.by_species:
            each = np.bincount(drawing.species[pick], minlength=len(drawing.labels))
            heading += f" ({' + '.join(str(x) for x in each)})"
        ax.set_title(heading, fontsize="small")
        ax.tick_params(labelsize="x-small")
    for ax in axes[-1]:
        ax.set_xlabel("x [mm]", fontsize="small")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [mm]", fontsize="small")
    drawing.legend(fig, loc="outside lower center", ncol=min(len(drawing.labels or ()), 4),
                   title="species")
    if title:
        fig.suptitle(title)
    return axes


def panel_layout(container) -> tuple[int, int]:
    """Columns and rows of the top views: a preset's k x m lattice, else a near-square grid of
    the compartments in order (compartment c in column c % k, row c // k from the bottom)."""
    lattice = getattr(container, "compartments", None)
    if isinstance(lattice, tuple) and len(lattice) == 2 and all(isinstance(x, int) for x in lattice):
        return lattice
    K = container.n_compartments
    k = math.ceil(math.sqrt(K))
    return k, math.ceil(K / k)


def _slabs(container) -> tuple:
    """The slabs of a container (of the Container a preset builds); none in a periodic box."""
    if hasattr(container, "slabs"):
        return container.slabs
    return container.container().slabs if hasattr(container, "container") else ()


def _cell_edges(container):
    """Closed outlines [mm] of the container's surfaces (:func:`edmd.surfaces.outline`): the
    walls and pistons, then the partitions."""
    surfaces = outline(container.kernel_array())
    return ([s.corners / MM for s in surfaces if not s.partition],
            [s.corners / MM for s in surfaces if s.partition])


def snapshot3d(positions, container, ax=None, title=None, *, grains=None, legend=True):
    """3D picture of the grains [mm] coloured by compartment, with the cell's outline (pistons
    at their mean positions) and partition walls; returns the 3D Axes.

    With ``grains`` (an :class:`~edmd.Mixture`, or radii [m]) the markers' areas follow the
    grains' radii (the smallest at the size of one radius), and a mixture of several species
    is coloured by species, with a legend (unless not ``legend``)."""
    import matplotlib.pyplot as plt
    positions = np.asarray(positions)
    if ax is None:
        ax = plt.figure(figsize=(5, 6)).add_subplot(projection="3d")
    comp = container.compartment_of(positions)
    colours = compartment_colours(container.n_compartments)
    p = positions / MM
    size = 4.0
    faces = [colours[c] for c in comp]
    if grains is not None:
        drawing = _Drawing(grains, len(positions))
        size = 4.0 * (drawing.radii / drawing.radii.min()) ** 2
        if drawing.by_species:
            faces = drawing.colours[drawing.species]
            if legend:
                drawing.legend(ax, loc="upper left", title="species")
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=faces, s=size, depthshade=True)
    box, partitions = _cell_edges(container)
    for seg in box:
        ax.plot(*seg.T, color="0.3", lw=0.8)
    for seg in partitions:
        ax.plot(*seg.T, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    lo, hi = _bounds(box)
    ax.set_box_aspect(hi - lo)
    _thin_ticks(ax, hi - lo)
    if title:
        ax.set_title(title)
    return ax


def _bounds(box):
    """Lower and upper corners [mm] of the container's outline."""
    return (np.min([s.min(axis=0) for s in box], axis=0),
            np.max([s.max(axis=0) for s in box], axis=0))


def _thin_ticks(ax, extent):
    """As many ticks along each 3D axis as its length allows (at most 6, at least 2), so that a
    tall box's short axes keep readable labels."""
    from matplotlib.ticker import MaxNLocator
    longest = float(np.max(extent))
    for axis, length in zip((ax.xaxis, ax.yaxis, ax.zaxis), extent):
        axis.set_major_locator(MaxNLocator(nbins=max(2, round(6 * length / longest))))
    for axis in "xyz":
        ax.tick_params(axis=axis, labelsize="small")
    ax.zaxis.labelpad = 18                            # clear of the z ticks' labels


def sideview(positions, container, radius, ax=None, title=None, *, legend=True):
    """Front view (x, z) of the container, grains drawn to scale [mm] and coloured by
    compartment (by species for a mixture of several, with a legend), with its walls and the
    partitions seen edge-on (dashed); returns the Axes. ``radius`` as in :func:`topview`;
    ``legend=False`` leaves the species' legend out.

    The view of a box shaken under gravity: the grains' heights above the floor and the
    partitions between the compartments.
    """
    import matplotlib.pyplot as plt
    positions = np.asarray(positions)
    drawing = _Drawing(radius, len(positions))
    box, partitions = _cell_edges(container)
    lo, hi = _bounds(box)
    if ax is None:
        width = 4.0
        ax = plt.figure(figsize=(width, min(10.0, width * (hi[2] - lo[2]) / (hi[0] - lo[0])) + 0.6),
                        layout="constrained").add_subplot()
    comp = container.compartment_of(positions)
    colours = compartment_colours(container.n_compartments)
    order = np.argsort(positions[:, 1])[::-1]          # the nearest grains (small y) on top
    for c in range(container.n_compartments):
        pick = order[comp[order] == c]
        if len(pick):
            _disks(ax, positions[pick][:, [0, 2]], drawing.radii[pick],
                   drawing.faces(pick, colours[c]))
    ax.add_patch(plt.Rectangle((lo[0], lo[2]), hi[0] - lo[0], hi[2] - lo[2], fill=False,
                               color="0.3", lw=1))
    for seg in partitions:
        if np.ptp(seg[:, 0]) == 0:                    # a plane x = const: a line in this view
            ax.plot(seg[:, 0], seg[:, 2], color="0.4", lw=1, ls="--")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[2], hi[2])
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    if legend:
        drawing.legend(ax, loc="upper right", title="species")
    if title:
        ax.set_title(title, fontsize="small")
    return ax


def cell_picture(positions, container, radius, title=None):
    """The cell at one instant, coloured by compartment (by species for a mixture of several);
    returns the Figure. ``radius`` as in :func:`topview`.

    A 3D snapshot beside the top views per compartment; for a container at least twice as
    tall as it is wide (a box shaken under gravity), a front view (x, z) to scale
    (:func:`sideview`) takes the 3D snapshot's place, so that nothing is squashed.
    """
    import matplotlib.pyplot as plt
    box, _ = _cell_edges(container)
    lo, hi = _bounds(box)
    size = hi - lo
    if size[2] >= 2 * max(size[0], size[1]):
        k, m = panel_layout(container)
        height = 7.0
        side = (height - 0.9) * size[0] / size[2] + 1.0        # the front view's axes to scale
        panel = min(2.6, 8.0 / k, (height - 0.8) / m)          # a top view's square [in]
        fig = plt.figure(figsize=(side + panel * k + 0.6, height), layout="constrained")
        left, right = fig.subfigures(1, 2, width_ratios=(side, panel * k + 0.6))
        sideview(positions, container, radius, ax=left.add_subplot(), title="front view",
                 legend=False)                          # the legend: under the top views
        top, _ = right.subfigures(2, 1, height_ratios=(panel * m + 0.6, height - panel * m - 0.6))
        topview(positions, container, radius, fig=top)
    else:
        fig = plt.figure(figsize=(11, 5.5), layout="constrained")
        left, right = fig.subfigures(1, 2, width_ratios=(1, 1.2))
        drawn = radius if _Drawing(radius, len(positions)).by_species else None
        snapshot3d(positions, container, ax=left.add_subplot(projection="3d"), grains=drawn,
                   legend=False)                        # the legend: under the top views
        topview(positions, container, radius, fig=right)
    if title:
        fig.suptitle(title)
    return fig
