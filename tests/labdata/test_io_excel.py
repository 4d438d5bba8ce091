"""Sieve results in Excel workbooks (openpyxl)."""
import numpy as np
import openpyxl
import pandas as pd
import pytest

from labdata.errors import FormatError, UnitError
from labdata.io import load, read_sieve, write_sieve
from labdata.records import SieveResult

KGF = 9.80665


def _rec():
    df = pd.DataFrame({"aperture_um": [2000.0, 850, 630, 590, 420, 300, 160, 75, 37, 0],
                       "retained_g": [0.41, 2.10, 3.05, 1.20, 5.33, 6.02, 9.40, 7.11, 4.05, 3.20]})
    return SieveResult(df, {"sample": "run-07", "wob_kn": 2.8862932279999995,
                            "compliance": "medium", "dry_mass_g": 41.87, "run": "07"})


@pytest.mark.parametrize("units", [None, {"wob": "kg", "aperture": "mm"}])
def test_round_trip(tmp_path, units):
    rec = _rec()
    back = load(write_sieve(rec, tmp_path / "s.xlsx", units=units))
    pd.testing.assert_frame_equal(back.data, rec.data, rtol=1e-13)
    assert back.meta.keys() == rec.meta.keys()
    assert back.meta["wob_kn"] == pytest.approx(rec.meta["wob_kn"], rel=1e-13)
    assert back.meta["run"] == "07"  # Excel text cell stays text
    assert back.provenance["format"] == "xlsx" and back.provenance["sheet"] == "sieve"


def test_hand_made_workbook(tmp_path):
    """Keys typed by hand ('# wob_kg:'), a cover sheet first, a blank cell = NaN."""
    wb = openpyxl.Workbook()
    wb.active.title = "cover"
    wb.active.append(["Cuttings of the medium runs"])
    ws = wb.create_sheet("run-07")
    ws.append(["# sample:", "run-07"])
    ws.append(["# wob_kg:", 294.32])
    ws.append(["# dry_mass_g:", 10.0])
    ws.append([])
    ws.append(["aperture_mm", "retained_g", "remark"])
    ws.append([2.0, 4.0, "coarse"])
    ws.append([0.85, None, None])
    ws.append([0, 5.9, "pan"])
    p = tmp_path / "h.xlsx"
    wb.save(p)
    rec = read_sieve(p)
    assert rec.provenance["sheet"] == "run-07"
    np.testing.assert_allclose(rec.data["aperture_um"], [2000.0, 850.0, 0.0], rtol=1e-15)
    assert np.isnan(rec.data["retained_g"].iloc[1])
    assert rec.data["remark"].iloc[0] == "coarse"
    assert rec.meta["wob_kn"] == pytest.approx(294.32 * KGF / 1000, rel=1e-15)


def test_non_numeric_cell_names_row(tmp_path):
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(["sample", "x"])
    ws.append(["aperture_um", "retained_g"])
    ws.append([2000, 1.0])
    ws.append([850, "lots"])
    p = tmp_path / "b.xlsx"
    wb.save(p)
    with pytest.raises(FormatError, match=r"b\.xlsx, line 4, channel 'retained_g': "
                                          r"non-numeric value 'lots'"):
        read_sieve(p)


def test_unknown_unit_in_header(tmp_path):
    wb = openpyxl.Workbook()
    wb.active.append(["aperture_um", "retained_oz2"])
    wb.active.append([1, 2])
    p = tmp_path / "u.xlsx"
    wb.save(p)
    with pytest.raises(UnitError, match=r"channel 'retained_oz2'.*unknown unit 'oz2'"):
        read_sieve(p)


def test_no_table_sheet(tmp_path):
    wb = openpyxl.Workbook()
    wb.active.append(["nothing", "here"])
    p = tmp_path / "n.xlsx"
    wb.save(p)
    with pytest.raises(FormatError, match=r"n\.xlsx: no sheet with a sieve table \(sheets: "
                                          r"\['Sheet'\]\).*'Sieve size \[mm\]'"):
        read_sieve(p)


def test_corrupt_workbook(tmp_path):
    p = tmp_path / "c.xlsx"
    p.write_bytes(b"PK\x03\x04" + b"\x00" * 100)
    with pytest.raises(FormatError, match=r"c\.xlsx: corrupt workbook"):
        read_sieve(p)
    q = tmp_path / "t.xlsx"
    q.write_text("aperture_um,retained_g\n")
    with pytest.raises(FormatError, match=r"t\.xlsx: not an Excel \.xlsx or OpenDocument \.ods workbook"):
        read_sieve(q)
