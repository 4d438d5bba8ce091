"""Confounding made explicit: candidates collinear within the data are named together.

Designs (`reports.validation.study.confounded_table`, fast campaigns, seeds 42000-43999):
a bit change between two test campaigns (``year``, ``back_rake_deg`` and
``cutter_diameter_in`` make the same partition of the rows; the new bit drills 12 %
faster) and one room temperature logged by two sensors (r about 0.997; ROP falls
1.5 % per C). The reference is the construction: every collinear variable must be
in ``named``. Default suite: 5 + 8 campaigns, all of them (a true rate of 80 % would
pass 13 of 13 with probability 0.05); the slow test checks >= 95 % of 50 each.
"""
import numpy as np
import pandas as pd
import pytest

from reports.validation.candidates import column_role, confounded_sets
from reports.validation.study import confounded_study, fast_calibration_table
from reports.validation_cli import loop_report


@pytest.fixture(scope="module")
def fast_cal():
    return fast_calibration_table()


def test_bit_change_names_year_back_rake_and_cutter_diameter(fast_cal):
    rows = confounded_study(range(42_000, 42_005), fast_cal, "bit_change")
    assert rows["all_named"].all(), rows.to_string()
    s = rows["sentence"].iloc[0]
    assert "cannot separate" in s and "vary back_rake_deg alone" in s
    assert "drift or a change of set-up" in s  # year is a calendar variable


def test_two_sensors_are_named_together(fast_cal):
    rows = confounded_study(range(42_100, 42_108), fast_cal, "two_sensors")
    assert rows["all_named"].all(), rows.to_string()


def test_confounded_sets_by_hand():
    rng = np.random.default_rng(3)
    n = 40
    a = rng.normal(size=n)
    t = pd.DataFrame({"a": a, "a2": a + 0.05 * rng.normal(size=n),      # r ~ 0.999
                      "b": rng.normal(size=n), "c": rng.normal(size=n),
                      "batch": np.repeat(["x", "y", "z", "w"], 10),
                      "year": np.repeat([2011, 2012, 2013, 2014], 10),   # same partition
                      "op": np.tile(["p", "q"], 20)})
    t["d"] = t["b"] + t["c"] + 0.1 * rng.normal(size=n)                 # VIF ~ 200
    sets = confounded_sets(t, ["a", "a2", "b", "c", "d", "batch", "year", "op"])
    assert sets["a"][0] == ("a", "a2")
    assert sets["batch"][0] == ("batch", "year")
    assert sets["d"][0] == ("b", "c", "d") and any("VIF" in w for w in sets["d"][1])
    assert sets["op"][0] == ("op",)
    assert [column_role(c) for c in ("year", "test_day", "back_rake_deg", "bit_serial",
                                     "room_temperature_c")] == \
        ["calendar", "calendar", "design", "identifier", "physical"]


def test_formula_model_on_a_field_table(tmp_path):
    """The issue's case with a formula model: ROP in ft/h explained by WOB (lbf); the bit
    changed between campaigns (year, back rake and cutter diameter together)."""
    rng = np.random.default_rng(42_300)
    n = 36
    new = np.arange(n) >= n // 2
    wob = rng.uniform(20e3, 40e3, n)
    rop = 5.0 + 1e-3 * wob + np.where(new, 6.0, 0.0) + rng.normal(0.0, 1.0, n)
    pd.DataFrame({"run": np.arange(n), "wob_lbf": wob, "rop_ft_per_h": rop,
                  "year": np.where(new, 2015, 2013),
                  "back_rake_deg": np.where(new, 25.0, 20.0),
                  "cutter_diameter_in": np.where(new, 0.625, 0.5),
                  "cutters": rng.integers(4, 7, n)}).to_csv(tmp_path / "t.csv", index=False)
    res, _ = loop_report(tmp_path / "t.csv", target="rop_ft_per_h", model="wob_kN")
    it = res.iterations[0]
    assert set(it.named.split(" or ")) == {"year", "back_rake_deg", "cutter_diameter_mm"}
    assert res.report_unit == "ft_per_h"
    # the formula model's errors are in ft/h as read: the step of 6 ft/h is removed
    assert res.to_dict()["error_final"]["rmse"] == pytest.approx(1.0, rel=0.3)


@pytest.mark.slow
def test_confounding_study_50_campaigns(fast_cal):
    for design, s0 in (("bit_change", 43_000), ("two_sensors", 43_100)):
        rows = confounded_study(range(s0, s0 + 50), fast_cal, design)
        assert rows["all_named"].mean() >= 0.95, (design, rows.to_string())
