"""Hit detection: threshold hits (ASTM E1316 timing) and obspy's STA/LTA triggers.

Vocabulary (ASTM E1316, Section B): a *hit* starts at the first threshold
crossing; the *hit definition time* (HDT) closes it when no crossing occurs for
that long (the hit ends at its last crossing); the *peak definition time* (PDT)
freezes the peak when no higher peak follows within it; the *hit lockout time*
(HLT) blinds the channel after a hit has closed, against its own reflections.

Overlapping bursts. A second burst inside a hit's coda would merge with it
under the HDT rule alone; `threshold_hits` also splits a hit where the STA/LTA
of the squared signal (short 5 us, long 50 us by default) jumps again after
having decayed (see `acoustic.kernels.threshold_hits_kernel`).

Windows in seconds become sample counts through `seconds_to_samples`, which
rounds: ``int(2.1e-6 * 10e6)`` is 20, not 21.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from obspy.signal.trigger import classic_sta_lta, recursive_sta_lta, trigger_onset

from labdata.errors import InputError

from .kernels import HIT_FIELDS, threshold_hits_kernel

__all__ = ["seconds_to_samples", "threshold_hits", "sta_lta", "sta_lta_triggers"]


def seconds_to_samples(seconds, sampling_rate_hz, name="window", minimum=1):
    """A time window as a whole number of samples, rounded (never truncated).

    Parameters
    ----------
    seconds : float
        Window length. [s]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    name : str
        Argument name for the error message.
    minimum : int
        Smallest allowed count. [samples]

    Returns
    -------
    int
        ``round(seconds * fs)``. [samples]

    Raises
    ------
    InputError
        When the window is not finite or rounds below ``minimum`` samples.
    """
    x = float(seconds) * float(sampling_rate_hz)
    if not np.isfinite(x):
        raise InputError(f"{name}: {seconds!r} s is not a finite window")
    n = int(round(x))
    if n < minimum:
        raise InputError(f"{name}: {seconds!r} s is {x:.3g} samples at {sampling_rate_hz:g} Hz; "
                         f"at least {minimum} needed")
    return n


def threshold_hits(data, thresholds_v, sampling_rate_hz, *, hdt_s=200e-6, pdt_s=50e-6,
                   hlt_s=300e-6, search=None, split=True, split_sta_s=5e-6,
                   split_lta_s=50e-6, split_on=4.0, split_off=1.5, dead=None) -> pd.DataFrame:
    """Threshold hits in every record.

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)`` conditioned records. [V]
    thresholds_v : float or array_like
        Threshold, one per record or one for all. [V]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    hdt_s, pdt_s, hlt_s : float
        Hit definition, peak definition and hit lockout times. [s]
    search : tuple of int, optional
        Sample range searched (default: the whole record). [samples]
    split : bool
        Split hits at a new, stronger onset within the coda.
    split_sta_s, split_lta_s : float
        Windows of the split detector. [s]
    split_on, split_off : float
        Its STA/LTA levels. [-]
    dead : array_like of bool, optional
        Records to skip (dead channels).

    Returns
    -------
    pandas.DataFrame
        One row per hit: ``row`` (record), ``start``, ``end`` (last crossing), ``peak``
        (PDT peak) as sample indices, ``counts`` (positive-going threshold crossings),
        ``split`` (started by a split), ``truncated`` (ran into the end of the search
        range).
    """
    x = np.ascontiguousarray(data, dtype=np.float64)
    n, m = x.shape
    thr = np.broadcast_to(np.asarray(thresholds_v, dtype=float), (n,)).copy()
    if np.any(~np.isfinite(thr)) or np.any(thr <= 0):
        raise InputError("thresholds_v: every threshold must be a positive number of volts")
    fs = sampling_rate_hz
    hdt = seconds_to_samples(hdt_s, fs, "hdt_s")
    pdt = seconds_to_samples(pdt_s, fs, "pdt_s")
    hlt = seconds_to_samples(hlt_s, fs, "hlt_s", minimum=0)
    lo, hi = (1, m) if search is None else (max(1, int(search[0])), min(m, int(search[1])))
    if split:
        nsta = seconds_to_samples(split_sta_s, fs, "split_sta_s")
        nlta = seconds_to_samples(split_lta_s, fs, "split_lta_s", minimum=nsta + 1)
    else:
        nsta = nlta = 0
    dead_ = np.zeros(n, bool) if dead is None else np.asarray(dead, bool)
    out = threshold_hits_kernel(x, thr, lo, hi, hdt, pdt, hlt, nsta, nlta, float(split_on),
                                float(split_off), dead_)
    df = pd.DataFrame(out, columns=list(HIT_FIELDS))
    for c in ("split", "truncated"):
        df[c] = df[c].astype(bool)
    return df


def sta_lta(data, sampling_rate_hz, sta_s, lta_s, method="classic"):
    """STA/LTA characteristic function of every record, with obspy.

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)`` (or one record). [V]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    sta_s, lta_s : float
        Short and long windows. [s]
    method : {"classic", "recursive"}
        `obspy.signal.trigger.classic_sta_lta` or ``recursive_sta_lta``.

    Returns
    -------
    numpy.ndarray
        Characteristic function, same shape. [-]

    Raises
    ------
    InputError
        Unknown method, or records no longer than the LTA window (the ratio would never
        be defined: classic STA/LTA is zero over its first ``nlta`` samples).
    """
    x = np.atleast_2d(np.asarray(data, dtype=np.float64))
    nsta = seconds_to_samples(sta_s, sampling_rate_hz, "sta_s")
    nlta = seconds_to_samples(lta_s, sampling_rate_hz, "lta_s", minimum=nsta + 1)
    if x.shape[1] <= nlta:
        raise InputError(f"lta_s: records of {x.shape[1]} samples are shorter than the LTA "
                         f"window ({nlta} samples = {lta_s:g} s); STA/LTA is undefined")
    fun = {"classic": classic_sta_lta, "recursive": recursive_sta_lta}.get(method)
    if fun is None:
        raise InputError(f"method: expected 'classic' or 'recursive', got {method!r}")
    return np.vstack([fun(np.ascontiguousarray(row), nsta, nlta) for row in x])


def sta_lta_triggers(data, sampling_rate_hz, *, sta_s=20e-6, lta_s=300e-6, on=4.0, off=1.5,
                     method="classic", dead=None) -> pd.DataFrame:
    """Triggers of obspy's STA/LTA with `obspy.signal.trigger.trigger_onset`.

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)`` conditioned records. [V]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    sta_s, lta_s : float
        Windows. [s]
    on, off : float
        Trigger on and off levels. [-]
    method : {"classic", "recursive"}
        STA/LTA flavour.
    dead : array_like of bool, optional
        Records to skip.

    Returns
    -------
    pandas.DataFrame
        ``row``, ``start``, ``end`` (sample indices of trigger on and off).

    Notes
    -----
    The first ``nlta`` samples of each record cannot trigger (classic STA/LTA is zero
    there; the recursive one is still warming up), so with triggered records keep the
    LTA window shorter than the pre-trigger samples.
    """
    cf = sta_lta(data, sampling_rate_hz, sta_s, lta_s, method)
    nlta = seconds_to_samples(lta_s, sampling_rate_hz, "lta_s")
    rows, starts, ends = [], [], []
    dead_ = np.zeros(cf.shape[0], bool) if dead is None else np.asarray(dead, bool)
    for r in range(cf.shape[0]):
        if dead_[r]:
            continue
        c = cf[r].copy()
        c[:nlta] = 0.0           # the recursive STA/LTA's warm-up is not a trigger
        for on_i, off_i in trigger_onset(c, on, off):
            rows.append(r)
            starts.append(int(on_i))
            ends.append(int(off_i))
    return pd.DataFrame({"row": np.array(rows, dtype=np.int64),
                         "start": np.array(starts, dtype=np.int64),
                         "end": np.array(ends, dtype=np.int64)})
