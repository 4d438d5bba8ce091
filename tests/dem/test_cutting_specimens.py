"""Shipped cutting specimens: the registry, the graded specimen's grading, and
`build_run` choosing a specimen by name."""
import copy

import numpy as np
import pytest

from dem.cutting.build import SPECIMENS, build_run, shipped_specimen
from dem.cutting.config import DEFAULT_RUN
from dem.cutting.specimens import load_specimen, regenerate_specimen, specimen_settings
from dem.errors import DemError

GRADED = "ledgerwood_graded_seed0"


@pytest.fixture(scope="module")
def graded():
    return load_specimen(GRADED)


def test_registry_names_and_settings():
    assert {"ledgerwood_seed0", GRADED} <= set(SPECIMENS)
    s = specimen_settings(GRADED)
    assert s.graded and s.fine_factor == 3.0 and s.fine_layer_m == pytest.approx(4e-3)
    assert not specimen_settings("ledgerwood_seed0").graded
    with pytest.raises(DemError, match="name='nope' is not a shipped specimen"):
        load_specimen("nope")


def test_graded_specimen_grading(graded):
    s = specimen_settings(GRADED)
    assert (graded.width_m, graded.height_m) == (s.width_m, s.height_m)
    y, r = graded.positions_m[:, 1], graded.radii_m
    split = s.height_m - s.fine_layer_m
    top, body = y > split + s.r_max_m, y < split - 2 * s.r_max_m
    # the cutting zone: radii 3x finer than the body's, the same ratio 1.8
    assert np.quantile(r[top], 0.97) <= 1.1 * s.r_min_fine_m * s.radius_ratio
    assert np.quantile(r[top], 0.03) >= 0.95 * s.r_min_fine_m
    assert r[body].min() >= 0.9 * s.r_min_m
    assert np.median(r[body]) / np.median(r[top]) == pytest.approx(3.0, rel=0.1)
    # the fine layer holds (1 - n) W h_f of solid area (n = 0.16)
    fine = r < 0.9 * s.r_min_m
    area = np.sum(np.pi * r[fine] ** 2)
    assert area == pytest.approx((1 - s.porosity) * s.width_m * s.fine_layer_m, rel=0.05)
    # bonded across the interface (as in the bulk, not a weak plane)
    b = graded.bonds
    cross = np.count_nonzero(fine[b[:, 0]] != fine[b[:, 1]])
    assert cross >= s.width_m / (2 * s.r_max_m)


@pytest.mark.slow
def test_shipped_graded_specimen_regenerates_bit_for_bit(graded):
    assert regenerate_specimen(GRADED).sha256 == graded.sha256


def _cfg(**specimen):
    cfg = copy.deepcopy(DEFAULT_RUN)
    cfg["specimen"].update(specimen)
    cfg["run"]["depth_mm"] = 0.5
    cfg["cutter"]["second"] = "up"
    return cfg


def test_build_run_uses_the_named_specimen(graded):
    run, dist, mat = build_run(_cfg(name=GRADED, layer_mm=5.0, cutter_width_mm=10.0))
    keep = graded.positions_m[:, 1] > graded.height_m - 5e-3
    assert run.state.n == int(keep.sum())
    np.testing.assert_allclose(np.sort(run.state.r_m), np.sort(graded.radii_m[keep]))
    assert run.state.thickness_m == pytest.approx(10e-3)
    # no name: the calibration's specimen
    cfg = _cfg()
    del cfg["specimen"]["name"]
    run0, _, _ = build_run(cfg)
    assert run0.state.r_m.min() > 0.3e-3
    st, _ = shipped_specimen(layer_m=5e-3, name=GRADED)
    assert st.n == run.state.n


def test_build_run_rejects_bad_specimen():
    with pytest.raises(DemError, match="name='granite' is not a shipped specimen"):
        build_run(_cfg(name="granite"))
    with pytest.raises(DemError, match=r"layer_mm=20.0 must be in \(0, 10.0\].*graded"):
        build_run(_cfg(name=GRADED, layer_mm=20.0))
