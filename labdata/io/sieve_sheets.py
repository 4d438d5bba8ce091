"""Sieve results in spreadsheet grids (Excel or OpenDocument): layout detection and records.

`labdata.io.excel` (openpyxl) and `labdata.io.ods` (pandas' odf engine) turn a sheet
into a grid of cell values (row 1 / column A at index 0, an empty cell ``None``) and
hand it to `parse_grid`, which recognises three layouts from the header cells:

``long`` (one sample per sheet; what `write_sieve_xlsx` writes)
    ``key | value`` metadata rows, then a header row whose column-A cell names the
    aperture with its unit (``aperture_um``, ``aperture_mm``) followed by
    ``retained_g`` (or ``passing_pct``) and any extra columns; the pan is aperture 0.

``columns`` (several samples side by side; the NGI ``LabResults.xlsx`` layout)
    A size label cell with a length unit (``Sieve size Ø [mm]``, ``Aperture (µm)``,
    ``size_mm``), the sieve sizes below it (largest first or last), and one column
    per sample to its right: the header cell holds the sample name, the cells below
    its value on each sieve. Rows above the header and below the sizes whose label
    sits in the size column are per-sample properties: ``Dry mass [g]`` (any mass
    unit) becomes ``dry_mass_g``; ``d10``, ``d30``, ``d50``, ``d60``, ``d90`` (unit of
    the row, else the size column's) become ``lab_d10_mm`` ...; ``Cu`` and ``Cc``
    become ``lab_cu`` and ``lab_cc``; any other label is kept as a text-named key
    (``Internal Name`` -> ``internal_name``). The block ends at the first empty row
    or at a labelled row that gives no sample a value; later blocks are searched
    the same way (a sheet may hold several), rows that belong to none are listed in
    ``provenance["unread_rows"]``.

``rows`` (one sample per row)
    The same, transposed: the size label cell with the sizes to its right, a sample
    per row below it, properties as columns.

What the values are is read from the sample header (``Soil A [%]``, ``run 7 (g)``,
``% passing``, ``retained [kg]``), else from a sheet title naming "passing" or
"retained", else inferred, and stated in ``provenance["values"]``/``["detected"]``:
percent passing when every value lies in 0-100 %, the coarsest reported sieve passes
at least 99.5 % and the values do not add up to the sample's dry mass; retained mass
when they add up to the dry mass within 2 %. Without a unit and without a dry mass
the two cannot be told apart and the sheet is refused (``layout=`` overrides). Cells
formatted as percent in Excel (``0.0%``) hold fractions and are multiplied by 100.

A percent-passing record (``provenance["layout_values"] == "passing"``) holds
``aperture_um, passing_pct`` exactly as read, one row per sieve with a value (empty
cells are omitted and listed in ``provenance["empty_cells"]``), plus the pan (aperture
0, passing 0 by definition). With a dry mass, ``retained_g`` is derived,
``dry_mass_g x (P_coarser - P)/100`` (the material above the coarsest sieve is
``100 - P_top`` %, the pan holds ``P_finest`` %) and named in
``provenance["derived_columns"]``; without one the record keeps percent passing only.
Lab values read from the sheet keep their cell and number format in
``provenance["lab_values"]``.

Errors name the file, the sheet, the cell (``C7``) and the problem.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd

from ..errors import FormatError, UnitError
from ..nomenclature import PAN_APERTURE_UM
from ..records import SieveResult
from ..units import convert, resolve_unit
from .assemble import LOADER_VERSION, canonical_frame, canonical_meta, sha256_hex
from .naming import parse_name

__all__ = ["Grid", "parse_grid", "cell_name", "LAYOUTS", "MASS_SUM_TOL_PCT"]

LAYOUTS = ("auto", "passing", "retained")

# Relative tolerance of "the values add up to the dry mass" when the layout is inferred:
# the ASTM D6913 mass-balance tolerance is 0.3 %; 2 % leaves room for hand-typed sheets
# while a percent-passing column (sum of up to 100 % per sieve) is far away.
MASS_SUM_TOL_PCT = 2.0
# The coarsest reported sieve of an inferred percent-passing curve passes at least this.
TOP_PASSING_MIN_PCT = 99.5

_SIZE_WORDS = re.compile(r"sieve|aperture|opening|mesh|size|diam|grain|particle|korn|sieb|"
                         r"masch|ø|⌀|tamis|tamiz", re.IGNORECASE)
_UNIT_TOKEN = re.compile(r"[\[\(]\s*([^\[\]\(\)]+?)\s*[\]\)]\s*$|(?:^|[\s_])"
                         r"(mm|um|µm|μm|cm|m|in|g|kg|mg|%|pct|percent)\s*$", re.IGNORECASE)
_PAN = re.compile(r"^\s*(pan|bottom|rest|fines|receiver|<.*|boden|schale)\s*$", re.IGNORECASE)
_MISSING_TEXT = re.compile(r"^\s*(-+|—|–|n/?a|nan|none|null)\s*$", re.IGNORECASE)
_D_LABEL = re.compile(r"^\s*d\s*_?\s*(\d+(?:\.\d+)?)\s*(?:[\[\(]\s*([^\]\)]+?)\s*[\]\)])?\s*$",
                      re.IGNORECASE)
_CU = re.compile(r"^\s*(c\s*_?\s*u|uniformity(\s+coefficient)?|coefficient of uniformity)"
                 r"\s*(\[\s*-?\s*\])?\s*$", re.IGNORECASE)
_CC = re.compile(r"^\s*(c\s*_?\s*c|c\s*_?\s*z|curvature(\s+coefficient)?|"
                 r"coefficient of (curvature|gradation))\s*(\[\s*-?\s*\])?\s*$", re.IGNORECASE)
_DRY = re.compile(r"dry|total|sample|initial|before|einwaage|trocken|mass|weight",
                  re.IGNORECASE)
_NOT_DRY = re.compile(r"retain|loss|pan|fines|wash|lost|passing|wet|moist|tare|container|"
                      r"dish|bowl", re.IGNORECASE)
_UNIT_ALIASES = {"µm": "um", "μm": "um", "micron": "um", "microns": "um", "%": "pct",
                 "mm.": "mm", "gr": "g", "grams": "g", "gram": "g"}


def cell_name(row: int, col: int) -> str:
    """Spreadsheet name of the 0-based cell (row, col): ``(2, 1)`` -> ``"B3"``."""
    letters, n = "", col + 1
    while n:
        n, r = divmod(n - 1, 26)
        letters = chr(65 + r) + letters
    return f"{letters}{row + 1}"


class Grid:
    """Cell values of one sheet.

    Parameters
    ----------
    rows : list of list
        Values by row (``None`` for an empty cell); ragged rows are padded.
    sheet : str
        Sheet name (for messages and provenance).
    formats : dict, optional
        ``(row, col) -> number format`` (Excel), for percent-formatted cells and the
        printed precision of lab values.
    uncached : set, optional
        ``(row, col)`` of formula cells without a stored result.
    """

    def __init__(self, rows, sheet, formats=None, uncached=None):
        width = max((len(r) for r in rows), default=0)
        self.rows = [list(r) + [None] * (width - len(r)) for r in rows]
        self.sheet = sheet
        self.formats = formats or {}
        self.uncached = uncached or set()
        self.transposed = False

    @property
    def shape(self):
        return len(self.rows), (len(self.rows[0]) if self.rows else 0)

    def get(self, i, j):
        n, m = self.shape
        if 0 <= i < n and 0 <= j < m:
            return self.rows[i][j]
        return None

    def T(self):
        g = Grid([list(c) for c in zip(*self.rows)] if self.rows else [], self.sheet,
                 {(j, i): f for (i, j), f in self.formats.items()},
                 {(j, i) for (i, j) in self.uncached})
        g.transposed = not self.transposed
        return g

    def name(self, i, j) -> str:
        """Spreadsheet name of grid cell (i, j) (undoing a transposition)."""
        return cell_name(j, i) if self.transposed else cell_name(i, j)

    def where(self, i, j) -> str:
        return f"sheet {self.sheet!r}, cell {self.name(i, j)}"


def _empty(v) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v)) or (
        isinstance(v, str) and not v.strip())


def _number(v):
    """A float for a numeric cell (or numeric text, comma decimal allowed), else None."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float, np.integer, np.floating)):
        return float(v)
    if isinstance(v, str):
        s = v.strip().replace("\u2212", "-")
        if re.fullmatch(r"[+-]?\d+,\d+", s):
            s = s.replace(",", ".")
        try:
            return float(s)
        except ValueError:
            return None
    return None


def _unit_of(text):
    """``(label without unit, unit symbol or None)`` of a header cell."""
    s = str(text).strip()
    m = _UNIT_TOKEN.search(s)
    if not m:
        if s.startswith("%"):
            return s[1:].strip(), "pct"
        return s, None
    tok = (m.group(1) or m.group(2)).strip()
    sym = _UNIT_ALIASES.get(tok.lower(), _UNIT_ALIASES.get(tok, tok))
    try:
        u = resolve_unit(sym)
    except UnitError:
        return s, None  # "(ISO)": not a unit, part of the name
    return s[:m.start()].strip(" _-"), u.symbol


def _dimension(sym):
    return resolve_unit(sym).dimension if sym else None


def _size_label(v):
    """Length unit of a size label cell (``Sieve size Ø [mm]``, or ``[mm]`` alone), else
    None."""
    if not isinstance(v, str):
        return None
    label, sym = _unit_of(v)
    if not _SIZE_WORDS.search(v) and label.strip(" []()") != "":
        return None
    if sym and _dimension(sym) == "length":
        return sym
    return None


def _size_cell(v, unit):
    """``(size in um, pan?)`` of a cell of the size column; ``(None, False)`` if not one."""
    x = _number(v)
    if x is not None:
        return float(convert(x, unit, "um", "length")), x == 0
    if isinstance(v, str):
        if _PAN.match(v):
            return 0.0, True
        m = re.fullmatch(r"\s*([0-9.,]+)\s*([a-zA-Zµμ]+)\s*", v)
        if m:
            x = _number(m.group(1))
            sym = _UNIT_ALIASES.get(m.group(2), m.group(2))
            try:
                u = resolve_unit(sym, "length")
            except UnitError:
                return None, False
            if x is not None:
                return float(convert(x, u.symbol, "um", "length")), x == 0
    return None, False


def _key(label: str) -> str:
    k = re.sub(r"\W+", "_", label.strip().lower()).strip("_")
    return k or "property"


def parse_grid(grid: Grid, path, raw, fmt, layout="auto", qc=True) -> list[SieveResult]:
    """Every sieve sample of one sheet (see the module doc); ``[]`` when it holds none.

    Parameters
    ----------
    grid : Grid
        The sheet.
    path : str
        File name for messages.
    raw : bytes
        The file's bytes (for the SHA-256).
    fmt : str
        ``xlsx`` or ``ods``.
    layout : {"auto", "passing", "retained"}
        What the sample values are; ``auto`` reads it from the header cells.
    qc : bool
        Attach QC flags.
    """
    if layout not in LAYOUTS:
        raise FormatError(path, f"layout must be one of {LAYOUTS}, got {layout!r}")
    out, used = [], set()
    for g in (grid, grid.T()):
        n, m = g.shape
        for i in range(n):
            for j in range(m):
                if (g.transposed, i, j) in used:
                    continue
                unit = _size_label(g.get(i, j))
                if unit is None:
                    continue
                sizes = _size_rows(g, i, j, unit)
                if len(sizes) < 2:
                    continue
                recs, rows, cols = _block(g, i, j, unit, sizes, path, raw, fmt, layout, qc)
                out += recs
                for r in rows:
                    for jj in [j] + cols:
                        used.add((g.transposed, r, jj))
                        used.add((not g.transposed, jj, r))
    if out:
        unread = _unread(grid, used)
        for r in out:
            r.provenance["unread_rows"] = unread
    return out


def _unread(grid, used):
    """Rows of the sheet with content that no block read, as ``"24-38 (B24: ...)"``."""
    n, m = grid.shape
    rows = [i for i in range(n) if any(not _empty(grid.get(i, j)) and (False, i, j) not in used
                                       for j in range(m))]
    spans, start = [], None
    for k, i in enumerate(rows):
        if start is None:
            start = i
        if k + 1 == len(rows) or rows[k + 1] != i + 1:
            first = next(j for j in range(m) if not _empty(grid.get(start, j))
                         and (False, start, j) not in used)
            spans.append(f"{start + 1}-{i + 1} ({cell_name(start, first)}: "
                         f"{str(grid.get(start, first))[:40]!r})")
            start = None
    return spans


def _size_rows(g, i, j, unit):
    """Grid rows below the size label holding sizes: list of (row, size_um, is_pan)."""
    out = []
    r = i + 1
    while r < g.shape[0]:
        s, pan = _size_cell(g.get(r, j), unit)
        if s is None:
            break
        out.append((r, s, pan))
        r += 1
    return out


def _block(g, hi, hj, unit, sizes, path, raw, fmt, layout, qc):
    """The samples of one block: header at (hi, hj), sizes below it."""
    n, m = g.shape
    last = sizes[-1][0]
    cols = []
    for j in range(hj + 1, m):
        if _size_label(g.get(hi, j)):
            break  # the next block, side by side
        if not _empty(g.get(hi, j)) or any(not _empty(g.get(r, j)) for r, _, _ in sizes):
            cols.append(j)
    # per-sample property rows above the header and below the sizes
    props = []
    r = hi - 1
    while r >= 0 and isinstance(g.get(r, hj), str) and not _empty(g.get(r, hj)) and any(
            not _empty(g.get(r, j)) for j in cols):
        props.append(r)
        r -= 1
    top = r + 1
    r = last + 1
    while r < n and isinstance(g.get(r, hj), str) and not _empty(g.get(r, hj)) and any(
            not _empty(g.get(r, j)) for j in cols):
        props.append(r)
        r += 1
    rows = list(range(top, r))
    where0 = g.where(hi, hj)
    sz = np.array([s for _, s, _ in sizes])
    real = sz[[not p for _, _, p in sizes]]
    if len(np.unique(real)) != len(real):
        dup = real[np.array([np.sum(real == v) > 1 for v in real])][0]
        raise FormatError(path, f"{where0}: sieve size {dup:g} um appears twice in the size "
                          f"column")
    recs = []
    hint = _sheet_hint(g, hi)
    for j in cols:
        recs.append(_sample(g, hi, hj, j, unit, sizes, sorted(props), path, raw, fmt, layout,
                            hint, qc))
    recs = [r for r in recs if r is not None]
    for k, rec in enumerate(recs):
        rec.provenance["block"] = {"size_label_cell": g.name(hi, hj),
                                   "orientation": "rows" if g.transposed else "columns",
                                   "samples_in_block": len(recs), "index_in_block": k}
    return recs, rows, cols


def _sheet_hint(g, hi):
    """``passing``/``retained`` named by a title cell above the header row, else None."""
    for i in range(hi + 1):
        for j in range(g.shape[1]):
            v = g.get(i, j)
            if isinstance(v, str):
                low = v.lower()
                if "passing" in low or "finer" in low or "durchgang" in low:
                    return "passing", g.name(i, j)
                if "retained" in low or "rückstand" in low:
                    return "retained", g.name(i, j)
    return None


def _cell_value(g, i, j, path, what):
    v = g.get(i, j)
    if (i, j) in g.uncached:
        raise FormatError(path, f"{g.where(i, j)}: {what} is a formula without a stored "
                          "result (the workbook was never recalculated): open and save it in "
                          "a spreadsheet program")
    if _empty(v) or (isinstance(v, str) and _MISSING_TEXT.match(v)):
        return None
    x = _number(v)
    if x is None:
        raise FormatError(path, f"{g.where(i, j)}: {what}: non-numeric value {v!r}")
    if not math.isfinite(x):
        raise FormatError(path, f"{g.where(i, j)}: {what}: value {v!r} is not finite")
    fmt = str(g.formats.get((i, j), ""))
    if "%" in fmt:
        x *= 100.0  # an Excel percent cell stores the fraction
    return x


def _sample(g, hi, hj, j, unit, sizes, props, path, raw, fmt, layout, hint, qc):
    head = g.get(hi, j)
    name, vunit = _unit_of(head) if not _empty(head) else (None, None)
    label = name or f"{g.sheet} {'row' if g.transposed else 'column'} {g.name(hi, j)}"
    vals, empty = [], []
    for r, s, pan in sizes:
        x = _cell_value(g, r, j, path, f"sample {label!r} at {s:g} um")
        if x is None:
            empty.append(g.name(r, j))
        vals.append(x)
    if all(v is None for v in vals):
        return None
    meta_raw, meta_cells, lab = {"sample": label}, {"sample": g.name(hi, j)}, {}
    for r in props:
        _prop(g, r, hj, j, unit, path, meta_raw, meta_cells, lab)
    # what the values are
    how, basis = _value_kind(g, hi, j, head, vunit, vals, sizes, meta_raw, layout, hint, path,
                             label)
    prov_extra = {"sheet": g.sheet, "layout": "rows" if g.transposed else "columns",
                  "layout_values": how, "detected": basis, "header_cell": g.name(hi, j),
                  "size_label": str(g.get(hi, hj)), "size_unit": unit,
                  "meta_cells": meta_cells, "empty_cells": empty}
    if lab:
        prov_extra["lab_values"] = lab
    if how == "passing":
        return _passing_record(g, j, sizes, vals, meta_raw, path, raw, fmt, prov_extra, qc)
    return _retained_record(sizes, vals, vunit or "g", meta_raw, path, raw, fmt, prov_extra,
                            qc)


def _prop(g, r, hj, j, unit, path, meta_raw, meta_cells, lab):
    lab_text = str(g.get(r, hj)).strip()
    v = g.get(r, j)
    if (r, j) in g.uncached:
        v = None
    if _empty(v):
        return
    base, u = _unit_of(lab_text)
    md = _D_LABEL.match(lab_text)
    where = g.where(r, j)
    if md:
        du = u or unit
        x = _cell_value(g, r, j, path, f"lab value {lab_text!r}")
        key = f"lab_d{md.group(1)}_mm"
        meta_raw[key] = float(convert(x, du, "mm", "length"))
        lab[key] = _lab_info(g, r, j, du if u else f"{unit} (the size column's; the row names "
                             f"none)")
    elif _CU.match(lab_text) or _CC.match(lab_text):
        key = "lab_cu" if _CU.match(lab_text) else "lab_cc"
        meta_raw[key] = _cell_value(g, r, j, path, f"lab value {lab_text!r}")
        lab[key] = _lab_info(g, r, j, "-")
    elif u and _dimension(u) == "mass" and _DRY.search(base) and not _NOT_DRY.search(base):
        x = _cell_value(g, r, j, path, f"{lab_text!r}")
        if x is not None and x <= 0:
            raise FormatError(path, f"{where}: {lab_text!r} must be positive, got {x:g}")
        meta_raw[f"dry_mass_{u}"] = x
        key = f"dry_mass_{u}"
    else:
        key = _key(lab_text)
        if key in ("sample", "lab"):
            key = f"sheet_{key}"
        try:
            parse_name(key, ("dry_mass", "wob"), where=f"{where}: row {lab_text!r}")
        except UnitError as exc:
            raise FormatError(path, str(exc)) from None
        x = _number(v) if not isinstance(v, str) else None
        val = v if x is None else x
        if "%" in str(g.formats.get((r, j), "")) and x is not None:
            key, val = f"{key}_pct" if not key.endswith("_pct") else key, x * 100.0
        meta_raw[key] = val
    if key in meta_cells:
        raise FormatError(path, f"{where}: {lab_text!r} gives {key!r} a second time (first in "
                          f"{meta_cells[key]})")
    meta_cells[key] = g.name(r, j)


def _lab_info(g, r, j, unit):
    fmt = str(g.formats.get((r, j), "")) or None
    dec = None
    if fmt:
        m = re.fullmatch(r"[#0,]*\.?(0*)", fmt)
        dec = len(m.group(1)) if m else None
    return {"cell": g.name(r, j), "number_format": fmt, "decimals": dec, "unit": unit}


def _value_kind(g, hi, j, head, vunit, vals, sizes, meta_raw, layout, hint, path, label):
    """``(passing|retained, how it was decided)``."""
    where = g.where(hi, j)
    if vunit is not None:
        dim = _dimension(vunit)
        low = str(head).lower()
        if dim == "fraction":
            if "retain" in low:
                raise FormatError(path, f"{where}: percent retained ({head!r}) is not "
                                  "supported: give percent passing or retained masses")
            if layout == "retained":
                raise FormatError(path, f"{where}: layout='retained' but the header {head!r} "
                                  "gives percent")
            return "passing", f"percent passing: unit {vunit!r} in header {g.name(hi, j)} " \
                              f"{head!r}"
        if dim == "mass":
            if layout == "passing":
                raise FormatError(path, f"{where}: layout='passing' but the header {head!r} "
                                  "gives a mass")
            return "retained", f"retained mass: unit {vunit!r} in header {g.name(hi, j)} " \
                               f"{head!r}"
        raise FormatError(path, f"{where}: sample header {head!r} has unit {vunit!r} "
                          f"({dim}); expected percent passing (%) or a retained mass (g, kg)")
    if layout != "auto":
        return layout, f"{layout}: layout={layout!r} given by the caller" + (
            " (no unit in the header: masses taken in g)" if layout == "retained" else "")
    if hint is not None:
        return hint[0], f"{hint[0]}: named by the title cell {hint[1]} (no unit in header " \
                        f"{g.name(hi, j)})"
    v = np.array([x for x in vals if x is not None])
    real = [x for x, (_, _, pan) in zip(vals, sizes) if x is not None and not pan]
    dry = next((_to_g(k, x) for k, x in meta_raw.items() if k.startswith("dry_mass_")), None)
    in_range = bool(np.all((v >= 0) & (v <= 100.0)))
    top_ok = bool(real) and _coarsest(vals, sizes) >= TOP_PASSING_MIN_PCT
    total = float(v.sum())
    sums = dry is not None and abs(total - dry) <= MASS_SUM_TOL_PCT / 100 * dry
    if in_range and top_ok and dry is not None and not sums:
        return "passing", (f"percent passing, inferred: no unit in header {g.name(hi, j)} "
                           f"{head!r}; values within 0-100, the coarsest reported sieve "
                           f"passes {_coarsest(vals, sizes):g} %, and they sum to {total:.6g}, "
                           f"not to the dry mass {dry:g} g")
    if sums and not (in_range and top_ok):
        return "retained", (f"retained mass in g, inferred: no unit in header "
                            f"{g.name(hi, j)} {head!r}; the values sum to {total:.6g} g, "
                            f"the dry mass {dry:g} g within {MASS_SUM_TOL_PCT:g} %")
    why = ("no dry mass row to tell them apart" if dry is None else
           "they could be either" if sums else "they are neither (values outside 0-100 % or "
           f"the coarsest sieve passes {_coarsest(vals, sizes):g} %, and they sum to "
           f"{total:.6g}, not to the dry mass {dry:g} g)")
    raise FormatError(path, f"{where}: cannot tell whether sample {label!r} gives percent "
                      f"passing or retained mass: the header names no unit and {why}; write "
                      f"the unit in the header ('{label} [%]' or '{label} [g]') or pass "
                      "layout='passing'/'retained' (bitrock sieve --layout)")


def _to_g(key, x):
    sym = key[len("dry_mass_"):]
    return None if x is None else float(convert(x, sym, "g", "mass"))


def _coarsest(vals, sizes):
    pts = [(s, x) for x, (_, s, pan) in zip(vals, sizes) if x is not None and not pan]
    return max(pts)[1] if pts else float("nan")


def _passing_record(g, j, sizes, vals, meta_raw, path, raw, fmt, prov, qc):
    pts = []
    for x, (r, s, pan) in zip(vals, sizes):
        if x is None:
            continue
        if pan:
            if x != 0:
                raise FormatError(path, f"{g.where(r, j)}: a pan row with {x:g} % passing in "
                                  "a percent-passing curve (nothing passes the pan)")
            continue
        pts.append((s, x))
    pts.sort(key=lambda p: -p[0])  # coarsest first
    a = np.array([p[0] for p in pts] + [0.0])
    p = np.array([p[1] for p in pts] + [0.0])
    df = pd.DataFrame({"aperture_um": a, "passing_pct": p})
    derived = []
    dry_key = next((k for k in meta_raw if k.startswith("dry_mass_")), None)
    if dry_key is not None and meta_raw[dry_key] is not None:
        dry = _to_g(dry_key, meta_raw[dry_key])
        coarser = np.concatenate([[100.0], p[:-1]])
        df["retained_g"] = dry * (coarser - p) / 100.0
        derived.append("retained_g")
    prov["derived_columns"] = derived
    prov["passing_note"] = (
        "percent passing as read; pan row added (passing 0); " + (
            "retained_g derived from the dry mass" if derived else
            "no dry mass: retained masses cannot be derived, the record keeps percent passing"))
    rec = assemble_sieve(df, meta_raw, path, raw, fmt, prov, qc)
    have = [k for k, x in enumerate(vals) if x is not None]
    gaps = [g.name(sizes[k][0], j) for k in range(have[0], have[-1] + 1) if vals[k] is None]
    if qc and gaps:
        rec.flag("sieve_value_missing", "warning",
                 f"no percent passing in {', '.join(gaps)} between reported sieves: the curve "
                 "bridges the gap (interpolation across it)", "passing_pct", len(gaps))
    return rec


def _retained_record(sizes, vals, vunit, meta_raw, path, raw, fmt, prov, qc):
    rows = [(s, x) for x, (r, s, pan) in zip(vals, sizes)]
    a = np.array([s for s, _ in rows])
    m = np.array([np.nan if x is None else x for _, x in rows], dtype=float)
    keep = np.isfinite(m)
    # an empty cell on a sieve of the stack is a missing weighing, not zero: keep it as NaN
    # inside the curve; sieves above the first or below the last weighing were not used
    idx = np.flatnonzero(keep)
    lo, hi = idx.min(), idx.max()
    order = np.argsort(-a[lo:hi + 1], kind="stable")
    df = pd.DataFrame({"aperture_um": a[lo:hi + 1][order],
                       f"retained_{vunit}": m[lo:hi + 1][order]})
    prov["derived_columns"] = []
    return assemble_sieve(df, meta_raw, path, raw, fmt, prov, qc)


def assemble_sieve(df, meta_raw, path, raw, fmt, extra_provenance, qc=True) -> SieveResult:
    """A `SieveResult` from canonical-named or unit-suffixed columns and raw metadata.

    Like `labdata.io.assemble.build_record`, but a percent-passing record needs no
    ``retained_g`` column (the only difference).
    """
    meta, keymap = canonical_meta(meta_raw, "sieve", path)
    frame, colinfo = canonical_frame(df, "sieve", path)
    if "aperture_um" not in frame or not ({"retained_g", "passing_pct"} & set(frame)):
        raise FormatError(path, f"sheet {extra_provenance.get('sheet')!r}: a sieve table needs "
                          f"aperture and retained_g or passing_pct columns (found: "
                          f"{', '.join(map(str, df.columns))})")
    prov = {"sha256": sha256_hex(raw), "format": fmt, "loader": LOADER_VERSION,
            "original_columns": list(colinfo),
            "original_units": {k: v["unit"] for k, v in colinfo.items()},
            "column_map": {k: v["column"] for k, v in colinfo.items()},
            "meta_map": keymap, "bytes": len(raw)}
    prov.update(extra_provenance)
    rec = SieveResult(data=frame, meta=meta, source=str(path), provenance=prov)
    if qc:
        from ..qc import check
        rec.qc.extend(check(rec))
    return rec
