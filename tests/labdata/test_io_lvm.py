"""LabVIEW LVM files: LabVIEW-style files (comma decimals, segments, no X column) and
round trips through `write_lvm`."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from labdata.errors import FormatError
from labdata.io import load, read_actuator, write_actuator
from labdata.io.lvm import read_lvm, write_lvm
from labdata.records import ActuatorRecord

DATA = Path(__file__).resolve().parents[1] / "data"
FS = 200.0


def _truth(t):
    return 1.5 * np.sin(2 * np.pi * 7 * t), 15 + 2 * np.sin(2 * np.pi * 7 * t + 0.4)


def test_labview_comma_decimal_two_segments():
    rec = read_actuator(DATA / "labview_comma_2seg.lvm")
    assert rec.provenance["format"] == "lvm" and rec.provenance["lvm_segments"] == 2
    assert len(rec.data) == 40
    t = rec.data["time_s"].to_numpy()
    np.testing.assert_allclose(t, np.arange(40) / FS, atol=1e-9)  # X_Value, 7 digits
    x, f = _truth(t)
    np.testing.assert_allclose(rec.data["displacement_mm"], x, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(rec.data["force_kN"], f, rtol=1e-6)
    assert rec.meta["sample_rate_hz"] == pytest.approx(FS)  # 1 / Delta_X
    assert rec.provenance["from_format"] == ["sample_rate_hz"]
    assert "Comment" not in rec.data.columns  # empty LabVIEW comment column dropped


def test_labview_without_x_column_units_from_y_unit_label():
    rec = read_actuator(DATA / "labview_noxcol.lvm")
    t = rec.data["time_s"].to_numpy()
    np.testing.assert_allclose(t, np.arange(30) / FS, rtol=1e-6, atol=1e-12)  # X0 + i Delta_X
    x, f = _truth(t)
    # channel "Displacement" [in] and "Load" [lbf]: converted to mm and kN
    np.testing.assert_allclose(rec.data["displacement_mm"], x * 25.4, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(rec.data["force_kN"], f * 4.4482216152605e-3, rtol=1e-6)
    assert rec.provenance["original_columns"] == ["time_s", "displacement_in", "force_lbf"]


@pytest.mark.parametrize("decimal", [".", ","])
def test_round_trip(tmp_path, rng, decimal):
    t = np.arange(500) / 1000.0
    df = pd.DataFrame({"time_s": t, "displacement_mm": np.sin(2 * np.pi * 7 * t),
                       "force_kN": rng.normal(10, 1, 500)})
    df.loc[3, "force_kN"] = np.nan
    rec = ActuatorRecord(df, {"element": "spring", "rings": 6, "frequency_hz": 7.0,
                              "amplitude_mm": 1.0, "preload_kn": 10.0, "sample_rate_hz": 1000.0,
                              "batch": "07", "ok": True})
    p = write_lvm(rec, tmp_path / "r.lvm", units={"force": "N"}, decimal=decimal)
    assert (tmp_path / "r.lvm").read_text().startswith("LabVIEW Measurement")
    back = read_lvm(p)
    pd.testing.assert_frame_equal(back.data, df, rtol=1e-13)
    assert back.meta == rec.meta


def test_write_actuator_dispatches_lvm(tmp_path, rng):
    df = pd.DataFrame({"time_s": np.arange(50) / 100.0, "displacement_mm": rng.normal(size=50),
                       "force_kN": rng.normal(size=50)})
    p = write_actuator(ActuatorRecord(df, {"sample_rate_hz": 100.0}), tmp_path / "x.lvm")
    assert load(p).provenance["format"] == "lvm"


def test_truncated_lvm_names_line():
    with pytest.raises(FormatError, match=r"labview_truncated\.lvm, line 43: row has 2 field"):
        read_lvm(DATA / "labview_truncated.lvm")


def test_not_an_lvm(tmp_path):
    p = tmp_path / "x.lvm"
    p.write_text("hello\tworld\n")
    with pytest.raises(FormatError, match=r"x\.lvm, line 1: not an LVM file"):
        read_lvm(p)


def test_lvm_without_channel_header(tmp_path):
    text = (DATA / "labview_comma_2seg.lvm").read_text()
    p = tmp_path / "h.lvm"
    p.write_text(text.split("***End_of_Header***")[0] + "***End_of_Header***\t\n")
    with pytest.raises(FormatError, match=r"no channel header"):
        read_lvm(p)


def test_lvm_bad_description_json(tmp_path):
    text = (DATA / "labview_comma_2seg.lvm").read_text()
    p = tmp_path / "d.lvm"
    p.write_text(text.replace("Operator\tlab\n", "Operator\tlab\nDescription\tbitrock-meta {bad\n"))
    with pytest.raises(FormatError, match=r"bitrock-meta is not valid JSON"):
        read_lvm(p)


def test_lvm_non_numeric_cell(tmp_path):
    text = (DATA / "labview_comma_2seg.lvm").read_text().splitlines(True)
    text[25] = text[25].split("\t")[0] + "\tabc\t1,0\n"
    p = tmp_path / "c.lvm"
    p.write_text("".join(text))
    with pytest.raises(FormatError, match=r"c\.lvm, line 26, channel 'displacement_mm': "
                       r"non-numeric value 'abc'"):
        read_lvm(p)


MULTI_ABSOLUTE = """LabVIEW Measurement\t
Separator\tTab
Decimal_Separator\t.
Multi_Headings\tYes
X_Columns\tMulti
Time_Pref\tAbsolute
***End_of_Header***\t
\t
Channels\t2\t
Samples\t3\t3\t
Y_Unit_Label\tmm\tN\t
X_Dimension\tTime\tTime\t
X0\t3.635662921500000E+9\t3.635662921500000E+9\t
Delta_X\t0.001000\t0.001000\t
***End_of_Header***\t
X_Value\tPosition\tX_Value\tLoad\tComment
3635662921.500\t0.1\t3635662921.500\t100
3635662921.501\t0.2\t3635662921.501\t200
3635662921.502\t0.3\t3635662921.502\t300
"""


def test_multi_x_columns_absolute_time():
    import io
    rec = read_lvm(io.StringIO(MULTI_ABSOLUTE), qc=False)
    np.testing.assert_allclose(rec.data["time_s"], [0.0, 0.001, 0.002], atol=1e-6)
    np.testing.assert_allclose(rec.data["force_kN"], [0.1, 0.2, 0.3], rtol=1e-15)  # N -> kN
    assert rec.meta["lvm_x0_s"] == pytest.approx(3635662921.5)
    assert list(rec.data.columns) == ["time_s", "displacement_mm", "force_kN"]


def test_duplicate_channel_names():
    import io
    text = MULTI_ABSOLUTE.replace("X_Value\tPosition\tX_Value\tLoad",
                                  "X_Value\tLoad\tX_Value\tLoad")
    with pytest.raises(FormatError, match=r"line 16, channel 'Load': duplicate channel name"):
        read_lvm(io.StringIO(text))


def test_lvm_missing_rows_against_samples(tmp_path):
    lines = (DATA / "labview_comma_2seg.lvm").read_text().splitlines(True)
    p = tmp_path / "short.lvm"
    p.write_text("".join(lines[:-6]))  # last segment loses 5 of its 20 rows
    with pytest.raises(FormatError, match=r"segment 2: the header declares 20 samples, the "
                                          r"data has 15 rows"):
        read_lvm(p)


def test_lvm_zero_delta_x(tmp_path):
    text = (DATA / "labview_noxcol.lvm").read_text()
    p = tmp_path / "z.lvm"
    p.write_text(text.replace("Delta_X\t5.000000E-03\t5.000000E-03", "Delta_X\t0\t0"))
    with pytest.raises(FormatError, match=r"Delta_X = 0.0 s is not a positive"):
        read_lvm(p)
