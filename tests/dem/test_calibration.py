"""Numerical lab tests and the calibration machinery.

Helper functions are checked against exact answers on synthetic curves; the lab
tests run the engine on a ~200-particle specimen and are checked against the
scaling laws of the bonded-particle model and PFC2D's published relations
(Potyondy & Cundall 2004); the calibration loop is checked on a fast stand-in
whose response is known in closed form.
"""
import math

import numpy as np
import pandas as pd
import pytest

from dem.calibration import (LabTestResult, biaxial_test, brazilian_test, build_state,
                             calibrate, modulus_at_half_peak, quasi_static_check,
                             scaling_update, secant_exponents, strength_envelope,
                             ucs_test)
from dem.errors import DemError
from dem.genesis import make_specimen
from dem.materials import lac_du_bonnet, ledgerwood
from dem.state import B_SIGC

RATE = 2.0  # 1/s; quasi-static for these sizes (checked below by halving it)


@pytest.fixture(scope="module")
def spec():
    return make_specimen(seed=3, width_m=10e-3, height_m=20e-3)


@pytest.fixture(scope="module")
def ucs(spec):
    return ucs_test(spec, ledgerwood(), strain_rate_per_s=RATE)


# ----------------------------------------------------------------- helpers, exact
def test_modulus_at_half_peak_exact_on_synthetic_curve():
    E, nu = 40e9, 0.2
    eps = np.linspace(0, 2e-3, 401)
    sig = np.where(eps < 1.2e-3, E * eps, E * 1.2e-3 - 60e9 * (eps - 1.2e-3))
    lat = nu * eps
    tangent, secant, nu_hat = modulus_at_half_peak(eps, sig, lat)
    assert tangent == pytest.approx(E, rel=1e-9)
    assert secant == pytest.approx(E, rel=1e-9)
    assert nu_hat == pytest.approx(nu, rel=1e-9)
    # a seating offset changes the secant, not the tangent
    t2, s2, _ = modulus_at_half_peak(eps + 1e-4, sig, lat)
    assert t2 == pytest.approx(E, rel=1e-9) and s2 < 0.9 * E


def test_modulus_at_half_peak_errors():
    with pytest.raises(DemError, match="need >= 4 matching points"):
        modulus_at_half_peak([0, 1], [0, 1])
    with pytest.raises(DemError, match="never rises above zero"):
        modulus_at_half_peak(np.arange(5.0), -np.ones(5))
    with pytest.raises(DemError, match="only 0 points between 0.3 and 0.7"):
        modulus_at_half_peak([0, 1, 2, 3], [0, 0.5, 10, 3])


def test_strength_envelope_recovers_mohr_coulomb():
    c, phi = 20e6, math.radians(35)
    q = (1 + math.sin(phi)) / (1 - math.sin(phi))
    c0 = 2 * c * math.cos(phi) / (1 - math.sin(phi))
    res = [LabTestResult("biaxial", pd.DataFrame(), c0 + q * s3, confining_stress_Pa=s3)
           for s3 in (0.0, 5e6, 10e6, 20e6)]
    env = strength_envelope(res)
    assert env["cohesion_Pa"] == pytest.approx(c, rel=1e-9)
    assert env["friction_angle_deg"] == pytest.approx(35.0, rel=1e-9)
    with pytest.raises(DemError, match="need tests at >= 2 confining stresses"):
        strength_envelope(res[:1])
    flat = [LabTestResult("biaxial", pd.DataFrame(), 50e6, confining_stress_Pa=s)
            for s in (0.0, 5e6)]
    with pytest.raises(DemError, match="no friction angle"):
        strength_envelope(flat)


def test_scaling_update_and_secant_exponents():
    # macro = k * knob^b: one update with the right exponent lands on the target
    b = np.array([1.0, 0.8])
    k = np.array([1.2, 3.0])
    p = np.array([2.0, 5.0])
    target = np.array([4.0, 7.0])
    new = scaling_update(p, k * p ** b, target, b)
    np.testing.assert_allclose(k * new ** b, target, rtol=1e-12)
    # secants of two evaluations recover b exactly (inside the clip range)
    hist_p = [p, new]
    hist_m = [k * p ** b, k * new ** b]
    np.testing.assert_allclose(secant_exponents(hist_p, hist_m), b, rtol=1e-9)
    np.testing.assert_array_equal(secant_exponents([p], [k * p]), [1.0, 1.0])
    with pytest.raises(DemError, match="measured values must be > 0"):
        scaling_update(p, [1.0, 0.0], target, b)
    with pytest.raises(DemError, match="exponents must be > 0"):
        scaling_update(p, [1.0, 1.0], target, [1.0, 0.0])


def test_calibrate_converges_on_fast_stand_in(spec):
    """A stand-in test with E = 1.15 E_c^0.95 (GPa units) and UCS = 1.3 sigma_c^0.9
    (weakly dependent on E_c too): the loop must reach 1 % in a few rounds."""
    calls = []

    def fake(specimen, material, **kw):
        ec = material.contact.modulus_Pa / 1e9
        sc = material.bond.tensile_strength_Pa / 1e6
        calls.append((ec, sc))
        E = 1.15 * ec ** 0.95 * 1e9
        U = 1.3 * sc ** 0.9 * (ec / 40) ** 0.05 * 1e6 * (1 + 0.001 * specimen.seed)
        return LabTestResult("ucs", pd.DataFrame(), U, youngs_modulus_Pa=E,
                             poisson_ratio=0.25, info={"seed": specimen.seed,
                                                       "n_particles": 1,
                                                       "wall_time_s": 0.0})

    m0 = ledgerwood()
    out = calibrate(m0, [spec], tolerance=0.01, max_iter=6, test=fake)
    assert out.converged
    assert len(calls) <= 4
    last = out.history.iloc[-1]
    assert abs(last["ucs_error"]) <= 0.01 and abs(last["modulus_error"]) <= 0.01
    # the strength ratios and s.d./mean ratio are kept while scaling
    b = out.material.bond
    assert b.cohesion_Pa == pytest.approx(b.tensile_strength_Pa)
    assert out.material.contact.modulus_Pa == pytest.approx(b.modulus_Pa)
    assert out.material.achieved["seeds"] == [spec.seed]
    assert out.material.provenance["converged"] is True
    with pytest.raises(DemError, match="targets need a positive 'ucs_Pa'"):
        calibrate(m0, [spec], targets={"youngs_modulus_Pa": 1.0}, test=fake)
    with pytest.raises(DemError, match="no specimens given"):
        calibrate(m0, [], test=fake)


# ----------------------------------------------------------------- engine runs
def test_build_state_bonds_and_random_strengths(spec):
    st = build_state(spec, ledgerwood())
    assert st.n == spec.n_particles and len(st.bonds) == spec.n_bonds

    a = build_state(spec, lac_du_bonnet())
    b = build_state(spec, lac_du_bonnet())
    sig_a = a.bonds.F[B_SIGC]
    sig_b = b.bonds.F[B_SIGC]
    np.testing.assert_array_equal(sig_a, sig_b)      # seeded per specimen
    assert sig_a.std() > 0.5 * 36e6                    # drawn, not constant
    with pytest.raises(DemError, match="specimen must be a dem.genesis.Specimen"):
        build_state("spec.npz", ledgerwood())


def test_ucs_modulus_poisson_and_strength_in_pfc2d_range(ucs):
    m = ledgerwood()
    # P&C 2004 (PFC2D, E_c = Ebar_c, lambda = 1, kn/ks = 2.5): E/E_c = 70/62 = 1.13 and
    # nu = 0.26; a 200-disk specimen is allowed +-25 % on E/E_c and 0.15-0.35 on nu
    assert 0.85 < ucs.youngs_modulus_Pa / m.contact.modulus_Pa < 1.4
    assert 0.15 < ucs.poisson_ratio < 0.35
    # strength: a fraction of the bond strength sigma_c ~ 1-2 sigma_c in PFC2D
    assert 0.8 < ucs.peak_stress_Pa / m.bond.tensile_strength_Pa < 2.5
    c = ucs.curve
    assert list(c.columns) == ["time_s", "axial_strain", "lateral_strain",
                               "axial_stress_MPa", "lateral_stress_MPa", "platen_force_N",
                               "bonds_broken"]
    assert c["axial_stress_MPa"].max() * 1e6 == pytest.approx(ucs.peak_stress_Pa)
    assert ucs.n_bonds_broken > 0 and c["bonds_broken"].is_monotonic_increasing
    # the test stopped in the post-peak after failure
    assert c["axial_stress_MPa"].iloc[-1] < 0.75 * c["axial_stress_MPa"].max()


def test_ucs_modulus_scales_with_contact_and_bond_modulus(spec, ucs):
    # the scaling law behind the calibration: E ~ E_c = Ebar_c at fixed ratios,
    # while the peak stress (force-based failure) stays put
    stiff = ucs_test(spec, ledgerwood().scaled(modulus_factor=1.5), strain_rate_per_s=RATE)
    assert stiff.youngs_modulus_Pa / ucs.youngs_modulus_Pa == pytest.approx(1.5, rel=0.02)
    assert stiff.peak_stress_Pa / ucs.peak_stress_Pa == pytest.approx(1.0, abs=0.08)


def test_ucs_is_quasi_static(spec):
    out = quasi_static_check(spec, ledgerwood(), strain_rate_per_s=RATE)
    assert abs(out["ucs_change"]) < 0.03
    assert abs(out["modulus_change"]) < 0.02


def test_brazilian_tensile_strength(spec):
    s = make_specimen(seed=5, width_m=12e-3, height_m=12e-3)
    r = brazilian_test(s, ledgerwood(), strain_rate_per_s=RATE)
    c = r.curve
    d = r.info["diameter_m"]
    # sigma_t = 2 F / (pi D t) from the recorded platen force
    assert r.peak_stress_Pa == pytest.approx(2 * c["platen_force_N"].max() / (math.pi * d * 1.0),
                                             rel=1e-9)
    assert 0.02 * 44e6 < r.peak_stress_Pa < 44e6
    assert r.n_bonds_broken > 0


def test_biaxial_confinement_raises_strength(spec, ucs):
    r = biaxial_test(spec, ledgerwood(), 5e6, strain_rate_per_s=RATE)
    c = r.curve
    ax = c["axial_stress_MPa"].to_numpy()
    pre = c.iloc[: int(np.argmax(ax >= 0.9 * ax.max()))]
    # the servo holds the side walls at 5 MPa (+-5 %) up to 90 % of the peak
    assert len(pre) > 50
    assert np.all(np.abs(pre["lateral_stress_MPa"] - 5.0) < 0.25)
    assert r.peak_stress_Pa > ucs.peak_stress_Pa + 5e6
    env = strength_envelope([ucs, r])
    assert 10 < env["friction_angle_deg"] < 60


def test_lab_test_argument_errors(spec):
    with pytest.raises(DemError, match="strain_rate_per_s=-1"):
        ucs_test(spec, ledgerwood(), strain_rate_per_s=-1)
    with pytest.raises(DemError, match="confining_stress_Pa=-1"):
        biaxial_test(spec, ledgerwood(), -1)
    with pytest.raises(DemError, match="no peak before the strain limit"):
        ucs_test(spec, ledgerwood(), strain_rate_per_s=RATE, max_strain=2e-4)
