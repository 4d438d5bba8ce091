"""Depth-interval analysis of drill-off logs without WOB steps (field logs), against
hand arithmetic, and the CLI's choice between steps and intervals."""
import io
import json

import numpy as np
import pandas as pd
import pytest

from labdata.analysis.drilloff import analyse_depth_intervals
from labdata.analysis.mse import teale_mse
from labdata.errors import InputError
from labdata.records import DrillOffLog


def _log(n=40, step_m=0.5, seed=5, meta=None):
    rng = np.random.default_rng(seed)
    z = 1000.0 + step_m * np.arange(n)  # m
    df = pd.DataFrame({"depth_mm": z * 1e3, "wob_kN": rng.uniform(50, 150, n),
                       "rpm": rng.uniform(80, 160, n), "torque_Nm": rng.uniform(5e3, 15e3, n),
                       "rop_m_per_h": rng.uniform(5, 40, n), "flow_gpm": np.full(n, 800.0),
                       "spp_psi": np.full(n, 2500.0)})
    return DrillOffLog(df, dict(meta or {}), "field.las")


def test_interval_values_by_hand():
    log = _log()
    d = log.data.copy()
    d.loc[3, "wob_kN"] = np.nan        # a masked row: counted out of the means
    d.loc[5, "rop_m_per_h"] = 0.0      # not drilling: no ROP, no MSE for that row
    log = DrillOffLog(d, {"run": "F-14"}, "field.las")
    res = analyse_depth_intervals(log, interval_m=5.0, bit_diameter_mm=215.9)
    tab = res.intervals
    assert list(tab["depth_top_m"]) == [1000.0, 1005.0, 1010.0, 1015.0]
    assert list(tab["n_rows"]) == [10, 10, 10, 10]
    first = d.iloc[:10]
    row = tab.iloc[0]
    assert row["n_wob"] == 9 and row["n_rop"] == 9
    assert row["wob_kN"] == pytest.approx(first["wob_kN"].drop(index=3).mean(), rel=1e-12)
    assert row["rpm"] == pytest.approx(first["rpm"].mean(), rel=1e-12)
    # drilled length / time: 9 rows of equal length over sum(dz / ROP)
    r = first["rop_m_per_h"].drop(index=5)
    assert row["rop_m_per_h"] == pytest.approx(9 / np.sum(1 / r), rel=1e-12)
    # Teale per row by hand: W/A + 2 pi N T / (A ROP), N in rev/s, ROP in m/s
    a = np.pi * 0.2159 ** 2 / 4
    ok = first.drop(index=[3, 5])
    by_hand = (ok["wob_kN"] * 1e3 / a + 2 * np.pi * ok["rpm"] / 60 * ok["torque_Nm"] /
               (a * ok["rop_m_per_h"] / 3600)) / 1e6
    assert row["n_mse"] == 8 and row["mse_MPa"] == pytest.approx(by_hand.mean(), rel=1e-12)
    assert row["mse_MPa"] == pytest.approx(np.mean(teale_mse(
        ok["wob_kN"] * 1e3, ok["torque_Nm"], ok["rpm"], ok["rop_m_per_h"], 0.2159)) / 1e6,
        rel=1e-12)
    assert row["mse_torque"] == "surface" and row["run"] == "F-14"


def test_without_bit_diameter_no_mse():
    tab = analyse_depth_intervals(_log(), interval_m=10.0).intervals
    assert tab["mse_MPa"].isna().all() and (tab["n_mse"] == 0).all()
    assert set(tab["mse_torque"]) == {"none (no bit diameter)"}
    # the log's own bit diameter and torque location are used
    tab = analyse_depth_intervals(_log(meta={"bit_diameter_mm": 311.15,
                                             "torque_location": "bit"})).intervals
    assert tab["mse_MPa"].notna().all() and set(tab["mse_torque"]) == {"bit"}


def test_interval_errors():
    log = _log()
    with pytest.raises(InputError, match=r"field\.las: drill-off log has no 'depth_mm'"):
        analyse_depth_intervals(DrillOffLog(log.data.drop(columns="depth_mm"), {}, "field.las"))
    with pytest.raises(InputError, match=r"interval_m: expected a positive length"):
        analyse_depth_intervals(log, interval_m=0.0)
    with pytest.raises(InputError, match=r"torque_location: expected 'bit' or 'surface'"):
        analyse_depth_intervals(log, torque_location="kelly")


RIG = """~Version
 VERS. 2.0 : LAS 2.0
 WRAP. NO : one line per depth step
~Well
 STRT.M 1000.0 : START
 STOP.M 1001.0 : STOP
 STEP.M 0.5 : STEP
 NULL. -999.25 : NULL
~Curve
 DEPT .M : depth
 SWOB .KKGF : surface WOB
 TQA .KMN : surface torque
 RPM .RPM : rotary speed
 ROP5 .M/HR : ROP
~A
1000.0 -3.0 10.0 100.0 20.0
1000.5 5.0 -1.0 100.0 20.0
1001.0 6.0 12.0 110.0 -999.25
"""


def test_masked_rows_counted_from_the_loader(tmp_path):
    from labdata.io import read_drilloff
    p = tmp_path / "rig.las"
    p.write_text(RIG)
    rec = read_drilloff(p)
    row = analyse_depth_intervals(rec, interval_m=5.0).intervals.iloc[0]
    assert row["n_rows"] == 3 and row["n_masked_wob"] == 1 and row["n_masked_torque"] == 1
    assert row["n_wob"] == 2 and row["wob_kN"] == pytest.approx(5.5 * 9.80665, rel=1e-12)
    assert row["torque_Nm"] == pytest.approx(11e3, rel=1e-12)
    assert row["n_rop"] == 2 and row["n_masked_rop"] == 0  # the NULL is not a masked value


def test_cli_intervals_for_a_depth_log_steps_for_a_lab_log(tmp_path, capsys):
    from labdata.virtuallab import drilloff as vd
    from labdata.io import write_drilloff
    from reports.cli import main
    p = tmp_path / "rig.las"
    p.write_text(RIG)
    rec, _ = vd.simulate_drilloff_log(vd.plan_lab_runs("small")[0], np.random.default_rng(0))
    lab = write_drilloff(rec, tmp_path / "lab.csv")
    assert main(["drilloff", str(p), str(lab), "--json", "--interval-m", "0.5"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["steps"]) == 1 and doc["steps"][0]["source"].endswith("lab.csv")
    res, = doc["intervals"]
    assert res["source"].endswith("rig.las") and len(res["rows"]) == 3
    assert "depth-indexed log (DEPT) with no time column" in res["note"]
    with pytest.raises(SystemExit) as exc:  # argparse's usage error
        main(["drilloff", str(p), "--interval-m", "-2"])
    assert exc.value.code == 2
    assert "expected a positive depth interval [m], got -2" in capsys.readouterr().err


def test_time_log_without_steps_falls_back_to_intervals(tmp_path, capsys):
    """A time log whose bit never goes on bottom has no WOB step: depth intervals, with
    the step detector's reason."""
    from labdata.analysis_cli import drilloff_report
    from labdata.io import write_drilloff
    rng = np.random.default_rng(1)
    t = np.arange(600) * 0.5
    df = pd.DataFrame({"time_s": t, "depth_mm": 1e6 + 0.2 * t,
                       "wob_kN": rng.normal(0, 0.01, t.size), "rpm": np.full(t.size, 60.0)})
    p = write_drilloff(DrillOffLog(df, {"run": "trip"}), tmp_path / "trip.csv")
    steps, founder, failures, window, intervals = drilloff_report([p], interval_m=0.01)
    assert len(steps) == 0 and failures == [] and len(intervals) == 1
    assert intervals[0].reason.startswith("no constant-WOB steps (wob: no")


def test_step_analysis_of_a_depth_log_says_what_to_do():
    from labdata.analysis.drilloff import NoStepsError, analyse_drilloff
    with pytest.raises(NoStepsError, match=r"field\.las: depth-indexed log with no time "
                                           r"column: .*analyse_depth_intervals"):
        analyse_drilloff(_log())
