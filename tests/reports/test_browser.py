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


@pytest.mark.skipif(BROWSER is None, reason="no chromium browser installed (apt-get install "
                                            "chromium to run the rendering test)")
def test_report_renders_in_a_browser(full_report, tmp_path):
    html = full_report.html.read_text(encoding="utf-8")
    page = tmp_path / "report.html"
    page.write_text(html.replace("</body>", _CHECK + "</body>"), encoding="utf-8")
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
           "--virtual-time-budget=10000", "--dump-dom", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    m = re.search(r'<div id="render-check">([^<]*)</div>', proc.stdout)
    assert m, f"no verdict in the DOM (rc {proc.returncode}): {proc.stderr[-2000:]}"
    got = dict(kv.split("=", 1) for kv in m.group(1).split(";") if kv)
    n_png = sum(1 for p in full_report.figures if p.suffix == ".png")
    assert int(got["images"]) == n_png > 0
    assert got["bad"] == "", f"images that did not load: {got['bad']}"
    assert got["empty"] == "", f"empty sections: {got['empty']}"
    assert int(got["sections"]) == len(full_report.sections)
    assert got["sorted"] == "desc"
