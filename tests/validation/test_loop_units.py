"""Unit-aware tables: a drill-off table in US field units runs like the same table in SI.

The reference is the SI table itself: converting lbf -> kN, ft/h -> m/h and in -> mm
(exact factors of `labdata.units`) must give the same held-out errors, converted
back (RMSE in ft/h = RMSE in m/h / 0.3048), to the round-off of the fits (rel 1e-6).
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from labdata.errors import FormatError
from reports.validation.study import virtual_step_table
from reports.validation.tables import complete_rom_columns, normalise_units
from reports.validation_cli import loop_report

LBF_N = 4.4482216152605
FT_M = 0.3048
REPO = Path(__file__).resolve().parents[2]
SI_COLUMNS = ["run", "run_order", "compliance", "wob_kN", "wob_sd_kN", "rop_m_per_h",
              "rop_se_m_per_h", "rpm", "rated_rpm", "bit_diameter_mm", "ucs_mpa", "cutters",
              "cum_depth_m", "bhp_psi", "flow_gpm"]


def _field(tab):
    field = tab.copy()
    field["wob_lbf"] = tab["wob_kN"] * 1e3 / LBF_N
    field["rop_ft_per_h"] = tab["rop_m_per_h"] / FT_M
    field["rop_se_ft_per_h"] = tab["rop_se_m_per_h"] / FT_M
    field["bit_diameter_in"] = tab["bit_diameter_mm"] / 25.4
    field["wob_sd_lbf"] = tab["wob_sd_kN"] * 1e3 / LBF_N
    return field.drop(columns=["wob_kN", "rop_m_per_h", "rop_se_m_per_h", "bit_diameter_mm",
                               "wob_sd_kN"])


@pytest.fixture(scope="module")
def tables(tmp_path_factory, calibration):
    """One campaign with hold-down and its calibration campaigns, in SI and in field units."""
    tab = virtual_step_table(31_001, ("bhp_holddown",))[SI_COLUMNS].copy()
    tab["back_rake_deg"] = 20.0
    cal = calibration[SI_COLUMNS]
    d = tmp_path_factory.mktemp("units")
    tab.to_csv(d / "si.csv", index=False)
    _field(tab).to_csv(d / "field.csv", index=False)
    cal.to_csv(d / "cal_si.csv", index=False)
    _field(cal).to_csv(d / "cal_field.csv", index=False)
    return d


def test_field_units_give_the_si_errors_converted(tables):
    si, field = tables / "si.csv", tables / "field.csv"
    r_si, _ = loop_report(si, calibration=tables / "cal_si.csv")
    r_f, t_f = loop_report(field, calibration=tables / "cal_field.csv")
    assert type(r_f.initial_model).__name__ == "BitRockROM"  # the default model: the ROM
    assert r_si.found == r_f.found == ["bhp_holddown"]
    d_si, d_f = r_si.to_dict(), r_f.to_dict()
    assert d_si["error_unit"] == "m_per_h" and d_f["error_unit"] == "ft_per_h"
    for key in ("error_initial", "error_final"):
        for m in ("rmse", "mae", "max"):
            assert d_f[key][m] * FT_M == pytest.approx(d_si[key][m], rel=1e-6), (key, m)
        np.testing.assert_allclose(np.array(d_f[key]["rmse_ci"]) * FT_M, d_si[key]["rmse_ci"],
                                   rtol=1e-6)
    # the model saw SI: the converted columns equal the SI table's to round-off
    np.testing.assert_allclose(t_f["wob_kN"], pd.read_csv(si)["wob_kN"], rtol=1e-12)
    assert "ft_per_h" in r_f.summary() and "wob_lbf -> wob_kN" in r_f.summary()
    # --target may name the column as read
    r_t, _ = loop_report(field, target="rop_ft_per_h", calibration=tables / "cal_field.csv")
    assert r_t.to_dict()["error_final"]["rmse"] == pytest.approx(d_f["error_final"]["rmse"])


def test_cli_field_table_json_states_units(tables):
    out = subprocess.run([sys.executable, "-m", "reports.cli", "loop",
                          str(tables / "field.csv"), "--json"], capture_output=True, text=True, cwd=REPO,
                         env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "Warning" not in out.stderr
    d = json.loads(out.stdout)
    assert d["error_unit"] == "ft_per_h" and d["error_initial"]["unit"] == "ft_per_h"
    assert d["iterations"][0]["error_before"]["unit"] == "ft_per_h"
    assert {c["original"] for c in d["units"]["conversions"]} >= {"wob_lbf", "rop_ft_per_h",
                                                                  "bit_diameter_in"}


def test_normalise_units_by_hand():
    t = pd.DataFrame({"wob_klbf": [10.0], "rop_ft_h": [30.0], "cutter_diameter_in": [0.5],
                      "back_rake_deg": [20.0], "bhp_bar": [10.0], "temp_F": [212.0],
                      "batch": ["A"], "cum_depth_m": [1.5], "tool_damping_N_s_m": [2e3]})
    o, rep = normalise_units(t)
    assert o.loc[0, "wob_kN"] == pytest.approx(10 * LBF_N)          # 44.48 kN
    assert o.loc[0, "rop_m_per_h"] == pytest.approx(30 * FT_M)      # 9.144 m/h
    assert o.loc[0, "cutter_diameter_mm"] == pytest.approx(12.7)
    assert o.loc[0, "bhp_psi"] == pytest.approx(145.0377, rel=1e-6)  # 10 bar
    assert o.loc[0, "temp_C"] == pytest.approx(100.0)
    # metric columns of unknown quantities and unitless ones are kept as read
    for c in ("back_rake_deg", "batch", "cum_depth_m", "tool_damping_N_s_m"):
        assert c in o.columns
    assert {r["original"]: r["factor"] for r in rep}["temp_F"] is None  # offset unit


def test_bad_unit_column_names_file_and_row():
    t = pd.DataFrame({"wob_lbf": ["1000", "heavy"], "rop_ft_per_h": [1.0, 2.0]})
    with pytest.raises(FormatError, match=r"field\.csv.*'wob_lbf'.*'heavy'.*row 2"):
        normalise_units(t, "field.csv")


def test_missing_rom_columns_are_assumed_and_said():
    t = pd.DataFrame({"wob_kN": [1.0, 2.0], "rop_m_per_h": [1.0, 2.0], "rpm": [80.0, 79.0]})
    o, notes = complete_rom_columns(t)
    assert list(o["compliance"]) == ["rigid", "rigid"]
    np.testing.assert_array_equal(o["rated_rpm"], t["rpm"])
    assert len(notes) == 4 and any("rigid" in n for n in notes)
