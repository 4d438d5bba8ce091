"""Categorical candidates and metadata keys: a hidden batch effect is named, decoys are not.

Campaigns: `reports.validation.study.fast_step_table` (the virtual lab's ground-truth
law at step level, 30 runs = the thesis matrix twice, 2 % run-to-run UCS scatter,
0.3 % step scatter), seeds 40000-41999 (never used while the loop was developed).
Hidden effect: the rock of each run from batch A, B or C, batch B's ROP 8-15 %
above A's and C's 8-15 % below. Decoys: a second batch label, an operator and a
test day with no effect, a bit serial per run (an identifier).

Default suite: 10 campaigns each. Bound: batch named in >= 9 of 10 (if the true rate
were 0.6 that would happen with probability 0.05) and an effect reported in <= 1 of
10 effect-free campaigns (at a true 30 % false-positive rate: probability 0.15 -- a
smoke test; the slow 50-campaign test checks the issue's 90 % / 5 % bounds).
"""
import numpy as np
import pytest

from labdata.virtuallab.drilloff import generate_drilloff_campaign, plan_lab_runs
from reports.validation.loop import loop_drilloff
from reports.validation.study import categorical_study, fast_calibration_table, fast_step_table
from reports.validation.tables import campaign_step_table


@pytest.fixture(scope="module")
def fast_cal():
    return fast_calibration_table()


def test_hidden_batch_is_named(fast_cal):
    rows = categorical_study(range(40_000, 40_010), fast_cal, decoys=True)
    assert rows["batch_named"].sum() >= 9, rows.to_string()
    assert (rows["rmse_after"] < 0.5 * rows["rmse_before"]).mean() >= 0.9


def test_decoy_keys_report_no_effect(fast_cal):
    rows = categorical_study(range(41_000, 41_010), fast_cal, batch_offset=None, decoys=True)
    assert rows["any_effect"].sum() <= 1, rows.to_string()


def test_batch_size_roles_and_identifier(fast_cal):
    tab = fast_step_table(40_100, batch_offset=(0.08, 0.15), decoys=True)
    res = loop_drilloff(tab, calibration=fast_cal, diagnostics=False, n_boot=50)
    it = res.iterations[0]
    assert it.effect == "group:batch" and it.named == "batch" and it.role == "design"
    truth = tab.attrs["truth"]["batch_factor"]
    size = {s["parameter"]: s for s in it.size}
    for lev in "ABC":  # the calibrated model: every level its offset on log ROP
        s = size[f"offset[batch={lev}]"]
        assert s["ci_low"] < np.log(truth[lev]) < s["ci_high"], (lev, s, truth)
    sc = it.scores.set_index("candidate")
    assert not sc.loc["group:bit_serial", "applicable"]
    assert "identifier" in sc.loc["group:bit_serial", "reason"]
    assert sc.loc["group:bit_serial", "role"] == "identifier"
    assert sc.loc["group:test_day", "role"] == "calendar"
    assert sc.loc["group:operator", "applicable"] and sc.loc["group:operator", "role"] == "design"
    assert res.to_dict()["iterations"][0]["role"] == "design"


def test_batch_from_the_files_metadata(calibration):
    """The full instrument: a batch key in each drill-off file's metadata reaches the step
    table (`campaign_step_table`) and is traced. The batches are concrete of different
    strength: UCS x 1/1.12 (B) and x 1.12 (C), so ROP (proportional to 1/UCS in the
    virtual lab's cutting law) differs by 12 % either way."""
    rng = np.random.default_rng(40_200)
    runs = plan_lab_runs("thesis")
    nominal = {r["run"]: r["ucs_mpa"] for r in runs}
    batch = {r["run"]: "ABC"[i % 3] for i, r in enumerate(runs)}
    for r in runs:
        r["ucs_mpa"] *= {"A": 1.0, "B": 1 / 1.12, "C": 1.12}[batch[r["run"]]] * \
            float(np.exp(rng.normal(0.0, 0.02)))
    recs = []
    for rec, _ in generate_drilloff_campaign(runs, rng, frozenset()):
        rec.meta["ucs_mpa"] = nominal[rec.meta["run"]]
        rec.meta["concrete_batch"] = batch[rec.meta["run"]]
        recs.append(rec)
    tab = campaign_step_table(recs, windows="wob")
    assert list(tab["concrete_batch"]) == [batch[r] for r in tab["run"]]
    res = loop_drilloff(tab, calibration=calibration, diagnostics=False, n_boot=50)
    assert res.iterations[0].named == "concrete_batch"
    assert res.error_final.rmse < 0.5 * res.error_initial.rmse


@pytest.mark.slow
def test_categorical_study_50_campaigns(fast_cal):
    hit = categorical_study(range(50_000, 50_050), fast_cal, decoys=True)
    assert hit["batch_named"].mean() >= 0.9, hit.to_string()
    null = categorical_study(range(51_000, 51_050), fast_cal, batch_offset=None, decoys=True)
    assert null["any_effect"].mean() <= 0.05, null.to_string()


def test_formula_model_group_effect_and_unseen_level():
    """A damper-style table: stiffness with an operator offset of +0.3 kN/mm for one of
    three operators, and a decoy rig label. Sum-to-zero offsets, unweighted: the
    reference is (-0.1, +0.2, -0.1) kN/mm."""
    import pandas as pd

    from reports.validation.formula import FormulaModel
    from reports.validation.loop import loop_surface
    rng = np.random.default_rng(40_300)
    n = 36
    t = pd.DataFrame({"x": rng.uniform(0.5, 2.0, n), "y": rng.uniform(4.0, 19.0, n),
                      "operator": np.array(["ann", "bob", "cy"])[np.arange(n) % 3],
                      "rig": np.array(["r1", "r2"])[rng.integers(0, 2, n)]})
    t["stiffness_kN_mm"] = 1 + 0.5 * t.x + 0.1 * t.y + np.where(t.operator == "bob", 0.3, 0.0) \
        + rng.normal(0.0, 0.05, n)
    res = loop_surface(t, "stiffness_kN_mm", rhs="x + y", n_boot=50)
    assert res.found == ["group:operator"]
    size = {s["parameter"]: s for s in res.iterations[0].size}
    for lev, ref in (("ann", -0.1), ("bob", 0.2), ("cy", -0.1)):
        s = size[f"offset[operator={lev}]"]
        assert s["ci_low"] < ref < s["ci_high"], (lev, s)
    # a level the fit never saw predicts no offset: the grand mean of the levels
    fit = FormulaModel("stiffness_kN_mm", "x + y", groups=("operator",)).fit(t)
    new = t.iloc[:1].assign(operator="dee")
    base = FormulaModel("stiffness_kN_mm", "x + y + C(operator, Sum)").fit(t)
    assert fit.predict(new)[0] == pytest.approx(
        base.results.params["Intercept"] + base.results.params["x"] * new.x.iloc[0]
        + base.results.params["y"] * new.y.iloc[0], rel=1e-9)
