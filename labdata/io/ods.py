"""Sieve results in OpenDocument spreadsheets (``.ods``) through ``pandas.read_excel(engine="odf")``.

The sheets are read as cell grids (row 1 / column A at index 0) and parsed by
`labdata.io.sieve_sheets` in the same layouts as Excel workbooks. pandas returns a
percentage cell's stored fraction (0.95 for 95 %); such cells are found with odfpy
(``office:value-type="percentage"``) and multiplied by 100, as Excel percent formats
are. ODS keeps no number format pandas can see, so the printed precision of lab values
is unknown (``decimals`` None in ``provenance["lab_values"]``).
"""
from __future__ import annotations

import io
import math

from ..errors import FormatError
from .assemble import read_source
from .sieve_sheets import Grid

__all__ = ["ods_grids", "read_sieve_ods"]


def _value(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    if hasattr(v, "item") and not isinstance(v, str):
        try:
            return v.item()
        except (AttributeError, ValueError):
            return v
    return v


def _percent_cells(raw):
    """``{sheet: {(row, col), ...}}`` of percentage-typed cells (empty on any problem)."""
    try:
        from odf.namespaces import OFFICENS, TABLENS
        from odf.opendocument import load
        from odf.table import Table, TableRow
    except ImportError:  # pragma: no cover - odfpy is a dependency
        return {}
    out = {}
    try:
        doc = load(io.BytesIO(raw))
        for t in doc.spreadsheet.getElementsByType(Table):
            cells, i = set(), 0
            for row in t.getElementsByType(TableRow):
                nr = int(row.attributes.get((TABLENS, "number-rows-repeated"), 1) or 1)
                j = 0
                for c in row.childNodes:
                    if c.qname[1] not in ("table-cell", "covered-table-cell"):
                        continue
                    nc = int(c.attributes.get((TABLENS, "number-columns-repeated"), 1) or 1)
                    if c.attributes.get((OFFICENS, "value-type")) == "percentage":
                        for di in range(min(nr, 1000)):
                            for dj in range(min(nc, 1000)):
                                cells.add((i + di, j + dj))
                    j += nc
                i += nr
            out[str(t.getAttribute("name"))] = cells
    except Exception:  # noqa: BLE001 - the markers are a refinement; pandas reads the values
        return {}
    return out


def ods_grids(raw: bytes, path: str, sheet: str | None = None) -> list[Grid]:
    """Cell grids of the sheets of an ODS workbook (``sheet``: only that one)."""
    import pandas as pd
    try:
        frames = pd.read_excel(io.BytesIO(raw), engine="odf", header=None, sheet_name=None)
    except Exception as exc:  # a corrupt zip or XML: odfpy/zipfile raise many kinds
        raise FormatError(path, f"corrupt OpenDocument workbook: {type(exc).__name__}: "
                          f"{exc}") from None
    if sheet is not None:
        if sheet not in frames:
            raise FormatError(path, f"no sheet {sheet!r} (sheets: {list(frames)})")
        frames = {sheet: frames[sheet]}
    pct = _percent_cells(raw)
    grids = []
    for name, df in frames.items():
        rows = [[_value(v) for v in r] for r in df.itertuples(index=False, name=None)]
        formats = {ij: "0%" for ij in pct.get(str(name), ())}
        grids.append(Grid(rows, str(name), formats))
    return grids


def read_sieve_ods(source, sheet: str | None = None, qc: bool = True, layout: str = "auto"):
    """The first sieve sample of an ODS workbook (see `labdata.io.excel.read_sieve_xlsx`;
    `labdata.io.excel.read_sieve_workbook` returns every sample)."""
    from .excel import first_of, read_sieve_workbook
    raw, name = read_source(source)
    buf = io.BytesIO(raw)
    buf.name = name
    return first_of(read_sieve_workbook(buf, sheet=sheet, qc=qc, layout=layout))
