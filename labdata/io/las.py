"""LAS 2.0 drill-off logs (lasio), from the lab's loggers and as they come from rigs.

Curves are mapped by their mnemonic (a ``:1`` duplicate suffix is ignored, case does
not matter) to bitrock quantities (`MNEMONICS`), each with its LAS unit read through the
one unit table, `labdata.units` (``KLBF``, ``KN.M``, SLB's ``KMN`` = kN.m, ``KKGF``,
``M/HR``, ``LPM``, ``BAR``, ``G/C3``, ``FT`` ...):

====================  =====================  ===========================================
quantity              column                 mnemonics, in order of preference
====================  =====================  ===========================================
time                  time_s                 TIME, ETIM
depth (bit depth)     depth_mm               DBTM, DMEA, DEPT, DEPTH
weight on bit         wob_kN                 WOB, WOBA, SWOB
rotary speed          rpm                    RPM, RPMA, SRPM
torque                torque_Nm              TQA, STOR, TORQUE, TQ
rate of penetration   rop_m_per_h            ROP, ROPA, ROP5
standpipe pressure    spp_psi                SPPA, SPP
flow in               flow_gpm               MFIA, FLOW, TFLO
axial vibration       vibration_mm           VIB
bottom-hole pressure  bhp_psi                BHP, APRS_ARC, APRS, DHAP (annulus, MWD)
ECD                   ecd_g_cm3              ECD, ECD_ARC
downhole rpm          downhole_speed_rpm     CRPM_RT, CRPM (MWD collar rpm)
turbine rpm           turbine_speed_rpm      TRPM_RT, TRPM
stick-slip            stick_slip_rpm         STICK_RT, STICK (peak-to-peak rpm)
shock risk / level    shock_risk_idx,        SHKRSK_RT, SHKRSK / SHK2_RT
                      shock_level_idx
peak shock            shock_peak_gn          SHKPK_RT (unit G: gravities)
gamma ray             gamma_ray_gAPI         GR, ARC_GR_RT, GRMA_ECO_RT, ARC_GR_UNC_RT
annulus temperature   annulus_temperature_C  ATMP, DHAT
pump stroke rate      pump_rate_spm          SPM1
====================  =====================  ===========================================

A second curve of a quantity already mapped (a DMEA next to DBTM) and every other curve
is kept as an extra column ``<mnemonic>_<unit>`` (converted when its mnemonic is a
bitrock quantity); ``provenance["las_mnemonics"]`` gives each column's original
mnemonic. A log with a TIME or ETIM curve is time-based; a log indexed by depth
without one (an MWD field log) is a valid drill-off record without ``time_s``
(``provenance["index"] = "depth_mm"``, QC info ``depth_indexed``): bitrock never
derives time from depth.

Rig files are read as they come:

* a malformed line in ~Version, ~Well or ~Parameter (``2281.M 2281.5804 : STOP INDEX``,
  whose mnemonic is a number; no ``.`` or no ``:``) is skipped with a QC warning
  ``las_header_line`` naming the line, when the data section is intact; in ~Curve it is
  an error (the columns could no longer be matched to the curves);
* the NULL value and the sentinels `SENTINELS` (-999.25 ...) are missing values (NaN);
* in a depth-indexed log, whose rows are all drilled on bottom, a negative value of a
  quantity that cannot be negative there (`NONNEGATIVE`: WOB, torque, rpm, ROP, flow,
  SPP, ECD; a -24 kkgf SWOB is a hook-load offset, not a pull on the bit) is masked
  (NaN), never averaged in, and counted in a QC warning ``masked_values``; the raw
  values and rows are kept in ``provenance["masked"]`` (and the NULL count of every
  curve that has one in ``provenance["nulls"]``; `mask_values` applies the same rules
  to a table read elsewhere). A time log keeps its negative
  values: off bottom a zero load reads +- noise (QC ``negative_wob`` flags an offset).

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
from ..nomenclature import DRILLOFF_REQUIRED_DEPTH_INDEXED, NONNEGATIVE, QUANTITIES
from ..records import QCFlag
from ..units import ALIASES, resolve_unit
from .assemble import UnitFormatError, build_record, read_source, text_of
from .metavalues import format_value, parse_value
from .naming import check_units_map, parse_name
from .textformat import out_frame, out_meta

__all__ = ["read_las", "write_las", "is_las", "MNEMONICS", "LAS_UNITS", "WRITE_MNEMONICS",
           "SENTINELS", "MNEMONIC_UNITS", "mask_values"]

MNEMONICS = {
    "time": ("TIME", "ETIM"),
    "depth": ("DBTM", "DMEA", "DEPT", "DEPTH"),
    "wob": ("WOB", "WOBA", "SWOB"),
    "rpm": ("RPM", "RPMA", "SRPM"),
    "torque": ("TQA", "STOR", "TORQUE", "TQ"),
    "rop": ("ROP", "ROPA", "ROP5"),
    "spp": ("SPPA", "SPP"),
    "flow": ("MFIA", "FLOW", "TFLO"),
    "vibration": ("VIB",),
    "bhp": ("BHP", "APRS_ARC", "APRS", "DHAP"),
    "ecd": ("ECD", "ECD_ARC"),
    "downhole_speed": ("CRPM_RT", "CRPM"),
    "turbine_speed": ("TRPM_RT", "TRPM"),
    "stick_slip": ("STICK_RT", "STICK"),
    "shock_risk": ("SHKRSK_RT", "SHKRSK"),
    "shock_level": ("SHK2_RT",),
    "shock_peak": ("SHKPK_RT",),
    "gamma_ray": ("GR", "ARC_GR_RT", "GRMA_ECO_RT", "ARC_GR_UNC_RT"),
    "annulus_temperature": ("ATMP", "DHAT"),
    "pump_rate": ("SPM1",),
}
WRITE_MNEMONICS = {q: m[0] for q, m in MNEMONICS.items()}
_MNEMONIC_TO_Q = {m: q for q, ms in MNEMONICS.items() for m in ms}
# Curves whose mnemonic names the unit that the vendor leaves blank ('----').
MNEMONIC_UNITS = {"SPM1": "spm", "SPM2": "spm", "SPM3": "spm"}
# Missing-value codes of field logs, masked whatever the file's NULL says.
SENTINELS = (-999.25, -999.0, -9999.0, -99999.0)

# LAS unit spellings are aliases of the one unit table (kept under this name for callers).
LAS_UNITS = ALIASES
_STANDARD_WELL = {"STRT", "STOP", "STEP", "NULL", "COMP", "WELL", "FLD", "LOC", "PROV", "CNTY",
                  "STAT", "CTRY", "SRVC", "DATE", "UWI", "API", "LIC"}
_DUP = re.compile(r":\d+\Z")
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")


def is_las(raw: bytes) -> bool:
    head = raw.lstrip()[:2].upper()
    return head == b"~V"


def _unit_symbol(text, dimension, where, path, channel):
    t = (text or "").strip()
    if not t:
        return None
    try:
        return resolve_unit(t, dimension, where=where).symbol
    except UnitError as exc:
        raise UnitFormatError(path, str(exc), channel=channel) from None


def _header_problems(text, path):
    """Malformed header lines: ``(line number, line, reason)`` of the ~V, ~W and ~P lines
    to skip; a malformed ~Curve line is a FormatError."""
    out, section = [], None
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith("~"):
            section = s[1:2].upper()
            if section == "A":
                break
            continue
        if section not in ("V", "W", "P", "C"):
            continue
        reason = None
        if "." not in s:
            reason = "no '.' after the mnemonic"
        else:
            mn = s.split(".", 1)[0].strip()
            if not mn:
                reason = "no mnemonic before the '.'"
            elif _NUMBER.match(mn):
                reason = f"the mnemonic {mn!r} is a number"
            elif ":" not in s and section != "V":
                reason = "no ':' before the description"
        if reason is None:
            continue
        if section == "C":
            raise FormatError(path, f"malformed ~Curve line {s!r} ({reason}): the data "
                              f"columns cannot be matched to the curves", line=i)
        out.append((i, s, reason))
    return out


def _mask(raw, q, null):
    """``raw`` with sentinels and impossible negatives as NaN, and what was masked."""
    x = np.array(raw, dtype=float)
    info = {"null": int(np.isnan(x).sum())}
    sent = np.isin(x, [v for v in SENTINELS if v != null])
    neg = (x < 0) & ~sent if q in NONNEGATIVE else np.zeros(x.size, bool)
    for key, m in (("sentinel", sent), ("negative", neg)):
        if m.any():
            rows = np.flatnonzero(m)
            info[key] = int(m.sum())
            info[f"{key}_rows"] = rows.tolist()
            info[f"{key}_raw"] = x[rows].tolist()
    x[sent | neg] = np.nan
    return x, info


# The same masking for a depth-indexed table read elsewhere (reports.validation.fieldlog).
mask_values = _mask


def read_las(source, qc: bool = True):
    """Read a drill-off log from a LAS 2.0 file (see module doc).

    Raises
    ------
    FormatError
        Not a LAS file, unparsable sections, a malformed ~Curve line, short data
        rows, neither a time curve nor a depth index, a required curve missing,
        unknown units.
    """
    import lasio
    raw, path = read_source(source)
    text = text_of(raw, path)
    if not text.lstrip().upper().startswith("~V"):
        raise FormatError(path, "not a LAS file (no ~Version section first)", line=1)
    _check_rows(text, path)
    skipped = _header_problems(text, path)
    if skipped:  # blank them out (as comments, so that line numbers stay) for lasio
        lines = text.splitlines()
        for i, _, _ in skipped:
            lines[i - 1] = "#"
        text = "\n".join(lines) + "\n"
    try:
        las = lasio.read(io.StringIO(text), ignore_header_errors=False)
    except Exception as exc:  # lasio raises many types for a malformed file
        raise FormatError(path, f"unreadable LAS file: {type(exc).__name__}: {exc}") from None
    if not las.curves:
        raise FormatError(path, "LAS file has no ~Curve section")
    null = las.well["NULL"].value if "NULL" in las.well else None
    null = float(null) if isinstance(null, (int, float, np.number)) else None
    present = [_DUP.sub("", c.mnemonic.strip().upper()) for c in las.curves]
    chosen = {}  # quantity -> index of the curve of the most preferred mnemonic
    for q, mns in MNEMONICS.items():
        for mn in mns:
            if mn in present:
                chosen[q] = present.index(mn)
                break
    cols, taken, names, masked, quantity_of, unit_of = {}, {}, {}, {}, {}, {}
    nulls = {}  # mnemonic -> number of NULL (NaN) values as read
    for ci, curve in enumerate(las.curves):
        mn = present[ci]
        q = _MNEMONIC_TO_Q.get(mn)
        where = f"curve {curve.mnemonic!r} unit"
        unit_text = curve.unit
        if (unit_text or "").strip().strip("-") == "" and mn in MNEMONIC_UNITS:
            unit_text = MNEMONIC_UNITS[mn]
        if q is not None and chosen.get(q) == ci:
            qq = QUANTITIES[q]
            sym = _unit_symbol(unit_text, qq.dimension, where, path, curve.mnemonic)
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
                sym = _unit_symbol(unit_text, QUANTITIES[q].dimension if q else None,
                                   where, path, curve.mnemonic)
            except FormatError:  # an unknown unit on an extra curve: kept as written
                blank = unit_text.strip().strip("-") == "" and unit_text.strip() != ""
                sym = "idx" if blank else re.sub(r"\W+", "_", unit_text.strip()).strip("_") \
                    or None
            base = mn.lower()
            name = f"{base}_{sym}" if sym else base
            if name in cols:
                name = f"{curve.mnemonic.lower().replace(':', '_')}_{sym}" if sym else \
                    curve.mnemonic.lower().replace(":", "_")
        cols[name] = curve.data
        names[name], unit_of[name] = curve.mnemonic, curve.unit
        quantity_of[name] = q if chosen.get(q) == ci else None
    index = las.curves[0].mnemonic
    required = None
    if "time" not in taken:
        if _MNEMONIC_TO_Q.get(present[0]) != "depth" or "depth" not in taken:
            raise FormatError(path, f"time is required: this log is indexed by {index!r} and "
                              f"has no TIME or ETIM curve (bitrock does not derive time from "
                              f"depth)", channel=index)
        required = DRILLOFF_REQUIRED_DEPTH_INDEXED
    for name, values in cols.items():
        if values.dtype.kind in "fiub":
            # only the rows of a depth-indexed log are all on bottom, where a negative
            # WOB or torque is impossible; a time log's zero load off bottom reads +-noise
            q = quantity_of[name] if required is not None else None
            cols[name], info = _mask(values, q, null)
            if info["null"]:
                nulls[names[name]] = info["null"]
            if len(info) > 1:
                masked[names[name]] = dict(info, unit=unit_of[name])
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
            "las_index": index}
    if required is not None:
        prov["index"] = "depth_mm"
    if skipped:
        prov["las_skipped_lines"] = [{"line": i, "text": t, "reason": r}
                                     for i, t, r in skipped]
    if masked:
        prov["masked"] = masked
    if nulls:
        prov["nulls"] = nulls
    rec = build_record("drilloff", df, meta, path, "las", raw, extra_provenance=prov, qc=qc,
                       required=required)
    colmap = rec.provenance["column_map"]
    rec.provenance["las_mnemonics"] = {colmap.get(n, n): mn for n, mn in names.items()}
    if qc:
        rec.qc[:0] = _loader_flags(rec, skipped, masked, names, required is not None)
    return rec


def _loader_flags(rec, skipped, masked, names, depth_indexed):
    """QC flags for what the reader found in the file itself."""
    out = []
    for i, text, reason in skipped:
        out.append(QCFlag("las_header_line", "warning",
                          f"line {i}: malformed header line {text!r} ({reason}): skipped; "
                          f"the data section is intact", None, float(i)))
    by_mn = {mn: rec.provenance["column_map"].get(n, n) for n, mn in names.items()}
    for mn, info in masked.items():
        parts = []
        if info.get("negative"):
            parts.append(f"{info['negative']} negative value(s) (min "
                         f"{min(info['negative_raw']):.6g} {info['unit']}; impossible for "
                         f"this quantity: a sensor offset)")
        if info.get("sentinel"):
            parts.append(f"{info['sentinel']} sentinel value(s) "
                         f"({', '.join(sorted({f'{v:g}' for v in info['sentinel_raw']}))})")
        if not parts:
            continue
        k = info.get("negative", 0) + info.get("sentinel", 0)
        nulls = f" (the curve also has {info['null']} NULL value(s))" if info["null"] else ""
        out.append(QCFlag("masked_values", "warning",
                          f"curve {mn}: {' and '.join(parts)} masked as missing (NaN), not "
                          f"averaged in{nulls}", by_mn[mn], float(k)))
    if depth_indexed:
        d = rec.data["depth_mm"].to_numpy(float)
        step = float(np.nanmedian(np.diff(d))) if len(d) > 1 else float("nan")
        out.append(QCFlag("depth_indexed", "info",
                          f"depth-indexed log ({rec.provenance['las_index']}, step "
                          f"{step:.6g} mm) with no time curve: time is optional here; clock "
                          f"checks and WOB-step detection do not apply (bitrock drilloff "
                          f"reports depth intervals)", "depth_mm", step))
    return out


def _key(item):
    mn = item.mnemonic.strip().lower()
    unit = (item.unit or "").strip()
    if not unit:
        return mn
    a = ALIASES.get(unit.lower())
    return f"{mn}_{a or unit}"


def _value(v):
    if isinstance(v, str):
        return parse_value(v)
    if isinstance(v, np.generic):
        return v.item()
    return v


def _check_rows(text, path):
    """A short row in ~A (a truncated file) is an error, not a shifted table."""
    m = re.search(r"^[ \t]*~A.*$", text, re.M | re.I)
    if not m:
        raise FormatError(path, "no ~ASCII data section (truncated file?)")
    c = re.search(r"^[ \t]*~C.*$", text, re.M | re.I)
    if not c:
        return
    nxt = re.search(r"^[ \t]*~", text[c.end():], re.M)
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
    """Write a drill-off log as LAS 2.0, indexed by TIME (a depth-indexed log without
    time: by its depth, as DBTM).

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

    def column_of(quantity):
        return next((c for c in df.columns if parse_name(str(c))[0] is not None
                     and parse_name(str(c))[0].name == quantity), None)
    tcol = column_of("time") or column_of("depth")
    if tcol is None:
        raise InputError("write_las: the log has neither a time nor a depth column")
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


