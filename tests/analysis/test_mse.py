"""MSE against hand calculations, in SI and in field units, on the same data."""
import io as _stdio
import math

import numpy as np
import pandas as pd
import pytest

from labdata.analysis import mse
from labdata.analysis.drilloff import analyse_drilloff
from labdata.errors import InputError

# One lab step: 4.0 kN, 15 N m, 290 rpm, 6.0 m/h, 35 mm bit.
W_N, T_NM, N_RPM, ROP_M_H, D_M = 4000.0, 15.0, 290.0, 6.0, 0.035
LBF, FTLBF, FT, INCH, PSI = 4.4482216152605, 1.3558179483314004, 0.3048, 0.0254, 6894.757293168

# By hand: A = pi 0.035^2 / 4 = 9.621127e-4 m^2
A_HAND = math.pi * 0.035 ** 2 / 4
# thrust term 4000 / A; rotary term 2 pi (290/60 rev/s) 15 N m / (A * 6/3600 m/s)
MSE_HAND_PA = 4000.0 / A_HAND + 2 * math.pi * (290.0 / 60.0) * 15.0 / (A_HAND * 6.0 / 3600.0)


def test_hand_value_itself():
    assert A_HAND == pytest.approx(9.621127e-4, rel=1e-6)
    # 2 pi 4.8333 15 = 455.531 N m/s; A ROP = 1.603521e-6 m^3/s
    assert MSE_HAND_PA == pytest.approx(4.157519e6 + 455.531 / 1.603521e-6, rel=1e-5)


def test_teale_si():
    assert mse.teale_mse(W_N, T_NM, N_RPM, ROP_M_H, D_M) == pytest.approx(MSE_HAND_PA, rel=1e-12)


def test_teale_field_units_same_data():
    w_lb = W_N / LBF                      # 899.2357 lbf
    t_ftlb = T_NM / FTLBF                 # 11.0634 ft lbf
    rop_fph = ROP_M_H / FT                # 19.685 ft/h
    d_in = D_M / INCH                     # 1.37795 in
    a_in2 = math.pi * d_in ** 2 / 4
    hand_psi = w_lb / a_in2 + 120 * math.pi * N_RPM * t_ftlb / (a_in2 * rop_fph)
    got = mse.teale_mse_field(w_lb, t_ftlb, N_RPM, rop_fph, d_in)
    assert got == pytest.approx(hand_psi, rel=1e-12)
    assert got * PSI == pytest.approx(MSE_HAND_PA, rel=1e-9)  # the same energy per volume


def test_pessier_fear_si_and_field():
    # T = mu D W / 3 = 0.3 * 0.035 * 4000 / 3 = 14.0 N m
    assert mse.pessier_fear_torque(W_N, D_M, 0.3) == pytest.approx(14.0)
    t_ftlb = mse.pessier_fear_torque_field(W_N / LBF, D_M / INCH, 0.3)
    assert t_ftlb == pytest.approx(0.3 * (D_M / INCH) * (W_N / LBF) / 36)
    assert t_ftlb * FTLBF == pytest.approx(14.0, rel=1e-9)
    assert mse.bit_friction_coefficient(14.0, W_N, D_M) == pytest.approx(0.3)


def test_bad_arguments():
    with pytest.raises(InputError, match="rop_m_per_h: must be positive"):
        mse.teale_mse(W_N, T_NM, N_RPM, 0.0, D_M)
    with pytest.raises(InputError, match="bit_diameter_in: must be positive"):
        mse.teale_mse_field(1, 1, 1, 1, -1)
    with pytest.raises(InputError, match="mu: must be positive"):
        mse.pessier_fear_torque(W_N, D_M, 0)


def _noise_free_frame():
    """A noise-free one-step log: 3 s off bottom, then 4 kN, 290 rpm, 15 N m, 6 m/h."""
    t = np.round(np.arange(0, 30, 0.01), 2)
    on = t >= 3.0
    return pd.DataFrame({
        "time_s": t, "depth_mm": 50.0 + np.where(on, (t - 3.0) * ROP_M_H / 3.6, 0.0),
        "wob_kN": np.where(on, W_N / 1e3, 0.0), "rpm": np.full(t.size, N_RPM),
        "torque_Nm": np.where(on, T_NM, 0.5)})


def _csv(df, header, columns):
    buf = _stdio.StringIO()
    buf.write(header)
    df.to_csv(buf, index=False, header=columns, float_format="%.12g")
    buf.seek(0)
    return buf


def test_mse_of_a_log_in_lab_and_field_units():
    """The same physical log as the lab writes it and in field units: equal step tables."""
    io = pytest.importorskip("labdata.io")
    df = _noise_free_frame()
    lab = df.copy()
    lab["wob_kN"] = df["wob_kN"] * 1e3 / 9.80665  # the suspended mass [kg] = kgf
    lab_buf = _csv(lab, "# bit_diameter_mm: 35\n# rated_rpm: 300\n",
                   ["time_s", "depth_mm", "wob_kg", "rpm", "torque_Nm"])
    field = df.copy()
    field["depth_mm"] = df["depth_mm"] / 304.8
    field["wob_kN"] = df["wob_kN"] * 1e3 / LBF / 1e3
    field["torque_Nm"] = df["torque_Nm"] / FTLBF
    field_buf = _csv(field, f"# bit_diameter_in: {35 / 25.4!r}\n# rated_rpm: 300\n",
                     ["time_s", "depth_ft", "wob_klbf", "rpm", "torque_ftlb"])
    a = analyse_drilloff(io.read_drilloff(lab_buf)).steps
    b = analyse_drilloff(io.read_drilloff(field_buf)).steps
    num = [c for c in a.columns if a[c].dtype.kind == "f"]
    pd.testing.assert_frame_equal(a[num], b[num], rtol=1e-9, atol=1e-9)
    assert len(a) == 1 and a["mse_torque"].iloc[0] == b["mse_torque"].iloc[0] == "bit"
    # and the MSE of the table is the hand value
    assert a["rop_m_per_h"].iloc[0] == pytest.approx(ROP_M_H, rel=1e-9)
    assert a["mse_MPa"].iloc[0] == pytest.approx(MSE_HAND_PA / 1e6, rel=1e-9)
    # the field engineer's number in psi, by hand from the field-unit data
    a_in2 = math.pi * (35 / 25.4) ** 2 / 4
    hand_psi = (W_N / LBF) / a_in2 + 120 * math.pi * N_RPM * (T_NM / FTLBF) / (
        a_in2 * ROP_M_H / FT)
    assert b["mse_MPa"].iloc[0] * 1e6 / PSI == pytest.approx(hand_psi, rel=1e-9)


def test_kkgf_is_9_80665_kN():
    from labdata.units import convert
    assert convert(1.0, "kkgf", "kN", "force") == pytest.approx(9.80665, rel=1e-15)
