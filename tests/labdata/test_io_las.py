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
    assert np.isnan(d["gr_GAPI"].iloc[4]) and d["gr_GAPI"].iloc[0] == 80.0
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


def test_depth_indexed_log_without_time_is_refused():
    with pytest.raises(FormatError, match=r"channel 'DEPT': time is required: this log is "
                                          r"indexed by 'DEPT' and has no TIME or ETIM curve"):
        read_drilloff(DATA / "drilloff_depth_notime.las")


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
