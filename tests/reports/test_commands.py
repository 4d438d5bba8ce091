"""``bitrock report`` through reports.cli.main, and the DEM comparison section."""
import numpy as np
import pandas as pd
import pytest

from labdata.errors import FormatError
from reports.cli import main
from reports.sections.dem import compare, read_predictions


def _predictions(path, rows):
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_report_command_with_dem_predictions(small_campaign, tmp_path, capsys):
    # a linear DEM "prediction" per setting: interpolation must reproduce it exactly
    rows = [{"compliance": c, "wob_kN": w, "rop_m_per_h": 2.0 * w + k,
             "rop_sd_m_per_h": 0.1}
            for k, c in enumerate(["rigid", "medium", "strong"]) for w in (0.0, 5.0, 10.0)]
    rows.append({"compliance": "pvard", "wob_kN": 3.0, "rop_m_per_h": 4.0,
                 "rop_sd_m_per_h": 0.2})  # a DEM tool no measured setting is named after
    _predictions(tmp_path / "dem_rop.csv", rows)
    (tmp_path / "r.toml").write_text(
        '[report]\ntitle = "CLI <test>"\nsections = ["inventory", "drilloff", "dem", '
        '"provenance"]\nfigure_formats = ["png"]\n[drilloff]\nmax_log_figures = 0\n'
        '[dem]\npredictions = "dem_rop.csv"\n', encoding="utf-8")
    out = tmp_path / "out"
    rc = main(["report", str(small_campaign), str(out), "--config", str(tmp_path / "r.toml"),
               "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0
    assert f"report: {out / 'report.html'}" in text
    assert "  dem         ok" in text and "  drilloff    ok" in text
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "CLI &lt;test&gt;" in html
    assert "DEM setting(s) pvard match no measured compliance setting" in html
    cmp = pd.read_csv(out / "tables" / "dem_vs_measured.csv")
    offset = cmp["compliance"].map({"rigid": 0.0, "medium": 1.0, "strong": 2.0})
    assert cmp["dem_rop_m_per_h"].to_numpy() == pytest.approx(
        (2.0 * cmp["wob_kN"] + offset).to_numpy(), rel=1e-5)
    # three values each printed to 6 significant digits (~1e1 m/h): 1.5e-4 m/h at most
    assert cmp["residual_m_per_h"].to_numpy() == pytest.approx(
        (cmp["measured_rop_m_per_h"] - cmp["dem_rop_m_per_h"]).to_numpy(), abs=1.5e-4)
    err = pd.read_csv(out / "tables" / "dem_error.csv").set_index("compliance")
    for comp, g in cmp.groupby("compliance"):
        assert err.loc[comp, "rmse_m_per_h"] == pytest.approx(
            np.sqrt(np.mean(g["residual_m_per_h"] ** 2)), rel=1e-5)
    assert (out / "figures" / "dem_vs_measured.png").is_file()
    assert not (out / "figures" / "dem_vs_measured.svg").exists()


def test_report_command_errors(small_campaign, tmp_path, capsys):
    (tmp_path / "bad.toml").write_text("[report]\ncolour = 'red'\n", encoding="utf-8")
    rc = main(["report", str(small_campaign), str(tmp_path / "o"), "--config",
               str(tmp_path / "bad.toml")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "bitrock report: error:" in err and "unknown key 'colour' in [report]" in err
    rc = main(["report", str(tmp_path / "missing"), str(tmp_path / "o")])
    assert rc == 2 and "campaign folder not found" in capsys.readouterr().err


def test_dem_compare_does_not_extrapolate():
    pred = pd.DataFrame({"compliance": ["rigid", "rigid"], "wob_kN": [2.0, 4.0],
                         "rop_m_per_h": [1.0, 3.0]})
    meas = pd.DataFrame({"compliance": ["rigid", "rigid", "strong"], "run": ["a", "b", "c"],
                         "step": [1, 1, 1], "wob_kN": [3.0, 5.0, 3.0],
                         "rop_m_per_h": [2.5, 4.0, 1.0], "rop_ci_low_m_per_h": [2.0, 3.5, 0.5],
                         "rop_ci_high_m_per_h": [3.0, 4.5, 1.5]})
    out = compare(meas, pred)
    assert out["dem_rop_m_per_h"].iloc[0] == pytest.approx(2.0)  # halfway: (1 + 3) / 2
    assert out["residual_m_per_h"].iloc[0] == pytest.approx(0.5)
    assert out["dem_rop_m_per_h"].iloc[1:].isna().all()  # out of range / no predictions


def test_bad_dem_predictions(tmp_path):
    p = _predictions(tmp_path / "p.csv", [{"compliance": "rigid", "wob_kN": 1.0}])
    with pytest.raises(FormatError, match=r"p\.csv.*missing column\(s\) rop_m_per_h"):
        read_predictions(p)
    (tmp_path / "q.csv").write_text("compliance,wob_kN,rop_m_per_h\nrigid,1,2\nrigid,x,3\n")
    with pytest.raises(FormatError, match=r"q\.csv.*line 3.*wob_kN.*non-numeric value 'x'"):
        read_predictions(tmp_path / "q.csv")


def test_bitrock_script_has_the_report_command():
    import shutil
    import subprocess
    exe = shutil.which("bitrock")
    if exe is None:
        pytest.skip("the bitrock console script is not installed (pip install -e .)")
    proc = subprocess.run([exe, "report", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0
    assert "CAMPAIGN OUT" in proc.stdout and "provenance.json" in proc.stdout


def test_run_demo_report_is_the_default_report(monkeypatch, tmp_path):
    import reports.report as rr
    calls = []
    monkeypatch.setattr(rr, "build_report", lambda *a, **k: calls.append((a, k)) or "done")
    assert rr.run_demo_report(tmp_path / "c", tmp_path / "o", progress=False) == "done"
    assert calls == [((tmp_path / "c", tmp_path / "o", None, False), {})]


def test_dem_sweep_rows_become_predictions(tmp_path):
    """`bitrock dem sweep --json` rows: mean and sd over seeds, bit WOB = 2 x cutter load."""
    import json
    rows = [{"tool": "rigid", "wob_N": 1000.0, "seed": s, "rop_m_per_h": r,
             "pressure_Pa": 101325.0} for s, r in ((0, 2.0), (1, 4.0), (2, 3.0))]
    rows += [{"tool": "pvard", "wob_N": 1500.0, "seed": 0, "rop_m_per_h": 5.0,
              "pressure_Pa": 101325.0}]
    p = tmp_path / "sweep.json"
    p.write_text(json.dumps(rows))
    pred = read_predictions(p).set_index("compliance")
    assert pred.loc["rigid", "wob_kN"] == pytest.approx(2.0)  # 2 cutters x 1 kN
    assert pred.loc["rigid", "rop_m_per_h"] == pytest.approx(3.0)
    assert pred.loc["rigid", "rop_sd_m_per_h"] == pytest.approx(1.0)  # sd of 2, 4, 3
    assert pred.loc["rigid", "n_seeds"] == 3
    assert pred.loc["pvard", "wob_kN"] == pytest.approx(3.0)
    assert np.isnan(pred.loc["pvard", "rop_sd_m_per_h"])  # one seed: no scatter
    from reports.sections.dem import from_sweep
    named = from_sweep(pd.DataFrame(rows), tool_compliance={"pvard": "medium"})
    assert sorted(named["compliance"]) == ["medium", "rigid"]
    two = pd.DataFrame(rows[:1] + [{**rows[1], "pressure_Pa": 5e6}])
    with pytest.raises(FormatError, match=r"several confining pressures"):
        from_sweep(two, where="s.csv")
    with pytest.raises(FormatError, match=r"not a DEM sweep table: missing column\(s\) wob_N"):
        from_sweep(pd.DataFrame([{"tool": "rigid", "rop_m_per_h": 1.0}]), where="s.csv")
