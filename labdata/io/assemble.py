"""From a parsed table and metadata to a typed record: canonical names, units, checks, QC.

Every format module parses its file into a raw DataFrame (columns as named in the file)
and a raw metadata dict, then calls `build_record`, so the rules are the same for every
format: units converted to the canonical ones (`labdata.naming`), required columns
present, numbers where numbers are required, metadata consistent with the data,
provenance recorded and QC flags attached.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import FormatError, UnitError
from ..nomenclature import (ACTUATOR_COLUMNS, ACTUATOR_REQUIRED, DRILLOFF_COLUMNS,
                            DRILLOFF_REQUIRED, QUANTITIES, SIEVE_COLUMNS, SIEVE_REQUIRED)
from ..records import ActuatorRecord, AEHits, DrillOffLog, SieveResult
from ..units import convert
from .metavalues import as_number
from .naming import (KIND_META, KIND_QUANTITIES, canonical_meta_key, parse_meta_key,
                     parse_name)

# pandas < 3 parses floats with a fast converter that can miss the nearest double by an
# ulp (1.0000600221078457 read as ...455 with pandas 2.1); "round_trip" is exact. pandas
# 3 is exact by default and deprecates the argument. Pass ``**EXACT_FLOATS`` to read_csv.
EXACT_FLOATS = ({} if int(pd.__version__.split(".")[0]) >= 3
                else {"float_precision": "round_trip"})

__all__ = ["LOADER_VERSION", "RECORD_TYPES", "UnitFormatError", "read_source", "sha256_hex",
           "canonical_frame", "canonical_meta", "build_record", "RATE_TOLERANCE"]

LOADER_VERSION = f"labdata.io {__version__}"
RECORD_TYPES = {"actuator": ActuatorRecord, "drilloff": DrillOffLog, "sieve": SieveResult,
                "ae": AEHits}
REQUIRED = {"actuator": ACTUATOR_REQUIRED, "drilloff": DRILLOFF_REQUIRED,
            "sieve": SIEVE_REQUIRED}
ORDER = {"actuator": ACTUATOR_COLUMNS, "drilloff": DRILLOFF_COLUMNS, "sieve": SIEVE_COLUMNS}

# Metadata that count things: integers (a float with an integer value is accepted).
INTEGER_META = frozenset({"rings", "cutters"})

# Relative disagreement allowed between sample_rate_hz and 1 / median time step: larger
# means the metadata or the time column is wrong, and analyses would use the wrong one.
RATE_TOLERANCE = 0.01


class UnitFormatError(FormatError, UnitError):
    """An unknown or wrong unit in a file: both a `FormatError` (file, line, channel)
    and a `UnitError`."""


def read_source(source) -> tuple[bytes, str]:
    """Bytes and display name of a path, bytes or an open (text or binary) file."""
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if p.is_dir():
            raise IsADirectoryError(f"{p}: is a folder, expected a file")
        return p.read_bytes(), str(p)
    if isinstance(source, (bytes, bytearray)):
        return bytes(source), "<bytes>"
    if hasattr(source, "read"):
        data = source.read()
        name = getattr(source, "name", "<buffer>")
        if isinstance(data, str):
            data = data.encode("utf-8")
        return data, str(name)
    raise TypeError(f"expected a path, bytes or an open file, got {type(source).__name__}")


def sha256_hex(raw: bytes) -> str:
    return hashlib.sha256(raw).hexdigest()


def _numeric(series: pd.Series, col, path, line_of):
    """``series`` as float64; a non-numeric cell is a FormatError naming its line."""
    if pd.api.types.is_numeric_dtype(series.dtype) and not pd.api.types.is_bool_dtype(
            series.dtype):
        return series.to_numpy(dtype=float, na_value=np.nan)
    num = pd.to_numeric(series, errors="coerce")
    text = series.astype("str").str.strip()
    bad = num.isna().to_numpy() & series.notna().to_numpy() & (text != "").to_numpy()
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        line = line_of(i) if line_of else None
        where = "" if line_of else f" (row {i})"
        raise FormatError(path, f"non-numeric value {series.iloc[i]!r} in a numeric "
                          f"column{where}", line=line, channel=str(col))
    return num.to_numpy(dtype=float, na_value=np.nan)


def canonical_frame(df: pd.DataFrame, kind: str, path: str, line_of=None,
                    header_line=None) -> tuple[pd.DataFrame, dict]:
    """Rename and convert columns to canonical names and units.

    Returns the new frame and ``{original name: {"column", "unit"}}`` for provenance.
    """
    strict = KIND_QUANTITIES.get(kind, ())
    cols, info, seen = {}, {}, {}
    for col in df.columns:
        name = str(col).strip()
        try:
            q, u = parse_name(name, strict, where=f"column {name!r}")
        except UnitError as exc:
            raise UnitFormatError(path, str(exc), line=header_line, channel=name) from None
        if q is None:
            target, unit = name, None
            values = df[col]
            if values.dtype == object or pd.api.types.is_string_dtype(values.dtype):
                num = pd.to_numeric(values, errors="coerce")
                if not (num.isna() & values.notna()).any():
                    values = num
        else:
            target, unit = q.column, u.symbol
            values = _numeric(df[col], name, path, line_of)
            if u.symbol != q.unit:
                values = convert(values, u.symbol, q.unit, q.dimension)
        if target in seen:
            raise FormatError(path, f"columns {seen[target]!r} and {name!r} are both "
                              f"{target!r}", line=header_line, channel=name)
        seen[target] = name
        cols[target] = values
        info[name] = {"column": target, "unit": unit}
    order = [c for c in ORDER.get(kind, ()) if c in cols] + [c for c in cols
                                                               if c not in ORDER.get(kind, ())]
    out = pd.DataFrame({c: cols[c] for c in order}, index=pd.RangeIndex(len(df)))
    return out, info


def canonical_meta(raw: dict, kind: str, path: str, lines=None) -> tuple[dict, dict]:
    """Canonical metadata keys, values in canonical units; ``{original: canonical}``."""
    spec = KIND_META.get(kind, {})
    strict = {q for q in spec.values() if q}
    lines = lines or {}
    out, keymap = {}, {}
    for key, value in raw.items():
        k = str(key).strip().lower()
        where = f"metadata {key!r}"
        if k in spec and spec[k] is None:
            q = u = None
        elif k in spec:
            q = QUANTITIES[spec[k]]
            u = None
        else:
            try:
                q, u = parse_meta_key(k, value, strict, where=where)
            except UnitError as exc:
                raise UnitFormatError(path, str(exc), line=lines.get(key)) from None
        if q is None:
            target, v = k, value
            if k in INTEGER_META and value is not None:
                if isinstance(value, float) and value.is_integer():
                    v = int(value)
                elif isinstance(value, bool) or not isinstance(v, int):
                    raise FormatError(path, f"{where} must be an integer count, got {value!r}",
                                      line=lines.get(key))
        else:
            target = canonical_meta_key(q, kind)
            num = as_number(value)
            if value is None:  # an empty field: unknown, kept as None
                v = None
            elif num is None:
                raise FormatError(path, f"{where} must be a number ({q.description}), "
                                  f"got {value!r}", line=lines.get(key))
            else:
                v = num if u is None or u.symbol == q.unit else float(
                    convert(num, u.symbol, q.unit, q.dimension))
        if target in out:
            raise FormatError(path, f"metadata {keymap_inv(keymap, target)!r} and {key!r} "
                              f"both give {target!r}", line=lines.get(key))
        out[target] = v
        keymap[str(key)] = target
    return out, keymap


def keymap_inv(keymap, target):
    return next((k for k, t in keymap.items() if t == target), target)


def _check_rate(df, meta, path):
    fs = meta.get("sample_rate_hz")
    t = df["time_s"].to_numpy(dtype=float)
    t = t[np.isfinite(t)]
    if len(t) < 3:
        return
    dt = np.median(np.diff(t))
    if fs is None:
        return
    if not (fs > 0 and np.isfinite(fs)):
        raise FormatError(path, f"metadata sample_rate_hz must be positive, got {fs}")
    if dt <= 0:
        return  # a broken time base is a QC error, reported there with the numbers
    fs_t = 1.0 / dt
    if abs(fs_t - fs) / fs > RATE_TOLERANCE:
        raise FormatError(path, f"inconsistent metadata: sample_rate_hz = {fs:g} Hz but the "
                          f"time column steps by {dt:.6g} s (median), i.e. {fs_t:.6g} Hz",
                          channel="time_s")


def build_record(kind, df, meta_raw, path, fmt, raw: bytes, *, line_of=None, meta_lines=None,
                 header_line=None, extra_provenance=None, meta_defaults=None, qc=True,
                 required=None):
    """Typed record of ``kind`` from a raw table and raw metadata (see module doc).

    ``meta_defaults`` are canonical values the format itself carries (an LVM
    ``Delta_X``); they fill keys the metadata does not give and are listed in
    ``provenance["from_format"]``. ``required`` replaces the kind's required columns
    (a depth-indexed drill-off log: `DRILLOFF_REQUIRED_DEPTH_INDEXED`).
    """
    meta, keymap = canonical_meta(meta_raw, kind, path, meta_lines)
    from_format = []
    for k, v in (meta_defaults or {}).items():
        if k not in meta:
            meta[k] = v
            from_format.append(k)
    if len(df) == 0:
        raise FormatError(path, "no data rows", line=None if header_line is None
                          else header_line + 1)
    frame, colinfo = canonical_frame(df, kind, path, line_of, header_line)
    missing = [c for c in (REQUIRED.get(kind, ()) if required is None else required)
               if c not in frame.columns]
    if missing:
        raise FormatError(path, f"missing required column(s) {', '.join(missing)} (found: "
                          f"{', '.join(map(str, df.columns))}); any unit of the right "
                          f"dimension is accepted, e.g. {missing[0]}", line=header_line)
    if kind == "actuator":
        _check_rate(frame, meta, path)
    prov = {"sha256": sha256_hex(raw), "format": fmt, "loader": LOADER_VERSION,
            "original_columns": list(colinfo),
            "original_units": {k: v["unit"] for k, v in colinfo.items()},
            "column_map": {k: v["column"] for k, v in colinfo.items()},
            "meta_map": keymap, "bytes": len(raw)}
    if from_format:
        prov["from_format"] = from_format
    prov.update(extra_provenance or {})
    rec = RECORD_TYPES[kind](data=frame, meta=meta, source=str(path), provenance=prov)
    if qc:
        from ..qc import check
        rec.qc.extend(check(rec))
    return rec


def text_of(raw: bytes, path: str) -> str:
    """Decode a text file; binary content is a FormatError."""
    if not raw.strip():
        raise FormatError(path, "empty file")
    if b"\x00" in raw[:65536]:
        raise FormatError(path, "binary data (NUL bytes), not a text file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        # Windows lab PCs write cp1252 ("°C", "µm"); bytes it does not define are
        # binary, not text
        try:
            text = raw.decode("cp1252")
        except UnicodeDecodeError as exc:
            line = raw[:exc.start].count(b"\n") + 1
            raise FormatError(path, f"neither UTF-8 nor cp1252 text (byte {exc.start}): "
                              f"binary data or an unknown encoding", line=line) from None
    bad = sum(1 for ch in text[:4096] if ord(ch) < 32 and ch not in "\t\r\n\f")
    if bad > 8:
        raise FormatError(path, "binary data (control characters), not a text file")
    return text


