"""Estimator accuracy and interval coverage against known truth.

Truth is the element's first-harmonic describing function at the true amplitude, which for
the linear elements used here is exactly the simulated K and C (for the standard linear
solid rubber, Re and Im of its complex stiffness)."""
import numpy as np
import pytest
from scipy import stats

from damper.analysis import analyze_arrays, analyze_record
from damper.conditioning import condition
from damper.estimators import METHODS, cycle_interval, estimate_all, joint_least_squares
from labdata.errors import InputError
from labdata.virtuallab.actuator import (IDEAL_RIG, CubicSpring, LinearElement,
                                         generate_actuator_campaign, simulate_actuator_test)


def _binomial_band(n, p=0.95, alpha=1e-3):
    """Two-sided (1 - alpha) acceptance band for a coverage fraction of n Bernoulli trials."""
    lo = stats.binom.ppf(alpha / 2, n, p) / n
    hi = stats.binom.ppf(1 - alpha / 2, n, p) / n
    return lo, hi


def test_whole_matrix_linear_k_within_1pct_c_within_5pct(linear_matrix):
    assert len(linear_matrix) == 200
    worst = {}
    for rec, truth, a in linear_matrix:
        for m in METHODS:
            e = a.estimates[m]
            ek = abs(e.stiffness_kN_mm / truth["stiffness_kN_mm"] - 1)
            ec = abs(e.damping_Ns_mm / truth["damping_Ns_mm"] - 1)
            worst[m] = max(worst.get(m, (0, 0))[0], ek), max(worst.get(m, (0, 0))[1], ec)
            assert ek < 0.01, (rec.name, m, e.stiffness_kN_mm, truth["stiffness_kN_mm"])
            assert ec < 0.05, (rec.name, m, e.damping_Ns_mm, truth["damping_Ns_mm"])
    # the margin is large: every method is within 0.5 % (K) and 4 % (C) on this campaign
    assert max(w[0] for w in worst.values()) < 0.005
    assert max(w[1] for w in worst.values()) < 0.04


def test_interval_coverage_about_95pct(linear_matrix):
    """Each of the 200 records is one Bernoulli trial per method and quantity; with honest
    95 % intervals the coverage lies in the 99.9 % binomial band [0.895, 0.99]."""
    n = len(linear_matrix)
    lo, hi = _binomial_band(n)
    for m in METHODS:
        for q, key, truth_key in (("K", "stiffness", "stiffness_kN_mm"),
                                  ("C", "damping", "damping_Ns_mm")):
            hits = 0
            for _, truth, a in linear_matrix:
                e = a.estimates[m]
                ci = e.stiffness_ci_kN_mm if q == "K" else e.damping_ci_Ns_mm
                hits += ci[0] <= truth[truth_key] <= ci[1]
            assert lo <= hits / n <= hi, (m, q, hits / n, (lo, hi))


@pytest.mark.slow
def test_interval_coverage_many_seeds():
    """1000 records (5 seeds x the thesis matrix): coverage in the 99.9 % band [0.926, 0.971]."""
    hits, n = {}, 0
    for seed in range(5):
        for rec, truth in generate_actuator_campaign(np.random.default_rng(seed)):
            a = analyze_record(rec, diagnostics=False)
            n += 1
            for m, e in a.estimates.items():
                hits[(m, "K")] = hits.get((m, "K"), 0) + (
                    e.stiffness_ci_kN_mm[0] <= truth["stiffness_kN_mm"] <= e.stiffness_ci_kN_mm[1])
                hits[(m, "C")] = hits.get((m, "C"), 0) + (
                    e.damping_ci_Ns_mm[0] <= truth["damping_Ns_mm"] <= e.damping_ci_Ns_mm[1])
    lo, hi = _binomial_band(n)
    for key, h in hits.items():
        assert lo <= h / n <= hi, (key, h / n, (lo, hi))


def _ellipse(k=5.0, c_ns_mm=20.0, f=7.0, amp=1.2, fs=2000.0, cycles=20, phase=0.3):
    t = np.arange(int(cycles * fs / f)) / fs
    w = 2 * np.pi * f
    x = amp * np.sin(w * t + phase)
    v = amp * w * np.cos(w * t + phase)
    return t, x, 3.0 + k * x + 1e-3 * c_ns_mm * v


def test_exact_ellipse_every_method_exact():
    """Noise-free steady ellipse given as plain arrays: each method returns K and C to 1e-5
    (what remains is the low-pass's edge transient in the kept cycles), the energy method's
    turning-point secant to 1e-4 (its Hann windows hold ~10 samples after decimation)."""
    t, x, f = _ellipse()
    a = analyze_arrays(t, x, f, meta={"frequency_hz": 7.0})
    for m, e in a.estimates.items():
        assert e.stiffness_kN_mm == pytest.approx(5.0, rel=1e-4 if m == "energy" else 1e-5), m
        assert e.damping_Ns_mm == pytest.approx(20.0, rel=1e-5), m
    h = a.estimates["harmonic"].extras
    # tan(delta) = w C / K (C in kN s/mm)
    assert h["loss_factor"] == pytest.approx(2 * np.pi * 7.0 * 20e-3 / 5.0, rel=1e-5)
    assert a.conditioned.mean_force_kN == pytest.approx(3.0, abs=1e-6)


def test_loop_area_is_pi_c_omega_x_squared():
    t, x, f = _ellipse(k=2.0, c_ns_mm=50.0, f=14.0, amp=0.8)
    cond = condition(t, x, f, frequency_hz=14.0)
    e = estimate_all(cond, methods=("energy",))["energy"]
    w_expected = np.pi * 50e-3 * (2 * np.pi * 14.0) * 0.8**2  # kN mm = J
    # cycles of a whole number of samples close the loop to O((w dt)^2): 2e-4 at 40/cycle
    np.testing.assert_allclose(e.per_cycle["energy_J"], w_expected, rtol=2e-4)
    assert e.damping_Ns_mm == pytest.approx(50.0, rel=2e-4)


def test_cycle_interval_matches_t_formula():
    v = np.array([1.0, 1.2, 0.9, 1.1, 1.05])
    m, (lo, hi), df = cycle_interval(v)
    half = stats.t.ppf(0.975, 4) * v.std(ddof=1) / np.sqrt(5)
    assert (m, lo, hi, df) == pytest.approx((v.mean(), v.mean() - half, v.mean() + half, 4))


def test_joint_ls_statsmodels_results_and_options():
    rec, truth = simulate_actuator_test(LinearElement(3.0, 15.0), 7.0, 1.0, 5.0,
                                        rng=np.random.default_rng(3))
    a = analyze_record(rec)
    res = a.estimates["joint_ls"].results
    assert "cluster" in res.summary().as_text()
    assert res.cov_type == "cluster" and res.use_t
    assert res.df_resid_inference == a.conditioned.n_cycles - 1
    cond = a.conditioned
    hac = joint_least_squares(cond, cov_type="HAC")
    assert hac.results.cov_type == "HAC"
    assert hac.stiffness_ci_kN_mm[0] < truth["stiffness_kN_mm"] < hac.stiffness_ci_kN_mm[1] or \
        abs(hac.stiffness_kN_mm / truth["stiffness_kN_mm"] - 1) < 0.005
    with pytest.raises(InputError, match="cov_type: expected 'cluster' or 'HAC'"):
        joint_least_squares(cond, cov_type="OLS")
    with pytest.raises(InputError, match="extra_terms: unknown term 'x4'"):
        joint_least_squares(cond, extra_terms=("x4",))
    with pytest.raises(InputError, match="methods: unknown estimator 'psd'"):
        estimate_all(cond, methods=("psd",))


def test_joint_ls_extra_cubic_term_recovers_k3():
    k3 = 0.8
    rec, truth = simulate_actuator_test(CubicSpring(5.0, 10.0, k3), 7.0, 1.5, 5.0, rig=IDEAL_RIG,
                                        rng=np.random.default_rng(0))
    a = analyze_record(rec, joint_extra_terms=("x3",))
    e = a.estimates["joint_ls"]
    # the low-pass passes the 3rd harmonic of x^3 nearly unchanged: 2 % tolerance
    assert e.extras["x3_coef"] == pytest.approx(k3, rel=0.02)
    assert e.stiffness_kN_mm == pytest.approx(5.0, rel=0.01)
