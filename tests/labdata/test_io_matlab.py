"""MATLAB .mat files: v5 through scipy.io.loadmat, v7.3 (HDF5) through h5py; variables
named like the lab's columns load without a profile, others through a column map with
struct fields, matrix columns and cell elements. Files are written by the tests (v5 with
scipy.io.savemat; v7.3 laid out as MATLAB writes it: a 512-byte user block with the
MAT-file header, column-major datasets with MATLAB_class attributes, cells as object
references)."""
from __future__ import annotations

import io

import numpy as np
import pytest
import scipy.io

from labdata.errors import FormatError
from labdata.io import load, read_actuator
from labdata.io.matlab import mat_version, parse_expression, read_variables

FS = 200.0
N = 600


def _signals():
    t = np.arange(N) / FS
    x = 3.0 * np.sin(2 * np.pi * 2.0 * t)          # mm
    v = 3.0 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t)  # mm/s
    F = 120.0 + 400.0 * np.sin(2 * np.pi * 2.0 * t + 0.4)    # N
    return t, x, v, F


def _v5(path, variables):
    scipy.io.savemat(path, variables)
    return path


# ----------------------------------------------------------------------------- v7.3 writer

def _h5_put(group, root, name, value):
    import h5py
    if isinstance(value, dict):
        g = group.create_group(name)
        g.attrs["MATLAB_class"] = np.bytes_("struct")
        for k, v in value.items():
            _h5_put(g, root, k, v)
        return
    if isinstance(value, str):
        codes = np.array([ord(c) for c in value], dtype=np.uint16).reshape(1, -1)
        ds = group.create_dataset(name, data=codes.T)  # MATLAB 1xL, column-major
        ds.attrs["MATLAB_class"] = np.bytes_("char")
        return
    if isinstance(value, np.ndarray) and value.dtype == object:
        value = list(value)
    if isinstance(value, list):  # a 1xK cell
        refs = root.require_group("#refs#")
        out = []
        for i, item in enumerate(value):
            key = f"{name}_{i}"
            _h5_put(refs, root, key, item)
            out.append(refs[key].ref)
        ds = group.create_dataset(name, data=np.array(out, dtype=h5py.ref_dtype).reshape(-1,
                                                                                          1))
        ds.attrs["MATLAB_class"] = np.bytes_("cell")
        return
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1)  # a MATLAB column vector
    ds = group.create_dataset(name, data=arr.T)  # HDF5 holds MATLAB's transpose
    ds.attrs["MATLAB_class"] = np.bytes_("double")


def _v73(path, variables):
    import h5py
    with h5py.File(path, "w", userblock_size=512) as f:
        for k, v in variables.items():
            _h5_put(f, f, k, v)
    text = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Fri Dec 25 10:00:00 2026 " \
           b"HDF5 schema 1.00 ."
    header = text.ljust(116, b" ") + b"\x00" * 8 + (0x0200).to_bytes(2, "little") + b"IM"
    with open(path, "r+b") as fh:
        fh.write(header)
    return path


# ----------------------------------------------------------------------------- tests

def test_v5_named_variables_load_without_a_profile(tmp_path):
    t, x, v, F = _signals()
    p = _v5(tmp_path / "run1.mat", {"time_s": t, "displacement_mm": x, "force_N": F,
                                    "velocity_mm_s": v, "frequency_hz": 2.0,
                                    "element": "rubber", "rings": 4.0, "notes": "x"})
    rec = load(p)
    assert rec.kind == "actuator" and rec.provenance["format"] == "mat"
    np.testing.assert_allclose(rec.data["force_kN"], F / 1000, rtol=1e-15)
    np.testing.assert_allclose(rec.data["displacement_mm"], x, rtol=0, atol=0)
    assert rec.meta["frequency_hz"] == 2.0 and rec.meta["element"] == "rubber"
    assert rec.meta["rings"] == 4 and isinstance(rec.meta["rings"], int)
    assert rec.meta["sample_rate_hz"] == pytest.approx(FS, rel=1e-9)  # derived from time
    assert "notes" not in rec.meta and "notes" in rec.provenance["mat_variables"]
    assert [q.code for q in rec.qc if q.code == "metadata_missing"] == ["metadata_missing"]


def _utfpr_like(t, x, v, F):
    return {"Tout": t, "dist": x, "forc": F, "x_F": np.column_stack([x, v, F]), "f": 1.5,
            "Ts": 1 / FS, "test": {"data": {"F": F}, "label": "A1"},
            "c": np.array([x, "run A"], dtype=object)}


PROFILE = """\
[[files]]
kind = "actuator"
format = "mat"
meta_variables = { label = "test.label" }
[files.columns]
Tout = "time_s"
"c[0]" = "displacement_mm"
"x_F[:,1]" = "velocity_mm_s"
"test.data.F" = "force_N"
"""


@pytest.mark.parametrize("writer, fmt", [(_v5, "mat"), (_v73, "mat73")])
def test_profile_reaches_struct_fields_matrix_columns_and_cells(tmp_path, writer, fmt):
    t, x, v, F = _signals()
    p = writer(tmp_path / f"series{fmt}.mat", _utfpr_like(t, x, v, F))
    prof = tmp_path / "p.toml"
    prof.write_text(PROFILE)
    rec = read_actuator(p, profile=prof)
    assert rec.provenance["format"] == fmt
    np.testing.assert_array_equal(rec.data["time_s"], t)
    np.testing.assert_array_equal(rec.data["displacement_mm"], x)
    np.testing.assert_array_equal(rec.data["velocity_mm_s"], v)
    np.testing.assert_allclose(rec.data["force_kN"], F / 1000, rtol=1e-15)
    assert rec.meta["label"] == "A1"
    assert "frequency_hz" not in rec.meta  # the placeholder f is not read
    assert rec.meta["sample_rate_hz"] == pytest.approx(FS, rel=1e-9)


def test_v73_layout_is_read_as_matlab_means_it(tmp_path):
    t, x, v, F = _signals()
    p = _v73(tmp_path / "v73.mat", {"M": np.column_stack([x, v, F]), "name": "spring",
                                    "k": 2.5, "s": {"a": t}, "c": [t, "txt"]})
    raw = p.read_bytes()
    assert mat_version(raw, str(p)) == "v7.3"
    var = read_variables(raw, str(p))
    assert var["M"].shape == (N, 3)  # MATLAB's N x 3, not HDF5's 3 x N
    np.testing.assert_array_equal(var["M"][:, 2], F)
    assert var["name"] == "spring" and var["k"] == 2.5
    np.testing.assert_array_equal(var["s"]["a"], t)
    np.testing.assert_array_equal(var["c"][0], t)
    assert var["c"][1] == "txt"


@pytest.mark.parametrize("expr, steps", [
    ("x_F[:,0]", [("var", "x_F"), ("index", (slice(None), 0))]),
    ("s.data.F[2:5]", [("var", "s"), ("field", "data"), ("field", "F"),
                       ("index", (slice(2, 5),))]),
    ("c[1]", [("var", "c"), ("index", (1,))]),
])
def test_expressions(expr, steps):
    assert parse_expression(expr) == steps


@pytest.mark.parametrize("expr", ["1x", "x_F(:,1)", "a.", "a[", "a[:,b]", "a[1:2:3]"])
def test_bad_expressions(expr):
    with pytest.raises(ValueError):
        parse_expression(expr)


@pytest.mark.parametrize("columns, pattern", [
    ('Tout = "time_s"\nDIST = "displacement_mm"\nforc = "force_N"',
     r"'DIST': no variable 'DIST' \(the file has: Tout, Ts, c, dist, f, forc, test, x_F\)"),
    ('Tout = "time_s"\n"x_F[:,7]" = "displacement_mm"\nforc = "force_N"',
     r"'x_F\[:,7\]': index out of range for 'x_F' of shape \(600, 3\)"),
    ('Tout = "time_s"\nx_F = "displacement_mm"\nforc = "force_N"',
     r"'x_F': shape \(600, 3\) is not a vector; pick one column with \[:,k\]"),
    ('Tout = "time_s"\n"dist[0:10]" = "displacement_mm"\nforc = "force_N"',
     r"'dist\[0:10\]' has 10 samples but 'Tout' has 600"),
    ('Tout = "time_s"\n"test.nope" = "displacement_mm"\nforc = "force_N"',
     r"no field of 'test' 'nope' \(the file has: data, label\)"),
    ('Tout = "time_s"\n"c[1]" = "displacement_mm"\nforc = "force_N"',
     r"'c\[1\]': not a numeric array"),
])
def test_mapping_errors_name_profile_entry_and_expression(tmp_path, columns, pattern):
    t, x, v, F = _signals()
    p = _v5(tmp_path / "e.mat", _utfpr_like(t, x, v, F))
    prof = tmp_path / "p.toml"
    prof.write_text(f'[[files]]\nkind = "actuator"\n[files.columns]\n{columns}\n')
    with pytest.raises(FormatError, match=pattern) as exc:
        read_actuator(p, profile=prof)
    assert str(exc.value).startswith(f"{p}: format profile {prof}, files[1]: ")


def test_unmapped_variables_are_a_clear_error(tmp_path):
    t, x, v, F = _signals()
    p = _v5(tmp_path / "ensaio.mat", _utfpr_like(t, x, v, F))
    with pytest.raises(FormatError, match=r"ensaio\.mat: MATLAB file: no variable names its "
                                          r"quantity and unit \(variables: .*Tout\(600,\).*"
                                          r"x_F\(600, 3\).*format profile"):
        load(p)


@pytest.mark.parametrize("raw, pattern", [
    (b"not a mat file at all" * 20, r"not a MATLAB MAT-file"),
    (b"", r"not a MATLAB MAT-file|unreadable"),
])
def test_garbage_mat_is_a_format_error(tmp_path, raw, pattern):
    p = tmp_path / "g.mat"
    p.write_bytes(raw)
    with pytest.raises(FormatError, match=pattern):
        load(p)


@pytest.mark.parametrize("cut", [130, 400, 2000, 5000])
def test_truncated_mat_files_are_format_errors(tmp_path, cut):
    t, x, v, F = _signals()
    for writer in (_v5, _v73):
        p = writer(tmp_path / "full.mat", {"time_s": t, "displacement_mm": x, "force_N": F})
        q = tmp_path / "cut.mat"
        q.write_bytes(p.read_bytes()[:cut])
        with pytest.raises(FormatError, match=r"cut\.mat: "):
            read_actuator(q)


def test_mat_from_a_buffer_by_content(tmp_path):
    t, x, v, F = _signals()
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"time_s": t, "displacement_mm": x, "force_kN": F / 1000})
    buf.seek(0)
    buf.name = "upload.bin"  # no .mat suffix: recognised by the MATLAB header
    rec = read_actuator(buf)
    np.testing.assert_array_equal(rec.data["force_kN"], F / 1000)
