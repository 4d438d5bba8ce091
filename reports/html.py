"""A self-contained HTML report: figures embedded as base64 PNG, sortable tables, no network.

Everything that came from a file -- metadata values, file names, error messages, table
cells, captions built from them -- goes through `html.escape` here, in one place, so a
file named ``<script>...`` is shown as text and never run. The only script is the small
inline table sorter below; the page loads no external resource (no fonts, CSS or JS
from a network), so it can be opened offline and archived with the data.
"""
from __future__ import annotations

import base64
import html
import math
import numbers

import numpy as np
import pandas as pd

from .sections.content import FigureBlock, Items, Section, Table, Text

__all__ = ["render_report", "format_value", "format_frame", "table_html", "esc"]


def esc(value) -> str:
    """Text for HTML element content or a quoted attribute."""
    return html.escape(str(value), quote=True)


def format_value(v, float_format="%.6g") -> str:
    """One cell as printed in the CSV and the HTML (floats with ``float_format``)."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        f = float(v)
        if math.isnan(f):
            return ""
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        out = float_format % f
        # a tiny negative rounding to zero prints "-0": the sign is noise, not data
        if out.startswith("-") and float(out) == 0.0:
            out = out[1:]
        return out
    if isinstance(v, (list, tuple)):
        return ";".join(format_value(x, float_format) for x in v)
    try:
        if pd.isna(v):
            return ""
    except (TypeError, ValueError):
        pass
    return str(v)


def format_frame(df: pd.DataFrame, float_format="%.6g") -> pd.DataFrame:
    """Every cell of ``df`` as its printed string (the CSV and the HTML show the same)."""
    out = pd.DataFrame(index=range(len(df)))
    for col in df.columns:
        out[str(col)] = [format_value(v, float_format) for v in df[col].tolist()]
    return out


_NUMERIC_DTYPES = ("i", "u", "f")


def table_html(block: Table, float_format="%.6g", max_rows=200) -> str:
    """A `Table` as an HTML ``<table class="sortable">`` (first ``max_rows`` rows)."""
    df = block.frame
    if block.html_columns:
        df = df[[c for c in block.html_columns if c in df.columns]]
    shown = df.head(max_rows)
    cells = format_frame(shown, float_format)
    numeric = [getattr(df[c], "dtype", None) is not None and df[c].dtype.kind in _NUMERIC_DTYPES
               for c in df.columns]
    parts = [f'<figure class="table" id="table-{esc(block.name)}">']
    cap = esc(block.caption) if block.caption else ""
    link = f' <a href="{esc(block.csv_path)}">{esc(block.csv_path)}</a>' if block.csv_path \
        else ""
    parts.append(f"<figcaption>{cap}{link}</figcaption>")
    parts.append('<div class="scroll"><table class="sortable"><thead><tr>')
    for c, num in zip(df.columns, numeric):
        parts.append(f'<th{" class=num" if num else ""} title="click to sort">{esc(c)}</th>')
    parts.append("</tr></thead><tbody>")
    for row in cells.itertuples(index=False):
        parts.append("<tr>" + "".join(
            f'<td{" class=num" if num else ""}>{esc(v)}</td>' for v, num in zip(row, numeric))
            + "</tr>")
    parts.append("</tbody></table></div>")
    if len(df) > max_rows:
        parts.append(f'<p class="note">First {max_rows} of {len(df)} rows; all rows are in '
                     f'{esc(block.csv_path or block.name + ".csv")}.</p>')
    if len(df) == 0:
        parts.append('<p class="note">(no rows)</p>')
    parts.append("</figure>")
    return "".join(parts)


def figure_html(block: FigureBlock) -> str:
    """A `FigureBlock` as an ``<img>`` with the PNG inline (base64 data URI)."""
    data = base64.b64encode(block.png or b"").decode("ascii")
    links = " ".join(f'<a href="{esc(p)}">{esc(p)}</a>' for p in block.paths)
    return (f'<figure class="figure" id="figure-{esc(block.name)}">'
            f'<img alt="{esc(block.caption or block.name)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{esc(block.caption)} {links}</figcaption></figure>")


def _block_html(block, float_format, max_rows) -> str:
    if isinstance(block, Text):
        cls = {"p": "", "note": ' class="note"', "warn": ' class="warn"'}.get(block.style, "")
        return f"<p{cls}>{esc(block.text)}</p>"
    if isinstance(block, Items):
        cls = ' class="warn"' if block.style == "warn" else ""
        return f"<ul{cls}>" + "".join(f"<li>{esc(i)}</li>" for i in block.items) + "</ul>"
    if isinstance(block, Table):
        return table_html(block, float_format, max_rows)
    if isinstance(block, FigureBlock):
        return figure_html(block)
    raise TypeError(f"unknown report block {type(block).__name__}")


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1200px;padding:1em 2em;color:#222;line-height:1.4}
h1{border-bottom:2px solid #345;padding-bottom:.2em}
h2{border-bottom:1px solid #aaa;margin-top:2em}
nav ul{columns:2;list-style:none;padding-left:0}
.status{font-size:.8em;padding:.1em .5em;border-radius:.3em;margin-left:.5em;color:#fff}
.status-ok{background:#2a7}.status-partial{background:#c80}
.status-unavailable{background:#888}.status-error{background:#c33}
.note{color:#555;font-style:italic}.warn{color:#8a4b00;background:#fff4e0;padding:.3em .6em}
.scroll{overflow-x:auto;max-height:32em;overflow-y:auto}
table{border-collapse:collapse;font-size:.82em;margin:.5em 0}
th,td{border:1px solid #ccc;padding:.15em .45em;white-space:nowrap}
th{background:#eef;cursor:pointer;position:sticky;top:0}
td.num{text-align:right;font-variant-numeric:tabular-nums}
tbody tr:nth-child(even){background:#f7f7fb}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#333;margin:.3em 0}
footer{margin-top:3em;font-size:.8em;color:#666}
"""

# Sort a table by the clicked column; numbers compare as numbers, empty cells last.
_SORTER_JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
 t.querySelectorAll('th').forEach(function(th,i){
  th.addEventListener('click',function(){
   var b=t.tBodies[0],rows=Array.prototype.slice.call(b.rows),asc=th.dataset.asc!=='1';
   t.querySelectorAll('th').forEach(function(h){delete h.dataset.asc;});
   th.dataset.asc=asc?'1':'0';
   function key(r){var s=r.cells[i].textContent.trim(),n=parseFloat(s);
    return s===''?null:(isNaN(n)||!/^[-+]?[0-9.]/.test(s)?s:n);}
   rows.sort(function(x,y){var a=key(x),c=key(y);
    if(a===null)return 1;if(c===null)return -1;
    if(typeof a==='number'&&typeof c==='number')return asc?a-c:c-a;
    return asc?String(a).localeCompare(String(c)):String(c).localeCompare(String(a));});
   rows.forEach(function(r){b.appendChild(r);});});});});
"""


def render_report(title: str, sections: list[Section], gaps: list[str], *,
                  subtitle: str = "", float_format="%.6g", max_rows=200,
                  highlights=()) -> str:
    """The whole report as one HTML string.

    Parameters
    ----------
    title : str
        Heading (escaped).
    sections : list of Section
        In display order.
    gaps : list of str
        What the report could not show and why (listed at the top).
    subtitle : str
        A line under the heading (campaign folder; escaped).
    float_format : str
        printf format of floats in tables.
    max_rows : int
        Rows shown per table (the CSV has all of them).
    highlights : list of str
        Headline results listed at the top (escaped).
    """
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{esc(title)}</h1>"]
    if subtitle:
        out.append(f'<p class="note">{esc(subtitle)}</p>')
    out.append('<nav><ul>')
    for s in sections:
        out.append(f'<li><a href="#{esc(s.key)}">{esc(s.title)}</a>'
                   f'<span class="status status-{esc(s.status)}">{esc(s.status)}</span></li>')
    out.append("</ul></nav>")
    if highlights:
        out.append('<section id="highlights"><h2>Key results</h2><ul>'
                   + "".join(f"<li>{esc(h)}</li>" for h in highlights) + "</ul></section>")
    out.append('<section id="gaps"><h2>What this report could not show</h2>')
    if gaps:
        out.append('<ul class="warn">' + "".join(f"<li>{esc(g)}</li>" for g in gaps) + "</ul>")
    else:
        out.append("<p>Every section was built from the campaign's data.</p>")
    out.append("</section>")
    for s in sections:
        out.append(f'<section id="{esc(s.key)}" class="report-section" '
                   f'data-status="{esc(s.status)}"><h2>{esc(s.title)}'
                   f'<span class="status status-{esc(s.status)}">{esc(s.status)}</span></h2>')
        for b in s.blocks:
            out.append(_block_html(b, float_format, max_rows))
        if not s.blocks:  # a section is never silently empty
            out.append(f'<p class="warn">Not available: {esc(s.reason or "no content")}</p>')
        out.append("</section>")
    out.append('<footer>Written by <code>bitrock report</code>; the tables are in '
               '<code>tables/</code>, the figures in <code>figures/</code> and the '
               'provenance in <code>provenance.json</code>.</footer>')
    out.append(f"<script>{_SORTER_JS}</script></body></html>")
    return "\n".join(out)
