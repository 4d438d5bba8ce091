"""``bitrock drilloff`` and ``bitrock sieve`` through reports.cli.main; the figures."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from labdata.virtuallab import cuttings as vc
from labdata.virtuallab import drilloff as vd
from reports.cli import main

io = pytest.importorskip("labdata.io")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("lab")
    (root / "drilloff").mkdir()
    (root / "sieve").mkdir()
    runs = vd.plan_lab_runs("small")
    rng = np.random.default_rng(7)
    logs = vd.generate_drilloff_campaign(runs + vd.plan_field_runs("small"), rng)
    for i, (rec, _) in enumerate(logs):
        units = {"wob": "kg", "depth": "mm"} if i < 3 else {"wob": "klbf", "depth": "ft",
                                                             "torque": "ftlb"}
        io.write_drilloff(rec, root / "drilloff" / f"{i:02d}_{rec.name}.csv", units=units)
    for i, (rec, _) in enumerate(vc.generate_sieve_campaign(runs, rng)):
        io.write_sieve(rec, root / "sieve" / f"{i:02d}_{rec.name}{'.xlsx' if i == 1 else '.csv'}")
    (root / "sieve" / "broken.csv").write_text("# sample: bad\n# dry_mass_g: 1\n"
                                               "aperture_um,retained_g\n2000,5\n0,1\n")
    return root


def test_drilloff_json(folder, capsys):
    assert main(["drilloff", str(folder / "drilloff"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    steps = out["steps"]
    assert len(steps) == 3 + 5
    assert {"wob_kN", "wob_kgf", "rop_m_per_h", "rop_ci_low_m_per_h", "rop_norm_m_per_h",
            "doc_mm", "mse_MPa", "mse_torque", "vib_freq_Hz"} <= set(steps[0])
    assert {s["mse_torque"] for s in steps} == {"bit", "surface-off-bottom"}
    assert out["failures"] == []
    assert {w["compliance"] for w in out["vibration_window"]} == {"rigid", "medium", "strong"}


def test_drilloff_text_and_single_file(folder, capsys):
    f = sorted((folder / "drilloff").glob("*.csv"))[0]
    assert main(["drilloff", str(f)]) == 0
    text = capsys.readouterr().out
    assert "rop_m_per_h" in text and "run-01" in text


def test_sieve_json_lists_the_broken_file(folder, capsys):
    assert main(["sieve", str(folder / "sieve"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["samples"]) == 3
    assert out["samples"][0]["best_model"] in ("rosin-rammler", "ggs", "lognormal")
    assert len(out["passing"]["run-01"]) == 10
    assert {t["compliance"] for t in out["d50_trend"]} == {"rigid", "medium", "strong"}
    (fail,) = out["failures"]
    assert fail["path"].endswith("broken.csv") and "more than the dry mass" in fail["message"]


def test_user_errors_exit_2(folder, tmp_path, capsys):
    assert main(["sieve", str(folder / "sieve" / "broken.csv")]) == 2
    err = capsys.readouterr().err
    assert "broken.csv: sieve masses sum to 6 g, more than the dry mass 1 g" in err
    bad = tmp_path / "back.csv"
    t = np.arange(0, 20, 0.01)
    z = 10 + np.where(t < 2, 0, t - 2) - np.where(t > 10, 3, 0)
    pd.DataFrame({"time_s": t, "depth_mm": z, "wob_kN": np.where(t < 2, 0, 3.0)}).to_csv(
        bad, index=False)
    assert main(["drilloff", str(bad)]) == 2
    assert "depth goes backwards" in capsys.readouterr().err
    assert main(["drilloff", str(tmp_path / "missing.csv")]) == 2


def test_bitrock_script(folder):
    r = subprocess.run([sys.executable, "-m", "reports.cli", "drilloff",
                        str(folder / "drilloff"), "--json"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout)["steps"]) == 8


def test_figures(folder):
    from labdata.analysis import figures
    from labdata.analysis.cuttings import fit_psd, percent_passing
    from labdata.analysis.drilloff import analyse_drilloff, drilloff_curves, founder_point
    recs = [io.load(p) for p in sorted((folder / "drilloff").glob("*.csv"))]
    res = [analyse_drilloff(r) for r in recs]
    cur = drilloff_curves(res)
    fr = founder_point(res[3].steps["wob_kN"], res[3].steps["rop_norm_m_per_h"])
    psds = [percent_passing(io.load(p)) for p in sorted((folder / "sieve").glob("0*"))]
    figs = [figures.depth_time_figure(recs[0], res[0]), figures.drilloff_curve_figure(
        cur, founder={recs[3].meta["compliance"]: fr}), figures.mse_figure(cur),
        figures.spectra_figure(recs[0], res[0]), figures.vibration_figure(cur),
        figures.psd_figure(psds, [fit_psd(p) for p in psds])]
    for fig in figs:
        assert isinstance(fig, Figure) and fig.axes
        assert all(ax.has_data() for ax in fig.axes)
