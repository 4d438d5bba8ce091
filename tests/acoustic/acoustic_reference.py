"""Slow, obviously-correct references for the acoustic kernels (pure Python loops)."""
import math

import numpy as np


def sosfilt_py(sos, x):
    """Direct form II transposed cascade, one sample at a time."""
    y = [float(v) for v in x]
    for b0, b1, b2, _a0, a1, a2 in sos:
        z1 = z2 = 0.0
        for i, xi in enumerate(y):
            out = b0 * xi + z1
            z1 = b1 * xi - a1 * out + z2
            z2 = b2 * xi - a2 * out
            y[i] = out
    return np.array(y)


def zerophase_py(sos, x):
    return sosfilt_py(sos, sosfilt_py(sos, x)[::-1])[::-1]


def aic_py(x):
    """Maeda's AIC by explicit variances of both sides."""
    x = np.asarray(x, float)
    n = len(x)
    out = np.full(n, np.inf)
    for k in range(2, n - 1):
        v1, v2 = np.var(x[:k]), np.var(x[k:])
        out[k] = k * math.log(max(v1, 1e-300)) + (n - k) * math.log(max(v2, 1e-300))
    return out


def threshold_hits_py(x, thr, lo, hi, hdt, pdt, hlt, nsta=0, nlta=0, on=4.0, off=1.5):
    """The ASTM hit rules written out sample by sample (one record).

    Returns a list of (start, end, peak, counts, split, truncated).
    """
    hits = []
    state = None          # dict while inside a hit
    lock = lo
    split_next = 0

    def stalta(i):
        if nsta <= 0 or i < nlta:
            return None
        sta = sum(v * v for v in x[i + 1 - nsta:i + 1]) / nsta
        lta = sum(v * v for v in x[i + 1 - nlta:i + 1]) / nlta
        return sta, (sta / lta if lta > 0 else 0.0)

    i = lo
    while i < hi:
        v = x[i]
        a = abs(v)
        if state is None:
            ok = a >= thr and i >= lock
            if a >= thr and not ok:
                s = stalta(i)
                if s is not None and s[1] >= on and math.sqrt(2 * s[0]) >= 2 * thr:
                    ok, split_next = True, 1
            if ok:
                state = {"start": i, "last": i, "peak": i, "frozen": False, "armed": False,
                         "counts": 1 if (v >= thr and x[i - 1] < thr) else 0}
            i += 1
            continue
        s = stalta(i)
        if s is not None:
            if not state["armed"]:
                if s[1] < off:
                    state["armed"] = True
            elif s[1] >= on and math.sqrt(2 * s[0]) >= 2 * thr:
                hits.append((state["start"], state["last"], state["peak"], state["counts"],
                             split_next, 0))
                state, split_next, lock = None, 1, i
                continue
        if not state["frozen"]:
            if i - state["peak"] > pdt:
                state["frozen"] = True
            elif a > abs(x[state["peak"]]):
                state["peak"] = i
        if a >= thr:
            state["last"] = i
            if v >= thr and x[i - 1] < thr:
                state["counts"] += 1
        elif i - state["last"] > hdt:
            hits.append((state["start"], state["last"], state["peak"], state["counts"],
                         split_next, 0))
            lock = state["last"] + hdt + hlt
            state, split_next = None, 0
        i += 1
    if state is not None:
        hits.append((state["start"], state["last"], state["peak"], state["counts"],
                     split_next, 1))
    return hits
