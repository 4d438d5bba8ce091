"""``bitrock loop`` through reports.cli.main, and the loop's figures."""
import json

import numpy as np
import pytest
from matplotlib.figure import Figure

from labdata.io import write_drilloff
from labdata.virtuallab.drilloff import generate_drilloff_campaign, plan_lab_runs
from reports.cli import main
from reports.validation.figures import (plot_error_bars, plot_measured_vs_predicted,
                                        plot_residuals_before_after)
from reports.validation.loop import loop_drilloff
from reports.validation.study import virtual_step_table

SEED = 30_600


@pytest.fixture(scope="module")
def holddown_table():
    return virtual_step_table(SEED, ("bhp_holddown",))


def test_cli_table_json(tmp_path, capsys, calibration, holddown_table):
    tab = tmp_path / "steps.csv"
    cal = tmp_path / "cal.csv"
    holddown_table.to_csv(tab, index=False)
    calibration.to_csv(cal, index=False)
    rc = main(["loop", str(tab), "--calibration", str(cal), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["found"] == ["bhp_holddown"]
    it = out["iterations"][0]
    assert {"effect", "p_value", "p_adjusted", "size", "error_before", "error_after"} <= set(it)
    assert it["error_after"]["rmse"] < 0.5 * it["error_before"]["rmse"]
    assert out["iterations"][-1]["effect"] is None


def test_cli_campaign_folder_and_figures(tmp_path, capsys, calibration):
    rng = np.random.default_rng(SEED + 1)
    folder = tmp_path / "campaign"
    folder.mkdir()
    for rec, _ in generate_drilloff_campaign(plan_lab_runs(), rng, {"bit_wear"}):
        write_drilloff(rec, folder / f"{rec.meta['run']}.csv")
    cal = tmp_path / "cal.csv"
    calibration.to_csv(cal, index=False)
    figs = tmp_path / "figs"
    rc = main(["loop", str(folder), "--calibration", str(cal), "--figures", str(figs)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "bit_wear" in text and "wear_length_m" in text
    assert sorted(p.name for p in figs.iterdir()) == [
        "loop_errors.png", "loop_measured_predicted.png", "loop_residuals.png"]


def test_cli_damper_table_with_formula(tmp_path, capsys, rng):
    n = 40
    x = rng.uniform(0.5, 2, n)
    y = rng.choice([4.5, 7.0, 14.0, 17.0, 19.0], n)
    t = rng.uniform(15, 45, n)
    k = 40 * (1 + 0.03 * x) * (1 - 0.006 * (t - 20)) * (1 + rng.normal(0, 0.003, n))
    path = tmp_path / "damper.csv"
    path.write_text("amplitude_mm,frequency_hz,temperature_c,stiffness_kN_mm\n" + "\n".join(
        f"{a},{b},{c},{d}" for a, b, c, d in zip(x, y, t, k)))
    rc = main(["loop", str(path), "--model", "x + y", "--target", "stiffness_kN_mm",
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["found"] == ["generic:temperature_c"]


@pytest.mark.parametrize("argv,msg", [
    (["loop", "{tmp}/missing.csv"], "no such file"),
    (["loop", "{tmp}/bad.csv"], "bad.csv: "),
    (["loop", "{tmp}/ok.csv", "--model", "poly8"], "--target is required"),
    (["loop", "{tmp}/ok.csv", "--model", "x", "--target", "k", "--calibration", "c.csv"],
     "--calibration applies to the rom model only"),
    (["loop", "{tmp}/ok.csv", "--model", "x", "--target", "k", "--candidates", "ghost"],
     "unknown \\['ghost'\\]"),
    (["loop", "{tmp}/ok.csv", "--model", "x", "--target", "k", "--groups", "nope"],
     "--groups: column 'nope' not in the table"),
    (["loop", "{tmp}/empty"], "no drill-off log"),
])
def test_cli_errors(tmp_path, capsys, argv, msg):
    import re
    (tmp_path / "bad.csv").write_bytes(b"a,b\n1,2,3,4\n\xff\xfe,\x00\n")
    (tmp_path / "ok.csv").write_text("x,k\n" + "\n".join(f"{i},{2 * i}" for i in range(10)))
    (tmp_path / "empty").mkdir()
    rc = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert re.search(msg, err), err


def test_figures(calibration, holddown_table):
    res = loop_drilloff(holddown_table, calibration=calibration, n_boot=50)
    f1 = plot_residuals_before_after(res, holddown_table)
    f2 = plot_error_bars(res)
    f3 = plot_measured_vs_predicted(res)
    assert all(isinstance(f, Figure) for f in (f1, f2, f3))
    lines = f1.axes[0].get_lines()
    # residuals before / after: one point per step each (the 0-line first)
    assert [len(ln.get_xdata()) for ln in lines[1:]] == [15, 15]
    np.testing.assert_allclose(lines[2].get_ydata(), res.y - res.cv_pred_final)
    assert len(f2.axes[0].get_xticklabels()) == 2  # initial + one effect
    from labdata.errors import InputError
    with pytest.raises(InputError, match="table has 3 rows, the loop ran on 15"):
        plot_residuals_before_after(res, holddown_table.iloc[:3])
