"""The loop on depth-indexed field logs: a synthetic log with a known hidden dependence,
and the Volve F-14 MWD logs (../shared/real/drilling/volve_f14, Equinor Volve data
licence; read in place with lasio).

LAS files go through the lab's reader (`labdata.io.read_las`): the masked counts per
curve are the reader's (its provenance), checked here against lasio's raw values and
against a hand-written log whose defects are counted by hand.

Synthetic reference (`reports.validation.study.synthetic_depth_log`, seeds 44000-44999):
ROP from the virtual lab's cutting law times exp(-3 (ECD - 1.30)), 5 % noise
correlated over 3 m. The generic factor is exp(beta z), z the ECD interval median in
standard units, so beta = -3 sd(ECD) exactly in the noise-free limit; tolerance 15 %
(the noise and the 5 m medians).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from labdata.errors import FormatError, InputError
from reports.validation.fieldlog import (_mechanism_words, depth_log_table, loop_field_log,
                                         mask_depth_log, read_depth_log)
from reports.validation.study import synthetic_depth_log
from reports.validation_cli import loop_report
from tests.conftest import REAL_DATA, needs_real

VOLVE = REAL_DATA / "drilling" / "volve_f14"
DATA = Path(__file__).resolve().parents[1] / "data"

# A rig's depth log, defects counted by hand: ROP5 1 NULL + 1 sentinel (-9999, not the
# NULL); SWOB 2 negatives; TQA 1 negative; ECD_ARC 1 negative (ECD cannot be negative);
# ATMP 1 NULL and a negative temperature (a temperature: kept); STOR a second torque
# curve (a response: left out); APRS_ARC the annulus pressure, CRPM_RT the downhole rpm.
RIG_LAS = """~Version Information
 VERS.             2.0 : CWLS log ASCII standard - Version 2.0
 WRAP.             NO  : One line per depth step
~Well Information Block
 STRT  .M           1000.0000  :START INDEX
 STOP  .M           1000.7620  :STOP INDEX
 STEP  .M              0.1524  :STEP
 NULL  .              -999.25  :NULL VALUE
 WELL  .            15/9-X     :WELL
~Curve Information Block
 DEPT        .M        :Bit Depth
 ROP5        .M/HR     :5ft ROP
 SWOB        .KKGF     :Surface Weight on Bit
 TQA         .KMN      :Surface torque
 STOR        .KMN      :Surface torque, second sensor
 RPM         .RPM      :Surface rpm
 ECD_ARC     .G/C3     :ECD
 APRS_ARC    .BAR      :Annular pressure
 CRPM_RT     .RPM      :Collar rpm
 ATMP        .DEGC     :Annular temperature
~A
1000.0000  -999.25  -23.5  16.0  16.1  60.0  1.30  250.0  80.0  -999.25
1000.1524    10.0     5.0  -2.5  -2.4  61.0 -0.10  251.0  81.0     40.0
1000.3048    12.0    -1.0   8.0   8.1  62.0  1.31  252.0  82.0     -5.0
1000.4572  -9999.0    7.0   9.0   9.1  63.0  1.32  253.0  83.0     41.0
1000.6096    14.0     8.0  10.0  10.1  64.0  1.33  254.0  84.0     42.0
1000.7620    15.0     9.0  11.0  11.1  65.0  1.34  255.0  85.0     43.0
"""


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "log.csv"
    synthetic_depth_log(44_000).to_csv(path, index=False)
    return path


def test_hidden_ecd_dependence_is_found(synthetic):
    log, prov = read_depth_log(synthetic)
    res, tab, rep = loop_field_log(log, diagnostics=False, n_boot=100)
    it = res.iterations[0]
    assert it.named == "ecd_g_cm3" and res.found == ["generic:ecd_g_cm3"]
    beta = it.size[0]["estimate"]
    assert beta == pytest.approx(-3.0 * tab["ecd_g_cm3"].std(ddof=0), rel=0.15)
    assert res.error_final.rmse < 0.6 * res.error_initial.rmse
    # masking is counted, not silent: exactly the defects the generator put in
    assert rep["masked"]["rop_m_per_h"]["sentinel"] == 30
    assert rep["masked"]["wob_kN"]["negative"] == 50
    # held-out groups are depth blocks of 50 m; 10 folds of whole blocks
    span = tab.groupby("run")["depth_top_m"].agg(lambda d: d.max() - d.min())
    assert (span < 50.0).all() and tab["run"].nunique() == rep["blocks"] == 12
    assert res.settings["n_folds"] == 10 and res.settings["target_gain"]
    assert "chip hold-down" in rep["note"] and "the sign agrees, credible" in rep["note"]
    # flow and spp arrived converted (L/min -> US gpm, bar -> psi)
    raw = synthetic_depth_log(44_000)
    assert log["flow_gpm"].iloc[0] == pytest.approx(raw["flow_L_min"].iloc[0] / 3.785411784)
    assert log["spp_psi"].iloc[0] == pytest.approx(raw["spp_bar"].iloc[0] * 14.503773773)


def test_wrong_sign_is_called_not_credible():
    """ROP rising with ECD (against chip hold-down): found, but the note says so."""
    res, _, rep = loop_field_log(synthetic_depth_log(44_003, hidden=-3.0), diagnostics=False,
                                 n_boot=50)
    assert res.iterations[0].named == "ecd_g_cm3"
    assert "fitted sign is the opposite: not credible" in rep["note"]


def test_effect_free_log_reports_nothing():
    res, _, _ = loop_field_log(synthetic_depth_log(44_001, hidden=0.0), diagnostics=False,
                               n_boot=50)
    assert res.found == [] and "none is forced" in res.conclusion


def test_cli_on_a_depth_log_csv(synthetic, capsys):
    from reports.cli import main
    assert main(["loop", str(synthetic), "--json"]) == 0
    out = capsys.readouterr()
    assert "Warning" not in out.err
    d = json.loads(out.out)
    assert d["named"] == ["ecd_g_cm3"] and d["error_unit"] == "m_per_h"
    assert d["settings"]["field_log"]["masked"]["wob_kN"]["negative"] == 50
    # a bad option is a message without traceback, exit 2
    assert main(["loop", str(synthetic), "--model", "poly8"]) == 2
    err = capsys.readouterr().err
    assert "runs with the rom model only" in err and "Traceback" not in err


def test_field_log_errors():
    log = synthetic_depth_log(44_002, length_m=100.0)
    with pytest.raises(InputError, match="depth block"):
        depth_log_table(log, block_m=50.0)          # 2 blocks of 50 m in 100 m
    with pytest.raises(InputError, match=r"no \['rpm'\]"):
        depth_log_table(log.drop(columns="rpm"))
    with pytest.raises(InputError, match="interval"):
        depth_log_table(log, interval_m=0.0)


def test_las_through_the_lab_reader_counts_by_hand(tmp_path):
    p = tmp_path / "rig.las"
    p.write_text(RIG_LAS)
    log, prov = read_depth_log(p)
    m = prov["masked"]
    assert m["rop_m_per_h"] == {"sentinel": 1, "negative": 0, "non_finite": 1}
    assert m["wob_kN"] == {"sentinel": 0, "negative": 2, "non_finite": 0}
    assert m["torque_Nm"] == {"sentinel": 0, "negative": 1, "non_finite": 0}
    assert m["ecd_g_cm3"] == {"sentinel": 0, "negative": 1, "non_finite": 0}
    assert m["annulus_temperature_C"] == {"sentinel": 0, "negative": 0, "non_finite": 1}
    assert log["annulus_temperature_C"].iloc[2] == -5.0
    # every NaN of the loop's log is one that was counted, and no other
    for c, k in m.items():
        assert int(log[c].isna().sum()) == sum(k.values()), c
    # canonical names of the one nomenclature, the original mnemonics kept
    assert prov["mnemonics"] == {
        "rop_m_per_h": "ROP5 [M/HR]", "wob_kN": "SWOB [KKGF]", "torque_Nm": "TQA [KMN]",
        "rpm": "RPM [RPM]", "ecd_g_cm3": "ECD_ARC [G/C3]", "bhp_psi": "APRS_ARC [BAR]",
        "downhole_speed_rpm": "CRPM_RT [RPM]", "annulus_temperature_C": "ATMP [DEGC]"}
    assert list(prov["curves_not_used"]) == ["stor_kNm"]
    # vendor units by hand: 1 kkgf = 9.80665 kN, 1 bar = 1e5 / 6894.757293168 psi
    assert log["wob_kN"].iloc[1] == pytest.approx(5.0 * 9.80665, rel=1e-14)
    assert log["bhp_psi"].iloc[0] == pytest.approx(250.0e5 / 6894.757293168, rel=1e-12)
    assert log["depth_m"].iloc[1] == pytest.approx(1000.1524, rel=1e-14)
    conv = {c["column"]: c for c in prov["conversions"]}
    assert conv["wob_kN"]["original"] == "wob_kkgf"
    assert conv["wob_kN"]["factor"] == pytest.approx(9.80665, rel=1e-14)
    assert "annulus_temperature_C" not in conv  # DEGC is C: no conversion
    # the reader's masking travels with the log, so the loop's table reports it
    _, rep = depth_log_table(log, interval_m=0.15, block_m=0.15)
    assert rep["masked"]["wob_kN"]["negative"] == 2 and "rpm" not in rep["masked"]
    assert rep["curves_not_used"] == prov["curves_not_used"]
    # the mechanism words know the reader's names (APRS_ARC, CRPM_RT)
    assert "bottom-hole" in _mechanism_words("bhp_psi", None)
    assert "downhole rotary speed" in _mechanism_words("downhole_speed_rpm", None)


def test_las_errors_name_the_file(tmp_path):
    with pytest.raises(FormatError, match=r"drilloff_time\.las.*indexed by time"):
        read_depth_log(DATA / "drilloff_time.las")
    p = tmp_path / "furlong.las"
    p.write_text(RIG_LAS.replace("SWOB        .KKGF", "SWOB        .FURLONG"))
    with pytest.raises(FormatError, match=r"furlong\.las.*SWOB.*unknown unit 'FURLONG'"):
        read_depth_log(p)


def test_table_masks_a_log_made_in_memory():
    """A frame not read from a file is masked by the same rules: inf and NaN are
    non-finite, a negative ECD is impossible, a zero ROP is masked for the log model."""
    log = synthetic_depth_log(44_002, length_m=200.0)
    log.loc[3, "ecd_g_cm3"] = -1.0
    log.loc[4, "ecd_g_cm3"] = np.inf
    log.loc[5, "rop_m_per_h"] = 0.0
    _, masked = mask_depth_log(log)
    assert masked["ecd_g_cm3"] == {"sentinel": 0, "negative": 1, "non_finite": 1}
    _, rep = depth_log_table(log)
    assert rep["masked"]["ecd_g_cm3"] == masked["ecd_g_cm3"]
    assert rep["masked"]["rop_m_per_h"]["zero"] == 1
    assert rep["masked"]["rop_m_per_h"]["sentinel"] == 30
    assert rep["masked"]["wob_kN"]["negative"] == 50


def test_csv_without_depth_is_refused(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("rop_m_per_h,wob_kN\n1,2\n")
    with pytest.raises(FormatError, match="no depth column"):
        read_depth_log(p)


@needs_real
@pytest.mark.parametrize("n", [1, 2, 3])
def test_volve_logs_run_to_a_conclusion(n):
    import lasio
    path = VOLVE / f"WL_RAW_BHPR-GR-MECH_MWD_{n}.LAS"
    res, table = loop_report(path)
    rep = res.settings["field_log"]
    d = res.to_dict()
    assert d["error_unit"] == "m_per_h" and res.conclusion
    assert 0 < d["error_final"]["rmse"] <= d["error_initial"]["rmse"]  # m/h never worse
    # independent count of the negative surface WOB with lasio itself
    raw = lasio.read(str(path)).df()
    assert rep["masked"]["wob_kN"]["negative"] == int((raw["SWOB"] < 0).sum())
    assert rep["masked"]["torque_Nm"]["negative"] == int((raw["TQA"] < 0).sum())
    # the NULL values (lasio's NaN) are counted by the reader, not recounted from NaN
    assert rep["masked"]["rop_m_per_h"]["non_finite"] == int(raw["ROP5"].isna().sum()) > 0
    assert rep["mnemonics"]["rop_m_per_h"].startswith("ROP5")
    assert rep["mnemonics"]["downhole_speed_rpm"].startswith("CRPM_RT")
    assert rep["mnemonics"]["bhp_psi"].split()[0] in ("APRS_ARC", "DHAP")
    assert rep["intervals_used"] >= 0.8 * rep["intervals"]
    assert "field log" in res.summary() and "masked values" in res.summary()
    assert rep["note"].startswith("held-out RMSE") and "closing note" in res.summary()
    assert not any("Warning:" in m and "loop:" not in m and "input:" not in m
                   for m in res.messages)
