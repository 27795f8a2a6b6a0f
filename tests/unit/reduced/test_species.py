"""The model of several species: flux laws, the iterative model, stationary states, and the
continuation's fold, branch and Hopf points on systems where they are known in closed form."""
import math

import numpy as np
import pytest

import reduced
from reduced.species import (
    EggersMixtureFlux,
    SpeciesFlux,
    continue_species,
    limit_cycle,
    refine_species_state,
    species_iterate,
    species_jacobian,
    species_rates,
)

PAIR = np.array([[-1.0, 1.0], [1.0, -1.0]])        # two compartments exchanging everything


def _clock(p, c=1e-3):
    """A two-species, two-compartment law whose symmetric state (50, 50 in each) has the
    linearisation -2 [[1 - p, -1], [1, 1 - p]]: eigenvalues -2 (1 - p) -+ 2i, a Hopf point at
    p = 1 with angular frequency 2 (period pi); the cubic terms make it supercritical, the
    limit cycle's radius sqrt(4 (p - 1) / (3 c)) near onset (the averaged normal form
    r' = 2 (p - 1) r - (3/2) c r^3)."""
    def F(n):
        a, b = n[..., 0], n[..., 1]
        return np.stack([(1 - p) * a - b + c * (a - 50) ** 3,
                         a + (1 - p) * b + c * (b - 50) ** 3], axis=-1)
    return SpeciesFlux(F, 2, description=f"clock p={p}")


def test_hopf_point_frequency_and_limit_cycle_are_the_normal_forms():
    branch = continue_species(_clock, PAIR, np.full((2, 2), 50.0), (0.5, 1.5), name="p")
    hopf = [q for q in branch.special if q.kind == "hopf"]
    assert len(hopf) == 1 and len(branch.special) == 1
    assert hopf[0].parameter == pytest.approx(1.0, abs=1e-8)
    assert hopf[0].frequency == pytest.approx(2.0, rel=1e-8)
    assert hopf[0].period == pytest.approx(math.pi, rel=1e-8)
    assert branch.stable[branch.parameter < 0.99].all() and not branch.stable[branch.parameter > 1.01].any()
    cycle = limit_cycle(_clock(1.01), PAIR, np.full((2, 2), 50.0) + [[1, 0], [-1, 0]],
                        duration=400, transient=300)
    assert cycle.period == pytest.approx(math.pi, rel=1e-3)
    np.testing.assert_allclose(cycle.amplitude, math.sqrt(4 * 0.01 / (3e-3)), rtol=2e-3)
    with pytest.raises(ValueError, match="settles"):
        limit_cycle(_clock(0.9), PAIR, np.full((2, 2), 50.0) + [[1, 0], [-1, 0]], duration=400,
                    transient=300)


def test_fold_of_an_asymmetric_branch():
    """One species, F(n) = -p x + x^3 - e x^5 (x = n - 50): the asymmetric states of two
    compartments have p = x^2 - e x^4, which turns back at p = 1/(4 e), x^2 = 1/(2 e)."""
    e = 0.01

    def law(p):
        return SpeciesFlux(lambda n: -p * (n - 50) + (n - 50) ** 3 - e * (n - 50) ** 5, 1)
    x = math.sqrt((1 - math.sqrt(1 - 4 * e * 5)) / (2 * e))
    branch = continue_species(law, PAIR, np.array([[50 + x], [50 - x]]), (5, 30))
    (fold,) = branch.special
    assert fold.kind == "fold" and fold.parameter == pytest.approx(25.0, rel=1e-7)
    assert fold.fillings[0, 0] - 50 == pytest.approx(math.sqrt(50), rel=1e-5)
    assert branch.parameter.max() == pytest.approx(25.0, rel=1e-3)


def test_branch_point_where_eggers_flux_peaks():
    """The symmetric state of two compartments loses stability where F'(N/2) = 0: for Eggers'
    A n^2 exp(-B n^2) at B = 1 / (N/2)^2."""
    branch = continue_species(lambda B: EggersMixtureFlux([0.1], [B], [1.0]), PAIR,
                              np.full((2, 1), 50.0), (2e-4, 6e-4))
    (point,) = branch.special
    assert point.kind == "branch" and point.parameter == pytest.approx(1 / 2500, rel=1e-7)


def test_eggers_mixture_flux_and_its_derivatives():
    F = EggersMixtureFlux([0.2, 0.1], [3e-4, 5e-4], [1.0, 2.0])
    n = np.array([[40.0, 10.0], [5.0, 30.0]])
    m = n @ np.array([1.0, 2.0])
    np.testing.assert_allclose(F(n), np.array([0.2, 0.1]) * n * m[:, None]
                               * np.exp(-np.array([3e-4, 5e-4]) * m[:, None] ** 2))
    numeric = SpeciesFlux(F._flux, 2)
    np.testing.assert_allclose(F.jacobian(n), numeric.jacobian(n), rtol=1e-6)
    one = EggersMixtureFlux([0.1], [4e-4], [1.0])
    eggers = reduced.EggersFlux(a=0.1, b=4e-4)
    np.testing.assert_allclose(one(np.array([[30.0], [70.0]]))[:, 0], eggers(np.array([30.0, 70.0])))


def test_iterative_model_conserves_each_species_and_follows_the_rates():
    F = EggersMixtureFlux([0.02, 0.01], [2e-4, 3e-4], [1.0, 1.5])
    C = reduced.paper_flux_matrix()
    n0 = np.array([[30.0, 5.0], [10.0, 20.0], [40.0, 0.0], [20.0, 15.0]])
    det = species_iterate(F, C, n0, 3)
    np.testing.assert_allclose(det[0, 1], n0 + species_rates(F, C, n0))    # one Euler step
    np.testing.assert_allclose(det.sum(axis=2), np.broadcast_to(n0.sum(axis=0), (1, 4, 2)))
    ints = species_iterate(F, C, np.stack([n0] * 50), 40, noise="binomial", seed=1)
    assert (ints == np.rint(ints)).all() and (ints >= 0).all()
    assert (ints.sum(axis=2) == n0.sum(axis=0)).all()
    # the mean outflow of the integer model is the law's: one step from n0, many realisations
    step = species_iterate(F, C, np.stack([n0] * 4000), 1, noise="binomial", seed=2)[:, 1]
    np.testing.assert_allclose(step.mean(axis=0), n0 + species_rates(F, C, n0), atol=0.15)


def test_stationary_state_and_its_jacobian():
    """A state with one compartment crowded by species 0: Newton lands on C^T F = 0 with each
    total kept; the restricted Jacobian's eigenvalues are those of the full one but the S
    zeros of conservation."""
    F = EggersMixtureFlux([0.1, 0.1], [1e-3, 1e-3], [1.0, 1.0])
    state = refine_species_state(F, PAIR, np.array([[60.0, 10.0], [5.0, 15.0]]))
    np.testing.assert_allclose(state.sum(axis=0), [65.0, 25.0])
    np.testing.assert_allclose(species_rates(F, PAIR, state), 0.0, atol=1e-9)
    full = np.sort_complex(np.linalg.eigvals(species_jacobian(F, PAIR, state, restricted=False)))
    part = np.sort_complex(np.linalg.eigvals(species_jacobian(F, PAIR, state)))
    np.testing.assert_allclose(np.sort_complex(np.concatenate([part, [0, 0]])), full, atol=1e-9)


def test_measured_outflows_give_back_the_law():
    """The integer model drawn from a known law (four compartments, two species, 60
    realisations x 400 periods): the outflows measured from its fillings and transitions (as
    from an MD run's species_fillings and species_transitions), binned and fitted, give back
    the law's parameters within four standard errors."""
    from reduced.species import fit_eggers_mixture_flux, species_outflows
    law = EggersMixtureFlux([4e-3, 2e-3], [6e-5, 9e-5], [1.0, 1.8])
    C = reduced.paper_flux_matrix()
    rng = np.random.default_rng(3)
    n0 = np.stack([rng.multinomial(80, [0.25] * 4) for _ in range(2)], axis=-1)   # (K, S)
    fillings, moves = species_iterate(law, C, np.stack([n0] * 60), 400, noise="binomial", seed=4,
                                      transitions=True)
    np.testing.assert_array_equal(moves.sum(axis=3), fillings[:, :-1])       # from j
    np.testing.assert_array_equal(moves.sum(axis=2), fillings[:, 1:])        # into k
    obs = species_outflows(list(fillings.astype(np.int64)), list(moves))
    np.testing.assert_allclose(obs.x.mean(axis=0), law(obs.n).mean(axis=0), rtol=0.02)
    fit, err, chi2 = fit_eggers_mixture_flux(obs, [np.arange(0, 161, 10)] * 2)
    for got, want, e in ((fit.a, law.a, err["a"]), (fit.b, law.b, err["b"]),
                         (fit.w[1:], law.w[1:], err["weights"][1:])):
        assert np.all(np.abs(got - want) < 4 * e), (got, want, e)
    assert chi2 < 3


def test_a_table_of_measured_outflows_is_the_law_where_it_was_measured():
    """Outflows drawn from a known law (the integer model, as above): the table built from
    them follows the law to a few per cent inside the observed fillings, is zero for a species
    with no grain, and keeps the nearest bin's outflow per grain outside."""
    from reduced.species import TabulatedSpeciesFlux, species_outflows
    law = EggersMixtureFlux([4e-3, 2e-3], [6e-5, 9e-5], [1.0, 1.8])
    C = reduced.paper_flux_matrix()
    rng = np.random.default_rng(5)
    n0 = np.stack([rng.multinomial(80, [0.25] * 4) for _ in range(2)], axis=-1)
    fillings, moves = species_iterate(law, C, np.stack([n0] * 60), 400, noise="binomial", seed=6,
                                      transitions=True)
    obs = species_outflows(list(fillings.astype(np.int64)), list(moves))
    table = TabulatedSpeciesFlux.from_outflows(obs, [np.arange(0, 161, 10)] * 2, min_count=50)
    inside = np.array([[20.0, 20.0], [30.0, 15.0], [15.0, 30.0]])
    np.testing.assert_allclose(table(inside), law(inside), rtol=0.08)
    assert table(np.array([0.0, 25.0]))[0] == 0.0
    far = np.array([1000.0, 0.0])
    nearest = int(np.argmin(np.linalg.norm(table.centres - far, axis=1)))
    assert table(far)[0] == pytest.approx(1000.0 * table.per_grain[nearest, 0])
    assert table.jacobian(inside).shape == (3, 2, 2)
