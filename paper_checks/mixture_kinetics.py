"""mixture_kinetics: binary hard-sphere mixtures in a periodic box against kinetic theory.

Two validations of the engines' mixtures (SPEC section 7; the formulas and what is known of
their accuracy: ``docs/literature_mixtures.md``). Species 1 (index 0) is the large or heavy
one, species 2 the small one (radius 0.5 mm, 2500 kg/m^3); equimolar mixtures.

- **Elastic mixtures** (restitution 1), size ratios 1.5 and 2 at equal density, phi = 0.05 and
  0.15, N = 4000, three seeds, from the engine's random start (every species with the same
  velocity distribution, so T_1/T_2 = m_1/m_2 at first) with the momentum removed; after 20
  collisions per grain, 600 more in blocks of 50. Asserted: equipartition, <T_1>/<T_2> against
  (1 - m_1/M)/(1 - m_2/M) (zero momentum, M the total mass) within three standard errors, and
  the collisions of each pair kind (1-1, 1-2, 2-2) against Enskog's with the
  Boublik-Mansoori-Carnahan-Starling-Leland (BMCSL) contact values at the temperatures
  measured, within 2 %. In equilibrium the velocities are Maxwellian and uncorrelated with
  the positions, so Enskog's frequency is exact given the true contact values: 2 % is the
  accuracy of BMCSL at phi <= 0.15; the statistical errors (spread of the blocks, about
  0.1 %) are stated beside each number. phi = 0.3 at size ratio 2 is reported (INFO).
- **The homogeneous cooling state** (HCS) of an inelastic binary mixture (TC rule off), from
  an elastic warm-up of 20 collisions per grain: the ratio T_1/T_2, constant after a
  transient of about 12 collisions per grain while both temperatures decay, averaged over
  15-50 collisions per grain, against Garzo and Dufty (1999) in its Maxwellian (leading
  Sonine) approximation with Enskog's BMCSL contact values, at phi = 0.05, N = 4000, eight
  seeds, restitution 0.9 and 0.8, mass ratios 2, 4 and 10 at equal sizes and a size ratio 2
  at equal density (mass ratio 8); that last one at alpha = 0.9 also at phi = 0.01 and 0.15
  (INFO). Dahl et al. (PRE 66, 041301 (2002)) find MD and this
  theory in good agreement at low density and weak dissipation; their numbers were not at
  hand, so the tolerance (3 %) is our estimate of the approximation's error there, with the
  statistical error (spread between seeds, 0.2-0.5 %) stated beside it. A cooling gas
  develops vortices and clusters: the kinetic energy of the coarse-grained flow field
  (:func:`flow_energy_ratio`, 1 for uncorrelated velocities) is asserted below 2 over the
  window. The decay of ln T per collision is reported beside Garzo-Dufty's zeta over
  Enskog's frequency (INFO).

Units: SI; temperatures in energy units (k_B = 1, T_i = m_i <|v - V|^2>_i / 3 [J], V the
centre-of-mass velocity); number densities [1/m^3], diameters [m], masses [kg].

The quick mode (slow tier) runs the size ratio 2 at phi = 0.15 (N = 2000, two seeds, 300
collisions per grain) and the HCS at mass ratio 4, alpha = 0.8 (N = 2000, four seeds), with
the tolerances widened to three statistical errors where those exceed the full mode's. Every
run's record (``OUT/runs/mixture_kinetics-<mode>/``) is written when it ends; a rerun reads
it instead of running again. The numbers of the rows and of the figure go to
``OUT/mixture_kinetics-<mode>.json``.
"""
from __future__ import annotations

import json
import math
import time

import numpy as np

from ._common import Check, Context

# -- theory ---------------------------------------------------------------------------------------


def _as_array(values) -> np.ndarray:
    return np.atleast_1d(np.asarray(values, dtype=float))


def _pair_table(value, n_species: int) -> np.ndarray:
    """A scalar or an (s, s) table as an (s, s) float array."""
    a = np.asarray(value, dtype=float)
    return np.full((n_species, n_species), float(a)) if a.ndim == 0 else a


def carnahan_starling(phi: float) -> float:
    """Carnahan-Starling contact value of one hard-sphere species,

    .. math:: \\chi = \\frac{1 - \\phi/2}{(1 - \\phi)^3},

    ``phi`` the volume fraction (N. F. Carnahan and K. E. Starling, J. Chem. Phys. 51, 635
    (1969)).

    >>> round(carnahan_starling(0.1), 5)
    1.30316
    """
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


def volume_fraction(number_densities, diameters) -> float:
    """Total volume fraction phi = (pi/6) sum_i n_i sigma_i^3 (``number_densities`` [1/m^3],
    ``diameters`` [m])."""
    n, s = _as_array(number_densities), _as_array(diameters)
    return float(math.pi / 6.0 * np.sum(n * s**3))


def contact_values(number_densities, diameters) -> np.ndarray:
    """BMCSL contact values chi_ij = g_ij(sigma_ij) of an additive hard-sphere mixture.

    .. math::
        \\xi_k = \\frac{\\pi}{6}\\sum_l n_l \\sigma_l^k,\\quad
        D_{ij} = \\frac{\\sigma_i\\sigma_j}{\\sigma_i + \\sigma_j},\\quad
        \\chi_{ij} = \\frac{1}{1-\\xi_3} + \\frac{3 D_{ij}\\xi_2}{(1-\\xi_3)^2}
                   + \\frac{2 D_{ij}^2 \\xi_2^2}{(1-\\xi_3)^3}

    (T. Boublik, J. Chem. Phys. 53, 471 (1970); G. A. Mansoori, N. F. Carnahan,
    K. E. Starling and T. W. Leland, J. Chem. Phys. 54, 1523 (1971); the contact values that
    go with the BMCSL equation of state). One species gives Carnahan-Starling.

    Parameters
    ----------
    number_densities : (s,) array [1/m^3]
    diameters : (s,) array [m]

    Returns
    -------
    (s, s) array, symmetric, dimensionless.

    Equimolar, sigma_2 = 2 sigma_1, phi = 0.1 (``docs/literature_mixtures.md``, 2b):

    >>> n = 0.1 / (math.pi / 6 * 0.5 * (1.0 + 8.0))       # per unit sigma_1^3
    >>> contact_values([n / 2, n / 2], [1.0, 2.0]).round(4).tolist()
    [[1.2161, 1.252], [1.252, 1.3253]]
    """
    n, s = _as_array(number_densities), _as_array(diameters)
    xi2 = math.pi / 6.0 * np.sum(n * s**2)
    xi3 = math.pi / 6.0 * np.sum(n * s**3)
    if not 0.0 <= xi3 < 1.0:
        raise ValueError(f"volume fraction {float(xi3)!r} must be in [0, 1)")
    d = np.outer(s, s) / (s[:, None] + s[None, :])
    z = 1.0 - xi3
    return 1.0 / z + 3.0 * d * xi2 / z**2 + 2.0 * d**2 * xi2**2 / z**3


def collision_rates(number_densities, diameters, masses, temperatures, chi=None) -> np.ndarray:
    """Enskog's collisions per unit volume and time between species i and j [1/(m^3 s)].

    With Maxwellian velocities of temperatures T_i, T_j (uncorrelated with the positions) the
    relative velocity is Gaussian with variance T_i/m_i + T_j/m_j per component, its mean
    modulus is sqrt(8 (T_i/m_i + T_j/m_j) / pi), and the rate of collisions of a given i-j
    pair kind in a unit volume is

    .. math::
        Z_{ij} = \\frac{1}{1 + \\delta_{ij}}\\, n_i n_j \\chi_{ij} \\pi\\sigma_{ij}^2
                 \\langle g\\rangle_{ij}
               = \\frac{1}{1 + \\delta_{ij}}\\, n_i n_j \\sigma_{ij}^2 \\chi_{ij}
                 \\sqrt{8\\pi\\left(\\frac{T_i}{m_i} + \\frac{T_j}{m_j}\\right)}

    (sigma_ij = (sigma_i + sigma_j)/2; the 1/2 for i = j counts each pair once). One species:
    2 Z / n = 4 n sigma^2 chi sqrt(pi T / m), Enskog's frequency per grain.

    Parameters
    ----------
    number_densities : (s,) [1/m^3]
    diameters : (s,) [m]
    masses : (s,) [kg]
    temperatures : (s,) [J]
    chi : (s, s), optional
        Contact values (default: :func:`contact_values`, BMCSL).

    Returns
    -------
    (s, s) array [1/(m^3 s)], symmetric: entry (i, j) is the rate of i-j collisions (either
    order; the total rate is the sum over i <= j).
    """
    n, s, m, t = (_as_array(a) for a in (number_densities, diameters, masses, temperatures))
    chi = contact_values(n, s) if chi is None else _pair_table(chi, len(n))
    sigma = 0.5 * (s[:, None] + s[None, :])
    speed2 = t / m
    z = np.outer(n, n) * sigma**2 * chi * np.sqrt(8.0 * math.pi * (speed2[:, None] + speed2[None, :]))
    return z / (1.0 + np.eye(len(n)))


def cooling_rates(number_densities, diameters, masses, temperatures, restitution, chi=None) -> np.ndarray:
    """Cooling rate zeta_i [1/s] of each species (dT_i/dt = -zeta_i T_i from the collisions),
    Maxwellian velocities, Enskog collision statistics:

    .. math::
        \\zeta_i = \\frac{8}{3}\\sqrt{2\\pi}\\sum_j n_j\\chi_{ij}\\sigma_{ij}^2\\mu_{ji}
                   (1+\\alpha_{ij})\\sqrt{\\frac{T_i}{m_i} + \\frac{T_j}{m_j}}
                   \\left[1 - \\frac{\\mu_{ji}}{2}(1+\\alpha_{ij})
                   \\left(1 + \\frac{m_i T_j}{m_j T_i}\\right)\\right]

    with mu_ji = m_j / (m_i + m_j) and alpha_ij the normal restitution of the pair (Garzo and
    Dufty, Phys. Rev. E 60, 5706 (1999), the leading Sonine approximation; re-derived here
    from the energy change of a grain of i in a collision with one of j averaged over the
    joint Maxwellian, and the same as MFiX's GHD module, ``docs/literature_mixtures.md``).
    It includes the energy exchanged between the species (zeta_i < 0 for a species that
    gains more than it dissipates). One species: (4/3) sqrt(pi) (1 - alpha^2) n chi sigma^2
    sqrt(T/m), the Haff rate.

    Parameters
    ----------
    number_densities, diameters, masses, temperatures : (s,) [1/m^3, m, kg, J]
    restitution : float or (s, s)
        alpha_ij.
    chi : (s, s), optional
        Contact values (default: BMCSL).
    """
    n, s, m, t = (_as_array(a) for a in (number_densities, diameters, masses, temperatures))
    alpha = _pair_table(restitution, len(n))
    chi = contact_values(n, s) if chi is None else _pair_table(chi, len(n))
    sigma = 0.5 * (s[:, None] + s[None, :])
    mu_ji = m[None, :] / (m[:, None] + m[None, :])          # [i, j] = m_j / (m_i + m_j)
    speed2 = t / m
    ratio = 1.0 + (m[:, None] * t[None, :]) / (m[None, :] * t[:, None])
    terms = (n[None, :] * chi * sigma**2 * mu_ji * (1.0 + alpha)
             * np.sqrt(speed2[:, None] + speed2[None, :])
             * (1.0 - 0.5 * mu_ji * (1.0 + alpha) * ratio))
    return 8.0 / 3.0 * math.sqrt(2.0 * math.pi) * terms.sum(axis=1)


def haff_cooling_rate(number_density, diameter, mass, temperature, restitution, chi=None) -> float:
    """The one-species HCS cooling rate [1/s],
    zeta = (4/3) sqrt(pi) (1 - alpha^2) n chi sigma^2 sqrt(T/m) (chi default Carnahan-Starling).

    Each collision dissipates (1 - alpha^2) T on average in a Maxwellian gas and a grain
    collides 4 n chi sigma^2 sqrt(pi T / m) times per second, so
    (3/2) dT/dt = -(1/2) (1 - alpha^2) T nu.
    """
    if chi is None:
        chi = carnahan_starling(volume_fraction([number_density], [diameter]))
    return (4.0 / 3.0 * math.sqrt(math.pi) * (1.0 - restitution**2) * number_density * chi
            * diameter**2 * math.sqrt(temperature / mass))


def hcs_temperature_ratio(number_densities, diameters, masses, restitution, chi=None) -> float:
    """T_1 / T_2 of a binary mixture in its homogeneous cooling state: the root of
    zeta_1 = zeta_2 (:func:`cooling_rates`; Garzo and Dufty 1999), found by bracketing on
    [1e-3, 1e3]. It does not depend on the temperature scale; with equal contact values it
    depends on the number densities only through the composition.

    Parameters
    ----------
    number_densities, diameters, masses : (2,) [1/m^3, m, kg]
    restitution : float or (2, 2)
    chi : (2, 2), optional
        Default: BMCSL at these densities (chi = 1: the dilute limit).

    Examples
    --------
    Equal sizes, equimolar, dilute, alpha = 0.8, mass ratio 10 (``docs/literature_mixtures.md``,
    table 1b):

    >>> round(hcs_temperature_ratio([1.0, 1.0], [1.0, 1.0], [10.0, 1.0], 0.8, chi=1.0), 3)
    2.059
    """
    from scipy.optimize import brentq
    n, s, m = (_as_array(a) for a in (number_densities, diameters, masses))
    if len(n) != 2:
        raise ValueError(f"{len(n)} species: the temperature ratio is for a binary mixture")
    chi = contact_values(n, s) if chi is None else _pair_table(chi, 2)

    def mismatch(log_ratio):
        z = cooling_rates(n, s, m, [math.exp(log_ratio), 1.0], restitution, chi)
        return z[0] - z[1]

    return math.exp(brentq(mismatch, math.log(1e-3), math.log(1e3), xtol=1e-13, rtol=1e-13))


# -- the runs -------------------------------------------------------------------------------------

#: Radius [m] and density [kg/m^3] of the small (light) species, "2"; species "1" (index 0)
#: is the large or heavy one.
SMALL_RADIUS, DENSITY = 0.5e-3, 2500.0

#: Elastic runs: size ratios sigma_1/sigma_2 (equal density), volume fractions, grains (half
#: of each species), seeds, collisions per grain of the warm-up, blocks of the measurement,
#: collisions per grain of a block and temperature samples per block; ``dense``: (size ratio,
#: phi) beyond the asserted range of BMCSL, whose collision frequencies are reported (INFO).
ELASTIC = {
    "full": {"size_ratio": (1.5, 2.0), "phi": (0.05, 0.15), "n_grains": 4000, "seeds": (1, 2, 3),
             "warmup": 20.0, "blocks": 12, "block": 50.0, "samples": 25, "dense": ((2.0, 0.30),)},
    "quick": {"size_ratio": (2.0,), "phi": (0.15,), "n_grains": 2000, "seeds": (1, 2),
              "warmup": 20.0, "blocks": 6, "block": 50.0, "samples": 25, "dense": ()},
}
#: HCS runs: (mass ratio m_1/m_2, size ratio) cases, restitutions, the volume fraction, grains,
#: seeds, the elastic warm-up and the cooling: collisions per grain of a step, of the end of
#: the run, and the window [first, last] over which T_1/T_2 is averaged (the ratio is within
#: its noise of its plateau from about 12 collisions per grain at the mass ratio 10);
#: ``other_phi``: (mass ratio, size ratio, restitution, phi) at other volume fractions, reported
#: (INFO: how the difference at the size ratio 2 changes with the density).
HCS = {
    "full": {"cases": ((2.0, 1.0), (4.0, 1.0), (10.0, 1.0), (8.0, 2.0)), "restitution": (0.9, 0.8),
             "phi": 0.05, "n_grains": 4000, "seeds": tuple(range(1, 9)), "warmup": 20.0,
             "step": 0.5, "end": 50.0, "window": (15.0, 50.0),
             "other_phi": ((8.0, 2.0, 0.9, 0.01), (8.0, 2.0, 0.9, 0.15))},
    "quick": {"cases": ((4.0, 1.0),), "restitution": (0.8,), "phi": 0.05, "n_grains": 2000,
              "seeds": (1, 2, 3, 4), "warmup": 15.0, "step": 0.5, "end": 40.0,
              "window": (15.0, 40.0), "other_phi": ()},
}
#: Tolerances: the pair-collision frequencies against Enskog-BMCSL, the HCS ratio against
#: Garzo-Dufty (relative), and the number of statistical errors a quick-mode row may be off.
RATE_TOLERANCE, HCS_TOLERANCE, SIGMAS = 0.02, 0.03, 3.0
#: Cells per edge of the coarse-grained flow field of the homogeneity check, and the largest
#: flow energy (over its value for uncorrelated velocities) taken as homogeneous.
FLOW_CELLS, FLOW_LIMIT = 4, 2.0
PAIRS = ((0, 0), (0, 1), (1, 1))
PAIR_NAMES = ("11", "12", "22")


def binary_mixture(*, n_grains: int, size_ratio: float, mass_ratio: float | None = None,
                   restitution: float = 1.0):
    """An equimolar binary :class:`edmd.Mixture`: species 0 ("1") of radius ``size_ratio``
    times :data:`SMALL_RADIUS` and mass ``mass_ratio`` times species 1's (default: equal
    density, mass ratio size_ratio^3), species 1 ("2") of :data:`SMALL_RADIUS`, density
    :data:`DENSITY`; every pair of restitution ``restitution``, the TC rule off (tc = 0)."""
    import edmd
    mass_ratio = size_ratio**3 if mass_ratio is None else mass_ratio
    half = n_grains // 2
    big = edmd.Grains(n_grains=n_grains - half, radius=size_ratio * SMALL_RADIUS,
                      density=DENSITY * mass_ratio / size_ratio**3, restitution=restitution, tc=0.0)
    small = edmd.Grains(n_grains=half, radius=SMALL_RADIUS, density=DENSITY,
                        restitution=restitution, tc=0.0)
    return edmd.Mixture([big, small])


def box_for(mixture, phi: float):
    """The :class:`edmd.PeriodicBox` in which ``mixture`` fills the volume fraction ``phi``."""
    import edmd
    return edmd.PeriodicBox(length=(mixture.volume / phi) ** (1.0 / 3.0))


def species_properties(mixture, volume: float):
    """(number densities [1/m^3], diameters [m], masses [kg]) of the species."""
    n = np.array([g.n_grains for g in mixture.species]) / volume
    return (n, np.array([2.0 * g.radius for g in mixture.species]),
            np.array([g.mass for g in mixture.species]))


def species_temperatures(velocities, mixture) -> np.ndarray:
    """T_i = m_i <|v - V|^2>_i / 3 [J] of each species, V the centre-of-mass velocity."""
    v = np.asarray(velocities, float)
    m = mixture.per_grain("mass")
    v = v - (m[:, None] * v).sum(axis=0) / m.sum()
    index = mixture.species_index
    return np.array([g.mass * np.mean(np.sum(v[index == k] ** 2, axis=1)) / 3.0
                     for k, g in enumerate(mixture.species)])


def flow_energy_ratio(positions, velocities, mixture, length: float, cells: int = FLOW_CELLS) -> float:
    """Kinetic energy of the coarse-grained flow field over its value for uncorrelated
    velocities: about 1 in a homogeneous gas (within +-10 % or so for 64 cells of a few
    dozen grains), growing as vortices (the shear instability of a cooling gas) or clusters
    form.

    The periodic box of edge ``length`` [m] is cut into ``cells``^3 cells; a cell's flow
    energy is P_c^2 / (2 M_c), its momentum and mass (velocities relative to the centre of
    mass). For velocities uncorrelated between grains its mean is
    (3/2) sum_{i in c} m_i T_{s(i)} / M_c, T_s the temperatures of the species
    (:func:`species_temperatures`): the ratio is the sum of the first over the sum of the
    second (positions [m], velocities [m/s], ``mixture`` the :class:`edmd.Mixture`)."""
    x, v = np.asarray(positions, float), np.asarray(velocities, float)
    m = mixture.per_grain("mass")
    v = v - (m[:, None] * v).sum(axis=0) / m.sum()
    temperature = species_temperatures(v, mixture)[mixture.species_index]
    c = np.floor(np.mod(x, length) / length * cells).astype(np.int64).clip(0, cells - 1)
    key = (c[:, 0] * cells + c[:, 1]) * cells + c[:, 2]
    mass = np.bincount(key, weights=m, minlength=cells**3)
    heat = np.bincount(key, weights=m * temperature, minlength=cells**3)
    p = np.stack([np.bincount(key, weights=m * v[:, d], minlength=cells**3) for d in range(3)], axis=1)
    occupied = mass > 0
    flow = np.sum(np.sum(p[occupied] ** 2, axis=1) / (2.0 * mass[occupied]))
    return float(flow / np.sum(1.5 * heat[occupied] / mass[occupied]))


def _rates(sim, volume: float):
    """(Enskog-BMCSL collision rates Z_ij [1/(m^3 s)] at the species' temperatures now, those
    temperatures [J])."""
    t = species_temperatures(sim.velocities, sim.grains)
    return collision_rates(*species_properties(sim.grains, volume), t), t


def _per_grain_rate(z, volume: float, n_grains: int) -> float:
    """Collisions per grain per second [1/s] from the pair-kind rates Z_ij."""
    return 2.0 * float(np.sum(np.triu(z))) * volume / n_grains


def _pair_counts(sim) -> np.ndarray:
    """(3,) collisions of the kinds 11, 12, 22 since the engine was built."""
    c = np.asarray(sim.engine.species_collisions, dtype=np.int64)
    return np.array([c[i, j] for i, j in PAIRS])


def _warm_up(sim, volume: float, collisions_per_grain: float, pieces: int = 5) -> None:
    """Advance an elastic gas by about ``collisions_per_grain`` collisions per grain (the
    duration of each piece from Enskog's rate at the temperatures at its start)."""
    n = sim.grains.n_grains
    for _ in range(pieces):
        z, _ = _rates(sim, volume)
        sim.run(duration=collisions_per_grain / pieces / _per_grain_rate(z, volume, n), progress=False)


def zero_momentum_start(box, mixture, seed: int):
    """The engine's random start of ``mixture`` in ``box`` (seed ``seed``: every species with
    the same velocity distribution, so T_i proportional to m_i) with the centre-of-mass
    velocity removed, as an :class:`edmd.Simulation`. (The full check's records were made
    when the random start zeroed the mean velocity, not the momentum, of a mixture; the
    engine's start now removes the centre-of-mass velocity itself, and this one only the
    round-off left.)"""
    import edmd
    sim = edmd.Simulation(box, mixture, seed=seed)
    m = mixture.per_grain("mass")
    v = sim.velocities
    v = v - (m[:, None] * v).sum(axis=0) / m.sum()
    return edmd.Simulation(box, mixture, seed=seed, positions=sim.positions, velocities=v)


def equipartition_ratio(mixture) -> float:
    """<T_1>/<T_2> of an elastic binary mixture of N grains at rest on average (zero
    momentum) in equilibrium: (1 - m_1/M) / (1 - m_2/M), M the total mass (the microcanonical
    kinetic energy on the sphere of the mass-weighted velocities sqrt(m_i) v_i, within the
    plane of zero momentum: each grain's share is reduced by m_i/M)."""
    m = [g.mass for g in mixture.species]
    return (1.0 - m[0] / mixture.mass) / (1.0 - m[1] / mixture.mass)


def elastic_run(size_ratio: float, phi: float, n_grains: int, seed: int, warmup: float, blocks: int,
                block: float, samples: int) -> dict:
    """One elastic binary mixture (equal density) from :func:`zero_momentum_start`: after
    ``warmup`` collisions per grain, ``blocks`` blocks of about ``block`` collisions per
    grain, the species' temperatures sampled ``samples`` times in each.

    Returns arrays: ``counts`` (blocks, 3) collisions of kinds 11, 12, 22 in each block,
    ``expected`` (blocks, 3) Enskog-BMCSL's for the block (rates at the temperatures
    sampled, averaged over the block by the trapezoid rule, times its duration and the
    volume), ``T`` (blocks, samples, 2) the species' temperatures [J] at each sample,
    ``start`` (2,) those at the start, ``collisions`` the engine's total count over the blocks
    (to check the species counts against)."""
    mixture = binary_mixture(n_grains=n_grains, size_ratio=size_ratio)
    box = box_for(mixture, phi)
    volume = box.volume
    sim = zero_momentum_start(box, mixture, seed)
    start = species_temperatures(sim.velocities, mixture)
    _warm_up(sim, volume, warmup)
    counts, expected = np.zeros((blocks, 3), np.int64), np.zeros((blocks, 3))
    temperatures = np.zeros((blocks, samples, 2))
    collisions0 = sim.engine.stats["collisions"]
    for b in range(blocks):
        before = _pair_counts(sim)
        z, t = _rates(sim, volume)
        dt = block / samples / _per_grain_rate(z, volume, n_grains)
        zs = [z]
        for k in range(samples):
            sim.run(duration=dt, progress=False)
            z, temperatures[b, k] = _rates(sim, volume)
            zs.append(z)
        zmean = (0.5 * (zs[0] + zs[-1]) + sum(zs[1:-1])) / samples
        counts[b] = _pair_counts(sim) - before
        expected[b] = [zmean[i, j] * volume * dt * samples for i, j in PAIRS]
    return {"counts": counts, "expected": expected, "T": temperatures, "start": start,
            "collisions": np.array(sim.engine.stats["collisions"] - collisions0)}


def hcs_run(mass_ratio: float, size_ratio: float, restitution: float, phi: float, n_grains: int,
            seed: int, warmup: float, step: float, end: float) -> dict:
    """One freely cooling binary mixture: an elastic warm-up of ``warmup`` collisions per
    grain from a random start, then every pair of restitution ``restitution`` (TC rule off),
    zero momentum, sampled every ``step`` collisions per grain (about: each step's duration
    from Enskog's rate at its start) until ``end`` collisions per grain.

    Returns arrays per sample (the first the start of the cooling): ``s`` collisions per
    grain since the start, ``time`` [s], ``T`` (samples, 2) [J], ``counts`` (samples, 3)
    cumulative collisions of kinds 11, 12, 22, ``flow`` :func:`flow_energy_ratio`."""
    import edmd
    elastic = binary_mixture(n_grains=n_grains, size_ratio=size_ratio, mass_ratio=mass_ratio)
    box = box_for(elastic, phi)
    volume = box.volume
    warm = zero_momentum_start(box, elastic, seed)
    _warm_up(warm, volume, warmup)
    mixture = binary_mixture(n_grains=n_grains, size_ratio=size_ratio, mass_ratio=mass_ratio,
                             restitution=restitution)
    m = mixture.per_grain("mass")
    v = warm.velocities
    v = v - (m[:, None] * v).sum(axis=0) / m.sum()
    sim = edmd.Simulation(box, mixture, seed=seed, positions=warm.positions, velocities=v)
    out = {"s": [0.0], "time": [0.0], "T": [species_temperatures(sim.velocities, mixture)],
           "counts": [_pair_counts(sim)],
           "flow": [flow_energy_ratio(sim.positions, sim.velocities, mixture, box.length)]}
    t0, c0 = sim.time, out["counts"][0]
    while out["s"][-1] < end:
        z, _ = _rates(sim, volume)
        sim.run(duration=step / _per_grain_rate(z, volume, n_grains), progress=False)
        counts = _pair_counts(sim)
        out["s"].append(2.0 * float(np.sum(counts - c0)) / n_grains)
        out["time"].append(sim.time - t0)
        out["T"].append(species_temperatures(sim.velocities, mixture))
        out["counts"].append(counts)
        out["flow"].append(flow_energy_ratio(sim.positions, sim.velocities, mixture, box.length))
    return {k: np.asarray(v) for k, v in out.items()}


# -- the records ----------------------------------------------------------------------------------

#: Format of a run's record (a record of another format is not read).
RECORD_FORMAT = "mixture_kinetics record 1"
_RUNS = {"elastic": elastic_run, "hcs": hcs_run}


def plan(ctx: Context) -> list:
    """The runs of the check: (kind, parameters) with kind ``elastic`` or ``hcs``."""
    e, h = ELASTIC[ctx.mode], HCS[ctx.mode]
    runs = [("elastic", {"size_ratio": q, "phi": phi, "n_grains": e["n_grains"], "seed": s,
                         "warmup": e["warmup"], "blocks": e["blocks"], "block": e["block"],
                         "samples": e["samples"]})
            for q, phi in [(q, phi) for q in e["size_ratio"] for phi in e["phi"]] + list(e["dense"])
            for s in e["seeds"]]
    cases = [(mr, q, a, h["phi"]) for mr, q in h["cases"] for a in h["restitution"]] + list(h["other_phi"])
    runs += [("hcs", {"mass_ratio": mr, "size_ratio": q, "restitution": a, "phi": phi,
                      "n_grains": h["n_grains"], "seed": s, "warmup": h["warmup"], "step": h["step"],
                      "end": h["end"]})
             for mr, q, a, phi in cases for s in h["seeds"]]
    return runs


def identity(kind: str, parameters: dict) -> str:
    """JSON of what defines a run (stored in its record)."""
    return json.dumps({"format": RECORD_FORMAT, "kind": kind, **parameters}, sort_keys=True)


def record_path(folder, kind: str, parameters: dict):
    """A run's record: readable name and the hash of its identity."""
    import hashlib
    from pathlib import Path
    key = hashlib.sha256(identity(kind, parameters).encode()).hexdigest()[:12]
    p = parameters
    label = (f"q={p['size_ratio']:g}_phi={p['phi']:g}" if kind == "elastic" else
             f"m={p['mass_ratio']:g}_q={p['size_ratio']:g}_eps={p['restitution']:g}")
    return Path(folder) / f"{kind}_{label}_N={p['n_grains']}_seed={p['seed']}_{key}.npz"


def _compute_one(kind: str, parameters: dict, path: str) -> float:
    """Run one run into its record (checksummed, atomic); returns its CPU seconds."""
    from ._records import write_checked
    t0 = time.process_time()
    arrays = _RUNS[kind](**parameters)
    cpu = time.process_time() - t0
    write_checked(path, identity(kind, parameters), arrays, {"cpu_s": cpu})
    return cpu


def read_record(folder, kind: str, parameters: dict):
    """The record of a run (arrays and ``stats``), None if there is no valid one."""
    from ._records import read_checked
    return read_checked(record_path(folder, kind, parameters), identity(kind, parameters))


def compute(ctx: Context, runs, echo=print) -> dict:
    """Run the runs not on record yet (each record written the moment its run ends: an
    interrupted check loses only the runs in progress); returns {run label: error} of the
    runs that failed.

    The engine is compiled (or loaded) here first, so that worker processes load it from the
    on-disk cache instead of compiling it side by side; the quick mode's runs (seconds of CPU)
    run in this process, the full mode's on ``ctx.jobs`` processes."""
    import concurrent.futures as cf

    from edmd.engines import engine_class
    from edmd.engines.warmup import prepare
    from edmd.sweep import process_pool
    folder = ctx.run_dir("mixture_kinetics")
    todo = [(k, p) for k, p in runs if read_record(folder, k, p) is None]
    failed = {}
    if not todo:
        return failed
    echo(f"mixture_kinetics: {len(runs) - len(todo)} of {len(runs)} runs on record, {len(todo)} to run")
    prepare(engine_class("event"))
    todo.sort(key=lambda r: r[0] != "elastic")          # the longest runs first
    t0 = time.perf_counter()

    def report(i, kind, parameters, outcome):
        name = record_path(folder, kind, parameters).stem
        if isinstance(outcome, Exception):
            failed[name] = f"{type(outcome).__name__}: {outcome}"
            echo(f"  [{i}/{len(todo)}] {name} FAILED: {failed[name]}")
        else:
            echo(f"  [{i}/{len(todo)}] {name}: {outcome:.0f} s CPU (elapsed {time.perf_counter() - t0:.0f} s)")

    if ctx.quick or ctx.jobs <= 1 or len(todo) == 1:
        for i, (k, p) in enumerate(todo, 1):
            try:
                outcome = _compute_one(k, p, str(record_path(folder, k, p)))
            except Exception as exc:  # noqa: BLE001 - reported, the others go on
                outcome = exc
            report(i, k, p, outcome)
        return failed
    with process_pool(min(ctx.jobs, len(todo))) as pool:
        futures = {pool.submit(_compute_one, k, p, str(record_path(folder, k, p))): (k, p) for k, p in todo}
        for i, f in enumerate(cf.as_completed(futures), 1):
            report(i, *futures[f], f.exception() if f.exception() is not None else f.result())
    return failed


# -- the measurements -----------------------------------------------------------------------------

def theory_hcs_ratio(mass_ratio: float, size_ratio: float, restitution: float, phi: float,
                     chi=None) -> float:
    """Garzo-Dufty's T_1/T_2 of the equimolar mixture of :func:`binary_mixture` at volume
    fraction ``phi`` (Enskog with BMCSL's chi_ij, or ``chi`` (1: dilute))."""
    s = np.array([size_ratio, 1.0]) * 2.0 * SMALL_RADIUS
    n = np.full(2, phi / (math.pi / 6.0 * np.sum(s**3)))
    return hcs_temperature_ratio(n, s, [mass_ratio, 1.0], restitution, chi)


def measure_elastic(records) -> dict:
    """Pooled over the seeds of one size ratio and volume fraction (``records``: a list of
    elastic records): {"ratio", "ratio_err", "rates" (3,), "rates_err" (3,), "blocks",
    "collisions", "counted", "start_ratio"}: ``ratio`` <T_1>/<T_2> over all samples,
    ``rates`` the measured collisions of each pair kind over Enskog-BMCSL's, their errors
    the standard errors from the spread of the blocks (blocks of 50 collisions per grain:
    T_1/T_2 decorrelates within about 10, and block errors of 50 or more agree with the
    spread between seeds), ``start_ratio`` T_1/T_2 at the start (mean over seeds)."""
    counts = np.concatenate([r["counts"] for r in records]).astype(float)
    expected = np.concatenate([r["expected"] for r in records])
    temperatures = np.concatenate([r["T"] for r in records])        # (blocks, samples, 2)
    block_ratio = temperatures[:, :, 0].mean(axis=1) / temperatures[:, :, 1].mean(axis=1)
    nb = len(counts)
    per_block = counts / expected
    return {"ratio": float(temperatures[:, :, 0].mean() / temperatures[:, :, 1].mean()),
            "ratio_err": float(block_ratio.std(ddof=1) / math.sqrt(nb)),
            "rates": counts.sum(axis=0) / expected.sum(axis=0),
            "rates_err": per_block.std(axis=0, ddof=1) / math.sqrt(nb), "blocks": nb,
            "collisions": int(sum(int(r["collisions"]) for r in records)), "counted": int(counts.sum()),
            "start_ratio": float(np.mean([r["start"][0] / r["start"][1] for r in records]))}


def window_mean(record, window) -> tuple[float, float]:
    """(mean T_1/T_2, largest flow energy ratio) of an HCS record over the samples with
    collisions per grain s in ``window``."""
    s = record["s"]
    inside = (s >= window[0]) & (s <= window[1])
    ratio = record["T"][inside, 0] / record["T"][inside, 1]
    return float(ratio.mean()), float(record["flow"][inside].max())


def cooling_per_collision(record, window) -> float:
    """-d ln T / ds over ``window`` (least squares), T the mean temperature (T_1 + T_2)/2 of
    the equimolar mixture and s the collisions per grain."""
    s = record["s"]
    inside = (s >= window[0]) & (s <= window[1])
    t = record["T"][inside].mean(axis=1)
    return float(-np.polyfit(s[inside], np.log(t), 1)[0])


def theory_cooling_per_collision(mass_ratio, size_ratio, restitution, phi) -> float:
    """Garzo-Dufty's zeta over Enskog's collisions per grain per second in the HCS (the same
    for both species there): the decay of ln T per collision per grain, a pure number."""
    gamma = theory_hcs_ratio(mass_ratio, size_ratio, restitution, phi)
    s = np.array([size_ratio, 1.0]) * 2.0 * SMALL_RADIUS
    n = np.full(2, phi / (math.pi / 6.0 * np.sum(s**3)))
    m, t = np.array([mass_ratio, 1.0]), np.array([gamma, 1.0])
    zeta = cooling_rates(n, s, m, t, restitution)[0]
    return float(zeta / (2.0 * np.sum(np.triu(collision_rates(n, s, m, t))) / n.sum()))


def measure_hcs(records, window) -> dict:
    """Over the seeds of one HCS case: {"ratio", "ratio_err" (standard error from the spread
    of the seeds' window means), "per_seed", "flow" (the largest flow energy ratio in the
    window), "cooling" (-d ln T / ds, mean over seeds), "cooling_err", "mean_s" (s over
    the seeds' samples, for the figure), "mean_ratio"}."""
    per = np.array([window_mean(r, window) for r in records])
    cool = np.array([cooling_per_collision(r, window) for r in records])
    k = len(records)
    n = min(len(r["s"]) for r in records)
    return {"ratio": float(per[:, 0].mean()),
            "ratio_err": float(per[:, 0].std(ddof=1) / math.sqrt(k)) if k > 1 else float("nan"),
            "per_seed": per[:, 0], "flow": float(per[:, 1].max()), "cooling": float(cool.mean()),
            "cooling_err": float(cool.std(ddof=1) / math.sqrt(k)) if k > 1 else float("nan"),
            "mean_s": np.mean([r["s"][:n] for r in records], axis=0),
            "mean_ratio": np.mean([r["T"][:n, 0] / r["T"][:n, 1] for r in records], axis=0)}


# -- the figure -----------------------------------------------------------------------------------

def plot(elastic: dict, hcs: dict, phi: float, window):
    """T_1/T_2 against the mass ratio (theory and MD), its relaxation in the HCS, and the
    elastic pair-collision frequencies over Enskog-BMCSL's; returns the Figure."""
    import matplotlib.pyplot as plt
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(13.5, 4.0), layout="constrained")
    colours = {0.9: "C0", 0.8: "C3"}
    mr = np.linspace(1.0, 12.0, 111)
    for alpha in sorted({key[2] for key in hcs}, reverse=True):
        col = colours.get(alpha, "k")
        a.plot(mr, [theory_hcs_ratio(x, 1.0, alpha, phi) for x in mr], "-", color=col, lw=1,
               label=f"Garzo-Dufty, equal sizes, alpha = {alpha:g}")
        for (m_ratio, q, al), h in hcs.items():
            if al != alpha:
                continue
            marker = "o" if q == 1.0 else "s"
            a.errorbar([m_ratio], [h["ratio"]], yerr=[h["ratio_err"]], fmt=marker, color=col, ms=5,
                       mfc=col if q == 1.0 else "white", capsize=2)
            if q != 1.0:
                a.plot([m_ratio], [theory_hcs_ratio(m_ratio, q, alpha, phi)], "x", color=col, ms=7)
    a.plot([], [], "ko", ms=5, label="MD, equal sizes (bars: error of the mean)")
    a.plot([], [], "ks", mfc="white", ms=5, label="MD, size ratio 2, equal density")
    a.plot([], [], "kx", ms=7, label="Garzo-Dufty, size ratio 2")
    a.set_xlabel("mass ratio m_1 / m_2")
    a.set_ylabel("T_1 / T_2 in the homogeneous cooling state")
    a.set_title(f"equimolar binary mixture, phi = {phi:g} (1: the heavy species)", fontsize="small")
    a.legend(fontsize="x-small")
    for (m_ratio, q, alpha), h in sorted(hcs.items()):
        col = colours.get(alpha, "k")
        b.plot(h["mean_s"], h["mean_ratio"], "-" if q == 1.0 else "--", color=col, lw=0.9)
        b.axhline(theory_hcs_ratio(m_ratio, q, alpha, phi), color=col, lw=0.5, ls=":")
        b.annotate(f"{m_ratio:g}" + ("" if q == 1.0 else f" (q {q:g})"), (h["mean_s"][-1], h["mean_ratio"][-1]),
                   fontsize="xx-small", color=col, xytext=(2, 0), textcoords="offset points")
    b.axvspan(*window, color="0.9", zorder=-1, label="window of the measurement")
    b.plot([], [], "C0-", label="alpha = 0.9 (mean over seeds)")
    b.plot([], [], "C3-", label="alpha = 0.8")
    b.plot([], [], "k:", lw=0.5, label="Garzo-Dufty")
    b.set_xlabel("collisions per grain since the start of the cooling")
    b.set_ylabel("T_1 / T_2")
    b.set_title("relaxation to the HCS ratio (label: mass ratio)", fontsize="small")
    b.legend(fontsize="x-small", loc="upper left")
    x = 0
    ticks = []
    for (q, phi_e), e in sorted(elastic.items()):
        for k, name in enumerate(PAIR_NAMES):
            c.errorbar([x], [e["rates"][k]], yerr=[e["rates_err"][k]], fmt="os^"[k], color=f"C{k}",
                       ms=5, capsize=2, label=f"pair kind {name}" if x < 3 else None)
            x += 1
        ticks.append((x - 2, f"q {q:g}\nphi {phi_e:g}" + ("\n(info)" if phi_e > 0.15 else "")))
        x += 1
    c.axhspan(1 - RATE_TOLERANCE, 1 + RATE_TOLERANCE, color="0.9", zorder=-1, label="+-2 %")
    c.axhline(1.0, color="k", lw=0.6)
    c.set_xticks([t for t, _ in ticks], [lab for _, lab in ticks], fontsize="x-small")
    c.set_ylabel("measured / Enskog-BMCSL collisions")
    c.set_title("elastic mixtures: collisions of each pair kind (1 large, 2 small)", fontsize="small")
    c.legend(fontsize="x-small")
    return fig


# -- the check ------------------------------------------------------------------------------------

def run(ctx: Context) -> list[Check]:
    runs = plan(ctx)
    failed = {} if ctx.cached else compute(ctx, runs)
    folder = ctx.run_dir("mixture_kinetics")
    found = [(k, p, rec) for k, p in runs if (rec := read_record(folder, k, p)) is not None]
    rows = [Check("mixture_kinetics", "runs on record", len(found), len(runs), "all",
                  "PASS" if len(found) == len(runs) else "FAIL",
                  note="; ".join(f"{k}: {v}" for k, v in failed.items()))]
    quick = ctx.quick
    summary = {"mode": ctx.mode, "elastic": [], "hcs": []}
    # elastic mixtures
    elastic = {}
    for q, phi in dict.fromkeys((p["size_ratio"], p["phi"]) for k, p, _ in found if k == "elastic"):
        recs = [r for k, p, r in found if k == "elastic" and (p["size_ratio"], p["phi"]) == (q, phi)]
        e = elastic[(q, phi)] = measure_elastic(recs)
        label = f"elastic, sigma_1/sigma_2 = {q:g}, phi = {phi:g}"
        sigma = e["ratio_err"]
        n_grains = next(p["n_grains"] for k, p, _ in found if k == "elastic")
        expect = equipartition_ratio(binary_mixture(n_grains=n_grains, size_ratio=q))
        rows.append(Check("mixture_kinetics", f"{label}: <T_1>/<T_2>", e["ratio"], expect,
                          f"3 sigma (sigma = {sigma:.2g})",
                          "PASS" if abs(e["ratio"] - expect) <= SIGMAS * sigma else "FAIL",
                          note=(f"{len(recs)} seeds x {e['blocks'] // len(recs)} blocks of "
                                f"{ELASTIC[ctx.mode]['block']:g} collisions per grain, N = {n_grains}; "
                                f"T_1/T_2 = {e['start_ratio']:.3g} at the start; theory (1 - m_1/M) / (1 - m_2/M): "
                                "equipartition at zero momentum, M the total mass")))
        dense = (q, phi) in ELASTIC[ctx.mode]["dense"]
        for k, name in enumerate(PAIR_NAMES):
            err = e["rates_err"][k]
            tol = max(RATE_TOLERANCE, SIGMAS * err) if quick else RATE_TOLERANCE
            ok = abs(e["rates"][k] - 1.0) <= tol and (quick or SIGMAS * err < RATE_TOLERANCE)
            rows.append(Check("mixture_kinetics", f"{label}: collisions {name} / Enskog-BMCSL", e["rates"][k], 1.0,
                              (f"info (statistical error {err * 100:.2g} %)" if dense else
                               f"{tol * 100:.2g} % (statistical error {err * 100:.2g} %)"),
                              "INFO" if dense else ("PASS" if ok else "FAIL"),
                              note="beyond the asserted range of BMCSL (phi <= 0.15)" if dense else ""))
        rows.append(Check("mixture_kinetics", f"{label}: species counts / engine's collisions",
                          e["counted"] / e["collisions"], 1.0, "exact",
                          "PASS" if e["counted"] == e["collisions"] else "FAIL"))
        summary["elastic"].append({"size_ratio": q, "phi": phi,
                                   **{key: np.asarray(v).tolist() for key, v in e.items()}})
    # the homogeneous cooling state
    h = HCS[ctx.mode]
    window = h["window"]
    hcs = {}
    for case in dict.fromkeys((p["mass_ratio"], p["size_ratio"], p["restitution"], p["phi"])
                              for k, p, _ in found if k == "hcs"):
        m_ratio, q, alpha, phi = case
        recs = [r for k, p, r in found if k == "hcs" and
                (p["mass_ratio"], p["size_ratio"], p["restitution"], p["phi"]) == case]
        m = hcs[case] = measure_hcs(recs, window)
        theory = theory_hcs_ratio(m_ratio, q, alpha, phi)
        dilute = theory_hcs_ratio(m_ratio, q, alpha, phi, chi=1.0)
        rel = m["ratio"] / theory - 1.0
        err = m["ratio_err"] / theory
        tol = max(HCS_TOLERANCE, SIGMAS * err) if quick else HCS_TOLERANCE
        asserted = phi == h["phi"]
        label = (f"HCS, m_1/m_2 = {m_ratio:g}" + ("" if q == 1.0 else f" (sigma_1/sigma_2 = {q:g})")
                 + f", alpha = {alpha:g}" + ("" if asserted else f", phi = {phi:g}"))
        rows.append(Check("mixture_kinetics", f"{label}: T_1/T_2", m["ratio"], theory,
                          (f"{tol * 100:.2g} % (statistical error {err * 100:.2g} %)" if asserted else
                           f"info (statistical error {err * 100:.2g} %)"),
                          ("PASS" if abs(rel) <= tol else "FAIL") if asserted else "INFO",
                          note=(f"ratio {m['ratio'] / theory:.4f}; {len(recs)} seeds, s = {window[0]:g}-"
                                f"{window[1]:g}; dilute theory (chi = 1) {dilute:.4f}; flow energy ratio "
                                f"<= {m['flow']:.2f}")))
        zeta = theory_cooling_per_collision(m_ratio, q, alpha, phi)
        rows.append(Check("mixture_kinetics", f"{label}: -d ln T / d(collisions per grain)", m["cooling"], zeta,
                          f"info (statistical error {m['cooling_err'] / zeta * 100:.2g} %)", "INFO",
                          note=f"ratio {m['cooling'] / zeta:.4f} (Garzo-Dufty zeta over Enskog's frequency)"))
        summary["hcs"].append({"mass_ratio": m_ratio, "size_ratio": q, "restitution": alpha, "phi": phi,
                               "theory": theory, "dilute_theory": dilute, "cooling_theory": zeta,
                               **{key: np.asarray(v).tolist() for key, v in m.items()}})
    at_phi = {key[:3]: m for key, m in hcs.items() if key[3] == h["phi"]}
    if at_phi:
        worst = max(m["flow"] for m in at_phi.values())
        rows.append(Check("mixture_kinetics", "HCS homogeneous in the window: largest flow energy / thermal",
                          worst, FLOW_LIMIT, f"< {FLOW_LIMIT:g}", "PASS" if worst < FLOW_LIMIT else "FAIL",
                          note=f"phi = {h['phi']:g}; {FLOW_CELLS}^3 cells; 1 for uncorrelated velocities"))
    if elastic or hcs:
        ctx.save(plot(elastic, at_phi, h["phi"], window), "mixture_kinetics")
        from edmd.files.atomic import write_atomically
        text = json.dumps(summary, indent=1, sort_keys=True)
        write_atomically(ctx.out / f"mixture_kinetics-{ctx.mode}.json", lambda f: f.write(text.encode()))
    return rows
