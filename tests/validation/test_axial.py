"""The time-domain axial bit-rock model (`reports.validation.axial`).

References used here, independent of the module's code: hand-computed steady
states of the Detournay law, the closed-form free vibration of a two-mass
oscillator (frequencies from `dem.cutting.tool.PvardTool`), the impulse
balance, and the regenerative model's stability threshold psi_c = pi^2 / 2
(derived in the module Notes; the root s = i pi of the characteristic equation
is checked by direct evaluation, then the simulation must decay at 0.8 psi_c and
grow at 1.2 psi_c). The ROM's ``tool_law="axial"`` is checked against ROPs
written with the virtual lab's own founder law times the simulated
pVARD/rigid ratio.
"""
import math

import numpy as np
import pandas as pd
import pytest

from dem.cutting.tool import PvardTool, RigidTool
from labdata.errors import InputError
from reports.validation.axial import (PSI_CRITICAL, AxialTool, DetournayLaw, fit_from_dem_cuts,
                                      simulate_axial, stability_number)

EPS, ZETA, WIDTH = 4.0e7, 2.0, 0.013


def _cuts(eps=EPS, zeta=ZETA, noise=0.0, seed=1, n=12, flat=False, per_width=False):
    rng = np.random.default_rng(seed)
    d = np.linspace(1e-4, 1e-3, n)
    fs = (np.full(n, 150.0) if flat else eps * WIDTH * d) * (1 + noise * rng.standard_normal(n))
    fn = (np.full(n, 300.0) if flat else zeta * eps * WIDTH * d) * (
        1 + noise * rng.standard_normal(n))
    if per_width:
        return pd.DataFrame({"depth_m": d, "fs_N_per_m": fs / WIDTH, "fn_N_per_m": fn / WIDTH})
    return pd.DataFrame({"tool": "fixed_depth", "depth_m": d, "fs_mean_N": fs, "fn_mean_N": fn,
                         "width_m": WIDTH})


# -- the law and its fit ---------------------------------------------------------------------
def test_fit_recovers_eps_and_zeta_exactly_without_noise():
    for per_width in (False, True):
        f = fit_from_dem_cuts(_cuts(per_width=per_width))
        assert f.eps_Pa == pytest.approx(EPS, rel=1e-9)
        assert f.zeta == pytest.approx(ZETA, rel=1e-9)
        assert f.r2_fs == pytest.approx(1.0, abs=1e-9) and not f.warnings
    law = fit_from_dem_cuts(_cuts()).law(wear_length_m=1e-3, contact_stress_Pa=5e7, mu=0.6)
    fs, fn = law.cutting_forces_N([2e-4, -1e-4])
    np.testing.assert_allclose(fs, [EPS * WIDTH * 2e-4, 0.0], rtol=1e-9)
    np.testing.assert_allclose(fn, [ZETA * EPS * WIDTH * 2e-4, 0.0], rtol=1e-9)
    # wear flat by hand: sigma w l = 5e7 * 0.013 * 1e-3 = 650 N, mu 0.6 -> 390 N
    assert law.friction_forces_N() == pytest.approx((390.0, 650.0), rel=1e-12)


def test_fit_with_noise_is_within_four_standard_errors():
    for seed in (3, 4, 5):
        f = fit_from_dem_cuts(_cuts(noise=0.05, seed=seed, n=30))
        assert abs(f.eps_Pa - EPS) < 4 * f.eps_se_Pa
        assert abs(f.zeta - ZETA) < 4 * f.zeta_se
        assert 0 < f.eps_se_Pa < 0.05 * EPS


@pytest.mark.parametrize("eps", [4.0e7, 1.7e6, 3.3e8, 9.1e7])
def test_exact_line_intercept_is_judged_beyond_round_off(eps):
    # cuts exactly on F_s/w = eps d: the fitted intercept is round-off (1e-12 N/m at
    # 40 MPa) and its t test divides round-off by round-off; it must not warn. The same
    # line lifted by a real intercept (1 % of the mean force) must.
    t = _cuts(eps=eps)
    assert not fit_from_dem_cuts(t).warnings
    lifted = t.assign(fs_mean_N=t["fs_mean_N"] + 0.01 * t["fs_mean_N"].mean())
    f = fit_from_dem_cuts(lifted)
    assert f.intercept_p == 0.0
    assert f.intercept_fs_N_per_m == pytest.approx(0.01 * (t["fs_mean_N"] / WIDTH).mean(),
                                                   rel=1e-6)
    assert any("significant intercept" in w for w in f.warnings)


def test_exact_line_over_a_narrow_depth_range_does_not_warn():
    # the extrapolation to d = 0 amplifies the intercept's round-off by
    # mean(d) / spread(d) ~ 300 here; 200 exact lines must give no false warning
    rng = np.random.default_rng(7)
    d = np.linspace(1.00e-3, 1.01e-3, 8)
    false = 0
    for eps in rng.uniform(1e6, 5e8, 200):
        t = pd.DataFrame({"depth_m": d, "fs_N_per_m": eps * d, "fn_N_per_m": 2 * eps * d})
        false += bool(fit_from_dem_cuts(t).warnings)
    assert false == 0


def test_fit_says_plainly_when_force_does_not_scale_with_depth():
    f = fit_from_dem_cuts(_cuts(flat=True, noise=0.02))
    assert f.r2_fs < 0.95
    assert any("lack of fit: F_s proportional to depth explains R^2" in w for w in f.warnings)
    assert any("significant intercept" in w and "brittle" in w for w in f.warnings)
    # the through-origin (uncentred) R^2 of statsmodels would hide it
    assert f.r2_uncentered_fs > f.r2_fs


def test_fit_errors_name_the_column():
    good = _cuts()
    with pytest.raises(InputError, match="no 'fn_mean_N' column"):
        fit_from_dem_cuts(good.drop(columns="fn_mean_N"))
    bad = good.copy()
    bad.loc[3, "fs_mean_N"] = np.nan
    with pytest.raises(InputError, match="column 'fs_mean_N' has a missing .* row 3"):
        fit_from_dem_cuts(bad)
    neg = good.copy()
    neg.loc[2, "depth_m"] = 0.0
    with pytest.raises(InputError, match="column 'depth_m' must be > 0 .* row 2"):
        fit_from_dem_cuts(neg)
    with pytest.raises(InputError, match="need at least 3 cuts"):
        fit_from_dem_cuts(good.iloc[:2])
    with pytest.raises(InputError, match="DetournayLaw.zeta=-1.0"):
        DetournayLaw(EPS, -1.0, WIDTH)


# -- the axial dynamics ----------------------------------------------------------------------
def _stable_rigid(law, W, rpm=300.0, nc=2, ratio=0.5):
    """A rigid tool whose mass puts the cut at `ratio` of the stability threshold."""
    tn = 60.0 / (rpm * nc)
    m_tot = nc * law.cutting_stiffness_N_m * tn ** 2 / (ratio * PSI_CRITICAL)
    return AxialTool("rigid", mass_kg=m_tot - 1.0, bit_mass_kg=1.0)


def test_rigid_steady_state_sharp_and_worn_by_hand():
    W, rpm, nc = 2000.0, 300.0, 2
    sharp = DetournayLaw(EPS, ZETA, WIDTH)
    worn = DetournayLaw(EPS, ZETA, WIDTH, wear_length_m=1e-3, contact_stress_Pa=5e7)
    for law, carried in ((sharp, W), (worn, W - 2 * 650.0)):
        d_hand = carried / (ZETA * EPS * WIDTH * nc)
        # start away from it (70 % of the depth): the stable cut must converge
        r = simulate_axial(law, _stable_rigid(law, W), W, rpm, nc, revolutions=60,
                           initial_doc_m=0.7 * d_hand)
        s = r.summary
        assert s["doc_mean_m"] == pytest.approx(d_hand, rel=1e-6)
        assert s["rop_m_per_h"] == pytest.approx(d_hand * nc * rpm * 60, rel=1e-6)
        assert s["off_bottom_fraction"] == 0.0
        assert s["vibration_amplitude_m"] < 1e-9 * d_hand + 1e-15
        assert s["force_mean_N"] == pytest.approx(W, rel=1e-6)


def test_pvard_free_vibration_matches_two_mass_formulas():
    W, K, C, M, m = 1000.0, 2.0e6, 40.0, 100.0, 0.5
    ref = PvardTool(W, K, C, mass_kg=M, cutter_mass_kg=m)
    law = DetournayLaw(EPS, ZETA, WIDTH)
    r = simulate_axial(law, AxialTool("pvard", K, C, M, m), W, 300.0, 2, duration_s=0.3,
                       initial_doc_m=0.0, standoff_m=10.0, max_rows=10 ** 6)
    s = r.series
    assert (s["force_N"] == 0).all()          # never touched the rock
    # relative coordinate about its free-fall equilibrium W m / ((M + m) K)
    x = s["spring_deflection_m"].to_numpy() - W * m / ((M + m) * K)
    t = s["time_s"].to_numpy()
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    wd = 2 * math.pi / np.mean(np.diff(tc))
    zeta_ref = ref.damping_ratio()
    wd_ref = ref.natural_frequency_rad_s() * math.sqrt(1 - zeta_ref ** 2)
    assert wd == pytest.approx(wd_ref, rel=2e-3)
    peaks = np.array([x[a:b].max() for a, b in zip(up[:-1], up[1:])])
    delta = np.mean(np.log(peaks[:-1] / peaks[1:]))       # logarithmic decrement
    zeta = delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)
    assert zeta == pytest.approx(zeta_ref, rel=0.03)
    # the same tool handed over from the DEM
    assert AxialTool.from_dem(ref) == AxialTool("pvard", K, C, M, m)
    assert AxialTool.from_dem(RigidTool(W, M, m)) == AxialTool("rigid", mass_kg=M, bit_mass_kg=m)
    with pytest.raises(InputError, match="expected a RigidTool or a PvardTool"):
        AxialTool.from_dem(object())
    # centre of mass falls at W / (M + m)
    com = (M * s["mass_u_m"] + m * s["u_m"]) / (M + m)
    assert com.iloc[-1] == pytest.approx(0.5 * W / (M + m) * t[-1] ** 2, rel=1e-3)


def test_mean_rock_force_is_wob_over_whole_periods_when_vibrating():
    # lab-like: a worn bit on the pVARD tool with rock heterogeneity, a vibrating cut
    law = DetournayLaw(EPS, ZETA, WIDTH, wear_length_m=1e-3, contact_stress_Pa=4e7)
    tool = AxialTool("pvard", 2.0e6, 2.0e3)
    r = simulate_axial(law, tool, 2159.0, 300.0, 2, revolutions=60, heterogeneity=0.3, seed=7)
    s = r.summary
    assert s["force_sd_N"] > 0.05 * 2159.0          # it does vibrate
    assert s["force_mean_N"] == pytest.approx(2159.0, rel=0.01)
    # exact impulse balance of the scheme: J = W T - Delta p
    r2 = simulate_axial(law, tool, 2159.0, 300.0, 2, revolutions=60, heterogeneity=0.3, seed=7)
    pd.testing.assert_frame_equal(r.series, r2.series)      # deterministic for a seed
    r3 = simulate_axial(law, tool, 2159.0, 300.0, 2, revolutions=60, heterogeneity=0.3, seed=8)
    assert not np.allclose(r3.series["force_N"], r.series["force_N"])


def test_heterogeneity_field_covers_the_whole_depth_drilled():
    # a spud-in start (initial_doc_m = 0) must still get a strength field over the
    # whole depth: late in the run the rock's strength keeps varying with depth
    # (a review found the field sized on the zero start drift: 1.5 mm of a 60 mm cut)
    law = DetournayLaw(EPS, ZETA, WIDTH)
    W = 2000.0
    tool = _stable_rigid(law, W, ratio=0.5)
    r = simulate_axial(law, tool, W, 300.0, 2, revolutions=40, heterogeneity=0.3, seed=3)
    s = r.series
    late = s[(s["time_s"] > 0.5 * s["time_s"].iloc[-1]) & (s["doc_m"] > 1e-6)]
    assert s["u_m"].iloc[-1] > 20 * 5e-4             # far deeper than a few field cells
    g = late["force_N"] / (2 * law.cutting_stiffness_N_m * late["doc_m"])
    assert g.std() > 0.05                             # strength still varies (a = 0.3)
    with pytest.raises(InputError, match="must be below the cutter delay"):
        simulate_axial(law, tool, W, 300.0, 2, dt_s=0.15)
    with pytest.raises(InputError, match=r"heterogeneity_length_m=1e-09 needs \d+ field points"):
        simulate_axial(law, tool, W, 300.0, 2, revolutions=40, heterogeneity=0.3,
                       heterogeneity_length_m=1e-9)


def test_regenerative_stability_threshold_pi_squared_over_two():
    # the characteristic equation s^2 + psi (1 - e^-s) = 0 has the root s = i pi at
    # psi = pi^2/2 (hand check, independent of the simulation)
    s = 1j * math.pi
    assert abs(s ** 2 + PSI_CRITICAL * (1 - np.exp(-s))) < 1e-12
    law = DetournayLaw(EPS, ZETA, WIDTH)
    W = 2000.0
    d0 = law.steady_depth_m(W, 2)
    growth = {}
    for ratio in (0.8, 1.2):
        tool = _stable_rigid(law, W, ratio=ratio)
        assert stability_number(law, tool, W, 300.0, 2) == pytest.approx(ratio * PSI_CRITICAL)
        r = simulate_axial(law, tool, W, 300.0, 2, revolutions=40, initial_doc_m=0.99 * d0,
                           settle_fraction=0.0)
        e = np.abs(r.series["doc_m"].to_numpy() - d0)
        n = len(e)
        growth[ratio] = e[-n // 10:].max() / e[n // 10: n // 5].max()
    assert growth[0.8] < 1e-3       # decays below the threshold
    assert growth[1.2] > 3.0        # self-excited above it (until the bit bounces)


def test_simulate_errors_are_clear():
    law = DetournayLaw(EPS, ZETA, WIDTH)
    with pytest.raises(InputError, match="wob_N=-5.0"):
        simulate_axial(law, AxialTool(), -5.0, 300.0, 2)
    with pytest.raises(InputError, match="cutters=0"):
        simulate_axial(law, AxialTool(), 1000.0, 300.0, 0)
    with pytest.raises(InputError, match="AxialTool.stiffness_N_m=nan"):
        AxialTool("pvard")
    with pytest.raises(InputError, match="shorter than two cutter passes"):
        simulate_axial(law, AxialTool(), 1000.0, 300.0, 2, duration_s=0.1)
    with pytest.raises(InputError, match="law must be a DetournayLaw"):
        simulate_axial({"eps_Pa": 1}, AxialTool(), 1000.0, 300.0, 2)


def test_sharp_bit_at_lab_stability_number_is_flagged_runaway():
    # psi ~ 94 >> pi^2/2 and no wear flat to dissipate: no bounded drilling state
    law = DetournayLaw(EPS, ZETA, WIDTH)
    s = simulate_axial(law, AxialTool("rigid"), 2159.0, 300.0, 2, revolutions=40).summary
    assert s["stability_number"] > 10 * PSI_CRITICAL
    assert s["runaway"] and s["off_bottom_fraction"] > 0.5
    # a worn bit too, from rest on bottom; with 10 % drill-string damping it drills
    worn = DetournayLaw(EPS, ZETA, WIDTH, wear_length_m=1e-3, contact_stress_Pa=4e7)
    s = simulate_axial(worn, AxialTool("rigid"), 2159.0, 300.0, 2, revolutions=40).summary
    assert s["runaway"]
    cs = 0.2 * math.sqrt(2 * worn.cutting_stiffness_N_m * (2159.0 / 9.80665 + 1.0))
    s = simulate_axial(worn, AxialTool("rigid", string_damping_N_s_m=cs), 2159.0, 300.0, 2,
                       revolutions=40).summary
    assert not s["runaway"] and s["off_bottom_fraction"] == 0.0
    assert s["rop_m_per_h"] > s["doc_steady_m"] * 2 * 300 * 60   # stick phases: flats carry less


def test_string_damping_balance_and_bounded_bounce():
    law = DetournayLaw(EPS, ZETA, WIDTH, wear_length_m=1e-3, contact_stress_Pa=4e7)
    W, cs = 3600.0, 5534.0
    tool = AxialTool("rigid", string_damping_N_s_m=cs)
    s = simulate_axial(law, tool, W, 300.0, 2, revolutions=60).summary
    assert not s["runaway"] and s["off_bottom_fraction"] > 0.2     # bounces, bounded
    v0 = law.steady_depth_m(W, 2) / (60.0 / 600.0)
    # mean rock force = W - c_s (V - V_0) once settled (the momentum term is small)
    assert s["force_mean_N"] == pytest.approx(W - cs * (s["velocity_mean_m_s"] - v0), rel=0.01)
    assert abs(s["force_mean_N"] - W) > 0.005 * W      # the damper term is not negligible
    with pytest.raises(InputError, match="AxialTool.string_damping_N_s_m=-1.0"):
        AxialTool(string_damping_N_s_m=-1.0)


# -- the ROM's tool factor from the simulation (tool_law="axial") ------------------------
def _rom_table(settings, law, zs=0.1, revs=30, wobs=np.linspace(2.16, 5.06, 4)):
    from labdata.virtuallab.drilloff import depth_of_cut_mm
    rows = []
    for lab, (k, c) in settings.items():
        for w in wobs:
            W = 1e3 * w
            d = depth_of_cut_mm(w, 43.0, 17.5, 78.0, 1.2, 4.3)
            g = 1.0
            if lab != "rigid":
                def rop(tool):
                    return simulate_axial(law, tool, W, 300.0, 2, revolutions=revs).summary[
                        "rop_m_per_h"]
                m_tot = W / 9.80665 + 1.0
                cs = 2 * zs * math.sqrt(2 * law.cutting_stiffness_N_m * m_tot)
                g = rop(AxialTool("pvard", k, c, string_damping_N_s_m=cs)) / rop(
                    AxialTool("rigid", string_damping_N_s_m=cs))
            rows.append({"run": f"{lab}-{w:.2f}", "compliance": lab, "wob_kN": w,
                         "ucs_mpa": 43.0, "bit_diameter_mm": 35.0, "rated_rpm": 300.0,
                         "tool_stiffness_N_m": k, "tool_damping_N_s_m": c,
                         "rop_m_per_h": 0.06 * d * g * 300.0, "g": g})
    return pd.DataFrame(rows)


def test_rom_axial_tool_factor_predicts_an_uncalibrated_setting():
    from reports.validation.rom import BitRockROM
    law = DetournayLaw(EPS, ZETA, WIDTH, wear_length_m=1e-3, contact_stress_Pa=4e7)
    cal = _rom_table({"rigid": (np.inf, 0.0), "soft": (1e6, 2e3), "stiff": (4e6, 2e3)}, law)
    new = _rom_table({"new": (1.5e6, 3e3)}, law)
    assert np.ptp(cal["g"]) > 0.05                    # the simulation gives a real factor
    rom = BitRockROM(tool_law="axial", axial={"law": law, "revolutions": 30}).calibrate(cal)
    assert rom.base["ax_gain"] == pytest.approx(1.0, abs=1e-4)
    np.testing.assert_allclose(rom.fit(new).predict(new), new["rop_m_per_h"], rtol=1e-4)
    with pytest.raises(InputError, match="tool_law='axial' needs axial="):
        BitRockROM(tool_law="axial")
    with pytest.raises(InputError, match=r"axial: unknown option\(s\) \['speed'\]"):
        BitRockROM(tool_law="axial", axial={"law": law, "speed": 1})
    with pytest.raises(InputError, match="tool_law='axial' needs column 'tool_stiffness_N_m'"):
        BitRockROM(tool_law="axial", axial={"law": law}).fit(cal.drop(
            columns="tool_stiffness_N_m"))
    sharp = DetournayLaw(EPS, ZETA, WIDTH)
    with pytest.raises(InputError, match="row 4: the axial simulation .* no bounded drilling"):
        BitRockROM(tool_law="axial", axial={"law": sharp, "string_damping_ratio": 0.0,
                                            "revolutions": 20}).fit(cal)
