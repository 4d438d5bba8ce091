"""Test-wide settings: a headless matplotlib backend and seeded randomness."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def rng():
    """A seeded generator; tests that need several streams spawn from it."""
    return np.random.default_rng(20261213)
