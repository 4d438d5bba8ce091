"""Drill-off analysis: per-step ROP, normalised ROP, depth of cut, torque and MSE.

`analyse_drilloff` turns one drill-off log (a `labdata.records.DrillOffLog`,
canonical columns ``time_s, depth_mm, wob_kN[, rpm, torque_Nm, vibration_mm]``)
into a table with one row per constant-WOB step (`labdata.analysis.steps`).
`drilloff_curves` stacks the step tables of several runs into ROP-vs-WOB
curves per compliance setting and `founder_point` finds where ROP stops
rising linearly with WOB.

ROP and its interval
--------------------
Depth on time in the step's fit window is first fitted by robust regression
(statsmodels RLM, Huber's T, so LVDT spikes get no weight); the final RLM
weights are then used in a weighted least-squares fit whose covariance is
heteroscedasticity- and autocorrelation-consistent (Newey-West HAC, Bartlett
kernel, ``maxlags`` = max(4 (n/100)^(2/9), samples per 0.5 s)). The HAC step
is needed because the depth residuals are not independent: the bit's axial
vibration, quantisation and a drifting load make them correlated, and the
RLM's own i.i.d. standard error would give intervals that are too narrow.
The slope of a straight line through depth(t) is the penetration rate
averaged with a parabolic weight 6 (t - a)(b - t)/(b - a)^3 over the window
[a, b]; it equals the plain mean rate when the rate changes linearly within
the window (a drifting WOB), and differs from it by a few 0.1 % when the
rate changes non-linearly (several virtual-lab effects at once), which the
interval then may not cover.

Torque and MSE
--------------
MSE is Teale's (`labdata.analysis.mse.teale_mse`). The ``mse_torque`` column
says which torque it uses: ``bit`` (measured at the bit, the lab rig),
``surface-off-bottom`` (surface torque minus the off-bottom rotating torque,
an estimate of the string friction), ``surface`` (surface torque, string
friction included: an upper bound of the bit's MSE) or ``pessier-fear``
(no torque channel: T = mu D W / 3 with the given mu).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import statsmodels.api as sm
from scipy import stats
from scipy.ndimage import median_filter

from ..errors import InputError
from ..units import G0
from . import mse as _mse
from .steps import NoStepsError, detect_steps, noise_sigma
from .vibration import dominant_vibration

__all__ = ["RopFit", "DrillOffResult", "fit_rop", "check_depth_monotonic", "analyse_drilloff",
           "analyse_depth_intervals", "IntervalResult", "INTERVAL_TABLE_COLUMNS",
           "DEFAULT_INTERVAL_M", "NoStepsError",
           "drilloff_curves", "FounderResult", "founder_point", "STEP_TABLE_COLUMNS",
           "DEFAULT_MU"]

DEFAULT_MU = 0.3  # Pessier-Fear coefficient used when the caller gives none (PDC, typical)
MIN_FIT_SAMPLES = 10

STEP_TABLE_COLUMNS = (
    "run", "compliance", "step", "t_start_s", "t_end_s", "fit_start_s", "fit_end_s",
    "n_samples", "wob_kN", "wob_kgf", "wob_sd_kN", "rop_m_per_h", "rop_se_m_per_h",
    "rop_ci_low_m_per_h", "rop_ci_high_m_per_h", "rated_rpm", "rpm", "rpm_sd",
    "rop_norm_m_per_h", "rop_norm_ci_low_m_per_h", "rop_norm_ci_high_m_per_h", "doc_mm",
    "torque_Nm", "torque_used_Nm", "mse_torque", "mse_MPa", "mse_ci_low_MPa",
    "mse_ci_high_MPa", "vib_freq_Hz", "vib_amplitude_mm", "rop_logged_m_per_h",
    "bit_diameter_mm", "source")


@dataclass
class RopFit:
    """ROP of one step: estimate, standard error, interval and the statsmodels results."""

    rop_mm_s: float
    se_mm_s: float
    ci_mm_s: tuple[float, float]
    n: int
    results: object = field(repr=False)
    rlm_results: object = field(repr=False)

    @property
    def rop_m_per_h(self) -> float:
        return self.rop_mm_s * 3.6


def fit_rop(time_s, depth_mm, confidence=0.95, where="step"):
    """ROP of one step by robust regression of depth on time, with a HAC interval.

    Parameters
    ----------
    time_s : array_like
        Sample times in the fit window. [s]
    depth_mm : array_like
        Bit depth. [mm]
    confidence : float
        Confidence level of the interval. [-]
    where : str
        Label for error messages (file, step).

    Returns
    -------
    RopFit
        ROP [mm/s] with its HAC standard error and interval.

    Raises
    ------
    InputError
        Fewer than 10 valid samples, or no time span.

    Notes
    -----
    Model depth = d0 + ROP (t - t_mean) + e. RLM (Huber T, MAD scale) gives
    the weights w; WLS with w and a Newey-West covariance gives SE(ROP); the
    interval is ROP +- t_{n-2} SE.
    """
    t = np.asarray(time_s, dtype=float)
    z = np.asarray(depth_mm, dtype=float)
    ok = np.isfinite(t) & np.isfinite(z)
    t, z = t[ok], z[ok]
    if t.size < MIN_FIT_SAMPLES or np.ptp(t) <= 0:
        raise InputError(
            f"{where}: {t.size} valid depth samples in the fit window, at least "
            f"{MIN_FIT_SAMPLES} needed to fit ROP (step too short to fit)")
    x = sm.add_constant(t - t.mean())
    rlm = sm.RLM(z, x, M=sm.robust.norms.HuberT()).fit()
    w = np.clip(rlm.weights, 1e-6, None)
    dt = float(np.median(np.diff(t)))
    lags = int(max(np.ceil(4 * (t.size / 100.0) ** (2.0 / 9.0)), np.ceil(0.5 / dt)))
    lags = min(lags, t.size // 3)
    wls = sm.WLS(z, x, weights=w).fit(cov_type="HAC", cov_kwds={"maxlags": lags})
    rop, se = float(wls.params[1]), float(wls.bse[1])
    q = stats.t.ppf(0.5 + confidence / 2.0, t.size - 2)
    return RopFit(rop, se, (rop - q * se, rop + q * se), int(t.size), wls, rlm)


def check_depth_monotonic(time_s, depth_mm, where="depth_mm", tolerance_mm=None):
    """Refuse a log whose depth goes backwards.

    Parameters
    ----------
    time_s, depth_mm : array_like
        The log. [s], [mm]
    where : str
        File and channel for the message.
    tolerance_mm : float, optional
        Largest allowed fall of the smoothed depth below its running maximum;
        default max(10 sigma, 3 q, 0.05 mm), sigma the LVDT noise and q its
        resolution (5th percentile of the non-zero sample-to-sample changes). [mm]

    Raises
    ------
    InputError
        Naming the time and the size of the reversal.

    Notes
    -----
    The depth is smoothed by a running median over about 1 s (at least 5
    samples) first, so spikes and the bit's vibration are not reversals.
    """
    t = np.asarray(time_s, dtype=float)
    z = np.asarray(depth_mm, dtype=float)
    ok = np.isfinite(t) & np.isfinite(z)
    t, z = t[ok], z[ok]
    if t.size < 3:
        return
    dt = float(np.median(np.diff(t)))
    win = int(max(5, round(1.0 / dt) if dt > 0 else 5)) | 1
    zs = median_filter(z, size=min(win, z.size | 1), mode="nearest")
    dz = np.abs(np.diff(z))
    dz = dz[dz > 0]
    quantum = float(np.percentile(dz, 5)) if dz.size else 0.0  # encoder / LVDT resolution
    tol = tolerance_mm if tolerance_mm is not None else max(10 * noise_sigma(z), 3 * quantum,
                                                            0.05)
    back = np.maximum.accumulate(zs) - zs
    i = int(np.argmax(back))
    if back[i] > tol:
        # the smoothing that finds the reversal also blunts it: measure it on a
        # 5-point median around the place found
        j = int(np.argmax(zs[: i + 1]))
        lo, hi = max(j - win, 0), min(i + win, z.size)
        z5 = median_filter(z[lo:hi], size=5, mode="nearest")
        b5 = np.maximum.accumulate(z5) - z5
        k = int(np.argmax(b5))
        m = int(np.argmax(z5[: k + 1]))
        raise InputError(
            f"{where}: depth goes backwards by {b5[k]:.4g} mm between t = {t[lo + m]:.6g} s "
            f"and t = {t[lo + k]:.6g} s (tolerance {tol:.3g} mm); a drill-off log must not "
            "retract the bit while drilling")


@dataclass
class DrillOffResult:
    """Result of `analyse_drilloff`.

    Attributes
    ----------
    steps : pandas.DataFrame
        One row per step, `STEP_TABLE_COLUMNS` (units in the names).
    segments : pandas.DataFrame
        The step detection (`labdata.analysis.steps.detect_steps`).
    fits : list of RopFit
        The ROP regression of each step (statsmodels results inside).
    meta : dict
        Metadata used (rated rpm, bit diameter, torque location, mu).
    source : str
        The log's source.
    """

    steps: pd.DataFrame
    segments: pd.DataFrame
    fits: list
    meta: dict
    source: str

    def to_dict(self) -> dict:
        return {"source": self.source, "meta": self.meta, "steps": self.steps}

    def summary(self) -> str:
        cols = ["step", "wob_kN", "rop_m_per_h", "rop_ci_low_m_per_h", "rop_ci_high_m_per_h",
                "rpm", "rop_norm_m_per_h", "doc_mm", "mse_MPa", "mse_torque"]
        return f"{self.source}\n" + self.steps[cols].to_string(index=False)


def _robust_mean(x):
    """Mean without gross outliers (> 6 robust sigma from the median), and that sigma.

    Not a trimmed mean or a median: under bit bounce the load is skewed but its
    mean is still the static WOB, and spikes are rare enough to be cut at 6 sigma.
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return np.nan, np.nan
    med = np.median(x)
    sig = 1.4826 * np.median(np.abs(x - med))
    keep = np.abs(x - med) <= 6 * sig if sig > 0 else np.ones(x.size, bool)
    return float(x[keep].mean()), float(sig)


def _frame_and_meta(log):
    if isinstance(log, pd.DataFrame):
        return log, {}, "<DataFrame>"
    data = getattr(log, "data", None)
    if not isinstance(data, pd.DataFrame):
        raise InputError(f"expected a DrillOffLog or a DataFrame, got {type(log).__name__}")
    return data, dict(getattr(log, "meta", {}) or {}), str(getattr(log, "source", "<memory>"))


def analyse_drilloff(log, *, rated_rpm=None, bit_diameter_mm=None, mu=None,
                     torque_location=None, string_torque_Nm=None, steps=None,
                     confidence=0.95, trim_fraction=0.15, detect_kwargs=None):
    """Per-step analysis of one drill-off log.

    Parameters
    ----------
    log : DrillOffLog or pandas.DataFrame
        Canonical columns ``time_s, depth_mm, wob_kN`` and optionally ``rpm,
        torque_Nm, vibration_mm``; metadata ``rated_rpm, bit_diameter_mm,
        compliance, run, torque_location`` are used when present.
    rated_rpm : float, optional
        Rated rotary speed for the normalised ROP; default ``meta["rated_rpm"]``,
        else the mean measured rpm of the log. [rpm]
    bit_diameter_mm : float, optional
        Bit diameter; default ``meta["bit_diameter_mm"]``. Without it no MSE. [mm]
    mu : float, optional
        Pessier-Fear friction coefficient used when there is no torque
        channel; default `DEFAULT_MU`. [-]
    torque_location : {"bit", "surface"}, optional
        Where the torque was measured; default ``meta["torque_location"]``,
        else ``bit``.
    string_torque_Nm : float, optional
        Drill-string torque to subtract from a surface torque; default the
        median torque of the off-bottom rotating part of the log, if any. [N m]
    steps : list of (float, float), optional
        Fit windows ``(t_start_s, t_end_s)`` to use instead of the detection. [s]
    confidence : float
        Level of the intervals. [-]
    trim_fraction : float
        Fraction of each detected step dropped at both ends. [-]
    detect_kwargs : dict, optional
        Passed to `labdata.analysis.steps.detect_steps`.

    Returns
    -------
    DrillOffResult

    Raises
    ------
    InputError
        Depth going backwards between the start of the first step and the end
        of the last (lifting the bit off bottom before or after is allowed), a
        missing channel, a step too short to fit, or a step with a
        non-positive ROP.

    Notes
    -----
    Per step: WOB is the mean without gross outliers (> 6 robust sigma);
    ROP_n = ROP N_rated / N (the thesis's normalisation; its interval is the
    ROP interval scaled, the rpm's own error being ~0.01 % of a mean over
    hundreds of samples); DOC = ROP / N (the rated speed when there is no
    rpm channel); MSE = Teale with the torque named in ``mse_torque``, its
    interval the ROP interval carried through the 1/ROP term.
    """
    df, meta, source = _frame_and_meta(log)
    if "time_s" not in df.columns and "depth_mm" in df.columns:
        raise NoStepsError(f"{source}: depth-indexed log with no time column: WOB steps and "
                           "ROP fits need a clock; analyse it by depth interval "
                           "(analyse_depth_intervals; bitrock drilloff does)")
    for col in ("time_s", "depth_mm", "wob_kN"):
        if col not in df.columns:
            raise InputError(f"{source}: drill-off log has no {col!r} column "
                             f"(columns: {', '.join(map(str, df.columns))})")
    t = df["time_s"].to_numpy(dtype=float)
    z = df["depth_mm"].to_numpy(dtype=float)
    w = df["wob_kN"].to_numpy(dtype=float)
    if np.any(np.diff(t[np.isfinite(t)]) <= 0):
        raise InputError(f"{source}: channel 'time_s' is not strictly increasing")
    rated = rated_rpm if rated_rpm is not None else meta.get("rated_rpm")
    diam = bit_diameter_mm if bit_diameter_mm is not None else meta.get("bit_diameter_mm")
    loc = torque_location or meta.get("torque_location") or "bit"
    if loc not in ("bit", "surface"):
        raise InputError(f"torque_location: expected 'bit' or 'surface', got {loc!r}")
    rpm = df["rpm"].to_numpy(dtype=float) if "rpm" in df else None
    tq = df["torque_Nm"].to_numpy(dtype=float) if "torque_Nm" in df else None
    if tq is not None and not np.isfinite(tq).any():
        tq = None
    vib = df["vibration_mm"].to_numpy(dtype=float) if "vibration_mm" in df else None
    rop_log = df["rop_m_per_h"].to_numpy(dtype=float) if "rop_m_per_h" in df else None

    if steps is None:
        seg = detect_steps(t, w, trim_fraction=trim_fraction, **(detect_kwargs or {}))
        windows = list(zip(seg["fit_start_s"], seg["fit_end_s"]))
    else:
        windows = [(float(a), float(b)) for a, b in steps]
        seg = pd.DataFrame({"step": range(1, len(windows) + 1),
                            "t_start_s": [a for a, _ in windows],
                            "t_end_s": [b for _, b in windows],
                            "fit_start_s": [a for a, _ in windows],
                            "fit_end_s": [b for _, b in windows]})
    # the bit may be lifted before or after the test: only the drilling part must advance
    span = (t >= seg["t_start_s"].min()) & (t <= seg["t_end_s"].max())
    check_depth_monotonic(t[span], z[span], where=f"{source}: channel 'depth_mm'")
    if rated is None and rpm is not None and np.isfinite(rpm).any():
        rated = float(np.nanmean(rpm))

    if loc == "surface" and tq is not None and string_torque_Nm is None:
        string_torque_Nm = _off_bottom_torque(t, w, tq, rpm, seg)

    rows, fits = [], []
    for k, (a, b) in enumerate(windows, start=1):
        sel = (t >= a) & (t <= b)
        where = f"{source}: step {k} (t = {a:.6g}-{b:.6g} s)"
        fit = fit_rop(t[sel], z[sel], confidence=confidence, where=where)
        if not fit.rop_mm_s > 0:
            raise InputError(f"{where}: ROP is {fit.rop_m_per_h:.4g} m/h, not positive "
                             "(bit off bottom or depth channel reversed)")
        fits.append(fit)
        wob_mean, wob_sd = _robust_mean(w[sel])
        rop = fit.rop_m_per_h
        lo, hi = fit.ci_mm_s[0] * 3.6, fit.ci_mm_s[1] * 3.6
        rpm_mean, rpm_sd = _robust_mean(rpm[sel]) if rpm is not None else (np.nan, np.nan)
        rpm_use = rpm_mean if np.isfinite(rpm_mean) else (rated if rated else np.nan)
        norm = rated / rpm_use if rated and np.isfinite(rpm_use) else np.nan
        doc = rop * 1e3 / 60.0 / rpm_use if np.isfinite(rpm_use) else np.nan
        t_mean = _robust_mean(tq[sel])[0] if tq is not None else np.nan
        if tq is not None and np.isfinite(t_mean):
            if loc == "bit":
                t_used, basis = t_mean, "bit"
            elif string_torque_Nm is not None and np.isfinite(string_torque_Nm):
                t_used, basis = t_mean - string_torque_Nm, "surface-off-bottom"
            else:
                t_used, basis = t_mean, "surface"
        elif diam:
            m = DEFAULT_MU if mu is None else mu
            t_used = float(_mse.pessier_fear_torque(wob_mean * 1e3, diam * 1e-3, m))
            basis = f"pessier-fear mu={m:g}"
        else:
            t_used, basis = np.nan, "none"
        if diam and np.isfinite(t_used) and np.isfinite(rpm_use):
            mse = lambda r: float(_mse.teale_mse(wob_mean * 1e3, t_used, rpm_use, r,  # noqa
                                                 diam * 1e-3)) / 1e6
            mse_v = mse(rop)
            # the rotary term is ~1/ROP: the ROP interval maps to an MSE interval
            mse_lo, mse_hi = (mse(hi), mse(lo)) if lo > 0 else (mse(hi), np.inf)
        else:
            mse_v = mse_lo = mse_hi = np.nan
        f_v = a_v = np.nan
        if vib is not None and np.isfinite(vib[sel]).sum() >= 64:
            try:
                dv = dominant_vibration(t[sel], vib[sel], where=where)
                # without a spectral line the "dominant" frequency is a noise bin
                f_v, a_v = (dv.freq_Hz if dv.is_line else np.nan), dv.amplitude_mm
            except InputError:
                pass
        row = seg.iloc[k - 1]
        rows.append({
            "run": str(meta.get("run", "")), "compliance": str(meta.get("compliance", "")),
            "step": k, "t_start_s": float(row["t_start_s"]), "t_end_s": float(row["t_end_s"]),
            "fit_start_s": a, "fit_end_s": b, "n_samples": fit.n,
            "wob_kN": wob_mean, "wob_kgf": wob_mean * 1e3 / G0, "wob_sd_kN": wob_sd,
            "rop_m_per_h": rop, "rop_se_m_per_h": fit.se_mm_s * 3.6,
            "rop_ci_low_m_per_h": lo, "rop_ci_high_m_per_h": hi,
            "rated_rpm": float(rated) if rated else np.nan, "rpm": rpm_mean, "rpm_sd": rpm_sd,
            "rop_norm_m_per_h": rop * norm, "rop_norm_ci_low_m_per_h": lo * norm,
            "rop_norm_ci_high_m_per_h": hi * norm, "doc_mm": doc,
            "torque_Nm": t_mean, "torque_used_Nm": t_used, "mse_torque": basis,
            "mse_MPa": mse_v, "mse_ci_low_MPa": mse_lo, "mse_ci_high_MPa": mse_hi,
            "vib_freq_Hz": f_v, "vib_amplitude_mm": a_v,
            "rop_logged_m_per_h": _robust_mean(rop_log[sel])[0] if rop_log is not None
            else np.nan,
            "bit_diameter_mm": float(diam) if diam else np.nan, "source": source,
        })
    table = pd.DataFrame(rows, columns=list(STEP_TABLE_COLUMNS))
    used = {"rated_rpm": rated, "bit_diameter_mm": diam, "torque_location": loc,
            "string_torque_Nm": string_torque_Nm, "mu": mu if mu is not None else DEFAULT_MU,
            "confidence": confidence, "trim_fraction": trim_fraction}
    return DrillOffResult(table, seg, fits, used, source)


def _off_bottom_torque(t, w, tq, rpm, seg):
    """Median torque while rotating off bottom (before the first step)."""
    if not len(seg):
        return None
    first = float(seg["t_start_s"].iloc[0])
    level = float(seg["wob_level_kN"].min()) if "wob_level_kN" in seg else np.nanmax(w)
    sel = (t < first) & (np.abs(w) < 0.1 * level) & np.isfinite(tq)
    if rpm is not None:
        sel &= np.nan_to_num(rpm) > 0
    return float(np.median(tq[sel])) if sel.sum() >= 5 else None


DEFAULT_INTERVAL_M = 10.0  # depth interval of `analyse_depth_intervals` [m]
_INTERVAL_CHANNELS = (("wob", "wob_kN"), ("rpm", "rpm"), ("torque", "torque_Nm"),
                      ("rop", "rop_m_per_h"))
INTERVAL_TABLE_COLUMNS = (
    "run", "interval", "depth_top_m", "depth_base_m", "n_rows", "wob_kN", "n_wob",
    "n_masked_wob", "rpm", "n_rpm", "n_masked_rpm", "torque_Nm", "n_torque",
    "n_masked_torque", "rop_m_per_h", "n_rop", "n_masked_rop", "flow_gpm", "spp_psi",
    "mse_MPa", "n_mse", "mse_torque", "bit_diameter_mm", "source")


@dataclass
class IntervalResult:
    """Result of `analyse_depth_intervals`.

    Attributes
    ----------
    intervals : pandas.DataFrame
        One row per depth interval, `INTERVAL_TABLE_COLUMNS` (units in the names).
    meta : dict
        Interval length, bit diameter and torque location used.
    reason : str
        Why the log was analysed by depth interval (no time column, no WOB steps).
    source : str
        The log's source.
    """

    intervals: pd.DataFrame
    meta: dict
    reason: str
    source: str


def _masked_rows(log, column, n):
    """Boolean mask of the rows the loader masked (negative / sentinel) in ``column``."""
    out = np.zeros(n, bool)
    prov = getattr(log, "provenance", None) or {}
    mn = (prov.get("las_mnemonics") or {}).get(column)
    info = (prov.get("masked") or {}).get(mn) if mn else None
    for key in ("negative_rows", "sentinel_rows"):
        rows = np.asarray((info or {}).get(key, []), dtype=int)
        out[rows[(rows >= 0) & (rows < n)]] = True
    return out


def analyse_depth_intervals(log, *, interval_m=DEFAULT_INTERVAL_M, bit_diameter_mm=None,
                            torque_location=None, reason=""):
    """Drilling parameters and MSE per depth interval of a log without WOB steps.

    Field logs (an MWD log indexed by depth, a rig log drilled at a varying load) have
    no constant-WOB steps for `analyse_drilloff`; this summarises them by depth.

    Parameters
    ----------
    log : DrillOffLog or pandas.DataFrame
        Canonical columns ``depth_mm, wob_kN`` and optionally ``rpm, torque_Nm,
        rop_m_per_h, flow_gpm, spp_psi``; metadata ``run, bit_diameter_mm,
        torque_location``. Rows the loader masked (NaN) are counted, never averaged.
    interval_m : float
        Length of the depth intervals, from a multiple of it. [m]
    bit_diameter_mm : float, optional
        Bit diameter for the MSE; default ``meta["bit_diameter_mm"]``; without it the
        MSE is not computed (``mse_torque`` = ``none``). [mm]
    torque_location : {"bit", "surface"}, optional
        Where the torque was measured; default ``meta["torque_location"]``, else
        ``surface`` (a rig's torque channel: string friction included, so the MSE is an
        upper bound of the bit's).
    reason : str
        Why the log is analysed by interval (kept in the result).

    Returns
    -------
    IntervalResult

    Raises
    ------
    InputError
        No depth or WOB column, a non-positive interval, no valid depth.

    Notes
    -----
    Each row of a depth-indexed log stands for the same drilled length, so WOB, rpm
    and torque are depth-weighted means of the valid rows; the interval's ROP is
    drilled length / drilling time, the harmonic mean of the positive row ROPs; the
    MSE is the depth-weighted mean of the rows' Teale MSE (energy per volume of the
    interval), over rows where WOB, rpm, torque and a positive ROP are all valid
    (``n_mse``). ``n_<q>`` counts the valid rows of a channel, ``n_masked_<q>`` the rows
    the loader masked as negative or sentinel values.
    """
    df, meta, source = _frame_and_meta(log)
    for col in ("depth_mm", "wob_kN"):
        if col not in df.columns:
            raise InputError(f"{source}: drill-off log has no {col!r} column "
                             f"(columns: {', '.join(map(str, df.columns))})")
    if not (interval_m > 0 and np.isfinite(interval_m)):
        raise InputError(f"interval_m: expected a positive length [m], got {interval_m!r}")
    n = len(df)
    z_m = df["depth_mm"].to_numpy(dtype=float) / 1e3
    if not np.isfinite(z_m).any():
        raise InputError(f"{source}: channel 'depth_mm' has no valid value")
    diam = bit_diameter_mm if bit_diameter_mm is not None else meta.get("bit_diameter_mm")
    loc = torque_location or meta.get("torque_location") or "surface"
    if loc not in ("bit", "surface"):
        raise InputError(f"torque_location: expected 'bit' or 'surface', got {loc!r}")
    ch = {q: df[c].to_numpy(dtype=float) if c in df else np.full(n, np.nan)
          for q, c in _INTERVAL_CHANNELS}
    masked = {q: _masked_rows(log, c, n) for q, c in _INTERVAL_CHANNELS}
    extra = {c: df[c].to_numpy(dtype=float) if c in df else np.full(n, np.nan)
             for c in ("flow_gpm", "spp_psi")}
    row_mse = np.full(n, np.nan)
    if diam:
        ok = (np.isfinite(ch["wob"]) & np.isfinite(ch["rpm"]) & np.isfinite(ch["torque"])
              & (ch["rop"] > 0))
        if ok.any():
            row_mse[ok] = _mse.teale_mse(ch["wob"][ok] * 1e3, ch["torque"][ok], ch["rpm"][ok],
                                         ch["rop"][ok], diam * 1e-3) / 1e6
    key = np.floor(z_m / interval_m)
    rows = []
    for k, b in enumerate(np.unique(key[np.isfinite(key)]), start=1):
        sel = key == b
        row = {"run": str(meta.get("run", meta.get("well", ""))), "interval": k,
               "depth_top_m": float(b * interval_m), "depth_base_m": float((b + 1) * interval_m),
               "n_rows": int(sel.sum())}
        for q, c in _INTERVAL_CHANNELS:
            x = ch[q][sel]
            good = np.isfinite(x) & (x > 0) if q == "rop" else np.isfinite(x)
            row[f"n_{q}"] = int(good.sum())
            row[f"n_masked_{q}"] = int(masked[q][sel].sum())
            if q == "rop":
                row[c] = float(good.sum() / np.sum(1.0 / x[good])) if good.any() else np.nan
            else:
                row[c] = float(x[good].mean()) if good.any() else np.nan
        for c, x in extra.items():
            x = x[sel]
            row[c] = float(np.nanmean(x)) if np.isfinite(x).any() else np.nan
        m = row_mse[sel]
        row["n_mse"] = int(np.isfinite(m).sum())
        row["mse_MPa"] = float(np.nanmean(m)) if np.isfinite(m).any() else np.nan
        row["mse_torque"] = loc if diam else "none (no bit diameter)"
        row["bit_diameter_mm"] = float(diam) if diam else np.nan
        row["source"] = source
        rows.append(row)
    table = pd.DataFrame(rows, columns=list(INTERVAL_TABLE_COLUMNS))
    used = {"interval_m": float(interval_m), "bit_diameter_mm": diam, "torque_location": loc}
    return IntervalResult(table, used, reason, source)


def drilloff_curves(results):
    """Drill-off curves: every step of several runs, sorted by setting and WOB.

    Parameters
    ----------
    results : iterable of DrillOffResult or pandas.DataFrame
        Step tables of `analyse_drilloff`.

    Returns
    -------
    pandas.DataFrame
        The step rows with ``compliance, run, step, wob_kN, wob_kgf, rop_m_per_h,
        rop_ci_low_m_per_h, rop_ci_high_m_per_h, rop_norm_m_per_h, ...``.
    """
    tables = [r.steps if isinstance(r, DrillOffResult) else r for r in results]
    if not tables:
        raise InputError("drilloff_curves: no step tables given")
    out = pd.concat(tables, ignore_index=True)
    return out.sort_values(["compliance", "wob_kN"], kind="stable").reset_index(drop=True)


@dataclass
class FounderResult:
    """Founder point of a drill-off curve (two-segment continuous regression).

    Attributes
    ----------
    founder_kN : float
        WOB at the break. [kN]
    ci_kN : tuple of float
        Interval of the break from inverting the F test of SSE(psi). [kN]
    slope_below, slope_above : float
        ROP slopes below and above the break. [m/h per kN]
    p_value : float
        F test of the hinge model against one straight line. [-]
    detected : bool
        p < alpha and the slope above is smaller than below.
    """

    founder_kN: float
    ci_kN: tuple
    slope_below: float
    slope_above: float
    p_value: float
    detected: bool
    sse: float


def _hinge_fit(x, y, wts, psi):
    X = np.column_stack([np.ones_like(x), x, np.clip(x - psi, 0.0, None)])
    sw = np.sqrt(wts)
    beta, *_ = np.linalg.lstsq(X * sw[:, None], y * sw, rcond=None)
    r = (y - X @ beta) * sw
    return beta, float(r @ r)


def founder_point(wob_kN, rop, rop_se=None, alpha=0.05, grid=400):
    """Founder point: the WOB beyond which ROP stops rising linearly.

    Parameters
    ----------
    wob_kN : array_like
        Step WOBs. [kN]
    rop : array_like
        Step ROPs (or normalised ROPs). [m/h]
    rop_se : array_like, optional
        Standard errors of the ROPs: weights 1/se^2. [m/h]
    alpha : float
        Level of the test and of the interval (1 - alpha). [-]
    grid : int
        Candidate breaks between the 2nd and the second-to-last WOB.

    Returns
    -------
    FounderResult

    Raises
    ------
    InputError
        Fewer than 5 points (a hinge has 4 parameters).

    Notes
    -----
    Model ROP = b0 + b1 W + b2 max(W - psi, 0) fitted by (weighted) least
    squares for every psi on a grid; psi-hat minimises SSE(psi). The test of
    b2 = 0 is F = (SSE_line - SSE(psi-hat)) / (SSE(psi-hat)/(n - 4)) with
    (2, n - 4) degrees of freedom (psi is not identified under the null, so
    this is approximate). The interval is {psi : (SSE(psi) - SSE_min) /
    (SSE_min/(n - 4)) <= F_{1, n-4}(1 - alpha)} (Lerman 1980).

    References
    ----------
    Lerman, P.M. (1980). Fitting segmented regression models by grid search.
    Appl. Statist. 29(1), 77-84. https://doi.org/10.2307/2346413
    """
    x = np.asarray(wob_kN, dtype=float)
    y = np.asarray(rop, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    wts = np.ones_like(x) if rop_se is None else 1.0 / np.asarray(rop_se, dtype=float) ** 2
    ok &= np.isfinite(wts)
    x, y, wts = x[ok], y[ok], wts[ok]
    n = x.size
    if n < 5:
        raise InputError(f"founder_point: {n} points, at least 5 needed for a two-segment fit")
    wts = wts / wts.mean()
    xs = np.sort(np.unique(x))
    if xs.size < 4:
        raise InputError("founder_point: fewer than 4 distinct WOBs")
    psis = np.linspace(xs[1], xs[-2], grid)
    sse = np.array([_hinge_fit(x, y, wts, p)[1] for p in psis])
    j = int(np.argmin(sse))
    beta, sse_min = _hinge_fit(x, y, wts, psis[j])
    X1 = np.column_stack([np.ones_like(x), x]) * np.sqrt(wts)[:, None]
    b1, *_ = np.linalg.lstsq(X1, y * np.sqrt(wts), rcond=None)
    r1 = y * np.sqrt(wts) - X1 @ b1
    sse_line = float(r1 @ r1)
    dfr = n - 4
    s2 = sse_min / dfr if dfr > 0 else np.nan
    if dfr > 0 and s2 > 0:
        f_stat = (sse_line - sse_min) / 2.0 / s2
        p = float(stats.f.sf(f_stat, 2, dfr))
        inside = (sse - sse_min) / s2 <= stats.f.ppf(1 - alpha, 1, dfr)
        ci = (float(psis[inside].min()), float(psis[inside].max()))
    else:
        p, ci = (0.0 if sse_min < 1e-12 * max(sse_line, 1e-300) else np.nan), \
            (float(psis[j]), float(psis[j]))
    below, above = float(beta[1]), float(beta[1] + beta[2])
    detected = bool(np.isfinite(p) and p < alpha and above < below)
    return FounderResult(float(psis[j]), ci, below, above, p, detected, sse_min)
