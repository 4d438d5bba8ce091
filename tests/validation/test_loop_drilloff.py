"""The loop on virtual-lab drill-off campaigns with undeclared effects.

Campaign seeds come from 30000-30999, never used while the loop was developed
(see conftest). Each campaign is the thesis's 15-run lab matrix analysed with
`labdata.analysis.analyse_drilloff`, with a 2 % run-to-run UCS scatter
(`reports.validation.study`); effects at the virtual lab's documented (moderate)
strengths.

Reduced default study: 3 campaigns per effect (18 in all) and 6 effect-free.
Tolerances from binomial bounds: if the loop named the effect in only 70 % of
campaigns, 16 or more correct out of 18 would happen with probability 0.06;
with a true rate of 95 % it happens with probability 0.94. If the false-positive
rate were 30 %, at most 1 of 6 effect-free campaigns with a detection would
happen with probability 0.42 -- the 6-campaign check is a smoke test; the
50-campaign slow study (and bench/loop_study.py) gives the real rates.
"""
import numpy as np
import pytest

from labdata.errors import InputError
from reports.validation.loop import loop_drilloff
from reports.validation.study import STUDY_EFFECTS, detection_study, summarise_study, \
    virtual_step_table

SEED0 = 30_000


@pytest.fixture(scope="module")
def study(calibration):
    conds = [(e,) for e in STUDY_EFFECTS]
    rows = detection_study(range(SEED0, SEED0 + 3), conds, calibration, diagnostics=False,
                           n_boot=100)
    return rows


def test_loop_names_each_injected_effect(study):
    assert study["correct"].sum() >= 16, study[["effects", "found"]].to_string()
    for e in STUDY_EFFECTS:  # every effect is named in at least 2 of its 3 campaigns
        assert study[study.effects == e]["correct"].sum() >= 2, e


def test_loop_halves_the_heldout_rmse(study):
    strong = study[study.effects != "bit_bounce"]
    assert (strong["rmse_ratio"] <= 0.5).mean() >= 0.9
    # bit bounce acts on 4 of the 15 steps, all at low ROP: with 2 % UCS scatter the
    # held-out RMSE (m/h) falls by about 40 %, not by half
    bounce = study[study.effects == "bit_bounce"]
    assert (bounce["rmse_ratio"] <= 0.75).all()


def test_effect_free_campaigns_report_no_effect(calibration):
    rows = detection_study(range(SEED0 + 100, SEED0 + 106), [()], calibration,
                           diagnostics=False, n_boot=100)
    assert rows["false_positive"].sum() <= 1
    s = summarise_study(rows)
    assert s.loc[0, "n"] == 6


def test_two_effects_at_once_are_both_found(calibration):
    tab = virtual_step_table(SEED0 + 200, ("spring_closure", "bhp_holddown"))
    res = loop_drilloff(tab, calibration=calibration)
    assert set(res.found) == {"spring_closure", "bhp_holddown"}
    assert res.error_final.rmse < 0.5 * res.error_initial.rmse
    # iteration errors chain: the 'after' of one step is the 'before' of the next
    it1, it2 = res.iterations[0], res.iterations[1]
    assert it1.error_after.rmse == it2.error_before.rmse
    assert res.iterations[-1].effect is None
    final = {(s["effect"], s["parameter"]): s for s in res.final_sizes()}
    ph = final[("bhp_holddown", "holddown_pressure_psi")]
    assert ph["ci_low"] < 400.0 < ph["ci_high"]  # the virtual lab's p_h
    w_open = final[("spring_closure", "w_open_kN")]
    # the virtual lab's closure starts at x = 0.5 of the 2.16-5.06 kN range: 3.61 kN
    assert w_open["ci_low"] < 3.61 < w_open["ci_high"]


def test_result_reports_size_interval_and_evidence(calibration):
    tab = virtual_step_table(SEED0 + 300, ("bhp_holddown",))
    res = loop_drilloff(tab, calibration=calibration)
    it = res.iterations[0]
    assert it.effect == "bhp_holddown"
    size = {s["parameter"]: s for s in it.size}
    ph = size["holddown_pressure_psi"]
    assert ph["ci_low"] < 400.0 < ph["ci_high"]  # the virtual lab's p_h = 400 psi
    assert it.p_adjusted < 1e-6 and it.cv_gain > 0.5
    assert it.structure is not None and {"trend", "anova", "ljung_box"} <= set(
        it.structure["test"])
    d = res.to_dict()
    assert d["found"] == ["bhp_holddown"]
    assert d["iterations"][0]["error_after"]["rmse"] < d["iterations"][0]["error_before"]["rmse"]
    assert "bhp_holddown" in res.summary()
    rt = res.residual_table(tab)
    np.testing.assert_allclose(rt["residual_final"], rt["measured"] - rt["predicted_final"])
    np.testing.assert_allclose(rt["measurement_se"], tab["rop_se_m_per_h"])
    assert np.sqrt(np.mean(rt["z_final"] ** 2)) == pytest.approx(1.0, rel=0.05)


def test_without_calibration_a_constant_factor_is_not_traceable():
    """Fitting every constant on the campaign itself absorbs a campaign-wide hold-down
    (BHP is the same on every run): the loop must say so, not invent an effect."""
    tab = virtual_step_table(SEED0 + 400, ("bhp_holddown",))
    res = loop_drilloff(tab, candidates=["bhp_holddown", "bit_wear"], n_boot=50)
    assert res.found == []
    assert "none is forced" in res.conclusion


def test_undeclared_recorded_variable_is_traced_generically(calibration):
    """An effect no candidate describes: ROP falls 1.5 % per C of a logged room
    temperature (a made-up mechanism). The loop must point at that column."""
    tab = virtual_step_table(SEED0 + 600, ())
    temp = np.random.default_rng(SEED0 + 601).uniform(15.0, 30.0, len(tab))
    tab["room_temperature_c"] = np.round(temp, 1)
    tab["rop_m_per_h"] *= np.exp(-0.015 * (tab["room_temperature_c"] - 20.0))
    res = loop_drilloff(tab, calibration=calibration, n_boot=50)
    assert res.found == ["generic:room_temperature_c"]
    beta = res.iterations[0].size[0]
    # log-ROP slope per sd of T: beta = -0.015 sd(T)
    assert beta["estimate"] == pytest.approx(-0.015 * tab["room_temperature_c"].std(ddof=0),
                                             rel=0.15)
    assert res.error_final.rmse < 0.5 * res.error_initial.rmse


def test_indistinguishable_candidates_are_named_together(calibration):
    """The same thermometer logged under two names: the loop cannot tell the two columns
    apart and must say 'A or B', adding one of them only."""
    tab = virtual_step_table(SEED0 + 700, ())
    temp = np.round(np.random.default_rng(SEED0 + 701).uniform(15.0, 30.0, len(tab)), 1)
    tab["room_temperature_c"] = temp
    tab["logger_temperature_c"] = temp
    # centred on the campaign's mean temperature: a generic factor exp(beta z) carries no
    # level, and a level offset would be (rightly) traced to a level-changing candidate
    tab["rop_m_per_h"] *= np.exp(-0.015 * (temp - temp.mean()))
    res = loop_drilloff(tab, calibration=calibration, n_boot=50, diagnostics=False)
    pair = {"generic:room_temperature_c", "generic:logger_temperature_c"}
    it = res.iterations[0]
    assert {it.effect, *it.alternatives} == pair
    # named by column (no generic: prefix); the same values are also one confounded set
    assert it.named == "{} or {}".format(*(n.split(":", 1)[1] for n in
                                           (it.effect, it.alternatives[0])))
    assert len(res.found) == 1 and "explain the residual equally well" in res.conclusion
    assert res.to_dict()["iterations"][0]["named"] == it.named
    # a real effect is clearly ahead of the rest: no alternative
    hold = loop_drilloff(virtual_step_table(SEED0 + 300, ("bhp_holddown",)),
                         calibration=calibration, n_boot=50, diagnostics=False)
    assert hold.iterations[0].alternatives == []
    sc = hold.iterations[0].scores.set_index("candidate")
    assert sc.loc["bhp_holddown", "cv_gain_low"] > 0.5  # the gain's bootstrap lower bound


def test_study_nested_heldout_error(calibration):
    """Effect selection nested in outer folds: every outer fold chooses hold-down alone and
    the honest held-out RMSE still falls by more than half."""
    rows = detection_study([SEED0 + 800], [("bhp_holddown",)], calibration, nested_folds=3,
                           diagnostics=False, n_boot=50)
    r = rows.iloc[0]
    assert r["nested_fold_correct"] == 1.0
    assert r["nested_ratio"] < 0.5
    # honest (nested) error is not below the loop's own held-out error by more than noise
    assert r["nested_rmse_after"] > 0.8 * r["rmse_after"]
    s = summarise_study(rows).iloc[0]
    assert s["nested_halved_rate"] == 1.0 and s["named_or_alt_rate"] == 1.0


def test_loop_argument_errors(calibration):
    tab = virtual_step_table(SEED0 + 500, ())
    with pytest.raises(InputError, match="alpha"):
        loop_drilloff(tab, calibration=calibration, alpha=1.5)
    with pytest.raises(InputError, match="min_gain"):
        loop_drilloff(tab, calibration=calibration, min_gain=-0.1)
    with pytest.raises(InputError, match="unknown \\['tea_leaves'\\]"):
        loop_drilloff(tab, calibration=calibration, candidates=["tea_leaves"])
    with pytest.raises(InputError, match="target column 'rop_m_per_h' not in the table"):
        loop_drilloff(tab.drop(columns="rop_m_per_h"), calibration=calibration)
    assert np.isfinite(tab["cum_depth_m"]).all()


@pytest.mark.slow
def test_detection_study_50_campaigns_per_effect(calibration):
    conds = [(e,) for e in STUDY_EFFECTS] + [()]
    rows = detection_study(range(20_000, 20_050), conds, calibration, diagnostics=False,
                           n_boot=100)
    s = summarise_study(rows).set_index("effects")
    for e in STUDY_EFFECTS:
        assert s.loc[e, "named_rate"] >= 0.9, s
    assert s.loc["none", "false_positive_rate"] <= 0.05
