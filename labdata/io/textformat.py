"""The lab's text format, shared by every kind: ``# key: value`` lines, a header, the data.

::

    # element: spring
    # preload_kn: 15
    time_s,displacement_mm,force_kN
    0.0,0.01,15.2
    ...

Metadata lines start with ``#``; the key is everything before the first ``:`` (lower
case, unit in the key), the value is typed by `labdata.io.metavalues`. A ``#`` line
without ``:`` is a comment (kept in ``provenance["comments"]``). Then one header row
and the data. Missing values are empty fields and read as NaN; they are never dropped.

What real lab PCs write is read too (`read_table`, sniffed from the header):

- separators ``,`` (the lab's own), ``;`` (European Excel exports), tab, or runs of
  blanks (MATLAB ``save -ascii``, Fortran-style columns);
- a comma decimal mark (``0,25``) in files not separated by commas;
- a UTF-8 byte-order mark, CRLF line ends, cp1252 text (``°C``, ``µm``).

A file without a header row (numbers on the first line) needs a column map: a format
profile (`labdata.io.profile`). The data are parsed by pandas' C reader; Python only
walks the metadata lines.
"""
from __future__ import annotations

import io
import re
from dataclasses import dataclass

import pandas as pd

from ..errors import FormatError, InputError
from .assemble import EXACT_FLOATS, build_record, read_source, text_of
from .metavalues import format_value
from .naming import check_units_map, output_column, output_meta_key

__all__ = ["parse_text", "read_text", "write_text", "sniff_text_kind", "read_table",
           "TextTable", "sniff_delimiter", "sniff_decimal", "parse_header", "DELIMITERS"]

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


# Delimiters a profile (or the sniffer) may name; "whitespace" is any run of blanks/tabs.
DELIMITERS = {",": ",", ";": ";", "\t": "\t", "tab": "\t", "whitespace": "whitespace",
              " ": "whitespace"}
DELIMITER_FORMATS = {",": "csv", ";": "ssv", "\t": "tsv", "whitespace": "wsv"}
_COMMA_NUM = re.compile(r"[+-]?\d*,\d+(?:[eE][+-]?\d+)?\Z")
_DOT_NUM = re.compile(r"(?:\d|\A[+-]?)\.\d")
_NUMBER = re.compile(r"[+-]?(?:\d+[.,]?\d*|[.,]\d+)(?:[eE][+-]?\d+)?\Z|[+-]?(?:nan|inf)\Z",
                     re.IGNORECASE)


def sniff_delimiter(line: str, header: bool = True) -> str:
    """Delimiter of a header row (or, ``header=False``, of a first data row).

    Header: ``,`` if present, else ``;``, else tab, else whitespace when the row has
    several blank-separated names. Data: ``;``, else tab, else ``,`` unless every
    blank-separated field is a comma-decimal number (``1,5  2,25``: whitespace).
    """
    if header:
        for sep in (",", ";", "\t"):
            if sep in line:
                return sep
        return "whitespace" if len(line.split()) > 1 else ","
    for sep in (";", "\t"):
        if sep in line:
            return sep
    fields = line.split()
    if "," in line:
        if len(fields) > 1 and all(_COMMA_NUM.match(f) for f in fields):
            return "whitespace"
        return ","
    return "whitespace" if len(fields) > 1 else ","


def sniff_decimal(lines, sep: str) -> str:
    """``","`` when the data write decimals with a comma (and never with a point);
    always ``"."`` for comma-separated files. See `decimal_marks`."""
    comma, dot = decimal_marks(lines, sep)
    return "," if comma and not dot else "."


def decimal_marks(lines, sep: str):
    """First ``(index, cell)`` written with a decimal comma and with a decimal point
    among ``lines`` (None where there is none); commas never count for ``sep=","``."""
    comma = dot = None
    for i, line in enumerate(lines):
        for f in (line.split() if sep == "whitespace" else line.split(sep)):
            f = f.strip()
            if comma is None and sep != "," and _COMMA_NUM.match(f):
                comma = (i, f)
            if dot is None and _DOT_NUM.search(f):
                dot = (i, f)
        if comma is not None and dot is not None:
            break
    return comma, dot


def _split_fields(line: str, sep: str) -> list[str]:
    return line.split() if sep == "whitespace" else [h.strip() for h in line.split(sep)]


def parse_header(head: str, sep: str, path: str, line: int,
                 numeric_names_ok: bool = False) -> list[str]:
    """Column names of header row ``head``; empty, duplicate or (unless
    ``numeric_names_ok``: a profile says there is a header) numeric-only names, the mark
    of a headerless file, are a FormatError."""
    names = _split_fields(head, sep)
    if any(not h for h in names):
        raise FormatError(path, f"empty column name in the header ({head!r})", line=line)
    if not numeric_names_ok and all(_NUMBER.match(h) for h in names):
        raise FormatError(path, f"the first row after the metadata holds numbers, not "
                          f"column names ({head.strip()[:60]!r}): a headerless file; say "
                          f"what its columns hold in a format profile "
                          f"(bitrock-format.toml in its folder or --format FILE; see "
                          f"labdata.io.profile)", line=line)
    dup = sorted({h for h in names if names.count(h) > 1})
    if dup:
        raise FormatError(path, f"duplicate column name(s) {', '.join(dup)}", line=line,
                          channel=dup[0])
    return names


@dataclass
class TextTable:
    """A text file split into metadata and a raw table (columns as named in the file).

    ``names`` are the header's names (None for a headerless file, whose columns are
    numbered 0, 1, ...); ``header_line`` is the 1-based line of the header (of the
    line before the first data row for a headerless file); ``line_of(i)`` gives the
    file line of data row ``i``.
    """

    meta: dict
    meta_lines: dict
    comments: list
    names: list | None
    df: pd.DataFrame
    sep: str
    decimal: str
    header_line: int
    line_of: object
    skipped: int = 0
    trailing_separator: bool = False

    @property
    def format(self) -> str:
        return DELIMITER_FORMATS[self.sep]

    def provenance(self) -> dict:
        out = {}
        if self.comments:
            out["comments"] = self.comments
        if self.sep != ",":
            out["delimiter"] = "tab" if self.sep == "\t" else self.sep
        if self.decimal != ".":
            out["decimal"] = self.decimal
        if self.skipped:
            out["skipped_lines"] = self.skipped
        if self.trailing_separator:
            out["trailing_separator"] = True
        return out


def _drop_lines(text: str, n: int, path: str) -> str:
    pos = 0
    for i in range(n):
        nl = text.find("\n", pos)
        if nl < 0:
            raise FormatError(path, f"skip_rows = {n} but the file has only {i + 1} line(s)")
        pos = nl + 1
    return text[pos:]


def read_table(text: str, path: str, *, delimiter=None, decimal=None, header=True,
               skip_rows=0, skip_after_header=0, numeric_names_ok=False) -> TextTable:
    """Split decoded text into `TextTable` (metadata lines, header, data).

    Parameters
    ----------
    delimiter : {",", ";", "\\t", "tab", "whitespace"}, optional
        Field separator; sniffed from the header (or first data row) when None.
    decimal : {".", ","}, optional
        Decimal mark; sniffed from the data when None (``,`` only for files not
        separated by commas).
    header : bool or None
        False for a headerless file (columns numbered from 0); None: sniffed, a first
        row of numbers is data.
    skip_rows : int
        Lines ignored at the top of the file (a vendor preamble), before any
        ``# key: value`` metadata lines.
    skip_after_header : int
        Lines between the header and the data (a units row).
    numeric_names_ok : bool
        Accept a header of numbers (channel numbers) instead of refusing it as the
        first data row of a headerless file.
    """
    text = _drop_lines(text, skip_rows, path) if skip_rows else text
    meta, meta_lines, comments, first, body = _split(text, path)
    meta_lines = {k: v + skip_rows for k, v in meta_lines.items()}
    if first is None:
        raise FormatError(path, "no header row: the file holds only metadata lines" if header
                          else "no data rows: the file holds only metadata lines",
                          line=(len(meta_lines) or None) if not skip_rows else None)
    first += skip_rows
    lines = body.split("\n")
    head = lines[0].rstrip("\r")
    if header is None:  # a first row of numbers is data
        fields = _split_fields(head, DELIMITERS[delimiter] if delimiter is not None
                               else sniff_delimiter(head, header=False))
        header = not (fields and all(_NUMBER.match(f) for f in fields))
    sep = DELIMITERS[delimiter] if delimiter is not None else sniff_delimiter(head, header)
    names = None
    if header:
        names = parse_header(head, sep, path, first, numeric_names_ok)
    n_before = (1 + skip_after_header) if header else 0
    if decimal is None:
        sample = lines[n_before:n_before + 200]
        comma, dot = decimal_marks(sample, sep)
        if comma and dot:
            raise FormatError(path, f"decimal marks: {comma[1]!r} on line "
                              f"{first + n_before + comma[0]} but {dot[1]!r} on line "
                              f"{first + n_before + dot[0]}; one file, one decimal mark (a "
                              f"format profile can say decimal = ',' or '.')")
        decimal = "," if comma else "."
    if sep == "," and decimal == ",":
        raise FormatError(path, "decimal mark ',' needs a delimiter other than ','")
    header_line = first if header else first - 1
    trailing = header and sep != "whitespace" and _trailing_separator(lines[n_before:], sep,
                                                                      len(names))
    if trailing:  # every data row ends with one empty field more than the header names
        lines = lines[:n_before] + [_drop_trailing(ln, sep) for ln in lines[n_before:]]
        body = "\n".join(lines)
    if sep == "whitespace" and decimal == ",":
        # pandas < 2.2 splits fields at a decimal comma under sep=r"\s+"; the file holds
        # one decimal mark (checked above), so the commas are decimal marks: make them '.'
        body, parse_decimal = body.replace(",", "."), "."
    else:
        parse_decimal = decimal
    try:
        df = pd.read_csv(io.StringIO(body), sep=r"\s+" if sep == "whitespace" else sep,
                         engine="c", header=0 if header else None, decimal=parse_decimal,
                         **EXACT_FLOATS,
                         skiprows=list(range(1, 1 + skip_after_header)) if header else None,
                         na_values=NA_VALUES, keep_default_na=False, skipinitialspace=True,
                         dtype=None, low_memory=False)
    except pd.errors.ParserError as exc:
        m = _PANDAS_LINE.search(str(exc))
        line = first + int(m.group(1)) - 1 if m else None
        raise FormatError(path, f"wrong number of fields: {exc}".replace("\n", " "),
                          line=line) from None
    except (pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise FormatError(path, f"unreadable table: {exc}", line=first) from None
    if names is not None and df.shape[1] != len(names):
        # the table parser split the header differently (a lone carriage return or a
        # quote inside the header row): refuse rather than mislabel the columns
        raise FormatError(path, f"the header row has {len(names)} fields but the table "
                          f"parser read {df.shape[1]} (a stray carriage return or quote "
                          f"in {head!r}?)", line=first)
    if names is not None and _first_row_longer(lines[n_before:], sep, len(names)):
        # pandas takes a first data row longer than the header as an index: refuse
        raise FormatError(path, f"a data row has more fields than the {len(names)} "
                          f"column name(s) of the header: the extra values would be lost",
                          line=first + 1 + skip_after_header)
    if header:
        df.columns = names
    ncols = df.shape[1]
    if sep == "whitespace":
        _check_short_rows_ws(df, lines[n_before:], ncols, path, first + n_before)
    else:
        check_body = body if header and not skip_after_header else "\n".join(
            [""] + lines[n_before:])
        _check_short_rows(check_body, sep, ncols, len(df), path, first + n_before - 1,
                          header_fields=None if check_body is body else 1)

    def line_of(i):
        lineno, row = first + n_before - 1, -1
        for ln in lines[n_before:]:
            lineno += 1
            if ln.strip():
                row += 1
                if row == i:
                    return lineno
        return None

    return TextTable(meta, meta_lines, comments, names, df, sep, decimal, header_line,
                     line_of, skip_rows, bool(trailing))


def _trailing_separator(lines, sep, n) -> bool:
    """True when every non-blank data line ends with a separator that makes one empty
    field more than the ``n`` header names (exports that end each row with a tab)."""
    seen = False
    for ln in lines:
        s = ln.rstrip("\r")
        if not s.strip():
            continue
        if not s.endswith(sep) or s.count(sep) != n:
            return False
        seen = True
    return seen


def _drop_trailing(line, sep):
    cr = line.endswith("\r")
    s = line[:-1] if cr else line
    if s.endswith(sep):
        s = s[:-1]
    return s + ("\r" if cr else "")


def _first_row_longer(lines, sep, n) -> bool:
    """True when the first non-blank data line has more than ``n`` fields."""
    import csv
    for ln in lines:
        if ln.strip():
            ln = ln.rstrip("\r")
            k = len(ln.split()) if sep == "whitespace" else len(next(csv.reader(
                [ln], delimiter=sep, skipinitialspace=True)))
            return k > n
    return False


def _check_short_rows_ws(df, lines, ncols, path, first_line):
    """Whitespace-separated rows cannot have empty fields: a NaN that no ``nan`` cell
    explains is a short row."""
    if not df.isna().to_numpy().any():
        return
    lineno = first_line - 1
    for ln in lines:
        lineno += 1
        k = len(ln.split())
        if k and k < ncols:
            raise FormatError(path, f"row has {k} field(s), the first row has {ncols}: "
                              f"truncated file or missing value (whitespace-separated files "
                              f"cannot leave a field empty)", line=lineno)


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
        missing required columns, unknown units, inconsistent metadata, a headerless
        file (which needs a format profile, `labdata.io.profile`).
    """
    raw, path = read_source(source)
    text = text_of(raw, path)
    tab = read_table(text, path)
    if kind is None:
        kind = sniff_text_kind(tab.names, tab.meta, path)
    return build_record(kind, tab.df, tab.meta, path, tab.format, raw,
                        line_of=tab.line_of, meta_lines=tab.meta_lines,
                        header_line=tab.header_line,
                        extra_provenance=tab.provenance() or None, qc=qc)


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


