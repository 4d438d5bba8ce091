"""The lab text format: reading, unit conversion, round trips and every bad input."""
import hashlib
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from labdata.errors import FormatError, InputError, UnitError
from labdata.io import (load, read_actuator, read_drilloff, read_sieve, write_actuator,
                        write_drilloff, write_sieve)
from labdata.records import ActuatorRecord, DrillOffLog, SieveResult

DATA = Path(__file__).resolve().parents[1] / "data"
LBF_N = 4.4482216152605     # 1 lbf [N], exact by definition (0.45359237 kg x 9.80665)
KGF_N = 9.80665             # 1 kgf [N]


def _hand_table(path, skip):
    """Independent parse: numpy on the lines after ``skip`` metadata/header lines."""
    return np.loadtxt(path, delimiter=",", skiprows=skip)


def test_read_actuator_csv_values_meta_provenance():
    p = DATA / "actuator_good.csv"
    rec = read_actuator(p)
    ref = _hand_table(p, 10)
    assert isinstance(rec, ActuatorRecord)
    assert list(rec.data.columns) == ["time_s", "displacement_mm", "force_kN"]
    np.testing.assert_array_equal(rec.data.to_numpy(), ref)
    assert rec.meta == {"element": "spring", "rings": 6, "frequency_hz": 7.0,
                        "amplitude_mm": 1.5, "preload_kn": 15.0, "sample_rate_hz": 200.0,
                        "batch": "B-07", "temperature_c": 21.5}
    assert isinstance(rec.meta["rings"], int) and isinstance(rec.meta["frequency_hz"], float)
    prov = rec.provenance
    assert prov["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()
    assert prov["format"] == "csv" and prov["loader"].startswith("labdata.io")
    assert prov["original_columns"] == ["time_s", "displacement_mm", "force_kN"]
    assert prov["comments"] == ["operator note"]
    assert rec.qc == []


def test_units_converted_against_hand_values():
    p = DATA / "actuator_lbf_in.csv"
    rec = read_actuator(p)
    raw = _hand_table(p, 6)
    # 1000 lbf = 4.4482216152605 kN; 0.05 in = 1.27 mm
    assert rec.meta["preload_kn"] == pytest.approx(4.4482216152605, rel=1e-15)
    assert rec.meta["amplitude_mm"] == pytest.approx(1.27, rel=1e-15)
    assert "preload_lbf" not in rec.meta
    np.testing.assert_allclose(rec.data["time_s"], raw[:, 0] / 1000, rtol=1e-15)
    np.testing.assert_allclose(rec.data["displacement_mm"], raw[:, 1] * 25.4, rtol=1e-15)
    np.testing.assert_allclose(rec.data["force_kN"], raw[:, 2] * LBF_N / 1000, rtol=1e-15)
    # extra known quantity: temperature F -> C, (68 F - 32) x 5/9 = 20 C
    assert rec.data["temperature_C"].iloc[0] == pytest.approx(20.0, abs=1e-12)
    assert rec.provenance["original_units"]["force_lbf"] == "lbf"
    assert rec.provenance["column_map"]["displacement_in"] == "displacement_mm"


def test_drilloff_wob_kg_is_kilogram_force():
    rec = read_drilloff(DATA / "drilloff_good.csv")
    assert isinstance(rec, DrillOffLog)
    assert rec.data["wob_kN"].iloc[0] == pytest.approx(30 * KGF_N / 1000, rel=1e-15)
    assert rec.data["wob_kN"].iloc[-1] == pytest.approx(60 * KGF_N / 1000, rel=1e-15)
    assert rec.meta["run"] == "run-03" and rec.meta["cutters"] == 2
    assert rec.name == "run-03"


def test_sieve_meta_wob_kg_to_kn():
    rec = read_sieve(DATA / "sieve_good.csv")
    assert isinstance(rec, SieveResult)
    assert rec.meta["wob_kn"] == pytest.approx(294.32 * KGF_N / 1000, rel=1e-14)
    assert rec.data["retained_g"].sum() == pytest.approx(41.87, abs=1e-9)
    assert rec.data["aperture_um"].iloc[-1] == 0.0  # the pan is kept as aperture 0


def test_load_detects_kind_from_header():
    assert load(DATA / "actuator_good.csv").kind == "actuator"
    assert load(DATA / "drilloff_good.csv").kind == "drilloff"
    assert load(DATA / "sieve_good.csv").kind == "sieve"


def test_missing_values_are_nan_not_dropped():
    rec = read_actuator(DATA / "actuator_missing_values.csv")
    assert len(rec.data) == 400
    assert rec.data["force_kN"].isna().sum() == 2
    assert rec.data["force_kN"].iloc[[5, 6]].isna().all()  # file lines 16-17 = rows 5-6
    flags = [f for f in rec.qc if f.code == "nan_run"]
    assert flags and flags[0].channel == "force_kN" and flags[0].value == 2


def test_buffers_are_accepted():
    text = (DATA / "actuator_good.csv").read_text()
    a = read_actuator(io.StringIO(text))
    b = read_actuator(io.BytesIO(text.encode()))
    pd.testing.assert_frame_equal(a.data, b.data)
    assert a.provenance["sha256"] == hashlib.sha256(text.encode()).hexdigest()


# --- bad input: one test per failure -----------------------------------------------------

@pytest.mark.parametrize("name, error, pattern", [
    ("empty.csv", FormatError, r"empty\.csv: empty file"),
    ("garbage.csv", FormatError, r"garbage\.csv: binary data"),
    ("only_metadata.csv", FormatError, r"no header row"),
    ("actuator_truncated.csv", FormatError,
     r"actuator_truncated\.csv, line 410: row has 2 field\(s\), the header has 3"),
    ("actuator_bad_cell.csv", FormatError,
     r"line 21, channel 'force_kN': non-numeric value '12\.3x'"),
    ("actuator_unknown_unit.csv", UnitError, r"channel 'force_lbs'.*unknown unit 'lbs'"),
    ("actuator_missing_column.csv", FormatError, r"missing required column\(s\) force_kN"),
    ("actuator_rate_mismatch.csv", FormatError,
     r"inconsistent metadata: sample_rate_hz = 1000 Hz .* 200 Hz"),
    ("actuator_bad_meta.csv", FormatError,
     r"line 5: metadata 'preload_kn' must be a number .* got 'heavy'"),
])
def test_bad_actuator_files(name, error, pattern):
    with pytest.raises(error, match=pattern):
        read_actuator(DATA / name)


def test_unknown_unit_is_also_a_format_error_with_the_place():
    with pytest.raises(FormatError) as exc:
        read_actuator(DATA / "actuator_unknown_unit.csv")
    assert exc.value.channel == "force_lbs" and exc.value.line == 10


def test_wrong_dimension_unit_refused():
    text = "time_s,displacement_mm,force_mm\n0,1,2\n0.1,1,2\n"
    with pytest.raises(UnitError, match=r"'mm' is a length unit, expected force"):
        read_actuator(io.StringIO(text))


def test_missing_depth_column():
    with pytest.raises(FormatError, match=r"missing required column\(s\) depth_mm"):
        read_drilloff(DATA / "drilloff_no_depth.csv")


def test_long_row_names_line():
    text = "# element: x\ntime_s,displacement_mm,force_kN\n0,1,2\n0.1,1,2,9\n"
    with pytest.raises(FormatError, match=r"line 4: wrong number of fields"):
        read_actuator(io.StringIO(text))


def test_duplicate_and_conflicting_columns():
    with pytest.raises(FormatError, match=r"duplicate column name\(s\) force_kN"):
        read_actuator(io.StringIO("time_s,force_kN,force_kN,displacement_mm\n0,1,2,3\n"))
    with pytest.raises(FormatError, match=r"'force_kN' and 'force_N' are both 'force_kN'"):
        read_actuator(io.StringIO("time_s,force_kN,force_N,displacement_mm\n0,1,2,3\n"))


def test_duplicate_metadata_key():
    with pytest.raises(FormatError, match=r"line 2: metadata key 'rings' given twice"):
        read_actuator(io.StringIO("# rings: 1\n# rings: 2\ntime_s,displacement_mm,force_kN\n"
                                  "0,1,2\n"))


def test_header_without_rows():
    with pytest.raises(FormatError, match=r"no data rows"):
        read_actuator(io.StringIO("# rings: 1\ntime_s,displacement_mm,force_kN\n"))


def test_unknown_kind():
    with pytest.raises(FormatError, match=r"cannot tell the record kind"):
        load_text = io.StringIO("a,b\n1,2\n")
        from labdata.io.textformat import parse_text
        parse_text(load_text)


# --- round trips -------------------------------------------------------------------------

def _actuator(rng, n=1000):
    t = np.arange(n) / 1000.0
    df = pd.DataFrame({"time_s": t, "displacement_mm": 1.5 * np.sin(2 * np.pi * 7 * t),
                       "force_kN": 15 + rng.normal(0, 0.1, n),
                       "velocity_mm_s": rng.normal(0, 3, n)})
    df.loc[17, "force_kN"] = np.nan
    meta = {"element": "rubber", "rings": 4, "frequency_hz": 7.0, "amplitude_mm": 1.5,
            "preload_kn": 10.0, "sample_rate_hz": 1000.0, "batch": "007", "fixture_mass_kg": 1.2,
            "channel_skew_s": 1e-4, "note": "a, b: c", "flag": True}
    return ActuatorRecord(df, meta)


@pytest.mark.parametrize("units", [None, {"force": "lbf", "displacement": "in",
                                          "preload": "lbf", "velocity": "in_s", "time": "ms"}])
def test_actuator_csv_round_trip(tmp_path, rng, units):
    rec = _actuator(rng)
    p = write_actuator(rec, tmp_path / "a.csv", units=units)
    back = read_actuator(p)
    pd.testing.assert_frame_equal(back.data, rec.data, check_exact=units is None, rtol=1e-13)
    assert back.meta.keys() == rec.meta.keys()
    for k, v in rec.meta.items():
        assert back.meta[k] == pytest.approx(v, rel=1e-13) if isinstance(v, float) else \
            back.meta[k] == v


def test_drilloff_and_sieve_csv_round_trip(tmp_path, rng):
    t = np.arange(200) * 0.5
    d = DrillOffLog(pd.DataFrame({"time_s": t, "depth_mm": 0.1 * t, "wob_kN": np.full(200, 2.94),
                                  "rpm": 300 - 0.1 * t, "torque_Nm": rng.normal(5, 0.1, 200),
                                  "operator": ["jb"] * 200}),
                    {"run": "run-01", "compliance": "strong", "cutters": 2, "ucs_mpa": 46.0})
    back = read_drilloff(write_drilloff(d, tmp_path / "d.csv", units={"wob": "kg"}))
    pd.testing.assert_frame_equal(back.data, d.data, rtol=1e-13)
    assert "wob_kg" in (tmp_path / "d.csv").read_text().splitlines()[4]
    s = SieveResult(pd.DataFrame({"aperture_um": [2000.0, 850.0, 0.0],
                                  "retained_g": [1.0, 2.0, 3.0]}),
                    {"sample": "s1", "wob_kn": 2.0, "dry_mass_g": 6.0})
    back = read_sieve(write_sieve(s, tmp_path / "s.txt", units={"wob": "kg"}))
    pd.testing.assert_frame_equal(back.data, s.data)
    assert back.meta["wob_kn"] == pytest.approx(2.0, rel=1e-15)


def test_writer_refuses_bad_arguments(tmp_path, rng):
    rec = _actuator(rng)
    with pytest.raises(InputError, match=r"suffix '\.xyz' not in"):
        write_actuator(rec, tmp_path / "a.xyz")
    with pytest.raises(InputError, match=r"units: unknown quantity 'forcee'"):
        write_actuator(rec, tmp_path / "a.csv", units={"forcee": "N"})
    with pytest.raises(InputError, match=r"expected a drilloff record"):
        write_drilloff(rec, tmp_path / "a.csv")
    bad = ActuatorRecord(rec.data, {"a:b": 1})
    with pytest.raises(InputError, match=r"metadata key 'a:b' cannot be written"):
        write_actuator(bad, tmp_path / "a.csv")


# --- property tests ----------------------------------------------------------------------

_KEY = st.from_regex(r"[a-z][a-z0-9]{0,6}x_[a-z0-9]{1,5}", fullmatch=True)
_VAL = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                 st.floats(allow_nan=False, allow_infinity=False),
                 st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs", "Cc"]),
                         max_size=12))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(meta=st.dictionaries(_KEY, _VAL, max_size=6),
       values=st.lists(st.tuples(st.floats(-1e6, 1e6, allow_nan=False),
                                 st.floats(allow_nan=True, allow_infinity=False, width=64)),
                       min_size=1, max_size=30))
def test_text_round_trip_property(tmp_path_factory, meta, values):
    n = len(values)
    df = pd.DataFrame({"time_s": np.arange(n, dtype=float) * 0.01,
                       "displacement_mm": [v[0] for v in values],
                       "force_kN": [v[1] for v in values]})
    rec = ActuatorRecord(df, dict(meta))
    p = tmp_path_factory.mktemp("rt") / "r.csv"
    back = read_actuator(write_actuator(rec, p), qc=False)
    pd.testing.assert_frame_equal(back.data, df, check_exact=True)
    assert back.meta == meta


def test_a_carriage_return_inside_the_header_is_a_format_error():
    # found by hypothesis (6.177, pandas 3.1): the C parser ends the header at the lone
    # CR and read one column where the header split gave two
    with pytest.raises(FormatError, match=r"header row has 2 fields but the table parser "
                                          r"read 1"):
        read_actuator(io.BytesIO(b"\x01\r,\x02"), qc=False)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300))
@example(b"\x01\r,\x02")
def test_random_bytes_give_format_error_or_record(data):
    try:
        read_actuator(io.BytesIO(data), qc=False)
    except (FormatError, UnitError):
        pass


@settings(max_examples=60, deadline=None)
@given(st.text(alphabet="#:,.\n-e0123456789 abcfmkNs_", max_size=200))
def test_random_text_gives_format_error_or_record(text):
    body = "time_s,displacement_mm,force_kN\n" + text
    try:
        rec = read_actuator(io.StringIO(body), qc=False)
    except (FormatError, UnitError):
        return
    assert list(rec.data.columns)[:3] == ["time_s", "displacement_mm", "force_kN"]
    assert all(rec.data[c].dtype == float for c in ("displacement_mm", "force_kN"))


def test_nan_metadata_round_trip(tmp_path):
    rec = ActuatorRecord(pd.DataFrame({"time_s": [0.0, 1.0], "displacement_mm": [0.0, 1.0],
                                       "force_kN": [1.0, 2.0]}), {"temp_x": math.nan})
    back = read_actuator(write_actuator(rec, tmp_path / "n.csv"), qc=False)
    assert math.isnan(back.meta["temp_x"])


def test_counts_must_be_integers():
    with pytest.raises(FormatError, match=r"line 1: metadata 'rings' must be an integer count, "
                                          r"got 'six'"):
        read_actuator(io.StringIO("# rings: six\ntime_s,displacement_mm,force_kN\n0,1,2\n"))


def test_unknown_unit_in_metadata_key():
    with pytest.raises(UnitError, match=r"line 2: metadata 'preload_lbs': unknown unit 'lbs'"):
        read_actuator(io.StringIO("# rings: 1\n# preload_lbs: 3\ntime_s,displacement_mm,force_kN"
                                  "\n0,1,2\n"))


def test_content_sniffing_for_unknown_suffix(tmp_path):
    from labdata.io import detect_kind
    p = tmp_path / "rig_export.dat"
    p.write_bytes((DATA / "labview_comma_2seg.lvm").read_bytes())
    assert detect_kind(p) == "actuator"
    assert load(p).provenance["format"] == "lvm"
    q = tmp_path / "notes.xyz"
    q.write_text("hello\n")
    with pytest.raises(FormatError, match=r"notes\.xyz: unrecognised file \(suffix '\.xyz'\)"):
        load(q)


def test_empty_quantity_metadata_is_none():
    rec = read_actuator(io.StringIO("# preload_lbf:\ntime_s,displacement_mm,force_kN\n0,1,2\n"),
                        qc=False)
    assert rec.meta == {"preload_kn": None}


# --- what real lab PCs write: separators, comma decimals, BOM, CRLF ----------------------

def _lab_rows(n=300):
    """time [s], displacement [mm], force [kN] as exact decimal strings (the reference)."""
    t = [f"{i / 200:.3f}" for i in range(n)]
    x = [f"{1.5 * np.sin(2 * np.pi * 7 * i / 200):.5f}" for i in range(n)]
    f = [f"{15 + 0.5 * np.cos(2 * np.pi * 7 * i / 200):.5f}" for i in range(n)]
    ref = np.array([[float(a), float(b), float(c)] for a, b, c in zip(t, x, f)])
    return t, x, f, ref


@pytest.mark.parametrize("sep, decimal, fmt", [
    (";", ",", "ssv"),   # a European Excel export
    (";", ".", "ssv"),
    ("\t", ",", "tsv"),
    ("\t", ".", "tsv"),
    ("   ", ".", "wsv"),  # MATLAB save -ascii / Fortran columns
    (" ", ",", "wsv"),
])
@pytest.mark.parametrize("bom, newline", [(b"", "\n"), (b"\xef\xbb\xbf", "\r\n")])
def test_separators_decimal_marks_bom_and_crlf(sep, decimal, fmt, bom, newline):
    t, x, f, ref = _lab_rows()
    head = f"# element: spring{newline}# sample_rate_hz: 200{newline}"
    names = sep.join(["time_s", "displacement_mm", "force_kN"])
    rows = newline.join(sep.join(c.replace(".", decimal) for c in r) for r in zip(t, x, f))
    raw = bom + (head + names + newline + rows + newline).encode()
    buf = io.BytesIO(raw)
    buf.name = "export.txt"
    rec = read_actuator(buf)
    np.testing.assert_array_equal(rec.data[["time_s", "displacement_mm", "force_kN"]]
                                  .to_numpy(), ref)
    assert rec.meta == {"element": "spring", "sample_rate_hz": 200.0}
    assert rec.provenance["format"] == fmt
    assert rec.provenance.get("decimal", ".") == decimal
    assert list(rec.data.columns) == ["time_s", "displacement_mm", "force_kN"]


def test_comma_decimal_mixed_with_points_is_refused_with_the_place():
    text = "time_s;displacement_mm;force_kN\n0,0;1,5;2,5\n0,1;1.5;2,5\n"
    with pytest.raises(FormatError, match=r"decimal marks: '0,0' on line 2 but '1\.5' on line "
                                          r"3; one file, one decimal mark"):
        read_actuator(io.StringIO(text))


def test_first_data_row_longer_than_the_header_is_refused_not_shifted():
    # pandas silently took the extra first field as a row index and shifted every column
    text = "time_s,displacement_mm,force_kN\n0,1,2,3\n1,2,3,4\n2,3,4,5\n"
    with pytest.raises(FormatError, match=r"line 2: a data row has more fields than the 3 "
                                          r"column name\(s\).*would be lost"):
        read_actuator(io.StringIO(text))


def test_whitespace_short_row_is_a_truncation_with_its_line():
    text = "time_s displacement_mm force_kN\n0 1 2\n0.1 1 2\n0.2 1\n0.3 1 2\n"
    with pytest.raises(FormatError, match=r"line 4: row has 2 field\(s\), the first row has 3"):
        read_actuator(io.StringIO(text))


def test_headerless_file_says_to_use_a_profile():
    with pytest.raises(FormatError, match=r"line 2: the first row after the metadata holds "
                                          r"numbers.*headerless file.*format profile"):
        read_actuator(io.StringIO("# rings: 2\n0.0  1.0  2.0\n0.1  1.1  2.1\n"))


@pytest.mark.parametrize("sep", ["\t", ",", ";"])
def test_a_separator_ending_every_row_is_not_a_column(sep):
    t, x, f, ref = _lab_rows(50)
    names = sep.join(["time_s", "displacement_mm", "force_kN"])
    rows = "".join(sep.join(r) + sep + "\r\n" for r in zip(t, x, f))
    rec = read_actuator(io.StringIO(names + "\r\n" + rows))
    np.testing.assert_array_equal(rec.data.to_numpy(), ref)
    assert rec.provenance["trailing_separator"] is True
    # one row with a real extra value is still refused
    bad = rows.replace(f"{sep}\r\n", f"{sep}9\r\n", 1)
    with pytest.raises(FormatError, match=r"line 2: a data row has more fields"):
        read_actuator(io.StringIO(names + "\r\n" + bad))
