"""The report as a person sees it: rendered by headless chromium (skipped without one)."""
import os
import re
import shutil
import subprocess

import pytest


def _browser():
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None


BROWSER = _browser()

# Run after the page has loaded: check every image decoded, every section has visible
# content, and the sorter orders a numeric column; write the verdict into the DOM.
_CHECK = """<script>
window.addEventListener('load', function () {
  var imgs = document.images, bad = [], empty = [];
  for (var i = 0; i < imgs.length; i++) {
    if (!(imgs[i].complete && imgs[i].naturalWidth > 0)) bad.push(i);
  }
  var secs = document.querySelectorAll('section.report-section');
  secs.forEach(function (s) {
    var h = s.querySelector('h2'), text = s.innerText.replace(h ? h.innerText : '', '').trim();
    if (text.length < 20 || s.querySelectorAll('p,table,img,ul').length == 0) empty.push(s.id);
  });
  var t = document.querySelector('#table-inventory_counts table'), sorted = 'none';
  if (t) {
    var th = t.querySelectorAll('th')[1];
    th.click(); th.click();  // descending
    var v = Array.prototype.map.call(t.tBodies[0].rows,
                                     function (r) { return parseFloat(r.cells[1].textContent); });
    sorted = v.every(function (x, i) { return i == 0 || v[i - 1] >= x; }) ? 'desc' : 'unsorted';
  }
  var d = document.createElement('div');
  d.id = 'render-check';
  d.textContent = 'images=' + imgs.length + ';bad=' + bad.join(',') + ';empty=' +
    empty.join(',') + ';sections=' + secs.length + ';sorted=' + sorted + ';';
  document.body.appendChild(d);
});
</script>"""


def render_check(report_html, tmp_path):
    """Render a report in headless chromium; the page's own verdict as a dict."""
    html = report_html.read_text(encoding="utf-8")
    page = tmp_path / "report_check.html"
    page.write_text(html.replace("</body>", _CHECK + "</body>"), encoding="utf-8")
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
           "--virtual-time-budget=10000", "--dump-dom", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    m = re.search(r'<div id="render-check">([^<]*)</div>', proc.stdout)
    assert m, f"no verdict in the DOM (rc {proc.returncode}): {proc.stderr[-2000:]}"
    return dict(kv.split("=", 1) for kv in m.group(1).split(";") if kv)


def _assert_rendered(got, result):
    n_png = sum(1 for p in result.figures if p.suffix == ".png")
    assert int(got["images"]) == n_png > 0
    assert got["bad"] == "", f"images that did not load: {got['bad']}"
    assert got["empty"] == "", f"empty sections: {got['empty']}"
    assert int(got["sections"]) == len(result.sections)
    assert got["sorted"] == "desc"


needs_browser = pytest.mark.skipif(BROWSER is None, reason="no chromium browser installed "
                                   "(apt-get install chromium to run the rendering test)")


@needs_browser
def test_report_renders_in_a_browser(full_report, tmp_path):
    _assert_rendered(render_check(full_report.html, tmp_path), full_report)


@pytest.mark.slow
@needs_browser
def test_the_demo_report_is_complete_in_a_browser(tmp_path, capsys):
    """`bitrock demo OUT` (thesis size), as the README's first command: every section built
    with content (none unavailable), every figure loads; the loop finds an effect."""
    from reports.cli import main
    from reports.report import REPORT_NAME
    assert main(["demo", str(tmp_path / "demo"), "--quiet"]) == 0
    text = capsys.readouterr().out
    status = dict(line.split() for line in text.splitlines()
                  if line.startswith("  ") and len(line.split()) == 2)
    assert set(status) == {"inventory", "damper", "drilloff", "cuttings", "acoustic", "dem",
                           "validation", "provenance"}, text
    assert all(v in ("ok", "partial") for v in status.values()), status

    from types import SimpleNamespace
    out = tmp_path / "demo" / "report"
    # what _assert_rendered needs of a ReportResult
    result = SimpleNamespace(figures=sorted(out.glob("figures/*.png")), sections=list(status))
    _assert_rendered(render_check(out / REPORT_NAME, tmp_path), result)
    html = (out / REPORT_NAME).read_text(encoding="utf-8")
    assert "cached DEM sweep shipped with bitrock" in html
    import pandas as pd
    it = pd.read_csv(out / "tables" / "loop_iterations.csv")
    found = it.dropna(subset=["rmse_after"])  # iterations that added an effect
    assert len(found) and (found["rmse_after"] < found["rmse_before"]).all()
    import inspect

    from labdata.cli import run_demo
    if "effects" in inspect.signature(run_demo).parameters:
        # the demo campaign carries bit_wear (reports.commands.DEMO_EFFECTS): found
        assert "bit_wear" in set(found.loc[found["loop"] == "loop_drilloff", "effect"])
