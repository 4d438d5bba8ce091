"""Sieve results in Excel workbooks (openpyxl, ``.xlsx``/``.xlsm``).

Sheet layout (written by `write_sieve_xlsx`, expected by `read_sieve_xlsx`), one
sample per sheet named ``sieve``::

    A            B
    sample       run-07          <- metadata: key in A, value in B (one per row)
    wob_kg       294.32
    dry_mass_g   41.87
                                 <- optional blank row(s)
    aperture_um  retained_g      <- header row: the first row whose A cell names an
    2000         0.41               aperture column (any length unit)
    ...
    0            3.20            <- aperture 0 = the pan

Keys may carry a leading ``#`` and a trailing ``:`` (as typed by hand). Cell values keep
their Excel type (number, text, boolean; an empty cell is None in metadata and NaN in
the table; Excel has no empty text). openpyxl writes numbers with 16 significant
digits, so a float comes back within 5e-16 relative, not always bit for bit. The table
ends at the first empty row. When the workbook has several sheets, the first one
holding an aperture header is read. Errors name the Excel row number (as ``line``).
"""
from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd

from ..errors import FormatError, InputError
from .assemble import build_record, read_source
from .naming import check_units_map, parse_name
from .textformat import out_frame, out_meta

__all__ = ["read_sieve_xlsx", "write_sieve_xlsx", "is_xlsx", "SHEET"]

SHEET = "sieve"


def is_xlsx(raw: bytes) -> bool:
    return raw[:4] == b"PK\x03\x04"


def _is_header(row) -> bool:
    a = row[0] if row else None
    if not isinstance(a, str):
        return False
    q, _ = parse_name(a.strip())
    return q is not None and q.name == "aperture" or a.strip().lower().startswith("aperture")


def read_sieve_xlsx(source, sheet: str | None = None, qc: bool = True):
    """Read a sieve result from an Excel sheet (see module doc for the layout).

    Raises
    ------
    FormatError
        Not an xlsx workbook, no sheet with an aperture header, non-numeric cells,
        missing columns, unknown units.
    """
    import openpyxl
    raw, path = read_source(source)
    if not raw:
        raise FormatError(path, "empty file")
    if not is_xlsx(raw):
        raise FormatError(path, "not an Excel .xlsx workbook (no zip signature)")
    try:
        wb = openpyxl.load_workbook(io.BytesIO(raw), read_only=True, data_only=True)
    except Exception as exc:  # zipfile.BadZipFile, KeyError, ... for a corrupt workbook
        raise FormatError(path, f"corrupt workbook: {type(exc).__name__}: {exc}") from None
    try:
        names = [sheet] if sheet else wb.sheetnames
        for name in names:
            if name not in wb.sheetnames:
                raise FormatError(path, f"no sheet {name!r} (sheets: {wb.sheetnames})")
            rows = [tuple(r) for r in wb[name].iter_rows(values_only=True)]
            hdr = next((i for i, r in enumerate(rows) if _is_header(r)), None)
            if hdr is not None:
                return _parse_rows(rows, hdr, name, path, raw, qc)
        raise FormatError(path, f"no sheet with an aperture header row (sheets: "
                          f"{wb.sheetnames}); expected a row starting 'aperture_um'")
    finally:
        wb.close()


def _parse_rows(rows, hdr, sheet, path, raw, qc):
    meta, lines = {}, {}
    for i, r in enumerate(rows[:hdr]):
        if not r or r[0] is None or str(r[0]).strip() == "":
            continue
        key = str(r[0]).strip().lstrip("#").strip().rstrip(":").strip()
        value = r[1] if len(r) > 1 else None
        if key in meta:
            raise FormatError(path, f"metadata key {key!r} given twice", line=i + 1,
                              channel=sheet)
        meta[key] = value
        lines[key] = i + 1
    header = [str(c).strip() if c is not None else "" for c in rows[hdr]]
    while header and header[-1] == "":
        header.pop()
    if "" in header:
        raise FormatError(path, "empty column name in the header row", line=hdr + 1,
                          channel=sheet)
    data = []
    for r in rows[hdr + 1:]:
        if all(c is None or (isinstance(c, str) and not c.strip()) for c in r):
            break
        data.append(list(r[:len(header)]) + [None] * (len(header) - len(r)))
    df = pd.DataFrame(data, columns=header)
    for c in df.columns:
        if df[c].map(lambda v: v is None or isinstance(v, (int, float)) and
                     not isinstance(v, bool)).all():
            df[c] = df[c].astype(float)

    def line_of(i):
        return hdr + 2 + i
    return build_record("sieve", df, meta, path, "xlsx", raw, line_of=line_of, meta_lines=lines,
                        header_line=hdr + 1, extra_provenance={"sheet": sheet}, qc=qc)


def _cell(v):
    if isinstance(v, (np.generic,)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else str(v)
    if isinstance(v, (list, tuple, dict)):
        import json
        return json.dumps(v)
    return v


def write_sieve_xlsx(record, path, units=None):
    """Write a sieve result as an Excel workbook (layout in the module doc).

    Parameters
    ----------
    record : SieveResult
        The sieve result.
    path : str or path
        Output ``.xlsx`` file.
    units : dict, optional
        Quantity -> unit to write in (``{"wob": "kg"}``).
    """
    import openpyxl
    umap = check_units_map(units)
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.title = SHEET
    for k, v in out_meta(record.meta, umap):
        if isinstance(v, str) and v.startswith("="):
            raise InputError(f"write_sieve: metadata {k!r} starts with '=' and would be an "
                             f"Excel formula")
        ws.append([k, _cell(v)])
    ws.append([])
    df = out_frame(record.data, umap)
    ws.append([str(c) for c in df.columns])
    for row in df.itertuples(index=False):
        ws.append([_cell(v) for v in row])
    wb.save(path)
    return path
