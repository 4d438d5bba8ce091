"""LAS 2.0 drill-off logs (lasio).

Curves are mapped by their mnemonic (a ``:1`` duplicate suffix is ignored) to bitrock
quantities, each with its LAS unit (``KLBF``, ``KN.M``, ``M/HR``, ``FT`` ... see
`LAS_UNITS`):

=================  ===========  ====================================
quantity           column       mnemonics, in order of preference
=================  ===========  ====================================
time               time_s       TIME, ETIM
depth (bit depth)  depth_mm     DBTM, DMEA, DEPT, DEPTH
weight on bit      wob_kN       WOB, WOBA, SWOB
rotary speed       rpm          RPM, RPMA, SRPM
torque             torque_Nm    TQA, STOR, TORQUE, TQ
rate of penetr.    rop_m_per_h  ROP, ROPA
standpipe press.   spp_psi      SPPA, SPP
flow in            flow_gpm     MFIA, FLOW
axial vibration    vibration_mm VIB
bottom-hole press. bhp_psi      BHP
=================  ===========  ====================================

A second curve of a quantity already mapped (a DMEA next to DBTM) and every other curve
is kept as an extra column ``<mnemonic>_<unit>`` (converted when its mnemonic is a
bitrock quantity). Time- and depth-indexed logs are both read; time is required, so a
depth-indexed log needs a TIME or ETIM curve -- bitrock never derives time from depth.

Metadata are the ``~Parameter`` items plus the non-standard ``~Well`` items, keyed
``<mnemonic>_<unit>`` in lower case (``BIT_DIAMETER.mm 35`` -> ``bit_diameter_mm``); the
standard ``~Well`` items (STRT, STOP, WELL, ...) go to ``provenance["las_well"]``; a
WELL name other than the ``run`` parameter is kept as ``well``.
`write_las` writes a time-indexed log and quotes string values so that lasio does not
turn ``07`` into 7.
"""
from __future__ import annotations

import io
import re

import numpy as np
import pandas as pd

from ..errors import FormatError, InputError, UnitError
from ..nomenclature import QUANTITIES
from ..units import resolve_unit
from .assemble import UnitFormatError, build_record, read_source, text_of
from .metavalues import format_value, parse_value
from .naming import check_units_map, parse_name
from .textformat import out_frame, out_meta

__all__ = ["read_las", "write_las", "is_las", "MNEMONICS", "LAS_UNITS", "WRITE_MNEMONICS"]

MNEMONICS = {
    "time": ("TIME", "ETIM"),
    "depth": ("DBTM", "DMEA", "DEPT", "DEPTH"),
    "wob": ("WOB", "WOBA", "SWOB"),
    "rpm": ("RPM", "RPMA", "SRPM"),
    "torque": ("TQA", "STOR", "TORQUE", "TQ"),
    "rop": ("ROP", "ROPA"),
    "spp": ("SPPA", "SPP"),
    "flow": ("MFIA", "FLOW"),
    "vibration": ("VIB",),
    "bhp": ("BHP",),
}
WRITE_MNEMONICS = {q: m[0] for q, m in MNEMONICS.items()}
_MNEMONIC_TO_Q = {m: q for q, ms in MNEMONICS.items() for m in ms}

# LAS unit spellings (lower case) -> bitrock unit symbols; anything else is tried as is.
LAS_UNITS = {
    "m/h": "m_per_h", "m/hr": "m_per_h", "ft/h": "ft_per_h", "ft/hr": "ft_per_h",
    "mm/min": "mm_per_min", "mm/s": "mm_s", "m/s": "m_s", "in/s": "in_s",
    "n.m": "Nm", "n-m": "Nm", "nm": "Nm", "kn.m": "kNm", "kn-m": "kNm", "knm": "kNm",
    "ft.lbf": "ftlb", "ft-lbf": "ftlb", "ft.lb": "ftlb", "lbf.ft": "ftlb", "ft-lb": "ftlb",
    "kft.lbf": "kftlb", "kft.lb": "kftlb", "kft-lbf": "kftlb", "klbf": "klbf", "klb": "klbf",
    "1000 lbf": "klbf", "l/min": "lpm", "gal/min": "gpm", "galus/min": "gpm", "usgpm": "gpm",
    "m3/s": "m3_s", "sec": "s", "hr": "h", "f": "ft", "feet": "ft", "deg c": "degC",
    "degc": "degC", "degf": "F", "rev/min": "rpm", "c/min": "rpm", "tonf": "tf",
}
_STANDARD_WELL = {"STRT", "STOP", "STEP", "NULL", "COMP", "WELL", "FLD", "LOC", "PROV", "CNTY",
                  "STAT", "CTRY", "SRVC", "DATE", "UWI", "API", "LIC"}
_DUP = re.compile(r":\d+\Z")


def is_las(raw: bytes) -> bool:
    head = raw.lstrip()[:2].upper()
    return head == b"~V"


def _unit_symbol(text, dimension, where, path, channel):
    t = (text or "").strip()
    if not t:
        return None
    mapped = LAS_UNITS.get(t.lower(), t)
    try:
        return resolve_unit(mapped, dimension, where=where).symbol
    except UnitError as exc:
        raise UnitFormatError(path, str(exc), channel=channel) from None


def read_las(source, qc: bool = True):
    """Read a drill-off log from a LAS 2.0 file (see module doc).

    Raises
    ------
    FormatError
        Not a LAS file, unparsable sections, short data rows, no time curve,
        a required curve missing, unknown units.
    """
    import lasio
    raw, path = read_source(source)
    text = text_of(raw, path)
    if not text.lstrip().upper().startswith("~V"):
        raise FormatError(path, "not a LAS file (no ~Version section first)", line=1)
    _check_rows(text, path)
    try:
        las = lasio.read(io.StringIO(text), ignore_header_errors=False)
    except Exception as exc:  # lasio raises many types for a malformed file
        raise FormatError(path, f"unreadable LAS file: {type(exc).__name__}: {exc}") from None
    if not las.curves:
        raise FormatError(path, "LAS file has no ~Curve section")
    present = [_DUP.sub("", c.mnemonic.strip().upper()) for c in las.curves]
    chosen = {}  # quantity -> index of the curve of the most preferred mnemonic
    for q, mns in MNEMONICS.items():
        for mn in mns:
            if mn in present:
                chosen[q] = present.index(mn)
                break
    cols, taken = {}, {}
    for ci, curve in enumerate(las.curves):
        mn = present[ci]
        q = _MNEMONIC_TO_Q.get(mn)
        where = f"curve {curve.mnemonic!r} unit"
        if q is not None and chosen.get(q) == ci:
            qq = QUANTITIES[q]
            sym = _unit_symbol(curve.unit, qq.dimension, where, path, curve.mnemonic)
            if sym is None:
                if q == "rpm":
                    sym = "rpm"
                else:
                    raise UnitFormatError(path, f"curve {curve.mnemonic!r} ({q}) has no unit",
                                          channel=curve.mnemonic)
            name = qq.name if qq.name == sym else f"{qq.name}_{sym}"
            taken[q] = curve.mnemonic
        else:
            try:
                sym = _unit_symbol(curve.unit, QUANTITIES[q].dimension if q else None,
                                   where, path, curve.mnemonic)
            except FormatError:
                sym = re.sub(r"\W+", "_", curve.unit.strip()) or None
            base = mn.lower()
            name = f"{base}_{sym}" if sym else base
            if name in cols:
                name = f"{curve.mnemonic.lower().replace(':', '_')}_{sym}" if sym else \
                    curve.mnemonic.lower().replace(":", "_")
        cols[name] = np.asarray(curve.data, dtype=float) if curve.data.dtype.kind in "fiub" \
            else curve.data
    if "time" not in taken:
        index = las.curves[0].mnemonic
        raise FormatError(path, f"time is required: this log is indexed by {index!r} and has "
                          f"no TIME or ETIM curve (bitrock does not derive time from depth)",
                          channel=index)
    df = pd.DataFrame(cols)
    meta = {}
    for item in las.well:
        if item.mnemonic.upper() not in _STANDARD_WELL:
            meta[_key(item)] = _value(item.value)
    for item in las.params:
        k = _key(item)
        if k in meta:
            raise FormatError(path, f"parameter {item.mnemonic!r} given twice",
                              channel=item.mnemonic)
        meta[k] = _value(item.value)
    well = str(las.well["WELL"].value).strip() if "WELL" in las.well else ""
    if well and "well" not in meta and well != str(meta.get("run", "")):
        meta["well"] = well  # a real log's name; write_las puts the run there
    prov = {"las_well": {i.mnemonic: str(i.value) for i in las.well
                         if i.mnemonic.upper() in _STANDARD_WELL},
            "las_curves": {c.mnemonic: c.unit for c in las.curves},
            "las_index": las.curves[0].mnemonic}
    return build_record("drilloff", df, meta, path, "las", raw, extra_provenance=prov, qc=qc)


def _key(item):
    mn = item.mnemonic.strip().lower()
    unit = (item.unit or "").strip()
    return f"{mn}_{LAS_UNITS.get(unit.lower(), unit)}" if unit else mn


def _value(v):
    if isinstance(v, str):
        return parse_value(v)
    if isinstance(v, np.generic):
        return v.item()
    return v


def _check_rows(text, path):
    """A short row in ~A (a truncated file) is an error, not a shifted table."""
    m = re.search(r"^~A.*$", text, re.M | re.I)
    if not m:
        raise FormatError(path, "no ~ASCII data section (truncated file?)")
    c = re.search(r"^~C.*$", text, re.M | re.I)
    if not c:
        return
    nxt = re.search(r"^~", text[c.end():], re.M)
    block = text[c.end():c.end() + nxt.start()] if nxt else text[c.end():]
    ncurves = sum(1 for ln in block.splitlines() if ln.strip() and not ln.lstrip().startswith("#"))
    wrap = re.search(r"^\s*WRAP\s*\.\s*(\S+)", text, re.M | re.I)
    if wrap and wrap.group(1).upper().startswith("Y"):
        return
    base = text.count("\n", 0, m.end()) + 1
    for i, line in enumerate(text[m.end():].split("\n")[1:], start=base + 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        k = len(s.split())
        if k != ncurves:
            raise FormatError(path, f"data row has {k} value(s), the log has {ncurves} "
                              f"curves (truncated file?)", line=i)


def _las_text(v):
    s = format_value(v)
    if isinstance(v, str):
        try:
            float(s)
            looks_number = True
        except ValueError:
            looks_number = False
        if looks_number or ":" in s or s != s.strip() or s.startswith('"'):
            import json
            s = json.dumps(v).replace(":", "\\u003a")
    return s


def write_las(record, path, units=None):
    """Write a drill-off log as LAS 2.0, indexed by TIME.

    Parameters
    ----------
    record : DrillOffLog
        The log; every column must be numeric.
    path : str or path
        Output ``.las`` file.
    units : dict, optional
        Quantity -> unit to write in (``{"wob": "klbf", "depth": "ft"}``).
    """
    import lasio
    umap = check_units_map(units)
    df = out_frame(record.data, umap)
    tcol = next((c for c in df.columns if parse_name(str(c))[0] is not None
                 and parse_name(str(c))[0].name == "time"), None)
    if tcol is None:
        raise InputError("write_las: the log has no time column")
    order = [tcol] + [c for c in df.columns if c != tcol]
    las = lasio.LASFile()
    if record.meta.get("run") is not None:
        las.well["WELL"].value = str(record.meta["run"])
    for key, value in out_meta(record.meta, umap):
        q, u = parse_name(key)
        if q is not None and key != q.name:
            mn, unit = q.name.upper(), key[len(q.name) + 1:]
        else:
            mn, unit = key.upper(), ""
        las.params.append(lasio.HeaderItem(mn, unit=unit, value=_las_text(value), descr=key))
    for c in order:
        if not pd.api.types.is_numeric_dtype(df[c].dtype):
            raise InputError(f"write_las: column {c!r} is not numeric; LAS holds numbers only")
        q, _ = parse_name(str(c))
        if q is not None and q.name in WRITE_MNEMONICS:
            mn = WRITE_MNEMONICS[q.name]
        elif q is not None:
            mn = q.name.upper()
        else:
            mn = str(c).upper()
        unit = str(c)[len(q.name) + 1:] if q is not None and str(c) != q.name else ""
        if q is not None and q.name == "rpm" and str(c) == "rpm":
            unit = "rpm"
        las.append_curve(mn, df[c].to_numpy(dtype=float), unit=unit, descr=str(c))
    with open(path, "w", newline="", encoding="utf-8") as f:
        las.write(f, version=2.0, fmt="%.17g")
    return path


