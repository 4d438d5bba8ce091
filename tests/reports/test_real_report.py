"""`bitrock demo OUT --real` and `bitrock report` on folders of measured files, end to end.

References: the corpus README's independent first-harmonic values (UTFSM 10 mm 1 Hz:
K' 1.38 N/mm, C_eq 3.35 N s/mm at 0 A; 17.6 N/mm, 26.9 N s/mm at 1 A), the NGI
workbook's own d-values, the okubo side-car's catalogue location and picks.
"""
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

from tests.conftest import REAL_DATA, needs_real
from tests.reports.test_browser import _assert_rendered, needs_browser, render_check

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "examples" / "real"
SECTIONS = {"inventory", "damper", "drilloff", "cuttings", "acoustic", "dem", "validation",
            "provenance"}


@pytest.fixture(scope="session")
def real_demo(tmp_path_factory):
    """`bitrock demo OUT --real` once per session (in process): out folder, stdout, stderr."""
    import contextlib
    import io

    from reports.cli import main
    out = tmp_path_factory.mktemp("real") / "demo"
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        rc = main(["demo", str(out), "--real"])
    return SimpleNamespace(rc=rc, out=out, report=out / "report", stdout=so.getvalue(),
                           stderr=se.getvalue())


def _status(text):
    return dict(line.split() for line in text.splitlines()
                if line.startswith("  ") and len(line.split()) == 2
                and line.split()[0] in SECTIONS)


def test_demo_real_writes_the_report_of_the_sample_set(real_demo):
    assert real_demo.rc == 0, real_demo.stderr
    status = _status(real_demo.stdout)
    assert set(status) == SECTIONS, real_demo.stdout
    # the sample set holds actuator, sieve and AE files: those sections are complete
    for key in ("inventory", "damper", "cuttings", "acoustic", "provenance"):
        assert status[key] == "ok", (key, real_demo.stdout)
    prov = json.loads((real_demo.report / "provenance.json").read_text(encoding="utf-8"))
    # no section fails silently: every one not ok says why, in the provenance and stdout
    for sec in prov["sections"]:
        assert sec["status"] != "error", sec
        if sec["status"] != "ok":
            assert sec["reason"] or sec["gaps"], sec
            for why in [sec["reason"]] + sec["gaps"]:
                if why:
                    assert f"{sec['title']}: {why}" in real_demo.stdout
    # built from the shipped files: every input file's hash is the manifest's
    man = {f["file"]: f["sha256"] for f in json.loads(
        (SAMPLES / "MANIFEST.json").read_text(encoding="utf-8"))["files"]}
    inv = pd.read_csv(real_demo.report / "tables" / "inventory.csv")
    assert len(inv) == 12 and set(inv["path"]) <= set(man)
    assert "Traceback" not in real_demo.stdout + real_demo.stderr


def test_demo_real_prints_progress(real_demo):
    err = real_demo.stderr
    assert "bitrock demo --real" in err and "bitrock report: loading" in err
    for i, key in enumerate(["inventory", "damper", "drilloff", "cuttings", "acoustic", "dem",
                             "validation", "provenance"], 1):
        assert f"[{i}/8] {key}: " in err, err


def test_real_damper_against_the_corpus_reference(real_demo):
    tab = pd.read_csv(real_demo.report / "tables" / "damper_vs_coil.csv").set_index("record")
    # first-harmonic K' and C_eq of the corpus README; 5 % (the measured amplitude and
    # the estimator's steady-cycle window differ slightly from the README's computation)
    for rec, k_ref, c_ref in (("10mm1Hz0A", 1.38, 3.35), ("10mm1Hz1A", 17.6, 26.9)):
        assert tab.loc[rec, "stiffness_N_mm"] == pytest.approx(k_ref, rel=0.05)
        assert tab.loc[rec, "damping_Ns_mm"] == pytest.approx(c_ref, rel=0.05)
        lo, hi = tab.loc[rec, "stiffness_ci_low_N_mm"], tab.loc[rec, "stiffness_ci_high_N_mm"]
        assert lo <= tab.loc[rec, "stiffness_N_mm"] <= hi
    # an MR damper's yield force grows with the coil current (README: fires at 1 A)
    utfsm = tab[tab["current_a"].notna()]
    for f, g in utfsm.groupby(utfsm["frequency_hz"].round(1)):
        g = g.sort_values("current_a")
        if len(g) > 1:
            assert g["yield_force_N"].is_monotonic_increasing, g
    utfpr = tab[tab["coil_voltage_v"].notna()].sort_values("coil_voltage_v")
    assert utfpr["yield_force_N"].is_monotonic_increasing
    laws = pd.read_csv(real_demo.report / "tables" / "damper_force_laws.csv")
    chosen = laws[laws["chosen"]]
    assert len(chosen) == 9
    # the corpus README: the thesis's Bouc-Wen re-simulated is within 5-7 % NRMSE; the
    # chosen law (fitted per record) must do at least as well as 12 %
    assert (chosen["nrmse_pct"] < 12).all(), chosen[["record", "law", "nrmse_pct"]]
    assert (chosen["law"] != "linear").all()  # strongly nonlinear: never an ellipse
    html = (real_demo.report / "report.html").read_text(encoding="utf-8")
    assert "the fitted" in html and "equivalent-linear ellipse" in html


def test_real_sieve_and_ae_against_their_references(real_demo):
    lab = pd.read_csv(real_demo.report / "tables" / "sieve_lab_values.csv")
    assert len(lab) == 10  # every curve of the workbook, not only the first
    for d in ("d10", "d30", "d60"):
        # the README: the lab's values are linear interpolation, which we use: round-off
        assert (lab[f"{d}_mm"] - lab[f"lab_{d}_mm"]).abs().max() < 1e-9
    loc = pd.read_csv(real_demo.report / "tables" / "ae_event_locations.csv")
    assert len(loc) == 2
    # the catalogue relocated by waveform fitting; our P picks: within 10 mm (the sensors
    # are 250 mm apart; 1 us of pick error is 6 mm at 6200 m/s)
    assert (loc["offset_from_catalogue_mm"] < 10).all(), loc
    assert (loc["clear_pick_vs_catalogue_median_abs_us"] < 2).all()  # README: about 1 us
    figs = {p.name for p in (real_demo.report / "figures").glob("*.png")}
    assert {"damper_vs_coil.png", "sieve_lab_values.png",
            "ae_location_event_fb03-087__0004.png"} <= figs


def test_real_key_results_state_units(real_demo):
    prov = json.loads((real_demo.report / "provenance.json").read_text(encoding="utf-8"))
    lines = prov["highlights"]
    assert any("N at 0 A" in h and "N at 1 A" in h for h in lines), lines
    assert any("mm from the catalogue" in h for h in lines), lines
    for h in lines:
        if "RMSE" in h or "NRMSE" in h:
            assert any(u in h for u in (" m/h", " kN/mm", " N s/mm", "% of the peak")), h


@needs_browser
def test_real_demo_report_renders_in_a_browser(real_demo, tmp_path):
    out = real_demo.report
    result = SimpleNamespace(figures=sorted(out.glob("figures/*.png")),
                             sections=list(_status(real_demo.stdout)))
    _assert_rendered(render_check(out / "report.html", tmp_path), result)


def test_demo_real_without_the_samples_is_a_clear_error(tmp_path, capsys):
    from reports.cli import main
    rc = main(["demo", str(tmp_path / "o"), "--real", "--samples", str(tmp_path / "none")])
    err = capsys.readouterr().err
    assert rc == 2 and "real sample set is not there" in err and "Traceback" not in err
    assert main(["demo", str(tmp_path / "o2"), "--samples", str(SAMPLES)]) == 2
    assert "--samples: only with --real" in capsys.readouterr().err


def test_report_cli_on_the_sample_folder_needs_no_format(tmp_path):
    """The shipped folders carry bitrock-format.toml: the loaders find it (subprocess, as
    a user types it)."""
    import os
    import subprocess
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "reports.cli", "inspect", "--json",
                          str(SAMPLES / "actuator")], capture_output=True, text=True,
                         env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    text = json.dumps(doc)
    assert "10mm1Hz1A" in text and "ensaio.A.1" in text


@needs_real
def test_corpus_profile_reads_like_the_per_lab_profiles():
    """examples/real/profiles/corpus.toml (one profile for the whole mixed corpus folder)
    maps every actuator file exactly as utfsm.toml / utfpr.toml do."""
    from labdata.io import load
    from labdata.io.profile import load_profile, use_profile
    corpus = load_profile(SAMPLES / "profiles" / "corpus.toml")
    for lab, prof in (("mr_damper_utfsm", "utfsm.toml"), ("mr_damper_utfpr", "utfpr.toml")):
        own = load_profile(SAMPLES / "profiles" / prof)
        files = sorted(p for p in (REAL_DATA / "actuator" / lab).iterdir()
                       if p.suffix in (".txt", ".mat") and not own.ignores(p))
        assert files
        for p in files[::7]:
            with use_profile(own):
                a = load(p, qc=False)
            with use_profile(corpus):
                b = load(p, qc=False)
            assert a.meta == b.meta, p.name
            pd.testing.assert_frame_equal(a.data, b.data)


@pytest.mark.slow
@needs_real
@needs_browser
def test_report_on_the_whole_corpus(tmp_path, capsys):
    """`bitrock report --format examples/real/profiles/corpus.toml ../shared/real OUT`:
    every kind (two damper labs, AE events, sieve workbook, Volve field logs) with no
    traceback and no silent section; rendered in chromium."""
    from reports.cli import main
    out = tmp_path / "corpus"
    rc = main(["report", "--format", str(SAMPLES / "profiles" / "corpus.toml"),
               str(REAL_DATA), str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0
    status = _status(text)
    assert set(status) == SECTIONS and "error" not in status.values(), text
    assert status["damper"] == "ok" and status["cuttings"] == "ok"
    assert status["acoustic"] == "ok"
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "no drill-off steps in a depth-indexed field log: interval table instead" in html
    iv = pd.read_csv(out / "tables" / "drilloff_intervals.csv")
    assert iv["source"].nunique() == 3
    result = SimpleNamespace(figures=sorted(out.glob("figures/*.png")),
                             sections=list(status))
    _assert_rendered(render_check(out / "report.html", tmp_path), result)
