"""Axial vibration: Welch spectrum, dominant frequency and amplitude.

The laser on the lab bit records the axial displacement; the dominant
component (about 4.5 Hz in the thesis's lab tests) and its amplitude show
whether the compliant tool works inside its WOB window.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal
from scipy.integrate import trapezoid  # np.trapezoid needs numpy >= 2.0

from ..errors import InputError

__all__ = ["vibration_spectrum", "dominant_vibration", "DominantVibration", "vibration_window"]


def _uniform(time_s, x, where):
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    if t.size < 16:
        raise InputError(f"{where}: {t.size} valid vibration samples, at least 16 needed")
    dt = np.median(np.diff(t))
    if not dt > 0:
        raise InputError(f"{where}: time does not increase")
    # a dropout leaves a gap: resample on the uniform grid so Welch sees the true rate
    grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    return grid, np.interp(grid, t, x), 1.0 / dt


def vibration_spectrum(time_s, vibration_mm, nperseg=None, where="vibration"):
    """One-sided power spectral density of the vibration (Welch, Hann, linear detrend).

    Parameters
    ----------
    time_s : array_like
        Sample times. [s]
    vibration_mm : array_like
        Axial displacement. [mm]
    nperseg : int, optional
        Segment length; default: the largest power of two giving at least
        four half-overlapping segments (and at most 4096).
    where : str
        Label for error messages.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Frequencies [Hz] and PSD [mm^2/Hz].
    """
    _, x, fs = _uniform(time_s, vibration_mm, where)
    if nperseg is None:
        nperseg = int(min(4096, 2 ** np.floor(np.log2(max(16, x.size / 2.5)))))
    f, p = signal.welch(x, fs=fs, window="hann", nperseg=min(nperseg, x.size),
                        detrend="linear", scaling="density")
    return f, p


@dataclass(frozen=True)
class DominantVibration:
    """Dominant spectral line: frequency [Hz], sinusoid amplitude [mm], rms [mm], and the
    ratio of its PSD to the median PSD of the band [-] (``is_line``: ratio >= 10)."""

    freq_Hz: float
    amplitude_mm: float
    rms_mm: float
    peak_ratio: float = float("nan")

    @property
    def is_line(self) -> bool:
        return bool(self.peak_ratio >= 10.0)


def dominant_vibration(time_s, vibration_mm, fmin_Hz=0.5, fmax_Hz=None, nperseg=None,
                       where="vibration"):
    """Dominant frequency and amplitude of the axial vibration.

    Parameters
    ----------
    time_s : array_like
        Sample times. [s]
    vibration_mm : array_like
        Axial displacement. [mm]
    fmin_Hz, fmax_Hz : float
        Search band; the lower edge skips residual drift. [Hz]
    nperseg : int, optional
        Welch segment length.
    where : str
        Label for error messages.

    Returns
    -------
    DominantVibration

    Notes
    -----
    The peak frequency is refined by a parabola through the log-PSD of the
    peak bin and its neighbours. The amplitude of a sinusoid is
    A = sqrt(2 P), P the power integrated over the peak +- 3 bins of the
    density spectrum (which holds the Hann window's main lobe); rms is the
    total standard deviation in the band. ``peak_ratio`` = PSD(peak) /
    median PSD(band): below 10 there is no spectral line, only noise (the
    vibration has died out), and the frequency means nothing.
    """
    f, p = vibration_spectrum(time_s, vibration_mm, nperseg=nperseg, where=where)
    band = (f >= fmin_Hz) & (f <= (fmax_Hz if fmax_Hz is not None else f[-1]))
    if band.sum() < 3:
        raise InputError(f"{where}: the record is too short to resolve {fmin_Hz} Hz")
    ib = np.flatnonzero(band)
    k = ib[np.argmax(p[ib])]
    df = f[1] - f[0]
    fk = f[k]
    if 0 < k < len(f) - 1 and np.all(p[k - 1:k + 2] > 0):
        a, b, c = np.log(p[k - 1:k + 2])
        den = a - 2 * b + c
        if den < 0:
            fk = f[k] + 0.5 * (a - c) / den * df
    lo, hi = max(k - 3, 0), min(k + 4, len(f))
    power = trapezoid(p[lo:hi], f[lo:hi]) if hi - lo > 1 else p[k] * df
    rms = np.sqrt(trapezoid(p[band], f[band]))
    med = float(np.median(p[band]))
    ratio = float(p[k] / med) if med > 0 else float("inf")
    return DominantVibration(float(fk), float(np.sqrt(2.0 * power)), float(rms), ratio)


def vibration_window(curves, fraction=0.5):
    """Vibration amplitude vs WOB per setting, and the WOB window where the tool works.

    Parameters
    ----------
    curves : pandas.DataFrame
        Step rows with ``compliance, wob_kN, vib_amplitude_mm, vib_freq_Hz``
        (`labdata.analysis.drilloff.drilloff_curves`).
    fraction : float
        The window is where the amplitude is at least this fraction of the
        setting's peak amplitude. [-]

    Returns
    -------
    pandas.DataFrame
        One row per setting: ``compliance, n_steps, peak_wob_kN,
        peak_amplitude_mm, mean_freq_Hz, window_low_kN, window_high_kN``
        (window edges linearly interpolated between steps; NaN at an edge
        that lies outside the WOBs tested, i.e. the window is open there).

    Notes
    -----
    A working window in the thesis's sense: below it the bit rides over the
    rock, above it the springs close and the vibration dies out.
    """
    import pandas as pd
    rows = []
    for comp, g in curves.dropna(subset=["vib_amplitude_mm"]).groupby("compliance"):
        g = g.sort_values("wob_kN")
        w = g["wob_kN"].to_numpy(float)
        a = g["vib_amplitude_mm"].to_numpy(float)
        k = int(np.argmax(a))
        level = fraction * a[k]
        lo = hi = np.nan
        for i in range(k, 0, -1):
            if a[i - 1] < level:
                lo = np.interp(level, [a[i - 1], a[i]], [w[i - 1], w[i]])
                break
        for i in range(k, len(a) - 1):
            if a[i + 1] < level:
                hi = np.interp(level, [a[i + 1], a[i]], [w[i + 1], w[i]])
                break
        rows.append({"compliance": comp, "n_steps": len(g), "peak_wob_kN": float(w[k]),
                     "peak_amplitude_mm": float(a[k]),
                     "mean_freq_Hz": float(np.nanmean(g["vib_freq_Hz"])),
                     "window_low_kN": float(lo), "window_high_kN": float(hi)})
    return pd.DataFrame(rows, columns=["compliance", "n_steps", "peak_wob_kN",
                                       "peak_amplitude_mm", "mean_freq_Hz", "window_low_kN",
                                       "window_high_kN"])
