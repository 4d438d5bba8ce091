"""Conditioning: the stacked numba path equals obspy's per-trace processing."""
import numpy as np
import pytest
import scipy.signal
from obspy import Stream, Trace
from obspy.signal.filter import bandpass

from acoustic.conditioning import (band_energy_fraction, bandpass_sos, condition_stack,
                                   condition_stream, detrend_linear, edge_samples, gain_factor,
                                   noise_floor)
from acoustic.kernels import sos_zerophase_rows
from acoustic.stack import stack_stream
from .acoustic_reference import zerophase_py
from labdata.errors import InputError

FS = 10e6


def _stream(rng, n=5, npts=4096):
    traces = []
    for i in range(n):
        tr = Trace(rng.normal(0, 1e-2, npts) + 0.3 + 1e-5 * np.arange(npts))
        tr.stats.sampling_rate = FS
        tr.stats.station = f"S{i % 4 + 1}"
        tr.stats.network, tr.stats.channel = "AE", "HHZ"
        traces.append(tr)
    return Stream(traces)


def test_stack_path_equals_obspy_trace_methods(rng):
    st = _stream(rng)
    ref = condition_stream(st, 20.0)
    got = condition_stack(stack_stream(st), 20.0)
    for tr, row in zip(ref, got.data):
        np.testing.assert_allclose(row, tr.data, rtol=0, atol=1e-12)
    assert "divided by preamp gain" in ref[0].stats.processing[-1]


def test_numba_filter_is_obspy_bandpass_and_not_sosfiltfilt(rng):
    x = rng.normal(size=(19, 3000))          # 19: not a multiple of the 16-trace block
    sos = bandpass_sos(50e3, 300e3, FS, 4)
    got = sos_zerophase_rows(sos, x)
    # obspy's filter row by row (its ``axis`` argument needs obspy >= 1.5). The kernel
    # runs scipy.signal.sosfilt's recursion in the same order, and on the builds tested
    # (scipy 1.11 and 1.17) it agrees bit for bit; a scipy build compiled with FMA
    # contraction or another loop order may round differently, so the test allows
    # round-off: 1e-12 of the signal's scale, far below any filter-design difference
    # (the sosfiltfilt check below differs by more than 1e-3 of it).
    ref = np.array([bandpass(row, 50e3, 300e3, FS, corners=4, zerophase=True) for row in x])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
    np.testing.assert_allclose(got[3], zerophase_py(sos, x[3]), rtol=0, atol=1e-12)
    # sosfiltfilt pads and starts from steady state: a different result near the ends.
    ff = scipy.signal.sosfiltfilt(sos, x, axis=-1)
    assert np.max(np.abs(ff[:, :200] - got[:, :200])) > 1e-3 * np.max(np.abs(got))


def test_detrend_linear_equals_scipy(rng):
    x = rng.normal(size=(7, 1001)) + np.linspace(0, 5, 1001)
    np.testing.assert_allclose(detrend_linear(x), scipy.signal.detrend(x, axis=-1),
                               rtol=0, atol=1e-12)


def test_gain_factor_and_errors():
    assert gain_factor(20) == pytest.approx(10.0)
    assert gain_factor(0) == 1.0
    with pytest.raises(InputError, match="gain_db"):
        gain_factor(None)
    with pytest.raises(InputError, match="Nyquist"):
        bandpass_sos(50e3, 6e6, FS)
    assert edge_samples(20e3, FS) == 1000


def test_noise_floor_recovers_sigma_and_ignores_a_burst(rng):
    x = rng.normal(0, 2e-4, (3, 8192))
    x[1, 3000:3300] += 5e-2 * np.sin(np.arange(300))        # a burst in one block
    got = noise_floor(x, (0, 8192))
    # median of 32 block mean squares (256 samples: chi2 with 256 dof) ~ sigma^2 (1 - 0.3%)
    np.testing.assert_allclose(got, 2e-4, rtol=0.03)
    with pytest.raises(InputError, match="shorter than one block"):
        noise_floor(x, (0, 100))


def test_band_energy_fraction_sees_the_sensor_resonance(rng):
    t = np.arange(8192) / FS
    inband = np.sin(2 * np.pi * 150e3 * t) + 0.01 * rng.normal(size=t.size)
    reson = np.sin(2 * np.pi * 1.14e6 * t) + 0.01 * rng.normal(size=t.size)
    fr = band_energy_fraction(np.vstack([inband, reson]), FS)
    assert fr[0] > 0.95 and fr[1] < 0.05
