"""The binary-mixture kinetic theory of ``paper_checks.mixture_kinetics``: BMCSL contact values,
Enskog pair-collision rates and the Garzo-Dufty HCS temperature ratio.

Reference values: ``docs/literature_mixtures.md`` (tables 1b and 2b, computed there from the
same formulas with an independent script; the BMCSL formula is the one of two public codes
cited there); the one-species limits are Carnahan-Starling, Enskog's frequency
4 n sigma^2 chi sqrt(pi T / m) and the Haff cooling rate.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from paper_checks.mixture_kinetics import (
    carnahan_starling,
    collision_rates,
    contact_values,
    cooling_rates,
    haff_cooling_rate,
    hcs_temperature_ratio,
    volume_fraction,
)


def _densities(phi, diameters, fractions):
    """Number densities [1/m^3] of a mixture of volume fraction ``phi`` and number fractions."""
    s, x = np.asarray(diameters, float), np.asarray(fractions, float)
    total = phi / (math.pi / 6 * np.sum(x * s**3))
    return total * x


@pytest.mark.parametrize("phi", [0.0, 0.05, 0.1, 0.3, 0.5])
def test_bmcsl_of_one_species_is_carnahan_starling(phi):
    sigma = 1e-3
    n = phi / (math.pi / 6 * sigma**3)
    assert contact_values([n], [sigma])[0, 0] == pytest.approx(carnahan_starling(phi), rel=1e-13)
    # a species split in two is the same fluid
    assert contact_values([n / 3, 2 * n / 3], [sigma, sigma]) == pytest.approx(
        np.full((2, 2), carnahan_starling(phi)), rel=1e-13)


def test_carnahan_starling_value():
    assert carnahan_starling(0.1) == pytest.approx(1.30316, abs=5e-6)   # literature file, 2b


@pytest.mark.parametrize("phi, expected", [(0.05, (1.0992, 1.1150, 1.1468)),
                                           (0.10, (1.2161, 1.2520, 1.3253)),
                                           (0.20, (1.5225, 1.6187, 1.8191)),
                                           (0.30, (1.9793, 2.1808, 2.6109))])
def test_bmcsl_values_of_the_literature_table(phi, expected):
    """Equimolar, sigma_2 / sigma_1 = 2 (docs/literature_mixtures.md, table of 2b)."""
    s = [1e-3, 2e-3]
    chi = contact_values(_densities(phi, s, [0.5, 0.5]), s)
    assert (chi[0, 0], chi[0, 1], chi[1, 1]) == pytest.approx(expected, abs=6e-5)
    assert volume_fraction(_densities(phi, s, [0.5, 0.5]), s) == pytest.approx(phi)


@settings(max_examples=60, deadline=None)
@given(phi=st.floats(0.0, 0.5), ratio=st.floats(0.2, 5.0), x=st.floats(0.05, 0.95))
def test_contact_values_symmetric_ordered_and_above_one(phi, ratio, x):
    s = [1e-3, ratio * 1e-3]
    chi = contact_values(_densities(phi, s, [x, 1 - x]), s)
    assert chi[0, 1] == chi[1, 0]
    assert np.all(chi >= 1.0 - 1e-15)
    # larger pairs have larger contact values (D_ij grows with both diameters)
    small, large = (0, 1) if ratio >= 1 else (1, 0)
    assert chi[small, small] <= chi[0, 1] + 1e-12 <= chi[large, large] + 2e-12


def test_contact_values_reject_an_impossible_volume_fraction():
    with pytest.raises(ValueError, match="volume fraction"):
        contact_values([1e12], [2e-3])


def test_enskog_rate_of_one_species():
    """2 Z / n is Enskog's frequency per grain, 4 n sigma^2 chi sqrt(pi T / m)."""
    n, sigma, m, t = 1e8, 1e-3, 2e-6, 3e-9
    phi = volume_fraction([n], [sigma])
    z = collision_rates([n], [sigma], [m], [t])[0, 0]
    enskog = 4 * n * sigma**2 * carnahan_starling(phi) * math.sqrt(math.pi * t / m)
    assert 2 * z / n == pytest.approx(enskog, rel=1e-13)


def test_enskog_rates_of_a_species_split_in_two_add_up():
    """Labelling a third of the grains '1' changes nothing: Z_11 + Z_12 + Z_22 = Z, and each
    kind gets its share x_i x_j (2 for unlike pairs)."""
    n, sigma, m, t = 1e8, 1e-3, 2e-6, 3e-9
    z = collision_rates([n], [sigma], [m], [t])[0, 0]
    zz = collision_rates([n / 3, 2 * n / 3], [sigma] * 2, [m] * 2, [t] * 2)
    assert zz[0, 0] + zz[0, 1] + zz[1, 1] == pytest.approx(z, rel=1e-13)
    assert (zz[0, 0], zz[0, 1], zz[1, 1]) == pytest.approx((z / 9, 4 * z / 9, 4 * z / 9), rel=1e-13)


def test_unlike_rate_with_unequal_temperatures():
    """Z_12 = n_1 n_2 sigma_12^2 chi_12 sqrt(8 pi (T_1/m_1 + T_2/m_2)), dilute (chi = 1):
    equal temperatures give the reduced mass's sqrt(8 pi T / m_12)."""
    n, s, m, t = [1e7, 2e7], [1e-3, 3e-3], [1e-6, 5e-6], [2e-9, 2e-9]
    z = collision_rates(n, s, m, t, chi=1.0)
    m12 = m[0] * m[1] / (m[0] + m[1])
    assert z[0, 1] == z[1, 0] == pytest.approx(n[0] * n[1] * 2e-3**2 * math.sqrt(8 * math.pi * t[0] / m12))
    z_hot = collision_rates(n, s, m, [8e-9, 2e-9], chi=1.0)
    assert z_hot[0, 1] / z[0, 1] == pytest.approx(math.sqrt((8 / 1 + 2 / 5) / (2 / 1 + 2 / 5)))


@pytest.mark.parametrize("alpha", [1.0, 0.9, 0.5])
def test_cooling_rate_of_one_species_is_haff(alpha):
    n, sigma, m, t = 3e7, 1e-3, 1e-6, 4e-9
    phi = volume_fraction([n], [sigma])
    zeta = cooling_rates([n], [sigma], [m], [t], alpha)[0]
    haff = 4 / 3 * math.sqrt(math.pi) * (1 - alpha**2) * n * carnahan_starling(phi) * sigma**2 * math.sqrt(t / m)
    assert zeta == pytest.approx(haff, rel=1e-12, abs=1e-300)
    assert haff_cooling_rate(n, sigma, m, t, alpha) == pytest.approx(haff, rel=1e-13)
    # two labels of the same grains cool alike, at the one-species rate
    zz = cooling_rates([n / 4, 3 * n / 4], [sigma] * 2, [m] * 2, [t] * 2, alpha)
    assert zz == pytest.approx([haff, haff], rel=1e-12, abs=1e-300)


def test_cooling_rates_conserve_energy_when_elastic():
    """alpha = 1: what one species loses the other gains, sum_i n_i T_i zeta_i = 0, and the
    hotter species cools."""
    n, s, m, t = [2e7, 1e7], [1e-3, 2e-3], [1e-6, 8e-6], [1e-9, 3e-9]
    zeta = cooling_rates(n, s, m, t, 1.0)
    assert n[0] * t[0] * zeta[0] + n[1] * t[1] * zeta[1] == pytest.approx(0.0, abs=1e-12 * n[0] * t[0] * abs(zeta[0]))
    assert zeta[1] > 0 > zeta[0]


def test_total_dissipation_is_the_collision_rate_times_the_mean_loss():
    """sum_i (3/2) n_i T_i zeta_i = sum over pair kinds of Z_ij times the mean energy lost
    per collision, (1 - alpha^2) m_ij (T_i/m_i + T_j/m_j) (m_ij the reduced mass): two
    routes through the same Maxwellian averages."""
    n, s, m, t, alpha = [2e7, 1e7], [1e-3, 2e-3], [1e-6, 8e-6], [1e-9, 3e-9], 0.7
    zeta = cooling_rates(n, s, m, t, alpha)
    z = collision_rates(n, s, m, t)
    loss = 0.0
    for i in range(2):
        for j in range(i, 2):
            mij = m[i] * m[j] / (m[i] + m[j])
            loss += z[i, j] * (1 - alpha**2) * mij * (t[i] / m[i] + t[j] / m[j])
    assert sum(1.5 * n[i] * t[i] * zeta[i] for i in range(2)) == pytest.approx(loss, rel=1e-12)


@pytest.mark.parametrize("alpha, expected", [(0.95, (1.029, 1.075, 1.097, 1.213)),
                                             (0.90, (1.060, 1.157, 1.205, 1.464)),
                                             (0.80, (1.126, 1.341, 1.452, 2.059)),
                                             (0.50, (1.370, 2.069, 2.432, 4.342))])
def test_hcs_ratio_of_the_literature_table(alpha, expected):
    """Table 1b of docs/literature_mixtures.md: equal diameters, equimolar, dilute (chi = 1),
    T_1/T_2 at m_1/m_2 = 2, 4, 5, 10."""
    got = [hcs_temperature_ratio([1.0, 1.0], [1.0, 1.0], [r, 1.0], alpha, chi=1.0) for r in (2, 4, 5, 10)]
    assert got == pytest.approx(expected, abs=6e-4)


def test_hcs_ratio_at_equal_density_and_size_ratio_two():
    """The same table: sigma_1/sigma_2 = 2 at equal material density (m_1/m_2 = 8)."""
    got = [hcs_temperature_ratio([1.0, 1.0], [2.0, 1.0], [8.0, 1.0], a, chi=1.0) for a in (0.95, 0.8)]
    assert got == pytest.approx([1.086, 1.382], abs=6e-4)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(0.05, 0.95), phi=st.floats(0.0, 0.3), alpha=st.floats(0.3, 1.0))
def test_hcs_ratio_of_identical_species_is_one(x, phi, alpha):
    n = _densities(phi, [1e-3, 1e-3], [x, 1 - x]) if phi > 0 else [x, 1 - x]
    assert hcs_temperature_ratio(n, [1e-3, 1e-3], [1e-6, 1e-6], alpha) == pytest.approx(1.0, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(mass=st.floats(0.1, 20.0), size=st.floats(0.5, 2.0), x=st.floats(0.1, 0.9),
       alpha=st.floats(0.5, 0.99))
def test_hcs_ratio_swaps_with_the_labels_and_makes_the_rates_equal(mass, size, x, alpha):
    s, m = [size * 1e-3, 1e-3], [mass * 1e-6, 1e-6]
    n = _densities(0.05, s, [x, 1 - x])
    gamma = hcs_temperature_ratio(n, s, m, alpha)
    swapped = hcs_temperature_ratio(n[::-1], s[::-1], m[::-1], alpha)
    assert gamma * swapped == pytest.approx(1.0, rel=1e-9)
    zeta = cooling_rates(n, s, m, [gamma * 1e-9, 1e-9], alpha)
    assert zeta[0] == pytest.approx(zeta[1], rel=1e-9)
    # the heavier species is the hotter one at equal sizes
    if size == 1.0:
        assert (gamma - 1) * (mass - 1) >= 0


def test_hcs_ratio_depends_on_the_composition_not_the_density_at_fixed_chi():
    s, m = [1e-3, 1e-3], [4e-6, 1e-6]
    a = hcs_temperature_ratio([1e6, 3e6], s, m, 0.8, chi=1.0)
    b = hcs_temperature_ratio([1e9, 3e9], s, m, 0.8, chi=1.0)
    c = hcs_temperature_ratio([3e6, 1e6], s, m, 0.8, chi=1.0)
    assert a == pytest.approx(b, rel=1e-12) and abs(a - c) > 1e-3


def test_hcs_ratio_is_for_two_species():
    with pytest.raises(ValueError, match="binary"):
        hcs_temperature_ratio([1.0], [1.0], [1.0], 0.8)
