"""Welch spectrum: dominant frequency and amplitude of a known sinusoid."""
import numpy as np
import pytest
from scipy.integrate import trapezoid

from labdata.analysis.vibration import dominant_vibration, vibration_spectrum
from labdata.errors import InputError


def test_sinusoid_frequency_and_amplitude(rng):
    t = np.arange(0, 20, 0.01)
    x = 10 + 0.3 * np.sin(2 * np.pi * 4.5 * t + 0.4) + rng.normal(0, 0.02, t.size) + 0.05 * t
    dv = dominant_vibration(t, x)
    assert dv.freq_Hz == pytest.approx(4.5, abs=0.05)
    assert dv.amplitude_mm == pytest.approx(0.3, rel=0.05)
    # rms of the band: the sinusoid's A/sqrt(2) plus the noise
    assert dv.rms_mm == pytest.approx(np.hypot(0.3 / np.sqrt(2), 0.02), rel=0.1)


def test_psd_integrates_to_variance(rng):
    t = np.arange(0, 60, 0.01)
    x = rng.normal(0, 0.1, t.size)
    f, p = vibration_spectrum(t, x)
    assert trapezoid(p, f) == pytest.approx(0.01, rel=0.1)


def test_dropouts_are_bridged(rng):
    t = np.arange(0, 20, 0.01)
    x = 0.2 * np.sin(2 * np.pi * 4.3 * t)
    x[500:520] = np.nan
    assert dominant_vibration(t, x).freq_Hz == pytest.approx(4.3, abs=0.05)


def test_too_short_record():
    with pytest.raises(InputError, match="step 3: 5 valid vibration samples, at least 16"):
        dominant_vibration(np.arange(5.0), np.ones(5), where="step 3")


def test_no_line_in_pure_noise(rng):
    t = np.arange(0, 20, 0.01)
    dv = dominant_vibration(t, rng.normal(0, 0.01, t.size))
    assert not dv.is_line
    line = dominant_vibration(t, 0.05 * np.sin(2 * np.pi * 4.5 * t) + rng.normal(0, 0.01, t.size))
    assert line.is_line and line.peak_ratio > 100
