"""LabVIEW Measurement (``.lvm``) files: the actuator rig's text export.

An LVM file is a file header (``LabVIEW Measurement``, ``Writer_Version``,
``Separator``, ``Decimal_Separator``, ``X_Columns`` ... up to ``***End_of_Header***``)
followed by one or more segments, each a channel header (``Channels``, ``Samples``,
``Y_Unit_Label``, ``X_Dimension``, ``X0``, ``Delta_X`` ... up to ``***End_of_Header***``),
a row of column names (``X_Value``, the channel names, ``Comment``) and the data.

Reading: columns named ``<quantity>_<unit>`` are used as named; a plain channel name
(``Force``) takes its unit from ``Y_Unit_Label`` (``force_kN``). Time is the
``X_Value`` column or, when the file has no X column, ``X0 + i * Delta_X`` per
segment; with ``Time_Pref Absolute`` it is shifted to start at 0 and the absolute
start (LabVIEW seconds since 1904) kept as ``lvm_x0_s``. Segments are concatenated.
``Decimal_Separator ,`` is honoured. bitrock metadata travel in the header's
``Description`` as ``bitrock-meta`` followed by a JSON object; any other
description is kept as ``description``. ``sample_rate_hz`` defaults to
``1 / Delta_X``.
"""
from __future__ import annotations

import datetime as _dt
import io
import json
import re
import warnings

import numpy as np
import pandas as pd

from ..errors import FormatError, InputError
from ..jsonio import to_jsonable
from .assemble import EXACT_FLOATS, build_record, read_source, text_of
from .naming import channel_quantity, check_units_map, parse_name
from .textformat import _check_short_rows, out_frame

__all__ = ["read_lvm", "write_lvm", "is_lvm", "META_TAG"]

MAGIC = "LabVIEW Measurement"
END = "***End_of_Header***"
META_TAG = "bitrock-meta"
_END_RE = re.compile(r"^\*\*\*End_of_Header\*\*\*.*$", re.M)
_SEPARATORS = {"tab": "\t", "comma": ","}
_LV_EPOCH_OFFSET = 2082844800.0  # seconds from 1904-01-01 to 1970-01-01


def is_lvm(raw: bytes) -> bool:
    return raw.lstrip()[:len(MAGIC)].decode("latin-1") == MAGIC


def _tags(block: str) -> dict[str, list[str]]:
    out = {}
    for line in block.splitlines():
        parts = line.rstrip("\r").split("\t")
        if parts and parts[0].strip():
            vals = [p for p in parts[1:]]
            while vals and vals[-1] == "":
                vals.pop()
            out.setdefault(parts[0].strip(), vals)
    return out


def _num(text, dec, path, what):
    try:
        return float(text.strip().replace(dec, ".") if dec != "." else text)
    except ValueError:
        raise FormatError(path, f"{what}: {text!r} is not a number") from None


def read_lvm(source, qc: bool = True):
    """Read an actuator record from a LabVIEW LVM file (see module doc).

    Raises
    ------
    FormatError
        Not an LVM file, missing header end, malformed segments, short rows,
        non-numeric cells, missing channels, unknown units.
    """
    raw, path = read_source(source)
    text = text_of(raw, path)
    if not text.lstrip().startswith(MAGIC):
        raise FormatError(path, f"not an LVM file (first line is not {MAGIC!r})", line=1)
    ends = list(_END_RE.finditer(text))
    if len(ends) < 1:
        raise FormatError(path, f"no {END!r}: truncated LVM header")
    fh = _tags(text[:ends[0].start()])
    sep_name = (fh.get("Separator", ["Tab"]) or ["Tab"])[0].strip()
    sep = _SEPARATORS.get(sep_name.lower())
    if sep is None:
        raise FormatError(path, f"unknown LVM Separator {sep_name!r} (Tab or Comma)")
    dec = (fh.get("Decimal_Separator", ["."]) or ["."])[0].strip() or "."
    if dec not in (".", ","):
        raise FormatError(path, f"unknown LVM Decimal_Separator {dec!r}")
    if dec == sep:
        raise FormatError(path, "LVM Separator and Decimal_Separator are the same")
    x_cols = (fh.get("X_Columns", ["One"]) or ["One"])[0].strip().lower()
    absolute = (fh.get("Time_Pref", ["Relative"]) or ["Relative"])[0].strip().lower() \
        == "absolute"
    meta = _meta_from_description(fh, path)
    if len(ends) < 2:
        raise FormatError(path, "LVM file has a file header but no channel header "
                          "(truncated?)")
    frames, x0s, dxs, starts = [], [], [], []
    for k, m in enumerate(ends[1:], start=1):
        head_start = ends[k - 1].end()
        if k > 1:
            head_start = text.rfind("\nChannels", ends[k - 1].end(), m.start())
            if head_start < 0:
                raise FormatError(path, f"segment {k}: no 'Channels' line in its header",
                                  line=text.count("\n", 0, m.start()) + 1)
        ch = _tags(text[head_start:m.start()])
        data_end = len(text)
        if k + 1 < len(ends):
            data_end = text.rfind("\nChannels", m.end(), ends[k + 1].start())
            if data_end < 0:
                raise FormatError(path, f"segment {k + 1}: no 'Channels' line in its header")
        body = text[m.end():data_end].lstrip("\r\n")
        first_line = text.count("\n", 0, m.end()) + 2
        skipped = len(text[m.end():data_end]) - len(body)
        first_line += text[m.end():m.end() + skipped].count("\n") - 1
        df, _, has_names = _segment(body, ch, sep, dec, path, first_line, x_cols)
        starts.append((first_line + (1 if has_names else 0), len(df)))
        declared = [int(_num(v, dec, path, f"segment {k} Samples")) for v in
                    ch.get("Samples", []) if v.strip()]
        if declared and len(df) < max(declared):
            raise FormatError(path, f"segment {k}: the header declares {max(declared)} "
                              f"samples, the data has {len(df)} rows (truncated file?)",
                              line=first_line)
        if frames and list(df.columns) != list(frames[0].columns):
            raise FormatError(path, f"segment {k} has columns {list(df.columns)}, segment 1 "
                              f"has {list(frames[0].columns)}", line=first_line)
        x0 = [_num(v, dec, path, f"segment {k} X0") for v in ch.get("X0", []) if v.strip()]
        dx = [_num(v, dec, path, f"segment {k} Delta_X") for v in ch.get("Delta_X", [])
              if v.strip()]
        if dx and not (np.isfinite(dx[0]) and dx[0] > 0):
            raise FormatError(path, f"segment {k}: Delta_X = {dx[0]} s is not a positive "
                              f"sample interval", channel="Delta_X")
        x0s.append(x0[0] if x0 else 0.0)
        dxs.append(dx[0] if dx else None)
        frames.append(df)
    df = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    if "time_s" not in df.columns:
        if any(d is None for d in dxs):
            raise FormatError(path, "no X_Value column and no Delta_X: time is unknown")
        t = np.concatenate([x0 + np.arange(len(f)) * d for f, x0, d in zip(frames, x0s, dxs)])
        df.insert(0, "time_s", t)
    defaults = {}
    if dxs and dxs[0]:
        defaults["sample_rate_hz"] = 1.0 / dxs[0]
    if absolute and len(df):
        t0 = float(df["time_s"].iloc[0])
        df["time_s"] = df["time_s"] - t0
        defaults["lvm_x0_s"] = t0
    prov = {"lvm_header": {k: "\t".join(v) for k, v in fh.items() if k != "Description"},
            "lvm_segments": len(frames)}

    def line_of(i):
        # rows are data lines of consecutive segments (blank lines skipped by pandas)
        for first, n in starts:
            if i < n:
                return first + i
            i -= n
        return None
    return build_record("actuator", df, meta, path, "lvm", raw, meta_defaults=defaults,
                        extra_provenance=prov, line_of=line_of, qc=qc)


def _meta_from_description(fh, path):
    desc = "\t".join(fh.get("Description", [])).strip()
    if desc.startswith('"') and desc.endswith('"') and len(desc) >= 2:
        desc = desc[1:-1]
    if not desc:
        return {}
    if desc.startswith(META_TAG):
        try:
            meta = json.loads(desc[len(META_TAG):])
        except ValueError as exc:
            raise FormatError(path, f"Description: {META_TAG} is not valid JSON ({exc})",
                              channel="Description") from None
        if not isinstance(meta, dict):
            raise FormatError(path, f"Description: {META_TAG} must be a JSON object")
        return meta
    return {"description": desc}


def _segment(body, ch, sep, dec, path, first_line, x_cols):
    first = body.split("\n", 1)[0].rstrip("\r")
    tokens = first.split(sep)
    has_names = bool(tokens) and not _is_number(tokens[0], dec)
    if not body.strip():
        raise FormatError(path, "segment has no data rows", line=first_line)
    unit_labels = [u.strip() for u in ch.get("Y_Unit_Label", [])]
    if has_names:
        names = [t.strip() for t in tokens]
        data = body
    else:
        n = len(tokens)
        names = (["X_Value"] if x_cols != "no" else []) + [f"Untitled {i}" for i in range(n)]
        names = names[:n]
        data = body
    nx = 0
    for i, nm in enumerate(names):
        if nm == "X_Value":
            names[i] = "X_Value" if nx == 0 else f"X_Value_{nx}"
            nx += 1
    dup = sorted({nm for nm in names if names.count(nm) > 1})
    if dup:
        raise FormatError(path, f"duplicate channel name(s) {', '.join(dup)}",
                          line=first_line, channel=dup[0])
    if names and names[-1] == "Comment":
        ncols = len(names) - 1
    else:
        ncols = len(names)
    try:
        with warnings.catch_warnings():
            # pandas drops the extra fields of a row longer than the names (a warning):
            # that is lost data, so it is an error here
            warnings.simplefilter("error", pd.errors.ParserWarning)
            df = pd.read_csv(io.StringIO(data), sep=sep, decimal=dec, engine="c",
                             **EXACT_FLOATS,
                             header=0 if has_names else None, names=names, na_values=[""],
                             keep_default_na=False, index_col=False, low_memory=False)
    except pd.errors.ParserWarning:
        raise FormatError(path, f"a row has more fields than the {len(names)} column name(s) "
                          f"{names}; its extra values would be lost", line=first_line) from None
    except (pd.errors.ParserError, ValueError) as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise FormatError(path, f"wrong number of fields: {exc}".replace("\n", " "),
                          line=first_line + int(m.group(1)) - 1 if m else None) from None
    _check_short_rows(data if has_names else "\n" + data, sep, ncols, len(df), path,
                      first_line if has_names else first_line - 1,
                      header_fields=len(names) if has_names else ncols)
    if "Comment" in df.columns and df["Comment"].isna().all():
        df = df.drop(columns="Comment")
    if dec != ".":
        # a column holding a non-number stays text, without the decimal mark applied
        for c in df.columns:
            if not pd.api.types.is_numeric_dtype(df[c].dtype) and c != "Comment":
                df[c] = df[c].str.replace(",", ".", regex=False)
    rename, units = {}, {}
    ych = 0
    for c in df.columns:
        if c == "X_Value":
            rename[c] = "time_s"
            continue
        if c.startswith("X_Value_"):
            continue
        if c == "Comment":
            rename[c] = "comment"
            continue
        unit = unit_labels[ych] if ych < len(unit_labels) else ""
        ych += 1
        q, _ = parse_name(c)
        if q is None and unit:
            rename[c] = f"{channel_quantity(c)}_{unit}"
        units[c] = unit
    df = df.rename(columns=rename)
    extra_x = [c for c in df.columns if c.startswith("X_Value_")]
    if extra_x:
        df = df.drop(columns=extra_x)  # X_Columns Multi: one time base per channel
    return df, units, has_names


def _is_number(tok, dec):
    try:
        float(tok.strip().replace(dec, "."))
        return True
    except ValueError:
        return False


def write_lvm(record, path, units=None, decimal="."):
    """Write an actuator record as a LabVIEW LVM file (one segment, X_Value column).

    Parameters
    ----------
    record : ActuatorRecord
        The record to write; every column must be numeric.
    path : str or path
        Output ``.lvm`` file.
    units : dict, optional
        Quantity -> unit to write in (``{"force": "N"}``).
    decimal : {".", ","}
        Decimal separator written (the header says which).
    """
    umap = check_units_map(units)
    df = out_frame(record.data, umap)
    for c in df.columns:
        if not pd.api.types.is_numeric_dtype(df[c].dtype):
            raise InputError(f"write_lvm: column {c!r} is not numeric; LVM holds numbers only")
    tcol = next((c for c in df.columns if str(c).startswith("time_")), None)
    if tcol is None:
        raise InputError("write_lvm: the record has no time column")
    from ..units import convert
    q, u = parse_name(tcol)
    t = convert(df[tcol].to_numpy(float), u.symbol, "s")
    chans = [c for c in df.columns if c != tcol]
    fs = record.meta.get("sample_rate_hz")
    dt = 1.0 / fs if fs else float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    now = _dt.datetime.now()
    date, clock = now.strftime("%Y/%m/%d"), now.strftime("%H:%M:%S.%f")
    meta_json = json.dumps(to_jsonable(record.meta), sort_keys=True, allow_nan=False)
    ylab = [str(c)[len(parse_name(c)[0].name) + 1:] if parse_name(c)[0] else "" for c in chans]
    n = len(df)

    def row(tag, vals):
        return tag + "\t" + "\t".join(vals) + "\t\n"

    def num(x):
        s = repr(float(x))
        return s.replace(".", ",") if decimal == "," else s
    head = [f"{MAGIC}\t\n", "Writer_Version\t2\n", "Reader_Version\t2\n",
            "Separator\tTab\n", f"Decimal_Separator\t{decimal}\n", "Multi_Headings\tNo\n",
            "X_Columns\tOne\n", "Time_Pref\tRelative\n", "Operator\tbitrock\n",
            f"Description\t{META_TAG} {meta_json}\n", f"Date\t{date}\n", f"Time\t{clock}\n",
            f"{END}\t\n", "\t\n",
            row("Channels", [str(len(chans))]), row("Samples", [str(n)] * len(chans)),
            row("Date", [date] * len(chans)), row("Time", [clock] * len(chans)),
            row("Y_Unit_Label", ylab), row("X_Dimension", ["Time"] * len(chans)),
            row("X0", [num(t[0] if n else 0.0)] * len(chans)),
            row("Delta_X", [num(dt)] * len(chans)), f"{END}\t\n"]
    out = pd.DataFrame({"X_Value": t})
    for c in chans:
        out[c] = df[c].to_numpy()
    with open(path, "w", newline="", encoding="utf-8") as f:
        f.writelines(head)
        f.write("\t".join(["X_Value"] + [str(c) for c in chans] + ["Comment"]) + "\n")
        out.to_csv(f, sep="\t", header=False, index=False, na_rep="", decimal=decimal,
                   lineterminator="\n")
    return path
