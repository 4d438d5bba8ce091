"""Reduced-order bit-rock model (ROM): step ROP from WOB, rpm, UCS, bit and tool.

A drag-bit law of the Detournay-Defourny type predicts the depth of cut per
revolution from the weight on bit; a kinematic relation turns it into a rate
of penetration. The model predicts a whole campaign in well under a
millisecond, so the validation loop can re-fit it hundreds of times, and each
effect the loop traces is put in as physics (a changed law), not as a
regression term.

Base model
----------
Depth of cut per revolution (cutting regime above a threshold, a founder
point above which extra WOB is only partly used):

    k = kappa / (UCS_eff a)                                   [mm/rev per kN]
    d = k <W - W_t>                                 W <= W_f
    d = k (W_f - W_t) + r k (W - W_f)               W >  W_f

(W weight on bit [kN], a bit radius [mm], UCS [MPa], <.> = max(., 0)).
Axial tool factor (rigid string = 1; a compliant pVARD setting raises the
depth of cut in proportion to the position of the WOB in the calibration
range, x = (W - W_lo)/(W_hi - W_lo)):

    g = 1 + b0_c + b1_c x,     d <- g d

Kinematics with the rotary speed of the rig's nominal sag law (calibrated on
the calibration table's measured rpm, zero when it has none):

    N = N_rated (1 - s W / W_hi),     ROP = 0.06 d N      [m/h, d in mm, N in rpm]

Effects (each a change of a law, with a parameter whose null value gives the
base model back; `EFFECT_LAWS`)
----------------------------------------------------------------------------
- ``rpm_sag``: actual rpm into the kinematics, N <- N (N_meas/N)^theta
  (theta = 1: the measured departure passes fully into ROP).
- ``bit_wear``: wear state from the cumulative depth drilled L [m] in the
  cutting law, k <- k / (1 + omega L); wear length L_w = 1/omega.
- ``bhp_holddown``: chip hold-down, effective strength rising with the
  bottom-hole pressure p [psi], UCS_eff = UCS (1 + q p / 100); p_h = 100/q.
- ``spring_closure``: flat-load stop of the spring stack, the compliance
  benefit vanishes between W_open and W_flat = W_open + span:
  g <- 1 + (g - 1) clip((W_flat - W)/span, 0, 1).
- ``bit_bounce``: a compliant bit that leaves the rock (dynamic load ratio
  sd(W)/W above `BOUNCE_LOAD_RATIO`) loses a fraction beta of its depth of cut.
- ``poor_cleaning``: cuttings reground under the bit,
  ROP <- ROP / (1 + c ROP); ROP_c = 1/c.
- ``load_sharing``: cutter-count / load-sharing mismatch, the threshold
  scales with the effectively engaged cutters, W_t <- rho W_t.
- generic: any recorded variable v not used by the model,
  ROP <- ROP exp(beta (v - mean v)/sd v).

Calibration is least squares on log ROP (multiplicative scatter, e.g. the
rock's strength varying between cylinders, becomes additive).

References
----------
Detournay, E., Defourny, P. (1992). A phenomenological model for the drilling
action of drag bits. Int. J. Rock Mech. Min. Sci. 29(1), 13-23.
https://doi.org/10.1016/0148-9062(92)91041-3

Detournay, E., Richard, T., Shepherd, M. (2008). Drilling response of drag
bits: theory and experiment. Int. J. Rock Mech. Min. Sci. 45(8), 1347-1360.
https://doi.org/10.1016/j.ijrmms.2008.01.010
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
from scipy import optimize, stats

from labdata.errors import InputError

__all__ = ["BitRockROM", "RomFit", "EFFECT_LAWS", "BOUNCE_LOAD_RATIO", "ROM_COLUMNS",
           "founder_depth_of_cut_mm", "is_rigid"]

BOUNCE_LOAD_RATIO = 0.05  # WOB channel noise is ~1 %; a bouncing bit shows 10-30 %
ROM_COLUMNS = ("wob_kN", "ucs_mpa", "bit_diameter_mm", "compliance", "rated_rpm")

# effect -> (its parameters, the column it needs, the law in words); initial values and
# bounds are in BitRockROM._spec
EFFECT_LAWS = {
    "rpm_sag": (("theta",), "rpm", "actual rpm into the kinematics: N <- N (N_meas/N)^theta"),
    "bit_wear": (("omega_per_m",), "cum_depth_m",
                 "wear state in the cutting law: k <- k / (1 + omega L_cum)"),
    "bhp_holddown": (("q_per_100psi",), "bhp_psi",
                     "chip hold-down: UCS_eff = UCS (1 + q p/100 psi)"),
    "spring_closure": (("w_open_kN", "span_kN"), "wob_kN",
                       "flat-load stop: compliance benefit vanishes from W_open to W_flat"),
    "bit_bounce": (("beta_bounce",), "wob_sd_kN",
                   "bit bounce: depth of cut x (1 - beta) where sd(W)/W > 0.05 on a "
                   "compliant tool"),
    "poor_cleaning": (("c_h_per_m",), "rop", "regrinding: ROP <- ROP / (1 + c ROP)"),
    "load_sharing": (("rho",), "cutters", "load-sharing mismatch: W_t <- rho W_t"),
}
_BASE = ("log_kappa", "threshold_kN", "founder_kN", "founder_ratio")


def is_rigid(label) -> bool:
    """True for a rigid-string compliance label (``rigid``, ``pvard-stiff`` is not rigid)."""
    return "rigid" in str(label).lower()


def founder_depth_of_cut_mm(wob_kN, k, threshold_kN, founder_kN, ratio):
    """Depth of cut per revolution of the threshold-founder law.

    Parameters
    ----------
    wob_kN : array_like
        Weight on bit. [kN]
    k : array_like
        Penetration per unit WOB, kappa/(UCS a). [mm/rev/kN]
    threshold_kN, founder_kN : array_like
        Threshold and founder WOB. [kN]
    ratio : float
        Slope above the founder point relative to the slope below it. [-]

    Returns
    -------
    numpy.ndarray
        Depth of cut. [mm/rev]

    Notes
    -----
    d = k <W - W_t> for W <= W_f; d = k (W_f - W_t) + r k (W - W_f) above.
    """
    w = np.asarray(wob_kN, dtype=float)
    below = k * np.maximum(w - threshold_kN, 0.0)
    above = k * (max(founder_kN - threshold_kN, 0.0) + ratio * (w - founder_kN))
    return np.where(w > founder_kN, above, below)


def _col(table, name, where):
    if name not in table.columns:
        raise InputError(f"{where}: the table has no {name!r} column (columns: "
                         f"{', '.join(map(str, table.columns))})")
    v = pd.to_numeric(table[name], errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(v)
    if bad.any():
        raise InputError(f"{where}: column {name!r} has a missing or non-numeric value in "
                         f"row {int(np.flatnonzero(bad)[0])}")
    return v


@dataclass(frozen=True)
class BitRockROM:
    """The reduced-order model: base law, calibrated constants and active effects.

    Parameters
    ----------
    base : dict, optional
        Calibrated constants (``log_kappa, threshold_kN, founder_kN, founder_ratio``,
        ``gain_<label>_b0/_b1``, ``sag``, ``wob_lo_kN``, ``wob_hi_kN``). Empty: all
        base constants are fitted (`fit` on the measured table itself).
    effects : tuple of str
        Effects from `EFFECT_LAWS` switched on (their parameters are fitted).
    generic : tuple of str
        Recorded variables entered as ``exp(beta z)`` factors.
    target : str
        Measured ROP column. [m/h]
    """

    base: dict = field(default_factory=dict)
    effects: tuple = ()
    generic: tuple = ()
    target: str = "rop_m_per_h"

    transform = "log"
    name = "bitrock-rom"

    # -- structure ------------------------------------------------------------------------
    def with_effect(self, effect):
        """A copy with one more effect (or generic variable ``generic:<col>``)."""
        if effect.startswith("generic:"):
            return replace(self, generic=self.generic + (effect.split(":", 1)[1],))
        if effect not in EFFECT_LAWS:
            raise InputError(f"effect {effect!r}: not a ROM effect; valid: {sorted(EFFECT_LAWS)}")
        return replace(self, effects=self.effects + (effect,))

    def used_columns(self) -> set:
        cols = set(ROM_COLUMNS) | {self.target}
        for e in self.effects:
            need = EFFECT_LAWS[e][1]
            cols.add(need)
        return cols | set(self.generic)

    def describe(self) -> list[str]:
        return ["base: threshold-founder cutting law x axial tool factor x nominal rpm"] + \
            [f"{e}: {EFFECT_LAWS[e][2]}" for e in self.effects] + \
            [f"generic: exp(beta z({c}))" for c in self.generic]

    # -- parameters -----------------------------------------------------------------------
    def _spec(self, d):
        """Free parameters: (names, x0, lower, upper)."""
        names, x0, lo, hi = [], [], [], []

        def add(n, v, a, b):
            names.append(n); x0.append(v); lo.append(a); hi.append(b)  # noqa: E702
        w = d["wob_kN"]
        if not self.base:
            add("log_kappa", np.log(80.0), np.log(1e-3), np.log(1e6))
            add("threshold_kN", 0.3 * w.min(), 0.0, w.min())
            add("founder_kN", np.quantile(w, 0.7), w.min(), 2 * w.max())
            add("founder_ratio", 0.5, 0.0, 1.0)
            for lab in sorted(d["masks"]):
                add(f"gain_{lab}_b0", 0.0, -0.9, 3.0)
                add(f"gain_{lab}_b1", 0.0, -0.9, 3.0)
        for e in self.effects:
            if e == "rpm_sag":
                add("theta", 0.5, -5.0, 5.0)
            elif e == "bit_wear":
                add("omega_per_m", 0.0, -0.9 / max(d["cum_depth_m"].max(), 1e-9), 1e4)
            elif e == "bhp_holddown":
                add("q_per_100psi", 0.0, -0.9 * 100 / max(d["bhp_psi"].max(), 1e-9), 1e4)
            elif e == "spring_closure":
                span = max(w.max() - w.min(), 1e-6)
                add("w_open_kN", w.max(), w.min() - span, w.max())
                add("span_kN", 0.5 * span, 0.05 * span, 5 * span)
            elif e == "bit_bounce":
                add("beta_bounce", 0.0, -1.0, 0.95)
            elif e == "poor_cleaning":
                add("c_h_per_m", 0.0, -0.9 / max(np.max(d["rop_meas"]), 1e-9), 1e3)
            elif e == "load_sharing":
                add("rho", 1.0, 0.0, 3.0)
        for c in self.generic:
            add(f"beta_{c}", 0.0, -5.0, 5.0)
        return names, np.array(x0, float), np.array(lo, float), np.array(hi, float)

    def _data(self, table, where="BitRockROM"):
        d = {c: _col(table, c, where) for c in ("wob_kN", "ucs_mpa", "bit_diameter_mm",
                                                 "rated_rpm")}
        if "compliance" not in table.columns:
            raise InputError(f"{where}: the table has no 'compliance' column")
        d["label"] = np.array([str(v) for v in table["compliance"]], dtype=object)
        d["masks"] = {lab: d["label"] == lab for lab in set(d["label"]) if not is_rigid(lab)}
        for e in self.effects:
            need = EFFECT_LAWS[e][1]
            if need in ("rop", "wob_kN"):
                continue
            d[need] = _col(table, need, f"{where} (effect {e})")
        if "bit_bounce" in self.effects:
            d["bounce"] = (d["wob_sd_kN"] / np.maximum(d["wob_kN"], 1e-9) > BOUNCE_LOAD_RATIO) \
                & ~np.array([is_rigid(v) for v in d["label"]])
        for c in self.generic:
            d[c] = _col(table, c, f"{where} (generic variable)")
        if not self.base and "rpm" in table.columns:
            d["rpm_cal"] = pd.to_numeric(table["rpm"], errors="coerce").to_numpy(float)
        d["rop_meas"] = (pd.to_numeric(table[self.target], errors="coerce").to_numpy(float)
                         if self.target in table.columns else np.full(len(table), np.nan))
        return d

    def _calibration_constants(self, d):
        """Constants fixed by the table itself when calibrating (WOB range, rpm sag)."""
        w = d["wob_kN"]
        c = {"wob_lo_kN": float(w.min()), "wob_hi_kN": float(w.max())}
        sag = 0.0
        rpm = d.get("rpm_cal")
        if rpm is not None and np.isfinite(rpm).sum() >= 2:
            ok = np.isfinite(rpm)
            u = w[ok] / c["wob_hi_kN"]
            yv = 1.0 - rpm[ok] / d["rated_rpm"][ok]
            sag = float(np.sum(u * yv) / np.sum(u * u))  # through the origin: N(0) = N_rated
        c["sag"] = sag
        return c

    def predict_arrays(self, d, p):
        """ROP for data arrays ``d`` and a full parameter dict ``p``. [m/h]"""
        w = d["wob_kN"]
        # parts that depend only on the base constants are computed once per data set
        key = (p["sag"], p["wob_hi_kN"], p["wob_lo_kN"],
               *(v for k, v in sorted(p.items()) if k.startswith("gain_")))
        cache = d.setdefault("_cache", {})
        if cache.get("key") != key:
            x = (w - p["wob_lo_kN"]) / max(p["wob_hi_kN"] - p["wob_lo_kN"], 1e-12)
            gm1 = np.zeros_like(w)
            for lab, sel in d["masks"].items():
                b0, b1 = p.get(f"gain_{lab}_b0"), p.get(f"gain_{lab}_b1")
                if b0 is None:
                    raise InputError(
                        f"compliance {lab!r} was not in the calibration table (calibrated: "
                        f"{sorted(q[5:-3] for q in p if q.endswith('_b0'))})")
                gm1[sel] = b0 + b1 * x[sel]
            cache.update(key=key, gm1=gm1, a=d["bit_diameter_mm"] / 2.0,
                         n=d["rated_rpm"] * (1.0 - p["sag"] * w / p["wob_hi_kN"]))
        a, n, gm1 = cache["a"], cache["n"], cache["gm1"]
        if "rpm_sag" in self.effects:
            n = n * (d["rpm"] / n) ** p["theta"]
        ucs = d["ucs_mpa"]
        if "bhp_holddown" in self.effects:
            ucs = ucs * (1.0 + p["q_per_100psi"] * d["bhp_psi"] / 100.0)
        k = np.exp(p["log_kappa"]) / (ucs * a)
        if "bit_wear" in self.effects:
            k = k / (1.0 + p["omega_per_m"] * d["cum_depth_m"])
        wt = p["threshold_kN"] * (p["rho"] if "load_sharing" in self.effects else 1.0)
        doc = founder_depth_of_cut_mm(w, k, wt, p["founder_kN"], p["founder_ratio"])
        if "spring_closure" in self.effects:
            wf = p["w_open_kN"] + p["span_kN"]
            gm1 = gm1 * np.clip((wf - w) / p["span_kN"], 0.0, 1.0)
        doc = doc * (1.0 + gm1)
        if "bit_bounce" in self.effects:
            doc = doc * np.where(d["bounce"], 1.0 - p["beta_bounce"], 1.0)
        rop = 0.06 * doc * n
        if "poor_cleaning" in self.effects:
            rop = rop / (1.0 + p["c_h_per_m"] * rop)
        for c in self.generic:
            mu, sd = p[f"_z_{c}"]
            rop = rop * np.exp(p[f"beta_{c}"] * (d[c] - mu) / sd)
        return rop

    # -- fitting --------------------------------------------------------------------------
    supports_start = True

    def fit(self, table, start=None) -> "RomFit":
        """Least-squares fit of the free parameters on log ROP.

        Parameters
        ----------
        table : pandas.DataFrame
            One row per drill-off step: ``wob_kN, ucs_mpa, bit_diameter_mm,
            compliance, rated_rpm`` and the target ROP [m/h], plus the columns the
            active effects need (``rpm, cum_depth_m, bhp_psi, wob_sd_kN``...).
        start : array_like, optional
            Initial values of the free parameters (a previous solution, e.g. the
            full-data fit when cross-validating): one local solve instead of the
            multi-start search.

        Returns
        -------
        RomFit

        Raises
        ------
        InputError
            A missing or non-numeric column, a non-positive measured ROP, or fewer
            rows than free parameters.
        """
        return self._fit_data(self._data(table), start)

    def _fit_data(self, d, start=None):
        y = d["rop_meas"]
        if not np.all(np.isfinite(y) & (y > 0)):
            bad = int(np.flatnonzero(~(np.isfinite(y) & (y > 0)))[0])
            raise InputError(f"BitRockROM.fit: target {self.target!r} must be a positive "
                             f"number in every row; row {bad} is {y[bad]!r}")
        fixed = dict(self.base) if self.base else self._calibration_constants(d)
        for c in self.generic:
            sd = float(np.std(d[c]))
            fixed[f"_z_{c}"] = (float(np.mean(d[c])), sd if sd > 0 else 1.0)
        names, x0, lo, hi = self._spec(d)
        if len(y) <= len(names):
            raise InputError(f"BitRockROM.fit: {len(y)} rows for {len(names)} free parameters")
        ly = np.log(y)

        def full(x):
            p = dict(fixed)
            p.update(zip(names, x))
            return p

        def res(x):
            return ly - np.log(np.maximum(self.predict_arrays(d, full(x)), 1e-12))

        if start is not None and len(start) == len(names):
            starts = [np.asarray(start, float)]
        else:
            starts = self._starts(names, x0, d, ly, full)
        best = None
        for s in starts:
            if len(names) == 0:
                break
            s = np.clip(s, lo, hi)
            if self.base:  # a few effect parameters: a small Levenberg-Marquardt is fastest
                sol = _levenberg_marquardt(res, s, lo, hi)
            else:
                sol = optimize.least_squares(res, s, bounds=(lo, hi), method="trf",
                                             x_scale="jac")
            if best is None or sol.cost < best.cost:
                best = sol
        x = best.x if best is not None else np.zeros(0)
        r = res(x)
        jac = best.jac if best is not None else np.zeros((len(y), 0))
        return RomFit(model=self, params=full(x), free=tuple(names), x=x, resid=r,
                      jac=jac, n=len(y))

    def _starts(self, names, x0, d, ly, full):
        """Initial points: the null values, plus a coarse grid where the law has a kink."""
        starts = [x0]
        grids = []
        w = d["wob_kN"]
        levels = np.unique(np.round(w, 3))
        span = w.max() - w.min()
        if "spring_closure" in self.effects:
            i = names.index("w_open_kN")
            grids.append([(i, wl, i + 1, f * span) for wl in levels[:-1]
                          for f in (0.25, 0.5, 1.0)])
        if not self.base:
            i = names.index("founder_kN")
            grids.append([(i, np.quantile(w, q) + 1e-6, None, None) for q in (0.5, 0.85, 1.0)])
        for grid in grids:  # pick the grid point of least RSS (cheap: one prediction each)
            best, best_rss = None, np.inf
            for i, v, j, u in grid:
                s = x0.copy()
                s[i] = v
                if j is not None:
                    s[j] = u
                r = ly - np.log(np.maximum(self.predict_arrays(d, full(s)), 1e-12))
                rss = float(np.sum(r * r))
                if rss < best_rss:
                    best, best_rss = s, rss
            starts.append(best)
            x0 = best
        return starts

    def cv_predict(self, table, folds, start=None):
        """Held-out predictions over ``folds`` (row-index arrays). [m/h]

        The data are converted once and sliced per fold (the generic
        `reports.validation.crossval.cv_predict` re-reads the table per fold).
        """
        d = self._data(table)
        pred = np.full(len(table), np.nan)
        allrows = np.arange(len(table))
        for test in folds:
            train = np.setdiff1d(allrows, test)
            f = self._fit_data(_take(d, train), start)
            pred[test] = self.predict_arrays(_take(d, test), f.params)
        return pred

    def calibrate(self, table) -> "BitRockROM":
        """Fit every base constant on a calibration table and return the fixed model.

        The returned model predicts new campaigns with its constants fixed; in the
        loop only the parameters of the effects added later are fitted.
        """
        if self.base:
            raise InputError("calibrate: this model is already calibrated")
        f = replace(self, effects=(), generic=()).fit(table)
        return replace(self, base={k: v for k, v in f.params.items()
                                   if not k.startswith("_z_")})


@dataclass
class _Solution:
    x: np.ndarray
    cost: float
    jac: np.ndarray


def _jacobian(res, x, r, lo, hi):
    jac = np.empty((len(r), len(x)))
    for j in range(len(x)):
        h = 1e-7 * max(1.0, abs(x[j]))
        if x[j] + h > hi[j]:
            h = -h
        xj = x.copy()
        xj[j] += h
        jac[:, j] = (res(xj) - r) / h
    return jac


def _levenberg_marquardt(res, x0, lo, hi, max_iter=40, tol=1e-8):
    """Bounded Levenberg-Marquardt (projected steps) for a handful of parameters.

    Cost 0.5 r'r, as `scipy.optimize.least_squares` reports it; the Jacobian of
    the solution is returned for the Gauss-Newton covariance.
    """
    x = np.asarray(x0, float).copy()
    r = res(x)
    cost = 0.5 * float(r @ r)
    lam = 1e-3
    jac = _jacobian(res, x, r, lo, hi)
    for _ in range(max_iter):
        g = jac.T @ r
        a = jac.T @ jac
        dscale = np.diag(a).copy() + 1e-12
        improved = False
        for _ in range(12):
            try:
                step = np.linalg.solve(a + lam * np.diag(dscale), -g)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            xn = np.clip(x + step, lo, hi)
            rn = res(xn)
            cn = 0.5 * float(rn @ rn)
            if np.isfinite(cn) and cn < cost:
                rel = (cost - cn) / max(cost, 1e-300)
                x, r, cost = xn, rn, cn
                lam = max(lam / 5.0, 1e-12)
                improved = True
                break
            lam *= 5.0
        if not improved:
            break
        jac = _jacobian(res, x, r, lo, hi)
        if rel < tol:
            break
    return _Solution(x, cost, jac)


def _take(d, idx):
    out = {k: (v[idx] if isinstance(v, np.ndarray) else v) for k, v in d.items()
           if k != "_cache"}
    out["masks"] = {lab: m[idx] for lab, m in d["masks"].items() if m[idx].any()}
    return out


@dataclass
class RomFit:
    """A fitted ROM: parameters, log residuals and their covariance."""

    model: BitRockROM
    params: dict
    free: tuple
    x: np.ndarray
    resid: np.ndarray
    jac: np.ndarray
    n: int

    @property
    def n_free(self) -> int:
        return len(self.free)

    @property
    def rss(self) -> float:
        """Residual sum of squares on the working (log) scale. [-]"""
        return float(np.sum(self.resid ** 2))

    def predict(self, table) -> np.ndarray:
        """Predicted ROP for the rows of ``table``. [m/h]"""
        d = self.model._data(table, where="RomFit.predict")
        return self.model.predict_arrays(d, self.params)

    def cov(self) -> np.ndarray:
        """Gauss-Newton covariance of the free parameters, s^2 (J'J)^-1."""
        dof = max(self.n - self.n_free, 1)
        s2 = self.rss / dof
        return s2 * np.linalg.pinv(self.jac.T @ self.jac)

    def interval(self, name, confidence=0.95):
        """(estimate, low, high) of one free parameter (t interval)."""
        i = self.free.index(name)
        se = float(np.sqrt(max(self.cov()[i, i], 0.0)))
        t = stats.t.ppf(0.5 + confidence / 2, max(self.n - self.n_free, 1))
        return float(self.x[i]), float(self.x[i] - t * se), float(self.x[i] + t * se)
