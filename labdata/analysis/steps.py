"""Constant-WOB step detection in a drill-off log (change points).

A drill-off log holds one or more intervals at constant weight on bit,
separated by abrupt load changes, and usually an off-bottom part. The steps
are found by optimal partitioning of the load signal:

1. block medians (at most ``max_points`` blocks) and a 5-point running
   median remove load-cell spikes and reduce the work;
2. the noise level sigma is the larger of MAD(first differences)/(0.6745 sqrt 2)
   and 1.4826 MAD of the residual from a 21-block running median (which also
   sees an oscillating load); a slow drift or a few jumps inflate neither;
3. PELT (Killick et al. 2012) minimises the sum over segments of the residual
   sum of squares of a *straight line* plus a penalty per change point,
   beta = ``penalty`` sigma^2 ln n -- a line, not a constant, so a WOB that
   drifts within a step is not cut into pieces;
4. neighbouring segments whose levels at the shared boundary differ by less
   than ``min_jump_kN`` (default max(12 sigma/sqrt(n), 3 % of the level), n the
   blocks in the shorter segment: six standard errors of a line's end) are merged;
   segments shorter than ``min_duration_s`` are load transients and dropped;
   segments whose median WOB is below ``min_wob_kN`` are off bottom;
5. each step's fit window drops ``trim_fraction`` of its length at both ends
   (the load transient and the ROP lag after a step change, and the approach
   to the next change).

References
----------
Killick, R., Fearnhead, P., Eckley, I.A. (2012). Optimal detection of
changepoints with a linear computational cost. JASA 107(500), 1590-1598.
https://doi.org/10.1080/01621459.2012.737745
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.ndimage import median_filter

from ..errors import InputError

__all__ = ["detect_steps", "pelt_linear", "noise_sigma", "STEP_COLUMNS", "NoStepsError"]


class NoStepsError(InputError):
    """The log holds no constant-WOB step (a field log drilled at a varying load)."""

STEP_COLUMNS = ("step", "i_start", "i_end", "t_start_s", "t_end_s", "fit_start_s",
                "fit_end_s", "wob_level_kN", "wob_slope_kN_per_s")


def noise_sigma(x):
    """Robust white-noise level of a signal from its first differences.

    Parameters
    ----------
    x : array_like
        Signal. [any unit]

    Returns
    -------
    float
        sigma = MAD(diff x) / (0.6745 sqrt 2). [unit of x]
    """
    d = np.diff(np.asarray(x, dtype=float))
    d = d[np.isfinite(d)]
    if d.size == 0:
        return 0.0
    return float(np.median(np.abs(d - np.median(d))) / (0.6745 * np.sqrt(2.0)))


def _linear_cost_tables(x, y):
    cs = lambda v: np.concatenate([[0.0], np.cumsum(v)])  # noqa: E731
    return cs(np.ones_like(x)), cs(x), cs(y), cs(x * x), cs(x * y), cs(y * y)


def _rss(tables, s, t):
    """RSS of a line fitted to samples s..t-1 (s may be an array)."""
    n_, sx, sy, sxx, sxy, syy = (tb[t] - tb[s] for tb in tables)
    sxx_c = sxx - sx * sx / n_
    sxy_c = sxy - sx * sy / n_
    syy_c = syy - sy * sy / n_
    with np.errstate(invalid="ignore", divide="ignore"):
        rss = syy_c - np.where(sxx_c > 0, sxy_c * sxy_c / sxx_c, 0.0)
    return np.maximum(rss, 0.0)


def pelt_linear(x, y, beta, min_size=4):
    """Optimal partition of y(x) into straight-line segments (PELT).

    Parameters
    ----------
    x, y : numpy.ndarray
        Abscissa and signal (finite). [any unit]
    beta : float
        Penalty per change point. [unit of y squared]
    min_size : int
        Fewest samples in a segment.

    Returns
    -------
    list of int
        Segment end indices (exclusive), the last equal to ``len(y)``.
    """
    n = len(y)
    x = (x - x.mean()) / (x.std() or 1.0)
    y = y - y.mean()
    tables = _linear_cost_tables(x, y)
    f = np.full(n + 1, np.inf)
    f[0] = -beta
    last = np.zeros(n + 1, dtype=int)
    cands = np.array([0])
    for t in range(min_size, n + 1):
        new = t - min_size
        if new >= min_size:  # f[new] is final: it was computed at an earlier t
            cands = np.append(cands, new)
        part = f[cands] + _rss(tables, cands, t)
        j = int(np.argmin(part))
        f[t] = part[j] + beta
        last[t] = cands[j]
        # PELT pruning (the RSS cost satisfies the K = 0 condition)
        cands = cands[part <= f[t]]
    ends = []
    t = n
    while t > 0:
        ends.append(t)
        t = last[t]
    return ends[::-1]


def detect_steps(time_s, wob_kN, *, penalty=10.0, min_jump_kN=None, min_duration_s=None,
                 min_wob_kN=None, trim_fraction=0.15, max_points=2000):
    """Find the constant-WOB steps of a drill-off log.

    Parameters
    ----------
    time_s : array_like
        Sample times, increasing. [s]
    wob_kN : array_like
        Weight on bit (NaN allowed). [kN]
    penalty : float
        Change-point penalty in units of sigma^2 ln n. [-]
    min_jump_kN : float, optional
        Smallest load change that separates two steps; default
        max(12 sigma/sqrt(n), 3 % of the larger level), n the blocks of the
        shorter segment. [kN]
    min_duration_s : float, optional
        Shortest step; default 3 % of the record (at least 5 blocks). [s]
    min_wob_kN : float, optional
        Steps below this median WOB are off bottom; default 10 % of the
        highest step level. [kN]
    trim_fraction : float
        Fraction of each step dropped at both ends for the fits. [-]
    max_points : int
        Block medians used for the detection (work and spike robustness).

    Returns
    -------
    pandas.DataFrame
        One row per step with `STEP_COLUMNS`: sample range ``i_start:i_end``
        (positions in the input), segment and fit-window times [s], level
        and slope of the load line. [kN, kN/s]

    Raises
    ------
    InputError
        If the log has too few samples; `NoStepsError` (an InputError) if no step
        is found.
    """
    t = np.asarray(time_s, dtype=float)
    w = np.asarray(wob_kN, dtype=float)
    if t.shape != w.shape:
        raise InputError(f"time_s and wob_kN differ in length ({t.size} vs {w.size})")
    if not 0 <= trim_fraction < 0.5:
        raise InputError(f"trim_fraction: expected 0 <= value < 0.5, got {trim_fraction}")
    ok = np.flatnonzero(np.isfinite(t) & np.isfinite(w))
    if ok.size < 20:
        raise InputError(f"wob: {ok.size} valid samples, at least 20 needed to find steps")
    tv, wv = t[ok], w[ok]
    b = int(np.ceil(tv.size / max_points))
    nb = tv.size // b
    tb = tv[: nb * b].reshape(nb, b).mean(axis=1)
    wb = np.median(wv[: nb * b].reshape(nb, b), axis=1)
    wb = median_filter(wb, size=5, mode="nearest")
    # Oscillating load (bit bounce) is correlated noise that first differences
    # miss: take the larger of the difference-based and the running-median estimates.
    resid = wb - median_filter(wb, size=21, mode="nearest")
    sigma = max(noise_sigma(wb), 1.4826 * float(np.median(np.abs(resid))),
                1e-9 * max(1.0, np.abs(wb).max()))
    beta = penalty * sigma * sigma * np.log(nb)
    ends = pelt_linear(tb, wb, beta, min_size=4)
    starts = [0] + ends[:-1]
    segs = [_line(tb, wb, s, e) for s, e in zip(starts, ends)]

    # merge neighbours that join without a real load jump (drift, curvature)
    merged = [segs[0]]
    for seg in segs[1:]:
        prev = merged[-1]
        jump = abs(seg["at_start"] - prev["at_end"])
        level = max(abs(seg["level"]), abs(prev["level"]))
        # the ends of two fitted lines are uncertain by about 2 sigma/sqrt(n) each
        n_min = min(seg["e"] - seg["s"], prev["e"] - prev["s"])
        thr = min_jump_kN if min_jump_kN is not None else max(
            12.0 * sigma / np.sqrt(n_min), 0.03 * level)
        if jump < thr:
            merged[-1] = _line(tb, wb, prev["s"], seg["e"])
        else:
            merged.append(seg)

    merged = _absorb_transients(tb, wb, merged)
    total = tb[-1] - tb[0]
    dmin = min_duration_s if min_duration_s is not None else max(0.03 * total, 5 * b * np.median(
        np.diff(tv)))
    long_ = [s for s in merged if tb[s["e"] - 1] - tb[s["s"]] >= dmin]
    if not long_:
        raise NoStepsError("wob: no constant-WOB interval found (every segment is shorter than "
                         f"{dmin:.3g} s)")
    top = max(s["median"] for s in long_)
    wmin = min_wob_kN if min_wob_kN is not None else 0.1 * top
    steps = [s for s in long_ if s["median"] >= wmin]
    if not steps:
        raise NoStepsError(f"wob: no step above {wmin:.3g} kN (the bit never went on bottom)")
    rows = []
    for k, s in enumerate(steps, start=1):
        i0 = int(ok[s["s"] * b])
        i1 = int(ok[min(s["e"] * b, tv.size) - 1]) + 1
        ta, tb_ = float(t[i0]), float(t[i1 - 1])
        cut = trim_fraction * (tb_ - ta)
        rows.append({"step": k, "i_start": i0, "i_end": i1, "t_start_s": ta, "t_end_s": tb_,
                     "fit_start_s": ta + cut, "fit_end_s": tb_ - cut,
                     "wob_level_kN": s["median"], "wob_slope_kN_per_s": s["slope"]})
    return pd.DataFrame(rows, columns=list(STEP_COLUMNS))


def _absorb_transients(x, y, segs):
    """Merge load transients (short segments) into the step they settle to.

    A segment shorter than 35 % of its longer neighbour whose level is much
    closer to one neighbour than to the other (less than half their level
    difference; 10 % of the level for a segment at either end of the log) is
    the overshoot of a load change: it joins that neighbour.
    """
    segs = list(segs)
    dur = lambda g: x[g["e"] - 1] - x[g["s"]]  # noqa: E731
    changed = True
    while changed and len(segs) > 1:
        changed = False
        order = sorted(range(len(segs)), key=lambda i: dur(segs[i]))
        for i in order:
            g = segs[i]
            nb = [j for j in (i - 1, i + 1) if 0 <= j < len(segs)]
            if dur(g) >= 0.35 * max(dur(segs[j]) for j in nb):
                continue
            dist = {j: abs(g["median"] - segs[j]["median"]) for j in nb}
            j = min(dist, key=dist.get)
            if len(nb) == 2:
                ok = dist[j] < 0.5 * abs(segs[nb[0]]["median"] - segs[nb[1]]["median"])
            else:
                ok = dist[j] < 0.1 * abs(segs[j]["median"])
            if ok:
                a, b = sorted((i, j))
                segs[a:b + 1] = [_line(x, y, segs[a]["s"], segs[b]["e"])]
                changed = True
                break
    return segs


def _line(x, y, s, e):
    xs, ys = x[s:e], y[s:e]
    if xs.size >= 2 and np.ptp(xs) > 0:
        slope, icpt = np.polyfit(xs - xs[0], ys, 1)
    else:
        slope, icpt = 0.0, float(ys.mean())
    return {"s": s, "e": e, "slope": float(slope), "level": float(ys.mean()),
            "median": float(np.median(ys)), "at_start": float(icpt),
            "at_end": float(icpt + slope * (xs[-1] - xs[0]))}
