"""The bit-rock ROM against the virtual lab's own laws (independent code) and hand values."""
import numpy as np
import pandas as pd
import pytest

from labdata.errors import InputError
from labdata.virtuallab import drilloff as vl
from reports.validation.rom import BitRockROM, founder_depth_of_cut_mm


def _vlab_base():
    """The virtual lab's constants written as ROM base parameters."""
    lo, hi = vl.LAB_WOB_KG[0] * 9.80665e-3, vl.LAB_WOB_KG[-1] * 9.80665e-3
    base = {"log_kappa": np.log(78.0), "threshold_kN": 1.2, "founder_kN": 4.3,
            "founder_ratio": 0.25, "sag": 0.05, "wob_lo_kN": lo, "wob_hi_kN": hi}
    for lab, (b0, b1) in vl.COMPLIANCE_GAIN.items():
        if lab != "rigid":
            base[f"gain_{lab}_b0"], base[f"gain_{lab}_b1"] = b0, b1
    return base


def _truth_table(effects=()):
    rows = []
    camp = vl.generate_drilloff_campaign(vl.plan_lab_runs(), np.random.default_rng(3),
                                         frozenset(effects))
    for rec, tr in camp:
        s = tr["steps"][0]
        rows.append({"run": tr["run"], "compliance": tr["compliance"],
                     "wob_kN": s["wob_nominal_kN"], "ucs_mpa": tr["ucs_mpa"],
                     "bit_diameter_mm": 35.0, "rated_rpm": 300.0, "cutters": 2,
                     "rpm": tr["rated_rpm"] * (1 - (0.2 if "rpm_sag" in effects else 0.05)
                                               * s["wob_nominal_kN"] / (_vlab_base()["wob_hi_kN"])),
                     "bhp_psi": 200.0 if "bhp_holddown" in effects else 0.0,
                     "cum_depth_m": tr["cum_depth_before_m"],
                     "rop_m_per_h": s["rop_steady_m_per_h"]})
    return pd.DataFrame(rows)


def test_founder_law_hand_values():
    # k = 0.5 mm/rev/kN, W_t = 1, W_f = 3, r = 0.25: d(2) = 0.5, d(5) = 0.5*2 + 0.25*0.5*2
    d = founder_depth_of_cut_mm([0.5, 2.0, 5.0], 0.5, 1.0, 3.0, 0.25)
    np.testing.assert_allclose(d, [0.0, 0.5, 1.25], rtol=0, atol=1e-15)


def test_base_rom_reproduces_virtual_lab_truth():
    t = _truth_table()
    rom = BitRockROM(base=_vlab_base())
    np.testing.assert_allclose(rom.fit(t).predict(t), t["rop_m_per_h"], rtol=1e-9)


@pytest.mark.parametrize("effect,params", [
    ("bhp_holddown", {"q_per_100psi": 100.0 / 400.0}),
    ("bit_wear", {"omega_per_m": 1.0 / 0.5}),
    ("poor_cleaning", {"c_h_per_m": 1.0 / 40.0}),
    ("rpm_sag", {"theta": 1.0}),
])
def test_effect_laws_match_virtual_lab_physics(effect, params):
    """Each effect law with the virtual lab's documented strength gives its truth."""
    t = _truth_table((effect,))
    rom = BitRockROM(base=_vlab_base()).with_effect(effect)
    d = rom._data(t)
    p = dict(rom.base, **params)
    np.testing.assert_allclose(rom.predict_arrays(d, p), t["rop_m_per_h"], rtol=1e-9)


def test_spring_closure_law_matches_virtual_lab():
    t = _truth_table(("spring_closure",))
    base = _vlab_base()
    span = base["wob_hi_kN"] - base["wob_lo_kN"]
    rom = BitRockROM(base=base).with_effect("spring_closure")
    p = dict(base, w_open_kN=base["wob_lo_kN"] + 0.5 * span, span_kN=0.5 * span)
    np.testing.assert_allclose(rom.predict_arrays(rom._data(t), p), t["rop_m_per_h"],
                               rtol=1e-9)


def test_calibration_recovers_the_constants_from_noise_free_steps():
    rom = BitRockROM().calibrate(_truth_table())
    assert rom.base["sag"] == pytest.approx(0.05, abs=1e-6)  # WOB rounded to 1 N
    assert np.exp(rom.base["log_kappa"]) == pytest.approx(78.0, rel=1e-3)
    assert rom.base["threshold_kN"] == pytest.approx(1.2, abs=5e-3)
    assert rom.base["gain_strong_b1"] == pytest.approx(0.40, abs=2e-3)


def test_fitted_effect_size_interval_covers_the_truth():
    """Hold-down fitted on noise-free truth: p_h = 400 psi exactly."""
    t = _truth_table(("bhp_holddown",))
    f = BitRockROM(base=_vlab_base()).with_effect("bhp_holddown").fit(t)
    assert 100.0 / f.params["q_per_100psi"] == pytest.approx(400.0, rel=1e-6)


def test_rom_errors():
    t = _truth_table()
    with pytest.raises(InputError, match="no 'ucs_mpa' column"):
        BitRockROM().fit(t.drop(columns="ucs_mpa"))
    bad = t.copy()
    bad.loc[3, "rop_m_per_h"] = -1.0
    with pytest.raises(InputError, match="row 3"):
        BitRockROM().fit(bad)
    with pytest.raises(InputError, match="not a ROM effect"):
        BitRockROM().with_effect("magic")
    rom = BitRockROM().calibrate(t[t.compliance != "strong"])
    with pytest.raises(InputError, match="'strong' was not in the calibration table"):
        rom.fit(t)
    with pytest.raises(InputError, match="already calibrated"):
        rom.calibrate(t)
    nan = t.copy()
    nan.loc[2, "wob_kN"] = np.nan
    with pytest.raises(InputError, match="'wob_kN' has a missing or non-numeric value in row 2"):
        BitRockROM().fit(nan)
