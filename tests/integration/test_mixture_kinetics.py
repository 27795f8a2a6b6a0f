"""The kinetic-theory check of binary mixtures: its measures from synthetic records, and its
quick mode (the engine against Enskog-BMCSL and Garzo-Dufty)."""
import math

import numpy as np
import pytest

import edmd
from paper_checks.__main__ import main
from paper_checks.mixture_kinetics import (
    binary_mixture,
    equipartition_ratio,
    flow_energy_ratio,
    measure_elastic,
    measure_hcs,
    species_temperatures,
    theory_hcs_ratio,
)


def _gas(rng, n=4000, mass_ratio=8.0, temperatures=(2e-9, 1e-9)):
    """Random positions in a 1 cm box and Maxwellian velocities of given species temperatures."""
    mix = binary_mixture(n_grains=n, size_ratio=1.0, mass_ratio=mass_ratio)
    m = mix.per_grain("mass")
    t = np.asarray(temperatures)[mix.species_index]
    v = rng.normal(size=(n, 3)) * np.sqrt(t / m)[:, None]
    return mix, rng.uniform(0, 1e-2, size=(n, 3)), v


def test_species_temperatures_are_those_drawn_and_ignore_a_drift(rng):
    mix, _, v = _gas(rng)
    t = species_temperatures(v + np.array([0.3, 0.0, 0.0]), mix)
    assert t == pytest.approx([2e-9, 1e-9], rel=0.05)     # 2000 grains a species: 1.8 % errors


def test_flow_energy_ratio_is_one_without_a_flow_and_large_with_a_vortex(rng):
    mix, x, v = _gas(rng)
    assert flow_energy_ratio(x, v, mix, 1e-2) == pytest.approx(1.0, abs=0.3)
    shear = np.zeros_like(v)
    m = mix.per_grain("mass")
    speed = math.sqrt(1e-9 / m.mean())
    shear[:, 0] = speed * np.sin(2 * math.pi * x[:, 1] / 1e-2)       # a shear wave of the size of the box
    # (the temperatures are measured from the same velocities, flow included: the ratio is bounded)
    assert flow_energy_ratio(x, v + shear, mix, 1e-2) > 3.0


def test_equipartition_at_zero_momentum():
    mix = binary_mixture(n_grains=1000, size_ratio=2.0)
    # m_1 = 8 m_2, 500 grains each: M = 4500 m_2
    assert equipartition_ratio(mix) == pytest.approx((1 - 8 / 4500) / (1 - 1 / 4500), rel=1e-12)


def test_measures_from_synthetic_records():
    blocks, samples = 4, 5
    counts = np.array([[100, 300, 200]] * blocks)
    expected = np.array([[100.0, 300.0, 200.0], [100.0, 300.0, 200.0], [98.0, 303.0, 200.0],
                         [102.0, 297.0, 200.0]])
    temperatures = np.ones((blocks, samples, 2))
    temperatures[:, :, 0] = 1.02
    rec = {"counts": counts, "expected": expected, "T": temperatures, "start": np.array([8.0, 1.0]),
           "collisions": np.array(counts.sum())}
    e = measure_elastic([rec, rec])
    assert e["rates"] == pytest.approx(counts.sum(axis=0) / expected.sum(axis=0))
    assert e["ratio"] == pytest.approx(1.02) and e["ratio_err"] == 0.0 and e["blocks"] == 8
    assert e["counted"] == e["collisions"] and e["start_ratio"] == 8.0
    s = np.arange(0.0, 40.5, 0.5)
    hcs = []
    for level in (1.9, 2.1):
        t = np.ones((len(s), 2)) * np.exp(-0.1 * s)[:, None]
        t[:, 0] *= np.where(s < 10, 1.0, level)
        hcs.append({"s": s, "T": t, "flow": np.ones(len(s))})
    h = measure_hcs(hcs, (15.0, 40.0))
    assert h["ratio"] == pytest.approx(2.0) and h["ratio_err"] == pytest.approx(0.1)   # std 0.1 sqrt(2) over sqrt(2)
    assert h["cooling"] == pytest.approx(0.1) and h["flow"] == 1.0


def test_theory_of_the_check_at_its_densities():
    """The check's Garzo-Dufty values at phi = 0.05 stay within 0.5 % of the dilute ones at
    equal sizes (chi_ij all alike) and move more with a size ratio (chi_ij differ)."""
    for m in (2.0, 4.0, 10.0):
        assert theory_hcs_ratio(m, 1.0, 0.8, 0.05) == pytest.approx(theory_hcs_ratio(m, 1.0, 0.8, 0.05, chi=1.0),
                                                                   rel=5e-3)
    assert theory_hcs_ratio(10.0, 1.0, 0.8, 0.05, chi=1.0) == pytest.approx(2.059, abs=6e-4)


def test_binary_mixture_sets_the_species():
    mix = binary_mixture(n_grains=1001, size_ratio=2.0, mass_ratio=4.0, restitution=0.8)
    big, small = mix.species
    assert (big.n_grains, small.n_grains) == (501, 500) and big.radius == 2 * small.radius
    assert big.mass == pytest.approx(4 * small.mass) and big.tc == small.tc == 0.0
    assert mix.pair_table("restitution").tolist() == [[0.8, 0.8], [0.8, 0.8]]
    assert isinstance(mix, edmd.Mixture)


@pytest.mark.slow
def test_quick_mixture_kinetics_check(tmp_path):
    """The quick mode: one elastic mixture (size ratio 2, phi = 0.15, N = 2000, two seeds) and
    one HCS case (mass ratio 4, alpha = 0.8, four seeds); about 20 s after the compilation."""
    assert main(["mixture_kinetics", "--quick", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "summary_mixture_kinetics.md").read_text()
    assert "collisions 12 / Enskog-BMCSL" in text and "HCS, m_1/m_2 = 4, alpha = 0.8: T_1/T_2" in text
    assert (tmp_path / "mixture_kinetics.png").exists()
    assert (tmp_path / "mixture_kinetics-quick.json").exists()


def test_one_inelastic_collision_of_unequal_grains_is_the_textbook_one():
    """A grain of mass 8 m and radius 2 R meets one of m and R obliquely: after the only
    collision v_1' = v_1 - mu_21 (1 + alpha)(g.n) n and v_2' = v_2 + mu_12 (1 + alpha)(g.n) n
    (n the unit vector from 1 to 2 at contact, g = v_1 - v_2, mu_ij = m_i / (m_i + m_j)),
    the rule the Garzo-Dufty cooling rates average: the HCS differences of the check are not the
    collision rule's."""
    mix = binary_mixture(n_grains=2, size_ratio=2.0, mass_ratio=8.0, restitution=0.7)
    r, m = mix.per_grain("radius"), mix.per_grain("mass")
    x = np.array([[0.02, 0.025, 0.025], [0.03, 0.0253, 0.0251]])
    v = np.array([[0.3, 0.05, -0.02], [-0.5, 0.1, 0.0]])
    sim = edmd.Simulation(edmd.PeriodicBox(length=0.05), mix, positions=x, velocities=v, seed=1)
    sim.run(duration=0.02, progress=False)
    assert sim.engine.species_collisions.tolist() == [[0, 1], [1, 0]]
    dx, dv = x[1] - x[0], v[1] - v[0]
    a, b, c = dv @ dv, 2 * dx @ dv, dx @ dx - r.sum() ** 2
    t = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)          # contact time
    n = (dx + dv * t) / np.linalg.norm(dx + dv * t)
    gn = (v[0] - v[1]) @ n
    expected = [v[0] - m[1] / m.sum() * 1.7 * gn * n, v[1] + m[0] / m.sum() * 1.7 * gn * n]
    assert sim.velocities == pytest.approx(np.array(expected), abs=1e-14)
