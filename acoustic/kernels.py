"""Numba kernels on plain float64/int64 arrays: the one place for the JIT flags.

Each kernel has a slow, obviously-correct reference in ``tests/acoustic`` that
it is tested against (``sos_zerophase_rows`` also against obspy's bandpass,
bit for bit).
"""
from __future__ import annotations

import numba
import numpy as np

__all__ = ["sos_zerophase_rows", "threshold_hits_kernel", "HIT_FIELDS"]

_JIT = dict(cache=True, nogil=True)

# Columns of the int64 table `threshold_hits_kernel` returns.
HIT_FIELDS = ("row", "start", "end", "peak", "counts", "split", "truncated")

_BLOCK = 8  # traces filtered together: independent recursions hide each other's latency


@numba.njit(**_JIT)
def _sos_pass(sos, x, reverse):
    ntr, npts = x.shape
    ns = sos.shape[0]
    z0 = np.zeros((ns, _BLOCK))
    z1 = np.zeros((ns, _BLOCK))
    buf = np.empty(_BLOCK)
    for j0 in range(0, ntr, _BLOCK):
        nb = min(_BLOCK, ntr - j0)
        z0[:] = 0.0
        z1[:] = 0.0
        for ii in range(npts):
            i = npts - 1 - ii if reverse else ii
            for j in range(nb):
                buf[j] = x[j0 + j, i]
            for s in range(ns):
                b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
                for j in range(nb):
                    # Direct form II transposed, the recursion scipy.signal.sosfilt uses.
                    xi = buf[j]
                    y = b0 * xi + z0[s, j]
                    z0[s, j] = b1 * xi - a1 * y + z1[s, j]
                    z1[s, j] = b2 * xi - a2 * y
                    buf[j] = y
            for j in range(nb):
                x[j0 + j, i] = buf[j]


def sos_zerophase_rows(sos, x):
    """Forward-then-backward second-order-section filter along the rows of ``x``.

    Parameters
    ----------
    sos : numpy.ndarray
        ``(n_sections, 6)`` filter (scipy layout, ``a0 = 1``).
    x : numpy.ndarray
        ``(n_rows, n_samples)`` float64; not modified.

    Returns
    -------
    numpy.ndarray
        Filtered copy.

    Notes
    -----
    This is exactly what `obspy.signal.filter.bandpass` does with ``zerophase=True``:
    ``sosfilt`` forward, then ``sosfilt`` on the reversed result, reversed back, both
    from zero initial state. It is *not* `scipy.signal.sosfiltfilt`, which pads the
    ends and starts from steady-state conditions; the two differ near the record ends.
    """
    y = np.array(x, dtype=np.float64, order="C", copy=True)
    s = np.ascontiguousarray(sos, dtype=np.float64)
    _sos_pass(s, y, False)
    _sos_pass(s, y, True)
    return y


@numba.njit(**_JIT)
def threshold_hits_kernel(x, thr, lo, hi, hdt, pdt, hlt, nsta, nlta, split_on, split_off,
                          dead):
    """Threshold hits of every row (ASTM E1316 HDT/PDT/HLT) with overlap splitting.

    Parameters
    ----------
    x : (n, m) float64
        Conditioned records. [V]
    thr : (n,) float64
        Threshold per row. [V]
    lo, hi : int
        Search only samples ``lo <= i < hi`` (clear of the filter's edge transients).
    hdt, pdt, hlt : int
        Hit definition, peak definition and hit lockout times. [samples]
    nsta, nlta : int
        STA and LTA windows of the split detector; ``nsta <= 0`` disables splitting.
        [samples]
    split_on, split_off : float
        A hit is split where STA/LTA of ``x**2`` rises to ``split_on`` after having
        fallen below ``split_off`` within the hit, and the short-window amplitude
        ``sqrt(2 STA)`` is at least twice the threshold (a new, stronger burst); the
        same test lets a new burst end a hit lockout early. [-]
    dead : (n,) bool
        Rows to skip.

    Returns
    -------
    (k, 7) int64
        One row per hit: `HIT_FIELDS` (``end`` = last threshold crossing).
    """
    n, m = x.shape
    out = np.empty((max(16, n * 4), 7), dtype=np.int64)
    k = 0
    cs = np.empty(m + 1)
    for r in range(n):
        if dead[r]:
            continue
        t = thr[r]
        if nsta > 0:
            cs[0] = 0.0
            for i in range(m):
                cs[i + 1] = cs[i] + x[r, i] * x[r, i]
        in_hit = False
        lock = lo
        start = last = peak = counts = 0
        split_next = 0
        frozen = False
        armed = False
        i = lo
        while i < hi:
            v = x[r, i]
            a = abs(v)
            if not in_hit:
                ok = a >= t and i >= lock
                if a >= t and not ok and nsta > 0 and i >= nlta:
                    # A new, stronger burst ends the lockout early: HLT is there against
                    # the coda's own re-crossings, not against the next emission.
                    sta = (cs[i + 1] - cs[i + 1 - nsta]) / nsta
                    lta = (cs[i + 1] - cs[i + 1 - nlta]) / nlta
                    if lta > 0 and sta / lta >= split_on and np.sqrt(2.0 * sta) >= 2.0 * t:
                        ok = True
                        split_next = 1
                if ok:
                    in_hit = True
                    start = last = peak = i
                    counts = 1 if (v >= t and (i == 0 or x[r, i - 1] < t)) else 0
                    frozen = False
                    armed = False
                i += 1
                continue
            if nsta > 0 and i >= nlta:
                sta = (cs[i + 1] - cs[i + 1 - nsta]) / nsta
                lta = (cs[i + 1] - cs[i + 1 - nlta]) / nlta
                ratio = sta / lta if lta > 0 else 0.0
                if not armed:
                    if ratio < split_off:
                        armed = True
                elif ratio >= split_on and np.sqrt(2.0 * sta) >= 2.0 * t:
                    if k >= out.shape[0]:
                        out = _grow(out)
                    out[k, 0], out[k, 1], out[k, 2], out[k, 3] = r, start, last, peak
                    out[k, 4], out[k, 5], out[k, 6] = counts, split_next, 0
                    k += 1
                    in_hit = False
                    split_next = 1
                    lock = i
                    continue   # the new hit starts at the next crossing from i on
            if not frozen:
                if i - peak > pdt:
                    frozen = True
                elif a > abs(x[r, peak]):
                    peak = i
            if a >= t:
                last = i
                if v >= t and x[r, i - 1] < t:
                    counts += 1
            elif i - last > hdt:
                if k >= out.shape[0]:
                    out = _grow(out)
                out[k, 0], out[k, 1], out[k, 2], out[k, 3] = r, start, last, peak
                out[k, 4], out[k, 5], out[k, 6] = counts, split_next, 0
                k += 1
                in_hit = False
                split_next = 0
                lock = last + hdt + hlt
            i += 1
        if in_hit:
            if k >= out.shape[0]:
                out = _grow(out)
            out[k, 0], out[k, 1], out[k, 2], out[k, 3] = r, start, last, peak
            out[k, 4], out[k, 5] = counts, split_next
            out[k, 6] = 1 if last + hdt >= hi else 0
            k += 1
    return out[:k]


@numba.njit(**_JIT)
def _grow(a):
    b = np.empty((a.shape[0] * 2, a.shape[1]), dtype=a.dtype)
    b[:a.shape[0]] = a
    return b
