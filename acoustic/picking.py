"""Onset picking: Maeda's AIC computed directly on the trace.

References
----------
Maeda, N. (1985). A method for reading and checking phase times in
auto-processing system of seismic wave data. Zisin 38, 365-379.
https://doi.org/10.4294/zisin1948.38.3_365

Kurz, J. H., Grosse, C. U., Reinhardt, H.-W. (2005). Strategies for reliable
automatic onset time picking of acoustic emissions and of ultrasound signals in
concrete. Ultrasonics 43, 538-546. https://doi.org/10.1016/j.ultras.2004.12.005
"""
from __future__ import annotations

import numpy as np

__all__ = ["aic_curve", "aic_pick", "sta_lta_ahead"]


def aic_curve(x):
    """Maeda's AIC of every split point of a window.

    Parameters
    ----------
    x : array_like
        Window of samples, noise first, onset inside. [V]

    Returns
    -------
    numpy.ndarray
        ``AIC[k]`` for splitting before sample ``k`` (``k = 0..N-1``); ``inf`` where a
        side has fewer than two samples. [-]

    Notes
    -----
    .. math:: \\mathrm{AIC}(k) = k\\,\\ln\\operatorname{var}(x_{0..k-1})
              + (N-k)\\,\\ln\\operatorname{var}(x_{k..N-1})

    computed from cumulative sums (O(N)); the onset is the minimum.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    out = np.full(n, np.inf)
    if n < 4:
        return out
    x = x - x.mean()              # keeps the cumulative sums well conditioned
    c1 = np.concatenate([[0.0], np.cumsum(x)])
    c2 = np.concatenate([[0.0], np.cumsum(x * x)])
    k = np.arange(2, n - 1)
    v1 = c2[k] / k - (c1[k] / k) ** 2
    m = n - k
    v2 = (c2[n] - c2[k]) / m - ((c1[n] - c1[k]) / m) ** 2
    tiny = np.finfo(float).tiny
    out[k] = k * np.log(np.maximum(v1, tiny)) + m * np.log(np.maximum(v2, tiny))
    return out


def aic_pick(x, i0, i1):
    """Onset sample of ``x[i0:i1]`` by the AIC minimum.

    Parameters
    ----------
    x : array_like
        Whole record. [V]
    i0, i1 : int
        Window: from noise before the onset to about the first peak. [samples]

    Returns
    -------
    int
        Onset index in ``x`` (``i0`` if the window is too short to pick in).
    """
    i0, i1 = max(0, int(i0)), min(len(x), int(i1))
    if i1 - i0 < 8:
        return i0
    return i0 + int(np.argmin(aic_curve(np.asarray(x[i0:i1]))))


def highpass_causal(x, sampling_rate_hz, corner_hz, corners=4):
    """Causal Butterworth high-pass (``scipy.signal.sosfilt``): nothing ahead of an onset.

    A zero-phase filter smears a sharp onset ahead of itself; a causal one only delays
    it by its group delay (a fraction of a period of the corner). On the Okubo events'
    near sensors, AIC picks on the zero-phase (``sosfiltfilt``) 300 kHz high-pass fall a
    median 1.8 us before the source's (49 of 96 within 2 us, against 71 causal); on the
    causal one the clear picks sit a median +0.2 us from them (5-95 %: -1.0 .. +1.1 us),
    +0.7 us on the sensors 0.1 m away and -0.9 us on those 0.45 m away -- the same on
    the unfiltered records, so a straight-ray 6200 m/s model effect, not the filter's.

    Parameters
    ----------
    x : array_like
        Samples. [V]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    corner_hz : float
        Corner frequency. [Hz]
    corners : int
        Filter order. [-]

    Returns
    -------
    numpy.ndarray
        Filtered samples (a least-squares line removed first). [V]
    """
    import scipy.signal
    sos = scipy.signal.butter(int(corners), float(corner_hz), btype="high",
                              fs=float(sampling_rate_hz), output="sos")
    return scipy.signal.sosfilt(sos, scipy.signal.detrend(np.asarray(x, dtype=float)))


def threshold_aic_pick(y, noise_rms_v, start, k=8.0, back=150, forward=20):
    """First crossing of ``k`` noise RMS from ``start``, refined by `aic_pick`.

    Parameters
    ----------
    y : numpy.ndarray
        Filtered record. [V]
    noise_rms_v : float
        Its noise RMS. [V]
    start : int
        First sample searched (the event origin, or the trigger). [samples]
    k : float
        Threshold in noise RMS. [-]
    back, forward : int
        AIC window before and after the crossing. [samples]

    Returns
    -------
    int or None
        Onset index; None without a crossing.
    """
    c = np.flatnonzero(np.abs(y[start:]) > k * noise_rms_v)
    if not c.size:
        return None
    c = start + int(c[0])
    return aic_pick(y, max(0, c - back), c + forward)


def onset_snr(y, onset, noise_rms_v, n=20):
    """RMS of the ``n`` samples from ``onset`` over the noise RMS (pick quality). [-]"""
    seg = y[onset:onset + n]
    return float(np.sqrt(np.mean(seg * seg)) / noise_rms_v) if seg.size and noise_rms_v > 0 \
        else float("nan")


def sta_lta_ahead(y, n_sta, n_lta):
    """STA/LTA onset ratio: mean square of the ``n_sta`` samples from each sample over
    that of the ``n_lta`` samples before it (fewer at the start; 0 at the first sample).

    Parameters
    ----------
    y : numpy.ndarray
        Filtered record. [V]
    n_sta, n_lta : int
        Window lengths. [samples]

    Returns
    -------
    numpy.ndarray
        Ratio per sample. [-]
    """
    e = np.asarray(y, dtype=float) ** 2
    c = np.concatenate([[0.0], np.cumsum(e)])
    n = e.size
    i = np.arange(n)
    sta = (c[np.minimum(i + n_sta, n)] - c[i]) / np.maximum(np.minimum(i + n_sta, n) - i, 1)
    j = np.maximum(i - n_lta, 0)
    lta = (c[i] - c[j]) / np.maximum(i - j, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(lta > 0, sta / np.where(lta > 0, lta, 1.0), 0.0)
