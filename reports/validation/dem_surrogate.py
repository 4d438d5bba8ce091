"""DEM surrogate: depth of cut per cutter vs WOB per cutter, fitted on a DEM sweep.

A sweep of single-cutter DEM runs (``bitrock dem sweep``: one row per tool or
compliance setting, WOB per cutter, mud pressure and seed) is summarised by a
smooth law of the depth of cut per cutter pass, with the DEM's scatter over
seeds as the model's uncertainty; `dem_step_predictions` maps it onto measured
drill-off steps.

Surrogate law (per setting s: a compliance label, else the tool)
-----------------------------------------------------------------

    ln d = a_s + b_s ln(W_c / 1 kN) - c P                      (d in m)

W_c the WOB per cutter [kN], P the mud pressure [MPa]. A power law in WOB is
the Detournay-Defourny cutting response (d = W_c/(zeta eps w)) with the
threshold and the founder point smoothed out; ``c`` is a chip hold-down
(strength rising with pressure). Fitted by weighted least squares
(statsmodels WLS) on ln d, each row weighted by 1/s_s^2, s_s the pooled
within-cell (same setting, WOB and pressure) standard deviation over seeds of
ln d for that setting; a per-setting slope b_s when the setting has three or
more WOB levels, else one shared slope; no pressure term when the sweep has a
single pressure. Prediction intervals are statsmodels' observation intervals
(parameter uncertainty plus the residual scale, which holds the seed scatter
and any lack of fit); on the d scale they are the exponentials of the ln d
interval.

``law="detournay"``: the Detournay-Defourny cutting regime itself, linear in
WOB above a threshold W0_s,

    d = a_s + b_s W_c - c P = b_s (W_c - W0_s) - c P,   W0_s = -a_s/b_s   (d in mm)

fitted by WLS on d with weights 1/(s_s dbar)^2 (dbar the cell mean: the seed
scatter is relative); its interval is carried to ln d by the delta method.
Use it when the sweep reaches down to the threshold, where a power law bends
the wrong way.

Mapping to a drill-off step (`dem_step_predictions`)
----------------------------------------------------
- WOB per cutter: W_c = WOB / n_cutters (the DEM's cutter carries its share;
  the lab bit has 2 cutters, DOMAIN.md);
- rock strength: DOC at equal cutter load scales inversely with the strength
  (Detournay-Defourny: d = W_c/(zeta eps w), eps ~ UCS):
  d_rock = d_DEM (UCS_DEM / UCS_rock), UCS_DEM the calibrated specimen's
  (`dem.materials.calibrated_ledgerwood().achieved`, 54.3 MPa);
- kinematics: ROP = n_track d N (60 min/h) [m/h], n_track cutters on one
  track (the lab's 2-cutter bit: 2; a field bit: 1) and N the rated rpm -- the
  DEM turns at the rig's rated speed, it knows no rpm sag;
- mud pressure: P = BHP (atmospheric when the step has no ``bhp_psi``);
- compliance setting -> surrogate setting: the step's ``compliance`` label
  (``setting_map`` translates other names).

References
----------
Detournay, E., Defourny, P. (1992). A phenomenological model for the drilling
action of drag bits. Int. J. Rock Mech. Min. Sci. 29(1), 13-23.
https://doi.org/10.1016/0148-9062(92)91041-3
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from labdata.errors import FormatError, InputError

__all__ = ["DEM_SWEEP_COLUMNS", "DemSurrogate", "read_dem_sweep", "check_dem_sweep",
           "fit_dem_surrogate", "dem_step_predictions", "dem_ucs_mpa", "default_sweep_path",
           "tool_kc_from_sweep", "PSI_PA"]

DEM_SWEEP_COLUMNS = ("tool", "wob_N", "pressure_Pa", "seed", "doc_mean_m")
PSI_PA = 6894.757293168
UNSETTLED_FRACTION = 0.2  # |fy_momentum_term_fraction| above which a DEM tool had not settled
_DOC_FLOOR_MM = 1e-6  # below the threshold the linear law gives no cut: a floor keeps ln d finite
LAWS = ("power", "detournay")


def default_sweep_path() -> Path:
    """The shipped lab sweep, ``dem/data/lab_sweep.csv`` (may not exist)."""
    from importlib import resources
    return Path(str(resources.files("dem") / "data" / "lab_sweep.csv"))


def dem_ucs_mpa() -> float:
    """UCS of the calibrated DEM specimen (mean over its seeds). [MPa]

    Raises
    ------
    dem.errors.DemError
        The shipped calibration is missing or unreadable, or holds no UCS summary.
    """
    from dem.errors import DemError
    from dem.materials import calibrated_ledgerwood
    ach = calibrated_ledgerwood().achieved or {}
    for s in ach.get("summary", []):
        if s.get("quantity") == "ucs_MPa":
            return float(s["mean"])
    raise DemError("the shipped calibrated Ledgerwood material has no 'ucs_MPa' entry in "
                   "its achieved summary: the DEM specimen's strength is unknown")


def check_dem_sweep(table, source="<table>", line_offset=0) -> pd.DataFrame:
    """Validate a DEM sweep table; return it with a ``setting`` column.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of ``bitrock dem sweep`` (columns `DEM_SWEEP_COLUMNS`, optionally
        ``compliance, stiffness_N_m, damping_N_s_m, bit_wob_kN``).
    source : str
        File name for the messages.

    Raises
    ------
    FormatError
        A missing column, a non-numeric, non-finite or non-positive value in
        ``wob_N`` or ``doc_mean_m``, a negative pressure, or no rows.
    """
    missing = [c for c in DEM_SWEEP_COLUMNS if c not in table.columns]
    if missing:
        raise FormatError(source, f"DEM sweep table lacks column(s) {missing} (has: "
                                  f"{', '.join(map(str, table.columns))})")
    if len(table) == 0:
        raise FormatError(source, "DEM sweep table has no rows")
    t = table.copy()
    for c in ("wob_N", "pressure_Pa", "doc_mean_m"):
        v = pd.to_numeric(t[c], errors="coerce").to_numpy(float)
        bad = ~np.isfinite(v) | ((v <= 0) if c != "pressure_Pa" else (v < 0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raw = table[c].iloc[i]
            raw = raw.item() if hasattr(raw, "item") else raw
            raise FormatError(source, f"{c} = {raw!r} must be a "
                                      f"{'non-negative' if c == 'pressure_Pa' else 'positive'}"
                                      " number", line=i + 2 + line_offset, channel=c)
        t[c] = v
    lab = t["compliance"] if "compliance" in t.columns else t["tool"]
    if lab.isna().any():
        i = int(np.flatnonzero(lab.isna().to_numpy())[0])
        raise FormatError(source, "empty tool/compliance label", line=i + 2 + line_offset)
    t["setting"] = [str(v) for v in lab]
    return t


def leading_comment_lines(lines) -> int:
    """How many of `lines` (a table file's, in order) are ``#`` comment lines above the
    header: the provenance lines of a shipped DEM sweep. [-]"""
    k = 0
    while k < len(lines) and lines[k].lstrip().startswith("#"):
        k += 1
    return k


def read_dem_sweep(path) -> pd.DataFrame:
    """Read a DEM sweep CSV (``bitrock dem sweep`` output) and validate it.

    Raises
    ------
    FileNotFoundError
        No such file.
    FormatError
        Not a CSV, or see `check_dem_sweep`; the message names the file.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{path}: no such DEM sweep table")
    try:
        text = p.read_text(encoding="utf-8")
        t = pd.read_csv(io.StringIO(text), comment="#")
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise FormatError(p, f"not a readable CSV table: {str(exc).splitlines()[0]}") from None
    # the file's line numbers: the '#' provenance lines above the header are skipped
    offset = leading_comment_lines(text.splitlines())
    return check_dem_sweep(t, str(p), offset)


@dataclass
class DemSurrogate:
    """Fitted surrogate: ln d = a_s + b_s ln W_c - c P with seed-scatter weights.

    Attributes
    ----------
    params : dict
        ``a_<setting>`` [ln m], ``b_<setting>`` or ``b`` [-], ``c_per_MPa`` [1/MPa].
    cov : numpy.ndarray
        Covariance of the parameters (order `names`).
    names : tuple of str
    scale : float
        WLS residual scale (1 when the seed scatter explains all of it). [-]
    seed_sd : dict
        Pooled within-cell sd of ln d over seeds, per setting. [-]
    dof : int
        Residual degrees of freedom.
    wob_range_kN : dict
        Per setting the swept WOB per cutter (min, max). [kN]
    source : str
    """

    params: dict
    cov: np.ndarray
    names: tuple
    scale: float
    seed_sd: dict
    dof: int
    wob_range_kN: dict
    pressure_term: bool
    source: str = "<table>"
    n_rows: int = 0
    law: str = "power"
    pure_dof: int = 0
    n_unsettled: int = 0

    @property
    def lack_of_fit_p(self) -> float:
        """P-value of the lack-of-fit test (NaN without replicated seeds).

        With weights 1/(seed variance) the weighted pure-error sum of squares is the
        pure-error dof, so the lack-of-fit sum is ``scale dof - pure_dof`` on
        ``dof - pure_dof`` degrees of freedom: F = (scale dof - pure_dof) / (dof - pure_dof)
        against F(dof - pure_dof, pure_dof).
        """
        if self.pure_dof <= 0 or self.dof <= self.pure_dof:
            return float("nan")
        f = max(self.scale * self.dof - self.pure_dof, 0.0) / (self.dof - self.pure_dof)
        return float(stats.f.sf(f, self.dof - self.pure_dof, self.pure_dof))

    @property
    def settings(self) -> list:
        return sorted(self.seed_sd)

    def _design(self, setting, wob_kN, pressure_MPa):
        setting = np.asarray(setting, dtype=object)
        lw = (np.log(np.asarray(wob_kN, float)) if self.law == "power"
              else np.asarray(wob_kN, float))
        x = np.zeros((len(lw), len(self.names)))
        for j, n in enumerate(self.names):
            kind, _, lab = n.partition("_")
            if kind == "a":
                x[:, j] = setting == lab
            elif n == "b":
                x[:, j] = lw
            elif kind == "b":
                x[:, j] = np.where(setting == lab, lw, 0.0)
            elif n == "c_per_MPa":
                x[:, j] = -np.asarray(pressure_MPa, float)
        return x

    def predict_log_doc(self, setting, wob_kN, pressure_MPa=0.0, confidence=0.95):
        """ln d with its standard errors.

        Parameters
        ----------
        setting : array_like of str
            Surrogate setting of each row.
        wob_kN : array_like
            WOB per cutter. [kN]
        pressure_MPa : array_like
            Mud pressure. [MPa]
        confidence : float
            Level of the prediction interval. [-]

        Returns
        -------
        pandas.DataFrame
            ``log_doc, se_mean, se_obs, log_lo, log_hi`` (ln m).

        Raises
        ------
        InputError
            A setting the sweep does not have.
        """
        setting = np.asarray([str(s) for s in np.atleast_1d(setting)], dtype=object)
        w = np.broadcast_to(np.asarray(wob_kN, float), setting.shape)
        p = np.broadcast_to(np.asarray(pressure_MPa, float), setting.shape)
        unknown = sorted(set(setting) - set(self.seed_sd))
        if unknown:
            raise InputError(f"DEM surrogate ({self.source}): setting(s) {unknown} not in the "
                             f"sweep (swept: {self.settings})")
        x = self._design(setting, w, p)
        beta = np.array([self.params[n] for n in self.names])
        mu = x @ beta
        se_mean = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", x, self.cov, x), 0.0))
        if self.law == "detournay":  # d [mm] -> ln d [ln m] (delta method)
            d_mm = np.maximum(mu, _DOC_FLOOR_MM)
            se_mean = se_mean / d_mm
            mu = np.log(d_mm * 1e-3)
        s2 = np.array([self.scale * self.seed_sd[s] ** 2 for s in setting])
        se_obs = np.sqrt(se_mean ** 2 + s2)
        t = stats.t.ppf(0.5 + confidence / 2, max(self.dof, 1))
        return pd.DataFrame({"log_doc": mu, "se_mean": se_mean, "se_obs": se_obs,
                             "log_lo": mu - t * se_obs, "log_hi": mu + t * se_obs})

    def doc_m_from_terms(self, a, b, wob_kN, cp):
        """d [m] from per-row parameters a, b and the pressure term c P (fast path)."""
        if self.law == "power":
            return np.exp(a + b * np.log(wob_kN) - cp)
        return np.maximum(a + b * wob_kN - cp, _DOC_FLOOR_MM) * 1e-3

    def predict_doc_m(self, setting, wob_kN, pressure_MPa=0.0):
        """Median depth of cut per cutter pass. [m]"""
        return np.exp(self.predict_log_doc(setting, wob_kN, pressure_MPa)["log_doc"].to_numpy())

    def summary(self) -> pd.DataFrame:
        """Parameters with standard errors and 95 % intervals."""
        se = np.sqrt(np.diag(self.cov))
        t = stats.t.ppf(0.975, max(self.dof, 1))
        est = np.array([self.params[n] for n in self.names])
        return pd.DataFrame({"parameter": self.names, "estimate": est, "se": se,
                             "ci_low": est - t * se, "ci_high": est + t * se})


def fit_dem_surrogate(sweep, source=None, law="power") -> DemSurrogate:
    """Fit the surrogate on a validated sweep table (`read_dem_sweep`, `check_dem_sweep`).

    Parameters
    ----------
    sweep : pandas.DataFrame
        Sweep rows (a ``setting`` column is added when missing).
    source : str, optional
        Name for messages (default the table's ``attrs['source']`` or ``<table>``).
    law : {"power", "detournay", "auto"}
        Depth-of-cut law (module notes); ``auto``: the one with the smaller
        residual scale.

    Returns
    -------
    DemSurrogate

    Raises
    ------
    FormatError
        See `check_dem_sweep`.
    InputError
        Fewer rows than parameters, or a setting with a single WOB level.
    """
    import statsmodels.api as sm
    if law == "auto":  # the law that fits the sweep better (scales are both relative)
        fits = [fit_dem_surrogate(sweep, source, lw) for lw in LAWS]
        return min(fits, key=lambda f: f.scale)
    if law not in LAWS:
        raise InputError(f"DEM surrogate law: expected one of {LAWS} or 'auto', got {law!r}")
    source = source or sweep.attrs.get("source", "<table>")
    t = sweep if "setting" in sweep.columns else check_dem_sweep(sweep, source)
    t = t.reset_index(drop=True)
    w_kN = t["wob_N"].to_numpy(float) / 1e3
    p_MPa = t["pressure_Pa"].to_numpy(float) / 1e6
    y = np.log(t["doc_mean_m"].to_numpy(float))
    lab = t["setting"].to_numpy(object)
    settings = sorted(set(lab))
    levels = {s: np.unique(np.round(w_kN[lab == s], 9)) for s in settings}
    thin = [s for s in settings if len(levels[s]) < 2]
    if thin:
        raise InputError(f"DEM surrogate ({source}): setting(s) {thin} have a single WOB "
                         "level; a depth-of-cut law needs at least two")
    per_slope = all(len(levels[s]) >= 3 for s in settings)
    names = [f"a_{s}" for s in settings] + ([f"b_{s}" for s in settings] if per_slope
                                            else ["b"])
    pressure = len(np.unique(np.round(p_MPa, 9))) > 1
    if pressure:
        names.append("c_per_MPa")
    # seed scatter: pooled within-cell variance of ln d per setting
    cell = pd.DataFrame({"s": lab, "w": np.round(w_kN, 9), "p": np.round(p_MPa, 9), "y": y})
    g = cell.groupby(["s", "w", "p"])["y"]
    dev = (cell["y"] - g.transform("mean")).to_numpy()
    n_cell = g.transform("size").to_numpy()
    seed_sd, pure_dof = {}, 0
    for s in settings:
        m = (lab == s) & (n_cell > 1)
        cells = cell[m].groupby(["w", "p"]).ngroups
        df = int(m.sum()) - cells  # sum over replicated cells of (n - 1)
        pure_dof += max(df, 0)
        seed_sd[s] = float(np.sqrt(np.sum(dev[m] ** 2) / df)) if df > 0 else np.nan
    known = [v for v in seed_sd.values() if np.isfinite(v) and v > 0]
    fallback = float(np.sqrt(np.mean(np.square(known)))) if known else 1.0
    seed_sd = {s: (v if np.isfinite(v) and v > 0 else fallback) for s, v in seed_sd.items()}
    sur = DemSurrogate({n: 0.0 for n in names}, np.zeros((len(names), len(names))),
                       tuple(names), 1.0, seed_sd, 0,
                       {s: (float(levels[s][0]), float(levels[s][-1])) for s in settings},
                       pressure, source, len(t), law)
    x = sur._design(lab, w_kN, p_MPa)
    if len(y) <= len(names):
        raise InputError(f"DEM surrogate ({source}): {len(y)} rows for {len(names)} "
                         "parameters")
    wts = np.array([1.0 / seed_sd[s] ** 2 for s in lab])
    if law == "detournay":  # relative seed scatter on the mm scale
        dbar = np.exp(g.transform("mean").to_numpy()) * 1e3
        y = np.exp(y) * 1e3
        wts = wts / dbar ** 2
    res = sm.WLS(y, x, weights=wts).fit()
    sur.params = dict(zip(names, map(float, res.params)))
    sur.cov = np.asarray(res.cov_params(), float)
    sur.scale = float(res.scale)
    sur.dof = int(res.df_resid)
    sur.pure_dof = int(pure_dof)
    if "fy_momentum_term_fraction" in t.columns:  # the sweep's own settling diagnostic
        f = pd.to_numeric(t["fy_momentum_term_fraction"], errors="coerce").abs()
        sur.n_unsettled = int((f > UNSETTLED_FRACTION).sum())
    return sur


def default_cutters_per_track(cutters):
    """Cutters passing one track per revolution: the lab's 1- or 2-cutter bits put
    them on the same track; a field bit (more cutters, one per track) has 1. [-]"""
    n = np.asarray(cutters, float)
    return np.where(n <= 2.0, n, 1.0)


def _check_positive(where, cols):
    for name, v in cols.items():
        bad = np.flatnonzero(~(v > 0))
        if bad.size:
            raise InputError(f"{where}: column {name!r} must be > 0 (row {int(bad[0])}: "
                             f"{float(v[bad[0]])!r})")


def _check_cutters(where, n_cut):
    bad = np.flatnonzero(~((n_cut >= 1) & (n_cut == np.round(n_cut))))
    if bad.size:
        raise InputError(f"{where}: column 'cutters' must be a whole number >= 1 (row "
                         f"{int(bad[0])}: {float(n_cut[bad[0]])!r})")


def dem_step_predictions(surrogate, steps, ucs_dem_mpa=None, cutters_per_track=None,
                         setting_map=None, confidence=0.95) -> pd.DataFrame:
    """The DEM surrogate's ROP for every drill-off step, with a prediction interval.

    Parameters
    ----------
    surrogate : DemSurrogate
    steps : pandas.DataFrame
        Step table: ``wob_kN, rated_rpm, ucs_mpa, cutters, compliance`` and
        optionally ``bhp_psi``.
    ucs_dem_mpa : float, optional
        UCS of the DEM specimen; default `dem_ucs_mpa`. [MPa]
    cutters_per_track : int, optional
        Cutters passing one track per revolution; default the bit's cutter
        count up to 2 (the lab bit), else 1. [-]
    setting_map : dict, optional
        Step compliance label -> surrogate setting.
    confidence : float
        Level of the prediction interval. [-]

    Returns
    -------
    pandas.DataFrame
        ``setting, wob_cutter_kN, doc_mm, rop_m_per_h, rop_lo_m_per_h,
        rop_hi_m_per_h, log_sd, extrapolated``.

    Raises
    ------
    InputError
        A missing or non-numeric column, a setting not in the sweep.

    Notes
    -----
    ROP = n_track d_DEM(W/n_cutters, P) (UCS_DEM/UCS_rock) N_rated 60 [m/h, d in m].
    """
    from .rom import _col  # the ROM's checked column reader
    where = "DEM surrogate prediction"
    w = _col(steps, "wob_kN", where)
    n_cut = _col(steps, "cutters", where)
    rpm = _col(steps, "rated_rpm", where)
    ucs = _col(steps, "ucs_mpa", where)
    _check_positive(where, {"wob_kN": w, "rated_rpm": rpm, "ucs_mpa": ucs})
    _check_cutters(where, n_cut)
    p = (_col(steps, "bhp_psi", where) * PSI_PA / 1e6 if "bhp_psi" in steps.columns
         else np.zeros(len(steps)))
    if "compliance" not in steps.columns:
        raise InputError(f"{where}: the table has no 'compliance' column")
    p = np.maximum(p, 0.0)  # gauge noise around atmospheric
    if not surrogate.pressure_term:
        p = np.zeros(len(steps))
    setting_map = setting_map or {}
    setting = np.array([str(setting_map.get(str(c), c)) for c in steps["compliance"]],
                       dtype=object)
    wc = w / n_cut
    pr = surrogate.predict_log_doc(setting, wc, p, confidence)
    u = (dem_ucs_mpa() if ucs_dem_mpa is None else float(ucs_dem_mpa)) / ucs
    nt = (default_cutters_per_track(n_cut) if cutters_per_track is None
          else np.full(len(steps), float(cutters_per_track)))
    k = nt * rpm * 60.0 * u
    lo = np.array([surrogate.wob_range_kN[s][0] for s in setting])
    hi = np.array([surrogate.wob_range_kN[s][1] for s in setting])
    return pd.DataFrame({
        "setting": setting, "wob_cutter_kN": wc,
        "doc_mm": np.exp(pr["log_doc"].to_numpy()) * u * 1e3,
        "rop_m_per_h": k * np.exp(pr["log_doc"].to_numpy()),
        "rop_lo_m_per_h": k * np.exp(pr["log_lo"].to_numpy()),
        "rop_hi_m_per_h": k * np.exp(pr["log_hi"].to_numpy()),
        "log_sd": pr["se_obs"].to_numpy(),
        "extrapolated": (wc < lo * (1 - 1e-9)) | (wc > hi * (1 + 1e-9))})


def tool_kc_from_sweep(sweep) -> dict:
    """Compliance setting -> (K [N/m], C [N s/m]) from a sweep's tool columns.

    Settings without finite ``stiffness_N_m`` (a rigid tool) are left out.
    """
    if not {"stiffness_N_m", "damping_N_s_m"} <= set(sweep.columns):
        return {}
    t = sweep if "setting" in sweep.columns else check_dem_sweep(sweep)
    out = {}
    for s, g in t.groupby("setting"):
        k = pd.to_numeric(g["stiffness_N_m"], errors="coerce").to_numpy(float)
        c = pd.to_numeric(g["damping_N_s_m"], errors="coerce").to_numpy(float)
        if np.isfinite(k).any() and np.nanmedian(k) > 0:
            out[str(s)] = (float(np.nanmedian(k)),
                           float(np.nanmedian(c)) if np.isfinite(c).any() else 0.0)
    return out
