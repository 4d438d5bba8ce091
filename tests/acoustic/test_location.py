"""Source location from picks against exact synthetic arrivals."""
from __future__ import annotations

import numpy as np
import pytest

from acoustic.location import locate, travel_times_s
from labdata.errors import InputError

V = 4000.0
# 8 sensors on a 0.3 m box around the source region
POS = {f"S{i}": np.array(p, float) for i, p in enumerate(
    [(0, 0, 0), (0.3, 0, 0), (0, 0.3, 0), (0, 0, 0.3), (0.3, 0.3, 0), (0.3, 0, 0.3),
     (0, 0.3, 0.3), (0.3, 0.3, 0.3)])}


def _picks(src, t0=1e-3, noise=0.0, rng=None):
    t = t0 + travel_times_s(src, list(POS.values()), V)
    if noise:
        t = t + rng.normal(0, noise, t.size)
    return dict(zip(POS, t))


def test_exact_picks_give_the_source_in_3d_2d_and_1d():
    src = np.array([0.11, 0.17, 0.23])
    loc = locate(_picks(src), POS, V, loss="linear")
    np.testing.assert_allclose(loc.xyz_m, src, atol=1e-7)
    assert loc.origin_s == pytest.approx(1e-3, abs=1e-10)
    assert loc.residual_rms_s < 1e-10 and not loc.outliers
    plane = np.array([0.11, 0.17, 0.0])
    loc = locate(_picks(plane), POS, V, free=(True, True, False))
    np.testing.assert_allclose(loc.xyz_m, plane, atol=1e-7)
    assert np.isnan(loc.uncertainty_m[2])
    line = np.array([0.21, 0.0, 0.0])
    loc = locate(_picks(line), POS, V, free=(True, False, False))
    assert loc.xyz_m[0] == pytest.approx(0.21, abs=1e-7)


def test_one_s_wave_pick_does_not_drag_the_robust_solution():
    src = np.array([0.11, 0.17, 0.23])
    p = _picks(src)
    p["S3"] += 50e-6                                  # an S wave taken for the P
    loc = locate(p, POS, V)
    assert np.linalg.norm(loc.xyz_m - src) < 1e-3
    assert loc.outliers == ["S3"]
    plain = locate(p, POS, V, loss="linear")
    assert np.linalg.norm(plain.xyz_m - src) > 3 * np.linalg.norm(loc.xyz_m - src)


def test_the_uncertainty_is_the_scatter_of_repeated_noisy_solutions():
    rng = np.random.default_rng(3)
    src = np.array([0.11, 0.17, 0.23])
    sols, ses = [], []
    for _ in range(120):
        loc = locate(_picks(src, noise=0.2e-6, rng=rng), POS, V, loss="linear", n_grid=9)
        sols.append(loc.xyz_m)
        ses.append(loc.uncertainty_m)
    spread = np.std(sols, axis=0)
    np.testing.assert_allclose(np.median(ses, axis=0), spread, rtol=0.3)


def test_bad_input_is_refused_with_the_reason():
    p = _picks(np.array([0.1, 0.1, 0.1]))
    with pytest.raises(InputError, match="need at least 5"):
        locate({k: p[k] for k in list(p)[:4]}, POS, V)
    with pytest.raises(InputError, match="no sensor coordinates for X9"):
        locate(p | {"X9": 1e-3}, POS, V)
    with pytest.raises(InputError, match="wave_speed_m_s"):
        locate(p, POS, -1.0)
