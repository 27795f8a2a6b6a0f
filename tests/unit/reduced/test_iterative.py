import numpy as np
import pytest

import reduced


def test_shapes_broadcasting_and_conservation(paper_system):
    F, C = paper_system
    for noise in ("gaussian", "binomial", None):
        runs = reduced.iterate(F, C, [1000, 1100, 900, 1200], n_steps=200, n_realisations=5, noise=noise, seed=1)
        assert runs.fillings.shape == (5, 201, 4)
        totals = runs.fillings.sum(axis=2)
        assert np.allclose(totals, 4200, rtol=1e-12, atol=0)
        assert runs.fillings.min() >= 0
    binomial = reduced.iterate(F, C, [1000, 1100, 900, 1200], n_steps=50, noise="binomial", seed=1)
    assert np.array_equal(binomial.fillings, np.round(binomial.fillings))
    assert np.all(binomial.fillings.sum(axis=2) == 4200)


def test_seeded_runs_repeat_and_round_trip(tmp_path, paper_system):
    F, C = paper_system
    a = reduced.iterate(F, C, [1050] * 4, n_steps=30, n_realisations=3, seed=7)
    b = reduced.iterate(F, C, [1050] * 4, n_steps=30, n_realisations=3, seed=7)
    assert np.array_equal(a.fillings, b.fillings)
    a.save(tmp_path / "r.npz")
    c = reduced.IterationResult.load(tmp_path / "r.npz")
    assert np.array_equal(c.fillings, a.fillings) and c.noise == "gaussian" and c.seed == 7


def test_noise_free_map_converges_to_a_stable_stationary_state(paper_system):
    F, C = paper_system
    runs = reduced.iterate(F, C, [1200, 1000, 1000, 1000], n_steps=3000, noise=None)
    states = [s for s in reduced.stationary_states(F, C, 4200) if s.stable_map]
    distance = min(np.abs(runs.final[0] - s.fillings).max() for s in states)
    assert distance < 1e-6


def test_generic_flux_path_matches_the_numba_path(paper_system):
    F, C = paper_system
    generic = reduced.CallableFlux(function=F, derivative_function=F.derivative)
    for noise in ("gaussian", None):
        fast = reduced.iterate(F, C, [1200, 1000, 900, 1100], n_steps=40, n_realisations=4, noise=noise, seed=3)
        slow = reduced.iterate(generic, C, [1200, 1000, 900, 1100], n_steps=40, n_realisations=4, noise=noise, seed=3)
        assert np.allclose(fast.fillings, slow.fillings, rtol=1e-10)


def test_gaussian_and_binomial_agree_in_mean_and_variance_where_gaussian_is_valid():
    # Two compartments: the split is deterministic (c = 1), so both rules have the same
    # one-step variance n p (1 - p); n p (1 - p) ~ 100 >> 1, so the normal law is valid
    # and clipping never acts. Stationary fluctuations of a linear-ish F: compare over
    # 4000 realisations after 200 steps.
    F = reduced.CallableFlux(function=lambda n: 0.2 * n, derivative_function=lambda n: 0.2 + 0 * n)
    C = [[-1.0, 1.0], [1.0, -1.0]]
    kwargs = dict(n_steps=200, n_realisations=4000)
    gauss = reduced.iterate(F, C, [700, 300], noise="gaussian", seed=11, **kwargs).final[:, 0]
    binom = reduced.iterate(F, C, [700, 300], noise="binomial", seed=12, **kwargs).final[:, 0]
    # By symmetry both means are N/2 = 500. Compare the samples: means within 5 standard
    # errors; variances within 10 % (the relative standard error of a variance from 4000
    # draws is sqrt(2/4000) = 2.2 %, so 10 % is 4.5 of them).
    se = np.sqrt((gauss.var() + binom.var()) / gauss.size)
    assert abs(gauss.mean() - binom.mean()) < 5 * se
    assert gauss.var() == pytest.approx(binom.var(), rel=0.1)
    assert gauss.mean() == pytest.approx(500, abs=5 * se)


def test_invalid_arguments_are_named():
    F = reduced.example_paper_flux()
    with pytest.raises(ValueError, match="noise"):
        reduced.iterate(F, reduced.paper_flux_matrix(), [1] * 4, n_steps=1, noise="poisson")
    with pytest.raises(ValueError, match="n_steps"):
        reduced.iterate(F, reduced.paper_flux_matrix(), [1] * 4, n_steps=-1)


def test_generic_binomial_path_matches_the_numba_path(paper_system):
    """Both integer paths draw the same binomials from the caller's Generator, in the same order."""
    F, C = paper_system
    generic = reduced.CallableFlux(function=F, derivative_function=F.derivative)
    fast = reduced.iterate(F, C, [1200, 1000, 900, 1100], n_steps=40, n_realisations=4, noise="binomial", seed=3)
    slow = reduced.iterate(generic, C, [1200, 1000, 900, 1100], n_steps=40, n_realisations=4, noise="binomial", seed=3)
    # F differs by an ulp between the paths (vectorised exp in the kernel); a binomial draw
    # could in principle flip on it, which is why this is allclose rather than equal
    assert np.mean(fast.fillings == slow.fillings) > 0.99


def test_kernel_normals_are_the_generators_stream():
    """The kernels draw exactly ``rng.standard_normal(shape)`` from the caller's Generator."""
    from reduced import _kernels

    out = np.empty((3, 5))
    _kernels.fill_standard_normal(np.random.default_rng(4), out)
    assert np.array_equal(out, np.random.default_rng(4).standard_normal((3, 5)))


def test_vectorised_exp_matches_libm_to_an_ulp():
    from reduced import _kernels

    x = np.linspace(-700.0, 700.0, 200_001)
    out = np.empty_like(x)
    _kernels.exp_block(x, out, np.empty(x.size, np.int64))
    assert np.max(np.abs(out / np.exp(x) - 1)) <= 2.3e-16
