"""reports.html: printed values, escaping, the sortable tables."""
import io
import math
import re

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from reports.html import format_frame, format_value, render_report, table_html
from reports.sections.content import FigureBlock, Section, Table


def test_format_value():
    assert format_value(1.0 / 3.0) == "0.333333"
    assert format_value(123456789.0) == "1.23457e+08"
    assert format_value(np.float32(2.5)) == "2.5"
    assert format_value(np.int64(7)) == "7" and format_value(True) == "true"
    assert format_value(np.bool_(False)) == "false"
    assert format_value(float("nan")) == "" and format_value(None) == ""
    assert format_value(pd.NA) == "" and format_value(math.inf) == "inf"
    assert format_value(-1e-12, "%.3f") == "0.000"  # no "-0.000" that is sign noise
    assert format_value(-1e-12) == "-1e-12"
    assert format_value([1.0, 2.5]) == "1;2.5"
    assert format_value("a,b") == "a,b"


def test_format_frame_mixed_object_column():
    df = pd.DataFrame({"x": [0.1 + 0.2, 1.0], "o": [1 / 7, "txt"]})
    out = format_frame(df)
    assert out["x"].tolist() == ["0.3", "1"]
    assert out["o"].tolist() == ["0.142857", "txt"]


def test_table_escapes_cells_headers_and_caption():
    df = pd.DataFrame({"<th>": ["<script>alert(1)</script>", "a&b"], "v": [1.5, 2.0]})
    html = table_html(Table("t", df, caption="from <file>", csv_path="tables/t.csv"))
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "&lt;th&gt;" in html and "a&amp;b" in html and "from &lt;file&gt;" in html
    assert html.count("<script") == 0
    assert 'class="sortable"' in html and "<td class=num>1.5</td>" in html


def test_table_row_limit_says_where_the_rest_is():
    df = pd.DataFrame({"i": range(30)})
    html = table_html(Table("big", df, csv_path="tables/big.csv"), max_rows=10)
    assert html.count("<tr>") == 11  # header + 10 rows
    assert "First 10 of 30 rows; all rows are in tables/big.csv" in html


def test_render_report_structure():
    fig = Figure()
    fig.subplots().plot([0, 1], [0, 1])
    s1 = Section("a", "A <one>")
    s1.text("hello & <b>")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    s1.blocks.append(FigureBlock("f", None, "cap", png=buf.getvalue(), paths=["figures/f.png"]))
    s2 = Section("b", "B", status="unavailable", reason="no <data>")
    html = render_report("T <x>", [s1, s2], ["B: no <data>"], subtitle="camp <dir>")
    assert "<title>T &lt;x&gt;</title>" in html and "A &lt;one&gt;" in html
    assert "hello &amp; &lt;b&gt;" in html and "camp &lt;dir&gt;" in html
    assert re.search(r'<img alt="cap" src="data:image/png;base64,iVBORw0KGgo', html)
    # an empty section still says why
    assert re.search(r'<section id="b".*?Not available: no &lt;data&gt;.*?</section>', html,
                     re.S)
    assert "<li>B: no &lt;data&gt;</li>" in html
    assert html.count("<script>") == 1
