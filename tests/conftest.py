"""Shared fixtures of the test suite, and hypothesis' profiles: by default the property tests
draw the same examples on every run (``derandomize``: a green suite stays green on a fresh
clone, and a failure repeats); ``python -m pytest --hypothesis-profile=explore`` draws new
random examples (the edge cases found that way become ``@example``\\ s)."""
import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=1000)
settings.load_profile("default")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
