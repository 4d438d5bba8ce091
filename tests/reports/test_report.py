"""End to end: a campaign folder -> report.html, tables, figures, provenance."""
import hashlib
import json
import re
import shutil

import pandas as pd
import pytest

from labdata.errors import InputError
from reports.config import SECTION_KEYS
from reports.report import build_report, run_demo_report

_BUILT = ("inventory", "damper", "drilloff", "cuttings", "acoustic", "provenance")


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_every_output_is_written(full_report):
    r = full_report
    assert r.html.is_file() and r.provenance.is_file()
    assert [s.key for s in r.sections] == list(SECTION_KEYS)
    for key in _BUILT:
        assert r.status[key] in ("ok", "partial"), (key, r.status[key])
    # every table has a CSV and every figure a PNG and an SVG
    assert len(r.tables) >= 15
    for p in r.tables.values():
        assert p.suffix == ".csv" and p.stat().st_size > 0
    pngs = sorted(p for p in r.figures if p.suffix == ".png")
    svgs = sorted(p for p in r.figures if p.suffix == ".svg")
    assert len(pngs) == len(svgs) >= 10
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert all(b"<svg" in p.read_bytes()[:2000] for p in svgs)


def test_html_is_self_contained_and_has_every_section(full_report):
    html = full_report.html.read_text(encoding="utf-8")
    for key in SECTION_KEYS:
        m = re.search(rf'<section id="{key}" class="report-section"[^>]*>(.*?)</section>', html,
                      re.S)
        assert m, key
        body = re.sub(r"<h2>.*?</h2>", "", m.group(1), flags=re.S)
        assert re.search(r"<(p|table|img|ul)\b", body), f"section {key} is empty"
    # figures inline, nothing fetched from a network or another file
    imgs = re.findall(r"<img [^>]*src=\"([^\"]+)\"", html)
    assert len(imgs) == sum(1 for p in full_report.figures if p.suffix == ".png")
    assert all(s.startswith("data:image/png;base64,") for s in imgs)
    assert not re.search(r"(src|href)=\"(https?:)?//", html)
    assert "<link" not in html and "@import" not in html
    assert html.count("<script>") == 1  # the table sorter only


def test_key_results_at_the_top(full_report, small_campaign):
    man = json.loads((small_campaign / "manifest.json").read_text())
    h = full_report.highlights
    n = sum(man["counts"].values())
    assert h[0].startswith(f"{n} records ({man['counts']['actuator']} actuator")
    steps = pd.read_csv(full_report.tables["drilloff_steps"])
    rigid = steps[steps["compliance"] == "rigid"]
    assert f"Drill-off, rigid: ROP {rigid['rop_m_per_h'].min():.3g}-" in " ".join(h)
    assert any(line.startswith("Validation loop") for line in h)
    html = full_report.html.read_text(encoding="utf-8")
    assert '<section id="highlights"><h2>Key results</h2>' in html


def test_unavailable_sections_say_why(full_report):
    # the small campaign has 3 drill-off steps per setting: too few for the loop
    r = full_report
    assert r.status["validation"] == "unavailable"
    val = next(s for s in r.sections if s.key == "validation")
    assert "no loop could run" in val.reason
    assert any("no loop could run" in g for g in r.gaps)
    html = r.html.read_text(encoding="utf-8")
    assert "What this report could not show" in html
    import html as html_mod
    for gap in val.gaps:  # every reason is shown in the section itself
        assert html_mod.escape(f"Not available: {gap}") in html, gap


def test_tables_hold_the_analyses(full_report, small_campaign):
    r = full_report
    inv = pd.read_csv(r.tables["inventory"])
    man = json.loads((small_campaign / "manifest.json").read_text())
    assert sorted(inv["file"]) == sorted(f["path"] for f in man["files"])
    steps = pd.read_csv(r.tables["drilloff_steps"])
    assert set(steps["compliance"]) == {"rigid", "medium", "strong"}
    assert (steps["rop_ci_low_m_per_h"] < steps["rop_m_per_h"]).all()
    assert (steps["rop_m_per_h"] < steps["rop_ci_high_m_per_h"]).all()
    # the WOB the drill-off analysis found is the one the generator planned (1 % tolerance)
    planned = {run["run"]: run["wob_kN"] for run in man["runs"]}
    for _, row in steps.iterrows():
        assert row["wob_kN"] == pytest.approx(planned[row["run"]], rel=0.01)
    damper = pd.read_csv(r.tables["damper_records"])
    assert len(damper) == man["counts"]["actuator"]
    vs = pd.read_csv(r.tables["damper_vs_thesis"])
    from damper.surfaces import THESIS_K_SURFACE
    # the thesis column is the published polynomial, evaluated independently here
    c = THESIS_K_SURFACE.coefficients
    x, y = vs["amplitude_mm"], vs["frequency_hz"]
    k = (c["a"] * x**2 * y**2 + c["b"] * x**2 * y + c["c"] * x * y**2 + c["d"] * x**2
         + c["e"] * x + c["f"] * y**2 + c["g"] * y + c["h"])
    # amplitude and frequency are printed to 6 digits and the polynomial cancels heavily
    # (terms of ~1e3 kN/mm sum to ~10): dK/dy ~ 1e2 kN/mm/Hz x 2e-4 Hz -> 0.05 kN/mm
    assert vs["thesis_stiffness_kN_mm"].to_numpy() == pytest.approx(k.to_numpy(), abs=0.05)
    sieve = pd.read_csv(r.tables["sieve_samples"])
    assert len(sieve) == man["counts"]["sieve"]
    ae = pd.read_csv(r.tables["ae_runs"])
    assert len(ae) == man["counts"]["ae"] and ae["rop_m_per_h"].notna().all()
    # no absolute path and no time stamp of the report's making in any table; the AE
    # runs' clocks (``*_utc`` columns: the files' own record times) are data, not stamps
    for p in r.tables.values():
        text = p.read_text(encoding="utf-8")
        assert str(small_campaign) not in text, p.name
        clocks = [c for c in pd.read_csv(p, nrows=0).columns if str(c).endswith("_utc")]
        if clocks:
            text = pd.read_csv(p).drop(columns=clocks).to_csv(index=False)
        assert not re.search(r"\d{4}-\d\d-\d\dT\d\d:\d\d", text), p.name


def test_provenance_hashes_every_input(full_report, small_campaign):
    prov = json.loads(full_report.provenance.read_text(encoding="utf-8"))
    files = sorted(p for p in small_campaign.rglob("*") if p.is_file())
    assert [e["path"] for e in prov["inputs"]] == \
        [p.relative_to(small_campaign).as_posix() for p in files]
    for e, p in zip(prov["inputs"], files):
        assert e["sha256"] == _sha(p) and e["bytes"] == p.stat().st_size
    assert prov["seeds"]["campaign_seed"] == 0 and prov["seeds"]["size"] == "small"
    assert prov["versions"]["numpy"] and prov["versions"]["python"]
    assert prov["config"]["report"]["float_format"] == "%.6g"
    for name, t in prov["tables"].items():
        assert t["sha256"] == _sha(full_report.out_dir / t["path"]), name
    assert {s["key"]: s["status"] for s in prov["sections"]} == full_report.status


# settings that change only the figures: the tables must not depend on them
FEW_FIGURES = {"report": {"figure_formats": ["png"]}, "damper": {"max_hysteresis_figures": 0},
               "drilloff": {"max_log_figures": 0}}


def _same_tables(a, b, skip=()):
    assert sorted(a.tables) == sorted(b.tables)
    for name, p in a.tables.items():
        if name not in skip:
            assert b.tables[name].read_bytes() == p.read_bytes(), name


def test_rerun_reproduces_the_tables(full_report, small_campaign, tmp_path):
    """Same inputs (copied elsewhere) -> byte-identical CSV tables; only provenance_config
    differs, as it lists the (figure) settings that were changed to save time."""
    moved = tmp_path / "elsewhere"
    shutil.copytree(small_campaign, moved)
    again = build_report(moved, tmp_path / "again", FEW_FIGURES, progress=False)
    _same_tables(full_report, again, skip=("provenance_config",))
    cfg = pd.read_csv(again.tables["provenance_config"]).set_index(["table", "key"])
    assert cfg.loc[("report", "figure_formats"), "value"] == "png"


@pytest.mark.slow
def test_rerun_with_the_same_config_reproduces_every_table(full_report, small_campaign,
                                                           tmp_path):
    again = run_demo_report(small_campaign, tmp_path / "again", progress=False)
    _same_tables(full_report, again)


def test_corrupt_files_are_listed_with_their_reason(corrupt_campaign, tmp_path):
    cfg = {**FEW_FIGURES, "report": {"sections": [k for k in SECTION_KEYS if k != "acoustic"],
                                     "figure_formats": ["png"]}}
    r = build_report(corrupt_campaign, tmp_path / "out", cfg, progress=False)
    failed = pd.read_csv(r.tables["failed_files"])
    reasons = dict(zip(failed["file"], failed["reason"]))
    assert "drilloff/90_truncated.csv" in reasons
    assert re.search(r"line \d+.*truncated", reasons["drilloff/90_truncated.csv"])
    assert "garbage.csv" in reasons and "binary" in reasons["garbage.csv"]
    assert "<script>alert(2).csv" in reasons
    # the good records are still analysed
    assert r.status["drilloff"] == "ok" and r.status["cuttings"] in ("ok", "partial")
    assert len(pd.read_csv(r.tables["drilloff_steps"])) == 3
    # in the HTML every name and message from the files is escaped
    html = r.html.read_text(encoding="utf-8")
    inv = re.search(r'<section id="inventory".*?</section>', html, re.S).group(0)
    assert "drilloff/90_truncated.csv" in inv and "garbage.csv" in inv
    assert "&lt;script&gt;alert(2).csv" in inv
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html  # sieve metadata
    assert "&lt;b&gt;bold&lt;/b&gt;" in html
    assert "<script>alert" not in html and "<b>bold" not in html
    assert html.count("<script>") == 1
    # messages name the files relative to the campaign: the tables do not depend on where
    # the campaign lies
    for p in r.tables.values():
        assert str(corrupt_campaign) not in p.read_text(encoding="utf-8"), p.name


def test_out_folder_rules(small_campaign, tmp_path):
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("keep")
    with pytest.raises(InputError, match="not empty and holds no earlier report"):
        build_report(small_campaign, other, progress=False)
    with pytest.raises(InputError, match="must not lie inside the campaign folder"):
        build_report(small_campaign, small_campaign / "report", progress=False)
    with pytest.raises(InputError, match="campaign folder not found"):
        build_report(tmp_path / "nope", tmp_path / "out", progress=False)
    # an earlier report is replaced, other files in its folder are left alone
    cfg = {"report": {"sections": ["inventory"]}}
    out = tmp_path / "rep"
    build_report(small_campaign, out, cfg, progress=False)
    (out / "readme.txt").write_text("keep")
    (out / "tables" / "stale.csv").write_text("x")
    r = build_report(small_campaign, out, cfg, progress=False)
    assert (out / "readme.txt").read_text() == "keep"
    assert not (out / "tables" / "stale.csv").exists()
    assert r.status == {"inventory": "ok"}


def test_progress_lines_in_a_log_bars_on_a_terminal(small_campaign, tmp_path, capsys,
                                                   monkeypatch):
    cfg = {"report": {"sections": ["inventory", "provenance"], "figure_formats": ["png"]}}
    build_report(small_campaign, tmp_path / "q", cfg, progress=False)
    assert capsys.readouterr().err == ""
    build_report(small_campaign, tmp_path / "a", cfg, progress=True)
    err = capsys.readouterr().err  # pytest's stderr is not a terminal: one line a step
    assert "\r" not in err
    lines = err.splitlines()
    assert lines[0].startswith("bitrock report: loading")
    assert "bitrock report: [1/2] inventory: ok (" in err
    assert "bitrock report: [2/2] provenance: ok (" in err
    import sys
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    build_report(small_campaign, tmp_path / "b", cfg, progress=True)
    err = capsys.readouterr().err
    assert "bitrock report: loading" in err and "report:" in err and "section" in err


def test_a_folder_without_records_still_gives_a_report(tmp_path):
    camp = tmp_path / "empty"
    camp.mkdir()
    (camp / "notes.md").write_text("not a lab file")
    r = build_report(camp, tmp_path / "out", progress=False)
    assert r.status["inventory"] == "ok" and r.status["provenance"] == "ok"
    for key in ("damper", "drilloff", "cuttings", "acoustic", "validation"):
        assert r.status[key] == "unavailable", key
    # the DEM section still shows the DEM results (the shipped sweep), with nothing to
    # compare them with
    from reports.sections.dem import shipped_table_bytes
    if shipped_table_bytes() is not None:
        assert r.status["dem"] == "partial"
        assert "DEM predictions vs measured ROP: no measured drill-off steps to compare the " \
               "DEM predictions with" in r.gaps
    assert "Drill-off tests: no drill-off log in the campaign" in r.gaps
    assert len(r.gaps) == len(set(r.gaps))
    assert pd.read_csv(r.tables["skipped_files"])["file"].tolist() == ["notes.md"]
    assert r.html.is_file()
