"""`bitrock damper analyze|surface` through reports.cli.main, one subprocess call, and the
figure functions."""
import json
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from damper.analysis import analyze_record
from damper.figures import hysteresis_figure, residual_figure, surface_figure
from damper.surfaces import THESIS_K_SURFACE, fit_surface
from labdata import io
from labdata.virtuallab.actuator import (LinearElement, generate_actuator_campaign,
                                         simulate_actuator_test)
from reports.cli import main


@pytest.fixture(scope="module")
def lab_folder(tmp_path_factory):
    """Eight small-campaign records written as the lab would (CSV, TDMS, LVM)."""
    folder = tmp_path_factory.mktemp("actuator")
    out = generate_actuator_campaign(np.random.default_rng(5), size="small")
    suffixes = [".csv", ".tdms", ".lvm", ".csv", ".csv", ".csv", ".csv", ".csv"]
    truths = {}
    for (rec, truth), suf in zip(out, suffixes):
        path = folder / f"{rec.name}{suf}"
        io.write_actuator(rec, path)
        truths[rec.name] = truth
    return folder, truths


def test_analyze_json_fields_and_values(lab_folder, capsys):
    folder, truths = lab_folder
    rc = main(["damper", "analyze", str(folder), "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["failures"] == []
    rows = doc["records"]
    assert len(rows) == 8
    for row in rows:
        truth = truths[row["record"]]
        for m in ("slope", "energy", "harmonic", "joint_ls"):
            assert row[f"{m}_stiffness_ci_low_kN_mm"] <= row[f"{m}_stiffness_kN_mm"] \
                <= row[f"{m}_stiffness_ci_high_kN_mm"]
            assert row[f"{m}_stiffness_kN_mm"] == pytest.approx(truth["stiffness_kN_mm"], rel=0.01)
            assert row[f"{m}_damping_Ns_mm"] == pytest.approx(truth["damping_Ns_mm"], rel=0.05)
        assert row["element"] in ("spring", "rubber") and row["rings"] > 0
        assert row["amplitude_mm"] == pytest.approx(truth["amplitude_mm"], rel=3e-3)
        assert 0 < row["loss_factor"] < 1
        assert row["nonlinear"] is False
        assert row["agreement_verdict"].startswith("estimators agree")
    assert set(doc["dependence"]) == {"stiffness_kN_mm", "damping_Ns_mm"}


def test_analyze_table_and_partial_failure(lab_folder, tmp_path, capsys):
    folder, _ = lab_folder
    rec, _ = simulate_actuator_test(LinearElement(5, 20), 7.0, 1.0, 5.0, n_cycles=3,
                                    rng=np.random.default_rng(0), name="short")
    bad = tmp_path / "short.csv"
    io.write_actuator(rec, bad)
    good = sorted(folder.glob("*.csv"))[0]
    rc = main(["damper", "analyze", str(good), str(bad)])
    captured = capsys.readouterr()
    assert rc == 1
    assert "could not analyse" in captured.err and "short" in captured.err \
        and "cycles" in captured.err
    assert "K_harmonic_kN_mm" in captured.out and "linear" in captured.out


def test_analyze_nothing_usable_exits_2(tmp_path, capsys):
    rec, _ = simulate_actuator_test(LinearElement(5, 20), 7.0, 1.0, 5.0, n_cycles=3,
                                    rng=np.random.default_rng(0), name="short")
    bad = tmp_path / "short.csv"
    io.write_actuator(rec, bad)
    rc = main(["damper", "analyze", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "no actuator record could be analysed" in err
    assert "short" in err


def test_surface_command(tmp_path, capsys):
    out = generate_actuator_campaign(np.random.default_rng(11), effects={"thesis_surface"})
    for rec, _ in out:
        if rec.meta["element"] == "spring" and rec.meta["rings"] == 6:
            io.write_actuator(rec, tmp_path / f"{rec.name}.csv")
    rc = main(["damper", "surface", str(tmp_path), "--target", "K", "--json",
               "--figure", str(tmp_path / "surf.png")])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fit"]["n"] == 20 and doc["fit"]["r_squared"] > 0.99
    assert doc["reference"]["name"] == "thesis K"
    assert doc["reference"]["wald_p_value"] > 1e-3
    assert (tmp_path / "surf.png").stat().st_size > 1000
    few = sorted(tmp_path.glob("*.csv"))[:5]  # a formula of 3 terms needs > 3 records
    rc = main(["damper", "surface", *map(str, few), "--formula", "x + y"])
    text = capsys.readouterr().out
    assert rc == 0 and "stiffness_kN_mm ~ x + y" in text
    rc = main(["damper", "surface", str(few[0]), "--element", "rubber"])
    assert rc == 2 and "no analysed record of that element" in capsys.readouterr().err


def test_bitrock_script_subprocess(lab_folder):
    folder, _ = lab_folder
    f = sorted(folder.glob("*.csv"))[0]
    proc = subprocess.run([sys.executable, "-c", "import sys; from reports.cli import main; "
                           "sys.exit(main())", "damper", "analyze", str(f), "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["records"][0]["cycles"] >= 5


def test_figures_return_matplotlib_figures():
    rec, _ = simulate_actuator_test(LinearElement(5, 20), 7.0, 1.0, 5.0,
                                    rng=np.random.default_rng(0))
    a = analyze_record(rec)
    fig = hysteresis_figure(a)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    assert "harmonic fit" in fig.axes[0].get_legend().get_texts()[0].get_text()
    f2 = surface_figure(THESIS_K_SURFACE)
    assert isinstance(f2, Figure) and len(f2.axes) == 2  # map + colour bar
    import pandas as pd
    df = pd.DataFrame({"amplitude_mm": np.repeat([0.5, 1, 1.5, 2], 5),
                       "frequency_hz": np.tile([4.5, 7, 14, 17, 19], 4)})
    df["stiffness_kN_mm"] = THESIS_K_SURFACE.evaluate(df.amplitude_mm, df.frequency_hz) + \
        np.random.default_rng(0).normal(0, 0.1, len(df))
    fit = fit_surface(df)
    assert isinstance(surface_figure(fit), Figure)
    assert isinstance(residual_figure(fit), Figure)


def test_analyze_model_strict_and_min_cycles(tmp_path, capsys):
    """--model auto on a friction element: the chosen law is Bingham or a hysteretic one, with
    its NRMSE and parameter intervals in the JSON rows, and the yield force near the truth;
    --strict refuses a 3 % metadata frequency mismatch that is otherwise a QC flag;
    --min-cycles below 2 is an error naming the option."""
    from labdata.virtuallab.actuator import FrictionElement, Rig
    rec, truth = simulate_actuator_test(FrictionElement(5.0, 5.0, 1.0, smoothing_mm_s=0.5), 4.5,
                                        1.0, 5.0, rig=Rig(rampdown_cycles=2.0), n_cycles=10,
                                        rng=np.random.default_rng(0), name="fric")
    rec.meta["frequency_hz"] = 4.5 * 1.03
    path = tmp_path / "fric.csv"
    io.write_actuator(rec, path)
    rc = main(["damper", "analyze", str(path), "--json", "--model", "auto"])
    assert rc == 0
    row = json.loads(capsys.readouterr().out)["records"][0]
    assert row["model"] in ("bingham", "dahl", "boucwen")
    assert row["bingham_Fy_kN"] == pytest.approx(1.0, rel=0.1)
    assert row["bingham_Fy_kN_ci_low"] <= row["bingham_Fy_kN"] <= row["bingham_Fy_kN_ci_high"]
    assert row["bingham_nrmse_pct"] < 0.5 * row["linear_nrmse_pct"]
    assert row["yield_friction_flagged"] and row["yield_force_kN"] == pytest.approx(1.0, rel=0.1)
    assert row["frequency_metadata_flagged"] and row["ramp_down_cycles"] >= 1
    rc = main(["damper", "analyze", str(path), "--strict"])
    err = capsys.readouterr().err
    assert rc == 2 and "strict mode refuses the mismatch" in err and "Traceback" not in err
    rc = main(["damper", "analyze", str(path), "--min-cycles", "1"])
    assert rc == 2 and "--min-cycles 1" in capsys.readouterr().err
