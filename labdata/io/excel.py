"""Sieve results in Excel (openpyxl, ``.xlsx``/``.xlsm``) and OpenDocument (``.ods``) workbooks.

`read_sieve_workbook` returns every sample of a workbook, `read_sieve_xlsx` the first
(flagged ``sieve_more_samples`` when there are more). Each sheet is read in the layout
its header cells show (`labdata.io.sieve_sheets`): samples side by side in columns (or
rows) under a size label such as ``Sieve size [mm]``, giving retained mass or percent
passing, with per-sample rows for the dry mass and the lab's own d-values; or the
long layout below, one sample per sheet, which `write_sieve_xlsx` writes::

    A            B
    sample       run-07          <- metadata: key in A, value in B (one per row)
    wob_kg       294.32
    dry_mass_g   41.87
                                 <- optional blank row(s)
    aperture_um  retained_g      <- header row: the first row whose A cell names an
    2000         0.41               aperture column (any length unit); passing_pct
    ...                             instead of retained_g for a percent-passing record
    0            3.20            <- aperture 0 = the pan

Keys may carry a leading ``#`` and a trailing ``:`` (as typed by hand). Cell values keep
their Excel type (number, text, boolean; an empty cell is None in metadata and NaN in
the table; Excel has no empty text). openpyxl writes numbers with 16 significant
digits, so a float comes back within 5e-16 relative, not always bit for bit. The table
ends at the first empty row. Errors of the long layout name the Excel row number (as
``line``), those of the others the sheet and cell. Formula cells are read from their
stored results; a formula without one (a workbook written by a program and never
recalculated) is refused where a number is needed.
"""
from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd

from ..errors import FormatError, InputError
from .assemble import build_record, read_source
from .naming import check_units_map, parse_name
from .sieve_sheets import Grid, assemble_sieve, parse_grid
from .sieve_sheets import _empty as _blank
from .textformat import out_frame, out_meta

__all__ = ["read_sieve_xlsx", "read_sieve_workbook", "write_sieve_xlsx", "is_xlsx", "is_ods",
           "first_of", "sieve_records", "WORKBOOK_SUFFIXES", "SHEET"]

SHEET = "sieve"


def is_xlsx(raw: bytes) -> bool:
    return raw[:4] == b"PK\x03\x04"


def _is_header(row) -> bool:
    """A column-A cell naming the aperture column (``aperture_um``; a bare ``aperture``
    beside a ``retained_g``/``passing_pct`` column, refused later for its missing unit):
    the long layout. ``Aperture (µm)`` beside sample names is the wide layout."""
    a = row[0] if row else None
    if not isinstance(a, str):
        return False
    q, _ = _quantity(a)
    if q == "aperture":
        return True
    return a.strip().lower().startswith("aperture") and any(
        isinstance(c, str) and _quantity(c)[0] in ("retained", "passing") for c in row[1:])


def _quantity(text):
    try:
        q, u = parse_name(text.strip())
    except Exception:  # noqa: BLE001 - a unit error is reported when the table is read
        return None, None
    return (q.name if q is not None else None), u


def read_sieve_xlsx(source, sheet: str | None = None, qc: bool = True, layout: str = "auto"):
    """Read one sieve result from an Excel workbook (the first sample it holds).

    A workbook with several samples (several sheets, or several sample columns in
    one sheet, `labdata.io.sieve_sheets`) gives its first one here, with an ``info``
    QC flag ``sieve_more_samples`` and ``provenance["samples_in_file"]``; use
    `read_sieve_workbook` (or ``bitrock sieve FILE``, which reports every sample).

    Parameters
    ----------
    source : str, path, bytes or file
        The workbook.
    sheet : str, optional
        Read only this sheet.
    qc : bool
        Attach QC flags.
    layout : {"auto", "passing", "retained"}
        What sample columns without a unit hold (``auto``: from the header cells).

    Raises
    ------
    FormatError
        Not an xlsx workbook, no sheet with a sieve table, non-numeric cells,
        missing columns, unknown units (naming the sheet and cell).
    """
    return first_of(read_sieve_workbook(source, sheet=sheet, qc=qc, layout=layout))


def first_of(records):
    """The first record of a workbook's list, flagged when there are more."""
    rec = records[0]
    if len(records) > 1:
        names = ", ".join(repr(r.name) for r in records[:4]) + (", ..." if len(records) > 4
                                                                  else "")
        rec.flag("sieve_more_samples", "info",
                 f"the workbook holds {len(records)} samples ({names}); this record is the "
                 "first: labdata.io.read_sieve_workbook returns all, bitrock sieve reports all")
    return rec


def read_sieve_workbook(source, sheet: str | None = None, qc: bool = True,
                        layout: str = "auto"):
    """Every sieve sample of an Excel (``.xlsx``/``.xlsm``) or OpenDocument (``.ods``)
    workbook, in sheet order: a list of `SieveResult`.

    Each sheet is read in the layout its header cells show (`labdata.io.sieve_sheets`:
    ``long``, ``columns`` or ``rows``; retained mass or percent passing); what was
    detected is in each record's ``provenance`` (``sheet``, ``layout``,
    ``layout_values``, ``detected``, ``header_cell``, ``meta_cells``, ``empty_cells``,
    ``lab_values``). ``provenance["samples_in_file"]`` and ``["sample_index"]`` place
    the record in the file.

    Parameters
    ----------
    source : str, path, bytes or file
        The workbook (the format is told by content: zip with an OpenDocument
        ``mimetype`` = ODS, else xlsx).
    sheet : str, optional
        Read only this sheet.
    qc : bool
        Attach QC flags.
    layout : {"auto", "passing", "retained"}
        What sample columns without a unit hold.

    Raises
    ------
    FormatError
        The file is not a workbook, or no sheet holds a sieve table (the message lists
        the sheets and the header forms looked for), or a cell is bad (named).
    """
    raw, path = read_source(source)
    if not raw:
        raise FormatError(path, "empty file")
    if not is_xlsx(raw):
        raise FormatError(path, "not an Excel .xlsx or OpenDocument .ods workbook (no zip "
                          "signature)")
    if is_ods(raw):
        from .ods import ods_grids
        grids, fmt = ods_grids(raw, path, sheet), "ods"
    else:
        grids, fmt = _xlsx_grids(raw, path, sheet), "xlsx"
    out = []
    for g in grids:
        out += _grid_records(g, path, raw, fmt, layout, qc)
    if not out:
        names = [g.sheet for g in grids]
        raise FormatError(path, f"no sheet with a sieve table (sheets: {names}); expected a "
                          "row starting 'aperture_um' (one sample per sheet) or a size label "
                          "cell with a length unit, such as 'Sieve size [mm]', with the sieve "
                          "sizes below it (or to its right) and one sample per column (row)")
    for k, r in enumerate(out):
        r.provenance["samples_in_file"] = len(out)
        r.provenance["sample_index"] = k
    return out


WORKBOOK_SUFFIXES = (".xlsx", ".xlsm", ".ods")


def sieve_records(paths, collect, layout="auto"):
    """Sieve records of files and folders with every sample of each workbook.

    Parameters
    ----------
    paths : sequence of str or path
        Files and folders (as ``bitrock sieve`` takes them).
    collect : callable
        ``collect(paths, "sieve") -> (records, failures)`` for the other paths
        (`labdata.analysis_cli.collect_records`).
    layout : {"auto", "passing", "retained"}
        As in `read_sieve_workbook`.

    Returns
    -------
    (list of SieveResult, list of (path, message))
        A workbook named explicitly that cannot be read raises; a workbook found in a
        folder and read as its first sample is read again for all of them.
    """
    from pathlib import Path
    records, failures = [], []
    for p in paths:
        path = Path(p)
        if path.is_file() and path.suffix.lower() in WORKBOOK_SUFFIXES:
            records += read_sieve_workbook(path, layout=layout)
            continue
        recs, fails = collect([p], "sieve")
        failures += fails
        for r in recs:
            if r.provenance.get("format") in ("xlsx", "ods") and (
                    r.provenance.get("samples_in_file", 1) > 1 or layout != "auto"):
                records += read_sieve_workbook(r.source, layout=layout)
            else:
                records.append(r)
    return records, failures


def is_ods(raw: bytes) -> bool:
    """True for an OpenDocument spreadsheet (zip whose first member is its mimetype)."""
    return is_xlsx(raw) and raw[30:38] == b"mimetype" and \
        b"application/vnd.oasis.opendocument.spreadsheet" in raw[38:120]


def _xlsx_grids(raw, path, sheet):
    import openpyxl
    try:
        wb = openpyxl.load_workbook(io.BytesIO(raw), read_only=True, data_only=True)
        wf = openpyxl.load_workbook(io.BytesIO(raw), read_only=True, data_only=False)
    except Exception as exc:  # zipfile.BadZipFile, KeyError, ... for a corrupt workbook
        raise FormatError(path, f"corrupt workbook: {type(exc).__name__}: {exc}") from None
    try:
        names = [sheet] if sheet else wb.sheetnames
        grids = []
        for name in names:
            if name not in wb.sheetnames:
                raise FormatError(path, f"no sheet {name!r} (sheets: {wb.sheetnames})")
            rows, formats, uncached = [], {}, set()
            for i, (rv, rf) in enumerate(zip(
                    wb[name].iter_rows(min_row=1, min_col=1),
                    wf[name].iter_rows(min_row=1, min_col=1, values_only=True))):
                vals = []
                for j, c in enumerate(rv):
                    v = getattr(c, "value", None)
                    vals.append(v)
                    nf = getattr(c, "number_format", None)
                    if v is not None and nf and nf != "General":
                        formats[(i, j)] = nf
                    f = rf[j] if j < len(rf) else None
                    if v is None and isinstance(f, str) and f.startswith("="):
                        uncached.add((i, j))
                rows.append(vals)
            grids.append(Grid(rows, name, formats, uncached))
        return grids
    finally:
        wb.close()
        wf.close()


def _grid_records(g, path, raw, fmt, layout, qc):
    """Records of one sheet: the long layout (column A header) or the wide ones."""
    rows = [tuple(r) for r in g.rows]
    hdr = next((i for i, r in enumerate(rows) if _is_header(r)), None)
    if hdr is not None:
        return [_parse_rows(rows, hdr, g.sheet, path, raw, qc, fmt)]
    return parse_grid(g, path, raw, fmt, layout=layout, qc=qc)


def _parse_rows(rows, hdr, sheet, path, raw, qc, fmt="xlsx"):
    meta, lines = {}, {}
    for i, r in enumerate(rows[:hdr]):
        if not r or r[0] is None or str(r[0]).strip() == "":
            continue
        key = str(r[0]).strip().lstrip("#").strip().rstrip(":").strip()
        value = r[1] if len(r) > 1 else None
        if isinstance(value, float) and math.isnan(value):
            value = None  # an empty ODS cell
        if key in meta:
            raise FormatError(path, f"metadata key {key!r} given twice", line=i + 1,
                              channel=sheet)
        meta[key] = value
        lines[key] = i + 1
    header = [str(c).strip() if not _blank(c) else "" for c in rows[hdr]]
    while header and header[-1] == "":
        header.pop()
    if "" in header:
        raise FormatError(path, "empty column name in the header row", line=hdr + 1,
                          channel=sheet)
    data = []
    for r in rows[hdr + 1:]:
        if all(_blank(c) for c in r):
            break
        data.append([None if _blank(c) else c for c in r[:len(header)]]
                    + [None] * (len(header) - len(r)))
    df = pd.DataFrame(data, columns=header)
    for c in df.columns:
        if df[c].map(lambda v: v is None or isinstance(v, (int, float)) and
                     not isinstance(v, bool)).all():
            df[c] = df[c].astype(float)

    def line_of(i):
        return hdr + 2 + i
    extra = {"sheet": sheet, "layout": "long", "header_cell": f"A{hdr + 1}"}
    names = [parse_name(h)[0] for h in header]
    qn = {q.name for q in names if q is not None}
    if "passing" in qn and "retained" not in qn:
        extra.update(layout_values="passing", detected="percent passing: a passing column "
                     f"in the header row {hdr + 1}", derived_columns=[])
        return assemble_sieve(df, meta, path, raw, fmt, extra, qc=qc)
    extra.update(layout_values="retained", detected=f"retained mass: a retained column in the "
                 f"header row {hdr + 1}")
    rec = build_record("sieve", df, meta, path, fmt, raw, line_of=line_of, meta_lines=lines,
                       header_line=hdr + 1, extra_provenance=extra, qc=False)
    if "passing_pct" in rec.data:
        extra_d = _derived_check(rec)
        rec.provenance.update(layout_values="passing", derived_columns=extra_d)
    if qc:
        from ..qc import check
        rec.qc.extend(check(rec))
    return rec


def _derived_check(rec):
    """``["retained_g"]`` when the retained masses are dry x the passing steps (a
    percent-passing record written back), else ``[]`` (both measured)."""
    df, dry = rec.data, rec.meta.get("dry_mass_g")
    if dry is None:
        return []
    p = df["passing_pct"].to_numpy(float)
    coarser = np.concatenate([[100.0], p[:-1]])
    want = dry * (coarser - p) / 100.0
    got = df["retained_g"].to_numpy(float)
    return ["retained_g"] if np.allclose(got, want, rtol=1e-9, atol=1e-12 * dry) else []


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
