"""The containers: the SpaceGrains cell (pistons, side walls, partitions) and a periodic box.

One definition of the geometry, shared by both engines, the sampling and the pictures. Each
container flattens itself into a float64 array (``kernel_array``) read by the numba kernels
through the index constants of :mod:`edmd.physics`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import physics as ph
from .params import Grains, _require

#: Largest packing fraction accepted for the start, at the smallest volume of a cell
#: (random sequential addition jams near 0.38).
MAX_START_PACKING = 0.30


@dataclass(frozen=True, slots=True, kw_only=True)
class SpaceGrainsCell:
    """The compartmentalised SpaceGrains cell (paper Fig. 2-3), SI units.

    x and y run from 0 to ``width`` and ``depth``; z is the piston axis with the cell centre at
    z = 0. The pistons move in phase opposition,
    ``z_bottom = -L/2 + A sin(2 pi f t)`` and ``z_top = L/2 - A sin(2 pi f t)``.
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
        whole number of periods so that the pistons stop at their mean positions.
    """

    width: float = 30e-3
    depth: float | None = None
    piston_distance: float = 50e-3
    amplitude: float = 5e-3
    frequency: float = 10.0
    partition_height: float = 30e-3
    compartments: tuple[int, int] = (2, 2)
    drive_stop: float = math.inf

    def __post_init__(self):
        _require("width", self.width, math.isfinite(self.width) and self.width > 0, "> 0 [m]")
        if self.depth is not None:
            _require("depth", self.depth, math.isfinite(self.depth) and self.depth > 0,
                     "> 0 [m] or None")
        L = self.piston_distance
        _require("piston_distance", L, math.isfinite(L) and L > 0, "> 0 [m]")
        _require("amplitude", self.amplitude, 0 <= self.amplitude < L / 2,
                 f"in [0, piston_distance/2) = [0, {L / 2:g}) [m]")
        _require("frequency", self.frequency, math.isfinite(self.frequency) and self.frequency > 0,
                 "> 0 [Hz]")
        reach = L / 2 - self.amplitude
        _require("partition_height", self.partition_height,
                 0 <= self.partition_height < 2 * reach,
                 f"in [0, piston_distance - 2 amplitude) = [0, {2 * reach:g}) [m] "
                 "(it must not touch a piston)")
        c = tuple(self.compartments) if isinstance(self.compartments, (tuple, list)) else ()
        _require("compartments", self.compartments,
                 len(c) == 2 and all(isinstance(k, (int, np.integer)) and k >= 1 for k in c),
                 "a pair (k, m) of integers >= 1")
        object.__setattr__(self, "compartments", (int(c[0]), int(c[1])))
        _require("drive_stop", self.drive_stop, self.drive_stop >= 0, ">= 0 [s] (inf: never)")
        if math.isfinite(self.drive_stop):
            n = self.drive_stop * self.frequency
            _require("drive_stop", self.drive_stop, abs(n - round(n)) < 1e-9,
                     f"a whole number of periods (period = {1 / self.frequency:g} s)")

    # -- derived quantities -------------------------------------------------------------------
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
        t = np.asarray(t, dtype=float)
        s = np.where(t < self.drive_stop,
                     np.sin(self.angular_frequency * np.mod(t, self.period)), 0.0)
        half = self.piston_distance / 2
        return -half + self.amplitude * s, half - self.amplitude * s

    def compartment_of(self, positions: np.ndarray) -> np.ndarray:
        """0-based compartment ``ix + k iy`` of each position (n, 3) [m], whatever its z."""
        positions = np.asarray(positions)
        (k, m), (cx, cy) = self.compartments, self.compartment_size
        ix = np.clip((positions[:, 0] // cx).astype(np.int64), 0, k - 1)
        iy = np.clip((positions[:, 1] // cy).astype(np.int64), 0, m - 1)
        return ix + k * iy

    def check_grains(self, grains: Grains) -> None:
        """Raise ``ValueError`` if ``grains`` cannot live in this cell."""
        d = grains.diameter
        cx, cy = self.compartment_size if self.has_partitions else self.extent
        _require("radius", grains.radius, min(cx, cy) > 2 * d,
                 f"< {min(cx, cy) / 4:g} m (a compartment must be wider than two grains)")
        gap = self.piston_distance / 2 - self.amplitude - self.partition_height / 2
        _require("partition_height", self.partition_height, not self.has_partitions or gap > d,
                 f"< {self.piston_distance - 2 * self.amplitude - 2 * d:g} m for grains of radius "
                 f"{grains.radius:g} m (the gap to a piston must pass a grain)")
        _require("amplitude", self.amplitude, self.piston_distance / 2 - self.amplitude > d,
                 f"< piston_distance/2 - one grain diameter = {self.piston_distance / 2 - d:g} m")
        n_max = int(MAX_START_PACKING * self.min_volume / grains.volume)
        _require("n_grains", grains.n_grains, grains.n_grains <= n_max,
                 f"<= {n_max} for this cell (packing fraction {MAX_START_PACKING} at the smallest "
                 "volume)")

    def kernel_array(self) -> np.ndarray:
        """The float64 parameter array read by the kernels (indices in :mod:`edmd.physics`)."""
        g = np.zeros(ph.G_SIZE)
        g[ph.G_KIND] = ph.KIND_CELL
        g[ph.G_LX], g[ph.G_LY] = self.extent
        g[ph.G_LZ] = self.piston_distance
        g[ph.G_AMP] = self.amplitude
        g[ph.G_OMEGA] = self.angular_frequency
        g[ph.G_PERIOD] = self.period
        g[ph.G_HALF_H] = self.partition_height / 2 if self.has_partitions else -1.0
        g[ph.G_KX], g[ph.G_KY] = self.compartments
        g[ph.G_DRIVE_STOP] = self.drive_stop
        g[ph.G_ZMIN], g[ph.G_ZMAX] = self.z_range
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

    def check_grains(self, grains: Grains) -> None:
        """Raise ``ValueError`` if ``grains`` cannot live in this box."""
        _require("length", self.length, self.length >= 5 * grains.diameter,
                 f">= five grain diameters = {5 * grains.diameter:g} m (periodic images must be "
                 "unambiguous within the 27 neighbour cells)")
        n_max = int(MAX_START_PACKING * self.volume / grains.volume)
        _require("n_grains", grains.n_grains, grains.n_grains <= n_max,
                 f"<= {n_max} for this box (packing fraction {MAX_START_PACKING})")

    def kernel_array(self) -> np.ndarray:
        """The float64 parameter array read by the kernels."""
        g = np.zeros(ph.G_SIZE)
        g[ph.G_KIND] = ph.KIND_BOX
        g[ph.G_LX] = g[ph.G_LY] = g[ph.G_LZ] = self.length
        g[ph.G_INV_LX] = 1.0 / self.length
        g[ph.G_HALF_H] = -1.0
        g[ph.G_KX] = g[ph.G_KY] = 1
        g[ph.G_DRIVE_STOP] = math.inf
        g[ph.G_ZMIN], g[ph.G_ZMAX] = 0.0, self.length
        return g
