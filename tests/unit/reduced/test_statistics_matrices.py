import numpy as np
import pytest

import reduced


def test_eq10_is_the_normalised_2x2_lattice_and_its_last_row_is_fixed():
    C = reduced.paper_flux_matrix()
    assert np.allclose(C[3], [0.08, 0.46, 0.46, -1.0])
    assert np.allclose(C, reduced.lattice_flux_matrix(shape=(2, 2), side=0.46, diagonal=0.08))


def test_lattice_matrices_conserve_grains_and_follow_the_index_convention():
    C = reduced.lattice_flux_matrix(shape=(3, 3), side=0.46, diagonal=0.08)
    assert np.allclose(C.sum(axis=1), 0) and np.allclose(np.diag(C), -1)
    # corner 0: sides 1 and 3, diagonal 4
    assert C[0, 1] == pytest.approx(0.46 / 1.0) and C[0, 4] == pytest.approx(0.08)
    # centre 4: 4 sides and 4 diagonals
    assert C[4, 1] == pytest.approx(0.46 / (4 * 0.54))
    row = reduced.lattice_flux_matrix(shape=(1, 3), side=1.0, diagonal=0.5)
    assert np.allclose(row, [[-1, 1, 0], [0.5, -1, 0.5], [0, 1, -1]])


def test_flux_matrix_validation():
    with pytest.raises(ValueError, match="sum to 0"):
        reduced.validate_flux_matrix([[-1, 0.5], [1, -1]])


def test_statistics_accept_a_true_binomial_and_reject_an_overdispersed_law(synthetic):
    C = [[-1, 1], [1, -1]]
    rng = np.random.default_rng(3)
    escape = lambda n: 0.3 + 0 * n  # noqa: E731
    fillings, transitions = synthetic(escape, C, [40, 40], 4000, rng)
    stats = reduced.flux_statistics(fillings, transitions)
    common = stats.n_observations > 200
    assert np.allclose(stats.escape_probability[common], 0.3, atol=0.02)
    assert stats.binomial_test(min_observations=200).total_pvalue > 1e-3
    fillings, transitions = synthetic(escape, C, [40, 40], 4000, rng, dispersion=5.0)
    test = reduced.flux_statistics([fillings], [transitions]).binomial_test(min_observations=200)
    assert test.total_pvalue < 1e-6


def test_statistics_check_consistency_and_round_trip(tmp_path, synthetic):
    fillings, transitions = synthetic(
        lambda n: 0.2 + 0 * n, reduced.paper_flux_matrix(), [30] * 4, 50, np.random.default_rng(0)
    )
    with pytest.raises(ValueError, match="must equal fillings"):
        reduced.flux_statistics(fillings + 1, transitions)
    stats = reduced.flux_statistics(fillings, transitions)
    assert stats.n_observations.sum() == 50 * 4
    stats.save(tmp_path / "s.npz")
    again = reduced.FluxStatistics.load(tmp_path / "s.npz")
    assert np.array_equal(again.mean_outflow, stats.mean_outflow)


def test_flux_matrix_estimate_recovers_known_matrix_within_error_bars(synthetic):
    C = reduced.paper_flux_matrix()
    runs = [synthetic(lambda n: 0.25 + 0 * n, C, [200] * 4, 300, np.random.default_rng(seed))[1] for seed in range(2)]
    estimate = reduced.estimate_flux_matrix(runs)
    off = ~np.eye(4, dtype=bool)
    # 4.5 standard errors over 12 entries: a false alarm in ~1e-4 of seeds
    assert np.all(np.abs(np.asarray(estimate) - C)[off] < 4.5 * estimate.standard_error[off])
    assert np.allclose(np.asarray(estimate).sum(axis=1), 0)
