"""Four estimators of stiffness K and damping C, per cycle and per record, with 95 % intervals.

All take a `damper.conditioning.Conditioned` record (whole steady-state cycles, both channels
filtered alike) and return an `Estimate`:

``slope``
    The thesis's method: K = least-squares slope of force on displacement; the damper force
    ``F - K x`` is then regressed on velocity for C.
``energy``
    The energy ellipse: the loop area ``W_d = oint F dx`` per cycle gives the equivalent
    viscous damping ``C_eq = W_d / (pi w X^2)``; K is the secant through the loop's turning
    points (Hann-weighted mean force over +-45 deg around the displacement extremes, where the
    velocity, and so the damping force, averages out).
``harmonic``
    The complex stiffness of ISO 4664-1 / ASTM D5992: least-squares fit of force and displacement
    at the drive frequency, ``K* = F1/X1 = K' + i K''``, ``C = K''/w``, loss factor
    ``tan(delta) = K''/K'``.
``joint_ls``
    One regression ``F = F0 + K x + C xdot (+ optional terms)`` over all kept cycles with
    statsmodels OLS; cluster-robust covariance by cycle (or HAC) and t intervals with
    (cycles - 1) degrees of freedom, because the residuals of filtered signals are strongly
    correlated within a cycle.

Intervals of the three per-cycle methods are cycle-level: the record value is the mean over
cycles and the 95 % interval ``mean +- t(0.975, n-1) s / sqrt(n)``; correlated residuals within
a cycle do not make it over-confident. They describe random error only; a systematic error
(skew, fixture mass left uncorrected, a nonlinearity) is not inside them -- see the
diagnostics.

References
----------
ISO 4664-1:2022. Rubber, vulcanized or thermoplastic -- Determination of dynamic properties --
Part 1: General guidance.
ASTM D5992-96(2018). Standard Guide for Dynamic Testing of Vulcanized Rubber and
Rubber-Like Materials Using Vibratory Methods.
Cameron, A. C., Gelbach, J. B. and Miller, D. L. (2008). Bootstrap-based improvements for
inference with clustered errors. Rev. Econ. Stat. 90(3), 414-427.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import pandas as pd
from scipy import stats

from .conditioning import Conditioned
from .lsq import batched_lstsq
from .numba_kernels import label_sums, solve_small
from .ols import cluster_ols

__all__ = ["Estimate", "slope_method", "energy_ellipse", "harmonic_method",
           "joint_least_squares", "estimate_all", "cycle_interval", "METHODS", "CONFIDENCE"]

CONFIDENCE = 0.95
METHODS = ("slope", "energy", "harmonic", "joint_ls")
_KN_S_TO_N_S = 1e3  # kN s/mm -> N s/mm


@dataclass
class Estimate:
    """Stiffness and damping of one record by one method.

    Attributes
    ----------
    method : str
        ``slope``, ``energy``, ``harmonic`` or ``joint_ls``.
    stiffness_kN_mm, damping_Ns_mm : float
        Record values. [kN/mm], [N s/mm]
    stiffness_ci_kN_mm, damping_ci_Ns_mm : tuple of float
        95 % confidence intervals. [kN/mm], [N s/mm]
    per_cycle : pandas.DataFrame
        ``cycle, stiffness_kN_mm, damping_Ns_mm`` (+ method extras); built on first access
        (`cycle_values` reads one column without building it).
    interval : str
        How the intervals were made.
    extras : dict
        Method-specific values (e.g. ``loss_factor`` and its interval for ``harmonic``).
    results : object
        statsmodels results (``joint_ls`` only); built on first access, from the same fit.
    """

    method: str
    stiffness_kN_mm: float
    stiffness_ci_kN_mm: tuple
    damping_Ns_mm: float
    damping_ci_Ns_mm: tuple
    per_cycle: pd.DataFrame
    interval: str
    extras: dict = field(default_factory=dict)
    results: object = None

    @property
    def stiffness_se_kN_mm(self) -> float:
        """Standard error implied by the interval. [kN/mm]"""
        return _se_from_ci(self.stiffness_ci_kN_mm, self.extras.get("df", np.inf))

    @property
    def damping_se_Ns_mm(self) -> float:
        """Standard error implied by the interval. [N s/mm]"""
        return _se_from_ci(self.damping_ci_Ns_mm, self.extras.get("df", np.inf))

    def to_dict(self) -> dict:
        out = {"method": self.method, "stiffness_kN_mm": self.stiffness_kN_mm,
               "stiffness_ci_low_kN_mm": self.stiffness_ci_kN_mm[0],
               "stiffness_ci_high_kN_mm": self.stiffness_ci_kN_mm[1],
               "damping_Ns_mm": self.damping_Ns_mm,
               "damping_ci_low_Ns_mm": self.damping_ci_Ns_mm[0],
               "damping_ci_high_Ns_mm": self.damping_ci_Ns_mm[1],
               "interval": self.interval}
        out.update({k: v for k, v in self.extras.items() if np.isscalar(v) or v is None})
        return out

    def cycle_values(self, column) -> np.ndarray:
        """One per-cycle column as an array, without building the ``per_cycle`` table."""
        cols = self.__dict__.get("_per_cycle_columns")
        if cols is not None:
            return np.asarray(cols[column])
        return self.per_cycle[column].to_numpy()


# The per-cycle table and the statsmodels results are built on first access: most callers
# (batch analysis, the CLI's record rows) read neither, and building them costs more than
# the estimators themselves. Either may be given as a ready object or as a `_Lazy` recipe.
class _Lazy:
    """``source.<attribute>``, read when first needed (picklable: no closures)."""

    __slots__ = ("source", "attribute")

    def __init__(self, source, attribute):
        self.source, self.attribute = source, attribute

    def make(self):
        return getattr(self.source, self.attribute)


def _lazy_property(name, doc):
    key = "_" + name

    def get(self):
        v = self.__dict__.get(key)
        if isinstance(v, _Lazy):
            v = v.make()
            self.__dict__[key] = v
        return v

    def put(self, value):
        self.__dict__[key] = value
        if name == "per_cycle":
            self.__dict__["_per_cycle_columns"] = (value.columns_dict
                                                   if isinstance(value, _FrameRecipe) else None)

    return property(get, put, doc=doc)


class _FrameRecipe(_Lazy):
    """A per-cycle table kept as columns until someone needs the DataFrame."""

    __slots__ = ("columns_dict",)

    def __init__(self, columns):
        self.columns_dict = columns

    def make(self):
        return pd.DataFrame(self.columns_dict)


Estimate.per_cycle = _lazy_property("per_cycle", "Per-cycle table (pandas.DataFrame).")
Estimate.results = _lazy_property("results", "statsmodels results (``joint_ls`` only).")


@lru_cache(maxsize=512)
def _t_quantile(p, df):
    # scipy's ppf costs ~0.1 ms a call; records repeat the same few degrees of freedom
    return float(stats.t.ppf(p, df)) if np.isfinite(df) else float(stats.norm.ppf(p))


def _se_from_ci(ci, df):
    return (ci[1] - ci[0]) / (2 * _t_quantile(0.5 + CONFIDENCE / 2, df))


def cycle_interval(values, confidence=CONFIDENCE):
    """Mean of per-cycle values and its t interval.

    Parameters
    ----------
    values : array
        One estimate per cycle. [any]
    confidence : float
        Coverage of the interval. [-]

    Returns
    -------
    mean : float
    ci : tuple of float
    df : int
        Degrees of freedom (cycles - 1).

    Notes
    -----
    ``mean +- t(1/2 + confidence/2, n - 1) s / sqrt(n)``.
    """
    v = np.asarray(values, float)
    n = len(v)
    m = float(v.mean())
    if n < 2:
        return m, (np.nan, np.nan), 0
    half = _t_quantile(0.5 + confidence / 2, n - 1) * v.std(ddof=1) / np.sqrt(n)
    return m, (m - half, m + half), n - 1


_MOMENT_KEYS = (("x", None), ("f", None), ("v", None), ("x", "x"), ("f", "x"), ("v", "v"),
                ("f", "v"), ("v", "x"))
_CHANNEL_ROW = {"x": 0, "f": 1, "v": 2}
_MOMENT_PAIRS = np.array([(_CHANNEL_ROW[a], -1 if b is None else _CHANNEL_ROW[b])
                          for a, b in _MOMENT_KEYS] + [(-1, -1)], dtype=np.int64)


class _Cycles:
    """Per-cycle sums over the kept cycles of a conditioned record."""

    def __init__(self, cond: Conditioned):
        self.cond = cond
        self.idx, self.labels = cond.cycle_index()
        self.n = cond.n_cycles
        self.x = cond.displacement_mm[self.idx]
        self.f = cond.force_kN[self.idx]
        self.v = cond.velocity_mm_s[self.idx]
        self.theta = cond.theta[self.idx]
        self.cos = cond.cos_theta[self.idx]
        self.sin = cond.sin_theta[self.idx]
        # the sums the slope, energy and joint estimators share, all in one pass (the same
        # numbers as one np.bincount per product, see damper.numba_kernels.label_sums)
        sums = label_sums(self.labels, np.stack([self.x, self.f, self.v]), _MOMENT_PAIRS,
                          self.n)
        self.count = sums[:, -1]
        self._moments = {key: sums[:, j] for j, key in enumerate(_MOMENT_KEYS)}

    def moment(self, a, b=None):
        """Per-cycle sum of channel ``a`` (``"x"``, ``"f"`` or ``"v"``), or of ``a * b``.

        Several estimators need the same sums; each is formed once (``a * b`` and ``b * a``
        are the same floating-point numbers, so the order of the names does not matter).
        """
        key = (a, b) if b is None or a <= b else (b, a)
        out = self._moments.get(key)
        if out is None:
            va = getattr(self, a)
            out = self.sum(va if b is None else va * getattr(self, b))
            self._moments[key] = out
        return out

    def sum(self, values):
        return np.bincount(self.labels, values, minlength=self.n)

    def mean(self, values):
        return self.sum(values) / self.count

    def frame(self, **columns):
        cols = {"cycle": np.arange(self.n), "t_start_s": self.cond.time_s[self.cond.cycles[:, 0]]}
        cols.update(columns)
        return _FrameRecipe(cols)


def _per_cycle_estimate(method, cyc, k, c, interval_note, extras=None, **more):
    kk, kci, df = cycle_interval(k)
    cc, cci, _ = cycle_interval(c)
    ex = {"df": df, "cycles": cyc.n}
    ex.update(extras or {})
    return Estimate(method, kk, kci, cc, cci,
                    cyc.frame(stiffness_kN_mm=k, damping_Ns_mm=c, **more),
                    interval_note, ex)


_CYCLE_NOTE = "cycle-level t interval (mean over whole cycles, n-1 df)"


def slope_method(cond: Conditioned, _cyc=None) -> Estimate:
    """Thesis slope method: K from F on x, then C from (F - K x) on xdot, per cycle.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.

    Returns
    -------
    Estimate

    Notes
    -----
    ``K = S_xF / S_xx``, ``C = (S_vF - K S_vx) / S_vv`` with centred sums over one cycle.
    """
    cyc = _cycles(cond, _cyc)
    xm, fm, vm = (cyc.moment(a) / cyc.count for a in "xfv")
    sxx = cyc.moment("x", "x") - cyc.count * xm * xm
    sxf = cyc.moment("x", "f") - cyc.count * xm * fm
    svv = cyc.moment("v", "v") - cyc.count * vm * vm
    svf = cyc.moment("v", "f") - cyc.count * vm * fm
    svx = cyc.moment("v", "x") - cyc.count * vm * xm
    k = sxf / sxx
    c = (svf - k * svx) / svv * _KN_S_TO_N_S
    return _per_cycle_estimate("slope", cyc, k, c, _CYCLE_NOTE)


def energy_ellipse(cond: Conditioned, half_window_deg=45.0, _cyc=None) -> Estimate:
    """Energy-ellipse method: loop area per cycle and turning-point secant stiffness.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    half_window_deg : float
        Half width of the (Hann) windows around the displacement extremes. [deg]

    Returns
    -------
    Estimate
        ``per_cycle`` adds ``energy_J`` (loop area W_d) and ``amplitude_mm``.

    Notes
    -----
    ``W_d = oint (F - K_c x) dx`` (trapezoidal, kN mm = J; ``K_c`` the cycle's least-squares
    slope, whose elastic term encloses no area on a closed loop), divided by the trapezoid's
    gain ``sin(w dt)/(w dt)`` at the drive frequency; ``C_eq = W_d / (pi w X^2)`` with X the
    cycle's first-harmonic displacement amplitude;
    ``K = (<F>_max - <F>_min) / (<x>_max - <x>_min)`` with Hann-weighted means over
    +-``half_window_deg`` around the displacement extremes.
    """
    cyc = _cycles(cond, _cyc)
    xfull, ffull = cond.displacement_mm, cond.force_kN
    i = cyc.idx
    # The elastic part K x encloses no area on a closed loop, but a loop from maximum to
    # maximum does not close exactly (noise): removing a per-cycle K x first takes that
    # open-loop term, the dominant error, out without changing the area of a closed loop.
    xm, fm = cyc.moment("x") / cyc.count, cyc.moment("f") / cyc.count
    k_fit = (cyc.moment("x", "f") - cyc.count * xm * fm) / \
        (cyc.moment("x", "x") - cyc.count * xm * xm)
    kk = k_fit[cyc.labels]
    g0 = ffull[i] - kk * xfull[i]
    g1 = ffull[i + 1] - kk * xfull[i + 1]
    terms = 0.5 * (g0 + g1) * (xfull[i + 1] - xfull[i])
    psi = np.mod(cyc.theta - cond.phase_rad + np.pi, 2 * np.pi) - np.pi  # 0 at x maxima
    win = np.deg2rad(half_window_deg)
    # Hann weights: a hard window edge catches an unequal number of samples on the two sides
    # of a turning point, and the velocity there (C w X sin(W) per sample) leaks into K
    w_top = _hann_window(psi, win)
    w_bot = _hann_window(np.abs(psi) - np.pi, win)
    # the seven per-cycle sums in one pass (each the number cyc.sum(a * b) gives)
    sums = label_sums(cyc.labels, np.stack([terms, w_top, w_bot, cyc.f, cyc.x]),
                      _ENERGY_PAIRS, cyc.n)
    loop, stop, sbot, sftop, sfbot, sxtop, sxbot = sums.T
    # trapezoid of sampled sinusoids: W_trap = W sin(w dt)/(w dt) exactly (midpoint average
    # times forward difference), divided out
    wdt = cond.omega / cond.sample_rate_hz
    w_d = loop * (wdt / np.sin(wdt))              # kN mm = J
    amp = cond.cycle_amplitude_mm
    c = w_d / (np.pi * cond.omega * amp**2) * _KN_S_TO_N_S
    ftop, fbot = sftop / stop, sfbot / sbot
    xtop, xbot = sxtop / stop, sxbot / sbot
    k = (ftop - fbot) / (xtop - xbot)
    return _per_cycle_estimate("energy", cyc, k, c, _CYCLE_NOTE,
                               energy_J=w_d, amplitude_mm=amp)


# rows of the stack [terms, w_top, w_bot, f, x]: loop area, window weights, weighted f and x
_ENERGY_PAIRS = np.array([(0, -1), (1, -1), (2, -1), (1, 3), (2, 3), (1, 4), (2, 4)],
                         dtype=np.int64)


def _hann_window(p, win):
    """``cos(pi p / (2 win))^2`` where ``|p| < win``, else 0 (the cosine evaluated only where
    it is kept: a quarter of the samples at the default window)."""
    inside = np.abs(p) < win
    w = np.zeros_like(p)
    w[inside] = np.cos(0.5 * np.pi * p[inside] / win) ** 2
    return w


def harmonic_method(cond: Conditioned, _cyc=None) -> Estimate:
    """Complex stiffness at the drive frequency (ISO 4664-1 / ASTM D5992), per cycle.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.

    Returns
    -------
    Estimate
        ``extras``: ``storage_stiffness_kN_mm`` (K'), ``loss_stiffness_kN_mm`` (K''),
        ``loss_factor`` (tan delta) with intervals, ``phase_deg``.

    Notes
    -----
    Per cycle ``x ~ a_x cos(wt) + b_x sin(wt) + c_x``, same for F; phasors
    ``X1 = a_x - i b_x``, ``F1 = a_F - i b_F``; ``K* = F1 / X1``; ``K' = Re K*``,
    ``K'' = Im K*``, ``C = K''/w``, ``tan(delta) = K''/K'``.
    """
    cyc = _cycles(cond, _cyc)
    # `condition` already solved this very system (same regressors, same samples) for the
    # static force; reuse it when it is still attached to these arrays
    fit = cond.cycle_fit()
    if fit is None:
        cols = (1.0, cyc.cos, cyc.sin)
        fit = batched_lstsq(cols, (cyc.x, cyc.f), cyc.labels, cyc.n)
    cx, cf = fit
    x1 = cx[:, 1] - 1j * cx[:, 2]
    f1 = cf[:, 1] - 1j * cf[:, 2]
    kstar = f1 / x1
    k1, k2 = kstar.real, kstar.imag
    c = k2 / cond.omega * _KN_S_TO_N_S
    tan_d = k2 / k1
    est = _per_cycle_estimate("harmonic", cyc, k1, c, _CYCLE_NOTE,
                              loss_stiffness_kN_mm=k2, loss_factor=tan_d,
                              amplitude_mm=np.abs(x1), force_amplitude_kN=np.abs(f1))
    lf, lf_ci, _ = cycle_interval(tan_d)
    k2m, k2ci, _ = cycle_interval(k2)
    est.extras.update({"storage_stiffness_kN_mm": est.stiffness_kN_mm,
                       "loss_stiffness_kN_mm": k2m, "loss_stiffness_ci_low_kN_mm": k2ci[0],
                       "loss_stiffness_ci_high_kN_mm": k2ci[1], "loss_factor": lf,
                       "loss_factor_ci_low": lf_ci[0], "loss_factor_ci_high": lf_ci[1],
                       "phase_deg": float(np.degrees(np.arctan(lf)))})
    return est


_EXTRA_TERMS = {
    "x2": ("x^2 (asymmetric stiffness)", lambda x, v: x**2),
    "x3": ("x^3 (cubic stiffness)", lambda x, v: x**3),
    "xabs": ("x|x| (quadratic stiffness)", lambda x, v: x * np.abs(x)),
    "sign_v": ("sign(xdot) (Coulomb friction)", lambda x, v: np.sign(v)),
    "v_abs_v": ("xdot|xdot| (quadratic damping)", lambda x, v: v * np.abs(v)),
    "acc": ("xddot (mass)", None),
}


def joint_least_squares(cond: Conditioned, extra_terms=(), cov_type="cluster", hac_lags=None,
                        _cyc=None) -> Estimate:
    """Joint fit ``F = F0 + K x + C xdot (+ extra terms)`` with statsmodels OLS.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    extra_terms : sequence of str
        Further regressors: ``x2``, ``x3``, ``xabs``, ``sign_v``, ``v_abs_v``, ``acc``.
    cov_type : str
        ``"cluster"`` (by cycle; default) or ``"HAC"`` (Newey-West).
    hac_lags : int, optional
        HAC lags; default two cycles of samples. [samples]

    Returns
    -------
    Estimate
        ``results`` is the statsmodels results object (``summary()`` renders a table);
        ``per_cycle`` holds the same fit made cycle by cycle.
    """
    cyc = _cycles(cond, _cyc)
    names = ["F0_kN", "K_kN_mm", "C_kNs_mm"]
    cols = [np.ones_like(cyc.x), cyc.x, cyc.v]
    for term in extra_terms:
        if term not in _EXTRA_TERMS:
            from labdata.errors import InputError
            raise InputError(f"extra_terms: unknown term {term!r}; one of "
                             f"{', '.join(_EXTRA_TERMS)}")
    nonlin = [t for t in extra_terms if t != "acc"]
    if nonlin:
        # built at full rate and filtered like the force, so their coefficients are unbiased
        filt = cond.filtered_regressors([_EXTRA_TERMS[t][1] for t in nonlin])[cyc.idx]
    for term in extra_terms:
        names.append(term)
        cols.append(cond.acceleration_mm_s2[cyc.idx] if term == "acc"
                    else filt[:, nonlin.index(term)])
    design = np.column_stack(cols)
    if cov_type == "cluster":
        # numpy path (same numbers as statsmodels, see damper.ols); the statsmodels results
        # object is built only when `Estimate.results` is read
        res = cluster_ols(cyc.f, design, cyc.labels)
        sm_results = _Lazy(res, "statsmodels")
        note = "cluster-robust (by cycle) t interval, cycles-1 df"
    elif cov_type.upper() == "HAC":
        import statsmodels.api as sm
        lags = hac_lags or int(2 * cond.sample_rate_hz / cond.frequency_hz)
        res = sm.OLS(cyc.f, design).fit(method="qr", cov_type="HAC", cov_kwds={"maxlags": lags},
                                        use_t=True)
        sm_results = res
        note = f"HAC (Newey-West, {lags} lags) t interval"
    else:
        from labdata.errors import InputError
        raise InputError(f"cov_type: expected 'cluster' or 'HAC', got {cov_type!r}")
    ci = np.asarray(res.conf_int(alpha=1 - CONFIDENCE))
    per = _per_cycle_joint(cyc)
    extras = {"df": float(res.df_resid_inference if getattr(res, "df_resid_inference", None)
                          else res.df_resid),
              "cycles": cyc.n, "r_squared": float(res.rsquared),
              "residual_rms_kN": float(np.sqrt(res.mse_resid)),
              "terms": names}
    for j, term in enumerate(names[3:], start=3):
        extras[f"{term}_coef"] = float(res.params[j])
        extras[f"{term}_p_value"] = float(res.pvalues[j])
    return Estimate("joint_ls", float(res.params[1]), (float(ci[1, 0]), float(ci[1, 1])),
                    float(res.params[2] * _KN_S_TO_N_S),
                    (float(ci[2, 0] * _KN_S_TO_N_S), float(ci[2, 1] * _KN_S_TO_N_S)),
                    cyc.frame(stiffness_kN_mm=per[:, 1], damping_Ns_mm=per[:, 2] * _KN_S_TO_N_S),
                    note, extras, sm_results)


def _per_cycle_joint(cyc):
    """``batched_lstsq([1, x, v], f, ...)`` from the shared per-cycle moments: the normal
    equations hold exactly the sums that batched_lstsq would form (``1 * a`` is ``a``)."""
    m = cyc.moment
    g = np.empty((cyc.n, 3, 3))
    g[:, 0, 0] = cyc.count
    g[:, 0, 1] = g[:, 1, 0] = m("x")
    g[:, 0, 2] = g[:, 2, 0] = m("v")
    g[:, 1, 1] = m("x", "x")
    g[:, 1, 2] = g[:, 2, 1] = m("x", "v")
    g[:, 2, 2] = m("v", "v")
    r = np.empty((cyc.n, 3, 1))
    r[:, 0, 0], r[:, 1, 0], r[:, 2, 0] = m("f"), m("x", "f"), m("v", "f")
    return solve_small(g, r)[..., 0]  # the solver batched_lstsq uses


def _cycles(cond, cyc):
    return cyc if cyc is not None else _Cycles(cond)


def estimate_all(cond: Conditioned, methods=METHODS, **joint_kwargs) -> dict[str, Estimate]:
    """Run the estimators side by side on one conditioned record.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    methods : sequence of str
        Subset of `METHODS`.
    **joint_kwargs
        Passed to `joint_least_squares`.

    Returns
    -------
    dict of str to Estimate
    """
    cyc = _Cycles(cond)
    fns = {"slope": slope_method, "energy": energy_ellipse, "harmonic": harmonic_method}
    out = {}
    for m in methods:
        if m == "joint_ls":
            out[m] = joint_least_squares(cond, _cyc=cyc, **joint_kwargs)
        elif m in fns:
            out[m] = fns[m](cond, _cyc=cyc)
        else:
            from labdata.errors import InputError
            raise InputError(f"methods: unknown estimator {m!r}; one of {', '.join(METHODS)}")
    return out
