"""Tapered drives, any frequency, few cycles, friction: the virtual-lab acceptance of issue 22.

References: the virtual lab's ground truth (a linear element's K and C exactly; its drive
frequency exactly), and the binomial distribution for the coverage of 95 % intervals.
"""
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from damper.analysis import analyze_record
from damper.conditioning import estimate_frequency, steady_plateau
from labdata.virtuallab.actuator import (FrictionElement, LinearElement, Rig,
                                         simulate_actuator_test)

LOSS = 0.2  # loss factor of the test element at its drive frequency (C = LOSS K / omega)


def _tapered(f, steady, rng, rest_cycles=0.9, k=7.5, fs=None, rig=None):
    rig = rig or Rig(startup_cycles=2.0, rampdown_cycles=2.0, rest_s=rest_cycles / f)
    c = LOSS * k * 1e3 / (2 * np.pi * f)  # N s/mm
    fs = fs or 200.0 * f
    return simulate_actuator_test(LinearElement(k, c), f, 1.0, 5.0, rig=rig, rng=rng,
                                  n_cycles=steady, sample_rate_hz=fs)


@pytest.mark.parametrize("f", [0.05, 0.25, 1.0, 10.0])
@pytest.mark.parametrize("steady", [2, 3])
def test_tapered_drive_accuracy(f, steady):
    """Rest, 2-cycle ramp up, 2-3 steady cycles, 2-cycle ramp down at 30 dB SNR: K within 1 %,
    C within 5 %, frequency within 0.1 % of the truth, over 5 seeds; ramps counted."""
    for seed in range(5):
        rec, truth = _tapered(f, steady, np.random.default_rng(seed))
        a = analyze_record(rec)
        c = a.conditioned
        assert c.frequency_hz == pytest.approx(f, rel=1e-3)
        assert a.stiffness_kN_mm == pytest.approx(truth["stiffness_kN_mm"], rel=0.01)
        assert a.damping_Ns_mm == pytest.approx(truth["damping_Ns_mm"], rel=0.05)
        assert c.dropped_cycles["ramp_up"] >= 1
        assert 2 <= c.n_cycles <= steady + 2
        row = a.row()
        assert row["ramp_up_cycles"] == c.dropped_cycles["ramp_up"]
        assert a.diagnostics["cycle_count"].flagged  # fewer than 5: QC warning


def test_frequency_unbiased_by_taper_smoothing_and_offset():
    """A 0.5 Hz tapered drive with a mean offset, smoothed by a moving average of a tenth of a
    period (as the UTFSM files are): estimated within 0.1 %, metadata 0.5 Hz not refused."""
    rng = np.random.default_rng(3)
    rec, truth = _tapered(0.5, 3, rng, fs=200.0)
    d = rec.data
    n = 40  # one tenth of the 400-sample period
    kernel = np.ones(n) / n
    for col in ("displacement_mm", "force_kN"):
        d[col] = np.convolve(d[col].to_numpy(), kernel, mode="same") + 3.0
    a = analyze_record(rec)
    assert a.conditioned.frequency_hz == pytest.approx(0.5, rel=1e-3)
    assert not a.diagnostics["frequency_metadata"].flagged


def test_low_frequency_no_floor():
    """0.01 Hz and 0.25 Hz drives are analysed (the old code refused below 0.5 Hz)."""
    for f in (0.01, 0.25):
        rec, truth = _tapered(f, 4, np.random.default_rng(1), fs=50.0 * f * 4)
        a = analyze_record(rec)
        assert a.conditioned.frequency_hz == pytest.approx(f, rel=1e-3)
        assert a.stiffness_kN_mm == pytest.approx(truth["stiffness_kN_mm"], rel=0.01)
    t = np.arange(20000) / 100.0   # 200 s at 100 Hz, 0.02 Hz: no floor in estimate_frequency
    f_est, amp, _ = estimate_frequency(t, 2.0 * np.sin(2 * np.pi * 0.02 * t))
    assert f_est == pytest.approx(0.02, rel=2e-3) and amp == pytest.approx(2.0, rel=0.05)


def test_high_frequency_few_samples_per_cycle():
    """500 Hz at 9 kHz (18 samples a cycle): correct within 1 % K, 5 % C and a QC note;
    6 samples a cycle is refused with the numbers."""
    rig = Rig(startup_cycles=2.0, rampdown_cycles=2.0)
    rec, truth = simulate_actuator_test(LinearElement(7.5, LOSS * 7.5e3 / (2 * np.pi * 500)),
                                        500.0, 1.0, 5.0, rig=rig, n_cycles=30,
                                        sample_rate_hz=9_000.0, rng=np.random.default_rng(0))
    a = analyze_record(rec)
    assert a.stiffness_kN_mm == pytest.approx(truth["stiffness_kN_mm"], rel=0.01)
    assert a.damping_Ns_mm == pytest.approx(truth["damping_Ns_mm"], rel=0.05)
    assert a.diagnostics["sampling"].flagged and "18 samples a drive cycle" in \
        a.diagnostics["sampling"].verdict
    from labdata.errors import InputError
    rec, _ = simulate_actuator_test(LinearElement(7.5, 1.0), 500.0, 1.0, 5.0, rig=rig,
                                    n_cycles=30, sample_rate_hz=3000.0,
                                    rng=np.random.default_rng(0))
    with pytest.raises(InputError, match=r"only 6 samples a drive cycle"):
        analyze_record(rec)


def test_steady_plateau_counts_ramps():
    a = np.array([0.0, 0.3, 0.9, 1.0, 1.001, 0.999, 0.7, 0.2])
    keep, up, down, off = steady_plateau(a)
    assert keep.tolist() == [False, False, False, True, True, True, False, False]
    assert (up, down, off) == (3, 2, 0)


def _coverage(n_records, cycle_counts, seed):
    rng = np.random.default_rng(seed)
    hit_k = hit_c = exact = 0
    rig = Rig(startup_cycles=1.0, rampdown_cycles=1.0, amplitude_shortfall=0.0)
    for i in range(n_records):
        n = cycle_counts[i % len(cycle_counts)]
        # n + 1 steady cycles between 1-cycle ramps hold n whole maximum-to-maximum cycles
        rec, truth = simulate_actuator_test(LinearElement(5.0, LOSS * 5e3 / (2 * np.pi * 2.0)),
                                            2.0, 1.0, 5.0, rig=rig, n_cycles=n + 1,
                                            sample_rate_hz=200.0, rng=rng)
        a = analyze_record(rec, diagnostics=False, methods=("harmonic",))
        exact += a.conditioned.n_cycles == n
        e = a.estimates["harmonic"]
        hit_k += e.stiffness_ci_kN_mm[0] <= truth["stiffness_kN_mm"] <= e.stiffness_ci_kN_mm[1]
        hit_c += e.damping_ci_Ns_mm[0] <= truth["damping_Ns_mm"] <= e.damping_ci_Ns_mm[1]
    # two-sided 99 % band of the number of hits for a true 95 % interval
    lo, hi = stats.binom.ppf([0.005, 0.995], n_records, 0.95)
    assert exact >= 0.8 * n_records  # the intervals are tested at the cycle counts named
    return hit_k, hit_c, lo, hi


def test_interval_coverage_few_cycles():
    """200 seeded records at 2, 3 and 5 steady cycles: the harmonic K and C intervals cover the
    truth as often as a 95 % interval should (inside the binomial 99 % band)."""
    hit_k, hit_c, lo, hi = _coverage(200, (2, 3, 5), seed=11)
    assert lo <= hit_k <= hi, (hit_k, lo, hi)
    assert lo <= hit_c <= hi, (hit_c, lo, hi)


@pytest.mark.slow
@pytest.mark.parametrize("cycles", [2, 3, 5])
def test_interval_coverage_each_cycle_count(cycles):
    hit_k, hit_c, lo, hi = _coverage(200, (cycles,), seed=100 + cycles)
    assert lo <= hit_k <= hi and lo <= hit_c <= hi, (hit_k, hit_c, lo, hi)


def test_friction_flagged_linear_not():
    """Coulomb friction at 5-50 % of the elastic force amplitude is flagged by yield_friction
    in >= 95 % of records with the friction force in its interval; a linear element in <= 2 %."""
    rng = np.random.default_rng(5)
    rig = replace(Rig(), startup_cycles=2.0)
    flagged, covered, n = 0, 0, 0
    for share in (0.05, 0.1, 0.2, 0.35, 0.5):
        for _ in range(8):
            k, x = rng.uniform(2, 10), 1.0
            f = float(rng.choice([4.5, 7.0, 14.0, 19.0]))
            fc = share * k * x
            el = FrictionElement(k, rng.uniform(2, 20), fc, smoothing_mm_s=0.5)
            rec, truth = simulate_actuator_test(el, f, x, 5.0, rig=rig, n_cycles=12, rng=rng)
            d = analyze_record(rec).diagnostics["yield_friction"]
            n += 1
            flagged += d.flagged
            covered += abs(d.details["yield_force_kN"] / fc - 1) < 0.15
    assert flagged >= 0.95 * n
    assert covered >= 0.9 * n
    false = 0
    for i in range(100):
        f = float(rng.choice([4.5, 7.0, 14.0, 19.0]))
        rec, _ = simulate_actuator_test(LinearElement(rng.uniform(2, 10), rng.uniform(2, 20)), f,
                                        1.0, 5.0, rig=rig, n_cycles=12, rng=rng)
        false += analyze_record(rec).diagnostics["yield_friction"].flagged
    assert false <= 2


def test_low_samples_per_cycle_with_quantised_velocity():
    """50 samples a cycle (UTFPR-like: 1 Hz at 50 Hz, 1.8 s at rest first) with a measured
    velocity channel quantised to 0.5 mm/s: every estimator stays within 1 % (K) and 5 % (C)."""
    rig = Rig(startup_cycles=2.0, rampdown_cycles=1.0, rest_s=1.8)
    # kN/mm, N s/mm: loss factor ~1 (with an MR-damper-like 6 the small elastic part of the
    # force, not the sampling, sets K's random error at 30 dB: see the intervals)
    k, c = 0.02, 3.0
    rec, truth = simulate_actuator_test(LinearElement(k, c), 1.0, 10.0, 0.12, rig=rig,
                                        n_cycles=12, sample_rate_hz=50.0,
                                        rng=np.random.default_rng(4))
    d = rec.data
    v = np.gradient(d["displacement_mm"].to_numpy(), d["time_s"].to_numpy())
    d["velocity_mm_s"] = np.round(v / 0.5) * 0.5
    a = analyze_record(rec)
    assert a.diagnostics["sampling"].value == pytest.approx(50, rel=1e-3)
    for m, e in a.estimates.items():
        assert e.stiffness_kN_mm == pytest.approx(truth["stiffness_kN_mm"], rel=0.01), m
        assert e.damping_Ns_mm == pytest.approx(truth["damping_Ns_mm"], rel=0.05), m
    assert a.conditioned.dropped_cycles["ramp_up"] >= 1
