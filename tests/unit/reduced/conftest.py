"""Shared helpers: synthetic runs with a known escape law and flux matrix."""

import numpy as np
import pytest

import reduced


def synthetic_run(escape, C, n0, n_periods, rng, dispersion=None):
    """Fillings and transitions of grains leaving with probability escape(n), split by C.

    With ``dispersion`` (a float > 0), the escape probability of each compartment and
    period is drawn from a beta law of mean escape(n) (over-dispersed, not binomial).
    """
    C = np.asarray(C)
    K = C.shape[0]
    shares = np.clip(C, 0, None)
    n = np.array(n0, dtype=np.int64)
    fillings = [n.copy()]
    transitions = []
    for _ in range(n_periods):
        p = np.asarray(escape(n.astype(float)), dtype=float)
        if dispersion is not None:
            p = rng.beta(p * dispersion, (1 - p) * dispersion)
        leaving = rng.binomial(n, p)
        moves = np.zeros((K, K), dtype=np.int64)
        for i in range(K):
            moves[i] = rng.multinomial(leaving[i], shares[i])
            moves[i, i] = n[i] - leaving[i]
        transitions.append(moves)
        n = moves.sum(axis=0)
        fillings.append(n.copy())
    return np.array(fillings), np.array(transitions)


@pytest.fixture
def paper_system():
    return reduced.example_paper_flux(), reduced.paper_flux_matrix()


@pytest.fixture
def synthetic():
    """The :func:`synthetic_run` helper."""
    return synthetic_run
