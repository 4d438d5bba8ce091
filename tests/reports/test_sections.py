"""Sections on their own: the validation loop's rendering, missing analyses, sections' gaps."""
import re

import numpy as np
import pandas as pd
import pytest

from reports.sections.content import FigureBlock, Section, Table


def test_validation_section_renders_a_real_loop():
    """A table with an effect the model lacks (temperature): the loop finds it and the
    section shows it with the held-out error before and after."""
    loop = pytest.importorskip("reports.validation.loop")
    from reports.sections.validation import _render
    rng = np.random.default_rng(1)
    n = 30
    t = pd.DataFrame({"amplitude_mm": rng.uniform(0.5, 2, n),
                      "frequency_hz": rng.uniform(4.5, 19, n),
                      "temperature_c": rng.uniform(10, 40, n)})
    t["stiffness_kN_mm"] = 5 + 1.0 * t.amplitude_mm + 0.2 * t.temperature_c + \
        rng.normal(0, 0.05, n)
    res = loop.loop_surface(t, "stiffness_kN_mm", rhs="x + y", candidates=["generic"])
    s = Section("validation", "V")
    _render(s, "loop_test", "stiffness vs a plane", res, t)
    tabs = {b.name: b.frame for b in s.blocks if isinstance(b, Table)}
    it = tabs["loop_test_iterations"]
    assert "temperature_c" in it["effect"].iloc[0]
    # the size of the effect: 0.2 kN/mm per degC was put in; its interval holds it
    m = re.search(r"temperature_c = ([-\d.e]+) \[([-\d.e]+), ([-\d.e]+)\]", it["size"].iloc[0])
    est, lo, hi = map(float, m.groups())
    assert lo <= 0.2 <= hi and est == pytest.approx(0.2, abs=0.005)
    err = tabs["loop_test_errors"].set_index("model")
    # before: the plane misses 0.2 x (10..40 degC) -> RMSE ~ 0.2 x 30/sqrt(12) ~ 1.7
    assert 1.0 < err.loc["initial", "rmse"] < 2.5
    # after: the noise level (0.05) within a factor 1.5
    assert err.loc["final", "rmse"] == pytest.approx(0.05, rel=0.5)
    assert err.loc["final", "rmse_ci_low"] <= err.loc["final", "rmse"] <= \
        err.loc["final", "rmse_ci_high"]
    assert sum(isinstance(b, FigureBlock) for b in s.blocks) == 3


def test_small_campaign_sections(full_report):
    by = {s.key: s for s in full_report.sections}
    val = by["validation"]
    assert val.status == "unavailable"
    assert any("3 rows for 8 free parameters" in g for g in val.gaps)
    assert any("no element and stack size has 12 tests" in g for g in val.gaps)
    dam = by["damper"]
    assert any("8-term surface K of spring-3r: 2 test(s), more than 8 needed" in g
               for g in dam.gaps)
    ae = by["acoustic"]
    assert any("3 runs for 3 parameters" in g for g in ae.gaps)


def test_missing_analysis_package_is_a_note(small_campaign, tmp_path, monkeypatch):
    """A section whose package is missing says so; the rest of the report is built."""
    import builtins
    real_import = builtins.__import__

    def no_damper(name, *a, **k):
        if name == "damper" or name.startswith("damper."):
            raise ModuleNotFoundError(f"No module named {name!r}", name="damper")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_damper)
    from reports.report import build_report
    r = build_report(small_campaign, tmp_path / "out",
                     {"report": {"sections": ["inventory", "damper", "cuttings"],
                                 "figure_formats": ["png"]}}, progress=False)
    assert r.status == {"inventory": "ok", "damper": "unavailable", "cuttings": "ok"}
    assert any("analysis package 'damper' is not available" in g for g in r.gaps)
    html = r.html.read_text(encoding="utf-8")
    assert "Not available: the analysis package &#x27;damper&#x27; is not available" in html


def test_a_figure_that_cannot_be_drawn_is_a_gap(tmp_path):
    from matplotlib.figure import Figure

    from reports.config import make_config
    from reports.report import ReportResult, _save_outputs

    class Broken(Figure):
        def savefig(self, *a, **k):
            raise ValueError("no renderer for <this>")

    good = Figure()
    good.subplots().plot([0, 1])
    s = Section("x", "X")
    s.figure("bad", Broken(), "broken")
    s.figure("good", good, "fine")
    for sub in ("tables", "figures"):
        (tmp_path / sub).mkdir()
    res = ReportResult(tmp_path, tmp_path / "r.html", tmp_path / "p.json")
    _save_outputs(s, tmp_path, make_config(), {"tables": set(), "figures": set()}, res)
    assert s.status == "partial"
    assert s.gaps == ["figure bad could not be drawn: ValueError: no renderer for <this>"]
    assert [type(b).__name__ for b in s.blocks] == ["Text", "FigureBlock"]
    assert (tmp_path / "figures" / "good.png").is_file()
    assert not (tmp_path / "figures" / "bad.png").exists()


def test_switched_off_analyses_say_so(small_campaign, tmp_path):
    from reports.report import build_report
    r = build_report(small_campaign, tmp_path / "out",
                     {"report": {"sections": ["acoustic", "validation"]},
                      "acoustic": {"enabled": False}, "validation": {"enabled": False}},
                     progress=False)
    assert r.status == {"acoustic": "unavailable", "validation": "unavailable"}
    assert any("[acoustic] enabled = false" in g for g in r.gaps)
    assert any("[validation] enabled = false" in g for g in r.gaps)
