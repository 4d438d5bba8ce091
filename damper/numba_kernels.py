"""Numba kernels of the per-record hot path, each checked against the reference it replaces.

A 20,000-sample record spends most of its time in a few loops that numpy and scipy run one
channel or one reduction at a time, with a per-call set-up that costs more than the work on
these sizes. The kernels run them in one pass. Where stated, a kernel does exactly the
floating-point operations of its reference in exactly its order, so the results are the
same numbers, bit for bit; the others reorder sums and agree to rounding (relative
differences ~1e-15; whole record rows agree with a reference pipeline within ~1e-11).
``tests/damper/test_kernels.py`` checks each claim.

``filtfilt_odd`` (bit for bit)
    ``scipy.signal.sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=pad)`` for two sections
    with the initial state given: the direct-form II transposed update of scipy's
    ``_sosfilt`` kernel, up to three channels advanced together sample by sample, the
    section states in registers. One channel is a serial dependency chain
    (each output feeds the next through the section state), so scipy's channel-by-channel
    loop waits on the multiply-add latency; interleaving independent channels fills it.
``label_sums``, ``range_sums``, ``harmonic_normal_equations`` (bit for bit)
    Per-cycle sums of columns and of their pairwise products: the numbers
    ``numpy.bincount(labels, a * b)`` gives (bincount adds the weights of one bin strictly in
    sample order, as this loop does), all of them in one pass instead of one per product;
    ``range_sums`` the same over ``[start, stop)`` ranges read in place (no gathering), and
    ``harmonic_normal_equations`` the per-cycle ``[1, cos, sin]`` systems of the cycle
    selection and the harmonic fits, all their sums in one pass per cycle.
``chirp_normal_equations``, ``drift_normal_equations`` (to rounding)
    The frequency refinement's and the drift fit's normal equations summed in one pass
    without forming the design (sums in sample order, BLAS blocks them differently).
``group_score_sums``, ``column_std`` (bit for bit)
    The cluster score sums of a cluster-robust covariance, ``bincount(groups, x_j * e)`` for
    every regressor j, in one pass; ``a.std(axis=0)`` of a C-ordered array, each column
    summed in row order as numpy does.
``solve_small`` (to rounding)
    Many 3 x 3 normal equations (one per cycle) by Gaussian elimination with partial
    pivoting: `numpy.linalg.solve` spends a microsecond of set-up on each. This one is the
    same algorithm, not the same operation order as LAPACK, so it agrees to rounding
    (the tests bound the difference), not bit for bit.

All kernels are compiled on first use and cached on disk (``cache=True``: a few seconds of
compilation once per installation, then a fraction of a second to load); no fast-math, so
the compiler may neither reassociate nor fuse multiply-adds.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["filtfilt_odd", "label_sums", "range_sums", "harmonic_normal_equations",
           "chirp_normal_equations", "drift_normal_equations",
           "solve_small", "group_score_sums", "column_std"]


@njit(cache=True, nogil=True)
def _sos2_pass_1(sos, buf, z, c0, forward):
    """`_sos_pass` for two sections on channel ``c0``, the state in registers (the same
    operations in the same order; `_sos2_pass_2` and `_sos2_pass_3` interleave channels)."""
    n = buf.shape[0]
    b00, b01, b02, a01, a02 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    b10, b11, b12, a11, a12 = sos[1, 0], sos[1, 1], sos[1, 2], sos[1, 4], sos[1, 5]
    u00, u01, u10, u11 = z[c0, 0, 0], z[c0, 0, 1], z[c0, 1, 0], z[c0, 1, 1]
    for step in range(n):
        i = step if forward else n - 1 - step
        u = buf[i, c0]
        un = b00 * u + u00
        u00 = b01 * u - a01 * un + u01
        u01 = b02 * u - a02 * un
        u = un
        un = b10 * u + u10
        u10 = b11 * u - a11 * un + u11
        u11 = b12 * u - a12 * un
        u = un
        buf[i, c0] = u
    z[c0, 0, 0], z[c0, 0, 1], z[c0, 1, 0], z[c0, 1, 1] = u00, u01, u10, u11


@njit(cache=True, nogil=True)
def _sos2_pass_2(sos, buf, z, c0, c1, forward):
    n = buf.shape[0]
    b00, b01, b02, a01, a02 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    b10, b11, b12, a11, a12 = sos[1, 0], sos[1, 1], sos[1, 2], sos[1, 4], sos[1, 5]
    u00, u01, u10, u11 = z[c0, 0, 0], z[c0, 0, 1], z[c0, 1, 0], z[c0, 1, 1]
    v00, v01, v10, v11 = z[c1, 0, 0], z[c1, 0, 1], z[c1, 1, 0], z[c1, 1, 1]
    for step in range(n):
        i = step if forward else n - 1 - step
        u = buf[i, c0]
        v = buf[i, c1]
        un = b00 * u + u00
        vn = b00 * v + v00
        u00 = b01 * u - a01 * un + u01
        v00 = b01 * v - a01 * vn + v01
        u01 = b02 * u - a02 * un
        v01 = b02 * v - a02 * vn
        u = un
        v = vn
        un = b10 * u + u10
        vn = b10 * v + v10
        u10 = b11 * u - a11 * un + u11
        v10 = b11 * v - a11 * vn + v11
        u11 = b12 * u - a12 * un
        v11 = b12 * v - a12 * vn
        u = un
        v = vn
        buf[i, c0] = u
        buf[i, c1] = v
    z[c0, 0, 0], z[c0, 0, 1], z[c0, 1, 0], z[c0, 1, 1] = u00, u01, u10, u11
    z[c1, 0, 0], z[c1, 0, 1], z[c1, 1, 0], z[c1, 1, 1] = v00, v01, v10, v11


@njit(cache=True, nogil=True)
def _sos2_pass_3(sos, buf, z, c0, c1, c2, forward):
    n = buf.shape[0]
    b00, b01, b02, a01, a02 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    b10, b11, b12, a11, a12 = sos[1, 0], sos[1, 1], sos[1, 2], sos[1, 4], sos[1, 5]
    u00, u01, u10, u11 = z[c0, 0, 0], z[c0, 0, 1], z[c0, 1, 0], z[c0, 1, 1]
    v00, v01, v10, v11 = z[c1, 0, 0], z[c1, 0, 1], z[c1, 1, 0], z[c1, 1, 1]
    w00, w01, w10, w11 = z[c2, 0, 0], z[c2, 0, 1], z[c2, 1, 0], z[c2, 1, 1]
    for step in range(n):
        i = step if forward else n - 1 - step
        u = buf[i, c0]
        v = buf[i, c1]
        w = buf[i, c2]
        un = b00 * u + u00
        vn = b00 * v + v00
        wn = b00 * w + w00
        u00 = b01 * u - a01 * un + u01
        v00 = b01 * v - a01 * vn + v01
        w00 = b01 * w - a01 * wn + w01
        u01 = b02 * u - a02 * un
        v01 = b02 * v - a02 * vn
        w01 = b02 * w - a02 * wn
        u = un
        v = vn
        w = wn
        un = b10 * u + u10
        vn = b10 * v + v10
        wn = b10 * w + w10
        u10 = b11 * u - a11 * un + u11
        v10 = b11 * v - a11 * vn + v11
        w10 = b11 * w - a11 * wn + w11
        u11 = b12 * u - a12 * un
        v11 = b12 * v - a12 * vn
        w11 = b12 * w - a12 * wn
        u = un
        v = vn
        w = wn
        buf[i, c0] = u
        buf[i, c1] = v
        buf[i, c2] = w
    z[c0, 0, 0], z[c0, 0, 1], z[c0, 1, 0], z[c0, 1, 1] = u00, u01, u10, u11
    z[c1, 0, 0], z[c1, 0, 1], z[c1, 1, 0], z[c1, 1, 1] = v00, v01, v10, v11
    z[c2, 0, 0], z[c2, 0, 1], z[c2, 1, 0], z[c2, 1, 1] = w00, w01, w10, w11


@njit(cache=True, nogil=True)
def filtfilt_odd(sos, x, pad, zi):
    """Zero-phase SOS filter along axis 0 with an odd extension of ``pad`` samples.

    Parameters
    ----------
    sos : ndarray, shape (2, 6)
        Two second-order sections (the order-4 design every record uses). [-]
    x : ndarray, shape (n, m)
        Channels in columns; ``1 <= pad < n``. [any]
    pad : int
        Extension at each end. [samples]
    zi : ndarray, shape (2, 2)
        ``scipy.signal.sosfilt_zi(sos)``. [-]

    Returns
    -------
    ndarray, shape (n, m)
        ``sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=pad)``.
    """
    n, m = x.shape
    n_sec = sos.shape[0]
    ne = n + 2 * pad
    buf = np.empty((ne, m))
    for c in range(m):
        x0 = x[0, c]
        x1 = x[n - 1, c]
        for j in range(pad):  # 2 x[0] - x[pad - j] and 2 x[-1] - x[-2 - j], as numpy forms them
            buf[j, c] = 2 * x0 - x[pad - j, c]
            buf[pad + n + j, c] = 2 * x1 - x[n - 2 - j, c]
        for i in range(n):
            buf[pad + i, c] = x[i, c]
    z = np.empty((m, n_sec, 2))
    for c in range(m):
        for s in range(n_sec):
            z[c, s, 0] = zi[s, 0] * buf[0, c]
            z[c, s, 1] = zi[s, 1] * buf[0, c]
    # (the direction as a run-time value: a literal True/False would have the callees
    # compiled once per literal, doubling the first-use compilation time)
    forward = ne > 0
    _sos2_passes(sos, buf, z, forward)
    for c in range(m):
        for s in range(n_sec):
            z[c, s, 0] = zi[s, 0] * buf[ne - 1, c]
            z[c, s, 1] = zi[s, 1] * buf[ne - 1, c]
    _sos2_passes(sos, buf, z, not forward)
    out = np.empty((n, m))
    for i in range(n):
        for c in range(m):
            out[i, c] = buf[pad + i, c]
    return out


@njit(cache=True, nogil=True)
def _sos2_passes(sos, buf, z, forward):
    """One direction over all channels: groups of three, four as two pairs, then pairs and
    a single one."""
    m = buf.shape[1]
    c = 0
    while m - c >= 3 and m - c != 4:
        _sos2_pass_3(sos, buf, z, c, c + 1, c + 2, forward)
        c += 3
    while m - c >= 2:
        _sos2_pass_2(sos, buf, z, c, c + 1, forward)
        c += 2
    if c < m:
        _sos2_pass_1(sos, buf, z, c, forward)


@njit(cache=True, nogil=True)
def label_sums(labels, cols, pairs, n_groups):
    """Per-group sums of columns and of products of two columns, in one pass.

    Parameters
    ----------
    labels : ndarray of int, shape (n,)
        Group of each sample, ``0 .. n_groups-1``. [-]
    cols : ndarray, shape (q, n)
        Columns, one per row. [any]
    pairs : ndarray of int, shape (p, 2)
        Which sums: ``(i, j)`` is that of ``cols[i] * cols[j]``, ``(i, -1)`` that of
        ``cols[i]``, ``(-1, -1)`` the number of samples. [-]
    n_groups : int
        Number of groups. [-]

    Returns
    -------
    ndarray, shape (n_groups, p)
        Column r is ``numpy.bincount(labels, cols[i] * cols[j], minlength=n_groups)`` (or
        the single column's, or the counts) for ``(i, j) = pairs[r]``.
    """
    n = labels.shape[0]
    p = pairs.shape[0]
    out = np.zeros((n_groups, p))
    for r in range(p):
        a = pairs[r, 0]
        b = pairs[r, 1]
        # the running sum of the current bin is held in a register while the label repeats
        # (cycles are contiguous runs) and written back when it changes: the same additions
        # in the same order as adding into the bin sample by sample
        g = labels[0] if n else 0
        acc = out[g, r]
        for t in range(n):
            if labels[t] != g:
                out[g, r] = acc
                g = labels[t]
                acc = out[g, r]
            if a < 0:
                acc += 1.0
            elif b < 0:
                acc += cols[a, t]
            else:
                acc += cols[a, t] * cols[b, t]
        if n:
            out[g, r] = acc
    return out


@njit(cache=True, nogil=True)
def range_sums(bounds, cols, pairs):
    """`label_sums` over the ``[start, stop)`` sample ranges of ``bounds`` (one group per
    row), read in place: the numbers `label_sums` gives for the gathered samples.

    Parameters
    ----------
    bounds : ndarray of int, shape (g, 2)
        ``[start, stop)`` of each group. [samples]
    cols : ndarray, shape (q, n)
        Columns, one per row. [any]
    pairs : ndarray of int, shape (p, 2)
        As `label_sums`. [-]

    Returns
    -------
    ndarray, shape (g, p)
    """
    g = bounds.shape[0]
    p = pairs.shape[0]
    out = np.zeros((g, p))
    for r in range(p):
        a = pairs[r, 0]
        b = pairs[r, 1]
        for q in range(g):
            acc = 0.0
            if a < 0:
                for t in range(bounds[q, 0], bounds[q, 1]):
                    acc += 1.0
            elif b < 0:
                for t in range(bounds[q, 0], bounds[q, 1]):
                    acc += cols[a, t]
            else:
                for t in range(bounds[q, 0], bounds[q, 1]):
                    acc += cols[a, t] * cols[b, t]
            out[q, r] = acc
    return out


@njit(cache=True, nogil=True)
def harmonic_normal_equations(bounds, c, s, ys):
    """Per-cycle normal equations of ``y ~ [1, c, s]`` over ``[start, stop)`` ranges.

    Parameters
    ----------
    bounds : ndarray of int, shape (g, 2)
        ``[start, stop)`` of each cycle. [samples]
    c, s : ndarray, shape (n,)
        Cosine and sine of the drive phase. [-]
    ys : ndarray, shape (m, n)
        Responses. [any]

    Returns
    -------
    gram : ndarray, shape (g, 3, 3)
    rhs : ndarray, shape (g, 3, m)
        The sums `range_sums` gives for these products, every one of them accumulated in
        sample order from zero (so the same numbers), in one pass per cycle.
    """
    g = bounds.shape[0]
    m = ys.shape[0]
    gram = np.empty((g, 3, 3))
    rhs = np.empty((g, 3, m))
    for q in range(g):
        a, b = bounds[q, 0], bounds[q, 1]
        sc = 0.0
        ss = 0.0
        scc = 0.0
        scs = 0.0
        sss = 0.0
        cnt = 0.0
        for t in range(a, b):
            ct = c[t]
            st = s[t]
            cnt += 1.0
            sc += ct
            ss += st
            scc += ct * ct
            scs += ct * st
            sss += st * st
        gram[q, 0, 0] = cnt
        gram[q, 0, 1] = gram[q, 1, 0] = sc
        gram[q, 0, 2] = gram[q, 2, 0] = ss
        gram[q, 1, 1] = scc
        gram[q, 1, 2] = gram[q, 2, 1] = scs
        gram[q, 2, 2] = sss
        for j in range(m):
            sy = 0.0
            syc = 0.0
            sys_ = 0.0
            for t in range(a, b):
                yt = ys[j, t]
                sy += yt
                syc += yt * c[t]
                sys_ += yt * s[t]
            rhs[q, 0, j] = sy
            rhs[q, 1, j] = syc
            rhs[q, 2, j] = sys_
    return gram, rhs


@njit(cache=True, nogil=True)
def chirp_normal_equations(c, s, t, u, x):
    """Normal equations of ``x ~ [c, s, t c, t s, 1, u, u^2]`` (the frequency refinement's
    design), summed in one pass without forming the design.

    Parameters
    ----------
    c, s : ndarray, shape (n,)
        Cosine and sine of the drive phase. [-]
    t : ndarray, shape (n,)
        Centred time. [s]
    u : ndarray, shape (n,)
        Scaled time. [-]
    x : ndarray, shape (n,)
        Response. [mm]

    Returns
    -------
    gram : ndarray, shape (7, 7)
    rhs : ndarray, shape (7,)
        Sums in sample order (equal to the BLAS products up to rounding).
    """
    g00 = 0.0
    g01 = 0.0
    g02 = 0.0
    g03 = 0.0
    g04 = 0.0
    g05 = 0.0
    g06 = 0.0
    g11 = 0.0
    g12 = 0.0
    g13 = 0.0
    g14 = 0.0
    g15 = 0.0
    g16 = 0.0
    g22 = 0.0
    g23 = 0.0
    g24 = 0.0
    g25 = 0.0
    g26 = 0.0
    g33 = 0.0
    g34 = 0.0
    g35 = 0.0
    g36 = 0.0
    g44 = 0.0
    g45 = 0.0
    g46 = 0.0
    g55 = 0.0
    g56 = 0.0
    g66 = 0.0
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r3 = 0.0
    r4 = 0.0
    r5 = 0.0
    r6 = 0.0
    for k in range(c.shape[0]):
        v0 = c[k]
        v1 = s[k]
        tk = t[k]
        v2 = tk * v0
        v3 = tk * v1
        v5 = u[k]
        v6 = v5 * v5
        xk = x[k]
        g00 += v0 * v0
        g01 += v0 * v1
        g02 += v0 * v2
        g03 += v0 * v3
        g04 += v0
        g05 += v0 * v5
        g06 += v0 * v6
        g11 += v1 * v1
        g12 += v1 * v2
        g13 += v1 * v3
        g14 += v1
        g15 += v1 * v5
        g16 += v1 * v6
        g22 += v2 * v2
        g23 += v2 * v3
        g24 += v2
        g25 += v2 * v5
        g26 += v2 * v6
        g33 += v3 * v3
        g34 += v3
        g35 += v3 * v5
        g36 += v3 * v6
        g44 += 1.0
        g45 += v5
        g46 += v6
        g55 += v5 * v5
        g56 += v5 * v6
        g66 += v6 * v6
        r0 += v0 * xk
        r1 += v1 * xk
        r2 += v2 * xk
        r3 += v3 * xk
        r4 += xk
        r5 += v5 * xk
        r6 += v6 * xk
    gram = np.empty((7, 7))
    gram[0, 0] = g00
    gram[0, 1] = gram[1, 0] = g01
    gram[0, 2] = gram[2, 0] = g02
    gram[0, 3] = gram[3, 0] = g03
    gram[0, 4] = gram[4, 0] = g04
    gram[0, 5] = gram[5, 0] = g05
    gram[0, 6] = gram[6, 0] = g06
    gram[1, 1] = g11
    gram[1, 2] = gram[2, 1] = g12
    gram[1, 3] = gram[3, 1] = g13
    gram[1, 4] = gram[4, 1] = g14
    gram[1, 5] = gram[5, 1] = g15
    gram[1, 6] = gram[6, 1] = g16
    gram[2, 2] = g22
    gram[2, 3] = gram[3, 2] = g23
    gram[2, 4] = gram[4, 2] = g24
    gram[2, 5] = gram[5, 2] = g25
    gram[2, 6] = gram[6, 2] = g26
    gram[3, 3] = g33
    gram[3, 4] = gram[4, 3] = g34
    gram[3, 5] = gram[5, 3] = g35
    gram[3, 6] = gram[6, 3] = g36
    gram[4, 4] = g44
    gram[4, 5] = gram[5, 4] = g45
    gram[4, 6] = gram[6, 4] = g46
    gram[5, 5] = g55
    gram[5, 6] = gram[6, 5] = g56
    gram[6, 6] = g66
    rhs = np.empty(7)
    rhs[0] = r0
    rhs[1] = r1
    rhs[2] = r2
    rhs[3] = r3
    rhs[4] = r4
    rhs[5] = r5
    rhs[6] = r6
    return gram, rhs


@njit(cache=True, nogil=True)
def drift_normal_equations(u, c, s, ys):
    """Normal equations of ``y ~ [1, u, u^2, c, s]`` (the drift trend fitted jointly with the
    drive sinusoid), summed in one pass per response without forming the design.

    Parameters
    ----------
    u : ndarray, shape (n,)
        Scaled time. [-]
    c, s : ndarray, shape (n,)
        Cosine and sine of the drive phase. [-]
    ys : ndarray, shape (m, n)
        Responses. [any]

    Returns
    -------
    gram : ndarray, shape (5, 5)
    rhs : ndarray, shape (5, m)
        Sums in sample order (equal to the BLAS products up to rounding).
    """
    g00 = 0.0
    g01 = 0.0
    g02 = 0.0
    g03 = 0.0
    g04 = 0.0
    g11 = 0.0
    g12 = 0.0
    g13 = 0.0
    g14 = 0.0
    g22 = 0.0
    g23 = 0.0
    g24 = 0.0
    g33 = 0.0
    g34 = 0.0
    g44 = 0.0
    for k in range(u.shape[0]):
        v1 = u[k]
        v2 = v1 * v1
        v3 = c[k]
        v4 = s[k]
        g00 += 1.0
        g01 += v1
        g02 += v2
        g03 += v3
        g04 += v4
        g11 += v1 * v1
        g12 += v1 * v2
        g13 += v1 * v3
        g14 += v1 * v4
        g22 += v2 * v2
        g23 += v2 * v3
        g24 += v2 * v4
        g33 += v3 * v3
        g34 += v3 * v4
        g44 += v4 * v4
    gram = np.empty((5, 5))
    gram[0, 0] = g00
    gram[0, 1] = gram[1, 0] = g01
    gram[0, 2] = gram[2, 0] = g02
    gram[0, 3] = gram[3, 0] = g03
    gram[0, 4] = gram[4, 0] = g04
    gram[1, 1] = g11
    gram[1, 2] = gram[2, 1] = g12
    gram[1, 3] = gram[3, 1] = g13
    gram[1, 4] = gram[4, 1] = g14
    gram[2, 2] = g22
    gram[2, 3] = gram[3, 2] = g23
    gram[2, 4] = gram[4, 2] = g24
    gram[3, 3] = g33
    gram[3, 4] = gram[4, 3] = g34
    gram[4, 4] = g44
    m = ys.shape[0]
    rhs = np.empty((5, m))
    for j in range(m):
        r0 = 0.0
        r1 = 0.0
        r2 = 0.0
        r3 = 0.0
        r4 = 0.0
        for k in range(u.shape[0]):
            y = ys[j, k]
            v1 = u[k]
            r0 += y
            r1 += v1 * y
            r2 += (v1 * v1) * y
            r3 += c[k] * y
            r4 += s[k] * y
        rhs[0, j] = r0
        rhs[1, j] = r1
        rhs[2, j] = r2
        rhs[3, j] = r3
        rhs[4, j] = r4
    return gram, rhs


@njit(cache=True, nogil=True)
def solve_small(g, r):
    """Batched ``numpy.linalg.solve(g, r)`` for many small systems (Gaussian elimination with
    partial pivoting, as LAPACK's ``dgesv``; equal to it up to rounding).

    Parameters
    ----------
    g : ndarray, shape (n, k, k)
        Matrices. [any]
    r : ndarray, shape (n, k, m)
        Right-hand sides. [any]

    Returns
    -------
    ndarray, shape (n, k, m)
        Solutions; NaN for a singular system.
    """
    n, k, _ = g.shape
    m = r.shape[2]
    out = np.empty((n, k, m))
    a = np.empty((k, k))
    y = np.empty((k, m))
    # plain scalar loops throughout (slicing and broadcasting cost seconds of compilation)
    for q in range(n):
        for i in range(k):
            for j in range(k):
                a[i, j] = g[q, i, j]
            for j in range(m):
                y[i, j] = r[q, i, j]
        singular = False
        for c in range(k):
            piv = c
            big = abs(a[c, c])
            for i in range(c + 1, k):
                if abs(a[i, c]) > big:
                    big = abs(a[i, c])
                    piv = i
            if big == 0.0:
                singular = True
                break
            if piv != c:
                for j in range(k):
                    tmp = a[c, j]
                    a[c, j] = a[piv, j]
                    a[piv, j] = tmp
                for j in range(m):
                    tmp = y[c, j]
                    y[c, j] = y[piv, j]
                    y[piv, j] = tmp
            for i in range(c + 1, k):
                f = a[i, c] / a[c, c]
                for j in range(c + 1, k):
                    a[i, j] -= f * a[c, j]
                for j in range(m):
                    y[i, j] -= f * y[c, j]
        for j in range(m):
            for i in range(k - 1, -1, -1):
                if singular:
                    out[q, i, j] = np.nan
                    continue
                acc = y[i, j]
                for t in range(i + 1, k):
                    acc -= a[i, t] * out[q, t, j]
                out[q, i, j] = acc / a[i, i]
    return out


@njit(cache=True, nogil=True)
def group_score_sums(groups, design, resid, n_groups):
    """Per-group sums of ``design[:, j] * resid`` and the group sizes.

    Parameters
    ----------
    groups : ndarray of int, shape (n,)
        Group of each row, ``0 .. n_groups-1``. [-]
    design : ndarray, shape (n, k)
        Regressors. [any]
    resid : ndarray, shape (n,)
        Residuals. [any]
    n_groups : int
        Number of groups. [-]

    Returns
    -------
    sums : ndarray, shape (n_groups, k)
        ``numpy.bincount(groups, design[:, j] * resid, minlength=n_groups)`` in column j.
    counts : ndarray of int, shape (n_groups,)
    """
    n, k = design.shape
    sums = np.zeros((n_groups, k))
    counts = np.zeros(n_groups, np.int64)
    for i in range(n):
        g = groups[i]
        r = resid[i]
        counts[g] += 1
        for j in range(k):
            sums[g, j] += design[i, j] * r
    return sums, counts


@njit(cache=True, nogil=True)
def column_std(a):
    """Population standard deviation of each column of a 2-D array, each column summed
    strictly in row order (as numpy reduces axis 0 of a C-ordered array, and as a running
    `numpy.cumsum` adds): ``a.std(axis=0)``, the same numbers.

    Parameters
    ----------
    a : ndarray, shape (n, k)
        Values. [any]

    Returns
    -------
    ndarray, shape (k,)
    """
    n, k = a.shape
    out = np.empty(k)
    for j in range(k):
        s = 0.0
        for i in range(n):
            s += a[i, j]
        mean = s / n
        acc = 0.0
        for i in range(n):
            d = a[i, j] - mean
            acc += d * d
        out[j] = np.sqrt(acc / n)
    return out
