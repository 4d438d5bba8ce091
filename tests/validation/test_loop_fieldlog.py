"""The loop on depth-indexed field logs: a synthetic log with a known hidden dependence,
and the Volve F-14 MWD logs (../shared/real/drilling/volve_f14, Equinor Volve data
licence; read in place with lasio).

Synthetic reference (`reports.validation.study.synthetic_depth_log`, seeds 44000-44999):
ROP from the virtual lab's cutting law times exp(-3 (ECD - 1.30)), 5 % noise
correlated over 3 m. The generic factor is exp(beta z), z the ECD interval median in
standard units, so beta = -3 sd(ECD) exactly in the noise-free limit; tolerance 15 %
(the noise and the 5 m medians).
"""
import json

import numpy as np
import pytest

from labdata.errors import FormatError, InputError
from reports.validation.fieldlog import depth_log_table, loop_field_log, read_depth_log
from reports.validation.study import synthetic_depth_log
from reports.validation_cli import loop_report
from tests.conftest import REAL_DATA, needs_real

VOLVE = REAL_DATA / "drilling" / "volve_f14"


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
    assert rep["mnemonics"]["rop_m_per_h"].startswith("ROP5")
    assert rep["intervals_used"] >= 0.8 * rep["intervals"]
    assert "field log" in res.summary() and "masked values" in res.summary()
    assert rep["note"].startswith("held-out RMSE") and "closing note" in res.summary()
    assert not any("Warning:" in m and "loop:" not in m and "input:" not in m
                   for m in res.messages)
