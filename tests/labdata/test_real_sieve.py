"""The NGI sieve workbook of the measured corpus, read in place.

``../shared/real/sieve/ngi/LabResults.xlsx`` (MIT; norwegian-geotechnical-institute/
sieve_analyses, laboratory/LabResults.xlsx; Erharter et al., NGI and TU Graz): 3 soils,
10 size curves, percent passing on 13 sieves from 90 to 0.063 mm, dry masses, and the
lab's d10, d30, d60, Cc, Cu, computed in the sheet by ``FORECAST.LINEAR`` over the two
bracketing sieves and printed with 3 decimals (number format ``0.000``).

The reference values here are read from the sheet's cells with openpyxl directly,
independently of the loader. Tolerance: the lab's formula is the same two-point line
as ``interpolation="linear"``, so the values agree to round-off (1e-12 relative); the
issue asks for agreement to the printed precision, checked as printed strings.
"""
import json
import os
import subprocess
import sys
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

import numpy as np
import openpyxl
import pytest

from labdata.analysis.cuttings import percent_passing, sieve_table
from labdata.io import load, read_sieve, read_sieve_workbook
from tests.conftest import REAL_DATA, needs_real

NGI = REAL_DATA / "sieve" / "ngi" / "LabResults.xlsx"
ROOT = Path(__file__).resolve().parents[2]
# sheet rows of the lab's values (column B names them) and our column for each
LAB_ROWS = {19: ("d10", "d10_mm"), 20: ("d30", "d30_mm"), 21: ("d60", "d60_mm"),
            22: ("Cc", "cc"), 23: ("Cu", "cu")}
SIEVES_MM = [90, 63, 45, 31.5, 16, 8, 4, 2, 1, 0.5, 0.25, 0.125, 0.063]

pytestmark = needs_real


def _printed(v, decimals=3):
    """As Excel prints a number with format 0.000 (half away from zero)."""
    return str(Decimal(repr(float(v))).quantize(Decimal(1).scaleb(-decimals), ROUND_HALF_UP))


@pytest.fixture(scope="module")
def sheet():
    """The lab's values straight from the cells: names, curves, dry masses, d-values."""
    ws = openpyxl.load_workbook(NGI, data_only=True)["Sheet1"]
    cols = range(3, 13)  # C..L
    names = [ws.cell(3, c).value for c in cols]
    assert ws.cell(3, 2).value == "Sieve size Ø [mm]"
    assert [ws.cell(r, 2).value for r in range(4, 17)] == SIEVES_MM
    curves = {n: {ws.cell(r, 2).value: ws.cell(r, c).value for r in range(4, 17)
                  if ws.cell(r, c).value is not None} for n, c in zip(names, cols)}
    lab = {}
    for r, (label, key) in LAB_ROWS.items():
        assert ws.cell(r, 2).value == label
        for n, c in zip(names, cols):
            cell = ws.cell(r, c)
            assert cell.number_format == "0.000"  # the printed precision: 3 decimals
            lab.setdefault(n, {})[key] = cell.value
    dry = {n: ws.cell(17, c).value for n, c in zip(names, cols)}
    return {"names": names, "curves": curves, "lab": lab, "dry": dry}


@pytest.fixture(scope="module")
def records():
    return read_sieve_workbook(NGI)


def test_the_workbook_gives_ten_curves_of_three_soils(records, sheet):
    assert [r.name for r in records] == sheet["names"]
    assert len(records) == 10
    assert {r.name.split(" (")[0][:6] for r in records} == {"Soil A", "Soil B", "Soil C"}
    for r in records:
        assert r.provenance["layout"] == "columns"
        assert r.provenance["layout_values"] == "passing"
        assert "inferred" in r.provenance["detected"]
        assert r.provenance["sheet"] == "Sheet1"
        assert r.provenance["sha256"] == \
            "7b8abce50235039bfe2a786aba355851ea0a0f4f367f5c5015d6e9d6bd8bd150"  # MANIFEST.json
        assert r.meta["dry_mass_g"] == sheet["dry"][r.name]
        # percent passing exactly as in the cells, coarsest first, the pan added at 0 %
        curve = sheet["curves"][r.name]
        d = r.data[r.data["aperture_um"] > 0]
        np.testing.assert_allclose(d["aperture_um"], [s * 1000 for s in curve], rtol=1e-15)
        assert d["passing_pct"].tolist() == list(curve.values())
        # retained masses derived from the dry mass, and they add up to it
        assert r.provenance["derived_columns"] == ["retained_g"]
        assert r.data["retained_g"].sum() == pytest.approx(r.meta["dry_mass_g"], rel=1e-12)
        assert r.ok and not [f for f in r.qc if f.severity != "info"]
    # all 13 sieves of the README, from 90 to 0.063 mm, are used by some curve
    used = sorted({a for r in records for a in r.data["aperture_um"] if a > 0}, reverse=True)
    np.testing.assert_allclose(used, [s * 1000 for s in SIEVES_MM], rtol=1e-15)
    soil_c = records[8]
    assert soil_c.provenance["empty_cells"][-1] == "K16"  # 0.063 mm not reported for soil C
    assert soil_c.data["aperture_um"].iloc[-2] == 125.0


def test_d_values_equal_the_labs_to_printed_precision(records, sheet):
    table = sieve_table([percent_passing(r) for r in records])
    assert set(table["interpolation"]) == {"linear"}
    n = 0
    for _, row in table.iterrows():
        for key, lab in sheet["lab"][row["sample"]].items():
            assert _printed(row[key]) == _printed(lab), (row["sample"], key)
            assert row[key] == pytest.approx(lab, rel=1e-12)
            n += 1
    assert n == 50
    # a hand check: Soil A (ISO) d10 between 0.063 mm (4.97 %) and 0.125 mm (22.32 %)
    d10 = 0.063 + (10 - 4.97) / (22.32 - 4.97) * (0.125 - 0.063)
    assert table["d10_mm"].iloc[0] == pytest.approx(d10, rel=1e-12)
    assert _printed(d10) == "0.081"
    # the lab's values are also kept in the record, read from the sheet's cells
    assert records[0].meta["lab_d10_mm"] == sheet["lab"]["Soil A (ISO)"]["d10_mm"]
    assert records[0].provenance["lab_values"]["lab_d10_mm"]["cell"] == "C19"


def test_log_interpolation_is_an_option_and_differs(records, sheet):
    table = sieve_table([percent_passing(r) for r in records], interpolation="log")
    assert set(table["interpolation"]) == {"log"}
    diff = [abs(row["d10_mm"] - sheet["lab"][row["sample"]]["d10_mm"])
            for _, row in table.iterrows()]
    assert max(diff) > 1e-3  # the lab's numbers are the linear reading, not the semi-log one


def test_read_sieve_and_load_give_the_first_sample_flagged():
    rec = read_sieve(NGI)
    assert rec.name == "Soil A (ISO)"
    assert load(NGI).name == "Soil A (ISO)"
    flag = next(f for f in rec.qc if f.code == "sieve_more_samples")
    assert flag.severity == "info" and "10 samples" in flag.message


def test_bitrock_sieve_cli_reports_all_ten(sheet):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-m", "reports.cli", "sieve", str(NGI), "--json"],
                         capture_output=True, text=True, env=env, timeout=300, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    samples = out["samples"]
    assert [s["sample"] for s in samples] == sheet["names"]
    for s in samples:
        assert s["interpolation"] == "linear"
        for key, lab in sheet["lab"][s["sample"]].items():
            assert _printed(s[key]) == _printed(lab), (s["sample"], key)
    assert len(out["lab_comparison"]) == 50 and all(c["agree"] for c in out["lab_comparison"])


def test_bitrock_sieve_text_output(capsys, sheet):
    from reports.cli import main
    assert main(["sieve", str(NGI)]) == 0
    out = capsys.readouterr().out
    assert "linear interpolation of percent passing against size" in out
    assert "50 of 50 lab values agree (printed to 3 decimals" in out
    lab = sheet["lab"]["Soil C"]
    # Soil C's d10 is 0.5625 mm: printed 0.563, as the spreadsheet shows it
    assert _printed(lab["d10_mm"]) == "0.563"
    line = next(ln for ln in out.splitlines()
                if ln.split()[:2] == ["Soil", "C"] and "(" not in ln and " / " in ln)
    assert "0.563 / 0.563" in line and line.rstrip().split()[-2] == "yes"


def test_bitrock_sieve_on_the_folder_with_log_interpolation(capsys):
    """The folder (workbook + README + LICENSE): every sample of the workbook, and the
    semi-log reading, chosen by option, is reported as such and does not match the lab."""
    from reports.cli import main
    assert main(["sieve", str(NGI.parent), "--interpolation", "log", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["samples"]) == 10
    assert {s["interpolation"] for s in out["samples"]} == {"log"}
    assert not any(c["agree"] for c in out["lab_comparison"])
