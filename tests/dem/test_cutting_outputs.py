"""Per-run quantities against hand calculations."""
import math

import numpy as np
import pandas as pd
import pytest

from dem.cutting.cleaning import Cleaning, clusters, external_contacts
from dem.cutting.outputs import (crack_events, dominant_frequency_hz, mse_energy_Pa, mse_thesis_Pa,
                                 removed_area_m2, rop_m_per_h, vibration)
from dem.errors import DemError


def test_removed_area_and_thesis_mse_by_hand():
    x = np.array([0.0, 1e-3, 2e-3, 3e-3])
    d = np.array([0.0, 1e-3, 1e-3, -1e-3])      # negative depth clipped to 0
    # trapezoids: 0.5e-6 + 1e-6 + 0.5e-6
    assert removed_area_m2(x, d) == pytest.approx(2.0e-6)
    f = np.array([100.0, 300.0, 300.0, 100.0])
    work = 0.2 + 0.3 + 0.2                       # N m
    assert mse_thesis_Pa(x, f, d, 0.01) == pytest.approx(work / (0.01 * 2.0e-6))
    assert math.isnan(mse_thesis_Pa(x, f, np.zeros(4), 0.01))
    assert mse_energy_Pa(7.0, 2e-6) == pytest.approx(3.5e6)


def test_rop_mapping():
    # 1 mm per cutter pass, 2 cutters per track (lab), 60 rpm: 2 mm/rev * 3600 rev/h = 7.2 m/h
    assert rop_m_per_h(1e-3, 60.0, 2) == pytest.approx(7.2)
    with pytest.raises(DemError, match="cutters_per_track"):
        rop_m_per_h(1e-3, 60.0, 0)


def test_vibration_amplitude_and_frequency_of_a_sine():
    t = np.arange(2000) * 1e-5
    # a cosine over whole periods is orthogonal to the linear detrend
    y = -1e-3 * t + 2e-5 * np.cos(2 * np.pi * 350.0 * t)
    v = vibration(t, y)
    assert v["frequency_hz"] == pytest.approx(350.0, rel=0.02)
    assert v["amplitude_m"] == pytest.approx(2e-5, rel=0.05)
    assert v["rms_m"] == pytest.approx(2e-5 / math.sqrt(2), rel=0.05)
    with pytest.raises(DemError, match="uniformly sampled"):
        dominant_frequency_hz(np.r_[t[:10], t[10:20] + 1e-4], np.zeros(20))


def test_crack_events_per_length():
    b = pd.DataFrame({"energy_J": [1.0, 2.0, 3.0, 4.0], "mode": ["tension"] * 3 + ["shear"]})
    c = crack_events(b, 0.02)
    assert c["crack_events_per_m"] == pytest.approx(200.0)
    assert c["crack_energy_J_per_m"] == pytest.approx(500.0)
    assert c["tension_fraction"] == pytest.approx(0.75)


def test_cleaning_deletes_loose_particles_and_detached_clusters():
    # particles 0-3 the bonded rock; 4 loose with one contact; 5-6 a bonded pair with
    # two contacts to the rock; 7 loose with three contacts; 8 loose, far from the tip
    x = np.array([0, 1, 2, 3, 1.5, 0.5, 1.0, 2.5, 30.0]) * 1e-3
    y = np.array([0, 0, 0, 0, 1, 1, 1.5, 1, 1]) * 1e-3
    bi, bj = np.array([0, 1, 2, 5]), np.array([1, 2, 3, 6])
    ci = np.array([4, 5, 6, 7, 7, 7, 8])
    cj = np.array([1, 0, 1, 2, 3, 1, 0])
    lab, main = clusters(9, bi, bj)
    assert lab[0] == lab[3] == main and lab[5] == lab[6] != main
    ext = external_contacts(lab, ci, cj)
    assert ext[lab[5]] == 2 and ext[lab[4]] == 1 and ext[lab[7]] == 3
    tip = (1.5e-3, 0.5e-3)
    for level, gone in ((1, {4}), (2, {4, 5, 6}), (3, {4, 5, 6, 7})):
        keep, frags = Cleaning(level, zone_m=5e-3).select_arrays(x, y, bi, bj, ci, cj, *tip)
        assert set(np.flatnonzero(~keep)) == gone
        assert sorted(len(f) for f in frags) == sorted(
            [1] * len(gone - {5, 6}) + ([2] if {5, 6} <= gone else []))


@pytest.mark.parametrize("kwargs, match", [(dict(level=4), "must be 1, 2 or 3"),
                                           (dict(zone_m=0.0), "zone_m"),
                                           (dict(every_steps=0), "every_steps")])
def test_cleaning_errors(kwargs, match):
    with pytest.raises(DemError, match=match):
        Cleaning(**kwargs)
