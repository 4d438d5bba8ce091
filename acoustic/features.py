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

All hits are measured at once: the windows are found with array operations and
the per-hit work runs in the numba kernels of `acoustic.kernels`, the FFTs are
batched over hits that share a transform length. The numbers are those of the
one-hit-at-a-time formulas above to the last bit (tested against
``tests/acoustic/acoustic_reference.hit_features_py``).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import scipy.fft

from .kernels import (aic_terms, gather_windows, row_sums, segment_argmin,
                      window_abs_max, window_sums)

__all__ = ["hit_features", "FEATURE_COLUMNS", "REFERENCE_V"]

REFERENCE_V = 1e-6   # dB_AE reference: 1 uV at the sensor

FEATURE_COLUMNS = ("arrival_ns", "arrival_s", "amplitude_V", "amplitude_dB", "duration_s",
                   "rise_time_s", "counts", "energy_V2s", "marse_Vs", "signal_strength_Vs",
                   "ra_s_per_V", "average_frequency_Hz", "peak_frequency_Hz")


def _analytic_rows(x, nf=None):
    """Analytic signal of each row of ``x``, zero-padded to ``nf`` (default: row length)."""
    nf = x.shape[-1] if nf is None else nf
    spec = scipy.fft.fft(x, nf, axis=-1)
    h = np.zeros(nf)
    h[0] = 1.0
    if nf % 2 == 0:
        h[nf // 2] = 1.0
        h[1:nf // 2] = 2.0
    else:
        h[1:(nf + 1) // 2] = 2.0
    return scipy.fft.ifft(spec * h, axis=-1)


def hit_features(hits: pd.DataFrame, detect, measure, sampling_rate_hz, record_start_ns,
                 noise_rms_v, *, hdt_s=200e-6, pdt_s=50e-6, pick_window_s=200e-6,
                 search=None, pick_on="auto", switch_ratio=12.0,
                 flatness_band_hz=None) -> pd.DataFrame:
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
    flatness_band_hz : tuple of float, optional
        Band of the spectral flatness (default: every bin but DC). [Hz]

    Returns
    -------
    pandas.DataFrame
        ``hits`` with the `FEATURE_COLUMNS` added (and ``onset_sample``, the AIC onset,
        ``window_start``, ``window_end``, the energy window, in samples, and
        ``spectral_flatness``: the geometric over the arithmetic mean of the window's
        power spectrum in ``flatness_band_hz``, Wiener entropy, 1 for a flat spectrum,
        about 0.56 for white noise's periodogram, near 0 for a narrow-band burst [-]).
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
    detect = np.ascontiguousarray(detect, dtype=np.float64)
    measure = np.ascontiguousarray(measure, dtype=np.float64)
    start_ns = np.asarray(record_start_ns, dtype=np.int64)
    sig = np.asarray(noise_rms_v, dtype=float)
    h = hits.sort_values(["row", "start"]).reset_index(drop=True)
    k = len(h)
    cols = {c: np.full(k, np.nan) for c in FEATURE_COLUMNS}
    cols["counts"] = h["counts"].to_numpy() if k else np.zeros(0, np.int64)
    rows = h["row"].to_numpy().astype(np.int64) if k else np.zeros(0, np.int64)
    st = h["start"].to_numpy().astype(np.int64) if k else np.zeros(0, np.int64)
    en = h["end"].to_numpy().astype(np.int64) if k else np.zeros(0, np.int64)
    pk = h["peak"].to_numpy().astype(np.int64) if k else np.zeros(0, np.int64)
    split = h["split"].to_numpy().astype(bool) if "split" in h else np.zeros(k, bool)
    # Neighbours in the same record bound each hit's windows.
    same_prev = np.zeros(k, bool)
    same_prev[1:] = rows[1:] == rows[:-1]
    same_next = np.zeros(k, bool)
    same_next[:-1] = same_prev[1:]
    prev_pk, prev_en, next_st = np.roll(pk, 1), np.roll(en, 1), np.roll(st, -1)
    # A split hit sits on the previous hit's coda: that coda is the "noise" side of the
    # AIC window, so the window may reach back to the previous peak.
    floor = np.where(same_prev, np.maximum(lo, np.where(split, prev_pk, prev_en) + 1), lo)
    e_floor = np.where(same_prev, np.maximum(lo, prev_en + 1), lo)
    ceil_ = np.where(same_next, np.minimum(hi, next_st), hi)
    if pick_on == "auto":
        a_m = window_abs_max(measure, rows, st, pk + 1)
        use_det = a_m < switch_ratio * sig[rows]
    else:
        use_det = np.full(k, pick_on == "detect")
    # AIC onset (`acoustic.picking.aic_pick`) of every hit at once.
    i0 = np.maximum(0, np.maximum(floor, st - pre))
    i1 = np.minimum(m, np.maximum(pk, st + margin) + 1)
    pickable = i1 - i0 >= 8
    lens = np.where(pickable, i1 - i0, 0)
    offsets = np.zeros(k + 1, np.int64)
    np.cumsum(lens, out=offsets[1:])
    kk, mm, v1, v2, valid = aic_terms(detect, measure, use_det, rows, i0,
                                      np.where(pickable, i1, i0), offsets)
    tiny = np.finfo(float).tiny
    # elementwise, so the same numbers as `aic_curve`; the ends (v = 1, k = 0) become inf
    aic = kk * np.log(np.maximum(v1, tiny)) + mm * np.log(np.maximum(v2, tiny))
    aic[~valid] = np.inf
    onset_idx = np.where(pickable, i0 + segment_argmin(aic, offsets), i0)
    w_start = np.maximum(e_floor, onset_idx - margin)
    w_end = np.minimum(ceil_, en + hdt + 1)
    cols["arrival_ns"] = start_ns[rows] + np.rint(onset_idx * sample_ns).astype(np.int64)
    cols["amplitude_V"] = window_abs_max(measure, rows, w_start, np.minimum(w_end, pk + pdt + 1))
    sq, ab = window_sums(measure, rows, w_start, w_end, st, en + 1)
    w_len = np.maximum(0, np.minimum(w_end, m) - w_start)
    cols["energy_V2s"] = sq * dt - sig[rows] ** 2 * w_len * dt
    cols["signal_strength_Vs"] = ab * dt
    # Hilbert envelope (padded so its edge ripple stays outside the hit) and spectrum,
    # batched over hits that share an FFT length: the same transforms, row by row.
    p0, p1 = np.maximum(0, st - 128), np.minimum(m, en + 129)
    nf = np.array([scipy.fft.next_fast_len(int(v)) for v in p1 - p0], dtype=np.int64)
    for size in np.unique(nf):
        g = np.flatnonzero(nf == size)
        env = np.abs(_analytic_rows(gather_windows(measure, rows[g], p0[g], p1[g], size)))
        cols["marse_Vs"][g] = row_sums(env, st[g] - p0[g], en[g] + 1 - p0[g]) * dt
    nfft = np.array([scipy.fft.next_fast_len(max(int(v), 2), real=True) for v in w_len],
                    dtype=np.int64)
    flat = np.full(k, np.nan)
    for size in np.unique(nfft):
        g = np.flatnonzero(nfft == size)
        spec = np.abs(scipy.fft.rfft(gather_windows(measure, rows[g], w_start[g],
                                                    w_start[g] + w_len[g], size), axis=-1))
        cols["peak_frequency_Hz"][g] = (np.argmax(spec[:, 1:], axis=1) + 1) * fs / size
        f = np.arange(spec.shape[1]) * fs / size
        inb = (f > 0) if flatness_band_hz is None else \
            (f >= flatness_band_hz[0]) & (f <= flatness_band_hz[1])
        p = spec[:, inb] ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            flat[g] = np.exp(np.mean(np.log(np.maximum(p, np.finfo(float).tiny)), axis=1)) \
                / np.mean(p, axis=1) if p.shape[1] else np.nan
    dur = (en - st) * dt
    rise = (pk - st) * dt
    cols["duration_s"] = dur
    cols["rise_time_s"] = rise
    cols["arrival_s"] = cols["arrival_ns"] * 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["amplitude_dB"] = 20 * np.log10(cols["amplitude_V"] / REFERENCE_V)
        cols["ra_s_per_V"] = rise / cols["amplitude_V"]
        cols["average_frequency_Hz"] = np.where(dur > 0, cols["counts"] / dur, np.nan)
    # one construction instead of a column insert per feature (runs of variable-length
    # records call this once per record length)
    new = {c: cols[c] for c in FEATURE_COLUMNS} | {
        "onset_sample": onset_idx, "window_start": w_start, "window_end": w_end,
        "spectral_flatness": flat}
    data = {c: new[c] if c in new else h[c].to_numpy() for c in h.columns}
    data |= {c: v for c, v in new.items() if c not in data}
    return pd.DataFrame(data, index=h.index)
