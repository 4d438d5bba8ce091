"""DEM surrogate: parameter recovery, interval coverage over seeds, table errors, mapping,
and the loop with every step predicted from the DEM (``--model dem``).

The synthetic sweeps are drawn from the surrogate's own law with known constants
(ln d = a_s + b_s ln W_c - c P + N(0, sd_s^2) over seeds), so recovery and coverage
have exact references; the mapping is checked against a hand calculation.
"""
import json

import numpy as np
import pandas as pd
import pytest

from labdata.errors import FormatError, InputError
from reports.cli import main
from reports.validation.dem_surrogate import (PSI_PA, check_dem_sweep, dem_step_predictions,
                                              fit_dem_surrogate, read_dem_sweep,
                                              tool_kc_from_sweep)
from reports.validation.loop import loop_dem
from reports.validation.study import virtual_step_table

TRUTH_A = {"rigid": np.log(0.060e-3), "medium": np.log(0.064e-3), "strong": np.log(0.070e-3)}
TRUTH_B = {"rigid": 1.30, "medium": 1.45, "strong": 1.60}
TRUTH_C = 0.35  # per MPa
SEED_SD = {"rigid": 0.04, "medium": 0.08, "strong": 0.10}
KC = {"medium": (4.0e6, 2.0e3), "strong": (2.0e6, 2.0e3)}


def synthetic_sweep(rng, seeds=range(4), pressures_MPa=(0.0, 1.0, 3.0),
                    wob_N=np.linspace(900.0, 2700.0, 5)):
    rows = []
    for s in TRUTH_A:
        for w in wob_N:
            for p in pressures_MPa:
                for seed in seeds:
                    ld = TRUTH_A[s] + TRUTH_B[s] * np.log(w / 1e3) - TRUTH_C * p
                    rows.append({"tool": "rigid" if s == "rigid" else "pvard", "compliance": s,
                                 "wob_N": w, "bit_wob_kN": 2 * w / 1e3, "pressure_Pa": p * 1e6,
                                 "seed": seed,
                                 "stiffness_N_m": KC.get(s, (np.nan, np.nan))[0],
                                 "damping_N_s_m": KC.get(s, (np.nan, np.nan))[1],
                                 "doc_mean_m": float(np.exp(ld + rng.normal(0, SEED_SD[s]))),
                                 "rop_m_per_h": np.nan, "mse_thesis_Pa": 1e8})
    return pd.DataFrame(rows)


def test_surrogate_recovers_known_parameters():
    sweep = synthetic_sweep(np.random.default_rng(7), seeds=range(8))
    sur = fit_dem_surrogate(check_dem_sweep(sweep, "synthetic.csv"))
    est = sur.summary().set_index("parameter")
    truth = {f"a_{s}": v for s, v in TRUTH_A.items()}
    truth.update({f"b_{s}": v for s, v in TRUTH_B.items()})
    truth["c_per_MPa"] = TRUTH_C
    assert set(est.index) == set(truth)
    for name, v in truth.items():
        # within 4 standard errors, and the errors are small (8 seeds x 15 cells)
        assert abs(est.loc[name, "estimate"] - v) < 4 * est.loc[name, "se"], name
        assert est.loc[name, "se"] < 0.05, name
    for s, sd in SEED_SD.items():  # pooled within-cell sd over seeds: chi2 with 105 dof
        assert sur.seed_sd[s] == pytest.approx(sd, rel=0.2)
    assert sur.scale == pytest.approx(1.0, abs=0.25)


def test_detournay_law_recovers_threshold_and_slope():
    """d = b_s (W_c - W0_s) - c P with 5 % relative seed scatter: WLS on d."""
    rng = np.random.default_rng(17)
    k, w0, c = {"rigid": 0.05, "strong": 0.08}, {"rigid": 0.6, "strong": 0.45}, 0.004
    rows = []
    for s in k:
        for w in np.linspace(900.0, 2700.0, 6):
            for p in (0.0, 2.0):
                for seed in range(6):
                    d_mm = (k[s] * (w / 1e3 - w0[s]) - c * p) * np.exp(rng.normal(0, 0.05))
                    rows.append({"tool": s, "wob_N": w, "pressure_Pa": p * 1e6, "seed": seed,
                                 "doc_mean_m": d_mm * 1e-3})
    sur = fit_dem_surrogate(pd.DataFrame(rows), law="detournay")
    est = sur.summary().set_index("parameter")["estimate"]
    for s in k:
        assert est[f"b_{s}"] == pytest.approx(k[s], rel=0.03)
        assert -est[f"a_{s}"] / est[f"b_{s}"] == pytest.approx(w0[s], rel=0.05)  # W0_s
    assert est["c_per_MPa"] == pytest.approx(c, rel=0.3)
    assert sur.lack_of_fit_p > 0.01  # the law is the truth: no lack of fit
    # the power law misfits the threshold: its lack-of-fit test says so and 'auto' avoids it
    assert fit_dem_surrogate(pd.DataFrame(rows), law="power").lack_of_fit_p < 1e-3
    assert fit_dem_surrogate(pd.DataFrame(rows), law="auto").law == "detournay"
    with pytest.raises(InputError, match="law: expected one of"):
        fit_dem_surrogate(pd.DataFrame(rows), law="cubic")


def test_prediction_interval_covers_heldout_seeds_at_nominal_rate():
    """Over 40 independent sweeps (4 seeds each), the 90 % interval of each fit covers
    runs with 5 new seeds. One fit's coverage scatters by ~3 % (its seed sd is itself
    estimated from 45 degrees of freedom per setting), so the rate is averaged: the
    mean over 40 fits has a standard error of ~0.5 %."""
    cover = []
    for r in range(40):
        rng = np.random.default_rng(1000 + r)
        sur = fit_dem_surrogate(synthetic_sweep(rng, seeds=range(4)))
        new = synthetic_sweep(rng, seeds=range(100, 105))  # seeds the fit never saw
        pr = sur.predict_log_doc(new["compliance"], new["wob_N"] / 1e3,
                                 new["pressure_Pa"] / 1e6, confidence=0.90)
        ld = np.log(new["doc_mean_m"].to_numpy())
        cover.append(np.mean((ld >= pr["log_lo"]) & (ld <= pr["log_hi"])))
    assert 0.875 < np.mean(cover) < 0.925, np.mean(cover)


def test_step_mapping_by_hand():
    sur = fit_dem_surrogate(synthetic_sweep(np.random.default_rng(3)))
    steps = pd.DataFrame({"wob_kN": [4.0, 3.0], "cutters": [2, 2], "rated_rpm": [300.0, 300.0],
                          "ucs_mpa": [40.0, 50.0], "compliance": ["rigid", "strong"],
                          "bhp_psi": [0.0, 200.0]})
    pr = dem_step_predictions(sur, steps, ucs_dem_mpa=54.32)
    p = sur.params
    d0 = np.exp(p["a_rigid"] + p["b_rigid"] * np.log(2.0))
    d1 = np.exp(p["a_strong"] + p["b_strong"] * np.log(1.5) - p["c_per_MPa"] * 200 * PSI_PA
                / 1e6)
    # ROP = n_track d (UCS_DEM/UCS) N 60 with 2 cutters on the lab bit's track
    expect = [2 * d0 * 54.32 / 40.0 * 300 * 60, 2 * d1 * 54.32 / 50.0 * 300 * 60]
    np.testing.assert_allclose(pr["rop_m_per_h"], expect, rtol=1e-12)
    assert (pr["rop_lo_m_per_h"] < pr["rop_m_per_h"]).all()
    assert (pr["rop_m_per_h"] < pr["rop_hi_m_per_h"]).all()
    assert not pr["extrapolated"].any()
    far = steps.assign(wob_kN=[12.0, 3.0])
    assert dem_step_predictions(sur, far)["extrapolated"].tolist() == [True, False]
    with pytest.raises(InputError, match=r"setting\(s\) \['soft'\] not in the sweep"):
        dem_step_predictions(sur, steps.assign(compliance=["rigid", "soft"]))
    with pytest.raises(InputError, match="no 'cutters' column"):
        dem_step_predictions(sur, steps.drop(columns="cutters"))
    assert tool_kc_from_sweep(synthetic_sweep(np.random.default_rng(3))) == KC


@pytest.mark.parametrize("edit,msg", [
    (lambda t: t.drop(columns=["doc_mean_m", "seed"]),
     r"sweep\.csv: DEM sweep table lacks column\(s\) \['seed', 'doc_mean_m'\]"),
    (lambda t: t.assign(doc_mean_m=["x"] + list(t["doc_mean_m"].iloc[1:])),
     r"sweep\.csv, line 2, channel 'doc_mean_m': doc_mean_m = 'x' must be a positive"),
    (lambda t: t.assign(pressure_Pa=-1.0), r"pressure_Pa = -1\.0 must be a non-negative"),
    (lambda t: t.iloc[:0], "has no rows"),
])
def test_bad_sweep_tables_raise_format_error_naming_the_file(tmp_path, edit, msg):
    path = tmp_path / "sweep.csv"
    edit(synthetic_sweep(np.random.default_rng(1))).to_csv(path, index=False)
    with pytest.raises(FormatError, match=msg):
        read_dem_sweep(path)


def test_sweep_read_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such DEM sweep table"):
        read_dem_sweep(tmp_path / "none.csv")
    bad = tmp_path / "bin.csv"
    bad.write_bytes(b"a,b\n1,2,3,4\n\xff\xfe,\x00\n")
    with pytest.raises(FormatError, match="bin.csv: not a readable CSV"):
        read_dem_sweep(bad)
    one = synthetic_sweep(np.random.default_rng(1))
    one = one[one["wob_N"] == one["wob_N"].min()]
    with pytest.raises(InputError, match="single WOB level"):
        fit_dem_surrogate(one)


def _lab_like_sweep(rng):
    """A DEM sweep shaped like the virtual lab (per-cutter law read off its truth)."""
    from labdata.virtuallab.drilloff import COMPLIANCE_GAIN, LAB_WOB_KG, depth_of_cut_mm
    lo, hi = LAB_WOB_KG[0] * 9.80665e-3, LAB_WOB_KG[-1] * 9.80665e-3
    rows = []
    for s, (b0, b1) in COMPLIANCE_GAIN.items():
        for wb in np.linspace(lo, hi, 5):
            for seed in range(3):
                # DOC per cutter pass in the 54.32 MPa specimen: per revolution / 2 cutters
                d = depth_of_cut_mm(wb, 54.32, 17.5, 78.0, 1.2, 4.3) * (
                    1 + b0 + b1 * (wb - lo) / (hi - lo)) / 2 * 1e-3
                rows.append({"tool": s, "compliance": s, "wob_N": wb * 500.0,
                             "pressure_Pa": 0.0, "seed": seed,
                             "doc_mean_m": float(d * np.exp(rng.normal(0, 0.03)))})
    return pd.DataFrame(rows)


def test_loop_with_dem_model_traces_the_missing_rpm_sag(tmp_path, capsys):
    tab = virtual_step_table(30_800, ("rpm_sag",))
    sweep = _lab_like_sweep(np.random.default_rng(30_801))
    res = loop_dem(tab, sweep, n_boot=50, diagnostics=False)
    # the DEM turns at rated speed: the rig's 20 % sag is the residual it cannot explain
    assert res.found[0] == "rpm_sag" or "rpm_sag" in res.iterations[0].alternatives
    assert res.error_final.rmse < 0.5 * res.error_initial.rmse
    rt = res.residual_table(tab)
    assert (rt["model_low_initial"] < rt["model_high_initial"]).all()
    # the same through the CLI: JSON lists the iterations
    steps, sw = tmp_path / "steps.csv", tmp_path / "lab_sweep.csv"
    tab.to_csv(steps, index=False)
    sweep.to_csv(sw, index=False)
    rc = main(["loop", str(steps), "--model", "dem", "--dem-sweep", str(sw), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["found"] == res.found
    assert len(out["iterations"]) == len(res.found) + 1
    assert {"effect", "named", "p_value", "size", "error_before", "error_after"} <= set(
        out["iterations"][0])
    assert out["model"][0].startswith("base: DEM surrogate")
    rc = main(["loop", str(steps), "--model", "dem", "--dem-sweep", str(tmp_path / "no.csv")])
    assert rc == 2 and "no DEM sweep table" in capsys.readouterr().err


def test_report_section_takes_the_dem_sections_sweep():
    from types import SimpleNamespace

    from reports.sections.validation import _dem_sweep
    sweep = synthetic_sweep(np.random.default_rng(5))
    got, where = _dem_sweep(SimpleNamespace(results={"dem_sweep_table": sweep}))
    assert got is sweep and where == "the DEM section's sweep"


def test_dem_model_effect_laws_by_hand():
    """tool_benefit and dem_scale against the surrogate's own step predictions."""
    from reports.validation.dem_model import DemRopModel
    sur = fit_dem_surrogate(synthetic_sweep(np.random.default_rng(9)))
    steps = pd.DataFrame({"wob_kN": [3.0, 4.0], "cutters": [2, 2], "rated_rpm": [300.0] * 2,
                          "ucs_mpa": [45.0] * 2, "compliance": ["strong", "medium"],
                          "bhp_psi": [0.0, 0.0], "bit_diameter_mm": [35.0] * 2,
                          "rop_m_per_h": [1.0, 1.0]})
    model = DemRopModel(surrogate=sur).with_effect("tool_benefit").with_effect("dem_scale")
    got = model.predict_arrays(model._data(steps), {"kappa_tool": 0.5, "dem_scale": 0.8})
    own = dem_step_predictions(sur, steps)["rop_m_per_h"].to_numpy()
    rigid = dem_step_predictions(sur, steps.assign(compliance="rigid"))["rop_m_per_h"].to_numpy()
    # ROP = s (ROP_rigid + kappa (ROP_setting - ROP_rigid))
    np.testing.assert_allclose(got, 0.8 * (rigid + 0.5 * (own - rigid)), rtol=1e-12)
    with pytest.raises(InputError, match="takes no constant from measured data"):
        model.calibrate(steps)


def test_loop_with_calibrated_dem_level_traces_bit_wear(tmp_path, capsys):
    """A DEM that cuts 3x too deep (a level the 2-D cutter cannot know): with the level
    fitted first (``calibrate``), the loop traces the injected wear, not the level."""
    tab = virtual_step_table(30_900, ("bit_wear",))
    sweep = _lab_like_sweep(np.random.default_rng(30_901))
    sweep["doc_mean_m"] *= 3.0
    res = loop_dem(tab, sweep, calibrate=("dem_scale",), n_boot=50, diagnostics=False)
    assert res.found[:1] == ["bit_wear"]
    # the surrogate's power law does not follow the lab's founder-type curve exactly, so
    # part of the error stays (0.72 -> 0.40 m/h here)
    assert res.error_final.rmse < 0.75 * res.error_initial.rmse
    assert "dem_scale" not in set(res.iterations[0].scores["candidate"])
    assert any(line.startswith("dem_scale:") for line in res.initial_model.describe())
    # the level fitted on the data is the 1/3 put in (to within the wear and noise)
    assert res.fit.params["dem_scale"] == pytest.approx(1 / 3, rel=0.15)
    with pytest.raises(InputError, match=r"calibrate: \['wear'\] not among"):
        loop_dem(tab, sweep, calibrate=("wear",))
    # the same through the CLI
    steps, sw = tmp_path / "steps.csv", tmp_path / "sweep.csv"
    tab.to_csv(steps, index=False)
    sweep.to_csv(sw, index=False)
    rc = main(["loop", str(steps), "--model", "dem", "--dem-sweep", str(sw),
               "--dem-calibrate", "dem_scale", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["found"][:1] == ["bit_wear"]


def test_field_bit_has_one_cutter_per_track_and_bad_steps_are_refused():
    sur = fit_dem_surrogate(synthetic_sweep(np.random.default_rng(3)))
    steps = pd.DataFrame({"wob_kN": [56.0], "cutters": [28], "rated_rpm": [80.0],
                          "ucs_mpa": [54.32], "compliance": ["rigid"], "bhp_psi": [0.0]})
    pr = dem_step_predictions(sur, steps, ucs_dem_mpa=54.32)
    p = sur.params
    d = np.exp(p["a_rigid"] + p["b_rigid"] * np.log(56.0 / 28))
    # 28 cutters, one per track: ROP = 1 x d x N x 60
    np.testing.assert_allclose(pr["rop_m_per_h"], [d * 80 * 60], rtol=1e-12)
    with pytest.raises(InputError, match=r"column 'ucs_mpa' must be > 0 \(row 0: 0\.0\)"):
        dem_step_predictions(sur, steps.assign(ucs_mpa=0.0))
    with pytest.raises(InputError, match=r"'cutters' must be a whole number >= 1 \(row 0"):
        dem_step_predictions(sur, steps.assign(cutters=0))


def test_sweep_errors_give_the_file_line_below_provenance_comments(tmp_path):
    t = synthetic_sweep(np.random.default_rng(1))
    t["doc_mean_m"] = t["doc_mean_m"].astype(object)
    t.loc[1, "doc_mean_m"] = "x"  # the second data row
    path = tmp_path / "sweep.csv"
    path.write_text("# provenance line 1\n# provenance line 2\n" + t.to_csv(index=False))
    # lines: 2 comments, header on line 3, first data row on line 4, the bad one on 5
    with pytest.raises(FormatError, match=r"sweep\.csv, line 5, channel 'doc_mean_m'"):
        read_dem_sweep(path)


def test_dem_ucs_comes_from_the_shipped_calibration(monkeypatch):
    import dataclasses

    import dem.materials
    from dem.errors import DemError
    from reports.validation.dem_surrogate import dem_ucs_mpa
    mat = dem.materials.calibrated_ledgerwood()
    ucs = [s["mean"] for s in mat.achieved["summary"] if s["quantity"] == "ucs_MPa"]
    assert dem_ucs_mpa() == ucs[0]
    # a calibration without its UCS summary is an error, not a silent default
    monkeypatch.setattr(dem.materials, "calibrated_ledgerwood",
                        lambda: dataclasses.replace(mat, achieved={}))
    with pytest.raises(DemError, match="no 'ucs_MPa' entry"):
        dem_ucs_mpa()
