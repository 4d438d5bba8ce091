"""The ROM's tool factor driven by the tool's measured K and C (``tool_law="kc"``).

Reference data are written here with the virtual lab's own cutting law
(`labdata.virtuallab.drilloff.depth_of_cut_mm`, independent of the ROM's code) and
the K/C factor g = 1 + (c0 + c1 x) K_ref/|K - m w^2 + i C w| evaluated with complex
arithmetic.
"""
import numpy as np
import pandas as pd
import pytest

from labdata.errors import InputError
from labdata.virtuallab.drilloff import depth_of_cut_mm
from reports.validation.loop import loop_drilloff
from reports.validation.rom import BitRockROM, attach_tool_kc, tool_dynamic_compliance

SETTINGS = {"soft": (1.0e6, 2.0e3), "mid": (2.0e6, 2.0e3), "stiff": (4.0e6, 5.0e3),
            "new": (1.5e6, 3.0e3)}
C0, C1 = -0.02, 0.30
LO, HI = 2.16, 5.06


def _phi(k, c, f=4.5, m=0.5):
    w = 2 * np.pi * f
    return 1.0e6 / abs(complex(k - m * w * w, c * w))


def _table(labels, wobs=np.linspace(LO, HI, 5)):
    rows = []
    for lab in labels:
        for w in wobs:
            x = (w - LO) / (HI - LO)
            g = 1.0 if lab == "rigid" else 1.0 + (C0 + C1 * x) * _phi(*SETTINGS[lab])
            d = depth_of_cut_mm(w, 43.0, 17.5, 78.0, 1.2, 4.3) * g
            n = 300.0 * (1 - 0.05 * w / HI)
            rows.append({"run": f"{lab}-{w:.2f}", "compliance": lab, "wob_kN": w,
                         "ucs_mpa": 43.0, "bit_diameter_mm": 35.0, "rated_rpm": 300.0,
                         "rpm": n, "cutters": 2, "rop_m_per_h": 0.06 * d * n})
    return attach_tool_kc(pd.DataFrame(rows), SETTINGS)


def test_dynamic_compliance_by_hand():
    # K = 2e6 N/m, C = 2e3 N s/m, 4.5 Hz, m = 0.5 kg: |K - m w^2 + i C w| = 2.0004e6 N/m
    got = tool_dynamic_compliance([2e6, np.inf, 0.0], [2e3, 0.0, 0.0], 4.5)
    np.testing.assert_allclose(got, [_phi(2e6, 2e3), 0.0, 0.0], rtol=1e-12)
    assert got[0] == pytest.approx(0.49990, abs=1e-5)


def test_kc_law_predicts_a_setting_never_calibrated_from_its_k_and_c():
    cal = _table(["rigid", "soft", "mid", "stiff"])
    rom = BitRockROM(tool_law="kc").calibrate(cal)
    assert rom.base["kc_c0"] == pytest.approx(C0, abs=1e-4)
    assert rom.base["kc_c1"] == pytest.approx(C1, rel=1e-3)
    new = _table(["new"])
    np.testing.assert_allclose(rom.fit(new).predict(new), new["rop_m_per_h"], rtol=1e-4)
    # the per-setting gain law cannot: it has no constants for 'new'
    with pytest.raises(InputError, match="compliance 'new' was not in the calibration table"):
        BitRockROM().calibrate(cal).fit(new)


def test_kc_loop_runs_and_reports_no_effect_on_clean_data():
    rng = np.random.default_rng(30_900)
    cal = _table(["rigid", "soft", "mid", "stiff"])
    steps = _table(["rigid", "soft", "new"])
    steps["rop_m_per_h"] *= np.exp(rng.normal(0, 0.01, len(steps)))
    kc = {k: v for k, v in SETTINGS.items()}
    res = loop_drilloff(steps.drop(columns=["tool_stiffness_N_m", "tool_damping_N_s_m"]),
                        calibration=cal.drop(columns=["tool_stiffness_N_m",
                                                      "tool_damping_N_s_m"]),
                        tool_kc=kc, n_boot=50, diagnostics=False)
    assert res.model.tool_law == "kc"
    assert res.found == []
    assert res.error_initial.rmse < 0.03 * steps["rop_m_per_h"].mean()


def test_kc_errors():
    t = _table(["rigid", "soft"])
    with pytest.raises(InputError, match=r"no stiffness and damping for compliance setting\(s\) "
                                         r"\['soft'\]"):
        attach_tool_kc(t, {"mid": (1e6, 1e3)})
    with pytest.raises(InputError, match="tool_law='kc' needs column 'tool_damping_N_s_m'"):
        BitRockROM(tool_law="kc").fit(t.drop(columns="tool_damping_N_s_m"))
    with pytest.raises(InputError, match="tool_law: expected 'gain' or 'kc', got 'spring'"):
        BitRockROM(tool_law="spring")
