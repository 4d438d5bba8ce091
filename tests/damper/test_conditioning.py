"""Conditioning: derivatives, frequency, identical filtering, resampling, gaps, transients,
channel-skew and fixture-mass corrections against analytic expectations."""
from dataclasses import replace

import numpy as np
import pytest

from damper.analysis import analyze_record
from damper.conditioning import (acceleration_from_displacement, condition, estimate_frequency,
                                 lowpass_sos, velocity_from_displacement, zero_phase_filter)
from labdata.virtuallab.actuator import IDEAL_RIG, LinearElement, Rig, simulate_actuator_test


@pytest.mark.parametrize("f", [4.5, 19.0])
def test_velocity_and_acceleration_exact_at_drive_frequency(f):
    fs, w = 2000.0, 2 * np.pi * f
    t = np.arange(4000) / fs
    x = 1.3 * np.sin(w * t + 0.2)
    v = velocity_from_displacement(x, fs, f)
    a = acceleration_from_displacement(x, fs, f)
    inner = slice(1, -1)
    np.testing.assert_allclose(v[inner], 1.3 * w * np.cos(w * t + 0.2)[inner], atol=1e-9 * w)
    np.testing.assert_allclose(a[inner], -1.3 * w**2 * np.sin(w * t + 0.2)[inner],
                               atol=1e-8 * w**2)


def test_uncorrected_central_difference_error_is_the_documented_sinc():
    f, fs = 19.0, 2000.0
    wdt = 2 * np.pi * f / fs
    t = np.arange(2000) / fs
    x = np.sin(2 * np.pi * f * t)
    raw = np.gradient(x, 1 / fs)
    gain = np.max(np.abs(raw[1:-1])) / (2 * np.pi * f)
    assert gain == pytest.approx(np.sin(wdt) / wdt, rel=1e-5)
    assert 1 - gain == pytest.approx(5.9e-4, rel=0.02)  # the figure quoted in the docstring


def test_frequency_estimate_accuracy(rng):
    t = np.arange(20000) / 2000.0
    for f in (4.5, 7.0, 14.0, 17.0, 19.0):
        x = 0.8 * np.sin(2 * np.pi * f * t + 1.0) + rng.normal(0, 0.02, t.size) + 0.05 * t
        f_est, amp, res = estimate_frequency(t, x)
        assert f_est == pytest.approx(f, rel=2e-5)
        assert amp == pytest.approx(0.8, rel=0.01)
        assert res == pytest.approx(0.02, rel=0.15)


def test_conditioned_frequency_is_exact_on_clean_record():
    rec, _ = simulate_actuator_test(LinearElement(2.0, 5.0), 7.0, 1.0, 3.0, rig=IDEAL_RIG,
                                    rng=np.random.default_rng(0))
    c = condition(rec.data.time_s, rec.data.displacement_mm, rec.data.force_kN, frequency_hz=7.0)
    assert c.frequency_hz == pytest.approx(7.0, rel=1e-9)


def test_same_filter_on_both_channels_keeps_their_ratio():
    """F = K x sample by sample stays F = K x after conditioning: both channels saw the same
    linear, zero-phase filter (filtering one would change the ratio)."""
    t = np.arange(12000) / 2000.0
    rng = np.random.default_rng(1)
    x = np.sin(2 * np.pi * 7 * t) + 0.3 * np.sin(2 * np.pi * 21 * t) + rng.normal(0, 0.05, t.size)
    c = condition(t, x, 4.0 * x)
    np.testing.assert_allclose(c.force_kN, 4.0 * c.displacement_mm, rtol=1e-9, atol=1e-12)
    sos, band = lowpass_sos(7.0, 2000.0)
    assert band == (0.0, 35.0)
    # gain at f0 is 1 within 1e-5 (order 4, forward-backward)
    assert c.filter_gain(7.0)[0] == pytest.approx(1.0, abs=1e-5)
    y = zero_phase_filter(sos, np.sin(2 * np.pi * 7 * t)[:, None], 2000.0, 7.0)[:, 0]
    # zero phase: the filtered sine peaks where the input does
    mid = slice(3000, 9000)
    assert np.argmax(y[mid]) == np.argmax(np.sin(2 * np.pi * 7 * t)[mid])


def test_startup_transient_dropped_and_amplitude_is_measured():
    rig = replace(Rig(), startup_cycles=3.0, amplitude_shortfall=0.05)
    rec, truth = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 2.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(2))
    a = analyze_record(rec)
    c = a.conditioned
    assert c.time_s[c.cycles[0, 0]] >= 3.0 / 7.0  # no kept cycle inside the ramp
    assert c.dropped_cycles["ramp_up"] >= 2
    assert c.amplitude_mm == pytest.approx(truth["amplitude_mm"], rel=2e-3)
    assert truth["amplitude_mm"] < 2.0
    assert a.row()["commanded_amplitude_mm"] == 2.0
    assert a.row()["amplitude_mm"] == pytest.approx(truth["amplitude_mm"], rel=2e-3)


def _check(a, truth, k_tol=0.01, c_tol=0.05):
    for m, e in a.estimates.items():
        assert e.stiffness_kN_mm == pytest.approx(truth["stiffness_kN_mm"], rel=k_tol), m
        assert e.damping_Ns_mm == pytest.approx(truth["damping_Ns_mm"], rel=c_tol), m


def test_jittered_record_is_resampled():
    rig = replace(Rig(), jitter_fraction=0.1)
    rec, truth = simulate_actuator_test(LinearElement(5.0, 20.0), 14.0, 1.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(4))
    assert np.std(np.diff(rec.data.time_s)) > 0.05 / 2000.0
    a = analyze_record(rec)
    assert any("resampled" in s for s in a.conditioned.steps)
    _check(a, truth)


def test_dropouts_marked_and_cycles_skipped():
    rig = replace(Rig(), dropout_blocks=3)
    rec, truth = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 1.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(5))
    assert truth["samples_dropped"] >= 60
    a = analyze_record(rec)
    c = a.conditioned
    assert c.dropped_cycles["invalid"] >= 3
    assert c.valid[np.concatenate([np.arange(s, e) for s, e in c.cycles])].all()
    _check(a, truth)


@pytest.mark.parametrize("f", [4.5, 14.0, 19.0])
def test_dropouts_do_not_hide_the_drive_from_the_frequency_estimate(f):
    # three lost blocks inside a 60-cycle record: dropping the gap samples before the
    # spectral estimate made the phase jump at each gap, and most such records were
    # rejected as "no drive motion"; over the gaps the uniform grid's bridge stands in
    for seed in range(2):
        rec, truth = simulate_actuator_test(LinearElement(7.5, 11.7), f, 1.0, 5.0,
                                            rig=replace(Rig(), dropout_blocks=3),
                                            rng=np.random.default_rng(seed), n_cycles=60)
        assert truth["samples_dropped"] > 0
        a = analyze_record(rec)
        assert not a.conditioned.valid.all()
        _check(a, truth)


def test_nan_samples_are_a_gap_not_a_number():
    rec, truth = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 1.0, 5.0,
                                        rng=np.random.default_rng(6))
    f = rec.data.force_kN.to_numpy().copy()
    f[3000:3010] = np.nan
    c = condition(rec.data.time_s, rec.data.displacement_mm, f, frequency_hz=7.0)
    assert any("NaN" in s for s in c.steps)
    assert c.dropped_cycles["invalid"] >= 1


@pytest.mark.parametrize("f", [7.0, 19.0])
def test_channel_skew_correction_against_analytic_shift(f):
    """Force sampled tau late multiplies K* by exp(i w tau):
    K_app = K cos(w tau) - C w sin(w tau), C_app = (K sin(w tau) + C w cos(w tau)) / w."""
    k, c_ns, tau = 7.5, 11.7, 5e-4
    rig = replace(IDEAL_RIG, channel_skew_s=tau)
    rec, truth = simulate_actuator_test(LinearElement(k, c_ns), f, 1.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(0))
    assert rec.meta["channel_skew_s"] == tau
    w = 2 * np.pi * f
    c = c_ns * 1e-3  # kN s/mm
    k_app = k * np.cos(w * tau) - c * w * np.sin(w * tau)
    c_app = (k * np.sin(w * tau) + c * w * np.cos(w * tau)) / w * 1e3
    raw = analyze_record(rec, correct_skew=False).estimates["harmonic"]
    assert raw.stiffness_kN_mm == pytest.approx(k_app, rel=2e-4)
    assert raw.damping_Ns_mm == pytest.approx(c_app, rel=2e-4)
    # 0.5 ms at 7.5 kN/mm is a C error of about K tau = 3.75 N s/mm
    assert c_app - c_ns == pytest.approx(k * tau * 1e3, rel=0.05)
    fixed = analyze_record(rec)
    assert any("skew" in s for s in fixed.conditioned.steps)
    _check(fixed, truth, k_tol=2e-4, c_tol=2e-3)


def test_unrecorded_skew_is_reported_as_a_sensitivity():
    rec, truth = simulate_actuator_test(LinearElement(7.5, 11.7), 7.0, 1.0, 5.0,
                                        rng=np.random.default_rng(0))
    del rec.meta["channel_skew_s"]
    d = analyze_record(rec).diagnostics["channel_skew"]
    # dC per 0.1 ms = K [N/mm] * 1e-4 s
    assert d.value == pytest.approx(7.5e3 * 1e-4, rel=0.01)
    assert "no skew recorded" in d.verdict


@pytest.mark.parametrize("f", [4.5, 19.0])
def test_fixture_mass_correction_against_analytic_inertia(f):
    """F_measured = F_specimen + m xddot, so uncorrected K_app = K - m w^2 (kg/s^2 = 1e-6
    kN/mm) and corrected K = K."""
    k, m = 5.0, 4.0
    rig = replace(IDEAL_RIG, fixture_mass_kg=m)
    rec, truth = simulate_actuator_test(LinearElement(k, 8.0), f, 1.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(0))
    w = 2 * np.pi * f
    raw = analyze_record(rec, correct_fixture=False).estimates["harmonic"]
    assert raw.stiffness_kN_mm == pytest.approx(k - 1e-6 * m * w**2, rel=1e-4)
    fixed = analyze_record(rec)
    for e in fixed.estimates.values():
        assert e.stiffness_kN_mm == pytest.approx(k, rel=1e-4)
        assert e.damping_Ns_mm == pytest.approx(8.0, rel=2e-3)
    assert fixed.diagnostics["fixture_inertia"].value == pytest.approx(1e-6 * m * w**2, rel=1e-3)


def test_measured_velocity_channel_is_used():
    t = np.arange(10000) / 2000.0
    w = 2 * np.pi * 7.0
    x = np.sin(w * t)
    v = w * np.cos(w * t)
    f = 2.0 * x + 30e-3 * v
    c = condition(t, x, f, velocity_mm_s=v, frequency_hz=7.0)
    assert any("measured velocity" in s for s in c.steps)
    from damper.estimators import slope_method
    assert slope_method(c).damping_Ns_mm == pytest.approx(30.0, rel=1e-5)
