"""The packed description of a container read by the numba kernels: the one module that knows
its slots.

A container packs itself (``kernel_array()``, through :func:`pack`) into one float64 array: a
header of fixed slots (the box, the pistons' motion, the field) followed by its slabs, ten
numbers each: the centre and half-extents [m] of an axis-aligned solid box, two masks of
its live features (faces, edges and corners a grain can reach first) and its material (a
restitution and a friction coefficient, -1 where the grains' own wall values hold). Every kernel reads the
array through the jittable accessors below, never by index, so that a new slot or part is
added here and in the container that packs it.

Faces of a slab are numbered ``2 a + (s > 0)`` (axis a, side s = -1 or +1), edges ``4 a + 2
(s_b > 0) + (s_c > 0)`` (the edge along axis a at the sides s_b, s_c of the two other axes
b < c), corners ``4 (s_x > 0) + 2 (s_y > 0) + (s_z > 0)``.
"""
import math

import numpy as np

from ._jit import jit_inline

_KIND, _LX, _LY, _LZ, _AMP, _OMEGA, _PERIOD, _DRIVE_STOP, _ZMIN, _ZMAX, _INV_LX, _ZMID, _GX, \
    _GY, _GZ, _SHAKE, _FIELD, _NSLAB, _PHASE, HEADER = range(20)
#: Numbers per slab: centre (3), half-extents (3), live faces, live edges and corners,
#: restitution and friction (-1: the grains' wall values).
SLAB_SIZE = 10
KIND_CELL, KIND_BOX = 0, 1


def pack(*, periodic=False, size, piston_distance=None, z_mid=0.0, z_range, amplitude=0.0,
         frequency=None, drive_stop=math.inf, gravity=(0.0, 0.0, 0.0), shaking=0.0,
         slabs=(), piston_phase=0.0) -> np.ndarray:
    """The kernel array of a container.

    Parameters
    ----------
    periodic : bool
        A periodic cube of edge ``size[0]`` (no walls, no slabs).
    size : (float, float) [m]
        Extents along x and y (x in [0, size[0]], y in [0, size[1]]).
    piston_distance : float [m]
        Mean distance between the two z faces (pistons, or a floor and a lid at rest).
    z_mid : float [m]
        Mid-plane of the z faces' mean positions.
    z_range : (float, float) [m]
        Lowest and highest z a grain can reach (the cells of the neighbour grid cover it).
    amplitude : float [m]
        Piston amplitude A: the z faces at ``z_mid -+ (L/2 - A sin(omega t))``.
    frequency : float or None [Hz]
        Drive frequency (pistons or shaking).
    drive_stop : float [s]
        Time from which the pistons rest at their mean positions.
    gravity : (float, float, float) [m/s^2]
        The constant part of the field.
    shaking : float [m]
        Amplitude of a box shaken as a whole along z (its frame's field A omega^2 sin(omega t)).
    slabs : sequence of (centre, half, faces, edges, restitution, friction)
        Each slab's centre and half-extents [m], the bit masks of its live faces (6 bits)
        and of its live edges (bits 0-11) and corners (bits 12-19), and its restitution and
        friction (None: the grains' wall values).
    piston_phase : float [rad]
        Lag of the top piston behind the mirror of the bottom one (:class:`edmd.Pistons`).
    """
    g = np.zeros(HEADER + SLAB_SIZE * len(slabs))
    lx = size[0]
    g[_KIND] = KIND_BOX if periodic else KIND_CELL
    g[_LX], g[_LY] = size[0], size[1]
    g[_LZ] = lx if periodic else piston_distance
    g[_INV_LX] = 1.0 / lx if periodic else 0.0
    g[_AMP] = amplitude
    if frequency is not None:
        g[_OMEGA] = 2.0 * math.pi * frequency
        g[_PERIOD] = 1.0 / frequency
    g[_DRIVE_STOP] = drive_stop
    g[_ZMIN], g[_ZMAX] = z_range
    g[_ZMID] = z_mid
    g[_GX], g[_GY], g[_GZ] = gravity
    g[_SHAKE] = shaking
    g[_FIELD] = float(any(gravity) or shaking > 0)
    g[_NSLAB] = len(slabs)
    g[_PHASE] = piston_phase
    for i, (centre, half, faces, edges, restitution, friction) in enumerate(slabs):
        at = HEADER + SLAB_SIZE * i
        g[at:at + 3], g[at + 3:at + 6] = centre, half
        g[at + 6], g[at + 7] = faces, edges
        g[at + 8] = -1.0 if restitution is None else restitution
        g[at + 9] = -1.0 if friction is None else friction
    return g


# -- the header -------------------------------------------------------------------------------
@jit_inline
def is_box(g):
    """Whether the container is the periodic box."""
    return g[_KIND] == KIND_BOX


@jit_inline
def size_x(g):
    """Extent along x [m]."""
    return g[_LX]


@jit_inline
def size_y(g):
    """Extent along y [m]."""
    return g[_LY]


@jit_inline
def piston_distance(g):
    """Mean distance between the z faces [m] (the edge of a periodic box)."""
    return g[_LZ]


@jit_inline
def z_mid(g):
    """Mid-plane of the z faces' mean positions [m]."""
    return g[_ZMID]


@jit_inline
def z_min(g):
    """Lowest z a grain can reach [m]."""
    return g[_ZMIN]


@jit_inline
def z_max(g):
    """Highest z a grain can reach [m]."""
    return g[_ZMAX]


@jit_inline
def inverse_box(g):
    """1 / edge of the periodic box [1/m] (0 for a walled container)."""
    return g[_INV_LX]


@jit_inline
def amplitude(g):
    """Piston amplitude A [m]."""
    return g[_AMP]


@jit_inline
def omega(g):
    """Angular frequency of the drive [rad/s]."""
    return g[_OMEGA]


@jit_inline
def period(g):
    """Drive period [s] (0 without a drive)."""
    return g[_PERIOD]


@jit_inline
def piston_phase(g):
    """Lag of the top piston's drive behind the bottom one's mirror [rad] (0: phase opposition)."""
    return g[_PHASE]


@jit_inline
def drive_stop(g):
    """Time from which the pistons rest [s]."""
    return g[_DRIVE_STOP]


@jit_inline
def gravity(g):
    """The constant part of the field (gx, gy, gz) [m/s^2]."""
    return g[_GX], g[_GY], g[_GZ]


@jit_inline
def shaking(g):
    """Amplitude [m] of the box's shaking along z (0: not shaken)."""
    return g[_SHAKE]


@jit_inline
def has_field(g):
    """Whether any grain feels a field (gravity or shaking)."""
    return g[_FIELD] != 0.0


# -- the slabs ----------------------------------------------------------------------------------
@jit_inline
def n_slabs(g):
    """Number of slabs."""
    return int(g[_NSLAB])


@jit_inline
def slab(g, i):
    """Centre (cx, cy, cz) and half-extents (hx, hy, hz) [m] of slab i."""
    at = HEADER + SLAB_SIZE * i
    return g[at], g[at + 1], g[at + 2], g[at + 3], g[at + 4], g[at + 5]


@jit_inline
def slab_faces(g, i):
    """Bit mask of the live faces of slab i."""
    return int(g[HEADER + SLAB_SIZE * i + 6])


@jit_inline
def slab_edges(g, i):
    """Bit mask of the live edges (bits 0-11) and corners (bits 12-19) of slab i."""
    return int(g[HEADER + SLAB_SIZE * i + 7])


@jit_inline
def slab_restitution(g, i):
    """Restitution of slab i (-1: the grains' wall restitution)."""
    return g[HEADER + SLAB_SIZE * i + 8]


@jit_inline
def slab_friction(g, i):
    """Friction coefficient of slab i (-1: the grains' own)."""
    return g[HEADER + SLAB_SIZE * i + 9]


def slab_masks(lo, hi, walls, others=()) -> tuple[int, int]:
    """The live faces, edges and corners of the slab [lo, hi] [m]: those a grain can meet
    first. A feature lying in a wall plane of the container (``walls[a]``: the coordinates
    of its planes at rest normal to axis a) is met only together with that wall, and one lying
    in another slab (``others``: their (lo, hi), e.g. where two partitions meet) never; a face
    of no area and an edge of no length are parts of the edges and corners around them; of two
    coinciding features (a zero thickness) one is kept. Returns (faces, edges | corners << 12).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    half = (hi - lo) / 2

    def at(axis, s):
        return hi[axis] if s > 0 else lo[axis]

    def buried(fixed):
        """Whether the feature (its coordinates on the axes in ``fixed``, the slab's range on
        the others) lies in another slab."""
        f_lo = np.array([fixed.get(k, lo[k]) for k in range(3)])
        f_hi = np.array([fixed.get(k, hi[k]) for k in range(3)])
        return any((np.asarray(o_lo) <= f_lo).all() and (f_hi <= np.asarray(o_hi)).all()
                   for o_lo, o_hi in others)

    def on_wall(axis, s):
        return at(axis, s) in walls[axis]

    def kept(axis, s):                  # of two coinciding sides (no thickness) keep one
        return s > 0 or half[axis] > 0

    faces = 0
    for a in range(3):
        b, c = (k for k in range(3) if k != a)
        for s in (-1, 1):
            if half[b] > 0 and half[c] > 0 and not on_wall(a, s) and not buried({a: at(a, s)}):
                faces |= 1 << (2 * a + (s > 0))
    edges = 0
    point = not (half > 0).any()
    for a in range(3):
        b, c = (k for k in range(3) if k != a)
        if not (half[a] > 0 or (point and a == 0)):
            continue
        for sb in (-1, 1):
            for sc in (-1, 1):
                if kept(b, sb) and kept(c, sc) and not on_wall(b, sb) and not on_wall(c, sc) \
                        and not buried({b: at(b, sb), c: at(c, sc)}):
                    edges |= 1 << (4 * a + 2 * (sb > 0) + (sc > 0))
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                s = (sx, sy, sz)
                if all(kept(k, s[k]) and not on_wall(k, s[k]) for k in range(3)) and \
                        not buried({k: at(k, s[k]) for k in range(3)}):
                    edges |= 1 << (12 + 4 * (sx > 0) + 2 * (sy > 0) + (sz > 0))
    return faces, edges
