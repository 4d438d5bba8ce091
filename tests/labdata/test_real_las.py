"""The Volve 15/9-F-14 MWD logs (../shared/real/drilling/volve_f14, Equinor Volve data
licence; attribution: Equinor and the Volve licence partners) load in their native form.

Facts from the corpus README: one row each 0.1524 m, 8,082 / 3,530 / 6,378 rows over
1050-2282, 2250-2788, 2778-3750 m; SWOB in kkgf, TQA in kN.m written KMN; a malformed
header line in file 1; negative SWOB and TQA. The negative counts are compared with a
direct count by lasio on the raw file, the conversions with hand arithmetic on raw values.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REAL_DATA, needs_real

pytestmark = needs_real

VOLVE = REAL_DATA / "drilling" / "volve_f14"
ROOT = Path(__file__).resolve().parents[2]
STEP_M = 0.1524
FILES = [  # name, rows, top [m], base [m]
    ("WL_RAW_BHPR-GR-MECH_MWD_1.LAS", 8082, 1050.0, 2282.0),
    ("WL_RAW_BHPR-GR-MECH_MWD_2.LAS", 3530, 2250.0, 2788.0),
    ("WL_RAW_BHPR-GR-MECH_MWD_3.LAS", 6378, 2778.0, 3750.0),
]
KGF = 9.80665  # N, exact (NIST SP 811)


@pytest.fixture(scope="module")
def loaded():
    from labdata.io import load
    return {name: load(VOLVE / name) for name, *_ in FILES}


@pytest.fixture(scope="module")
def raw():
    lasio = pytest.importorskip("lasio")
    return {name: lasio.read(str(VOLVE / name)) for name, *_ in FILES}


@pytest.mark.parametrize("name, rows, top, base", FILES)
def test_rows_and_depth_range(loaded, name, rows, top, base):
    rec = loaded[name]
    assert rec.kind == "drilloff" and len(rec.data) == rows
    z_m = rec.data["depth_mm"].to_numpy() / 1e3
    # the README rounds the range to the metre: 0.5 m of rounding plus one row step
    assert z_m.min() == pytest.approx(top, abs=0.5 + STEP_M)
    assert z_m.max() == pytest.approx(base, abs=0.5 + STEP_M)
    # and the file's own STRT / STOP to the 0.1 mm of the depth values
    well = rec.provenance["las_well"]
    assert z_m.min() == pytest.approx(float(well["STRT"]), abs=1e-4)
    assert z_m.max() == pytest.approx(float(well["STOP"]), abs=1e-4)
    np.testing.assert_allclose(np.diff(z_m), STEP_M, atol=1e-6)
    # depth-indexed, no clock: said in provenance and QC
    assert "time_s" not in rec.data and rec.provenance["index"] == "depth_mm"
    assert any(f.code == "depth_indexed" for f in rec.qc)


def test_malformed_header_line_is_reported(loaded):
    rec = loaded["WL_RAW_BHPR-GR-MECH_MWD_1.LAS"]
    bad = [f for f in rec.qc if f.code == "las_header_line"]
    assert len(bad) == 1 and bad[0].severity == "warning"
    assert "2281.M" in bad[0].message and "2281.5804 : STOP INDEX" in bad[0].message
    assert bad[0].value == 9.0  # line 9 of the file
    lines = (VOLVE / FILES[0][0]).read_text().splitlines()
    assert lines[8].strip().startswith("2281.M")
    # the real STOP further down is kept
    assert float(rec.provenance["las_well"]["STOP"]) == pytest.approx(2281.5804)
    for name, *_ in FILES[1:]:
        assert not [f for f in loaded[name].qc if f.code == "las_header_line"]


@pytest.mark.parametrize("name", [f[0] for f in FILES])
@pytest.mark.parametrize("mnemonic, column", [("SWOB", "wob_kN"), ("TQA", "torque_Nm")])
def test_negative_wob_and_torque_masked_and_counted(loaded, raw, name, mnemonic, column):
    rec, las = loaded[name], raw[name]
    x = np.asarray(las[mnemonic], dtype=float)
    neg = x < 0  # NaN (the NULL) compares False
    assert neg.sum() > 0  # README: negative SWOB and TQA in the files
    flag, = [f for f in rec.qc if f.code == "masked_values" and f.channel == column]
    assert flag.value == neg.sum() and f"{int(neg.sum())} negative value(s)" in flag.message
    y = rec.data[column].to_numpy()
    assert np.isnan(y[neg]).all() and not (y[np.isfinite(y)] < 0).any()
    assert rec.provenance["masked"][mnemonic]["negative_rows"] == np.flatnonzero(neg).tolist()
    assert rec.provenance["masked"][mnemonic]["negative_raw"] == x[neg].tolist()
    # NaN only where the raw value was NULL or negative
    np.testing.assert_array_equal(np.isnan(y), np.isnan(x) | neg)


def test_readme_extremes_of_the_negatives(loaded):
    """README: negative SWOB and TQA down to -24 kkgf and -10 kN.m (file 1)."""
    m = loaded["WL_RAW_BHPR-GR-MECH_MWD_1.LAS"].provenance["masked"]
    assert min(m["SWOB"]["negative_raw"]) == pytest.approx(-24, abs=0.5)
    assert min(m["TQA"]["negative_raw"]) == pytest.approx(-10, abs=0.5)


@pytest.mark.parametrize("name", [f[0] for f in FILES])
def test_units_converted_by_hand(loaded, raw, name):
    rec, las = loaded[name], raw[name]
    d = rec.data
    for mn, col, factor in [("SWOB", "wob_kN", KGF),       # 1 kkgf = 9.80665 kN
                            ("TQA", "torque_Nm", 1e3),     # KMN = kN.m = 1000 N.m
                            ("ROP5", "rop_m_per_h", 1.0),  # M/HR, canonical
                            ("TFLO", "flow_gpm", 1 / 3.785411784),  # L/min -> US gal/min
                            ("SPPA", "spp_psi", 1e5 / 6894.757293168),  # bar -> psi
                            ("DEPT", "depth_mm", 1e3)]:
        x = np.asarray(las[mn], dtype=float)
        rows = np.flatnonzero(np.isfinite(x) & (x > 0))[[0, 10, 100, -1]]
        for i in rows:
            assert d[col].iloc[i] == pytest.approx(x[i] * factor, rel=1e-12), (mn, i)
        assert rec.provenance["las_mnemonics"][col] == mn
    assert rec.provenance["las_curves"]["TQA"] == "KMN"
    assert rec.provenance["las_curves"]["SWOB"] == "KKGF"


def test_curve_aliases_and_gamma_ray_names(loaded):
    """Curve order and gamma-ray names differ between the files; each maps to the same
    canonical columns with the original mnemonic in provenance."""
    gr = {"WL_RAW_BHPR-GR-MECH_MWD_1.LAS": "ARC_GR_UNC_RT",
          "WL_RAW_BHPR-GR-MECH_MWD_2.LAS": "ARC_GR_RT",
          "WL_RAW_BHPR-GR-MECH_MWD_3.LAS": "GRMA_ECO_RT"}
    for name, rec in loaded.items():
        cols = set(rec.data.columns)
        assert {"depth_mm", "wob_kN", "rpm", "torque_Nm", "rop_m_per_h", "flow_gpm",
                "spp_psi", "ecd_g_cm3", "downhole_speed_rpm", "stick_slip_rpm",
                "gamma_ray_gAPI", "shock_risk_idx"} <= cols, name
        assert rec.provenance["las_mnemonics"]["gamma_ray_gAPI"] == gr[name]
        assert rec.provenance["las_mnemonics"]["downhole_speed_rpm"] == "CRPM_RT"
        ecd = rec.data["ecd_g_cm3"].dropna()
        assert 1.0 < ecd.median() < 2.0  # a mud density in g/cm3 (SG)


def _main(capsys, *args):
    from reports.cli import main
    rc = main([str(a) for a in args])
    return rc, capsys.readouterr()


@pytest.mark.parametrize("name", [f[0] for f in FILES])
def test_cli_inspect(capsys, name):
    rc, out = _main(capsys, "inspect", VOLVE / name, "--json")
    assert rc == 0, out.err
    doc = json.loads(out.out)
    assert doc["failures"] == []
    rec, = doc["records"]
    assert rec["kind"] == "drilloff" and rec["format"] == "las"
    # channels with their units in the names
    assert {"depth_mm", "wob_kN", "rpm", "torque_Nm", "rop_m_per_h", "flow_gpm",
            "spp_psi"} <= set(rec["channels"])
    assert "masked_values" in {f["code"] for f in rec["qc"]}


def test_cli_drilloff_all_three(capsys):
    rc, out = _main(capsys, "drilloff", *[VOLVE / n for n, *_ in FILES], "--json",
                    "--interval-m", "50", "--bit-diameter-mm", "215.9")
    assert rc == 0, out.err
    doc = json.loads(out.out)
    assert doc["steps"] == [] and len(doc["intervals"]) == 3
    for res, (name, rows, top, base) in zip(doc["intervals"], FILES):
        assert res["source"].endswith(name) and "depth-indexed" in res["reason"]
        assert res["interval_m"] == 50.0 and res["bit_diameter_mm"] == 215.9
        tab = res["rows"]
        assert sum(row["n_rows"] for row in tab) == rows
        assert tab[0]["depth_top_m"] <= top and tab[-1]["depth_base_m"] >= base - 0.5
        assert all(row["mse_torque"] == "surface" for row in tab)
        assert all(row["mse_MPa"] > 0 for row in tab if row["n_mse"])
    masked = sum(row["n_masked_wob"] for row in doc["intervals"][0]["rows"])
    assert masked == 259  # lasio's count of SWOB < 0 in file 1 (see the test above)


def test_cli_drilloff_text_says_what_it_did():
    """As a user runs it (a subprocess): exit 0, and the output says why intervals."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "reports.cli", "drilloff",
                        *[str(VOLVE / n) for n, *_ in FILES]],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    for name, *_ in FILES:
        assert (f"{VOLVE / name}: depth-indexed log (DEPT) with no time column" in r.stdout)
    assert r.stdout.count("analysed by 10 m depth interval instead of WOB steps") == 3
    assert r.stdout.count("MSE not computed (give --bit-diameter-mm)") == 3
