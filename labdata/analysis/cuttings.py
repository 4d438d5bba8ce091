"""Cuttings size analysis: percent passing (ASTM D6913), D-values, Cu, Cc, distribution fits.

A sieve result (`labdata.records.SieveResult`: ``aperture_um, retained_g``,
the pan as aperture 0, ``meta["dry_mass_g"]`` the mass before sieving) gives

- `percent_passing`: the gradation table; percent passing at a sieve is the
  mass finer than its aperture over the total. The basis is the sum of the
  sieved masses (``basis="sieved"``, default) or the pre-sieving dry mass
  (``basis="dry"``: the lost mass is then counted as coarse). The mass
  balance (loss in % of the dry mass) is reported and a loss above
  ``loss_warn_pct`` is flagged; masses exceeding the dry mass are refused.
- `characteristic_sizes`: D10, D30, D50, D60, D90 by interpolation between the
  bracketing points of the curve, either of percent passing against log10(size)
  (``interpolation="log"``, the default: the semi-log reading of the gradation
  curve, as in ASTM D6913 and D2487) or against size itself
  (``interpolation="linear"``: what soil labs' spreadsheets do, e.g. Excel
  ``FORECAST.LINEAR`` over the two bracketing sieves; the NGI workbook's d10, d30,
  d60 are exactly this). For retained-mass samples the pan's material is put at the
  assigned 10 um, so the curve starts at (10 um, 0 %); a percent-passing record
  (a soil lab's sheet) has no assigned pan size, so a D finer than its finest sieve
  is NaN; a D beyond the coarsest sieve is NaN, never extrapolated.
  Cu = D60/D10, Cc = D30^2/(D10 D60). `sieve_table` with ``interpolation="auto"``
  uses linear for percent-passing records and log for retained-mass records, and
  says which in its ``interpolation`` column.
- Percent-passing records (``passing_pct`` in the record, e.g. a lab's workbook
  read by `labdata.io.excel.read_sieve_workbook`) keep the lab's percentages as
  given (``basis="passing"``); retained masses come from the dry mass when the
  sheet gives one, else the per-sieve percentages stand in for them in the fits
  (the quasi-likelihood intervals do not depend on the scale of the counts).
- `fit_psd`: Rosin-Rammler, Gates-Gaudin-Schuhmann and log-normal laws,
  fitted to the retained masses by quasi-multinomial maximum likelihood
  (the masses in grams are treated as counts with a dispersion phi estimated
  from Pearson's X^2; covariance phi H^-1, H the Hessian in log-parameters;
  intervals t_{K-3} on the log scale, so they are positive and asymmetric).
  Goodness of fit on the cumulative curve: R^2, RMSE in percent passing and
  AIC = m ln(RSS/m) + 2k over the m sieve points; the best model has the
  lowest AIC.
- `compare_psd`: two samples compared by a chi-square test of homogeneity
  on effective counts (grams / phi: sieve masses are not counts, the
  dispersion of the fits says how many independent "parcels" a gram is worth),
  the largest difference of the cumulative curves (a KS-type distance, in
  percent points) and the D50s.

References
----------
ASTM D6913/D6913M-17, Standard test methods for particle-size distribution
(gradation) of soils using sieve analysis. https://doi.org/10.1520/D6913_D6913M-17
Rosin, P., Rammler, E. (1933). The laws governing the fineness of powdered coal.
J. Inst. Fuel 7, 29-36.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize, special, stats

from ..errors import InputError
from ..nomenclature import PAN_APERTURE_UM

__all__ = ["PSD", "PSDFit", "MODELS", "percent_passing", "characteristic_sizes",
           "gradation_coefficients", "fit_psd", "fit_all", "compare_psd", "sieve_table",
           "lab_comparison", "sieve_summary_lines", "printed", "LAB_KEYS", "INTERPOLATIONS",
           "rosin_rammler_cdf", "ggs_cdf", "lognormal_cdf", "d50_trend"]


@dataclass
class PSD:
    """Gradation of one sample.

    Attributes
    ----------
    table : pandas.DataFrame
        ``aperture_um, size_um, retained_g, retained_pct, passing_pct``, coarsest
        first, the pan last (size 10 um for retained-mass samples, NaN for
        percent-passing records; passing 0).
    total_g, dry_mass_g : float
        Sum of the sieved masses and pre-sieving mass (NaN if unknown). [g]
    mass_loss_pct : float
        (dry - total)/dry x 100. [%]
    basis : str
        ``sieved``, ``dry`` or ``passing`` (the record's own percent passing).
    meta : dict
        The record's metadata.
    warnings : list of str
        Mass-balance and shape notes.
    """

    table: pd.DataFrame
    total_g: float
    dry_mass_g: float
    mass_loss_pct: float
    basis: str
    meta: dict = field(default_factory=dict)
    source: str = "<memory>"
    warnings: list = field(default_factory=list)
    pan_in_curve: bool = True
    provenance: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.meta.get("sample") or self.meta.get("run") or self.source)

    @property
    def layout(self) -> str:
        """``passing`` for a percent-passing record, else ``retained``."""
        return "passing" if self.basis == "passing" else "retained"


def percent_passing(sieve, dry_mass_g=None, *, basis="sieved", loss_warn_pct=2.0,
                    balance_tolerance_g=None):
    """Percent passing vs aperture of one sieve result (ASTM D6913).

    Parameters
    ----------
    sieve : SieveResult or pandas.DataFrame
        ``aperture_um, retained_g`` with the pan as aperture 0.
    dry_mass_g : float, optional
        Mass before sieving; default ``meta["dry_mass_g"]``. [g]
    basis : {"sieved", "dry"}
        Denominator of the percentages.
    loss_warn_pct : float
        Mass loss above which a warning is added. [%]
    balance_tolerance_g : float, optional
        How far the sieved masses may exceed the dry mass (balance
        resolution); default max(0.01 g per weighing, 0.1 % of the dry mass). [g]

    Returns
    -------
    PSD

    Raises
    ------
    InputError
        Missing columns, NaN or negative masses, repeated apertures, no pan,
        or sieve masses that exceed the dry mass.

    Notes
    -----
    A record with a ``passing_pct`` column (a percent-passing sheet) is taken as
    given: ``basis="passing"``, retained percentages are the steps of the curve,
    retained masses the record's (derived from the dry mass) or NaN; ``basis``,
    ``loss_warn_pct`` and ``balance_tolerance_g`` do not apply.
    """
    if isinstance(sieve, pd.DataFrame):
        df, meta, source, prov = sieve, {}, "<DataFrame>", {}
    else:
        df, meta, source = sieve.data, dict(sieve.meta or {}), str(sieve.source)
        prov = dict(sieve.provenance or {})
    if "passing_pct" in df.columns:
        psd = _passing_psd(df, meta, source, dry_mass_g)
        psd.provenance = prov
        return psd
    for col in ("aperture_um", "retained_g"):
        if col not in df.columns:
            raise InputError(f"{source}: sieve result has no {col!r} column")
    a = df["aperture_um"].to_numpy(dtype=float)
    m = df["retained_g"].to_numpy(dtype=float)
    if a.size == 0:
        raise InputError(f"{source}: sieve result has no rows")
    for i in np.flatnonzero(~np.isfinite(a) | ~np.isfinite(m)):
        raise InputError(f"{source}: row {i + 1} (aperture {a[i]:g} um): missing value")
    for i in np.flatnonzero(m < 0):
        raise InputError(f"{source}: row {i + 1} (aperture {a[i]:g} um): negative retained "
                         f"mass {m[i]:g} g")
    for i in np.flatnonzero(a < 0):
        raise InputError(f"{source}: row {i + 1}: negative aperture {a[i]:g} um")
    uniq, cnt = np.unique(a, return_counts=True)
    if np.any(cnt > 1):
        raise InputError(f"{source}: aperture {uniq[cnt > 1][0]:g} um appears "
                         f"{cnt[cnt > 1][0]} times")
    if not np.any(a == 0):
        raise InputError(f"{source}: no pan (a row with aperture_um = 0 holding the mass "
                         f"finer than the finest sieve, {a.min():g} um); the percent passing "
                         "cannot be computed without it")
    order = np.argsort(-a, kind="stable")  # coarsest first, the pan (0) last
    a, m = a[order], m[order]
    total = float(m.sum())
    if total <= 0:
        raise InputError(f"{source}: all retained masses are zero")
    dry = dry_mass_g if dry_mass_g is not None else meta.get("dry_mass_g")
    dry = float(dry) if dry is not None else np.nan
    warnings = []
    if np.isfinite(dry):
        if dry <= 0:
            raise InputError(f"{source}: dry_mass_g must be positive, got {dry:g}")
        tol = balance_tolerance_g if balance_tolerance_g is not None else max(
            0.01 * a.size, 0.001 * dry)
        if total > dry + tol:
            raise InputError(
                f"{source}: sieve masses sum to {total:.4g} g, more than the dry mass "
                f"{dry:.4g} g (by {total - dry:.3g} g; tolerance {tol:.3g} g): wrong dry mass "
                "or a sample weighed twice")
        loss = (dry - total) / dry * 100.0
        if loss > loss_warn_pct:
            warnings.append(f"mass loss {loss:.2f} % of the dry mass exceeds {loss_warn_pct} %")
    else:
        loss = np.nan
    if basis not in ("sieved", "dry"):
        raise InputError(f"basis: expected 'sieved' or 'dry', got {basis!r}")
    if basis == "dry" and not np.isfinite(dry):
        raise InputError(f"{source}: basis='dry' needs dry_mass_g")
    denom = total if basis == "sieved" else dry
    # mass finer than each aperture, summed from the pan up (exactly 0 below the pan)
    finer = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])
    table = pd.DataFrame({
        "aperture_um": a, "size_um": np.where(a == 0, PAN_APERTURE_UM, a), "retained_g": m,
        "retained_pct": m / denom * 100.0, "passing_pct": finer / denom * 100.0})
    return PSD(table, total, dry, float(loss), basis, meta, source, warnings, provenance=prov)


def _passing_psd(df, meta, source, dry_mass_g):
    """PSD of a percent-passing record (see `percent_passing`, Notes)."""
    for col in ("aperture_um", "passing_pct"):
        if col not in df.columns:
            raise InputError(f"{source}: sieve result has no {col!r} column")
    a = df["aperture_um"].to_numpy(dtype=float)
    p = df["passing_pct"].to_numpy(dtype=float)
    for i in np.flatnonzero(~np.isfinite(a) | ~np.isfinite(p)):
        raise InputError(f"{source}: row {i + 1} (aperture {a[i]:g} um): missing value")
    uniq, cnt = np.unique(a, return_counts=True)
    if np.any(cnt > 1):
        raise InputError(f"{source}: aperture {uniq[cnt > 1][0]:g} um appears "
                         f"{cnt[cnt > 1][0]} times")
    if np.any((p < 0) | (p > 100)):
        raise InputError(f"{source}: percent passing outside 0-100 % "
                         f"({p[(p < 0) | (p > 100)][0]:g} %)")
    order = np.argsort(-a, kind="stable")
    a, p = a[order], p[order]
    if a[-1] != 0:  # no pan row: nothing passes the pan, by definition
        a, p = np.append(a, 0.0), np.append(p, 0.0)
    m = df["retained_g"].to_numpy(dtype=float)[order] if "retained_g" in df else None
    if m is not None and m.size != a.size:
        m = None
    dry = dry_mass_g if dry_mass_g is not None else meta.get("dry_mass_g")
    dry = float(dry) if dry is not None else np.nan
    step = np.concatenate([[100.0], p[:-1]]) - p
    if m is None:
        m = step * dry / 100.0 if np.isfinite(dry) else np.full(a.size, np.nan)
    warnings = []
    if np.any(step < 0):
        warnings.append("percent passing rises toward a finer sieve: no distribution fit")
    if not np.isfinite(dry):
        warnings.append("percent passing without a dry mass: no retained masses")
    table = pd.DataFrame({"aperture_um": a, "size_um": np.where(a == 0, np.nan, a),
                          "retained_g": m, "retained_pct": step, "passing_pct": p})
    return PSD(table, np.nan, dry, np.nan, "passing", meta, source, warnings,
               pan_in_curve=False)


def _curve(psd_or_size, passing=None):
    if isinstance(psd_or_size, PSD):
        t = psd_or_size.table
        if not psd_or_size.pan_in_curve:
            t = t[t["aperture_um"] > 0]
        size, p = t["size_um"].to_numpy(float), t["passing_pct"].to_numpy(float)
    else:
        size = np.asarray(psd_or_size, dtype=float)
        p = np.asarray(passing, dtype=float)
    order = np.argsort(size)
    return size[order], p[order]


INTERPOLATIONS = ("log", "linear")


def characteristic_sizes(psd_or_size, passing_pct=None, percents=(10, 30, 50, 60, 90),
                         interpolation="log"):
    """D-values of a gradation curve by log-linear (default) or linear interpolation.

    Parameters
    ----------
    psd_or_size : PSD or array_like
        A `PSD`, or the sizes of the curve points. [um]
    passing_pct : array_like, optional
        Percent passing at those sizes (when sizes are given). [%]
    percents : sequence of float
        Which D-values. [%]
    interpolation : {"log", "linear"}
        Percent passing interpolated against log10(size) or against size. [-]

    Returns
    -------
    dict
        ``{"d10_um": ..., ...}``; NaN where the percent lies outside the curve. [um]

    Notes
    -----
    Between the points (x_i, P_i) and (x_j, P_j) bracketing P (the first rising
    bracket from the fine end):
    log: log10 D_P = log10 x_i + (P - P_i)/(P_j - P_i) (log10 x_j - log10 x_i);
    linear: D_P = x_i + (P - P_i)/(P_j - P_i) (x_j - x_i) (Excel
    ``FORECAST.LINEAR(P, {x_i, x_j}, {P_i, P_j})``).
    """
    if interpolation not in INTERPOLATIONS:
        raise InputError(f"interpolation: expected one of {INTERPOLATIONS}, got "
                         f"{interpolation!r}")
    x, p = _curve(psd_or_size, passing_pct)
    out = {}
    for q in percents:
        key = f"d{q:g}_um"
        val = np.nan
        for i in range(len(x) - 1):
            lo, hi = p[i], p[i + 1]
            if lo <= q <= hi and hi > lo:
                fr = (q - lo) / (hi - lo)
                if interpolation == "linear":
                    val = x[i] + fr * (x[i + 1] - x[i])
                else:
                    val = 10 ** (np.log10(x[i]) + fr * (np.log10(x[i + 1]) - np.log10(x[i])))
                break
        out[key] = float(val)
    return out


def gradation_coefficients(d10_um, d30_um, d60_um):
    """Coefficients of uniformity and curvature.

    Parameters
    ----------
    d10_um, d30_um, d60_um : float
        Sizes at 10, 30 and 60 % passing. [um]

    Returns
    -------
    (float, float)
        Cu = D60/D10 and Cc = D30^2/(D10 D60). [-]
    """
    return d60_um / d10_um, d30_um ** 2 / (d10_um * d60_um)


# --- distribution laws (mass fraction finer than x, x in um) ---

def rosin_rammler_cdf(x_um, x0_um, n):
    """Rosin-Rammler, F = 1 - exp(-(x/x0)^n). [-]

    Parameters
    ----------
    x_um : array_like
        Size. [um]
    x0_um : float
        Size at 63.2 % passing. [um]
    n : float
        Uniformity exponent. [-]
    """
    return 1.0 - np.exp(-(np.asarray(x_um, dtype=float) / x0_um) ** n)


def ggs_cdf(x_um, k_um, m):
    """Gates-Gaudin-Schuhmann, F = min(1, (x/k)^m). [-]

    Parameters
    ----------
    x_um : array_like
        Size. [um]
    k_um : float
        Size modulus (100 % passing). [um]
    m : float
        Distribution modulus. [-]
    """
    return np.minimum(1.0, (np.asarray(x_um, dtype=float) / k_um) ** m)


def lognormal_cdf(x_um, d50_um, sigma):
    """Log-normal, F = Phi(ln(x/d50)/sigma). [-]

    Parameters
    ----------
    x_um : array_like
        Size. [um]
    d50_um : float
        Median size. [um]
    sigma : float
        Standard deviation of ln x. [-]
    """
    x = np.asarray(x_um, dtype=float)
    with np.errstate(divide="ignore"):
        return special.ndtr(np.log(x / d50_um) / sigma)


MODELS = {
    "rosin-rammler": (rosin_rammler_cdf, ("x0_um", "n")),
    "ggs": (ggs_cdf, ("k_um", "m")),
    "lognormal": (lognormal_cdf, ("d50_um", "sigma")),
}


@dataclass
class PSDFit:
    """A fitted distribution law.

    Attributes
    ----------
    model : str
        ``rosin-rammler``, ``ggs`` or ``lognormal``.
    params, ci : dict
        Parameters and their (low, high) intervals. [um or -]
    r2, rmse_pct, aic : float
        Goodness of fit on the cumulative curve (RMSE in percent passing).
    dispersion : float
        phi = Pearson X^2 / df (1 for multinomial counts in grams). [g]
    cov_log : numpy.ndarray
        Covariance of the log-parameters.
    """

    model: str
    params: dict
    ci: dict
    r2: float
    rmse_pct: float
    aic: float
    dispersion: float
    cov_log: np.ndarray = field(repr=False)
    confidence: float = 0.95

    def cdf(self, x_um):
        f, names = MODELS[self.model]
        return f(x_um, *(self.params[n] for n in names))


def _bins(psd):
    t = psd.table
    a = t["aperture_um"].to_numpy(float)
    sieves = a[a > 0]
    m = t["retained_g"].to_numpy(float)
    if not np.all(np.isfinite(m)):  # a percent-passing record without a dry mass
        m = t["retained_pct"].to_numpy(float)
    return sieves, m


def _probs(f, sieves, theta):
    c = np.clip(f(sieves, *np.exp(theta)), 0.0, 1.0)
    upper = np.concatenate([[1.0], c])
    lower = np.concatenate([c, [0.0]])
    return np.clip(upper - lower, 1e-12, None)


def _start(model, psd):
    d = characteristic_sizes(psd, percents=(16, 50, 63.2, 84))
    d50 = d["d50_um"] if np.isfinite(d["d50_um"]) else 300.0
    if model == "rosin-rammler":
        return [np.log(d["d63.2_um"] if np.isfinite(d["d63.2_um"]) else d50), 0.0]
    if model == "lognormal":
        s = np.log(d["d84_um"] / d50) if np.isfinite(d["d84_um"]) else 1.0
        return [np.log(d50), np.log(max(s, 0.2))]
    return [np.log(max(2.0 * d50 * 3, 2500.0)), np.log(0.7)]


def fit_psd(psd, model="rosin-rammler", confidence=0.95):
    """Fit one distribution law to a sieve result.

    Parameters
    ----------
    psd : PSD
        From `percent_passing`.
    model : {"rosin-rammler", "ggs", "lognormal"}
        The law.
    confidence : float
        Level of the parameter intervals. [-]

    Returns
    -------
    PSDFit

    Notes
    -----
    Minimises -sum_i m_i ln p_i(theta), p_i the law's probability of bin i
    (the pan is [0, 37 um], the top bin [2000 um, inf)), theta the log
    parameters. phi = sum (m_i - M p_i)^2/(M p_i) / (K - 3); Cov = phi H^-1.
    """
    if model not in MODELS:
        raise InputError(f"model: expected one of {', '.join(MODELS)}, got {model!r}")
    f, names = MODELS[model]
    sieves, m = _bins(psd)
    big = m.sum()
    nll = lambda th: -float(np.sum(m * np.log(_probs(f, sieves, th)))) / big  # noqa: E731
    th0 = np.array(_start(model, psd), dtype=float)
    best = None
    for shift in ([0, 0], [0.5, 0.3], [-0.5, -0.3]):
        r = optimize.minimize(nll, th0 + np.array(shift), method="Nelder-Mead",
                              options={"xatol": 1e-9, "fatol": 1e-13, "maxiter": 4000})
        if best is None or r.fun < best.fun:
            best = r
    th = best.x
    h = _hessian(nll, th) * big
    p = _probs(f, sieves, th)
    k_bins = m.size
    df = max(k_bins - 1 - len(th), 1)
    phi = float(np.sum((m - big * p) ** 2 / (big * p)) / df)
    try:
        cov = np.linalg.inv(h) * max(phi, 1e-12)
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.nan)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    q = stats.t.ppf(0.5 + confidence / 2.0, df)
    params = {n: float(np.exp(v)) for n, v in zip(names, th)}
    with np.errstate(over="ignore"):  # an unidentified parameter has an unbounded interval
        ci = {n: (float(np.exp(v - q * s)), float(np.exp(v + q * s)))
              for n, v, s in zip(names, th, se)}
    # goodness of fit on the cumulative curve at the sieve apertures
    t = psd.table[psd.table["aperture_um"] > 0]
    obs = t["passing_pct"].to_numpy(float)
    pred = 100.0 * f(t["aperture_um"].to_numpy(float), *params.values())
    if psd.basis == "dry":  # the law describes the sieved mass: rescale
        pred = pred * psd.total_g / psd.dry_mass_g
    rss = float(np.sum((obs - pred) ** 2))
    tss = float(np.sum((obs - obs.mean()) ** 2))
    n_pts = obs.size
    aic = n_pts * np.log(max(rss, 1e-300) / n_pts) + 2 * len(th)
    return PSDFit(model, params, ci, 1.0 - rss / tss if tss > 0 else np.nan,
                  float(np.sqrt(rss / n_pts)), float(aic), phi, cov, confidence)


def _hessian(fun, x, eps=1e-4):
    x = np.asarray(x, dtype=float)
    k = x.size
    h = np.empty((k, k))
    for i in range(k):
        for j in range(i, k):
            ei = np.zeros(k)
            ej = np.zeros(k)
            ei[i] = eps
            ej[j] = eps
            v = (fun(x + ei + ej) - fun(x + ei - ej) - fun(x - ei + ej) + fun(x - ei - ej)) \
                / (4 * eps * eps)
            h[i, j] = h[j, i] = v
    return h


def fit_all(psd, confidence=0.95):
    """Fit every law of `MODELS`; return ``(fits dict, best model name)`` (lowest AIC)."""
    fits = {name: fit_psd(psd, name, confidence) for name in MODELS}
    best = min(fits, key=lambda n: fits[n].aic)
    return fits, best


def compare_psd(a, b, alpha=0.05):
    """Compare the size distributions of two samples.

    Parameters
    ----------
    a, b : PSD
        Two gradations on the same sieve stack.
    alpha : float
        Test level. [-]

    Returns
    -------
    dict
        ``chi2, dof, p_value, different`` (homogeneity test on effective
        counts), ``phi_g`` (grams per effective count), ``max_passing_diff_pct``
        (KS-type distance of the cumulative curves, percent points, with its
        aperture ``at_aperture_um``) and ``d50_a_um, d50_b_um``.

    Raises
    ------
    InputError
        If the two samples were sieved on different stacks.
    """
    ta, tb = a.table, b.table
    if not np.array_equal(ta["aperture_um"].to_numpy(), tb["aperture_um"].to_numpy()):
        raise InputError(f"compare_psd: {a.name} and {b.name} were sieved on different stacks")
    fa, best_a = fit_all(a)
    fb, best_b = fit_all(b)
    phi = max(0.5 * (fa[best_a].dispersion + fb[best_b].dispersion), 1e-9)
    counts = np.vstack([ta["retained_g"].to_numpy(float), tb["retained_g"].to_numpy(float)])
    counts = counts[:, counts.sum(axis=0) > 0] / phi
    chi2, pv, dof, _ = stats.chi2_contingency(counts, correction=False)
    diff = np.abs(ta["passing_pct"].to_numpy() - tb["passing_pct"].to_numpy())
    i = int(np.argmax(diff))
    return {"chi2": float(chi2), "dof": int(dof), "p_value": float(pv),
            "different": bool(pv < alpha), "phi_g": float(phi),
            "max_passing_diff_pct": float(diff[i]),
            "at_aperture_um": float(ta["aperture_um"].iloc[i]),
            "d50_a_um": characteristic_sizes(a)["d50_um"],
            "d50_b_um": characteristic_sizes(b)["d50_um"]}


_SHORT = {"rosin-rammler": "rr", "ggs": "ggs", "lognormal": "ln"}


def _method(psd, interpolation):
    if interpolation == "auto":
        return "linear" if psd.basis == "passing" else "log"
    if interpolation not in INTERPOLATIONS:
        raise InputError(f"interpolation: expected auto or one of {INTERPOLATIONS}, got "
                         f"{interpolation!r}")
    return interpolation


def sieve_table(psds, confidence=0.95, interpolation="auto"):
    """One row per sample: mass balance, D-values, Cu, Cc and the three fits.

    Parameters
    ----------
    psds : iterable of PSD
        Gradations.
    confidence : float
        Level of the parameter intervals. [-]
    interpolation : {"auto", "log", "linear"}
        D-value interpolation (`characteristic_sizes`); ``auto``: linear for
        percent-passing records (soil-lab sheets), log for retained-mass samples.

    Returns
    -------
    pandas.DataFrame
        ``sample, run, compliance, wob_kN, dry_mass_g, sieved_mass_g,
        mass_loss_pct, layout, interpolation, d10_um ... d90_um, d10_mm, d30_mm,
        d60_mm, cu, cc, best_model`` and per law (prefix ``rr_``, ``ggs_``, ``ln_``)
        its parameters with ``_ci_low`` / ``_ci_high`` (e.g. ``rr_x0_um``,
        ``rr_x0_ci_low_um``), ``_r2``, ``_rmse_pct``, ``_aic``; the lab's own
        values where the record has them (``lab_d10_mm, lab_d30_mm, lab_d60_mm,
        lab_cu, lab_cc``). No fit where the curve rises toward a finer sieve.
    """
    rows = []
    for psd in psds:
        method = _method(psd, interpolation)
        d = characteristic_sizes(psd, interpolation=method)
        cu, cc = gradation_coefficients(d["d10_um"], d["d30_um"], d["d60_um"])
        monotone = bool(np.all(psd.table["retained_pct"].to_numpy(float) >= 0))
        fits, best = fit_all(psd, confidence) if monotone else ({}, "")
        row = {"sample": psd.name, "run": str(psd.meta.get("run", "")),
               "compliance": str(psd.meta.get("compliance", "")),
               "wob_kN": float(psd.meta.get("wob_kn", np.nan)),
               "dry_mass_g": psd.dry_mass_g, "sieved_mass_g": psd.total_g,
               "mass_loss_pct": psd.mass_loss_pct, "layout": psd.layout,
               "interpolation": method, **d,
               **{f"d{q}_mm": d[f"d{q}_um"] / 1000.0 for q in (10, 30, 60)},
               "cu": cu, "cc": cc,
               **{k: float(psd.meta[k]) for k in LAB_KEYS if psd.meta.get(k) is not None},
               "best_model": best, "warnings": "; ".join(psd.warnings), "source": psd.source}
        for name, fit in fits.items():
            pre = _SHORT[name]
            for pn, v in fit.params.items():
                base, unit = (pn[:-3], "_um") if pn.endswith("_um") else (pn, "")
                row[f"{pre}_{base}{unit}"] = v
                row[f"{pre}_{base}_ci_low{unit}"] = fit.ci[pn][0]
                row[f"{pre}_{base}_ci_high{unit}"] = fit.ci[pn][1]
            row[f"{pre}_r2"] = fit.r2
            row[f"{pre}_rmse_pct"] = fit.rmse_pct
            row[f"{pre}_aic"] = fit.aic
        rows.append(row)
    return pd.DataFrame(rows)


# The lab's own values a sheet may carry (labdata.io.sieve_sheets) and our column for each.
LAB_KEYS = {"lab_d10_mm": "d10_mm", "lab_d30_mm": "d30_mm", "lab_d60_mm": "d60_mm",
            "lab_cu": "cu", "lab_cc": "cc"}
# Agreement tolerance where the sheet's printed precision is unknown (ODS): relative.
LAB_REL_TOL = 5e-4


def printed(value, decimals):
    """``value`` as a spreadsheet prints it with ``decimals`` decimals (half away from zero,
    on the shortest decimal repr: 0.5625 -> ``0.563``, where Python's format gives 0.562)."""
    from decimal import ROUND_HALF_UP, Decimal
    q = Decimal(1).scaleb(-int(decimals))
    return str(Decimal(repr(float(value))).quantize(q, rounding=ROUND_HALF_UP))


def lab_comparison(table, psds):
    """Our D-values, Cu and Cc against the lab's own values read from the sheet.

    Parameters
    ----------
    table : pandas.DataFrame
        From `sieve_table` (same order as ``psds``).
    psds : sequence of PSD
        The gradations (their ``provenance["lab_values"]`` give cell and number format).

    Returns
    -------
    pandas.DataFrame
        One row per sample and value: ``sample, quantity, computed, lab, lab_cell,
        decimals, abs_diff, agree, rule, interpolation``. ``agree``: both print the
        same to the lab's number of decimals (``rule`` says ``printed to 3 decimals``),
        or, where the sheet keeps no number format, within `LAB_REL_TOL` relative.
        Empty when no sample carries lab values.
    """
    rows = []
    for (_, r), psd in zip(table.iterrows(), psds):
        info = (psd.provenance or {}).get("lab_values", {})
        for key, col in LAB_KEYS.items():
            lab = psd.meta.get(key)
            if lab is None:
                continue
            ours = float(r[col])
            dec = (info.get(key) or {}).get("decimals")
            if dec is not None:
                agree = printed(ours, dec) == printed(float(lab), dec)
                rule = f"printed to {dec} decimals"
            else:
                agree = bool(abs(ours - lab) <= LAB_REL_TOL * abs(lab))
                rule = f"within {LAB_REL_TOL:g} relative (no number format)"
            rows.append({"sample": psd.name, "quantity": col, "computed": ours,
                         "lab": float(lab), "lab_cell": (info.get(key) or {}).get("cell"),
                         "decimals": dec, "abs_diff": abs(ours - float(lab)),
                         "agree": bool(agree), "rule": rule,
                         "interpolation": r["interpolation"]})
    return pd.DataFrame(rows, columns=["sample", "quantity", "computed", "lab", "lab_cell",
                                       "decimals", "abs_diff", "agree", "rule",
                                       "interpolation"])


def sieve_summary_lines(table, lab=None):
    """Text lines for ``bitrock sieve``: the interpolation used, and the lab comparison.

    Parameters
    ----------
    table : pandas.DataFrame
        From `sieve_table`.
    lab : pandas.DataFrame, optional
        From `lab_comparison`.
    """
    lines = []
    for method, g in table.groupby("interpolation", sort=True):
        how = ("linear interpolation of percent passing against size" if method == "linear"
               else "interpolation of percent passing against log10(size)")
        lines.append(f"D-values of {len(g)} sample(s): {how} between the bracketing sieves "
                     f"({method})")
    if lab is None or not len(lab):
        return lines
    lines.append("")
    lines.append("lab's own values (read from the sheet) vs computed:")
    rows = []
    for sample, g in lab.groupby("sample", sort=False):
        row = {"sample": sample}
        for _, r in g.iterrows():
            dec = r["decimals"]
            fmt = (lambda v, d=int(dec): printed(v, d)) if dec is not None and dec == dec \
                else (lambda v: f"{v:.6g}")
            row[r["quantity"]] = f"{fmt(r['computed'])} / {fmt(r['lab'])}"
        row["agree"] = "yes" if g["agree"].all() else "NO"
        row["max_abs_diff"] = f"{g['abs_diff'].max():.2g}"
        rows.append(row)
    with pd.option_context("display.width", 200, "display.max_columns", 50):
        lines += pd.DataFrame(rows).to_string(index=False).splitlines()
    n_ok = int(lab["agree"].sum())
    lines.append(f"{n_ok} of {len(lab)} lab values agree ({lab['rule'].iloc[0]}; computed / "
                 "lab, d in mm)")
    return lines


def d50_trend(table, size_col="d50_um", confidence=0.95):
    """How the cuttings size grows with WOB, per setting (OLS of D50 on WOB).

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of `sieve_table` (``compliance, wob_kN`` and ``size_col``).
    size_col : str
        Size column to regress (``d50_um``, ``rr_x0_um`` ...).
    confidence : float
        Level of the slope interval. [-]

    Returns
    -------
    pandas.DataFrame
        One row per setting: ``compliance, n, slope_um_per_kN,
        slope_ci_low_um_per_kN, slope_ci_high_um_per_kN, p_value, r2``
        (statsmodels OLS; NaN with fewer than 3 samples).
    """
    import statsmodels.api as sm
    rows = []
    for comp, g in table.dropna(subset=[size_col, "wob_kN"]).groupby("compliance"):
        row = {"compliance": comp, "n": len(g)}
        if len(g) >= 3 and g["wob_kN"].nunique() >= 2:
            res = sm.OLS(g[size_col].to_numpy(float),
                         sm.add_constant(g["wob_kN"].to_numpy(float))).fit()
            lo, hi = res.conf_int(1 - confidence)[1]
            row.update({"slope_um_per_kN": float(res.params[1]),
                        "slope_ci_low_um_per_kN": float(lo), "slope_ci_high_um_per_kN": float(hi),
                        "p_value": float(res.pvalues[1]), "r2": float(res.rsquared)})
        rows.append(row)
    return pd.DataFrame(rows, columns=["compliance", "n", "slope_um_per_kN",
                                       "slope_ci_low_um_per_kN", "slope_ci_high_um_per_kN",
                                       "p_value", "r2"])
