"""Test-wide settings: a headless matplotlib backend and seeded randomness."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
# The suite runs on every core at once (pytest-xdist) and times nothing: OpenMP threads
# that wait should sleep at once rather than spin (dem.jit's default spins for speed on
# an idle machine; on an oversubscribed one spinning threads take each other's cores).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def rng():
    """A seeded generator; tests that need several streams spawn from it."""
    return np.random.default_rng(20261213)


# ---------------------------------------------------------------------------
# The measured public corpus (../shared/real beside the checkout; read-only).
# Tests read the files in place, never from a copy in the repository, and skip
# with a clear reason where the folder is absent. BITROCK_REAL_DATA overrides.
# ---------------------------------------------------------------------------
from pathlib import Path  # noqa: E402

REAL_DATA = Path(os.environ.get(
    "BITROCK_REAL_DATA",
    Path(__file__).resolve().parents[1].parent / "shared" / "real"))

needs_real = pytest.mark.skipif(
    not (REAL_DATA / "README.md").is_file(),
    reason=f"the measured corpus ../shared/real is absent (looked in {REAL_DATA}; "
           "set BITROCK_REAL_DATA to its path)")


@pytest.fixture
def real_data():
    """Path of ../shared/real (read-only); skips when the corpus is absent."""
    if not (REAL_DATA / "README.md").is_file():
        pytest.skip(f"the measured corpus ../shared/real is absent (looked in {REAL_DATA})")
    return REAL_DATA


# Hypothesis: CI runs a fixed, derandomized set of examples so that a green run is
# reproducible; a developer's run explores new random examples (the default).
from hypothesis import settings as _hyp_settings  # noqa: E402

_hyp_settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    _hyp_settings.load_profile("ci")
