"""Sieve workbooks in the common layouts (labdata.io.sieve_sheets), written here by pandas'
openpyxl and odf writers and by openpyxl: round trips, layout detection, errors, QC."""
import numpy as np
import openpyxl
import pandas as pd
import pytest

from labdata.analysis.cuttings import characteristic_sizes, percent_passing, sieve_table
from labdata.errors import FormatError
from labdata.io import read_sieve, read_sieve_workbook, write_sieve
from labdata.io.ods import read_sieve_ods
from labdata.io.sieve_sheets import cell_name

SIZES_MM = [4.0, 2.0, 1.0, 0.5, 0.25, 0.125, 0.063]
S1 = [100.0, 97.5, 80.25, 52.0, 30.5, 12.75, 4.5]
S2 = [100.0, 90.0, 70.0, 45.0, 21.0, 8.0, 2.0]


def _wide(units=("%", "%"), dry=(250.0, 120.0), extra_rows=True):
    """A passing sheet as a lab types it: title, a size column, samples side by side."""
    rows = [["Grain size analysis, percent passing" if units[0] is None else "Project X",
             None, None],
            [None, None, None],
            ["Sieve size [mm]", f"S1 [{units[0]}]" if units[0] else "S1",
             f"S2 [{units[1]}]" if units[1] else "S2"]]
    rows += [[s, a, b] for s, a, b in zip(SIZES_MM, S1, S2)]
    if dry is not None:
        rows.append(["Dry mass [g]", dry[0], dry[1]])
    if extra_rows:
        rows.append(["d60 [mm]", 0.47, 0.62])
        rows.append(["Operator", "AB", "CD"])
    return pd.DataFrame(rows)


def _book(path, rows, title=None):
    """An openpyxl workbook of ``rows`` (a lab's hand-made sheet)."""
    wb = openpyxl.Workbook()
    if title:
        wb.active.title = title
    for r in rows:
        wb.active.append(r)
    wb.save(path)
    return path


def _write(df, path):
    engine = "odf" if str(path).endswith(".ods") else "openpyxl"
    df.to_excel(path, engine=engine, header=False, index=False, sheet_name="gradation")
    return path


@pytest.mark.parametrize("suffix", [".xlsx", ".ods"])
def test_percent_passing_sheet_round_trips(tmp_path, suffix):
    p = _write(_wide(), tmp_path / f"lab{suffix}")
    recs = read_sieve_workbook(p)
    assert [r.name for r in recs] == ["S1", "S2"]
    first = (read_sieve_ods if suffix == ".ods" else read_sieve)(p)
    pd.testing.assert_frame_equal(first.data, recs[0].data)
    assert any(f.code == "sieve_more_samples" for f in first.qc)
    for rec, curve, dry in zip(recs, (S1, S2), (250.0, 120.0)):
        d = rec.data
        assert rec.provenance["format"] == suffix[1:]
        assert rec.provenance["layout"] == "columns"
        assert rec.provenance["layout_values"] == "passing"
        assert "unit 'pct' in header" in rec.provenance["detected"]
        np.testing.assert_allclose(d["aperture_um"], [s * 1000 for s in SIZES_MM] + [0],
                                   rtol=1e-15)
        assert d["passing_pct"].tolist() == curve + [0.0]
        # derived masses, by hand: dry x (P_coarser - P) / 100, top: 100 - P_top
        steps = np.diff(np.concatenate([[100.0], curve, [0.0]])) * -1
        np.testing.assert_allclose(d["retained_g"], dry * steps / 100, rtol=1e-13)
        assert rec.meta["dry_mass_g"] == dry
        assert rec.meta["operator"] in ("AB", "CD")
        assert rec.provenance["meta_cells"]["dry_mass_g"] in ("B11", "C11")
        assert rec.ok
    assert recs[0].meta["lab_d60_mm"] == 0.47
    # the Python API's D60 of S1, linear between 0.5 mm (52 %) and 1 mm (80.25 %)
    psd = percent_passing(recs[0])
    d60 = 0.5 + (60 - 52) / (80.25 - 52) * 0.5
    assert characteristic_sizes(psd, interpolation="linear")["d60_um"] == \
        pytest.approx(d60 * 1000, rel=1e-13)


def test_percent_passing_without_dry_mass_keeps_percent_only(tmp_path):
    p = _write(_wide(dry=None, extra_rows=False), tmp_path / "nodry.ods")
    rec = read_sieve_workbook(p)[0]
    assert "retained_g" not in rec.data
    assert rec.provenance["derived_columns"] == []
    assert any(f.code == "sieve_passing_only" and f.severity == "info" for f in rec.qc)
    t = sieve_table([percent_passing(rec)])
    assert np.isnan(t["dry_mass_g"].iloc[0]) and t["interpolation"].iloc[0] == "linear"
    assert np.isfinite(t["rr_x0_um"].iloc[0])  # fitted on the per-sieve percentages


def test_units_inferred_from_a_title_and_from_the_dry_mass(tmp_path):
    # no unit in the sample headers: the title cell names "percent passing"
    rec = read_sieve_workbook(_write(_wide(units=(None, None)), tmp_path / "t.xlsx"))[0]
    assert rec.provenance["layout_values"] == "passing"
    assert "title cell A1" in rec.provenance["detected"]
    # no title, no unit: the values do not add up to the dry mass -> percent passing
    df = _wide(units=(None, None))
    df.iloc[0, 0] = "Project X"
    rec = read_sieve_workbook(_write(df, tmp_path / "u.xlsx"))[0]
    assert rec.provenance["layout_values"] == "passing"
    assert "inferred" in rec.provenance["detected"]


def test_retained_masses_side_by_side_with_a_pan(tmp_path):
    p = _book(tmp_path / "m.xlsx", [["Aperture (µm)", "run 1 [g]", "run 2 [g]"],
                                    [2000, 0.5, 1.0], [850, 4.0, 3.0], [300, 10.0, 6.0],
                                    [75, 4.0, 8.0], ["pan", 1.5, 2.0],
                                    ["dry mass [g]", 20.0, 20.1]], title="masses")
    recs = read_sieve_workbook(p)
    assert [r.name for r in recs] == ["run 1", "run 2"]
    r1 = recs[0]
    assert r1.provenance["layout_values"] == "retained"
    assert r1.data["aperture_um"].tolist() == [2000, 850, 300, 75, 0]
    assert r1.data["retained_g"].tolist() == [0.5, 4.0, 10.0, 4.0, 1.5]
    psd = percent_passing(r1)
    # by hand: finer than 300 um = 4 + 1.5 of 20 g sieved
    assert psd.table["passing_pct"].iloc[2] == pytest.approx(5.5 / 20 * 100)
    assert not [f for f in r1.qc if f.severity != "info"]


def test_samples_as_rows(tmp_path):
    p = _book(tmp_path / "rows.xlsx", [["Sieve size [mm]"] + SIZES_MM + ["Dry mass [kg]"],
                                       ["S1 [%]"] + S1 + [0.25], ["S2 [%]"] + S2 + [0.12]])
    recs = read_sieve_workbook(p)
    assert [r.name for r in recs] == ["S1", "S2"]
    assert recs[0].provenance["layout"] == "rows"
    assert recs[1].provenance["header_cell"] == "A3"
    assert recs[1].meta["dry_mass_g"] == pytest.approx(120.0, rel=1e-12)
    assert recs[1].data["passing_pct"].tolist() == S2 + [0.0]


def test_excel_percent_cells_hold_fractions(tmp_path):
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(["Sieve [mm]", "S1 [%]"])
    for s, v in zip(SIZES_MM, S1):
        ws.append([s, v / 100])
        ws.cell(ws.max_row, 2).number_format = "0.00%"
    p = tmp_path / "pct.xlsx"
    wb.save(p)
    rec = read_sieve_workbook(p)[0]
    np.testing.assert_allclose(rec.data["passing_pct"], S1 + [0.0], rtol=1e-14)


def test_a_written_passing_record_reads_back(tmp_path):
    rec = read_sieve_workbook(_write(_wide(), tmp_path / "a.xlsx"))[0]
    back = read_sieve(write_sieve(rec, tmp_path / "back.xlsx"))
    assert back.provenance["layout"] == "long"
    assert back.provenance["derived_columns"] == ["retained_g"]
    pd.testing.assert_frame_equal(back.data[rec.data.columns], rec.data, rtol=1e-13)
    assert back.meta["lab_d60_mm"] == rec.meta["lab_d60_mm"]


def test_cell_names():
    assert [cell_name(0, 0), cell_name(2, 1), cell_name(9, 25), cell_name(0, 26)] == \
        ["A1", "B3", "Z10", "AA1"]


# --- bad layouts: file, sheet, cell and problem in the message -------------------------

def _bad(tmp_path, df, name="bad.xlsx"):
    return _write(df, tmp_path / name)


def test_non_numeric_value_names_the_cell(tmp_path):
    df = _wide()
    df.iloc[6, 1] = "lots"  # row 7, column B: S1 at 0.5 mm
    with pytest.raises(FormatError, match=r"bad\.xlsx: sheet 'gradation', cell B7: sample 'S1' "
                                          r"at 500 um: non-numeric value 'lots'"):
        read_sieve_workbook(_bad(tmp_path, df))


def test_no_unit_and_no_dry_mass_is_refused(tmp_path):
    df = _wide(units=(None, None), dry=None, extra_rows=False)
    df.iloc[0, 0] = "Project X"
    p = _bad(tmp_path, df, "amb.ods")
    with pytest.raises(FormatError, match=r"amb\.ods: sheet 'gradation', cell B3: cannot tell "
                                          r"whether sample 'S1' gives percent passing or "
                                          r"retained mass.*no dry mass row.*'S1 \[%\]'"):
        read_sieve_workbook(p)
    rec = read_sieve_workbook(p, layout="passing")[0]
    assert "layout='passing' given by the caller" in rec.provenance["detected"]


def test_wrong_unit_and_percent_retained_are_refused(tmp_path):
    with pytest.raises(FormatError, match=r"cell B3: sample header 'S1 \[mm\]' has unit 'mm' "
                                          r"\(length\)"):
        read_sieve_workbook(_bad(tmp_path, _wide(units=("mm", "%"))))
    df = _wide()
    df.iloc[2, 2] = "S2 retained [%]"
    with pytest.raises(FormatError, match=r"cell C3: percent retained .* is not supported"):
        read_sieve_workbook(_bad(tmp_path, df, "r.xlsx"))


def test_duplicate_size_and_uncached_formula(tmp_path):
    df = _wide()
    df.iloc[5, 0] = 2.0  # 1 mm typed as 2 mm again
    with pytest.raises(FormatError, match=r"cell A3: sieve size 2000 um appears twice"):
        read_sieve_workbook(_bad(tmp_path, df))
    # openpyxl stores formulas without a computed result
    p = _book(tmp_path / "f.xlsx", [["Sieve size [mm]", "S1 [%]"], [2, 100], [1, "=B2/2"]])
    with pytest.raises(FormatError, match=r"f\.xlsx: sheet 'Sheet', cell B3: sample 'S1' at "
                                          r"1000 um is a formula without a stored result"):
        read_sieve_workbook(p)


def test_non_monotonic_curve_is_flagged_not_refused(tmp_path):
    df = _wide()
    df.iloc[7, 1] = 55.0  # S1 at 0.25 mm: 55 %, more than the 52 % at 0.5 mm
    rec = read_sieve_workbook(_bad(tmp_path, df, "nm.xlsx"))[0]
    flag = next(f for f in rec.qc if f.code == "passing_not_monotonic")
    assert flag.severity == "warning" and flag.value == pytest.approx(3.0)
    assert "from 52 % at 500 um to 55 % at 250 um" in flag.message
    assert not any(f.code == "sieve_negative_mass" for f in rec.qc)
    t = sieve_table([percent_passing(rec)])
    assert t["best_model"].iloc[0] == "" and "no distribution fit" in t["warnings"].iloc[0]
    assert np.isfinite(t["d60_um"].iloc[0])


def test_out_of_range_percent_is_an_error_flag(tmp_path):
    df = _wide()
    df.iloc[4, 2] = 104.0
    rec = read_sieve_workbook(_bad(tmp_path, df, "oor.xlsx"))[1]
    assert any(f.code == "passing_out_of_range" and f.severity == "error" for f in rec.qc)
    assert not rec.ok


def test_two_blocks_side_by_side_and_a_gap(tmp_path):
    rows = [["Sieve [mm]", "S1 [%]", None, "Sieve [mm]", "T1 [%]"]]
    rows += [[s, a, None, s, b] for s, a, b in zip(SIZES_MM, S1, S2)]
    rows[4][1] = None  # S1 at 0.5 mm not reported: a gap inside the curve
    recs = read_sieve_workbook(_book(tmp_path / "two.xlsx", rows))
    assert [r.name for r in recs] == ["S1", "T1"]
    assert recs[1].provenance["block"]["size_label_cell"] == "D1"
    gap = next(f for f in recs[0].qc if f.code == "sieve_value_missing")
    assert gap.severity == "warning" and "B5" in gap.message
    assert 500.0 not in recs[0].data["aperture_um"].tolist()
    assert recs[0].provenance["unread_rows"] == []


def test_a_dry_mass_row_without_a_unit_names_the_cell(tmp_path):
    df = _wide()
    df.iloc[10, 0] = "Dry mass"
    with pytest.raises(FormatError, match=r"bad\.xlsx: sheet 'gradation', cell B11: row "
                                          r"'Dry mass'.*no unit suffix"):
        read_sieve_workbook(_bad(tmp_path, df))


def test_cli_refuses_an_ambiguous_sheet_and_takes_layout(tmp_path, capsys):
    from reports.cli import main
    df = _wide(units=(None, None), dry=None, extra_rows=False)
    df.iloc[0, 0] = "Project X"
    p = _bad(tmp_path, df, "amb.xlsx")
    assert main(["sieve", str(p)]) != 0
    err = capsys.readouterr().err
    assert "amb.xlsx: sheet 'gradation', cell B3: cannot tell" in err
    assert "Traceback" not in err
    assert main(["sieve", str(p), "--layout", "passing"]) == 0
    out = capsys.readouterr().out
    assert "D-values of 2 sample(s): linear interpolation" in out
