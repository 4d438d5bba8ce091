"""LAS 2.0 drill-off logs via lasio: mnemonics, LAS units, time/depth indexing."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from labdata.errors import FormatError, UnitError
from labdata.io import load, read_drilloff, write_drilloff
from labdata.records import DrillOffLog

DATA = Path(__file__).resolve().parents[1] / "data"
LBF = 4.4482216152605  # N
FT = 0.3048            # m


def test_time_indexed_log_mnemonics_and_units():
    rec = read_drilloff(DATA / "drilloff_time.las")
    d = rec.data
    assert rec.provenance["format"] == "las" and rec.provenance["las_index"] == "TIME"
    np.testing.assert_array_equal(d["time_s"], np.arange(10.0))
    # DBTM [FT]: 100 ft = 30480 mm
    assert d["depth_mm"].iloc[0] == pytest.approx(100 * FT * 1000, rel=1e-15)
    # WOB [KLBF]: 5 klbf = 22.2411080763 kN
    assert d["wob_kN"].iloc[0] == pytest.approx(5 * LBF, rel=1e-15)
    # TQA [KFT.LBF]: 1.5 kft.lbf = 1.5e3 x 0.3048 x 4.4482216152605 N m = 2033.727 N m
    assert d["torque_Nm"].iloc[0] == pytest.approx(1.5e3 * FT * LBF, rel=1e-15)
    # ROP [FT/HR]: 36 ft/h = 10.9728 m/h
    assert d["rop_m_per_h"].iloc[0] == pytest.approx(36 * FT, rel=1e-15)
    assert d["spp_psi"].iloc[0] == 1500.0 and d["flow_gpm"].iloc[0] == 250.0
    assert d["rpm"].iloc[3] == 123.0
    # an unmapped curve is kept with its unit; the LAS NULL is NaN, not -999.25
    assert np.isnan(d["gamma_ray_gAPI"].iloc[4]) and d["gamma_ray_gAPI"].iloc[0] == 80.0
    assert rec.provenance["las_mnemonics"]["gamma_ray_gAPI"] == "GR"
    assert rec.provenance["las_mnemonics"]["wob_kN"] == "WOB"
    # ~Parameter metadata converted (1.378 in = 35.0012 mm); non-standard ~Well items kept
    assert rec.meta["bit_diameter_mm"] == pytest.approx(1.378 * 25.4, rel=1e-15)
    assert rec.meta["cutters"] == 2 and rec.meta["compliance"] == "medium"
    assert rec.meta["rig"] == "BENCH-2"
    assert rec.provenance["las_well"]["WELL"] == "RUN-05" and rec.meta["well"] == "RUN-05"


def test_depth_indexed_log_with_etim():
    rec = read_drilloff(DATA / "drilloff_depth_etim.las")
    d = rec.data
    np.testing.assert_allclose(d["time_s"], np.arange(8) * 0.5 * 60, rtol=1e-15)  # ETIM [min]
    np.testing.assert_allclose(d["depth_mm"], (1000 + np.arange(8) * 0.1) * 1000, rtol=1e-12)
    np.testing.assert_allclose(d["wob_kN"], 80 + np.arange(8.0))        # SWOB [KN]
    np.testing.assert_allclose(d["torque_Nm"], (2.0 + 0.1 * np.arange(8)) * 1000, rtol=1e-12)
    assert list(d.columns[:3]) == ["time_s", "depth_mm", "wob_kN"]


def test_depth_indexed_log_without_time_is_a_drilloff_record():
    """An MWD field log is indexed by depth and has no clock: time is optional there,
    and the record says so (provenance and an info QC flag)."""
    rec = read_drilloff(DATA / "drilloff_depth_notime.las")
    d = rec.data
    assert "time_s" not in d
    np.testing.assert_allclose(d["depth_mm"], (1000 + np.arange(8) * 0.1) * 1000, rtol=1e-12)
    np.testing.assert_allclose(d["wob_kN"], 80 + np.arange(8.0))
    assert rec.provenance["index"] == "depth_mm" and rec.provenance["las_index"] == "DEPT"
    flag = next(f for f in rec.qc if f.code == "depth_indexed")
    assert flag.severity == "info" and "time is optional" in flag.message
    assert flag.value == pytest.approx(100.0)  # 0.1 m step in mm


def test_log_indexed_by_neither_time_nor_depth_is_refused(tmp_path):
    p = tmp_path / "idx.las"
    text = (DATA / "drilloff_depth_notime.las").read_text()
    p.write_text(text.replace(" DEPT .M : depth", " IDX .M : sample index\n DEPT .M : depth")
                 .replace("\n1000.", "\n7 1000."))
    with pytest.raises(FormatError, match=r"channel 'IDX': time is required: this log is "
                                          r"indexed by 'IDX' and has no TIME or ETIM curve"):
        read_drilloff(p)


def test_truncated_las_names_line():
    with pytest.raises(FormatError, match=r"line 31: data row has 3 value\(s\), the log has 5"):
        read_drilloff(DATA / "drilloff_truncated.las")


def test_unknown_las_unit(tmp_path):
    p = tmp_path / "u.las"
    text = (DATA / "drilloff_depth_etim.las").read_text()
    p.write_text(text.replace("SWOB .KN", "SWOB .FURLONG"))
    with pytest.raises(UnitError, match=r"channel 'SWOB'.*unknown unit 'FURLONG'"):
        read_drilloff(p)


def test_not_las(tmp_path):
    p = tmp_path / "x.las"
    p.write_text("hello\n")
    with pytest.raises(FormatError, match=r"x\.las, line 1: not a LAS file"):
        read_drilloff(p)


@pytest.mark.parametrize("units", [None, {"wob": "kg", "depth": "in", "torque": "ftlb",
                                          "rop": "ft_per_h", "time": "min"}])
def test_round_trip(tmp_path, rng, units):
    t = np.arange(300) * 0.2
    df = pd.DataFrame({"time_s": t, "depth_mm": 0.05 * t, "wob_kN": np.where(t < 30, 1.5, 2.9),
                       "rpm": rng.normal(300, 2, 300), "torque_Nm": rng.normal(5, 0.2, 300),
                       "vibration_mm": rng.normal(0, 0.01, 300), "bhp_psi": np.full(300, 14.7),
                       "flow_gpm": np.full(300, 2.0), "rop_m_per_h": np.full(300, 0.18),
                       "spp_psi": np.full(300, 30.0), "temperature_C": 20 + 0.01 * t})
    df.loc[10, "rpm"] = np.nan
    rec = DrillOffLog(df, {"run": "run-07", "bit_diameter_mm": 35.0, "cutters": 2,
                           "compliance": "strong", "rated_rpm": 300.0, "ucs_mpa": 46.0,
                           "batch": "007", "note": "a: b"})
    p = write_drilloff(rec, tmp_path / "r.las", units=units)
    back = load(p)
    pd.testing.assert_frame_equal(back.data, df, rtol=1e-13)
    assert back.meta == rec.meta


def test_mnemonic_preference(tmp_path):
    """DMEA (measured hole depth) before DBTM (bit depth) in the file: DBTM is the depth,
    DMEA is kept as an extra column in its own unit."""
    text = (DATA / "drilloff_time.las").read_text()
    text = text.replace(" DBTM .FT : bit depth\n", " DMEA .M : hole depth\n DBTM .FT : bit depth\n")
    head, body = text.split("~A\n")
    lines = [" ".join([ln.split()[0], "12.5"] + ln.split()[1:]) for ln in body.splitlines()]
    p = tmp_path / "pref.las"
    p.write_text(head + "~A\n" + "\n".join(lines) + "\n")
    rec = read_drilloff(p, qc=False)
    assert rec.data["depth_mm"].iloc[0] == pytest.approx(100 * FT * 1000, rel=1e-15)
    assert rec.data["dmea_m"].iloc[0] == 12.5


RIG_LAS = """~Version Information
 VERS.             2.0 : CWLS log ASCII standard - Version 2.0
 WRAP.             NO  : One line per depth step
 ~Well Information Block
 STRT  .M           1000.0000  :START INDEX
   1000.M           1000.4572 : STOP INDEX
 STEP  .M              0.1524  :STEP
 NULL  .              -999.25  :NULL VALUE
   WELL.            15/9-X : WELL
 STOP  .M      1000.4572     :STOP Depth
 ~Curve Information Block
 DEPT        .M                 :Bit Depth
 ROP5        .M/HR              : 5ft ROP
 SWOB        .KKGF              : Surface Weight on Bit
 TQA         .KMN               : SRF STOR
 RPM         .RPM               : SRF SRPM
 TFLO        .LPM               : Total Pump Flow
 SPPA        .BAR               : SRF PUMPRS
 ATMP        .DEGC              : Annular Temperature
 ~A    DEPT  ROP5  SWOB  TQA  RPM  TFLO  SPPA  ATMP
 1000.0000  -999.25  -23.5  16.0  60.0  3000.0  70.0  -999.25
 1000.1524  10.0  5.0  -2.5  61.0  3100.0  71.0  40.0
 1000.3048  12.0  6.0  8.0  -999.25  3100.0  72.0  -5.0
 1000.4572  14.0  7.0  9.0  62.0  3200.0  73.0  41.0
"""


def _rig(tmp_path, text=RIG_LAS):
    p = tmp_path / "rig.las"
    p.write_bytes(text.replace("\n", "\r\n").encode())  # rigs write CRLF
    return p


def test_rig_log_as_it_comes(tmp_path):
    """Indented section markers, CRLF, a malformed STOP line, vendor units, NULLs and
    negative WOB / torque, as in the Volve MWD logs."""
    rec = read_drilloff(_rig(tmp_path))
    d = rec.data
    assert len(d) == 4 and "time_s" not in d
    # the malformed line is reported with its line number and skipped
    bad = [f for f in rec.qc if f.code == "las_header_line"]
    assert len(bad) == 1 and bad[0].severity == "warning" and bad[0].value == 6.0
    assert "'1000.M           1000.4572 : STOP INDEX'" in bad[0].message
    assert "the mnemonic '1000' is a number" in bad[0].message
    assert rec.provenance["las_well"]["STOP"] == "1000.4572"
    # vendor units by hand: 1 kkgf = 9.80665 kN, 1 KMN = 1 kN.m = 1000 N.m,
    # 1 L/min = 1/3.785411784 US gal/min, 1 bar = 1e5 / 6894.757293168 psi
    assert d["wob_kN"].iloc[1] == pytest.approx(5.0 * 9.80665, rel=1e-14)
    assert d["torque_Nm"].iloc[0] == pytest.approx(16.0e3, rel=1e-14)
    assert d["flow_gpm"].iloc[0] == pytest.approx(3000.0 / 3.785411784, rel=1e-12)
    assert d["spp_psi"].iloc[0] == pytest.approx(70.0e5 / 6894.757293168, rel=1e-12)
    assert d["rop_m_per_h"].iloc[1] == 10.0 and d["annulus_temperature_C"].iloc[1] == 40.0
    # NULL -> NaN; negative WOB and torque masked and counted; a negative temperature is a
    # temperature, kept
    assert np.isnan(d["rop_m_per_h"].iloc[0]) and np.isnan(d["rpm"].iloc[2])
    assert np.isnan(d["wob_kN"].iloc[0]) and np.isnan(d["torque_Nm"].iloc[1])
    assert d["annulus_temperature_C"].iloc[2] == -5.0
    masked = {f.channel: f for f in rec.qc if f.code == "masked_values"}
    assert set(masked) == {"wob_kN", "torque_Nm"}
    assert masked["wob_kN"].value == 1.0 and "min -23.5 KKGF" in masked["wob_kN"].message
    m = rec.provenance["masked"]["SWOB"]
    assert m["negative_rows"] == [0] and m["negative_raw"] == [-23.5]
    assert rec.provenance["las_mnemonics"] == {
        "depth_mm": "DEPT", "rop_m_per_h": "ROP5", "wob_kN": "SWOB", "torque_Nm": "TQA",
        "rpm": "RPM", "flow_gpm": "TFLO", "spp_psi": "SPPA", "annulus_temperature_C": "ATMP"}
    assert rec.meta["well"] == "15/9-X"


def test_sentinel_masked_whatever_the_null(tmp_path):
    text = RIG_LAS.replace("-999.25  :NULL VALUE", "-9999  :NULL VALUE")
    rec = read_drilloff(_rig(tmp_path, text), qc=True)
    assert np.isnan(rec.data["rop_m_per_h"].iloc[0])
    assert np.isnan(rec.data["annulus_temperature_C"].iloc[0])
    f = next(f for f in rec.qc if f.code == "masked_values" and f.channel == "rop_m_per_h")
    assert "1 sentinel value(s) (-999.25)" in f.message


def test_malformed_curve_line_is_an_error(tmp_path):
    text = RIG_LAS.replace(" TFLO        .LPM", " 3100        .LPM")
    with pytest.raises(FormatError, match=r"rig\.las, line 17: malformed ~Curve line "
                                          r"'3100        \.LPM.*the mnemonic '3100' is a number"):
        read_drilloff(_rig(tmp_path, text))


def test_vendor_spellings_of_the_unit_table(tmp_path):
    text = RIG_LAS.replace(".KKGF", ".KLB").replace(".KMN", ".KFT.LBF").replace(
        ".LPM", ".GAL/MIN").replace(".BAR", ".KPA").replace(".M/HR", ".FT/H").replace(
        ".DEGC", ".DEGF")
    d = read_drilloff(_rig(tmp_path, text)).data
    assert d["wob_kN"].iloc[1] == pytest.approx(5.0 * 4.4482216152605, rel=1e-14)
    assert d["torque_Nm"].iloc[0] == pytest.approx(16.0e3 * 0.3048 * 4.4482216152605, rel=1e-14)
    assert d["flow_gpm"].iloc[0] == 3000.0
    assert d["spp_psi"].iloc[0] == pytest.approx(70.0e3 / 6894.757293168, rel=1e-12)
    assert d["rop_m_per_h"].iloc[1] == pytest.approx(10.0 * 0.3048, rel=1e-14)
    assert d["annulus_temperature_C"].iloc[1] == pytest.approx((40.0 - 32) / 1.8, rel=1e-12)


def test_time_log_keeps_its_negative_values(tmp_path):
    """Off bottom a time log's zero load reads +- noise: negatives stay (QC negative_wob
    judges an offset); only the sentinels are masked."""
    text = (DATA / "drilloff_time.las").read_text()
    head, body = text.split("~A\n")
    rows = [ln.split() for ln in body.splitlines() if ln.strip()]
    rows[0][2] = "-0.02"       # WOB [KLBF] noise around zero
    rows[1][8] = "-999.0"      # a sentinel in GR other than the NULL
    p = tmp_path / "neg.las"
    p.write_text(head + "~A\n" + "\n".join(" ".join(r) for r in rows) + "\n")
    rec = read_drilloff(p)
    assert rec.data["wob_kN"].iloc[0] == pytest.approx(-0.02 * LBF, rel=1e-12)
    assert np.isnan(rec.data["gamma_ray_gAPI"].iloc[1])
    assert set(rec.provenance["masked"]) == {"GR"}
    assert [f.channel for f in rec.qc if f.code == "masked_values"] == ["gamma_ray_gAPI"]
    assert "depth_indexed" not in {f.code for f in rec.qc}


def test_depth_indexed_round_trip(tmp_path):
    rec = read_drilloff(_rig(tmp_path))
    back = read_drilloff(write_drilloff(rec, tmp_path / "back.las", units={"wob": "kkgf"}))
    pd.testing.assert_frame_equal(back.data, rec.data, rtol=1e-13)
    assert back.provenance["index"] == "depth_mm" and back.provenance["las_index"] == "DBTM"


def test_depth_index_and_a_preferred_bit_depth(tmp_path):
    """Indexed by DEPT with a DBTM curve too: depth-indexed, depth_mm is the bit depth."""
    text = RIG_LAS.replace(" ROP5        .M/HR", " DBTM        .M                 : bit depth\n"
                           " ROP5        .M/HR").replace("~A    DEPT  ROP5", "~A    DEPT  DBTM  ROP5")
    lines = text.split("\n")
    for i, ln in enumerate(lines):
        if ln.startswith(" 1000.") and "." in ln.split()[0]:
            parts = ln.split()
            lines[i] = " ".join([parts[0], str(float(parts[0]) - 0.5)] + parts[1:])
    rec = read_drilloff(_rig(tmp_path, "\n".join(lines)))
    assert rec.provenance["index"] == "depth_mm"
    assert rec.data["depth_mm"].iloc[0] == pytest.approx(999.5e3)
    assert rec.data["dept_m"].iloc[0] == 1000.0
