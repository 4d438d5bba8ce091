"""Hit features against hand-computed values on bursts with known answers."""
import numpy as np
import pandas as pd
import pytest

from acoustic.features import hit_features
from acoustic.hits import threshold_hits

FS = 10e6


def _features(x, thr, noise=0.0, **kw):
    data = np.atleast_2d(x)
    h = threshold_hits(data, thr, FS, hdt_s=kw.pop("hdt_s", 100e-6), pdt_s=kw.pop("pdt_s", 20e-6),
                       hlt_s=0.0, split=False)
    return hit_features(h, data, data, FS, [1_000_000], [noise], hdt_s=100e-6, pdt_s=20e-6,
                        **kw)


def test_tone_burst_features():
    # A, f, T: 2 mV, 150 kHz, 600 us (90 cycles) starting at sample 4000.
    A, f, n0, L = 2e-3, 150e3, 4000, 6000
    x = np.zeros(16384)
    t = np.arange(L) / FS
    x[n0:n0 + L] = A * np.sin(2 * np.pi * f * t)
    r = _features(x, 0.5e-3).iloc[0]
    T = L / FS
    assert r.amplitude_V == pytest.approx(A, rel=1e-3)
    assert r.amplitude_dB == pytest.approx(20 * np.log10(A / 1e-6), abs=0.01)   # 66.02 dB
    assert r.counts == 90
    assert r.duration_s == pytest.approx(T, abs=2 / f)
    assert r.average_frequency_Hz == pytest.approx(f, rel=0.02)
    assert r.peak_frequency_Hz == pytest.approx(f, rel=0.01)
    assert r.energy_V2s == pytest.approx(A ** 2 * T / 2, rel=1e-3)          # int A^2 sin^2
    assert r.marse_Vs == pytest.approx(A * r.duration_s, rel=0.02)          # envelope = A
    assert r.signal_strength_Vs == pytest.approx(2 / np.pi * A * r.duration_s, rel=0.02)
    assert r.ra_s_per_V == pytest.approx(r.rise_time_s / A)
    # the onset is the first sample of the tone (AIC on a noise-free step: exact to 1 us)
    assert abs(r.arrival_ns - (1_000_000 + n0 * 100)) <= 1000


def test_exponential_burst_energy_and_rise_time():
    # v = A exp(-t/tau) sin(2 pi f t): energy A^2 tau / 4 (tau >> 1/f); rise: linear ramp.
    A, f, tau, tr = 5e-3, 200e3, 80e-6, 20e-6
    n = np.arange(16384 - 3000)
    t = n / FS
    env = np.where(t < tr, t / tr, np.exp(-(t - tr) / tau))
    x = np.zeros(16384)
    x[3000:] = A * env * np.sin(2 * np.pi * f * t)
    r = _features(x, 0.25e-3).iloc[0]
    exact = A ** 2 / 2 * (tr / 3 + tau / 2)
    assert r.energy_V2s == pytest.approx(exact, rel=0.01)
    # first crossing where A t/tr |sin| reaches 5 % of A; the peak near tr
    assert r.rise_time_s == pytest.approx(tr, abs=5e-6)


def test_noise_floor_is_subtracted_from_the_energy(rng):
    sigma = 3e-4
    A, f, L = 3e-3, 150e3, 3000
    x = rng.normal(0, sigma, 16384)
    x[5000:5000 + L] += A * np.sin(2 * np.pi * f * np.arange(L) / FS)
    r = _features(x, 6 * sigma, noise=sigma).iloc[0]
    exact = A ** 2 * L / FS / 2
    raw = np.sum(x[r.window_start:r.window_end] ** 2) / FS
    assert r.energy_V2s == pytest.approx(exact, rel=0.02)   # cross-term noise ~0.5 %
    assert raw - r.energy_V2s == pytest.approx(sigma ** 2 * (r.window_end - r.window_start) / FS)
    # the whole-record integral (the thesis's measure) is biased by the noise of every sample
    whole = np.sum(x ** 2) / FS
    assert whole / exact - 1 > 0.05


def test_no_hits_gives_an_empty_table():
    out = _features(np.zeros(8192), 1e-3)
    assert len(out) == 0 and "energy_V2s" in out.columns
    assert isinstance(out, pd.DataFrame)
