"""Numba kernels on plain float64/int64 arrays: the one place for the JIT flags.

Each kernel has a slow, obviously-correct reference in ``tests/acoustic`` that
it is tested against (``sos_zerophase_rows`` also against obspy's bandpass,
bit for bit).
"""
from __future__ import annotations

import numba
import numpy as np

__all__ = ["sos_zerophase_rows", "threshold_hits_kernel", "HIT_FIELDS", "pairwise_sum",
           "window_abs_max", "aic_terms", "segment_argmin", "window_sums", "gather_windows",
           "row_sums", "flat_top_rows", "remove_line_rows",
           "row_checks"]

_JIT = dict(cache=True, nogil=True)

# Columns of the int64 table `threshold_hits_kernel` returns.
HIT_FIELDS = ("row", "start", "end", "peak", "counts", "split", "truncated")

# Traces filtered together. The block is copied to a (n_samples, _BLOCK) buffer so that
# the same section update of 16 independent recursions sits in contiguous memory: LLVM
# turns the inner loop into SIMD instructions (two AVX-512 or four AVX2 registers) and
# the independent recursions hide each other's latency. Each lane does exactly the
# scalar arithmetic (no fastmath, no contraction into FMA), so the result stays bit for
# bit that of obspy's filter.
_BLOCK = 16


@numba.njit(**_JIT)
def _sos_zerophase(sos, x, y, scale):
    ntr, npts = x.shape
    ns = sos.shape[0]
    buf = np.zeros((npts, _BLOCK))
    z0 = np.zeros((ns, _BLOCK))
    z1 = np.zeros((ns, _BLOCK))
    for j0 in range(0, ntr, _BLOCK):
        nb = min(_BLOCK, ntr - j0)
        for i in range(npts):
            for j in range(_BLOCK):
                # lanes past the last trace filter zeros and are never copied out
                buf[i, j] = x[j0 + j, i] if j < nb else 0.0
        for rev in range(2):
            z0[:] = 0.0
            z1[:] = 0.0
            for ii in range(npts):
                i = npts - 1 - ii if rev == 1 else ii
                for s in range(ns):
                    b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
                    for j in range(_BLOCK):
                        # Direct form II transposed, the recursion scipy.signal.sosfilt uses.
                        xi = buf[i, j]
                        yv = b0 * xi + z0[s, j]
                        z0[s, j] = b1 * xi - a1 * yv + z1[s, j]
                        z1[s, j] = b2 * xi - a2 * yv
                        buf[i, j] = yv
        for j in range(nb):
            for i in range(npts):
                y[j0 + j, i] = buf[i, j] * scale


def sos_zerophase_rows(sos, x, scale=1.0):
    """Forward-then-backward second-order-section filter along the rows of ``x``.

    Parameters
    ----------
    sos : numpy.ndarray
        ``(n_sections, 6)`` filter (scipy layout, ``a0 = 1``).
    x : numpy.ndarray
        ``(n_rows, n_samples)``; not modified.
    scale : float
        Factor applied to the filtered samples (``1 / gain``); multiplying by 1.0 leaves
        them bit for bit as they are. [-]

    Returns
    -------
    numpy.ndarray
        Filtered copy (float64).

    Notes
    -----
    This is exactly what `obspy.signal.filter.bandpass` does with ``zerophase=True``:
    ``sosfilt`` forward, then ``sosfilt`` on the reversed result, reversed back, both
    from zero initial state. It is *not* `scipy.signal.sosfiltfilt`, which pads the
    ends and starts from steady-state conditions; the two differ near the record ends.
    """
    xin = np.ascontiguousarray(x, dtype=np.float64)
    if xin.ndim != 2:
        raise ValueError("sos_zerophase_rows: x must be 2-D (n_rows, n_samples)")
    y = np.empty_like(xin)
    s = np.ascontiguousarray(sos, dtype=np.float64)
    if xin.shape[0] and xin.shape[1]:
        _sos_zerophase(s, xin, y, float(scale))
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


# ---- hit features -------------------------------------------------------------------------
# The kernels below replace per-hit numpy calls in `acoustic.features.hit_features`. They
# repeat numpy's arithmetic operation for operation (its pairwise summation included), so
# the features do not change, not even in the last bit (tested).

@numba.njit(**_JIT)
def _pairwise_leaf(a, i0, n):
    if n < 8:
        res = 0.0
        for i in range(i0, i0 + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[i0], a[i0 + 1], a[i0 + 2], a[i0 + 3]
    r4, r5, r6, r7 = a[i0 + 4], a[i0 + 5], a[i0 + 6], a[i0 + 7]
    i = 8
    while i < n - (n % 8):
        j = i0 + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i0 + i]
        i += 1
    return res


@numba.njit(**_JIT)
def pairwise_sum(a, i0, n):
    """``a[i0:i0 + n].sum()`` exactly as numpy adds float64.

    numpy sums blocks of up to 128 with eight interleaved accumulators and halves longer
    runs (at a multiple of 8) recursively. The recursion is unrolled into an explicit
    stack here: numba's on-disk cache does not survive self-recursive functions.
    """
    if n <= 128:
        return _pairwise_leaf(a, i0, n)
    f_i = np.empty(64, dtype=np.int64)      # frames: start, length, stage
    f_n = np.empty(64, dtype=np.int64)
    f_s = np.empty(64, dtype=np.int64)
    vals = np.empty(64)
    sp = 1
    f_i[0], f_n[0], f_s[0] = i0, n, 0
    vp = 0
    while sp > 0:
        t = sp - 1
        ni = f_n[t]
        if ni <= 128:
            vals[vp] = _pairwise_leaf(a, f_i[t], ni)
            vp += 1
            sp -= 1
            continue
        n2 = ni // 2
        n2 -= n2 % 8
        if f_s[t] == 0:
            f_s[t] = 1
            f_i[sp], f_n[sp], f_s[sp] = f_i[t], n2, 0
            sp += 1
        elif f_s[t] == 1:
            f_s[t] = 2
            f_i[sp], f_n[sp], f_s[sp] = f_i[t] + n2, ni - n2, 0
            sp += 1
        else:
            vals[vp - 2] = vals[vp - 2] + vals[vp - 1]
            vp -= 1
            sp -= 1
    return vals[0]


@numba.njit(**_JIT)
def window_abs_max(x, rows, i0, i1):
    """``max |x[rows[j], i0[j]:i1[j]]|`` per window (NaN for an empty one)."""
    k = rows.size
    out = np.full(k, np.nan)
    m = x.shape[1]
    for j in range(k):
        a, b = max(0, i0[j]), min(m, i1[j])
        if b > a:
            best = abs(x[rows[j], a])
            for i in range(a + 1, b):
                v = abs(x[rows[j], i])
                if v > best:
                    best = v
            out[j] = best
    return out


@numba.njit(**_JIT)
def aic_terms(detect, measure, use_detect, rows, i0, i1, offsets):
    """Maeda-AIC ingredients of many windows, laid end to end (see `acoustic.picking`).

    Window ``j`` is ``src[rows[j], i0[j]:i1[j]]`` with ``src`` the detection band where
    ``use_detect[j]``, else the measurement band, and occupies ``offsets[j]:offsets[j+1]``.
    Returns ``k, n - k, var_left, var_right`` and the mask of split points with two
    samples or more on each side; the caller takes the logarithms with numpy, as
    `acoustic.picking.aic_curve` does.
    """
    tot = offsets[-1]
    kk = np.zeros(tot)
    mm = np.zeros(tot)
    v1 = np.ones(tot)
    v2 = np.ones(tot)
    valid = np.zeros(tot, dtype=np.bool_)
    nmax = 0
    for j in range(rows.size):
        nmax = max(nmax, i1[j] - i0[j])
    xc = np.empty(max(nmax, 1))
    c1 = np.empty(nmax + 1)
    c2 = np.empty(nmax + 1)
    for j in range(rows.size):
        n = i1[j] - i0[j]
        if n < 4:
            continue
        src = detect if use_detect[j] else measure
        r = rows[j]
        for i in range(n):
            xc[i] = src[r, i0[j] + i]
        mean = pairwise_sum(xc, 0, n) / n
        c1[0] = 0.0
        c2[0] = 0.0
        for i in range(n):
            v = xc[i] - mean
            c1[i + 1] = c1[i] + v
            c2[i + 1] = c2[i] + v * v
        o = offsets[j]
        for k in range(2, n - 1):
            m = n - k
            a = c1[k] / k
            b = (c1[n] - c1[k]) / m
            kk[o + k] = k
            mm[o + k] = m
            v1[o + k] = c2[k] / k - a * a
            v2[o + k] = (c2[n] - c2[k]) / m - b * b
            valid[o + k] = True
    return kk, mm, v1, v2, valid


@numba.njit(**_JIT)
def segment_argmin(values, offsets):
    """First index of the minimum of each ``values[offsets[j]:offsets[j+1]]`` (np.argmin)."""
    k = offsets.size - 1
    out = np.zeros(k, dtype=np.int64)
    for j in range(k):
        a, b = offsets[j], offsets[j + 1]
        best = a
        for i in range(a, b):
            if np.isnan(values[i]):
                best = i
                break
            if values[i] < values[best]:
                best = i
        out[j] = best - a
    return out


@numba.njit(**_JIT)
def window_sums(x, rows, e0, e1, s0, s1):
    """Per hit: ``x[r, e0:e1] @ x[r, e0:e1]`` (as numpy's dot) and
    ``|x[r, s0:s1]|.sum()`` (as numpy's pairwise sum)."""
    k = rows.size
    m = x.shape[1]
    sq = np.zeros(k)
    ab = np.zeros(k)
    buf = np.empty(m)
    for j in range(k):
        r = rows[j]
        a, b = max(0, e0[j]), min(m, e1[j])
        if b > a:
            v = np.ascontiguousarray(x[r, a:b])
            sq[j] = np.dot(v, v)
        a, b = max(0, s0[j]), min(m, s1[j])
        n = b - a
        for i in range(n):
            buf[i] = abs(x[r, a + i])
        ab[j] = pairwise_sum(buf, 0, max(n, 0))
    return sq, ab


@numba.njit(**_JIT)
def gather_windows(x, rows, i0, i1, width):
    """``x[rows[j], i0[j]:i1[j]]`` as the rows of a zero-padded ``(k, width)`` array."""
    k = rows.size
    out = np.zeros((k, width))
    m = x.shape[1]
    for j in range(k):
        a, b = max(0, i0[j]), min(m, i1[j], i0[j] + width)
        for i in range(a, b):
            out[j, i - a] = x[rows[j], i]
    return out


@numba.njit(**_JIT)
def row_sums(x, a, b):
    """``x[j, a[j]:b[j]].sum()`` per row (numpy's pairwise sum)."""
    k = x.shape[0]
    out = np.zeros(k)
    for j in range(k):
        n = b[j] - a[j]
        if n > 0:
            out[j] = pairwise_sum(x[j], a[j], n)
    return out


@numba.njit(**_JIT)
def flat_top_rows(x, full_scale, run_length):
    """Rows of ``x`` whose ``|x|`` stays at the top for ``run_length`` samples in a row.

    The top is ``full_scale * 0.999`` or, where ``full_scale`` is NaN, each row's own
    largest magnitude; a sample is at the top when ``|x| >= top * (1 - 1e-6)``
    (`acoustic.analysis.clipped_records`).
    """
    n, m = x.shape
    out = np.zeros(n, dtype=np.bool_)
    for r in range(n):
        if np.isnan(full_scale):
            top = 0.0
            for i in range(m):
                a = abs(x[r, i])
                if a > top:
                    top = a
        else:
            top = full_scale * 0.999
        if not top > 0:
            continue
        lim = top * (1 - 1e-6)
        run = 0
        for i in range(m):
            if abs(x[r, i]) >= lim:
                run += 1
                if run >= run_length:
                    out[r] = True
                    break
            else:
                run = 0
    return out


@numba.njit(**_JIT)
def remove_line_rows(x, mean, beta, t):
    """``(x - mean[:, None]) - beta[:, None] * t`` in one pass (`detrend_linear`)."""
    n, m = x.shape
    out = np.empty((n, m))
    for r in range(n):
        mu, b = mean[r], beta[r]
        for i in range(m):
            out[r, i] = (x[r, i] - mu) - b * t[i]
    return out


@numba.njit(**_JIT)
def row_checks(x):
    """Per row: all samples finite; all samples equal to the first (a constant record)."""
    n, m = x.shape
    finite = np.ones(n, dtype=np.bool_)
    const = np.ones(n, dtype=np.bool_)
    for r in range(n):
        x0 = x[r, 0]
        for i in range(m):
            v = x[r, i]
            if not np.isfinite(v):
                finite[r] = False
            if v != x0:
                const[r] = False
    return finite, const
