import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import reduced


def one_hump(a):
    return reduced.CallableFlux(
        function=lambda n: n * np.exp(-n / a), derivative_function=lambda n: (1 - n / a) * np.exp(-n / a)
    )


def test_paper_flux_small_n_is_linear_with_slope_c1_plus_c2():
    F = reduced.PaperFlux(c1=0.5, c2=0.1, p=0.4, capacity=2849)
    assert F.derivative(0.0) == pytest.approx(0.6)
    assert F(1e-6) == pytest.approx(0.6e-6)


def test_paper_flux_symmetrisation_and_beyond_twice_capacity():
    F = reduced.PaperFlux(c1=0.5, c2=0.1, p=0.4, capacity=1000)
    n = np.array([200.0, 700.0])
    # p*_n = p_{2 N_m - n}
    assert np.allclose(F.escape_probability(2000 - n), F.escape_probability(n))
    # held at p_0 beyond 2 N_m, F continuous at both breakpoints
    assert F.escape_probability(5000.0) == pytest.approx(0.6)
    for b in F.breakpoints:
        assert F(b - 1e-7) == pytest.approx(F(b + 1e-7), rel=1e-8)


@settings(max_examples=50, deadline=None)
@given(st.floats(1.0, 5600.0).filter(lambda n: abs(n - 2849) > 1e-2 and abs(n - 5698) > 1e-2))
def test_paper_flux_derivative_matches_finite_difference(n):
    F = reduced.example_paper_flux()
    h = 1e-4
    assert F.derivative(n) == pytest.approx((F(n + h) - F(n - h)) / (2 * h), rel=1e-5, abs=1e-8)


def test_paper_flux_validation_names_the_parameter():
    with pytest.raises(ValueError, match="p must lie in"):
        reduced.PaperFlux(c1=0.5, c2=0.1, p=1.5, capacity=10)
    with pytest.raises(ValueError, match="c1 \\+ c2"):
        reduced.PaperFlux(c1=0.8, c2=0.4, p=0.5, capacity=10)


def test_one_humped_extremum_and_pieces():
    F = one_hump(100.0)
    assert F.extrema((0, 1000)) == pytest.approx([100.0], abs=1e-8)
    pieces = F.monotone_pieces((0, 1000))
    assert [p.increasing for p in pieces] == [True, False]


def test_example_flux_has_three_pieces_with_the_kink_minimum_at_capacity():
    F = reduced.example_paper_flux()
    extrema = F.extrema((0, 16000))
    assert len(extrema) == 2 and extrema[1] == pytest.approx(2849.0)
    assert [p.increasing for p in F.monotone_pieces((0, 16000))] == [True, False, True]


@settings(max_examples=40, deadline=None)
@given(st.floats(0.01, 0.99))
def test_inverse_round_trip_on_every_piece(fraction):
    F = reduced.example_paper_flux()
    for piece in F.monotone_pieces((0, 16000)):
        lo, hi = piece.flux_range
        phi = lo + fraction * (hi - lo)
        n = F.inverse(phi, piece)
        assert piece.lo <= n <= piece.hi
        assert F(n) == pytest.approx(phi, rel=1e-9, abs=1e-9)


def test_inverse_is_nan_outside_the_piece_range():
    F = one_hump(10.0)
    piece = F.monotone_pieces((0, 100))[0]
    assert np.isnan(F.inverse(piece.f_hi * 2, piece))


def test_sympy_flux_agrees_with_callable():
    n = sp.Symbol("n", nonnegative=True)
    F = reduced.SympyFlux(n * sp.exp(-n / 100), n)
    G = one_hump(100.0)
    x = np.linspace(0, 500, 11)
    assert np.allclose(F(x), G(x)) and np.allclose(F.derivative(x), G.derivative(x))
    assert F.extrema((0, 1000)) == pytest.approx([100.0])
    with pytest.raises(ValueError, match="free symbols"):
        reduced.SympyFlux(n * sp.Symbol("a"), n)


def test_analysis_needs_a_finite_domain():
    with pytest.raises(ValueError, match="finite"):
        one_hump(1.0).extrema()


def test_fit_recovers_known_parameters_from_synthetic_binomial_data():
    true = reduced.PaperFlux(c1=0.7, c2=0.06, p=0.4, capacity=2849.0)
    rng = np.random.default_rng(1)
    n = np.arange(20, 5000, 20)
    draws = 400
    x = rng.binomial(n[:, None], true.escape_probability(n)[:, None], size=(n.size, draws))
    mean = x.mean(axis=1)
    sigma = x.std(axis=1, ddof=1) / math.sqrt(draws)
    fit = reduced.fit_paper_flux(n, mean, sigma)
    for name in ("c1", "c2", "p", "capacity"):
        value, error = getattr(fit, name), fit.uncertainty[name]
        # 4 standard errors: a false alarm in ~1e-4 of seeds per parameter
        assert abs(value - getattr(true, name)) < 4 * error + 1e-12, (name, value, error)
    assert fit.covariance.shape == (4, 4)


def test_symbolic_homogeneous_eigenvalues_need_a_stationary_homogeneous_state():
    from reduced import symbolic

    assert len(symbolic.sum_functions(n_compartments=4)) == 15
    assert (
        symbolic.homogeneous_eigenvalues(shape=(2, 2), side=sp.Rational(46, 100), diagonal=sp.Rational(8, 100))[0] == 0
    )
    with pytest.raises(ValueError, match="not stationary"):
        symbolic.homogeneous_eigenvalues(shape=(1, 3))
