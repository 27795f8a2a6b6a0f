"""Grain parameters and the soft-sphere contact model derived from them (SI units)."""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

#: Moment of inertia of a solid sphere in units of m R^2.
INERTIA_FACTOR = 0.4

#: Grain parameters that reproduce the paper's MD observables, from the calibration map
#: (``python -m paper_checks calibrate``; the map and its score are in
#: paper_checks/README.md and docs/findings.rst). The paper states none of them.
PAPER_GRAINS = {"restitution": 0.85, "friction": 0.3, "tangential_restitution": 0.35}


class ParameterError(ValueError):
    """A parameter out of its allowed range; the message names it, its value and the range.

    ``fields`` names the parameters involved, the one named first (a front such as the
    command line may quote the one its user gave)."""

    def __init__(self, message: str, fields=()):
        super().__init__(message)
        self.fields = tuple(fields)


def _require(name: str, value, ok: bool, allowed: str, *, involves=()) -> None:
    """Raise a ParameterError naming ``name`` unless ``ok`` (``involves``: other parameters
    whose values set the allowed range)."""
    if not ok:
        raise ParameterError(f"{name}={value!r} is out of range: {name} must be {allowed}",
                             fields=(name, *involves))


@dataclass(frozen=True, slots=True, kw_only=True)
class Grains:
    """Monodisperse spherical grains.

    Parameters
    ----------
    n_grains : int
        Number of grains, >= 1.
    radius : float [m]
        Grain radius (paper: 0.5 mm).
    restitution : float
        Normal coefficient of restitution eps of grain-grain collisions, in (0, 1].
    wall_restitution : float or None
        Normal restitution of grain-wall and grain-piston collisions, in (0, 1];
        ``None`` (default) takes ``restitution``, as in the paper.
    friction : float
        Coulomb friction coefficient mu >= 0; 0 (default) gives smooth spheres.
    tangential_restitution : float
        Walton's largest tangential restitution beta0 in [-1, 1] (used when friction > 0).
        Default 0.35, of the order measured for glass beads (Foerster et al., Phys. Fluids 6, 1108, 1994).
    tc : float or None [s]
        TC-model time (Luding & McNamara 1998): a collision is elastic when either partner
        collided less than ``tc`` ago. ``None`` (default) takes the soft-sphere contact
        duration of the geometry's largest impact speed; 0 disables the rule.
    density : float [kg/m^3]
        Material density (glass, 2500); it only matters for the soft-sphere engine.
    """

    n_grains: int
    radius: float = 0.5e-3
    restitution: float = 0.9
    wall_restitution: float | None = None
    friction: float = 0.0
    tangential_restitution: float = 0.35
    tc: float | None = None
    density: float = 2500.0

    def __post_init__(self):
        _require("n_grains", self.n_grains,
                 isinstance(self.n_grains, numbers.Integral) and not isinstance(self.n_grains, bool)
                 and self.n_grains >= 1, "an integer >= 1")
        _require("radius", self.radius, math.isfinite(self.radius) and self.radius > 0, "> 0 [m]")
        _require("restitution", self.restitution, 0.0 < self.restitution <= 1.0, "in (0, 1]")
        if self.wall_restitution is not None:
            _require("wall_restitution", self.wall_restitution,
                     0.0 < self.wall_restitution <= 1.0, "in (0, 1] or None")
        _require("friction", self.friction, math.isfinite(self.friction) and self.friction >= 0,
                 ">= 0")
        _require("tangential_restitution", self.tangential_restitution,
                 -1.0 <= self.tangential_restitution <= 1.0, "in [-1, 1]")
        if self.tc is not None:
            _require("tc", self.tc, math.isfinite(self.tc) and self.tc >= 0, ">= 0 [s] or None")
        _require("density", self.density, math.isfinite(self.density) and self.density > 0,
                 "> 0 [kg/m^3]")

    @classmethod
    def paper(cls, n_grains: int, **changes) -> "Grains":
        """Grains with the parameters that reproduce the paper's MD results (:data:`PAPER_GRAINS`).

        The paper (Opsomer et al. 2013) gives neither the restitution nor the friction of its
        soft spheres. The calibration map of ``paper_checks/calibrate.py`` measured, for eps in
        {0.8, 0.85, 0.9, 0.95} and mu in {0, 0.1, 0.2, 0.3, 0.5}, the one-compartment onset, the
        four-compartment diagram after 1200 periods, the flux function and the flux shares, and
        scored each point by its distance to the paper's numbers in units of the paper checks'
        tolerances (a score fixed before the runs): every rough point reproduces the shape of
        the paper's diagram, no smooth one does. The base points near the best score and the
        variants around it (beta0 = 0, wall restitution, t_c) were then compared on equal runs
        (ten seeds at N = 4200, three on the grid): eps = 0.85, mu = 0.3, beta0 = 0.35 scores
        best (5.35: the first trap at 1000, two traps at 3200, homogeneous at 5500, flux shares
        0.464 / 0.071), ahead of t_c = 1e-4 s around eps 0.85, mu 0.5 (5.42) and the first
        look's eps = 0.9 (8.11). docs/findings.rst and paper_checks/README.md give the map.

        Parameters
        ----------
        n_grains : int
            Number of grains.
        **changes
            Other fields of :class:`Grains` (e.g. ``radius``), or overrides of the paper's.

        Examples
        --------
        >>> g = Grains.paper(4200)
        >>> (g.restitution, g.friction, g.tangential_restitution)
        (0.85, 0.3, 0.35)
        """
        return cls(n_grains=n_grains, **{**PAPER_GRAINS, **changes})

    @property
    def diameter(self) -> float:
        """Grain diameter [m]."""
        return 2.0 * self.radius

    @property
    def mass(self) -> float:
        """Mass of one grain [kg]."""
        return 4.0 / 3.0 * math.pi * self.radius**3 * self.density

    @property
    def volume(self) -> float:
        """Volume of one grain [m^3]."""
        return 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def effective_wall_restitution(self) -> float:
        """Restitution used against walls and pistons."""
        return self.restitution if self.wall_restitution is None else self.wall_restitution

    def tc_for(self, impact_speed: float) -> float:
        """The TC time [s] in force for a geometry whose largest impact speed is ``impact_speed`` [m/s]."""
        if self.tc is not None:
            return self.tc
        return SoftContact.from_grains(self, impact_speed).contact_duration


#: The pair tables of a :class:`Mixture`: its keyword, and the species field filling the pairs not given.
PAIR_TABLES = {"restitution": "pair_restitution", "friction": "pair_friction",
               "tangential_restitution": "pair_tangential_restitution"}


@dataclass(frozen=True, slots=True)
class Mixture:
    """Grains of several species (sizes, densities, materials) in one container.

    Parameters
    ----------
    species : sequence of Grains
        One :class:`Grains` per species, each with its own ``n_grains``, ``radius``,
        ``density``, ``restitution``, ``wall_restitution``, ``friction``,
        ``tangential_restitution`` and ``tc``. Grains are numbered species by species (the
        first ``species[0].n_grains`` are species 0, and so on).
    pair_restitution, pair_friction, pair_tangential_restitution : dict, optional
        Grain-grain values for pairs of species, keyed by ``(i, j)`` species indices (either
        order). The pairs not given are filled by the rule: a species with itself takes its
        own value, two species the mean of their two values. Walls, partitions and pistons
        take each species' own ``wall_restitution`` (default its ``restitution``),
        ``friction`` and ``tangential_restitution``.

    Notes
    -----
    The TC time of a pair is the mean of the two species' ``tc`` when both give one, the one
    given when only one does, and otherwise the pair's soft-sphere contact duration
    (:meth:`soft_contact`); a grain against a wall uses its species' own pair's.

    A single :class:`Grains` is the one-species mixture :func:`mixture_of` gives: every
    engine runs both through the same code.

    Examples
    --------
    >>> small = Grains.paper(2000, radius=0.5e-3)
    >>> large = Grains.paper(250, radius=1.0e-3)
    >>> mix = Mixture([small, large], pair_restitution={(0, 1): 0.8})
    >>> mix.n_grains, mix.counts
    (2250, (2000, 250))
    >>> mix.pair_table("restitution").tolist()
    [[0.85, 0.8], [0.8, 0.85]]
    """

    species: tuple
    pair_restitution: dict | None = field(default=None, kw_only=True)
    pair_friction: dict | None = field(default=None, kw_only=True)
    pair_tangential_restitution: dict | None = field(default=None, kw_only=True)

    def __post_init__(self):
        species = tuple(self.species) if not isinstance(self.species, Grains) else ()
        _require("species", self.species, len(species) >= 1 and
                 all(isinstance(g, Grains) for g in species),
                 "a non-empty sequence of edmd.Grains")
        object.__setattr__(self, "species", species)
        ns = len(species)
        checks = {"restitution": ("in (0, 1]", lambda v: 0.0 < v <= 1.0),
                  "friction": (">= 0", lambda v: math.isfinite(v) and v >= 0),
                  "tangential_restitution": ("in [-1, 1]", lambda v: -1.0 <= v <= 1.0)}
        for name, keyword in PAIR_TABLES.items():
            given = getattr(self, keyword)
            if given is None:
                continue
            allowed, ok = checks[name]
            table = {}
            for key, value in dict(given).items():
                _require(keyword, {key: value}, isinstance(key, tuple) and len(key) == 2 and
                         all(isinstance(i, numbers.Integral) and 0 <= i < ns for i in key),
                         f"keyed by (i, j) species indices in [0, {ns - 1}]")
                _require(keyword, {key: value}, isinstance(value, numbers.Real) and ok(value),
                         f"{allowed} for every pair")
                pair = (int(min(key)), int(max(key)))
                _require(keyword, given, table.get(pair, value) == value,
                         f"one value per pair: {pair} and its reverse differ")
                table[pair] = float(value)
            object.__setattr__(self, keyword, table)

    # -- sizes and counts ------------------------------------------------------------------------
    @property
    def n_species(self) -> int:
        """Number of species."""
        return len(self.species)

    @property
    def counts(self) -> tuple:
        """Grains of each species."""
        return tuple(g.n_grains for g in self.species)

    @property
    def n_grains(self) -> int:
        """Grains of all species."""
        return sum(self.counts)

    @property
    def species_index(self) -> np.ndarray:
        """(n_grains,) species of each grain (int32)."""
        return np.repeat(np.arange(self.n_species, dtype=np.int32), self.counts)

    def per_grain(self, name: str) -> np.ndarray:
        """(n_grains,) float array of a species property (``"radius"``, ``"mass"``,
        ``"density"``, ...) for each grain."""
        return np.repeat(np.array([float(getattr(g, name)) for g in self.species]), self.counts)

    @property
    def largest_radius(self) -> float:
        """Radius [m] of the largest species."""
        return max(g.radius for g in self.species)

    @property
    def smallest_radius(self) -> float:
        """Radius [m] of the smallest species."""
        return min(g.radius for g in self.species)

    @property
    def volume(self) -> float:
        """Volume of all grains [m^3]."""
        return sum(g.n_grains * g.volume for g in self.species)

    @property
    def mass(self) -> float:
        """Mass of all grains [kg]."""
        return sum(g.n_grains * g.mass for g in self.species)

    # -- materials -------------------------------------------------------------------------------
    def pair_value(self, name: str, i: int, j: int) -> float:
        """Grain-grain ``name`` (``"restitution"``, ``"friction"``,
        ``"tangential_restitution"``) of species i against species j, by the filling rule."""
        table = getattr(self, PAIR_TABLES[name]) or {}
        pair = (min(i, j), max(i, j))
        if pair in table:
            return table[pair]
        a, b = getattr(self.species[i], name), getattr(self.species[j], name)
        return a if i == j else 0.5 * (a + b)

    def pair_table(self, name: str) -> np.ndarray:
        """(n_species, n_species) table of :meth:`pair_value`."""
        ns = self.n_species
        return np.array([[self.pair_value(name, i, j) for j in range(ns)] for i in range(ns)])

    def soft_contact(self, i: int, j: int | None, impact_speed: float,
                     restitution: float | None = None) -> "SoftContact":
        """Spring-dashpot contact of species i with species j (``j=None``: with a wall, of
        ``restitution``, default the species' wall restitution).

        One stiffness for every contact, chosen as for one species from the heaviest
        species' pair (its largest overlap R/100 at ``impact_speed``); the damping restitutes
        each pair's restitution with its reduced mass m_i m_j / (m_i + m_j) (a wall: m_i)."""
        heavy = max(self.species, key=lambda g: g.mass)
        a = self.species[i]
        if j is None:
            eps = a.effective_wall_restitution if restitution is None else restitution
            return SoftContact.from_grains(heavy, impact_speed, eps, effective_mass=a.mass)
        b = self.species[j]
        return SoftContact.from_grains(heavy, impact_speed, self.pair_value("restitution", i, j),
                                       effective_mass=a.mass * (b.mass / (a.mass + b.mass)))

    def tc_table(self, impact_speed: float) -> np.ndarray:
        """(n_species, n_species) TC times [s] of the pairs (the rule of the class docstring)."""
        ns = self.n_species
        out = np.empty((ns, ns))
        for i in range(ns):
            for j in range(ns):
                given = [t for t in (self.species[i].tc, self.species[j].tc) if t is not None]
                out[i, j] = (sum(given) / len(given) if given
                             else self.soft_contact(i, j, impact_speed).contact_duration)
        return out

    def tc_for(self, impact_speed: float) -> float:
        """The longest TC time [s] of any pair (a one-species mixture: its grains' ``tc_for``)."""
        return float(self.tc_table(impact_speed).max())


def mixture_of(grains) -> Mixture:
    """``grains`` as a :class:`Mixture` (a :class:`Grains` is a one-species mixture)."""
    if isinstance(grains, Mixture):
        return grains
    if isinstance(grains, Grains):
        return Mixture((grains,))
    raise ParameterError(f"grains={grains!r} must be an edmd.Grains or an edmd.Mixture",
                         fields=("grains",))


@dataclass(frozen=True, slots=True, kw_only=True)
class SoftContact:
    """Linear spring-dashpot contact of the paper's Eqs. (1)-(3), derived from the grains.

    The stiffness makes the largest overlap R/100 at ``impact_speed``; the damping restitutes
    exactly eps in a head-on binary collision.

    .. math::
        k_n = m_{eff} v^2 / \\delta_{max}^2,\\quad
        \\gamma_n = -2 \\ln\\varepsilon \\sqrt{m_{eff} k_n} / \\sqrt{\\pi^2 + \\ln^2\\varepsilon},\\quad
        t_c = \\pi / \\sqrt{k_n/m_{eff} - \\gamma_n^2/(4 m_{eff}^2)}

    Attributes are SI: ``stiffness`` [N/m], ``damping`` [kg/s], ``contact_duration`` [s],
    ``effective_mass`` [kg] (m/2 for a grain pair).
    """

    effective_mass: float
    stiffness: float
    damping: float

    @classmethod
    def from_grains(cls, grains: Grains, impact_speed: float, restitution: float | None = None,
                    effective_mass: float | None = None) -> "SoftContact":
        """Contact of two grains (or, with ``effective_mass=m``, of a grain and a wall)."""
        if not impact_speed > 0:
            raise ParameterError(f"impact_speed={impact_speed!r} must be > 0 [m/s]")
        eps = grains.restitution if restitution is None else restitution
        m_pair = grains.mass / 2.0
        stiffness = m_pair * impact_speed**2 / (grains.radius / 100.0) ** 2
        m_eff = m_pair if effective_mass is None else effective_mass
        log_eps = math.log(eps)
        damping = -2.0 * log_eps * math.sqrt(m_eff * stiffness) / math.sqrt(math.pi**2 + log_eps**2)
        return cls(effective_mass=m_eff, stiffness=stiffness, damping=damping)

    @property
    def contact_duration(self) -> float:
        """Duration of a binary contact [s]."""
        m = self.effective_mass
        return math.pi / math.sqrt(self.stiffness / m - self.damping**2 / (4.0 * m * m))
