"""Conditioning of AE records: detrend, band-pass, preamp gain removal, noise floor.

Two equivalent paths:

- `condition_stream` works trace by trace with obspy's own methods
  (``Trace.detrend("linear")``, ``Trace.filter("bandpass", zerophase=True)``,
  division by the preamp gain) and records each step in ``stats.processing``,
  as obspy does. It is the reference.
- `condition_stack` does the same to a `acoustic.stack.TraceStack` at once:
  a closed-form least-squares detrend of the 2-D array (`detrend_linear`) and
  the Butterworth sections of `obspy.signal.filter.bandpass`, run forward then
  backward by a numba kernel over blocks of records (bit-identical to obspy's
  filter; the whole path agrees with obspy's to 1e-12 V, tested). This is not
  `scipy.signal.sosfiltfilt`, which pads the ends and differs near them.

The default band, 50-300 kHz, is the thesis's signal content; it lies below the
P-wave sensors' nominal 0.65-1.63 MHz band, so `band_energy_fraction` tells how
much of each record's energy the band actually holds (check it before trusting
the band; `acoustic.analysis` flags ``band_mismatch``).
"""
from __future__ import annotations

import functools

import numpy as np
import scipy.signal
from obspy import Stream

from labdata.errors import InputError

from .kernels import remove_line_rows, sos_zerophase_rows
from .stack import TraceStack

__all__ = ["detrend_linear", "bandpass_sos", "condition_stack", "condition_stream", "noise_floor",
           "band_energy_fraction", "gain_factor", "edge_samples", "DEFAULT_BAND_HZ"]

DEFAULT_BAND_HZ = (50e3, 300e3)


def gain_factor(gain_db):
    """Linear voltage gain of a preamp.

    Parameters
    ----------
    gain_db : float
        Gain. [dB]

    Returns
    -------
    float
        :math:`10^{G/20}` (20 dB -> 10). [-]
    """
    if gain_db is None or not np.isfinite(float(gain_db)):
        raise InputError(f"gain_db: expected the preamp gain in dB, got {gain_db!r}")
    return 10.0 ** (float(gain_db) / 20.0)


def detrend_linear(data):
    """Remove the least-squares line from every row (``Trace.detrend("linear")``).

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)``. [V]

    Returns
    -------
    numpy.ndarray
        Detrended copy. [V]

    Notes
    -----
    Closed form of the least-squares fit, :math:`x - \\bar x - \\beta (t - \\bar t)` with
    :math:`\\beta = \\sum (t-\\bar t) x / \\sum (t-\\bar t)^2`: one matrix-vector product
    instead of `scipy.signal.detrend`'s per-call least-squares solve (same result to
    rounding; tested).
    """
    x = np.asarray(data, dtype=np.float64)
    m = x.shape[-1]
    t = np.arange(m, dtype=np.float64) - (m - 1) / 2.0
    beta = (x @ t) / float(t @ t)
    if x.ndim == 2 and x.flags.c_contiguous:
        # the same expression in one pass, without three temporaries of the whole run
        return remove_line_rows(x, x.mean(axis=-1), beta, t)
    return x - x.mean(axis=-1, keepdims=True) - beta[..., None] * t


def bandpass_sos(freqmin_hz, freqmax_hz, sampling_rate_hz, corners=4):
    """The Butterworth band-pass `obspy.signal.filter.bandpass` builds.

    Parameters
    ----------
    freqmin_hz, freqmax_hz : float
        Corner frequencies. [Hz]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    corners : int
        Filter corners (order per edge). [-]

    Returns
    -------
    numpy.ndarray
        Second-order sections.
    """
    nyq = 0.5 * sampling_rate_hz
    if not 0 < freqmin_hz < freqmax_hz < nyq:
        raise InputError(f"band: expected 0 < freqmin < freqmax < Nyquist ({nyq:g} Hz), got "
                         f"{freqmin_hz!r}-{freqmax_hz!r} Hz")
    # designed once per band (variable-length runs filter group after group)
    return _design(int(corners), float(freqmin_hz / nyq), float(freqmax_hz / nyq)).copy()


@functools.lru_cache(maxsize=64)
def _design(corners, lo, hi):
    return scipy.signal.iirfilter(corners, [lo, hi], btype="band", ftype="butter",
                                  output="sos")


def edge_samples(freqmin_hz, sampling_rate_hz, periods=2.0):
    """Samples at each record end spoiled by the filter's start-up transient.

    Parameters
    ----------
    freqmin_hz : float
        Low corner. [Hz]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    periods : float
        Periods of the low corner to discard. [-]

    Returns
    -------
    int
        ``ceil(periods * fs / freqmin)`` (1000 at 20 kHz, 10 MHz). [samples]
    """
    return int(np.ceil(periods * sampling_rate_hz / freqmin_hz))


def condition_stack(stack: TraceStack, gain_db, band_hz=DEFAULT_BAND_HZ, corners=4,
                    detrend=True) -> TraceStack:
    """Detrend, band-pass (zero phase) and divide by the preamp gain, all records at once.

    Parameters
    ----------
    stack : TraceStack
        Raw records after the preamp. [V]
    gain_db : float
        Preamp gain. [dB]
    band_hz : tuple of float or None
        Band-pass corners; ``None`` skips the filter. [Hz]
    corners : int
        Butterworth corners. [-]
    detrend : bool
        Remove a least-squares line from each record first (``Trace.detrend("linear")``).

    Returns
    -------
    TraceStack
        Volts at the sensor, filtered.
    """
    x = stack.data
    if detrend:
        x = detrend_linear(x)
    scale = 1.0 / gain_factor(gain_db)
    if band_hz is not None:
        # the gain is divided out as the filtered samples are written (same product)
        x = sos_zerophase_rows(bandpass_sos(band_hz[0], band_hz[1], stack.sampling_rate_hz,
                                            corners), x, scale=scale)
    else:
        if x is stack.data:
            x = x.copy()
        x *= scale
    return stack.with_data(x)


def condition_stream(stream: Stream, gain_db, band_hz=DEFAULT_BAND_HZ, corners=4,
                     detrend=True) -> Stream:
    """The obspy path of `condition_stack`, trace by trace (a processed copy).

    Parameters
    ----------
    stream : obspy.Stream
        Raw records after the preamp. [V]
    gain_db : float
        Preamp gain. [dB]
    band_hz : tuple of float or None
        Band-pass corners. [Hz]
    corners : int
        Butterworth corners. [-]
    detrend : bool
        Linear detrend first.

    Returns
    -------
    obspy.Stream
        Volts at the sensor; each step is in ``stats.processing``.
    """
    g = gain_factor(gain_db)
    out = stream.copy()
    for tr in out:
        tr.data = tr.data.astype(np.float64)
        if detrend:
            tr.detrend("linear")
        if band_hz is not None:
            tr.filter("bandpass", freqmin=band_hz[0], freqmax=band_hz[1], corners=corners,
                      zerophase=True)
        tr.data = tr.data / g
        tr.stats.processing.append(f"bitrock.acoustic: divided by preamp gain {gain_db} dB")
    return out


def noise_floor(data, window=None, block=256):
    """Robust RMS noise of each record, from its quiet part.

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)`` conditioned records. [V]
    window : tuple of int, optional
        Sample range ``(i0, i1)`` to use: the pre-trigger samples of triggered records
        (clear of the filter transient); the whole record when omitted. [samples]
    block : int
        Block length; the median of the block mean squares is taken. [samples]

    Returns
    -------
    numpy.ndarray
        Noise RMS per record. [V]

    Notes
    -----
    :math:`\\sigma = \\sqrt{\\operatorname{median}_b \\overline{x^2}_b}`. A burst in a few
    blocks does not move the median; for Gaussian noise with the ~40 degrees of
    freedom of a 256-sample block in a 250 kHz band the median understates the mean
    square by about 2 %, negligible beside the hit energies it is subtracted from.
    """
    x = np.asarray(data, dtype=float)
    i0, i1 = (0, x.shape[1]) if window is None else (int(window[0]), int(window[1]))
    if i1 - i0 < block:
        raise InputError(f"noise window: {i1 - i0} samples is shorter than one block "
                         f"({block} samples); not enough pre-trigger samples")
    nb = (i1 - i0) // block
    seg = x[:, i0:i0 + nb * block].reshape(x.shape[0], nb, block)
    return np.sqrt(np.median(np.mean(seg * seg, axis=2), axis=1))


def band_energy_fraction(data, sampling_rate_hz, band_hz=DEFAULT_BAND_HZ):
    """Fraction of each record's energy above the low corner that lies inside the band.

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)`` raw records. [V]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    band_hz : tuple of float
        Band. [Hz]

    Returns
    -------
    numpy.ndarray
        :math:`\\sum_{f_1\\le f\\le f_2}|X(f)|^2 / \\sum_{f\\ge f_1}|X(f)|^2` per record;
        energy below the band (rig noise, vibration) is left out on purpose. [-]
    """
    x = detrend_linear(data)
    spec = np.abs(np.fft.rfft(x, axis=-1)) ** 2
    f = np.fft.rfftfreq(x.shape[1], 1.0 / sampling_rate_hz)
    inb = (f >= band_hz[0]) & (f <= band_hz[1])
    tot = spec[:, f >= band_hz[0]].sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(tot > 0, spec[:, inb].sum(axis=1) / tot, np.nan)
