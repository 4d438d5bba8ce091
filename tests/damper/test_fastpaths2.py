"""Shared intermediate results of the per-record analysis equal a recomputation, bit for bit.

`damper.conditioning.condition` now hands the estimators its drive-phase trig, its per-cycle
``[1, cos, sin]`` fits and the kept-cycle index, and the estimators share their per-cycle
moments. Each shared value is checked here against the independent computation it replaces
(the code path used before the sharing), with ``numpy.array_equal``: no tolerance, because
the point of the sharing is that no result changes at all.
"""
from dataclasses import replace

import numpy as np
import pytest

from damper.conditioning import (_cycle_amplitudes, _select_cycles, condition,
                                 cycle_samples)
from damper.estimators import _Cycles, _per_cycle_joint, estimate_all, harmonic_method
from damper.lsq import batched_lstsq
from labdata.virtuallab.actuator import (LinearElement, generate_actuator_campaign,
                                         simulate_actuator_test)


def _conditioned(seed=7, f=19.0):
    rec, _ = simulate_actuator_test(LinearElement(7.5, 11.7), f, 1.0, 5.0,
                                    rng=np.random.default_rng(seed), n_cycles=40)
    d = rec.data
    return condition(d["time_s"].to_numpy(float), d["displacement_mm"].to_numpy(float),
                     d["force_kN"].to_numpy(float), frequency_hz=f)


@pytest.fixture(scope="module")
def conds():
    out = [_conditioned(s, f) for s, f in enumerate((4.5, 7.0, 14.0, 17.0, 19.0, 19.0, 7.0))]
    # nonlinear elements too (friction, cubic stiffness...): the sharing must not depend on
    # the element
    for rec, _ in generate_actuator_campaign(np.random.default_rng(3), size="small"):
        d = rec.data
        out.append(condition(d["time_s"].to_numpy(float), d["displacement_mm"].to_numpy(float),
                             d["force_kN"].to_numpy(float),
                             frequency_hz=rec.meta.get("frequency_hz")))
    return out


def test_shared_trig_equals_recomputed(conds):
    shared = 0
    for c in conds:
        if c._trig is None:
            continue
        shared += 1
        th = c.omega * (c.time_s - c.time_ref_s)
        assert np.array_equal(c._trig[0], th)
        assert np.array_equal(c._trig[1], np.cos(th))
        assert np.array_equal(c._trig[2], np.sin(th))
    assert shared > 0  # the shared path is exercised


def test_shared_cycle_fit_equals_harmonic_regression(conds):
    used = 0
    for c in conds:
        fit = c.cycle_fit()
        idx, labels = cycle_samples(c.cycles)
        th = c.omega * (c.time_s[idx] - c.time_ref_s)
        cols = (np.ones_like(th), np.cos(th), np.sin(th))
        ref = batched_lstsq(cols, (c.displacement_mm[idx], c.force_kN[idx]), labels,
                            c.n_cycles)
        if fit is not None:
            used += 1
            assert np.array_equal(fit[0], ref[0]) and np.array_equal(fit[1], ref[1])
        # and the harmonic estimator gives the same numbers with or without it
        fresh = replace(c, _trig=None, _cycle_fit=None, _cycle_index=None)
        assert fresh.cycle_fit() is None
        a, b = harmonic_method(c), harmonic_method(fresh)
        assert a.stiffness_kN_mm == b.stiffness_kN_mm
        assert a.damping_Ns_mm == b.damping_Ns_mm
        assert a.extras["loss_factor"] == b.extras["loss_factor"]
    assert used > 0


def test_cycle_fit_not_reused_for_other_arrays(conds):
    c = conds[0]
    assert c.cycle_fit() is not None or c._cycle_fit is None
    other = replace(c, force_kN=2.0 * c.force_kN)
    assert other.cycle_fit() is None  # the cache belongs to the arrays it was built on
    est = harmonic_method(other)
    assert est.stiffness_kN_mm == pytest.approx(2.0 * harmonic_method(c).stiffness_kN_mm,
                                                rel=1e-12)


def test_cycle_index_cached_read_only(conds):
    c = conds[1]
    idx, labels = c.cycle_index()
    ref_idx, ref_labels = cycle_samples(c.cycles)
    assert np.array_equal(idx, ref_idx) and np.array_equal(labels, ref_labels)
    assert c.cycle_index()[0] is idx  # built once
    with pytest.raises(ValueError, match="read-only"):
        idx[0] = 0
    other = replace(c, cycles=c.cycles[1:].copy())
    assert np.array_equal(other.cycle_index()[0], cycle_samples(c.cycles[1:])[0])


def test_select_cycles_with_shared_trig(conds):
    for c in conds[:5]:
        tc = c.time_s - c.time_ref_s
        w = c.omega
        args = (c.displacement_mm, tc, w, c.valid, c.sample_rate_hz, "r", 3)
        a = _select_cycles(*args)
        b = _select_cycles(*args, trig=(np.cos(w * tc), np.sin(w * tc)))
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
        assert a[2] == b[2] and a[3] == b[3]
        amp_a = _cycle_amplitudes(c.displacement_mm, tc, w, c.cycles)
        amp_b = _cycle_amplitudes(c.displacement_mm, tc, w, c.cycles,
                                  trig=(np.cos(w * tc), np.sin(w * tc)))
        assert np.array_equal(amp_a, amp_b)


def test_moments_and_joint_per_cycle_equal_batched_lstsq(conds):
    for c in conds:
        cyc = _Cycles(c)
        for a, b in (("x", None), ("f", None), ("x", "x"), ("x", "f"), ("v", "x"), ("f", "v")):
            ref = np.bincount(cyc.labels, getattr(cyc, a) if b is None
                              else getattr(cyc, a) * getattr(cyc, b), minlength=cyc.n)
            assert np.array_equal(cyc.moment(a, b), ref)
        assert cyc.moment("x", "v") is cyc.moment("v", "x")  # formed once
        ref = batched_lstsq([np.ones_like(cyc.x), cyc.x, cyc.v], cyc.f, cyc.labels, cyc.n)
        assert np.array_equal(_per_cycle_joint(_Cycles(c)), ref)


def test_estimates_unchanged_by_sharing(conds):
    for c in conds[:6]:
        fresh = replace(c, _trig=None, _cycle_fit=None, _cycle_index=None)
        a, b = estimate_all(c), estimate_all(fresh)
        for m in a:
            assert a[m].stiffness_kN_mm == b[m].stiffness_kN_mm
            assert a[m].damping_Ns_mm == b[m].damping_Ns_mm
            assert a[m].stiffness_ci_kN_mm == b[m].stiffness_ci_kN_mm
            assert a[m].damping_ci_Ns_mm == b[m].damping_ci_Ns_mm


def test_hann_window_equals_where_reference():
    from damper.estimators import _hann_window
    rng = np.random.default_rng(5)
    p = rng.uniform(-np.pi, np.pi, 5001)
    p[:3] = (np.deg2rad(45.0), -np.deg2rad(45.0), 0.0)  # window edges and centre
    for win in (np.deg2rad(45.0), np.deg2rad(10.0), 4.0):
        ref = np.where(np.abs(p) < win, np.cos(0.5 * np.pi * p / win) ** 2, 0.0)
        assert np.array_equal(_hann_window(p, win), ref)


def test_column_std_equals_numpy_std_axis0():
    from damper.diagnostics import _column_std
    rng = np.random.default_rng(11)
    for _ in range(300):
        n, k = int(rng.integers(1, 30000)), int(rng.integers(1, 6))
        a = rng.normal(0, rng.uniform(1e-6, 100), (n, k)) + rng.normal(0, 50, k)
        assert np.array_equal(_column_std(a), a.std(axis=0)), (n, k)
    f = np.asfortranarray(rng.normal(size=(500, 2)))  # another layout: numpy's own path
    assert np.array_equal(_column_std(f), f.std(axis=0))


def test_batched_lstsq_constant_shorthand_equals_ones_column():
    rng = np.random.default_rng(2)
    labels = np.repeat(np.arange(12), rng.integers(30, 60, 12))
    n = len(labels)
    c, s = np.cos(np.linspace(0, 80, n)), np.sin(np.linspace(0, 80, n))
    y1, y2 = rng.normal(size=n), rng.normal(size=n) + 3 * c
    ref = batched_lstsq((np.ones(n), c, s), (y1, y2), labels, 12)
    got = batched_lstsq((1.0, c, s), (y1, y2), labels, 12)
    assert all(np.array_equal(a, b) for a, b in zip(ref, got))
    # the constant in another position, and a single response
    assert np.array_equal(batched_lstsq((c, 1.0), y1, labels, 12),
                          batched_lstsq((c, np.ones(n)), y1, labels, 12))
