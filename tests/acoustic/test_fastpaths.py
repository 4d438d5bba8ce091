"""The fast paths of the AE pipeline against slow, obviously-correct references.

The kernels repeat numpy's and obspy's arithmetic operation for operation, so the
comparisons are exact (bit for bit), not within a tolerance.
"""
import math

import numpy as np
import pandas as pd
import pytest
from obspy.signal.filter import bandpass

from acoustic.analysis import clipped_records
from acoustic.conditioning import bandpass_sos, condition_stack, detrend_linear, noise_floor
from acoustic.features import hit_features
from acoustic.hits import threshold_hits
from acoustic.kernels import pairwise_sum, segment_argmin, sos_zerophase_rows, window_abs_max
from acoustic.stack import stack_stream
from labdata.virtuallab import ae

from .acoustic_reference import clipped_records_py, hit_features_py, zerophase_py

FS = 10e6


@pytest.mark.parametrize("n_rows", [1, 15, 16, 17, 33])
def test_blocked_filter_is_obspy_for_any_row_count(rng, n_rows):
    x = rng.normal(size=(n_rows, 2500))
    sos = bandpass_sos(20e3, 1e6, FS, 4)
    got = sos_zerophase_rows(sos, x)
    # obspy row by row (its axis argument needs obspy >= 1.5); to round-off, not bit for
    # bit: equal on the builds tested, but another scipy build may round differently
    ref = np.array([bandpass(r, 20e3, 1e6, FS, corners=4, zerophase=True) for r in x])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
    np.testing.assert_allclose(got[-1], zerophase_py(sos, x[-1]), rtol=0, atol=1e-12)
    # float32 input is widened exactly, and the input is left alone
    x32 = x.astype(np.float32)
    keep = x32.copy()
    np.testing.assert_array_equal(sos_zerophase_rows(sos, x32),
                                  sos_zerophase_rows(sos, x32.astype(np.float64)))
    np.testing.assert_array_equal(x32, keep)


def test_pairwise_sum_is_accurate_as_numpys_sum(rng):
    # Reference: math.fsum (exactly rounded). Pairwise summation's error bound is
    # about log2(n) eps sum|x|; numpy's sum is pairwise too, and on numpy 2.4 the two
    # agree bit for bit, but numpy 1.26 peels unaligned views differently (100,003 values
    # from offset 3 differed in the last bit), so the test checks the bound, not equality.
    eps = np.finfo(float).eps
    for n in list(range(0, 300)) + [1000, 4097, 16384, 100_003]:
        x = rng.normal(size=n + 3) * 10.0 ** rng.uniform(-6, 3)
        exact = math.fsum(x[3:])
        bound = (2.0 * np.log2(n + 2) + 2.0) * eps * float(np.sum(np.abs(x[3:])))
        assert abs(pairwise_sum(x, 3, n) - exact) <= bound, n
        assert abs(x[3:].sum() - exact) <= bound, n   # the bound is numpy's too
    # a plain left-to-right sum differs, so the test can tell them apart
    x = rng.normal(size=100_003)
    plain = 0.0
    for v in x:
        plain += v
    assert plain != x.sum()


def test_segment_argmin_and_window_max_match_numpy(rng):
    vals = rng.normal(size=200)
    vals[50:60] = vals[50:60].min() - 1.0            # ties: the first one counts
    vals[120] = np.inf
    offs = np.array([0, 10, 55, 61, 120, 121, 200])
    got = segment_argmin(vals, offs)
    assert got.tolist() == [int(np.argmin(vals[a:b])) for a, b in zip(offs[:-1], offs[1:])]
    x = rng.normal(size=(3, 50))
    rows, i0, i1 = np.array([0, 2, 1]), np.array([5, 49, 10]), np.array([20, 60, 10])
    got = window_abs_max(x, rows, i0, i1)
    assert got[0] == np.abs(x[0, 5:20]).max() and got[1] == abs(x[2, 49])
    assert np.isnan(got[2])                           # empty window: no amplitude


@pytest.fixture(scope="module")
def conditioned():
    rec, _ = ae.simulate_ae_run(np.random.default_rng(11), 1.5, event_rate_per_s=60)
    stack = stack_stream(rec)
    flat = stack.with_data(detrend_linear(stack.data))
    det = condition_stack(flat, 20.0, (50e3, 300e3), detrend=False).data
    mea = condition_stack(flat, 20.0, (20e3, 1e6), detrend=False).data
    thr = 6 * np.median(noise_floor(det, (1000, 4500)))
    sig = noise_floor(mea, (1000, 4500))
    return stack, det, mea, thr, sig


@pytest.mark.parametrize("pick_on", ["auto", "detect", "measure"])
def test_batched_hit_features_equal_the_per_hit_loop(conditioned, pick_on):
    stack, det, mea, thr, sig = conditioned
    search = (1000, det.shape[1] - 1000)
    hits = threshold_hits(det, thr, FS, search=search)
    assert len(hits) > 50 and hits["split"].any()     # overlapping bursts are in the run
    kw = dict(hdt_s=200e-6, pdt_s=50e-6, pick_window_s=100e-6, search=search, pick_on=pick_on)
    got = hit_features(hits, det, mea, FS, stack.start_ns, sig, **kw)
    ref = hit_features_py(hits, det, mea, FS, stack.start_ns, sig, **kw)
    _equal_but_flatness(got, ref)


def _equal_but_flatness(got, ref):
    """Bit for bit, except the spectral flatness: a mean of logs summed in another order
    (2-D rows against 1-D), equal to rounding."""
    np.testing.assert_allclose(got.pop("spectral_flatness"), ref.pop("spectral_flatness"),
                               rtol=1e-9)
    pd.testing.assert_frame_equal(got, ref, check_exact=True)


def test_batched_hit_features_without_search_range_and_without_hits(conditioned):
    stack, det, mea, thr, sig = conditioned
    hits = threshold_hits(det[:40], thr, FS, split=False)
    got = hit_features(hits, det[:40], mea[:40], FS, stack.start_ns[:40], sig[:40],
                       flatness_band_hz=(20e3, 1e6))
    ref = hit_features_py(hits, det[:40], mea[:40], FS, stack.start_ns[:40], sig[:40],
                          flatness_band_hz=(20e3, 1e6))
    _equal_but_flatness(got, ref)
    none = threshold_hits(det[:4], 1e3, FS)
    assert len(none) == 0
    got = hit_features(none, det[:4], mea[:4], FS, stack.start_ns[:4], sig[:4])
    assert len(got) == 0 and list(got.columns) == list(
        hit_features_py(none, det[:4], mea[:4], FS, stack.start_ns[:4], sig[:4]).columns)


@pytest.mark.parametrize("full_scale", [None, 5.0])
@pytest.mark.parametrize("run_length", [1, 3, 5])
def test_clipped_records_match_the_sample_loop(rng, full_scale, run_length):
    x = rng.normal(scale=1.0, size=(12, 400))
    for r, n in [(1, 2), (3, 3), (5, 6), (7, 1)]:           # flat tops of n samples
        x[r, 100:100 + n] = 5.0 if r % 2 else -5.0
    x[9, 200:204] = 4.999                                    # a code below the rail
    x[10] = 0.0                                              # a dead record
    got = clipped_records(x, full_scale, run_length)
    np.testing.assert_array_equal(got, clipped_records_py(x, full_scale, run_length))
    # a record's own maximum is a one-sample 'flat top' when no rail is given
    assert got[5] and got[0] == (run_length == 1 and full_scale is None)
    assert not got[10]


def test_one_pass_detrend_is_the_numpy_expression_bit_for_bit(rng):
    x = rng.normal(size=(7, 3001)) + np.linspace(0, 5, 3001)
    t = np.arange(3001, dtype=float) - 1500.0
    beta = (x @ t) / float(t @ t)
    ref = x - x.mean(axis=-1, keepdims=True) - beta[..., None] * t
    np.testing.assert_array_equal(detrend_linear(x), ref)
    x1 = x[0]                                   # 1-D: the numpy expression itself
    b1 = (x1 @ t) / float(t @ t)
    np.testing.assert_array_equal(detrend_linear(x1), x1 - x1.mean() - b1 * t)


def test_filter_scale_is_the_gain_division_bit_for_bit(rng):
    x = rng.normal(size=(5, 2000))
    sos = bandpass_sos(50e3, 300e3, FS, 4)
    g = 1.0 / 10.0 ** (20.0 / 20.0)
    np.testing.assert_array_equal(sos_zerophase_rows(sos, x, scale=g),
                                  sos_zerophase_rows(sos, x) * g)


def test_row_checks_match_numpy(rng):
    from acoustic.kernels import row_checks
    x = rng.normal(size=(6, 500))
    x[1] = 0.25
    x[2, 300] = np.nan
    x[3, 0] = np.inf
    x[4] = 0.0
    x[4, 499] = 1e-300                 # one differing sample is not constant
    finite, const = row_checks(x)
    np.testing.assert_array_equal(finite, np.isfinite(x).all(axis=1))
    np.testing.assert_array_equal(const[[0, 1, 4, 5]],
                                  np.all(x == x[:, :1], axis=1)[[0, 1, 4, 5]])
    assert const.tolist()[:2] == [False, True]
