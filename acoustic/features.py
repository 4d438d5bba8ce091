"""Hit features: the usual AE-system set (ASTM E1316), each with its formula.

For a hit with first threshold crossing :math:`i_s`, last crossing :math:`i_e`,
PDT peak :math:`i_p`, AIC onset :math:`i_0`, threshold :math:`V_t`, sample
interval :math:`\\Delta t`, signal :math:`v` in volts at the sensor and noise
RMS :math:`\\sigma` (all in the measurement band unless said):

==========================  =================================================================
``arrival_ns``              :math:`t_\\mathrm{rec} + i_0\\Delta t` (run-relative, integer ns)
``amplitude_V``             :math:`A = \\max|v|` over :math:`[i_0, i_p+\\mathrm{PDT}]`
``amplitude_dB``            :math:`20\\log_{10}(A / 1\\,\\mu V)` (dB_AE at the sensor)
``duration_s``              :math:`(i_e - i_s)\\Delta t` (detection band)
``rise_time_s``             :math:`(i_p - i_s)\\Delta t` (detection band)
``counts``                  positive-going crossings of :math:`+V_t` in :math:`[i_s, i_e]`
``energy_V2s``              :math:`\\sum_{w} v^2\\Delta t - \\sigma^2 n_w\\Delta t`, window
                            :math:`w = [i_0 - 2\\,\\mu s,\\ i_e + \\mathrm{HDT}]` (clipped to the
                            next hit); the noise floor's share is subtracted
``marse_Vs``                :math:`\\sum_{i_s}^{i_e} |\\mathcal{H}v|\\Delta t` (area of the
                            rectified-signal envelope, Hilbert envelope)
``signal_strength_Vs``      :math:`\\sum_{i_s}^{i_e} |v|\\Delta t` (area of the rectified signal)
``ra_s_per_V``              rise time / amplitude
``average_frequency_Hz``    counts / duration
``peak_frequency_Hz``       argmax of :math:`|\\mathrm{FFT}(v_w)|` (resolution ~ 1/window)
==========================  =================================================================

For a constant-amplitude sinusoid, ``signal_strength = (2/pi) * marse``; for a
burst :math:`A e^{-t/\\tau}\\sin`, ``energy = A^2 tau / 4``. Both are tested.

Picks are made on the measurement band (20 kHz-1 MHz by default) for strong
hits: a zero-phase filter is acausal, and the 50-300 kHz detection band smears a
sharp onset up to ~10 us ahead of itself at high SNR, while a high-pass corner
far below the bursts' content leaves almost nothing ahead of the onset. For
weak hits (peak < 12 x measurement-band noise) that precursor is below the
noise and the narrower detection band picks better (on virtual-lab runs at
10-15 dB: 93-95 % of picks within 2 us instead of 78-89 %).

The thesis measured energy as the integral of the squared waveform over the
whole record, which adds the noise of every empty sample; the hit window and
the noise subtraction remove that bias (tested).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import scipy.fft

from .picking import aic_pick

__all__ = ["hit_features", "FEATURE_COLUMNS", "REFERENCE_V"]

REFERENCE_V = 1e-6   # dB_AE reference: 1 uV at the sensor

FEATURE_COLUMNS = ("arrival_ns", "arrival_s", "amplitude_V", "amplitude_dB", "duration_s",
                   "rise_time_s", "counts", "energy_V2s", "marse_Vs", "signal_strength_Vs",
                   "ra_s_per_V", "average_frequency_Hz", "peak_frequency_Hz")


def _analytic(x):
    """Analytic signal (as `scipy.signal.hilbert`) on a fast FFT length."""
    n = x.size
    nf = scipy.fft.next_fast_len(n)
    spec = scipy.fft.fft(x, nf)
    h = np.zeros(nf)
    h[0] = 1.0
    if nf % 2 == 0:
        h[nf // 2] = 1.0
        h[1:nf // 2] = 2.0
    else:
        h[1:(nf + 1) // 2] = 2.0
    return scipy.fft.ifft(spec * h)[:n]


def hit_features(hits: pd.DataFrame, detect, measure, sampling_rate_hz, record_start_ns,
                 noise_rms_v, *, hdt_s=200e-6, pdt_s=50e-6, pick_window_s=200e-6,
                 search=None, pick_on="auto", switch_ratio=12.0) -> pd.DataFrame:
    """Features of every hit.

    Parameters
    ----------
    hits : pandas.DataFrame
        From `acoustic.hits.threshold_hits` (``row, start, end, peak, counts``).
    detect : numpy.ndarray
        ``(n_records, n_samples)`` detection-band records. [V]
    measure : numpy.ndarray
        Measurement-band records (same shape; may be ``detect``). [V]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    record_start_ns : array_like of int
        First-sample time of each record from the run start. [ns]
    noise_rms_v : array_like
        Noise RMS of each record in the measurement band. [V]
    hdt_s, pdt_s : float
        The detector's HDT and PDT. [s]
    pick_window_s : float
        Noise taken before the first crossing for the AIC picker. [s]
    search : tuple of int, optional
        Usable sample range (windows are clipped to it). [samples]
    pick_on : {"auto", "detect", "measure"}
        Which band the AIC picker reads; ``"auto"``: the detection band for weak hits
        (peak below ``switch_ratio`` times the measurement-band noise), where its
        narrower noise helps and its acausal precursor is buried in noise, else the
        measurement band.
    switch_ratio : float
        Peak-to-noise ratio of the ``"auto"`` switch. [-]

    Returns
    -------
    pandas.DataFrame
        ``hits`` with the `FEATURE_COLUMNS` added (and ``onset_sample``, the AIC onset,
        and ``window_start``, ``window_end``, the energy window, in samples).
    """
    fs = float(sampling_rate_hz)
    dt = 1.0 / fs
    sample_ns = 1e9 / fs
    n, m = detect.shape
    lo, hi = (0, m) if search is None else (int(search[0]), int(search[1]))
    hdt = int(round(hdt_s * fs))
    pdt = int(round(pdt_s * fs))
    pre = int(round(pick_window_s * fs))
    margin = int(round(2e-6 * fs))
    pick_src = detect if pick_on == "detect" else measure
    start_ns = np.asarray(record_start_ns, dtype=np.int64)
    sig = np.asarray(noise_rms_v, dtype=float)
    h = hits.sort_values(["row", "start"]).reset_index(drop=True)
    k = len(h)
    cols = {c: np.full(k, np.nan) for c in FEATURE_COLUMNS}
    cols["arrival_ns"] = np.zeros(k, dtype=np.int64)
    cols["counts"] = h["counts"].to_numpy() if k else np.zeros(0, np.int64)
    w_start = np.zeros(k, dtype=np.int64)
    onset_idx = np.zeros(k, dtype=np.int64)
    w_end = np.zeros(k, dtype=np.int64)
    rows = h["row"].to_numpy()
    st = h["start"].to_numpy()
    en = h["end"].to_numpy()
    pk = h["peak"].to_numpy()
    split = h["split"].to_numpy() if "split" in h else np.zeros(k, bool)
    for j in range(k):
        r = rows[j]
        same_prev = j > 0 and rows[j - 1] == r
        same_next = j + 1 < k and rows[j + 1] == r
        # A split hit sits on the previous hit's coda: that coda is the "noise" side of
        # the AIC window, so the window may reach back to the previous peak.
        if same_prev:
            floor = max(lo, (pk[j - 1] if split[j] else en[j - 1]) + 1)
        else:
            floor = lo
        e_floor = max(lo, en[j - 1] + 1) if same_prev else lo
        ceil_ = min(hi, st[j + 1]) if same_next else hi
        src_r = pick_src[r]
        if pick_on == "auto":
            a_m = np.max(np.abs(measure[r, st[j]:pk[j] + 1]))
            src_r = detect[r] if a_m < switch_ratio * sig[r] else measure[r]
        onset = aic_pick(src_r, max(floor, st[j] - pre), max(pk[j], st[j] + margin) + 1)
        w0 = max(e_floor, onset - margin)
        w1 = min(ceil_, en[j] + hdt + 1)
        w_start[j], w_end[j], onset_idx[j] = w0, w1, onset
        v = measure[r, w0:w1]
        cols["arrival_ns"][j] = start_ns[r] + int(round(onset * sample_ns))
        a = np.abs(measure[r, w0:min(w1, pk[j] + pdt + 1)])
        amp = float(a.max()) if a.size else np.nan
        cols["amplitude_V"][j] = amp
        cols["energy_V2s"][j] = float(np.dot(v, v)) * dt - sig[r] ** 2 * v.size * dt
        seg = measure[r, st[j]:en[j] + 1]
        # Pad the Hilbert transform's window so its edge ripple stays outside the hit.
        p0, p1 = max(0, st[j] - 128), min(m, en[j] + 129)
        env = np.abs(_analytic(measure[r, p0:p1]))[st[j] - p0:en[j] + 1 - p0]
        cols["marse_Vs"][j] = float(env.sum()) * dt
        cols["signal_strength_Vs"][j] = float(np.abs(seg).sum()) * dt
        nfft = scipy.fft.next_fast_len(max(v.size, 2), real=True)
        spec = np.abs(scipy.fft.rfft(v, nfft))
        cols["peak_frequency_Hz"][j] = float(np.argmax(spec[1:]) + 1) * fs / nfft
    dur = (en - st) * dt
    rise = (pk - st) * dt
    cols["duration_s"] = dur
    cols["rise_time_s"] = rise
    cols["arrival_s"] = cols["arrival_ns"] * 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["amplitude_dB"] = 20 * np.log10(cols["amplitude_V"] / REFERENCE_V)
        cols["ra_s_per_V"] = rise / cols["amplitude_V"]
        cols["average_frequency_Hz"] = np.where(dur > 0, cols["counts"] / dur, np.nan)
    out = h.copy()
    for c in FEATURE_COLUMNS:
        out[c] = cols[c]
    out["onset_sample"] = onset_idx
    out["window_start"] = w_start
    out["window_end"] = w_end
    return out
