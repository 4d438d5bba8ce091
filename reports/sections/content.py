"""What a section is made of: paragraphs, notes, tables and figures, in order.

A section module builds a `Section` from the report context; `reports.report` saves
its tables (CSV) and figures (PNG/SVG) and `reports.html` renders it. Keeping the
content as data (DataFrames and matplotlib Figures, not HTML) lets the same section
feed the HTML, the CSV files and tests.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

__all__ = ["Section", "Text", "Table", "FigureBlock", "Items", "unavailable"]


@dataclass
class Text:
    """A paragraph; ``style`` is ``p`` (plain), ``note`` (a remark) or ``warn`` (a problem)."""

    text: str
    style: str = "p"


@dataclass
class Items:
    """A bulleted list of short strings."""

    items: list
    style: str = "p"


@dataclass
class Table:
    """A table: written to ``tables/<name>.csv`` (all rows) and shown in the HTML.

    ``html_columns`` limits the columns shown in the HTML (the CSV has all of them).
    """

    name: str
    frame: pd.DataFrame
    caption: str = ""
    html_columns: list | None = None
    csv_path: str | None = None


@dataclass
class FigureBlock:
    """A matplotlib figure: saved as ``figures/<name>.png`` (and ``.svg``) and embedded."""

    name: str
    figure: object
    caption: str = ""
    png: bytes | None = None
    paths: list = field(default_factory=list)


@dataclass
class Section:
    """One section of the report.

    Attributes
    ----------
    key : str
        Identifier (``inventory``, ``damper`` ...), also the HTML anchor.
    title : str
    status : str
        ``ok``, ``partial`` (some analyses could not run: see ``gaps``), ``unavailable``
        (nothing could be built; ``reason`` says why) or ``error`` (an unexpected failure).
    blocks : list
        `Text`, `Items`, `Table` and `FigureBlock` in display order.
    gaps : list of str
        What this section could not show, and why.
    reason : str
        Why the section is unavailable or failed.
    """

    key: str
    title: str
    status: str = "ok"
    blocks: list = field(default_factory=list)
    gaps: list = field(default_factory=list)
    reason: str = ""

    def text(self, text, style="p"):
        self.blocks.append(Text(str(text), style))

    def items(self, items, style="p"):
        self.blocks.append(Items([str(i) for i in items], style))

    def table(self, name, frame, caption="", html_columns=None):
        self.blocks.append(Table(name, frame, caption, html_columns))

    def figure(self, name, figure, caption=""):
        self.blocks.append(FigureBlock(name, figure, caption))

    def gap(self, what):
        """Record something this section could not show (also listed at the report top)."""
        self.gaps.append(str(what))
        self.blocks.append(Text(f"Not available: {what}", "warn"))
        if self.status == "ok":
            self.status = "partial"

    @property
    def tables(self):
        return [b for b in self.blocks if isinstance(b, Table)]

    @property
    def figures(self):
        return [b for b in self.blocks if isinstance(b, FigureBlock)]


def unavailable(key, title, reason) -> Section:
    """A section that could not be built: it says so, with the reason."""
    s = Section(key, title, status="unavailable", reason=str(reason))
    s.blocks.append(Text(f"Not available: {reason}", "warn"))
    return s
