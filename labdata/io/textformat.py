"""The lab's text format, shared by every kind: ``# key: value`` lines, a header, CSV data.

::

    # element: spring
    # preload_kn: 15
    time_s,displacement_mm,force_kN
    0.0,0.01,15.2
    ...

Metadata lines start with ``#``; the key is everything before the first ``:`` (lower
case, unit in the key), the value is typed by `labdata.io.metavalues`. A ``#`` line
without ``:`` is a comment (kept in ``provenance["comments"]``). Then one header row
and comma-separated data with ``.`` as decimal mark (a tab-separated header switches to
tab). Missing values are empty fields and read as NaN; they are never dropped.
The data are parsed by pandas' C reader; Python only walks the metadata lines.
"""
from __future__ import annotations

import io
import re

import pandas as pd

from ..errors import FormatError, InputError
from .assemble import build_record, read_source, text_of
from .metavalues import format_value
from .naming import check_units_map, output_column, output_meta_key

__all__ = ["parse_text", "read_text", "write_text", "sniff_text_kind"]

NA_VALUES = ["", "nan", "NaN", "NAN"]
_PANDAS_LINE = re.compile(r"line (\d+)")
_KEY_OK = re.compile(r"[^:\r\n#]+\Z")


def _split(text: str, path: str):
    """Metadata dict, their line numbers, comments, header line number, body text."""
    meta, lines, comments = {}, {}, []
    pos, lineno, n = 0, 0, len(text)
    while pos < n:
        end = text.find("\n", pos)
        end = n if end < 0 else end
        line = text[pos:end].rstrip("\r")
        lineno += 1
        stripped = line.strip()
        if stripped.startswith("#"):
            body = stripped[1:]
            key, colon, value = body.partition(":")
            if colon and key.strip():
                k = key.strip()
                if k in meta:
                    raise FormatError(path, f"metadata key {k!r} given twice (first on line "
                                      f"{lines[k]})", line=lineno)
                from .metavalues import parse_value
                meta[k] = parse_value(value)
                lines[k] = lineno
            else:
                comments.append(body.strip())
        elif stripped:
            return meta, lines, comments, lineno, text[pos:]
        pos = end + 1
    return meta, lines, comments, None, ""


def parse_text(source, kind: str | None = None, qc: bool = True):
    """Parse a text file into a record of ``kind`` (detected from the header when None).

    Parameters
    ----------
    source : str, path, bytes or file
        The file.
    kind : {"actuator", "drilloff", "sieve"}, optional
        Record kind; detected from the columns and metadata when omitted.

    Raises
    ------
    FormatError
        Empty, binary or truncated file, short or long rows, non-numeric cells,
        missing required columns, unknown units, inconsistent metadata.
    """
    raw, path = read_source(source)
    text = text_of(raw, path)
    meta, meta_lines, comments, header_line, body = _split(text, path)
    if header_line is None:
        raise FormatError(path, "no header row: the file holds only metadata lines",
                          line=len(meta_lines) or None)
    header = body.split("\n", 1)[0].rstrip("\r")
    sep = "\t" if "," not in header and "\t" in header else ","
    names = [h.strip() for h in header.split(sep)]
    if any(not h for h in names):
        raise FormatError(path, f"empty column name in the header ({header!r})",
                          line=header_line)
    dup = sorted({h for h in names if names.count(h) > 1})
    if dup:
        raise FormatError(path, f"duplicate column name(s) {', '.join(dup)}", line=header_line,
                          channel=dup[0])
    if kind is None:
        kind = sniff_text_kind(names, meta, path)
    try:
        df = pd.read_csv(io.StringIO(body), sep=sep, engine="c", na_values=NA_VALUES,
                         keep_default_na=False, skipinitialspace=True, dtype=None,
                         low_memory=False)
    except pd.errors.ParserError as exc:
        m = _PANDAS_LINE.search(str(exc))
        line = header_line + int(m.group(1)) - 1 if m else None
        raise FormatError(path, f"wrong number of fields: {exc}".replace("\n", " "),
                          line=line) from None
    except (pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise FormatError(path, f"unreadable table: {exc}", line=header_line) from None
    if len(df.columns) != len(names):
        # the table parser split the header differently (a lone carriage return or a
        # quote inside the header row): refuse rather than mislabel the columns
        raise FormatError(path, f"the header row has {len(names)} fields but the table "
                          f"parser read {len(df.columns)} (a stray carriage return or quote "
                          f"in {header!r}?)", line=header_line)
    df.columns = names
    _check_short_rows(body, sep, len(names), len(df), path, header_line)

    def line_of(i):
        return _line_of_row(body, i, header_line)

    return build_record(kind, df, meta, path, "csv" if sep == "," else "tsv", raw,
                        line_of=line_of, meta_lines=meta_lines, header_line=header_line,
                        extra_provenance={"comments": comments} if comments else None, qc=qc)


read_text = parse_text


def _check_short_rows(body, sep, ncols, nrows, path, header_line, header_fields=None):
    """A row with fewer fields than the header (a truncated file) is an error.

    Counting separators is a fast test; the slow scan only runs to name the line.
    ``header_fields`` is the header's field count when it differs from ``ncols``
    (an LVM ``Comment`` column that data rows leave out).
    """
    if ncols < 2 or nrows == 0:
        return
    hf = ncols if header_fields is None else header_fields
    if body.count(sep) >= hf - 1 + nrows * (ncols - 1):
        return
    lineno = header_line
    for line in body.split("\n")[1:]:
        lineno += 1
        s = line.rstrip("\r")
        if not s.strip():
            continue
        k = s.count(sep) + 1
        if k < ncols:
            raise FormatError(path, f"row has {k} field(s), the header has {ncols}: "
                              f"truncated file or missing separator", line=lineno)


def _line_of_row(body, i, header_line):
    lineno, row = header_line, -1
    for line in body.split("\n")[1:]:
        lineno += 1
        if line.strip():
            row += 1
            if row == i:
                return lineno
    return None


def sniff_text_kind(names, meta, path) -> str:
    """Record kind from header names (and metadata keys as a tie-break)."""
    from .naming import parse_name
    qs = set()
    for n in names:
        q, _ = parse_name(n.strip())
        if q is not None:
            qs.add(q.name)
    if {"aperture", "retained"} & qs:
        return "sieve"
    if {"displacement", "force"} & qs:
        return "actuator"
    if {"depth", "wob"} & qs:
        return "drilloff"
    keys = {str(k).lower() for k in meta}
    if keys & {"element", "rings", "amplitude_mm", "preload_kn"}:
        return "actuator"
    if keys & {"bit_diameter_mm", "cutters", "rated_rpm"}:
        return "drilloff"
    if keys & {"dry_mass_g", "sample"}:
        return "sieve"
    raise FormatError(path, f"cannot tell the record kind from the columns "
                      f"{', '.join(names)}: expected time_s/displacement_mm/force_kN "
                      f"(actuator), time_s/depth_mm/wob_kN (drill-off) or "
                      f"aperture_um/retained_g (sieve)")


def out_meta(meta: dict, units_map) -> list[tuple[str, object]]:
    """Metadata as written with ``units`` (keys renamed, values converted)."""
    from ..units import convert
    out = []
    for key, value in meta.items():
        k = str(key)
        if not _KEY_OK.match(k) or k != k.strip():
            raise InputError(f"metadata key {k!r} cannot be written: keys may not contain "
                             f"':', '#', line breaks or surrounding blanks")
        new, fu, tu = output_meta_key(k, units_map)
        if fu is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = float(convert(float(value), fu.symbol, tu.symbol, tu.dimension))
        out.append((new, value))
    return out


def out_frame(df: pd.DataFrame, units_map) -> pd.DataFrame:
    """Data as written with ``units`` (columns renamed, values converted)."""
    from ..units import convert
    cols = {}
    for c in df.columns:
        new, fu, tu = output_column(str(c), units_map)
        cols[new] = df[c] if fu is None else convert(df[c].to_numpy(float), fu.symbol,
                                                       tu.symbol, tu.dimension)
    return pd.DataFrame(cols, index=df.index)


def write_text(record, path, units=None, sep=","):
    """Write ``record`` in the lab's text format.

    Parameters
    ----------
    record : ActuatorRecord, DrillOffLog or SieveResult
        The record; its canonical columns and metadata are written.
    path : str or path
        Output file (``.csv`` or ``.txt``).
    units : dict, optional
        Quantity -> unit to write in, e.g. ``{"wob": "kg", "depth": "mm"}``.
    """
    umap = check_units_map(units)
    meta = out_meta(record.meta, umap)
    df = out_frame(record.data, umap)
    with open(path, "w", newline="", encoding="utf-8") as f:
        for k, v in meta:
            f.write(f"# {k}: {format_value(v)}\n")
        df.to_csv(f, index=False, sep=sep, na_rep="", lineterminator="\n")
    return path


