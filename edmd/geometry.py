"""The containers, built from parts: a box with side walls, two z faces (pistons in phase
opposition or with a lag, or a floor and a lid at rest), solid slabs (partitions of any
thickness and material), the
field (gravity, the shaking of a box moving as a whole) and named compartments. The SpaceGrains
cell and a box shaken under gravity are presets that build a :class:`Container`; a periodic box
is the validation container.

One definition of the geometry, shared by both engines, the sampling and the pictures. Each
container packs itself into a float64 array (``kernel_array``, :mod:`edmd.layout`) that the
numba kernels read through :mod:`edmd.layout`'s accessors.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import layout as lay
from .params import Grains, _require, mixture_of
from .units import MM

#: Largest field strength |g| accepted [m/s^2] (about 100 Earth gravities): a grain's path in
#: a field is searched by conservative steps that shorten as |g| grows (one period of 100 grains
#: in the paper's cell: 6e4 events/s at 1e3 m/s^2, 1.5e4 events/s and 26 s at 1e4, against 2e5
#: events/s at 9.81).
MAX_GRAVITY = 1000.0

#: Largest packing fraction accepted for the start, at the smallest volume of a cell
#: (random sequential addition jams near 0.38).
MAX_START_PACKING = 0.30


def _check_packing(grains, volume: float, where: str) -> None:
    """The start must fit ``grains`` (Grains or Mixture) in ``volume`` [m^3] at a packing
    fraction of at most :data:`MAX_START_PACKING`."""
    if isinstance(grains, Grains):
        n_max = int(MAX_START_PACKING * volume / grains.volume)
        _require("n_grains", grains.n_grains, grains.n_grains <= n_max,
                 f"<= {n_max} for {where} (packing fraction {MAX_START_PACKING})")
        return
    phi = grains.volume / volume
    _require("n_grains", grains.counts, phi <= MAX_START_PACKING,
             f"at most a packing fraction {MAX_START_PACKING} for {where} (these species fill "
             f"{phi:.3g})")


def _largest(grains) -> Grains:
    """The species of largest radius of ``grains`` (Grains or Mixture): the one every
    clearance of a container must pass."""
    return max(mixture_of(grains).species, key=lambda g: g.radius)


def _triple(name, value, allowed="three finite numbers [m]") -> tuple[float, float, float]:
    """``value`` as three finite floats, or a ParameterError naming ``name``."""
    try:
        v = tuple(float(c) for c in value)
    except (TypeError, ValueError):
        v = ()
    _require(name, value, len(v) == 3 and all(math.isfinite(c) for c in v), allowed)
    return v


@dataclass(frozen=True, slots=True)
class Slab:
    """A solid axis-aligned box in a container: a partition of any thickness (zero along its
    normal for a wall of no thickness), a block, a pillar. Grains meet its faces, edges and
    corners.

    Parameters
    ----------
    lo, hi : (float, float, float) [m]
        Its lowest and highest corners (``lo <= hi`` on every axis).
    restitution, friction : float or None
        Its material: the normal restitution and the friction coefficient of every grain's
        collision with it, in every engine (None: each grain's wall restitution and friction,
        as at the side walls and pistons). The tangential restitution stays the grains'.

    Examples
    --------
    >>> Slab((14e-3, 0, -15e-3), (16e-3, 30e-3, 15e-3)).thickness
    (0.002, 0.03, 0.03)
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    restitution: float | None = None
    friction: float | None = None

    def __post_init__(self):
        lo, hi = _triple("lo", self.lo), _triple("hi", self.hi)
        _require("hi", self.hi, all(a <= b for a, b in zip(lo, hi)), f">= lo = {lo} on every axis [m]")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        _require_material(self.restitution, self.friction)

    @property
    def thickness(self) -> tuple[float, float, float]:
        """Extents along x, y and z [m]."""
        return tuple(b - a for a, b in zip(self.lo, self.hi))

    @property
    def volume(self) -> float:
        """Volume [m^3]."""
        return math.prod(self.thickness)


@dataclass(frozen=True, slots=True)
class Pistons:
    """Two pistons driving the z faces of a container, ``z_bottom = -distance/2 + A sin(2 pi f
    t)``, ``z_top = distance/2 - A sin(2 pi f t - phase)`` (z measured from their mid-plane);
    they are infinitely massive.

    Parameters
    ----------
    amplitude : float [m]
        A, in [0, distance/2) (0: at rest).
    frequency : float [Hz]
        f > 0.
    distance : float [m]
        Mean distance L between them.
    phase : float [rad]
        Lag of the top piston behind the bottom one's mirror, in [0, pi]: 0 in phase opposition
        (the paper's cell, which breathes between L - 2A and L + 2A), pi moving together (the
        cell carried up and down as a whole, its length L). With a lag the top piston starts
        a period outside its mean position, never inside it, so a start between the mean
        positions is always clear of it.
    """

    amplitude: float
    frequency: float
    distance: float
    phase: float = 0.0

    def __post_init__(self):
        L = self.distance
        _require("distance", L, math.isfinite(L) and L > 0, "> 0 [m]")
        _require("amplitude", self.amplitude, 0 <= self.amplitude < L / 2,
                 f"in [0, distance/2) = [0, {L / 2:g}) [m]")
        _require("frequency", self.frequency, math.isfinite(self.frequency) and self.frequency > 0,
                 "> 0 [Hz]")
        _require_phase("phase", self.phase)

    @property
    def reach(self) -> float:
        """Largest |z| a piston reaches, L/2 + A [m]."""
        return self.distance / 2 + self.amplitude


@dataclass(frozen=True, slots=True)
class Container:
    """A container built from parts: the box's side walls, its z faces, slabs and the field.

    x runs from 0 to ``size[0]``, y from 0 to ``size[1]``. The z faces are the floor (z = 0)
    and the lid (z = ``size[2]``) at rest, or, with ``pistons``, two pistons (in phase
    opposition, or the top one lagging: :class:`Pistons`) and z is measured from their
    mid-plane (the box then spans ``|z| <= size[2]/2``, which must hold the pistons' travel).

    Parameters
    ----------
    size : (float, float, float) [m]
        Width, depth and height of the box.
    slabs : sequence of Slab
        Solid boxes inside it (partitions), apart from one another (they may touch).
    pistons : Pistons or None
        The drive of the z faces (None: a floor and a lid at rest).
    shaking : (float, float) or None
        (amplitude [m], frequency [Hz]) of a box shaken as a whole along z: in its frame every
        grain feels ``A omega^2 sin(omega t)`` along z besides gravity. With pistons it must
        share their frequency.
    gravity : (float, float, float) [m/s^2]
        The constant field on every grain.
    compartments : sequence of (lo, hi) or None
        Boxes (corners in m) naming the compartments whose fillings and transitions a run
        samples; a grain belongs to the first box that holds it, or to the nearest. None: one
        compartment, the whole box.
    drive_stop : float [s]
        Time from which the pistons rest at their mean positions (``inf``: never).

    Examples
    --------
    >>> box = Container((30e-3, 30e-3, 60e-3), pistons=Pistons(5e-3, 10.0, 50e-3),
    ...                 slabs=[Slab((14e-3, 0, -15e-3), (16e-3, 30e-3, 15e-3))],
    ...                 compartments=[((0, 0, -30e-3), (15e-3, 30e-3, 30e-3)),
    ...                               ((15e-3, 0, -30e-3), (30e-3, 30e-3, 30e-3))])
    >>> box.n_compartments, box.period
    (2, 0.1)
    """

    size: tuple[float, float, float]
    _: dataclasses.KW_ONLY
    slabs: tuple = ()
    pistons: Pistons | None = None
    shaking: tuple[float, float] | None = None
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    compartments: tuple | None = None
    drive_stop: float = math.inf

    def __post_init__(self):
        size = _triple("size", self.size, "three finite numbers > 0 [m]")
        _require("size", self.size, min(size) > 0, "three finite numbers > 0 [m]")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "gravity", _field_vector(self.gravity))
        if self.pistons is not None:
            _require("pistons", self.pistons, isinstance(self.pistons, Pistons), "an edmd.Pistons or None")
            _require("size", self.size, 2 * self.pistons.reach <= size[2] * (1 + 1e-12),
                     f"of a height >= the pistons' travel distance + 2 amplitude = "
                     f"{2 * self.pistons.reach:g} m")
        if self.shaking is not None:
            try:
                a, f = (float(x) for x in self.shaking)
            except (TypeError, ValueError):
                a, f = math.nan, math.nan
            _require("shaking", self.shaking, math.isfinite(a) and a >= 0 and math.isfinite(f) and f > 0,
                     "(amplitude >= 0 [m], frequency > 0 [Hz]) or None")
            if self.pistons is not None:
                _require("shaking", self.shaking, f == self.pistons.frequency,
                         f"at the pistons' frequency {self.pistons.frequency:g} Hz (one drive)")
            object.__setattr__(self, "shaking", (a, f))
        slabs = tuple(self.slabs)
        for k, slab in enumerate(slabs):
            _require(f"slabs[{k}]", slab, isinstance(slab, Slab), "an edmd.Slab")
            lo, hi = self._inner()
            _require(f"slabs[{k}]", slab, all(a <= b for a, b in zip(lo, slab.lo))
                     and all(b <= a for a, b in zip(hi, slab.hi)),
                     f"inside the box, between {lo} and {hi} [m] (clear of the pistons' travel)")
        object.__setattr__(self, "slabs", slabs)
        if self.compartments is not None:
            boxes = []
            for k, box in enumerate(self.compartments):
                try:
                    lo, hi = box
                    lo, hi = _triple("lo", lo), _triple("hi", hi)
                except (TypeError, ValueError):
                    lo = hi = None
                _require(f"compartments[{k}]", box, lo is not None and all(a < b for a, b in zip(lo, hi)),
                         "a pair (lo, hi) of corners [m] with lo < hi")
                boxes.append((lo, hi))
            _require("compartments", self.compartments, len(boxes) >= 1, "at least one box, or None")
            object.__setattr__(self, "compartments", tuple(boxes))
        _require("drive_stop", self.drive_stop, self.drive_stop >= 0, ">= 0 [s] (inf: never)")
        if self.pistons is not None:
            _require_stop_with_phase(self.drive_stop, self.pistons.phase)

    def _inner(self):
        """Corners [m] of the space grains can reach (the pistons at their innermost)."""
        lx, ly, h = self.size
        if self.pistons is None:
            return (0.0, 0.0, 0.0), (lx, ly, h)
        inner = self.pistons.distance / 2 - self.pistons.amplitude
        return (0.0, 0.0, -inner), (lx, ly, inner)

    # -- what every container derives ------------------------------------------------------------
    @property
    def frequency(self) -> float | None:
        """The drive's frequency [Hz] (pistons or shaking), None without a drive."""
        if self.pistons is not None:
            return self.pistons.frequency
        return None if self.shaking is None else self.shaking[1]

    @property
    def period(self) -> float | None:
        """Drive period T = 1/f [s] (None without a drive)."""
        return None if self.frequency is None else 1.0 / self.frequency

    @property
    def angular_frequency(self) -> float:
        """omega = 2 pi f [rad/s] (0 without a drive)."""
        return 0.0 if self.frequency is None else 2.0 * math.pi * self.frequency

    @property
    def extent(self) -> tuple[float, float]:
        """Cross-section (x, y) extents [m]."""
        return self.size[0], self.size[1]

    @property
    def z_range(self) -> tuple[float, float]:
        """Largest extent along z [m] (reached by the pistons)."""
        if self.pistons is None:
            return (0.0, self.size[2])
        return (-self.pistons.reach, self.pistons.reach)

    @property
    def n_compartments(self) -> int:
        """Number K of compartments."""
        return 1 if self.compartments is None else len(self.compartments)

    @property
    def compartment_boxes(self) -> tuple:
        """The compartments as (lo, hi) corners [m] (the whole box when there is one)."""
        if self.compartments is not None:
            return self.compartments
        (lx, ly), (z0, z1) = self.extent, self.z_range
        return (((0.0, 0.0, z0), (lx, ly, z1)),)

    @property
    def drive_speed(self) -> float:
        """Largest speed of the drive, A omega [m/s] (pistons or shaking)."""
        a = self.pistons.amplitude if self.pistons is not None else (self.shaking or (0.0, 0.0))[0]
        return a * self.angular_frequency

    @property
    def velocity_scale(self) -> float:
        """Scale of the initial random velocities [m/s]: the drive's speed, else the speed of
        a fall from a tenth of the height, at least 0.1 m/s."""
        fall = math.sqrt(0.2 * math.hypot(*self.gravity) * self.size[2])
        return self.drive_speed if self.drive_speed > 0 else max(fall, 0.1)

    @property
    def impact_speed(self) -> float:
        """Largest expected impact speed [m/s] (sets the soft stiffness and the TC time): twice
        the drive's speed or the speed of a fall through the whole height, whichever is larger."""
        fall = math.sqrt(2.0 * math.hypot(*self.gravity) * self.size[2])
        return max(2.0 * self.drive_speed, fall, 0.2)

    @property
    def max_volume(self) -> float:
        """Largest free volume [m^3] (the pistons at their outermost; slabs excluded)."""
        (lx, ly), (z0, z1) = self.extent, self.z_range
        return lx * ly * (z1 - z0) - sum(s.volume for s in self.slabs)

    @property
    def min_volume(self) -> float:
        """Smallest free volume [m^3] (the pistons at their innermost; slabs excluded)."""
        lo, hi = self._inner()
        return math.prod(b - a for a, b in zip(lo, hi)) - sum(s.volume for s in self.slabs)

    def piston_positions(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Bottom and top z faces [m] at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        if self.pistons is None:
            return np.zeros_like(t), np.full_like(t, self.size[2])
        p = self.pistons
        phase = self.angular_frequency * np.mod(t, 1 / p.frequency)
        moving = t < self.drive_stop
        return (-p.distance / 2 + p.amplitude * np.where(moving, np.sin(phase), 0.0),
                p.distance / 2 - p.amplitude * np.where(moving, np.sin(phase - p.phase), 0.0))

    def compartment_of(self, positions: np.ndarray) -> np.ndarray:
        """0-based compartment of each position (n, 3) [m]: the first box that holds it
        (half-open, [lo, hi)), else the nearest."""
        p = np.asarray(positions, dtype=float).reshape(-1, 3)
        boxes = self.compartment_boxes
        if len(boxes) == 1:
            return np.zeros(len(p), dtype=np.int64)
        lo = np.array([b[0] for b in boxes])
        hi = np.array([b[1] for b in boxes])
        inside = ((p[:, None, :] >= lo) & (p[:, None, :] < hi)).all(axis=2)
        gap = np.maximum(np.maximum(lo - p[:, None, :], p[:, None, :] - hi), 0.0)
        nearest = np.argmin((gap**2).sum(axis=2), axis=1)
        return np.where(inside.any(axis=1), np.argmax(inside, axis=1), nearest).astype(np.int64)

    def check_grains(self, grains) -> None:
        """Raise ``ValueError`` if ``grains`` (Grains or Mixture) cannot live in this container."""
        mix, grains = grains, _largest(grains)
        lo, hi = self._inner()
        room = min(b - a for a, b in zip(lo, hi))
        _require("radius", grains.radius, room > 2 * grains.diameter,
                 f"< {room / 4:g} m (the box must be wider than two grains)")
        _check_packing(mix, self.min_volume, "this container (at its smallest free volume)")

    def summary(self) -> str:
        """One line of what the container is, in paper units."""
        lx, ly, h = (x / MM for x in self.size)
        parts = [f"container: {lx:g} x {ly:g} x {h:g} mm"]
        if self.pistons is not None:
            p = self.pistons
            parts.append(f"pistons L = {p.distance / MM:g} mm, A = {p.amplitude / MM:g} mm, "
                         f"f = {p.frequency:g} Hz")
        if self.shaking is not None:
            parts.append(f"shaken at {self.shaking[0] / MM:g} mm, {self.shaking[1]:g} Hz")
        if any(self.gravity):
            parts.append("gravity ({:g}, {:g}, {:g}) m/s^2".format(*self.gravity))
        for s in self.slabs:
            parts.append("slab {}..{} mm".format(tuple(round(x / MM, 6) for x in s.lo),
                                                 tuple(round(x / MM, 6) for x in s.hi)))
        parts.append(f"{self.n_compartments} compartment(s)")
        return ", ".join(parts)

    def kernel_array(self) -> np.ndarray:
        """The float64 array the kernels read (:mod:`edmd.layout`)."""
        lx, ly, h = self.size
        walls = ([0.0, lx], [0.0, ly], [0.0, h] if self.pistons is None else [])
        packed = []
        for s in self.slabs:
            lo, hi = np.array(s.lo), np.array(s.hi)
            others = [(o.lo, o.hi) for o in self.slabs if o is not s]
            faces, edges = lay.slab_masks(lo, hi, walls, others)
            packed.append(((lo + hi) / 2, (hi - lo) / 2, faces, edges, s.restitution, s.friction))
        pistons = self.pistons
        return lay.pack(size=(lx, ly), piston_distance=h if pistons is None else pistons.distance,
                        z_mid=h / 2 if pistons is None else 0.0, z_range=self.z_range,
                        amplitude=0.0 if pistons is None else pistons.amplitude,
                        frequency=self.frequency, drive_stop=self.drive_stop, gravity=self.gravity,
                        shaking=0.0 if self.shaking is None else self.shaking[0], slabs=packed,
                        piston_phase=0.0 if pistons is None else pistons.phase)

    # -- files --------------------------------------------------------------------------------
    def to_attrs(self) -> dict:
        """Its fields as plain numbers (a run file's attributes)."""
        return {"size": self.size, "slabs": [x for s in self.slabs for x in (*s.lo, *s.hi)],
                "slab_materials": [math.nan if x is None else x for s in self.slabs
                                   for x in (s.restitution, s.friction)],
                "pistons": None if self.pistons is None else
                (self.pistons.amplitude, self.pistons.frequency, self.pistons.distance,
                 self.pistons.phase),
                "shaking": self.shaking, "gravity": self.gravity,
                "compartments": None if self.compartments is None else
                [x for lo, hi in self.compartments for x in (*lo, *hi)],
                "drive_stop": self.drive_stop}

    @classmethod
    def from_attrs(cls, values: dict) -> "Container":
        """The container of :meth:`to_attrs`."""
        def sixes(flat):
            flat = list(flat or ())
            return [(tuple(flat[k:k + 3]), tuple(flat[k + 3:k + 6])) for k in range(0, len(flat), 6)]
        pistons = values.get("pistons")
        boxes = sixes(values.get("slabs"))
        m = [None if math.isnan(x) else float(x) for x in values.get("slab_materials", ())] \
            or [None] * (2 * len(boxes))
        return cls(size=values["size"],
                   slabs=[Slab(lo, hi, m[2 * k], m[2 * k + 1]) for k, (lo, hi) in enumerate(boxes)],
                   pistons=None if pistons is None else Pistons(*pistons),
                   shaking=values.get("shaking"), gravity=values.get("gravity", (0.0, 0.0, 0.0)),
                   compartments=sixes(values["compartments"]) if values.get("compartments") else None,
                   drive_stop=values.get("drive_stop", math.inf))


def _lattice_slabs(extent, compartments, thickness, z_lo, z_hi, material=(None, None)) -> tuple:
    """The partitions of a k x m lattice of compartments as slabs: the planes x = j width / k
    from wall to wall, then y = j depth / m, each ``thickness`` [m] thick, from ``z_lo`` to
    ``z_hi`` [m], of ``material`` (restitution, friction). With a thickness, the y partitions
    stop at the x partitions' faces (the slabs touch, they do not overlap)."""
    (lx, ly), (k, m) = extent, compartments
    t = thickness / 2
    xs = [j * (lx / k) for j in range(1, k)]
    slabs = [Slab((x - t, 0.0, z_lo), (x + t, ly, z_hi), *material) for x in xs]
    stops = [0.0, *([x for xc in xs for x in (xc - t, xc + t)] if t > 0 else []), lx]
    for j in range(1, m):
        y = j * (ly / m)
        for a, b in zip(stops[::2], stops[1::2]):
            slabs.append(Slab((a, y - t, z_lo), (b, y + t, z_hi), *material))
    return tuple(slabs)


class _Lattice:
    """What a container with a k x m lattice of compartments and a drive derives from its
    fields ``width``, ``depth``, ``compartments``, ``partition_height`` and ``frequency``."""

    __slots__ = ()

    @property
    def extent(self) -> tuple[float, float]:
        """Cross-section (x, y) extents [m]."""
        return (self.width, self.width if self.depth is None else self.depth)

    @property
    def n_compartments(self) -> int:
        """Number K of compartments."""
        return self.compartments[0] * self.compartments[1]

    @property
    def has_partitions(self) -> bool:
        """True when partition walls exist (h > 0 and more than one compartment)."""
        return self.partition_height > 0 and self.n_compartments > 1

    def _partitions_text(self) -> str:
        """The partitions' thickness and material in a summary line (empty by default)."""
        parts = [f"{self.partition_thickness / MM:g} mm thick"] if self.partition_thickness else []
        if self.partition_restitution is not None:
            parts.append(f"eps {self.partition_restitution:g}")
        if self.partition_friction is not None:
            parts.append(f"mu {self.partition_friction:g}")
        return f" ({', '.join(parts)})" if parts else ""

    @property
    def compartment_size(self) -> tuple[float, float]:
        """Cross-section (x, y) of one compartment [m]."""
        (lx, ly), (k, m) = self.extent, self.compartments
        return (lx / k, ly / m)

    @property
    def period(self) -> float:
        """Drive period T = 1/f [s]."""
        return 1.0 / self.frequency

    @property
    def angular_frequency(self) -> float:
        """omega = 2 pi f [rad/s]."""
        return 2.0 * math.pi * self.frequency

    def compartment_of(self, positions: np.ndarray) -> np.ndarray:
        """0-based compartment ``ix + k iy`` of each position (n, 3) [m], whatever its z."""
        positions = np.asarray(positions)
        (k, m), (cx, cy) = self.compartments, self.compartment_size
        ix = np.clip((positions[:, 0] // cx).astype(np.int64), 0, k - 1)
        iy = np.clip((positions[:, 1] // cy).astype(np.int64), 0, m - 1)
        return ix + k * iy

    def _check_compartment_width(self, grains: Grains) -> None:
        """A compartment (or the cell without partitions) must be wider than two grains."""
        (lx, ly), (k, m) = self.extent, self.compartments
        cx, cy = self.compartment_size if self.has_partitions else self.extent
        t = self.partition_thickness if self.has_partitions else 0.0
        if not self.has_partitions:
            k = m = 1
        most = (max(int(lx / (4 * grains.radius + t) - 1e-9), 1),
                max(int(ly / (4 * grains.radius + t) - 1e-9), 1))
        _require("radius", grains.radius, min(cx, cy) - t > 4 * grains.radius,
                 f"< {(min(cx, cy) - t) / 4:g} m in compartments of {cx / MM:g} x {cy / MM:g} mm "
                 f"({k} x {m} of a {lx / MM:g} x {ly / MM:g} mm cell"
                 + (f", partitions {t / MM:g} mm thick" if t else "") + "): a compartment must be "
                 f"wider than two grains (for this radius at most {most[0]} x {most[1]} "
                 "compartments)", involves=("compartments", "partition_thickness", "width", "depth"))

    @property
    def compartment_boxes(self) -> tuple:
        """The compartments as boxes (lo, hi) [m], ``ix + k iy`` in order."""
        return self._boxes()

    def _boxes(self) -> tuple:
        """The k x m compartments as boxes (lo, hi) [m] over the whole z range."""
        (k, m), (cx, cy), (z0, z1) = self.compartments, self.compartment_size, self.z_range
        return tuple(((ix * cx, iy * cy, z0), ((ix + 1) * cx, (iy + 1) * cy, z1))
                     for iy in range(m) for ix in range(k))

    def _check_lattice(self):
        """Validate the fields the lattice shares (ParameterError naming the field)."""
        _require("width", self.width, math.isfinite(self.width) and self.width > 0, "> 0 [m]")
        if self.depth is not None:
            _require("depth", self.depth, math.isfinite(self.depth) and self.depth > 0,
                     "> 0 [m] or None")
        _require("frequency", self.frequency, math.isfinite(self.frequency) and self.frequency > 0,
                 "> 0 [Hz]")
        c = tuple(self.compartments) if isinstance(self.compartments, (tuple, list)) else ()
        _require("compartments", self.compartments,
                 len(c) == 2 and all(isinstance(k, (int, np.integer)) and k >= 1 for k in c),
                 "a pair (k, m) of integers >= 1")
        object.__setattr__(self, "compartments", (int(c[0]), int(c[1])))
        t, (cx, cy) = self.partition_thickness, self.compartment_size
        _require("partition_thickness", t, 0 <= t < min(cx, cy),
                 f"in [0, {min(cx, cy):g}) [m] (thinner than a compartment)")
        _require_material(self.partition_restitution, self.partition_friction, "partition_")


@dataclass(frozen=True, slots=True, kw_only=True)
class SpaceGrainsCell(_Lattice):
    """The compartmentalised SpaceGrains cell (paper Fig. 2-3), SI units.

    x and y run from 0 to ``width`` and ``depth``; z is the piston axis with the cell centre at
    z = 0. The pistons move in phase opposition (``piston_phase`` 0),
    ``z_bottom = -L/2 + A sin(2 pi f t)`` and ``z_top = L/2 - A sin(2 pi f t - piston_phase)``.
    Zero-thickness partition walls, the planes x = j width / k and y = j depth / m, span the
    cell for ``|z| <= partition_height / 2``; grains pass between compartments through the gaps
    between the wall ends and the pistons.

    Parameters
    ----------
    width : float [m]
        Extent along x (paper: 30 mm).
    depth : float or None [m]
        Extent along y; ``None`` takes ``width`` (square cross-section).
    piston_distance : float [m]
        Mean distance L between the pistons (paper: 50 mm).
    amplitude : float [m]
        Piston amplitude A (paper: 5 mm); 0 for pistons at rest.
    frequency : float [Hz]
        Piston frequency f (paper: 10 Hz).
    partition_height : float [m]
        Height h of the partition walls (paper: 30 mm); 0 for the plain cell.
    compartments : tuple of int
        Layout (k, m): k columns along x and m rows along y. The 0-based compartment of a grain
        is ``ix + k * iy``. (2, 2) is the paper's, (1, 1) the plain cell, (1, 4) a row.
    drive_stop : float [s]
        Time from which the pistons rest at their mean positions (``inf``: never). Must be a
        whole number of periods so that the pistons stop at their mean positions (and with
        ``piston_phase`` 0 or pi, so that both are there at once).
    gravity : tuple of float [m/s^2]
        A uniform field (gx, gy, gz) on every grain, for ground tests of the cell: (0, 0, -9.81)
        stands it on its bottom piston, (-9.81, 0, 0) lays it on its side. Default: none.
    partition_thickness : float [m]
        Thickness of the partitions (0: walls of no thickness, as in the paper's model): solid
        slabs centred on the planes above, whose faces, edges and corners grains meet.
    piston_phase : float [rad]
        Lag of the top piston behind the bottom one's mirror, in [0, pi] (:class:`Pistons`):
        0 the paper's phase opposition, pi the two moving together (the cell's length fixed).
    partition_restitution, partition_friction : float or None
        The partitions' material (:class:`Slab`): the restitution and friction of every
        collision with a partition (None: the grains' wall restitution and friction).
    """

    width: float = 30e-3
    depth: float | None = None
    piston_distance: float = 50e-3
    amplitude: float = 5e-3
    frequency: float = 10.0
    partition_height: float = 30e-3
    compartments: tuple[int, int] = (2, 2)
    drive_stop: float = math.inf
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    partition_thickness: float = 0.0
    piston_phase: float = 0.0
    partition_restitution: float | None = None
    partition_friction: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "gravity", _field_vector(self.gravity))
        self._check_lattice()
        L = self.piston_distance
        _require("piston_distance", L, math.isfinite(L) and L > 0, "> 0 [m]")
        _require("amplitude", self.amplitude, 0 <= self.amplitude < L / 2,
                 f"in [0, piston_distance/2) = [0, {L / 2:g}) [m]")
        reach = L / 2 - self.amplitude
        _require("partition_height", self.partition_height,
                 0 <= self.partition_height < 2 * reach,
                 f"in [0, piston_distance - 2 amplitude) = [0, {2 * reach:g}) [m] "
                 "(it must not touch a piston)")
        _require("drive_stop", self.drive_stop, self.drive_stop >= 0, ">= 0 [s] (inf: never)")
        if math.isfinite(self.drive_stop):
            n = self.drive_stop * self.frequency
            _require("drive_stop", self.drive_stop, abs(n - round(n)) < 1e-9,
                     f"a whole number of periods (period = {1 / self.frequency:g} s)")
        _require_phase("piston_phase", self.piston_phase)
        _require_stop_with_phase(self.drive_stop, self.piston_phase)

    # -- derived quantities -------------------------------------------------------------------

    @property
    def piston_speed(self) -> float:
        """Largest piston speed A omega [m/s]."""
        return self.amplitude * self.angular_frequency

    @property
    def velocity_scale(self) -> float:
        """Scale of the initial random velocities [m/s] (the piston speed, or 0.1 m/s at rest)."""
        return self.piston_speed if self.piston_speed > 0 else 0.1

    @property
    def impact_speed(self) -> float:
        """Largest expected impact speed, twice the velocity scale [m/s] (sets the soft stiffness)."""
        return 2.0 * self.velocity_scale

    @property
    def max_volume(self) -> float:
        """Largest volume Lambda_x Lambda_y (L + 2A) [m^3]."""
        lx, ly = self.extent
        return lx * ly * (self.piston_distance + 2 * self.amplitude)

    @property
    def min_volume(self) -> float:
        """Smallest volume Lambda_x Lambda_y (L - 2A) [m^3]."""
        lx, ly = self.extent
        return lx * ly * (self.piston_distance - 2 * self.amplitude)

    @property
    def z_range(self) -> tuple[float, float]:
        """Largest extent along z, reached by the pistons [m]."""
        h = self.piston_distance / 2 + self.amplitude
        return (-h, h)

    def piston_positions(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Bottom and top piston positions [m] at times ``t`` [s]."""
        return self.container().piston_positions(t)

    def check_grains(self, grains) -> None:
        """Raise ``ValueError`` if ``grains`` (Grains or Mixture) cannot live in this cell."""
        mix, grains = grains, _largest(grains)
        d = grains.diameter
        self._check_compartment_width(grains)
        gap = self.piston_distance / 2 - self.amplitude - self.partition_height / 2
        _require("partition_height", self.partition_height, not self.has_partitions or gap > d,
                 f"< {self.piston_distance - 2 * self.amplitude - 2 * d:g} m for grains of radius "
                 f"{grains.radius:g} m (the gap to a piston must pass a grain)")
        _require("amplitude", self.amplitude, self.piston_distance / 2 - self.amplitude > d,
                 f"< piston_distance/2 - one grain diameter = {self.piston_distance / 2 - d:g} m")
        _check_packing(mix, self.container().min_volume, "this cell (at its smallest free volume)")

    def summary(self) -> str:
        """One line of what the cell is, in paper units."""
        (lx, ly), (k, m) = self.extent, self.compartments
        stop = "never" if math.isinf(self.drive_stop) else f"{self.drive_stop * self.frequency:g} periods"
        g = "" if not any(self.gravity) else ", gravity ({:g}, {:g}, {:g}) m/s^2".format(*self.gravity)
        return (f"cell: {lx / MM:g} x {ly / MM:g} mm, L = {self.piston_distance / MM:g} mm, "
                f"A = {self.amplitude / MM:g} mm, f = {self.frequency:g} Hz, "
                f"h = {self.partition_height / MM:g} mm"
                + self._partitions_text()
                + (f", top piston lagging {self.piston_phase:g} rad" if self.piston_phase else "")
                + f", compartments {k}x{m}, drive stops: {stop}{g}")

    def container(self) -> Container:
        """This cell as a :class:`Container` of parts."""
        h = self.partition_height / 2
        slabs = (_lattice_slabs(self.extent, self.compartments, self.partition_thickness, -h, h,
                                (self.partition_restitution, self.partition_friction))
                 if self.has_partitions else ())
        return Container(size=(*self.extent, self.piston_distance + 2 * self.amplitude),
                         pistons=Pistons(self.amplitude, self.frequency, self.piston_distance,
                                         self.piston_phase),
                         slabs=slabs, gravity=self.gravity, compartments=self._boxes(),
                         drive_stop=self.drive_stop)

    def kernel_array(self) -> np.ndarray:
        """The float64 array read by the kernels (:mod:`edmd.layout`)."""
        return self.container().kernel_array()


@dataclass(frozen=True, slots=True, kw_only=True)
class ShakenBox(_Lattice):
    """A closed box shaken vertically as a whole under gravity: the ground experiments
    (Eggers' two-compartment demon, the granular fountain), SI units.

    Positions are in the box's frame: x and y from 0 to ``width`` and ``depth``, z from the
    floor (0) to the lid (``height``). In the laboratory the box moves as ``A sin(2 pi f t)``;
    in its frame every wall is at rest and each grain feels ``-g + A omega^2 sin(omega t)``
    along z (:mod:`edmd.field`). Zero-thickness partitions x = j width / k and y = j depth / m
    stand from ``partition_gap`` above the floor (0: on the floor; > 0: the fountain's openings
    at the bottom) up to ``partition_height``.

    Parameters
    ----------
    width, depth : float [m]
        Extents along x and y (``depth=None`` takes ``width``). The defaults are Eggers' demon
        of ``python -m paper_checks ground_eggers``: two 25 x 25 mm compartments, 200 mm high,
        a partition of 30 mm, shaken at 1.25 mm and 40 Hz (Gamma = 8.0), where 440 grains or
        more gather in one compartment.
    height : float [m]
        Floor-to-lid distance.
    amplitude : float [m]
        Shaking amplitude A (0: a box at rest).
    frequency : float [Hz]
        Shaking frequency f.
    gravity : (float, float, float) or float [m/s^2]
        The field (gx, gy, gz), as in :class:`SpaceGrainsCell` (default (0, 0, -9.81)); a
        number g >= 0 is a field of that strength pointing to -z.
    compartments : tuple of int
        Layout (k, m) as in :class:`SpaceGrainsCell`: (2, 1) is Eggers' demon.
    partition_height : float [m]
        Top of the partitions above the floor (0: no partitions).
    partition_gap : float [m]
        Bottom of the partitions above the floor.
    partition_thickness : float [m]
        Thickness of the partitions (0: walls of no thickness), as in :class:`SpaceGrainsCell`.
    partition_restitution, partition_friction : float or None
        The partitions' material, as in :class:`SpaceGrainsCell`.
    """

    width: float = 50e-3
    depth: float | None = 25e-3
    height: float = 200e-3
    amplitude: float = 1.25e-3
    frequency: float = 40.0
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    compartments: tuple[int, int] = (2, 1)
    partition_height: float = 30e-3
    partition_gap: float = 0.0
    partition_thickness: float = 0.0
    partition_restitution: float | None = None
    partition_friction: float | None = None

    #: The shaking never stops (``Simulation.stop_drive`` is for the SpaceGrains cell).
    drive_stop = math.inf

    def __post_init__(self):
        self._check_lattice()
        H = self.height
        _require("height", H, math.isfinite(H) and H > 0, "> 0 [m]")
        _require("amplitude", self.amplitude, math.isfinite(self.amplitude) and self.amplitude >= 0,
                 ">= 0 [m]")
        if isinstance(self.gravity, (int, float)):   # a strength: pointing to -z
            _require("gravity", self.gravity, 0 <= self.gravity <= MAX_GRAVITY,
                     f"in [0, {MAX_GRAVITY:g}] [m/s^2] as a strength pointing to -z, or a vector "
                     f"(gx, gy, gz) ({MAX_GRAVITY:g} is about 100 Earth gravities)")
            object.__setattr__(self, "gravity", (0.0, 0.0, 0.0 - float(self.gravity)))
        object.__setattr__(self, "gravity", _field_vector(self.gravity))
        _require("partition_height", self.partition_height, 0 <= self.partition_height < H,
                 f"in [0, height) = [0, {H:g}) [m] (it must not touch the lid)")
        gap, top = self.partition_gap, self.partition_height
        _require("partition_gap", gap, 0 <= gap < top if top > 0 else gap == 0,
                 f"in [0, partition_height) = [0, {top:g}) [m] (0 without partitions)")

    @property
    def gamma(self) -> float:
        """Dimensionless shaking strength Gamma = A omega^2 / g (inf without gravity)."""
        a = self.amplitude * self.angular_frequency**2
        g = math.hypot(*self.gravity)
        return a / g if g > 0 else math.inf

    @property
    def shaking_speed(self) -> float:
        """Largest speed of the box in the laboratory, A omega [m/s]."""
        return self.amplitude * self.angular_frequency

    @property
    def velocity_scale(self) -> float:
        """Scale of the initial random velocities [m/s]: the box's speed, or the speed of a fall
        from a tenth of the height when the box rests."""
        fall = math.sqrt(0.2 * math.hypot(*self.gravity) * self.height)
        return self.shaking_speed if self.shaking_speed > 0 else max(fall, 0.1)

    @property
    def impact_speed(self) -> float:
        """Largest expected impact speed [m/s] (sets the soft stiffness and the TC time): twice
        the box's speed or the speed of a fall through the whole height, whichever is larger."""
        return max(2.0 * self.shaking_speed, math.sqrt(2.0 * math.hypot(*self.gravity) * self.height),
                   0.2)

    @property
    def volume(self) -> float:
        """Inner volume [m^3]."""
        lx, ly = self.extent
        return lx * ly * self.height

    @property
    def max_volume(self) -> float:
        """Inner volume [m^3] (the box keeps it)."""
        return self.volume

    min_volume = max_volume

    @property
    def z_range(self) -> tuple[float, float]:
        """Floor and lid heights [m] in the box frame."""
        return (0.0, self.height)

    def piston_positions(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Floor and lid heights [m] at times ``t`` [s] in the box frame: at rest."""
        t = np.asarray(t, dtype=float)
        return np.zeros_like(t), np.full_like(t, self.height)

    def floor_position(self, t) -> np.ndarray:
        """Height [m] of the floor in the laboratory at times ``t`` [s]: ``A sin(omega t)``."""
        w = self.angular_frequency
        return self.amplitude * np.sin(w * np.mod(np.asarray(t, dtype=float), self.period))

    def check_grains(self, grains) -> None:
        """Raise ``ValueError`` if ``grains`` (Grains or Mixture) cannot live in this box."""
        mix, grains = grains, _largest(grains)
        d = grains.diameter
        self._check_compartment_width(grains)
        _require("partition_height", self.partition_height,
                 not self.has_partitions or self.height - self.partition_height > d,
                 f"< {self.height - d:g} m for grains of radius {grains.radius:g} m (the gap to "
                 "the lid must pass a grain)")
        _require("partition_gap", self.partition_gap,
                 self.partition_gap == 0 or self.partition_gap > d,
                 f"0 or > one grain diameter = {d:g} m (an opening must pass a grain)")
        _check_packing(mix, self.container().min_volume, "this box")

    def summary(self) -> str:
        """One line of what the box is, in paper units."""
        (lx, ly), (k, m) = self.extent, self.compartments
        return (f"shaken box: {lx / MM:g} x {ly / MM:g} x {self.height / MM:g} mm, "
                f"A = {self.amplitude / MM:g} mm, f = {self.frequency:g} Hz, "
                "gravity ({:g}, {:g}, {:g}) m/s^2".format(*self.gravity)
                + f" (Gamma = {self.gamma:.4g}), partitions "
                f"{self.partition_gap / MM:g}..{self.partition_height / MM:g} mm"
                + self._partitions_text()
                + f", compartments {k}x{m}")

    def container(self) -> Container:
        """This box as a :class:`Container` of parts: a floor and a lid at rest, the field of
        the shaken frame."""
        slabs = (_lattice_slabs(self.extent, self.compartments, self.partition_thickness,
                                self.partition_gap, self.partition_height,
                                (self.partition_restitution, self.partition_friction))
                 if self.has_partitions else ())
        return Container(size=(*self.extent, self.height), shaking=(self.amplitude, self.frequency),
                         gravity=self.gravity, slabs=slabs,
                         compartments=self._boxes())

    def kernel_array(self) -> np.ndarray:
        """The float64 array read by the kernels (:mod:`edmd.layout`)."""
        return self.container().kernel_array()


def _require_material(restitution, friction, prefix="") -> None:
    """A slab's (or the partitions') restitution in (0, 1] and friction >= 0, or None."""
    if restitution is not None:
        _require(f"{prefix}restitution", restitution,
                 isinstance(restitution, (int, float, np.floating)) and 0 < restitution <= 1,
                 "in (0, 1], or None (the grains' wall restitution)")
    if friction is not None:
        _require(f"{prefix}friction", friction,
                 isinstance(friction, (int, float, np.floating)) and math.isfinite(friction) and friction >= 0,
                 ">= 0, or None (the grains' friction)")


def _require_phase(name, phase) -> None:
    _require(name, phase, isinstance(phase, (int, float, np.floating)) and 0 <= phase <= math.pi,
             "in [0, pi] [rad] (0: phase opposition, pi: the pistons move together)")


def _require_stop_with_phase(drive_stop, phase) -> None:
    """A drive that stops must leave both pistons at their mean positions at once."""
    _require("drive_stop", drive_stop, math.isinf(drive_stop) or abs(math.sin(phase)) < 1e-12,
             f"inf with piston_phase = {phase:g} rad (the pistons stop at their mean positions "
             "only at a phase of 0 or pi)")


def _field_vector(gravity) -> tuple[float, float, float]:
    """``gravity`` as three finite floats [m/s^2], or a ParameterError naming it."""
    try:
        g = tuple(float(c) for c in gravity)
    except (TypeError, ValueError):
        g = ()
    _require("gravity", gravity, len(g) == 3 and all(math.isfinite(c) for c in g),
             "three finite numbers (gx, gy, gz) [m/s^2]")
    _require("gravity", gravity, math.hypot(*g) <= MAX_GRAVITY,
             f"of strength |g| <= {MAX_GRAVITY:g} m/s^2 (about 100 Earth gravities)")
    return g


@dataclass(frozen=True, slots=True, kw_only=True)
class PeriodicBox:
    """A cubic box, periodic in x, y and z, without walls: the validation container.

    Parameters
    ----------
    length : float [m]
        Edge of the cube.
    velocity_scale : float [m/s]
        Scale of the initial random velocities; twice it is the impact speed that sets the
        soft-sphere stiffness and the default TC time.
    """

    length: float
    velocity_scale: float = 1.0

    def __post_init__(self):
        _require("length", self.length, math.isfinite(self.length) and self.length > 0, "> 0 [m]")
        _require("velocity_scale", self.velocity_scale,
                 math.isfinite(self.velocity_scale) and self.velocity_scale > 0, "> 0 [m/s]")

    n_compartments = 1
    period = None
    compartments = (1, 1)

    @property
    def impact_speed(self) -> float:
        """Largest expected impact speed [m/s]."""
        return 2.0 * self.velocity_scale

    @property
    def volume(self) -> float:
        """Box volume [m^3]."""
        return self.length**3

    max_volume = min_volume = volume

    @property
    def extent(self) -> tuple[float, float]:
        """Cross-section (x, y) extents [m]."""
        return (self.length, self.length)

    compartment_size = extent

    @property
    def z_range(self) -> tuple[float, float]:
        """Extent along z [m]."""
        return (0.0, self.length)

    def compartment_of(self, positions: np.ndarray) -> np.ndarray:
        """All grains are in compartment 0."""
        return np.zeros(len(positions), dtype=np.int64)

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        """Positions [m] folded into [0, length)."""
        return np.mod(positions, self.length)

    def check_grains(self, grains) -> None:
        """Raise ``ValueError`` if ``grains`` (Grains or Mixture) cannot live in this box."""
        mix, grains = grains, _largest(grains)
        _require("length", self.length, self.length >= 5 * grains.diameter,
                 f">= five grain diameters = {5 * grains.diameter:g} m (periodic images must be "
                 "unambiguous within the 27 neighbour cells)")
        _check_packing(mix, self.volume, "this box")

    def summary(self) -> str:
        """One line of what the box is, in mm."""
        return f"periodic box: {self.length / MM:g} mm"

    def kernel_array(self) -> np.ndarray:
        """The float64 parameter array read by the kernels."""
        return lay.pack(periodic=True, size=(self.length, self.length),
                        z_range=(0.0, self.length))


#: Every container class by name (the run files record the name).
CONTAINERS = {cls.__name__: cls for cls in (SpaceGrainsCell, ShakenBox, PeriodicBox, Container)}


def container_fields(container) -> dict:
    """A container's fields as plain values (numbers, strings, numeric sequences, None): what a
    run file or a run's metadata records of it."""
    if isinstance(container, Container):
        return container.to_attrs()
    return dataclasses.asdict(container)


def container_from_fields(cls, values: dict):
    """The container of class ``cls`` that :func:`container_fields` describes (tuples of
    numpy scalars as plain numbers; a layout as integers)."""
    values = {k: (tuple(x.item() if hasattr(x, "item") else x for x in v) if isinstance(v, tuple)
                  else v) for k, v in values.items()}
    if cls is Container:
        return Container.from_attrs(values)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(values) - names
    if unknown:
        raise ValueError(f"unknown fields {sorted(unknown)} for {cls.__name__}")
    if "compartments" in values:
        values["compartments"] = tuple(int(x) for x in values["compartments"])
    return cls(**values)
