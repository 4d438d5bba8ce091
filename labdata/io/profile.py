"""Format profiles: column maps for files that do not name their columns (TOML).

A lab file that has no header row, or names its columns in its own way (``Tout``,
``Kraft [N]``), or keeps its test conditions only in the file name, is read through a
*profile*: a small TOML file that says what each column holds, in which unit, and
where the metadata come from. It is found automatically as ``bitrock-format.toml`` in
the data file's folder or the nearest folder above it, or given to any command that
reads data with ``--format FILE`` (`use_profile`), or passed as ``profile=`` to
`labdata.io.load` and the ``read_*`` functions.

Example (the UTFSM MR-damper tests: headerless t, x, v, F; conditions in the name)::

    version = 1
    description = "MR damper sinusoidal tests, UTFSM"

    [defaults]                      # keys shared by every [[files]] entry below
    kind = "actuator"

    [[files]]
    name = "utfsm"                  # used in messages (else files[1], files[2] ...)
    glob = "*mm*Hz*A.txt"           # which files (fnmatch on the file name; or a list)
    format = "text"                 # text | mat (default: from the suffix)
    delimiter = "whitespace"        # "," ";" "tab" "whitespace" (default: sniffed)
    decimal = "."                   # "." or "," (default: sniffed)
    header = false                  # no header row (default: sniffed: numbers = none)
    skip_rows = 0                   # lines ignored at the top (a vendor preamble)
    skip_after_header = 0           # lines between the header and the data (units row)
    name_pattern = "{amplitude_mm:x}mm{frequency_hz:x}Hz{current_A:x}A.txt"

    [files.columns]                 # index (0-based) or header name -> column
    0 = "time_s"
    1 = "displacement_mm"
    2 = "velocity_mm_s"
    3 = "force_N"                   # any unit of the right dimension; read as force_kN

    [files.meta]                    # fixed metadata
    element = "MR damper"

Top-level keys (`TOP_KEYS`): ``version`` (1), ``description``, ``[defaults]`` (entry
keys merged into every entry), ``[[files]]`` (the entries) and ``ignore`` (a list of
file-name globs for files in the folder that are not records, e.g. a parameter file:
a folder read skips them).

Keys of an entry (`ENTRY_KEYS`):

``columns``
    ``key = "quantity_unit"``: the key is a 0-based column index (digits are always an
    index, also for a header of channel numbers), a header name, or for a MATLAB file a
    variable expression (``Tout``, ``x_F[:,1]``, ``s.data.F``;
    `labdata.io.matlab.resolve`). The value must name a known quantity and a unit of
    its dimension (`labdata.nomenclature.QUANTITIES`); a column outside the
    nomenclature is written ``{column = "coil_current_A", extra = true}`` and kept
    as is. Columns the map leaves out are kept (headerless: as ``column_<i>``).
``name_pattern``
    The file name with ``{key}`` fields: ``{key}`` a number (``2``, ``0.25``),
    ``{key:int}`` an integer, ``{key:text}`` any text, ``{key:C}`` a number whose
    decimal mark is written as the single character ``C`` (``{current_A:x}`` reads
    ``0x25`` as 0.25); ``*`` matches any text. A file name the pattern does not match
    is an error. Keys with a known quantity (``amplitude_mm``, ``preload_lbf``) are
    converted to the canonical key and unit; other keys (``current_A``) are kept as
    typed values with their unit in the (lower-cased) key.
``meta``
    Fixed metadata (canonical keys and units, like the text format's ``# key:``).
``meta_variables``
    MATLAB only: ``key = "expression"`` takes a metadata value from a scalar or text
    variable.
``header``
    ``false``: no header row; ``true``: the first row names the columns, even when the
    names are numbers; absent: a first row of numbers is data.
``kind``, ``format``, ``delimiter``, ``decimal``, ``skip_rows``, ``skip_after_header``,
``glob``, ``name``, ``description``
    As in the example.

Entries are tried in order; the first whose ``glob`` matches the file's name is used
(no ``glob``: every file). Files in formats that name their own channels and units
(LVM, TDMS, LAS, Excel, ODS, waveforms: `SELF_DESCRIBING`) are claimed only by an entry
that gives ``format``. A file no entry matches is read as if there were no profile.
Metadata come from the profile's ``meta``, the name pattern and the file itself; a key
given twice with different values is an error (equal values agree).

The actuator record kind: what the file does not say is derived where the data allow
(``sample_rate_hz`` = 1 / the median step of the time column, listed in
``provenance["derived"]``); a missing ``frequency_hz``, ``amplitude_mm`` or
``preload_kn`` stays unknown (analyses estimate them from the data) and is named in an
``info`` QC flag ``metadata_missing``. Nothing is invented.

Every mistake in a profile is a `labdata.errors.FormatError` naming the profile file,
the entry and the problem: a bad or unknown key, an unknown quantity or unit, a column
out of range, a variable that does not exist, a name pattern that does not match a file.
"""
from __future__ import annotations

import fnmatch
import hashlib
import re
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path, PurePath

import numpy as np

from ..errors import FormatError, UnitError

__all__ = ["PROFILE_NAME", "ENTRY_KEYS", "FormatProfile", "FileEntry", "NamePattern",
           "load_profile", "find_profile", "profile_for", "entry_for", "use_profile",
           "active_profile", "read_with_entry", "finish_record", "ACTUATOR_OPTIONAL_META",
           "ProfileError", "parse_profile", "SELF_DESCRIBING", "ignored_by"]

PROFILE_NAME = "bitrock-format.toml"
TOP_KEYS = ("version", "description", "defaults", "files", "ignore")
ENTRY_KEYS = ("name", "description", "glob", "kind", "format", "delimiter", "decimal",
              "header", "skip_rows", "skip_after_header", "name_pattern", "columns", "meta",
              "meta_variables")
PROFILE_KINDS = ("actuator", "drilloff", "sieve")
FORMATS = ("text", "mat")
MAT_SUFFIXES = (".mat",)
# Formats that name their own channels and units: an entry claims such a file only when
# it says ``format`` explicitly (a glob-less entry must not re-read a folder's LVM files).
SELF_DESCRIBING = (".lvm", ".tdms", ".tdms_index", ".las", ".xlsx", ".xlsm", ".ods", ".json",
                   ".toml", ".mseed", ".miniseed", ".msd", ".sac", ".segy", ".sgy", ".su",
                   ".gse2", ".seg2", ".pridb", ".tradb")
# Actuator metadata an analysis wants but can estimate: unknown, with a QC note.
ACTUATOR_OPTIONAL_META = ("frequency_hz", "amplitude_mm", "preload_kn")


class ProfileError(FormatError):
    """A mistake in a format profile (the path is the profile file)."""


# ----------------------------------------------------------------------------- name pattern

_FIELD = re.compile(r"\{([^{}:]*)(?::([^{}]*))?\}")
_NUM = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"


@dataclass(frozen=True)
class NamePattern:
    """A file-name pattern with typed ``{key}`` fields (see the module doc)."""

    text: str
    regex: re.Pattern
    fields: tuple  # ((key, spec), ...) in group order

    @classmethod
    def compile(cls, text: str) -> NamePattern:
        """Raises ValueError for a malformed pattern (the message says what)."""
        parts, fields, pos = [], [], 0
        for m in _FIELD.finditer(text):
            parts.append(_literal(text[pos:m.start()]))
            key, spec = m.group(1).strip(), m.group(2)
            if not key:
                raise ValueError(f"empty field name at position {m.start()}")
            if any(k == key for k, _ in fields):
                raise ValueError(f"field {{{key}}} appears twice")
            spec = "num" if spec is None or spec == "" else spec
            if spec == "num":
                rx = _NUM
            elif spec == "int":
                rx = r"[+-]?\d+"
            elif spec == "text":
                rx = r".+?"
            elif len(spec) == 1 and not spec.isdigit() and spec not in "+-":
                rx = r"[+-]?\d+(?:" + re.escape(spec) + r"\d+)?"
            else:
                raise ValueError(f"field {{{key}:{spec}}}: the type must be num, int, text "
                                 f"or one character written for the decimal mark (e.g. x)")
            parts.append(f"({rx})")
            fields.append((key, spec))
            pos = m.end()
        rest = _FIELD.sub("", text)
        if "{" in rest or "}" in rest:
            raise ValueError("unbalanced '{' or '}'")
        parts.append(_literal(text[pos:]))
        if not fields:
            raise ValueError("no {key} field: a pattern without fields gives no metadata "
                             "(select files with glob)")
        return cls(text, re.compile("".join(parts) + r"\Z"), tuple(fields))

    def values(self, name: str) -> dict | None:
        """Typed values of the fields in file name ``name``; None when it does not match."""
        m = self.regex.match(name)
        if not m:
            return None
        out = {}
        for (key, spec), s in zip(self.fields, m.groups()):
            if spec == "text":
                out[key] = s
            elif spec == "int":
                out[key] = int(s)
            elif spec == "num":
                out[key] = float(s)
            else:
                out[key] = float(s.replace(spec, "."))
        return out


def _literal(text: str) -> str:
    return ".*?".join(re.escape(p) for p in text.split("*"))


# ----------------------------------------------------------------------------- the profile

@dataclass(frozen=True)
class ColumnSpec:
    """One column of a map: where it is read (``source``) and what it becomes."""

    source: str          # index (digits), header name or MATLAB expression
    target: str          # column name as read (``force_N``); converted by the loaders
    extra: bool = False  # outside the nomenclature, kept as is

    @property
    def index(self) -> int | None:
        return int(self.source) if self.source.isdigit() else None


@dataclass
class FileEntry:
    """One ``[[files]]`` entry of a profile (defaults merged in)."""

    profile: str
    number: int
    profile_sha256: str | None = None
    name: str | None = None
    description: str | None = None
    globs: tuple = ("*",)
    kind: str | None = None
    format: str | None = None
    delimiter: str | None = None
    decimal: str | None = None
    header: bool | None = None
    skip_rows: int = 0
    skip_after_header: int = 0
    pattern: NamePattern | None = None
    columns: tuple = ()
    meta: dict = field(default_factory=dict)
    meta_variables: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        return f"files[{self.number}]" + (f" ({self.name!r})" if self.name else "")

    def where(self) -> str:
        """``format profile P, files[n] ('name'): `` for messages about a data file."""
        return f"format profile {self.profile}, {self.label}: "

    def matches(self, path) -> bool:
        p = PurePath(str(path))
        if self.format is None and p.suffix.lower() in SELF_DESCRIBING:
            return False
        for g in self.globs:
            if ("/" in g and p.match(g)) or fnmatch.fnmatchcase(p.name, g):
                return True
        return False

    def format_of(self, path) -> str:
        if self.format:
            return self.format
        return "mat" if PurePath(str(path)).suffix.lower() in MAT_SUFFIXES else "text"


@dataclass
class FormatProfile:
    """A parsed profile file: its entries, path and SHA-256."""

    path: str
    sha256: str
    entries: list
    description: str | None = None
    ignore: tuple = ()

    def entry_for(self, path) -> FileEntry | None:
        """The first entry whose glob matches ``path``'s name, else None."""
        return next((e for e in self.entries if e.matches(path)), None)

    def ignores(self, path) -> bool:
        """True when ``path``'s name matches one of the top-level ``ignore`` globs (a
        file in the data folder that is not a record: a parameter file, a notebook)."""
        p = PurePath(str(path))
        return any(("/" in g and p.match(g)) or fnmatch.fnmatchcase(p.name, g)
                   for g in self.ignore)


def _err(profile, entry_label, problem):
    where = f"{entry_label}: " if entry_label else ""
    return ProfileError(profile, f"format profile: {where}{problem}")


def _check_type(value, types, profile, label, key, what):
    if isinstance(value, bool) and bool not in types:
        ok = False
    else:
        ok = isinstance(value, types)
    if not ok:
        raise _err(profile, label, f"{key} must be {what}, got {value!r}")
    return value


def _choice(merged, key, allowed, profile, label):
    """``merged[key]`` if it is one of ``allowed`` (None when absent)."""
    if key not in merged:
        return None
    v = merged[key]
    if not isinstance(v, str) or v not in allowed:
        raise _err(profile, label, f"{key} must be one of {', '.join(map(repr, allowed))}, "
                                   f"got {v!r}")
    return v


def _meta_value(v, profile, label, key):
    import datetime as _dt
    if isinstance(v, (_dt.date, _dt.time, _dt.datetime)):
        return v.isoformat()
    if isinstance(v, (str, int, float, bool)):
        return v
    if isinstance(v, list) and all(isinstance(x, (str, int, float, bool)) for x in v):
        return list(v)
    raise _err(profile, label, f"meta.{key}: a metadata value must be text, a number, "
                               f"true/false or a list of those, got {v!r}")


def _column_spec(source, value, profile, label):
    from .naming import parse_name
    key = f"columns.{source}"
    extra = False
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"column", "extra"})
        if unknown or "column" not in value:
            raise _err(profile, label, f"{key}: an inline table takes 'column' and 'extra' "
                                       f"(got {', '.join(sorted(value))})")
        extra = _check_type(value.get("extra", False), (bool,), profile, label,
                            f"{key}.extra", "true or false")
        value = value["column"]
    target = _check_type(value, (str,), profile, label, key, "a column name such as "
                         "'force_N' (quantity_unit)").strip()
    if not target or any(c in target for c in ",;\t\n\r"):
        raise _err(profile, label, f"{key}: {target!r} is not a usable column name")
    if not extra:
        from ..nomenclature import QUANTITIES
        try:
            q, _ = parse_name(target, tuple(QUANTITIES), where=f"{key} = {target!r}")
        except UnitError as exc:
            raise _err(profile, label, str(exc)) from None
        if q is None:
            raise _err(profile, label, f"{key} = {target!r}: unknown quantity; a column is "
                                       f"<quantity>_<unit> with one of {', '.join(QUANTITIES)}"
                                       f" (or {{column = {target!r}, extra = true}} to keep "
                                       f"a column outside the nomenclature)")
    return ColumnSpec(str(source).strip(), target, extra)


def _entry(raw: dict, defaults: dict, number: int, profile: str, sha=None) -> FileEntry:
    label = f"files[{number}]" + (f" ({raw['name']!r})" if isinstance(raw.get("name"), str)
                                  else "")
    merged = dict(defaults)
    for k, v in raw.items():
        if k in ("meta", "meta_variables", "columns") and isinstance(v, dict) and \
                isinstance(merged.get(k), dict):
            merged[k] = {**merged[k], **v}
        else:
            merged[k] = v
    bad = sorted(set(merged) - set(ENTRY_KEYS))
    if bad:
        raise _err(profile, label, f"unknown key(s) {', '.join(map(repr, bad))} (allowed: "
                                   f"{', '.join(ENTRY_KEYS)})")
    e = FileEntry(profile=profile, number=number, profile_sha256=sha)
    if "name" in merged:
        e.name = _check_type(merged["name"], (str,), profile, label, "name", "text")
    if "description" in merged:
        e.description = _check_type(merged["description"], (str,), profile, label,
                                    "description", "text")
    if "glob" in merged:
        g = merged["glob"]
        globs = [g] if isinstance(g, str) else g
        if not isinstance(globs, list) or not globs or not all(
                isinstance(x, str) and x for x in globs):
            raise _err(profile, label, f"glob must be a file-name pattern or a list of them, "
                                       f"got {g!r}")
        e.globs = tuple(globs)
    from .textformat import DELIMITERS
    e.kind = _choice(merged, "kind", PROFILE_KINDS, profile, label)
    e.format = _choice(merged, "format", FORMATS, profile, label)
    e.delimiter = _choice(merged, "delimiter", tuple(DELIMITERS), profile, label)
    e.decimal = _choice(merged, "decimal", (".", ","), profile, label)
    if e.decimal == "," and DELIMITERS.get(e.delimiter) == ",":
        raise _err(profile, label, "decimal ',' needs a delimiter other than ','")
    if "header" in merged:
        e.header = _check_type(merged["header"], (bool,), profile, label, "header",
                               "true or false")
    for k in ("skip_rows", "skip_after_header"):
        if k in merged:
            v = _check_type(merged[k], (int,), profile, label, k, "a whole number >= 0")
            if v < 0:
                raise _err(profile, label, f"{k} must be >= 0, got {v}")
            setattr(e, k, v)
    if "name_pattern" in merged:
        text = _check_type(merged["name_pattern"], (str,), profile, label, "name_pattern",
                           "text")
        try:
            e.pattern = NamePattern.compile(text)
        except ValueError as exc:
            raise _err(profile, label, f"name_pattern {text!r}: {exc}") from None
    if "columns" in merged:
        cols = _check_type(merged["columns"], (dict,), profile, label, "columns",
                           "a table ([files.columns])")
        e.columns = tuple(_column_spec(k, v, profile, label) for k, v in cols.items())
        _check_duplicate_targets(e, profile, label)
        if e.format == "mat":
            _check_mat_sources(e, profile, label)
    if "meta" in merged:
        m = _check_type(merged["meta"], (dict,), profile, label, "meta",
                        "a table ([files.meta])")
        e.meta = {str(k): _meta_value(v, profile, label, k) for k, v in m.items()}
        _canonical(e.meta, e.kind or "", profile, label, "meta")
    if "meta_variables" in merged:
        m = _check_type(merged["meta_variables"], (dict,), profile, label, "meta_variables",
                        "a table of key = \"variable expression\"")
        from .matlab import parse_expression
        for k, v in m.items():
            _check_type(v, (str,), profile, label, f"meta_variables.{k}", "a variable "
                        "expression")
            try:
                parse_expression(v)
            except ValueError as exc:
                raise _err(profile, label, f"meta_variables.{k}: {exc}") from None
        e.meta_variables = dict(m)
    if e.pattern is not None:
        _canonical({k: 1.0 if s != "text" else "x" for k, s in e.pattern.fields},
                   e.kind or "", profile, label, "name_pattern")
    return e


def _check_duplicate_targets(e, profile, label):
    from .naming import parse_name
    seen = {}
    for c in e.columns:
        q, _ = (None, None) if c.extra else parse_name(c.target)
        canon = c.target if q is None else q.column
        if canon in seen:
            raise _err(profile, label, f"columns.{seen[canon]} and columns.{c.source} both "
                                       f"give {canon!r}")
        seen[canon] = c.source


def _check_mat_sources(e, profile, label):
    from .matlab import parse_expression
    for c in e.columns:
        if c.index is not None:
            raise _err(profile, label, f"columns.{c.source}: a MATLAB column is a variable "
                                       f"expression (e.g. Tout, x_F[:,0]), not an index")
        try:
            parse_expression(c.source)
        except ValueError as exc:
            raise _err(profile, label, f"columns: {exc}") from None


def _canonical(meta, kind, path, label, what, lines=None):
    """Canonical metadata of one source; errors name the profile entry (or file)."""
    from .assemble import canonical_meta
    try:
        return canonical_meta(meta, kind, path, lines)[0]
    except FormatError as exc:
        if label is None:
            raise
        raise _err(path, label, f"{what}: {exc.problem}") from None


_CACHE: dict = {}


def load_profile(path) -> FormatProfile:
    """Parse and check a profile file (cached by path, size and modification time).

    Raises
    ------
    FormatError
        Not TOML, or any key, value, quantity, unit or pattern of the profile is wrong
        (the message names the profile file and the entry).
    FileNotFoundError
        ``path`` does not exist.
    """
    p = Path(path)
    st = p.stat()  # FileNotFoundError for a missing profile
    if p.is_dir():
        raise IsADirectoryError(f"{p}: is a folder, expected a format profile (.toml)")
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    if key in _CACHE:
        return _CACHE[key]
    raw = p.read_bytes()
    prof = parse_profile(raw, str(p))
    _CACHE.clear() if len(_CACHE) > 64 else None
    _CACHE[key] = prof
    return prof


def parse_profile(raw: bytes, path: str = "<profile>") -> FormatProfile:
    """A `FormatProfile` from the bytes of a TOML profile (see `load_profile`)."""
    try:
        doc = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ProfileError(path, f"format profile: not UTF-8 text ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(path, f"format profile: not valid TOML: {exc}") from None
    bad = sorted(set(doc) - set(TOP_KEYS))
    if bad:
        hint = " (entry keys go under [[files]] or [defaults])" if set(bad) & set(
            ENTRY_KEYS) else ""
        raise _err(path, None, f"unknown top-level key(s) {', '.join(map(repr, bad))} "
                               f"(allowed: {', '.join(TOP_KEYS)}){hint}")
    if "version" in doc and doc["version"] != 1:
        raise _err(path, None, f"version must be 1, got {doc['version']!r}")
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise _err(path, None, "[defaults] must be a table")
    for k in ("glob", "name"):
        if k in defaults:
            raise _err(path, "[defaults]", f"{k!r} belongs to each [[files]] entry")
    files = doc.get("files")
    if not isinstance(files, list) or not files or not all(isinstance(f, dict) for f in files):
        raise _err(path, None, "no [[files]] entries (each says which files it maps and how)")
    sha = hashlib.sha256(raw).hexdigest()
    entries = [_entry(f, defaults, i + 1, path, sha) for i, f in enumerate(files)]
    desc = doc.get("description")
    ignore = doc.get("ignore", [])
    if not isinstance(ignore, list) or not all(isinstance(g, str) and g for g in ignore):
        raise _err(path, None, f"ignore must be a list of file-name globs, got {ignore!r}")
    return FormatProfile(path, sha, entries, desc if isinstance(desc, str) else None,
                         tuple(ignore))


def as_profile(profile) -> FormatProfile:
    """A `FormatProfile` from a profile, a path to one, or raise TypeError."""
    if isinstance(profile, FormatProfile):
        return profile
    if isinstance(profile, (str, PurePath)):
        return load_profile(profile)
    raise TypeError(f"profile: expected a FormatProfile or a path, got "
                    f"{type(profile).__name__}")


# ----------------------------------------------------------------------------- which profile

_ACTIVE: list = [None]


@contextmanager
def use_profile(profile):
    """Within the block every loader reads with ``profile`` (a path or `FormatProfile`)
    instead of looking for ``bitrock-format.toml`` (what ``--format FILE`` does)."""
    prof = None if profile is None else as_profile(profile)
    old = _ACTIVE[0]
    _ACTIVE[0] = prof
    try:
        yield prof
    finally:
        _ACTIVE[0] = old


def active_profile() -> FormatProfile | None:
    """The profile set by `use_profile`, if any."""
    return _ACTIVE[0]


def find_profile(path) -> Path | None:
    """``bitrock-format.toml`` in the folder of ``path`` or the nearest folder above."""
    p = Path(path)
    folder = p if p.is_dir() else p.parent
    try:
        folder = folder.resolve()
    except OSError:
        return None
    for d in (folder, *folder.parents):
        cand = d / PROFILE_NAME
        if cand.is_file():
            return cand
    return None


def profile_for(source, profile=None) -> FormatProfile | None:
    """The profile that applies to ``source``: ``profile`` if given (False: none), else
    the active one (`use_profile`), else the one found beside a path source."""
    if profile is False:
        return None
    if profile is not None:
        return as_profile(profile)
    if _ACTIVE[0] is not None:
        return _ACTIVE[0]
    if isinstance(source, (str, PurePath)):
        found = find_profile(source)
        return load_profile(found) if found else None
    return None


def ignored_by(path, profile=None) -> FormatProfile | None:
    """The profile whose top-level ``ignore`` globs match ``path`` (a folder's file that
    is not a record), else None; ``profile`` as in `profile_for`."""
    prof = profile_for(path, profile)
    return prof if prof is not None and prof.ignores(path) else None


def entry_for(source, profile=None) -> FileEntry | None:
    """The profile entry that maps ``source`` (a path or a named buffer), else None."""
    prof = profile_for(source, profile)
    if prof is None:
        return None
    name = source if isinstance(source, (str, PurePath)) else getattr(source, "name", None)
    if not name:
        return None
    return prof.entry_for(name)


# ----------------------------------------------------------------------------- reading

def read_with_entry(source, entry: FileEntry, kind: str | None = None, qc: bool = True):
    """Read ``source`` as ``entry`` says (see the module doc); returns a typed record.

    ``kind`` is the kind the caller needs (``read_actuator``: ``"actuator"``); an entry
    of another kind is an error.
    """
    from .assemble import read_source
    raw, path = read_source(source)
    want = entry.kind or kind
    if kind is not None and entry.kind is not None and entry.kind != kind:
        raise FormatError(path, f"{entry.where()}kind = {entry.kind!r}, but a {kind} record "
                          f"was asked for")
    name = PurePath(path).name
    sources = [("profile", _canonical(entry.meta, want or "", entry.profile, entry.label,
                                      "meta"))]
    vals = None
    if entry.pattern is not None:
        vals = entry.pattern.values(name)
        if vals is None:
            raise FormatError(path, f"{entry.where()}name_pattern {entry.pattern.text!r} does "
                              f"not match the file name {name!r}")
        sources.append(("file name", _canonical(vals, want or "", entry.profile, entry.label,
                                                "name_pattern")))
    fmt = entry.format_of(path)
    if fmt == "mat":
        df, file_meta, fmt_label, extra, line_of, header_line = _mat_table(raw, path, entry)
        lines = {}
    else:
        df, file_meta, fmt_label, extra, line_of, header_line, lines = _text_table(
            raw, path, entry)
    if want is None:
        from .textformat import sniff_text_kind
        want = sniff_text_kind([str(c) for c in df.columns], file_meta, path)
    sources.append(("file", _canonical(file_meta, want, path, None, "", lines)))
    meta, meta_sources = _merge_meta(sources, path, entry)
    prov = {"profile": {"path": entry.profile, "entry": entry.label,
                        "sha256": entry.profile_sha256},
            "meta_sources": meta_sources,
            "profile_columns": {c.source: c.target for c in entry.columns}}
    if entry.pattern is not None:
        prov["name_pattern"] = entry.pattern.text
        prov["name_fields"] = vals  # as read from the name, original keys
    prov.update(extra)
    from .assemble import build_record
    rec = build_record(want, df, meta, path, fmt_label, raw, line_of=line_of,
                       header_line=header_line, extra_provenance=prov, qc=False)
    return finish_record(rec, qc)


def _merge_meta(sources, path, entry):
    meta, origin = {}, {}
    for label, values in sources:
        for k, v in values.items():
            if k in meta and not _same(meta[k], v):
                raise FormatError(path, f"{entry.where()}metadata {k!r} is {meta[k]!r} from "
                                  f"the {origin[k]} but {v!r} from the {label}")
            if k not in meta or meta[k] is None:
                meta[k] = v
                origin[k] = label
    return meta, origin


def _same(a, b):
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return bool(np.isclose(a, b, rtol=1e-9, atol=0.0))
    return a == b or a is None or b is None


def _text_table(raw, path, entry):
    from .assemble import text_of
    from .textformat import read_table
    text = text_of(raw, path)
    tab = read_table(text, path, delimiter=entry.delimiter, decimal=entry.decimal,
                     header=entry.header, skip_rows=entry.skip_rows,
                     skip_after_header=entry.skip_after_header,
                     numeric_names_ok=entry.header is True)
    df = tab.df
    ncols = df.shape[1]
    names = tab.names
    rename, used = {}, {}
    for c in entry.columns:
        if c.index is not None:
            if c.index >= ncols:
                raise FormatError(path, f"{entry.where()}columns.{c.source} = {c.target!r}: "
                                  f"column index {c.index} out of range: the file has "
                                  f"{ncols} column(s) (0-{ncols - 1})")
            col = df.columns[c.index]
        elif names is None:
            raise FormatError(path, f"{entry.where()}columns.{c.source!r}: the file has no "
                              f"header row to find the name in; map its {ncols} column(s) "
                              f"by index (0-{ncols - 1})")
        elif c.source in names:
            col = c.source
        else:
            raise FormatError(path, f"{entry.where()}columns.{c.source!r}: no such column in "
                              f"the header (columns: {', '.join(names)})", line=tab.header_line)
        if col in used:
            raise FormatError(path, f"{entry.where()}columns.{used[col]} and "
                              f"columns.{c.source} are the same column")
        used[col] = c.source
        rename[col] = c.target
    if names is None:
        df.columns = [rename.get(i, f"column_{i}") for i in range(ncols)]
    else:
        df.columns = [rename.get(n, n) for n in names]
    extra = tab.provenance()
    if names is None:
        extra["header"] = False
    return (df, tab.meta, tab.format, extra, tab.line_of,
            tab.header_line if names is not None else None, tab.meta_lines)


def _mat_table(raw, path, entry):
    from .matlab import (_scalar_meta, describe_variables, mat_version, named_variables,
                         read_variables, resolve, table_from_variables)
    variables = read_variables(raw, path)
    if entry.columns:
        df = table_from_variables(variables, {c.source: c.target for c in entry.columns},
                                  path, entry.where())
        meta = {}
    else:
        df, meta = named_variables(variables, path)
    for key, expr in entry.meta_variables.items():
        v = _scalar_meta(resolve(variables, expr, path, entry.where()))
        if v is None:
            raise FormatError(path, f"{entry.where()}meta_variables.{key} = {expr!r}: not a "
                              f"scalar or text")
        meta[key] = v
    label = "mat73" if mat_version(raw, path) == "v7.3" else "mat"
    return df, meta, label, {"mat_variables": describe_variables(variables, 200)}, None, None


def finish_record(rec, qc: bool = True):
    """Derive what the data allow, run QC and note what stays unknown (actuator)."""
    if rec.kind == "actuator":
        if rec.meta.get("sample_rate_hz") is None and "time_s" in rec.data:
            t = rec.data["time_s"].to_numpy(dtype=float)
            d = np.diff(t[np.isfinite(t)])
            d = d[d > 0]
            if len(d):
                rec.meta["sample_rate_hz"] = float(f"{1.0 / float(np.median(d)):.9g}")
                rec.provenance.setdefault("derived", {})["sample_rate_hz"] = \
                    "1 / median step of time_s"
    if qc:
        from ..qc import check
        rec.qc.extend(check(rec))
        if rec.kind == "actuator":
            missing = [k for k in ACTUATOR_OPTIONAL_META if rec.meta.get(k) is None]
            if missing:
                rec.flag("metadata_missing", "info",
                         f"{', '.join(missing)} not given by the file, its name or its "
                         f"profile: left unknown (analyses estimate the drive frequency, "
                         f"amplitude and mean force from the data)")
    return rec
