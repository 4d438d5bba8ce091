"""Shared, cached virtual-lab campaigns for the damper tests (generated once per session)."""
import numpy as np
import pytest

from damper.analysis import analyze_record
from labdata.virtuallab.actuator import generate_actuator_campaign

# One fixed seed per campaign, so every test sees the same records.
LINEAR_SEED = 20261213


@pytest.fixture(scope="session")
def linear_matrix():
    """The whole thesis test matrix with linear elements (linear springs, Zener rubbers) and
    the default rig: 30 dB SNR on both channels, offsets, quadratic drift, 14-bit DAQ,
    start-up ramp and amplitude shortfall. Returns (record, truth, analysis) triples."""
    out = generate_actuator_campaign(np.random.default_rng(LINEAR_SEED), size="thesis")
    return [(rec, truth, analyze_record(rec)) for rec, truth in out]
