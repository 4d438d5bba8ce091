"""Ductile and brittle regimes of a fixed-depth scratch: the transition depth.

In a scratch test the cutting force per unit width grows with the depth of cut
d in two regimes (Richard et al. 2012, Rock Mech Rock Eng 45:3,
doi:10.1007/s00603-012-0251-1; Huang & Detournay 2008, Int J Geomech 8:1):

- ductile, shallow: ``Fs / w = eps d``, the intrinsic specific energy eps close
  to the rock's UCS;
- brittle, deep: ``Fs / w = beta sqrt(d)``, beta proportional to the fracture
  toughness K_Ic, so the specific energy ``Fs / (w d)`` falls as ``d^(-1/2)``.

The two asymptotes cross at the transition depth ``d* = (beta / eps)^2``, of
the order of the ductile length ``(K_Ic / UCS)^2``. `scratch_regimes` fits the
model ``Fs / (w d) = eps min(1, sqrt(d* / d))`` to measured cuts by least
squares in log space (every cut weighs by its relative error, so the deep cuts
do not dominate): for a trial d* the best eps is closed-form, and d* is found
by a grid over the depth range refined by a bounded scalar search. When the
best d* lies beyond the deepest cut the data show no brittle branch
(``transition_resolved`` False, d* only a lower bound); when it lies at or
below the shallowest cut they show no ductile plateau.

The two-regime model always fits at least as well as either branch alone, so a
d* inside the range is not yet evidence of a transition: scatter about a
plateau, or about a pure sqrt(d) branch, puts one there too. The fit is
therefore tested against each one-parameter model (the plateau, ``ln eps``
constant; the brittle branch, ``ln eps + ln(d)/2`` constant) by an F test on
the log residuals, ``F = (SSE_1 - SSE) / (SSE / (n - 2))`` on (1, n - 2)
degrees of freedom; the larger p-value is reported. The transition counts as
resolved when d* lies inside the cut range with at least two distinct depths on
each side and both one-branch models are rejected at `alpha`. The p-value is
nominal: d* is not identified under either null, so the test's real level is
checked in the tests (about 2 % of pure plateaus at the nominal 5 %), not
assumed.

Where the data show one branch only, the least-squares d* is not identified
(moving it beyond the cuts changes nothing); it is then put at the end of the
cut range, which keeps the fitted curve: beyond the deepest cut (all on the
plateau) d* is a lower bound, and at the shallowest cut (all brittle) it is an
upper bound and eps only the lower bound ``beta / sqrt(d_min)``.

A pairs bootstrap over the cuts (``n_boot``, seeded) gives a percentile
interval of d* over the resamples that resolve a transition by the same
conditions; the others (including those with fewer than 3 distinct depths)
are counted as unresolved and reported as a fraction, not dropped silently.
The interval is conditional on resolving and means little when that fraction
is large.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.optimize import minimize_scalar

from ..errors import DemError

__all__ = ["ScratchRegimes", "scratch_regimes"]


@dataclass(frozen=True)
class ScratchRegimes:
    """The two-regime fit of a depth series of scratch cuts.

    Attributes
    ----------
    intrinsic_energy_Pa : float
        eps, the specific energy of the ductile plateau; with no plateau in the
        data only a lower bound (see the module notes). [Pa]
    transition_depth_m : float
        d*, where the ductile and brittle asymptotes cross; with one branch only,
        the end of the cut range (a bound; see the module notes). [m]
    brittle_coefficient_Pa_m05 : float
        beta = eps sqrt(d*), the brittle branch ``Fs / w = beta sqrt(d)``. [Pa m^0.5]
    transition_resolved : bool
        d* lies inside the cut range with at least two distinct depths on each
        side, and both one-branch models are rejected (`one_branch_p_value` < alpha).
    one_branch_p_value : float
        The larger of the F-test p-values of the plateau alone and of the brittle
        branch alone against the two-regime fit (nominal). [-]
    n_ductile : int
        Cuts at depths <= d* (on the plateau). [-]
    rms_log_residual : float
        Root-mean-square residual of ln(Fs / (w d)) about the fit. [-]
    depth_ci_m : tuple of float
        Bootstrap percentile interval of d* over the resamples that resolve a
        transition; (NaN, NaN) without a bootstrap or when none does. [m]
    unresolved_fraction : float
        Share of the bootstrap resamples that do not resolve a transition; NaN
        without a bootstrap. [-]
    """

    intrinsic_energy_Pa: float
    transition_depth_m: float
    brittle_coefficient_Pa_m05: float
    transition_resolved: bool
    one_branch_p_value: float
    n_ductile: int
    rms_log_residual: float
    depth_ci_m: tuple = (float("nan"), float("nan"))
    unresolved_fraction: float = float("nan")


def _check(depth_m, fs_N_m):
    d = np.asarray(depth_m, float)
    f = np.asarray(fs_N_m, float)
    if d.ndim != 1 or d.shape != f.shape:
        raise DemError(f"scratch_regimes: depth and force must be 1-D of equal length, "
                       f"got shapes {d.shape} and {f.shape}")
    bad = ~(np.isfinite(d) & np.isfinite(f))
    if bad.any():
        raise DemError(f"scratch_regimes: cut {int(np.argmax(bad))} has a non-finite depth "
                       f"or force")
    if np.any(d <= 0):
        raise DemError(f"scratch_regimes: cut {int(np.argmax(d <= 0))} has depth "
                       f"{d[d <= 0][0]:g} m; depths must be > 0")
    if np.any(f <= 0):
        raise DemError(f"scratch_regimes: cut {int(np.argmax(f <= 0))} has force "
                       f"{f[f <= 0][0]:g} N/m; the log-space fit needs Fs > 0 (a cut "
                       f"that never touched the rock has no specific energy)")
    if np.unique(d).size < 3:
        raise DemError(f"scratch_regimes: {np.unique(d).size} distinct depths; at least 3 "
                       f"are needed to tell a plateau from a brittle branch")
    return d, f


def _fit(logd, loge, lo, hi):
    """Best (ln d*, ln eps, sse) over ln d* in [lo, hi]."""
    def sse_at(t):
        h = np.minimum(0.0, 0.5 * (t - logd))
        c = float(np.mean(loge - h))
        return float(np.sum((loge - c - h) ** 2)), c

    grid = np.linspace(lo, hi, 241)
    vals = np.array([sse_at(t)[0] for t in grid])
    k = int(np.argmin(vals))
    # refine between the grid neighbours of the best node (always two distinct nodes)
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    r = minimize_scalar(lambda t: sse_at(t)[0], bounds=(a, b), method="bounded",
                        options={"xatol": 1e-9})
    t = float(r.x) if r.fun <= vals[k] else float(grid[k])
    sse, c = sse_at(t)
    return t, c, sse


def _f_p(sse1, sse, n):
    """p-value of a one-parameter model (sse1) against the two-regime fit (sse)."""
    if sse <= 0.0:
        return 0.0 if sse1 > 0.0 else 1.0
    return float(stats.f.sf(max((sse1 - sse) / (sse / (n - 2)), 0.0), 1, n - 2))


def _assess(logd, loge, t, sse, alpha):
    """(resolved, larger one-branch p) of a fit with ln d* = t."""
    n = loge.size
    plateau = loge
    brittle = loge + 0.5 * logd
    p = max(_f_p(float(np.sum((m - m.mean()) ** 2)), sse, n) for m in (plateau, brittle))
    below = np.unique(logd[logd <= t]).size
    above = np.unique(logd[logd > t]).size
    return bool(below >= 2 and above >= 2 and p < alpha), p


def _clamp(logd, t, c):
    """Put an unidentified d* at the end of the cut range, keeping the curve."""
    if t > logd.max():
        return float(logd.max()), c                 # all on the plateau: eps unchanged
    if t < logd.min():
        # all brittle: beta = eps sqrt(d*) unchanged
        return float(logd.min()), c + 0.5 * (t - logd.min())
    return t, c


def scratch_regimes(depth_m, fs_N_m, n_boot=0, seed=0, ci=0.9, alpha=0.05):
    """Fit the ductile plateau and the brittle branch of scratch cuts; d*.

    Parameters
    ----------
    depth_m : array_like
        Depth of cut of each cut (repeated depths, e.g. several run seeds, are
        fine). [m]
    fs_N_m : array_like
        Mean horizontal cutting force per unit width of each cut, > 0. [N/m]
    n_boot : int
        Pairs-bootstrap resamples of the cuts for the interval of d* (0: none). [-]
    seed : int
        Seed of the bootstrap's generator. [-]
    ci : float
        Coverage of the percentile interval, in (0, 1). [-]
    alpha : float
        Level of the F tests of each branch alone, in (0, 1). [-]

    Returns
    -------
    ScratchRegimes

    Raises
    ------
    DemError
        Arrays of unequal length, non-finite values, a depth or force <= 0,
        fewer than 3 distinct depths, `ci` or `alpha` outside (0, 1), or `n_boot`
        not an integer >= 0.
    """
    d, f = _check(depth_m, fs_N_m)
    for name, v in (("ci", ci), ("alpha", alpha)):
        if not 0 < v < 1:
            raise DemError(f"scratch_regimes: {name} {v:g} must lie in (0, 1)")
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 0:
        raise DemError(f"scratch_regimes: n_boot {n_boot!r} must be an integer >= 0")
    logd = np.log(d)
    loge = np.log(f / d)
    # d* searched from a quarter of the shallowest to four times the deepest cut:
    # beyond either end the model is a pure plateau or a pure sqrt(d) branch and
    # the sse no longer changes
    lo, hi = logd.min() - np.log(4.0), logd.max() + np.log(4.0)
    t, c, sse = _fit(logd, loge, lo, hi)
    t, c = _clamp(logd, t, c)
    resolved, p = _assess(logd, loge, t, sse, alpha)
    ci_m = (float("nan"), float("nan"))
    unresolved = float("nan")
    if n_boot:
        rng = np.random.default_rng(seed)
        ts = []
        for _ in range(int(n_boot)):
            idx = rng.integers(0, d.size, d.size)
            if np.unique(d[idx]).size < 3:
                ts.append(np.nan)
                continue
            tb, cb, sb = _fit(logd[idx], loge[idx], lo, hi)
            tb, _ = _clamp(logd[idx], tb, cb)
            ts.append(tb if _assess(logd[idx], loge[idx], tb, sb, alpha)[0] else np.nan)
        ts = np.array(ts)
        ok = ts[np.isfinite(ts)]
        unresolved = float(1 - ok.size / ts.size)
        if ok.size:
            q = np.exp(np.quantile(ok, [(1 - ci) / 2, (1 + ci) / 2]))
            ci_m = (float(q[0]), float(q[1]))
    # a d* put at an end of the range is that cut's depth exactly (exp(log(d)) is not
    # always d), so "d* <= the shallowest cut" holds for the caller's own depths
    if t == logd.min():
        dstar = float(d.min())
    elif t == logd.max():
        dstar = float(d.max())
    else:
        dstar = float(np.exp(t))
    eps = float(np.exp(c))
    return ScratchRegimes(intrinsic_energy_Pa=eps, transition_depth_m=dstar,
                          brittle_coefficient_Pa_m05=eps * np.sqrt(dstar),
                          transition_resolved=resolved, one_branch_p_value=p,
                          n_ductile=int(np.sum(d <= dstar * (1 + 1e-12))),
                          rms_log_residual=float(np.sqrt(sse / d.size)),
                          depth_ci_m=ci_m, unresolved_fraction=unresolved)
