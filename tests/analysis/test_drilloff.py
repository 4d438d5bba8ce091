"""Drill-off analysis on virtual-lab logs with known step ROPs, founder point, bad input."""
import copy

import numpy as np
import pandas as pd
import pytest

from labdata.analysis.drilloff import analyse_drilloff, drilloff_curves, fit_rop, founder_point
from labdata.errors import InputError
from labdata.records import DrillOffLog
from labdata.units import G0
from labdata.virtuallab import drilloff as vd


def _window_truth(step_truth, a, b):
    """True mean penetration rate over [a, b] from the noise-free depth profile [m/h]."""
    za, zb = np.interp([a, b], step_truth["profile_time_s"], step_truth["profile_depth_mm"])
    return (zb - za) / (b - a) * 3.6


@pytest.fixture(scope="module", params=[(), ("wob_drift", "noise_spikes")],
                ids=["baseline", "drift+spikes"])
def analysed(request):
    runs = vd.plan_lab_runs("thesis") + vd.plan_field_runs("thesis")
    out = vd.generate_drilloff_campaign(runs, np.random.default_rng(2026),
                                        frozenset(request.param))
    return [(analyse_drilloff(rec), truth) for rec, truth in out]


def test_rop_within_2_percent_and_intervals_cover(analysed):
    covered, n = 0, 0
    for res, truth in analysed:
        assert len(res.steps) == len(truth["steps"])
        for (_, row), s in zip(res.steps.iterrows(), truth["steps"]):
            assert row["rop_m_per_h"] == pytest.approx(s["rop_m_per_h"], rel=0.02)
            assert row["wob_kN"] == pytest.approx(s["wob_kN"], rel=0.01)
            tw = _window_truth(s, row["fit_start_s"], row["fit_end_s"])
            covered += row["rop_ci_low_m_per_h"] <= tw <= row["rop_ci_high_m_per_h"]
            n += 1
    # 95 % intervals: at least 27 of 30 must cover (P(fewer | 95 %) < 6 %)
    assert n == 30 and covered >= 27


def test_derived_step_quantities(analysed):
    for res, truth in analysed:
        st = res.steps
        assert np.allclose(st["wob_kgf"], st["wob_kN"] * 1e3 / G0)
        assert np.allclose(st["rop_norm_m_per_h"], st["rop_m_per_h"] * st["rated_rpm"] / st["rpm"])
        assert np.allclose(st["doc_mm"], st["rop_m_per_h"] * 1e3 / 60 / st["rpm"])
        for (_, row), s in zip(st.iterrows(), truth["steps"]):
            assert row["rpm"] == pytest.approx(s["rpm"], rel=0.005)
            assert row["doc_mm"] == pytest.approx(s["doc_mm"], rel=0.02)
            assert row["rop_norm_m_per_h"] == pytest.approx(s["rop_norm_m_per_h"], rel=0.02)


def test_lab_torque_vibration_and_mse_basis(analysed):
    for res, truth in analysed:
        st = res.steps
        if truth["setting"] == "lab":
            assert (st["mse_torque"] == "bit").all()
            assert st["torque_used_Nm"].iloc[0] == pytest.approx(truth["torque_Nm"], rel=0.03)
            if truth["vib_amplitude_mm"] > 0.05:
                assert st["vib_freq_Hz"].iloc[0] == pytest.approx(truth["vib_freq_hz"], abs=0.1)
                assert st["vib_amplitude_mm"].iloc[0] == pytest.approx(
                    truth["vib_amplitude_mm"], rel=0.1)
        else:  # surface torque minus the off-bottom (string) torque
            assert (st["mse_torque"] == "surface-off-bottom").all()
            assert res.meta["string_torque_Nm"] == pytest.approx(truth["string_torque_Nm"],
                                                                 rel=0.03)
            for (_, row), s in zip(st.iterrows(), truth["steps"]):
                assert row["torque_used_Nm"] == pytest.approx(s["torque_Nm"], rel=0.05)
        assert (st["mse_ci_low_MPa"] <= st["mse_MPa"]).all()
        assert (st["mse_MPa"] <= st["mse_ci_high_MPa"]).all()


def test_surface_torque_without_off_bottom_part_says_so(rng):
    (rec, truth), = vd.generate_drilloff_campaign(vd.plan_field_runs("small"), rng)
    first = truth["steps"][0]["t_start_s"]
    cut = DrillOffLog(rec.data[rec.data["time_s"] > first + 20].reset_index(drop=True),
                      dict(rec.meta), rec.source)
    res = analyse_drilloff(cut)
    assert (res.steps["mse_torque"] == "surface").all()
    assert (res.steps["torque_used_Nm"] == res.steps["torque_Nm"]).all()
    res2 = analyse_drilloff(cut, string_torque_Nm=truth["string_torque_Nm"])
    assert (res2.steps["mse_torque"] == "surface-off-bottom").all()
    assert (res2.steps["mse_MPa"] < res.steps["mse_MPa"]).all()


def test_pessier_fear_when_no_torque(rng):
    (rec, _), = vd.generate_drilloff_campaign(vd.plan_lab_runs("small")[:1], rng)
    log = DrillOffLog(rec.data.drop(columns=["torque_Nm"]), dict(rec.meta), rec.source)
    st = analyse_drilloff(log, mu=0.25).steps
    assert st["mse_torque"].iloc[0] == "pessier-fear mu=0.25"
    # T = mu D W / 3 with D = 0.035 m
    assert st["torque_used_Nm"].iloc[0] == pytest.approx(0.25 * 0.035 * st["wob_kN"].iloc[0]
                                                         * 1e3 / 3)


def test_founder_point_of_a_hinge(rng):
    x = np.linspace(1.0, 8.0, 15)
    y = np.where(x < 5.0, 2.0 * x, 10.0 + 0.4 * (x - 5.0)) + rng.normal(0, 0.1, x.size)
    fr = founder_point(x, y)
    assert fr.detected and fr.p_value < 1e-6
    assert fr.ci_kN[0] <= 5.0 <= fr.ci_kN[1]
    assert fr.founder_kN == pytest.approx(5.0, abs=0.3)
    assert fr.slope_below == pytest.approx(2.0, rel=0.05)
    assert fr.slope_above == pytest.approx(0.4, abs=0.15)
    lin = founder_point(x, 1.5 * x + rng.normal(0, 0.1, x.size))
    assert not lin.detected


def test_founder_point_of_a_virtual_lab_drilloff_curve():
    """A lab-style log with nine WOB steps on one rock: the founder point of the model."""
    run = copy.deepcopy(vd.plan_lab_runs("thesis")[0])
    run["wob_steps_kN"] = list(np.linspace(2.0, 6.0, 9))
    (rec, truth), = vd.generate_drilloff_campaign([run], np.random.default_rng(8))
    st = analyse_drilloff(rec).steps
    assert len(st) == 9
    fr = founder_point(st["wob_kN"], st["rop_norm_m_per_h"], st["rop_se_m_per_h"])
    assert fr.detected
    assert fr.ci_kN[0] <= truth["founder_kN"] <= fr.ci_kN[1]
    assert fr.founder_kN == pytest.approx(truth["founder_kN"], abs=0.2)


def test_drilloff_curves_stack_runs(analysed):
    lab = [r for r, t in analysed if t["setting"] == "lab"]
    cur = drilloff_curves(lab)
    assert len(cur) == 15
    for _, g in cur.groupby("compliance"):
        assert g["wob_kN"].is_monotonic_increasing
    top = cur.loc[cur.groupby("compliance")["wob_kN"].idxmax()].set_index("compliance")
    assert top.loc["strong", "rop_norm_m_per_h"] > top.loc["rigid", "rop_norm_m_per_h"]


def _simple_log(depth=None):
    t = np.arange(0, 20, 0.01)
    w = np.where(t < 2, 0.0, 3.0)
    z = 100 + np.where(t < 2, 0.0, (t - 2) * 1.5) if depth is None else depth(t)
    return DrillOffLog(pd.DataFrame({"time_s": t, "depth_mm": z, "wob_kN": w}),
                       {"rated_rpm": 300, "bit_diameter_mm": 35}, "test.csv")


def test_depth_going_backwards_is_refused():
    log = _simple_log(lambda t: 100 + np.where(t < 2, 0, (t - 2) * 1.5) - np.where(t > 12, 4, 0))
    # 4 mm back at t = 12 s, less the 0.075 mm drilled within the 5-point median
    with pytest.raises(InputError, match=r"test.csv: channel 'depth_mm': depth goes backwards "
                                         r"by 3\.9\d* mm between t = 11\.9\d* s and "
                                         r"t = 12\.0\d* s"):
        analyse_drilloff(log)


def test_step_too_short_to_fit():
    with pytest.raises(InputError, match=r"test.csv: step 1 \(t = 10-10.05 s\): 6 valid depth "
                                         r"samples .* at least 10 needed .*too short to fit"):
        analyse_drilloff(_simple_log(), steps=[(10.0, 10.05)])
    with pytest.raises(InputError, match="3 valid depth samples"):
        fit_rop([0, 1, 2], [0, 1, 2])


def test_missing_channel_and_bad_time():
    log = _simple_log()
    with pytest.raises(InputError, match="has no 'depth_mm' column"):
        analyse_drilloff(DrillOffLog(log.data.drop(columns=["depth_mm"]), log.meta, "x.csv"))
    bad = log.data.copy()
    bad.loc[500, "time_s"] = 1.0
    with pytest.raises(InputError, match="'time_s' is not strictly increasing"):
        analyse_drilloff(DrillOffLog(bad, log.meta, "x.csv"))
    with pytest.raises(InputError, match="torque_location: expected 'bit' or 'surface'"):
        analyse_drilloff(log, torque_location="kelly")


def test_bit_off_bottom_step_is_refused():
    log = _simple_log(lambda t: 100 + np.where(t < 2, 0, 0 * t))
    with pytest.raises(InputError, match="ROP is .* not positive"):
        analyse_drilloff(log, steps=[(5, 15)])


def test_vibration_window_of_the_lab_campaign(analysed):
    from labdata.analysis.vibration import vibration_window
    lab = [(r, t) for r, t in analysed if t["setting"] == "lab"]
    win = vibration_window(drilloff_curves([r for r, _ in lab])).set_index("compliance")
    truth = pd.DataFrame([{"compliance": t["compliance"], "wob_kN": t["wob_kN"],
                           "vib_amplitude_mm": t["vib_amplitude_mm"],
                           "vib_freq_Hz": t["vib_freq_hz"]} for _, t in lab])
    ref = vibration_window(truth).set_index("compliance")
    strong = win.loc["strong"]
    assert strong["peak_wob_kN"] == pytest.approx(vd.LAB_WOB_KG[2] * G0 / 1e3, rel=0.01)
    assert strong["peak_amplitude_mm"] == pytest.approx(ref.loc["strong", "peak_amplitude_mm"],
                                                        rel=0.1)
    assert strong["mean_freq_Hz"] == pytest.approx(4.3, abs=0.1)
    # the model's half-amplitude points: x = 0.45 -+ 0.45 sqrt(ln 2) of the WOB range
    lo, span = vd.LAB_WOB_KG[0] * G0 / 1e3, (vd.LAB_WOB_KG[-1] - vd.LAB_WOB_KG[0]) * G0 / 1e3
    half = 0.45 * np.sqrt(np.log(2))
    for edge, x in (("window_low_kN", 0.45 - half), ("window_high_kN", 0.45 + half)):
        assert strong[edge] == pytest.approx(ref.loc["strong", edge], abs=0.1)
        assert strong[edge] == pytest.approx(lo + x * span, abs=0.35)  # 5 steps: coarse
    assert win.loc["rigid", "peak_amplitude_mm"] < 0.1 < strong["peak_amplitude_mm"]


def test_same_noisy_log_in_lab_and_field_units_gives_equal_tables(tmp_path):
    """A virtual field log written in lab units and in field units (lbf/klbf, ft, ft-lb, psi,
    ft/h) through the labdata writers: the step tables agree to rounding."""
    io = pytest.importorskip("labdata.io")
    (rec, _), = vd.generate_drilloff_campaign(vd.plan_field_runs("small"),
                                              np.random.default_rng(3))
    data = rec.data.copy()
    data["rop_m_per_h"] = 0.0  # filled below: a logger's own ROP channel
    t, z = data["time_s"].to_numpy(), data["depth_mm"].to_numpy()
    data["rop_m_per_h"] = np.gradient(z, t) * 3.6
    rec = DrillOffLog(data, dict(rec.meta), rec.source)
    io.write_drilloff(rec, tmp_path / "lab.csv", units={"wob": "kg", "depth": "mm",
                                                         "rop": "mm_s"})
    io.write_drilloff(rec, tmp_path / "field.csv", units={
        "wob": "klbf", "depth": "ft", "torque": "ftlb", "bhp": "psi", "rop": "ft_per_h"})
    io.write_drilloff(rec, tmp_path / "field.las", units={"wob": "lbf", "depth": "in"})
    tabs = [analyse_drilloff(io.read_drilloff(tmp_path / n)).steps
            for n in ("lab.csv", "field.csv", "field.las")]
    num = [c for c in tabs[0].columns if tabs[0][c].dtype.kind in "fi"]
    for other in tabs[1:]:
        pd.testing.assert_frame_equal(tabs[0][num], other[num], rtol=1e-6, atol=1e-6)
        assert list(other["mse_torque"]) == list(tabs[0]["mse_torque"])
    st = tabs[0]
    assert np.allclose(st["rop_logged_m_per_h"], st["rop_m_per_h"], rtol=0.05)


def test_lifting_the_bit_after_the_test_is_allowed():
    """Off bottom at the end (WOB 0, the bit pulled back 5 mm): not a reversal while drilling."""
    t = np.arange(0, 25, 0.01)
    on = (t >= 2) & (t < 20)
    z = 100 + np.clip(t - 2, 0, 18) * 1.5 - np.where(t >= 20, 5.0, 0.0)
    log = DrillOffLog(pd.DataFrame({"time_s": t, "depth_mm": z, "wob_kN": np.where(on, 3, 0.0)}),
                      {}, "lift.csv")
    st = analyse_drilloff(log).steps
    assert len(st) == 1 and st["rop_m_per_h"].iloc[0] == pytest.approx(1.5 * 3.6, rel=1e-6)
