"""MATLAB ``.mat`` files: v5 (and v4/v6/v7) through `scipy.io.loadmat`, v7.3 (HDF5) through h5py.

A MAT file holds named variables, not a table, and its variables carry no units. Two
ways to read one into a record:

- **Named variables.** Vectors named like the lab's columns (``time_s``,
  ``displacement_mm``, ``force_N``, any unit of the right dimension) are the columns;
  scalar or text variables named like metadata keys (``frequency_hz``, ``element``,
  ``preload_kn``) are the metadata. Nothing else is needed.
- **A column map** (`labdata.io.profile`): the profile says which variable, struct
  field or matrix column holds which quantity in which unit, e.g. ``Tout = "time_s"``,
  ``"x_F[:,1]" = "velocity_mm_s"``, ``"test.data.F" = "force_N"``.

Variable expressions (`resolve`): a variable name followed by any number of
``.field`` (a struct field) and ``[index]`` (numpy indexing, **0-based**: ``[:,0]``
is MATLAB's ``(:,1)``; a cell element is ``[k]``). No code is evaluated.

Safety: `scipy.io.loadmat` never unpickles (MATLAB objects it cannot decode come back
as opaque arrays); v7.3 files are read dataset by dataset with h5py. Arrays are read
as MATLAB stores them (v7.3's column-major datasets are transposed back) and squeezed
(``squeeze_me``): a 1x1 value is a scalar, an Nx1 matrix a vector.
"""
from __future__ import annotations

import io
import re

import numpy as np

from ..errors import FormatError

__all__ = ["is_mat", "mat_version", "read_variables", "resolve", "parse_expression",
           "describe_variables", "read_mat", "table_from_variables", "named_variables"]

_V73 = 0x0200


def is_mat(head: bytes) -> bool:
    """True for a MATLAB 5 / 7 / 7.3 file header (``MATLAB 5.0 MAT-file`` ...)."""
    return head[:6] == b"MATLAB" and b"MAT-file" in head[:116]


def mat_version(raw: bytes, path: str) -> str:
    """``"v5"`` (levels 5, 6, 7: scipy), ``"v7.3"`` (HDF5: h5py) or ``"v4"`` (no header)."""
    if len(raw) >= 128 and is_mat(raw[:128]):
        ver = raw[124:126]
        endian = raw[126:128]
        v = int.from_bytes(ver, "little" if endian == b"IM" else "big")
        if v == _V73 or raw[512:520] == b"\x89HDF\r\n\x1a\n":
            return "v7.3"
        return "v5"
    if raw[:8] == b"\x89HDF\r\n\x1a\n" or raw[512:520] == b"\x89HDF\r\n\x1a\n":
        return "v7.3"
    return "v4"  # no text header: MATLAB 4 (or not a MAT-file at all; scipy decides)


def read_variables(raw: bytes, path: str) -> dict:
    """The variables of a MAT file: name -> ndarray, scalar, str, dict (struct) or
    object array (cell). MATLAB's own ``__header__`` etc. are left out."""
    version = mat_version(raw, path)
    if version == "v7.3":
        return _read_v73(raw, path)
    import scipy.io
    try:
        out = scipy.io.loadmat(io.BytesIO(raw), simplify_cells=True, mat_dtype=False)
    except NotImplementedError as exc:  # scipy's own v7.3 refusal
        raise FormatError(path, f"MATLAB file: {exc}") from None
    except Exception as exc:  # scipy's MatReadError and friends
        if version == "v4":
            raise FormatError(path, f"not a MATLAB MAT-file: no 'MATLAB 5.0 MAT-file' header "
                              f"and not a MATLAB 4 file ({type(exc).__name__}: {exc})") from None
        raise FormatError(path, f"unreadable MATLAB {version} file: {type(exc).__name__}: "
                          f"{exc}") from None
    return {k: v for k, v in out.items() if not k.startswith("__")}


# What h5py raises on a damaged HDF5 file (the HDF5 C library's errors map to these).
_H5_ERRORS = (OSError, ValueError, KeyError, TypeError, RuntimeError, IndexError,
              AttributeError)


def _read_v73(raw: bytes, path: str) -> dict:
    try:
        import h5py
    except ModuleNotFoundError:
        raise FormatError(path, "MATLAB v7.3 (HDF5) file: reading it needs the optional "
                          "package h5py (pip install h5py)") from None
    try:
        f = h5py.File(io.BytesIO(raw), "r")
    except _H5_ERRORS as exc:
        raise FormatError(path, f"unreadable MATLAB v7.3 (HDF5) file: {exc}") from None
    try:
        with f:
            return {k: _h5_value(f[k], f, path, k) for k in f.keys() if not k.startswith("#")}
    except FormatError:
        raise
    except _H5_ERRORS as exc:
        raise FormatError(path, f"unreadable MATLAB v7.3 (HDF5) file: {type(exc).__name__}: "
                          f"{exc}") from None


def _attr(obj, name):
    v = obj.attrs.get(name)
    if isinstance(v, bytes):
        return v.decode("ascii", "replace")
    if isinstance(v, np.ndarray) and v.dtype.kind == "S":
        return v.item().decode("ascii", "replace")
    return v


def _squeeze(a):
    a = np.asarray(a)
    if a.size == 1:
        return a.reshape(()).item() if a.dtype != object else a.reshape(())[()]
    return np.squeeze(a)


def _h5_value(obj, root, path, where, depth=0):
    """One v7.3 variable as loadmat(simplify_cells=True) would give it."""
    import h5py
    if depth > 32:
        raise FormatError(path, f"MATLAB v7.3 variable {where!r}: nested deeper than 32 levels")
    cls = _attr(obj, "MATLAB_class")
    if isinstance(obj, h5py.Group):
        return {k: _h5_value(obj[k], root, path, f"{where}.{k}", depth + 1)
                for k in obj.keys() if not k.startswith("#")}
    if _attr(obj, "MATLAB_empty"):
        return np.zeros((0,))
    data = obj[()]
    if cls == "cell" or (isinstance(data, np.ndarray) and data.dtype == object
                         and data.dtype.metadata and "ref" in data.dtype.metadata):
        arr = np.asarray(data).T
        out = np.empty(arr.shape, dtype=object)
        for idx, ref in np.ndenumerate(arr):
            out[idx] = _h5_value(root[ref], root, path, f"{where}[{idx}]", depth + 1)
        return _squeeze(out) if out.size != 1 else out.reshape(())[()]
    arr = np.asarray(data)
    if arr.ndim >= 2:
        arr = arr.T  # MATLAB is column-major: h5py sees the transpose
    if cls == "char":
        return "".join(chr(c) for c in arr.ravel(order="F") if c)
    if cls == "logical":
        arr = arr.astype(bool)
    return _squeeze(arr)


# ----------------------------------------------------------------------------- expressions

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_INDEX_ITEM = re.compile(r"\s*(-?\d+)?\s*(:)?\s*(-?\d+)?\s*\Z")


def parse_expression(expr: str) -> list:
    """Steps of a variable expression: ``[("var", name), ("field", f), ("index", tuple)]``.

    Raises
    ------
    ValueError
        The expression is not ``name(.field | [index])*`` (the message says where).
    """
    s = expr.strip()
    m = _NAME.match(s)
    if not m:
        raise ValueError(f"{expr!r}: must start with a MATLAB variable name")
    steps = [("var", m.group())]
    pos = m.end()
    while pos < len(s):
        ch = s[pos]
        if ch == ".":
            m = _NAME.match(s, pos + 1)
            if not m:
                raise ValueError(f"{expr!r}: a field name must follow '.' (position {pos})")
            steps.append(("field", m.group()))
            pos = m.end()
        elif ch == "[":
            end = s.find("]", pos)
            if end < 0:
                raise ValueError(f"{expr!r}: '[' without ']'")
            steps.append(("index", _parse_index(s[pos + 1:end], expr)))
            pos = end + 1
        else:
            raise ValueError(f"{expr!r}: unexpected {ch!r} at position {pos} (expected "
                             f"'.field' or '[index]')")
    return steps


def _parse_index(text, expr):
    items = []
    for part in text.split(","):
        m = _INDEX_ITEM.match(part)
        if not m or not part.strip():
            raise ValueError(f"{expr!r}: index {part.strip()!r} is not an integer, ':' or "
                             f"'a:b' (0-based, as in numpy)")
        a, colon, b = m.groups()
        if colon:
            items.append(slice(None if a is None else int(a), None if b is None else int(b)))
        elif b is not None or a is None:
            raise ValueError(f"{expr!r}: index {part.strip()!r} is not an integer, ':' or "
                             f"'a:b'")
        else:
            items.append(int(a))
    return tuple(items)


def resolve(variables: dict, expr: str, path: str, where: str = ""):
    """The value an expression names (see the module doc); a missing variable or field,
    or an index out of range, is a FormatError naming the expression and what exists."""
    try:
        steps = parse_expression(expr)
    except ValueError as exc:
        raise FormatError(path, f"{where}{exc}") from None
    value, done = variables, ""
    for op, arg in steps:
        if op in ("var", "field"):
            if not isinstance(value, dict) or arg not in value:
                have = sorted(value) if isinstance(value, dict) else []
                what = "variable" if op == "var" else f"field of {done!r}"
                raise FormatError(path, f"{where}{expr!r}: no {what} {arg!r} (the file has: "
                                  f"{', '.join(have) if have else 'no fields: not a struct'})")
            value = value[arg]
            done = arg if op == "var" else f"{done}.{arg}"
        else:
            arr = value if isinstance(value, np.ndarray) else np.asarray(value, dtype=object)
            try:
                value = arr[arg if len(arg) > 1 else arg[0]]
            except IndexError as exc:
                raise FormatError(path, f"{where}{expr!r}: index out of range for {done!r} of "
                                  f"shape {arr.shape}: {exc}") from None
            done = f"{done}[...]"
    return value


def describe_variables(variables: dict, limit: int = 24) -> str:
    """``name(shape)`` list of the variables, for messages."""
    out = []
    for k, v in variables.items():
        if isinstance(v, dict):
            out.append(f"{k} (struct: {', '.join(list(v)[:6])})")
        elif isinstance(v, str):
            out.append(f"{k} (text)")
        else:
            shape = np.shape(v)
            out.append(f"{k}{tuple(shape)}" if shape else f"{k} (scalar)")
    more = f", ... ({len(out) - limit} more)" if len(out) > limit else ""
    return ", ".join(out[:limit]) + more


def as_column(value, path, where) -> np.ndarray:
    """A numeric 1-D array from a resolved value (an Nx1 or 1xN matrix is a vector)."""
    arr = np.asarray(value)
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise FormatError(path, f"{where}: not a numeric array (MATLAB type "
                          f"{type(value).__name__}, dtype {arr.dtype})")
    arr = np.squeeze(arr)
    if arr.ndim != 1:
        raise FormatError(path, f"{where}: shape {np.shape(value)} is not a vector; pick one "
                          f"column with [:,k] (0-based)")
    return arr.astype(float)


def table_from_variables(variables: dict, columns: dict, path: str, where: str = ""):
    """DataFrame of ``{expression: column name}``; every vector must have the same length."""
    import pandas as pd
    cols, n0, first = {}, None, None
    for expr, name in columns.items():
        col = as_column(resolve(variables, expr, path, where), path, f"{where}{expr!r}")
        if n0 is None:
            n0, first = len(col), expr
        elif len(col) != n0:
            raise FormatError(path, f"{where}{expr!r} has {len(col)} samples but {first!r} "
                              f"has {n0}: the columns of one record must have equal lengths")
        cols[name] = col
    return pd.DataFrame(cols)


def _scalar_meta(value):
    """A metadata value from a MAT scalar or text, else None."""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return None


def named_variables(variables: dict, path: str):
    """Columns and metadata of a MAT file whose variables are named like the lab's:
    vectors ``<quantity>_<unit>`` are columns, scalars or text named like a quantity or
    a metadata key are metadata. Returns ``(DataFrame, meta)``."""
    from .naming import KIND_META, parse_name
    columns, meta = {}, {}
    meta_keys = {k for spec in KIND_META.values() for k in spec}
    for name, v in variables.items():
        q, _ = parse_name(name)
        arr = np.asarray(v) if not isinstance(v, (dict, str)) else None
        if arr is not None and arr.dtype.kind in "biuf" and np.squeeze(arr).ndim == 1 \
                and q is not None:
            columns[name] = name
        elif (q is not None or name.lower() in meta_keys) and _scalar_meta(v) is not None:
            meta[name] = _scalar_meta(v)
    if not columns:
        raise FormatError(path, f"MATLAB file: no variable names its quantity and unit "
                          f"(variables: {describe_variables(variables)}); map them with a "
                          f"format profile (bitrock-format.toml in the data folder or "
                          f"--format FILE), e.g. [files.columns] Tout = \"time_s\"")
    return table_from_variables(variables, columns, path), meta


def read_mat(source, kind: str | None = None, qc: bool = True):
    """Read a MAT file whose variables are named like the lab's columns (no profile).

    Vectors named ``<quantity>_<unit>`` become the columns; scalars and text named like
    metadata keys become metadata (`named_variables`). All variables are listed in
    ``provenance["mat_variables"]``. A file with no such names is a FormatError that
    lists its variables and says how to map them (a format profile).
    """
    from .assemble import build_record, read_source
    from .textformat import sniff_text_kind
    raw, path = read_source(source)
    variables = read_variables(raw, path)
    df, meta = named_variables(variables, path)
    if kind is None:
        kind = sniff_text_kind(list(df.columns), meta, path)
    fmt = "mat73" if mat_version(raw, path) == "v7.3" else "mat"
    prov = {"mat_variables": describe_variables(variables, limit=200)}
    rec = build_record(kind, df, meta, path, fmt, raw, extra_provenance=prov, qc=False)
    from .profile import finish_record
    return finish_record(rec, qc)
