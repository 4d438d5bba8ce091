"""Fuzzing every reader: damaged input raises FormatError (or UnitError), never a bare
exception from a library."""
import io
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from labdata.errors import FormatError, UnitError
from labdata.io import read_actuator, read_drilloff, read_sieve

DATA = Path(__file__).resolve().parents[1] / "data"
GOOD = {"lvm": (DATA / "labview_comma_2seg.lvm").read_bytes(),
        "las": (DATA / "drilloff_time.las").read_bytes()}


def _damage(raw, cut, junk):
    return raw[:cut] + junk + raw[cut + len(junk):]


@pytest.mark.parametrize("kind, reader, suffix", [("lvm", read_actuator, ".lvm"),
                                                  ("las", read_drilloff, ".las")])
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_damaged_text_formats(kind, reader, suffix, data):
    raw = GOOD[kind]
    cut = data.draw(st.integers(0, len(raw)))
    junk = data.draw(st.binary(max_size=30) | st.text(alphabet="\t\n .,:~-#0123456789ABCxyz",
                                                        max_size=30).map(str.encode))
    buf = io.BytesIO(_damage(raw, cut, junk) if data.draw(st.booleans()) else raw[:cut])
    buf.name = f"damaged{suffix}"
    try:
        reader(buf, qc=False)
    except (FormatError, UnitError):
        pass


def test_lvm_row_longer_than_its_channel_names_is_an_error_not_lost_data():
    # found by the fuzz test above: junk that turns the channel-name line into one name
    raw = GOOD["lvm"]
    buf = io.BytesIO(_damage(raw, 421, b"3808#x61.~B1\n"))
    buf.name = "damaged.lvm"
    with pytest.raises(FormatError, match=r"damaged\.lvm, line \d+: a row has more fields "
                                          r"than the 1 column name\(s\).*would be lost"):
        read_actuator(buf, qc=False)


@settings(max_examples=25, deadline=None)
@given(cut=st.integers(0, 4000), junk=st.binary(min_size=1, max_size=40))
def test_damaged_binary_formats(tmp_path_factory, cut, junk):
    import numpy as np
    import pandas as pd

    from labdata.io import write_actuator, write_sieve
    from labdata.records import ActuatorRecord, SieveResult
    d = tmp_path_factory.mktemp("bin")
    t = np.arange(200) / 100.0
    a = write_actuator(ActuatorRecord(pd.DataFrame({"time_s": t, "displacement_mm": t,
                                                    "force_kN": t}), {"sample_rate_hz": 100.0}),
                       d / "a.tdms")
    s = write_sieve(SieveResult(pd.DataFrame({"aperture_um": [1.0, 0.0],
                                              "retained_g": [1.0, 2.0]}), {}), d / "s.xlsx")
    for path, reader in ((a, read_actuator), (s, read_sieve)):
        raw = Path(path).read_bytes()
        bad = d / ("bad" + Path(path).suffix)
        bad.write_bytes(_damage(raw, min(cut, len(raw)), junk))
        try:
            reader(bad, qc=False)
        except (FormatError, UnitError):
            pass


def _good_mat(version):
    """A small actuator MAT file (v5 by scipy.io.savemat; v7.3 as MATLAB lays it out)."""
    import numpy as np
    import scipy.io
    t = np.arange(300) / 100.0
    var = {"time_s": t, "displacement_mm": np.sin(t), "force_N": 100 * np.cos(t),
           "frequency_hz": 0.16}
    if version == "v5":
        buf = io.BytesIO()
        scipy.io.savemat(buf, var)
        return buf.getvalue()
    import tempfile

    from tests.labdata.test_io_matlab import _v73
    with tempfile.TemporaryDirectory() as d:
        p = _v73(Path(d) / "g.mat", var)
        return p.read_bytes()


GOOD_MAT = {}


@pytest.mark.parametrize("version", ["v5", "v7.3"])
@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_damaged_mat_files(version, data):
    if version not in GOOD_MAT:
        GOOD_MAT[version] = _good_mat(version)
    raw = GOOD_MAT[version]
    cut = data.draw(st.integers(0, len(raw)))
    junk = data.draw(st.binary(min_size=1, max_size=40))
    buf = io.BytesIO(_damage(raw, cut, junk) if data.draw(st.booleans()) else raw[:cut])
    buf.name = "damaged.mat"
    try:
        read_actuator(buf, qc=False)
    except (FormatError, UnitError):
        pass


@settings(max_examples=40, deadline=None)
@given(text=st.text(alphabet=" \t\r\n;,.0123456789eE+-x#:", max_size=200))
def test_random_headerless_text_through_a_profile(tmp_path_factory, text):
    from labdata.io.profile import parse_profile
    prof = parse_profile(b'[[files]]\nkind = "actuator"\nheader = false\n[files.columns]\n'
                         b'0 = "time_s"\n1 = "displacement_mm"\n2 = "force_N"\n', "p.toml")
    buf = io.BytesIO(text.encode())
    buf.name = "fuzz.txt"
    try:
        read_actuator(buf, qc=True, profile=prof)
    except (FormatError, UnitError):
        pass


_TOML_VALUES = (st.integers(-3, 5) | st.booleans() | st.floats(-10, 10, allow_nan=False)
                | st.text(alphabet="abx_{}:*.0123456789 ,;\t", max_size=12)
                | st.lists(st.text(alphabet="ab*.", max_size=4), max_size=3))


def _toml_value(v):
    import json
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) \
            + " }"
    return json.dumps(v)


@settings(max_examples=60, deadline=None)
@given(entry=st.dictionaries(
    st.sampled_from(("name", "glob", "kind", "format", "delimiter", "decimal", "header",
                     "skip_rows", "name_pattern", "columns", "meta", "meta_variables",
                     "bogus")),
    _TOML_VALUES | st.dictionaries(st.text(alphabet="0123abT_x[]:,.", min_size=1,
                                           max_size=6), _TOML_VALUES, max_size=3),
    max_size=6))
def test_random_profiles_are_a_profile_error_or_a_profile(entry):
    from labdata.io.profile import parse_profile
    text = "[[files]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in entry.items())
    try:
        parse_profile(text.encode(), "fuzz.toml")
    except FormatError as exc:
        assert str(exc).startswith("fuzz.toml: format profile: "), str(exc)
