"""The DEM surrogate as a loop model: every drill-off step predicted from the DEM.

`DemRopModel` predicts a step's ROP from a fitted `DemSurrogate`
(`reports.validation.dem_surrogate`; the mapping -- WOB per cutter, strength
scaling, kinematics at rated rpm -- is stated there) with no constant fitted on
the measured data. The loop then traces the residual exactly as for the
reduced-order model: each effect the DEM lacks (rpm sag, bit wear, imperfect
cleaning, a spring stack going flat...) enters as the same law as in
`reports.validation.rom`, applied to the DEM's depth of cut:

- ``bhp_holddown``, ``bit_wear``: d <- d/(1 + q p/100), d <- d/(1 + omega L);
- ``load_sharing``: W_c <- W_c/rho (the engaged cutters carry the load);
- ``spring_closure``: the DEM's compliance benefit g = d_setting/d_rigid at the
  same W_c shrinks to 0 between W_open and W_open + span;
- ``bit_bounce``: d (1 - beta) on bouncing compliant steps;
- ``rpm_sag``: N <- N_rated (N_meas/N_rated)^theta;
- ``poor_cleaning``: ROP <- ROP/(1 + c ROP);
- ``dem_scale``: d <- s d, the 2-D single-cutter DEM's cutter width and
  geometry differ from the bit's (a level the DEM cannot know);
- ``tool_benefit``: g <- 1 + kappa (g - 1), the DEM's compliance benefit
  g = d_setting/d_rigid is over- or understated by its one-cutter, 2-D tool
  dynamics (kappa = 1: the DEM's benefit);
- generic: ROP exp(beta z(v)).

The surrogate's own parameter uncertainty (``noise_var`` set, as `loop_dem`
does through `DemRopModel.with_surrogate_uncertainty`): the constants theta of
the surrogate come from a finite DEM sweep (statsmodels WLS, covariance
Sigma), so every step's log prediction carries a correlated error. By the
delta method through the DOC -> ROP mapping (ln ROP = ln(n_track N 60 u) +
ln d(theta), with the DEM-to-bit constants at their fitted values),

    Cov(ln ROP_i, ln ROP_j) = J_i Sigma J_j',    J_i = d ln ROP_i / d theta

(J by central differences; for the bare power law J_i is the design row
[1_s, ln W_c, -P]). The loop's fits are then generalised least squares with
the residual covariance s^2 I + J Sigma J': residuals are whitened by the
Cholesky factor of I + J Sigma J'/s^2, as the reduced-order model does with
its calibration covariance, so a residual pattern that a different draw of
the DEM constants could produce (a level or WOB slope per setting) counts as
noise. s^2, the lab's own scatter on the log scale, is not known from the
sweep; it is estimated once, from the initial model's least-squares residual
on the measured steps, by moments with the DEM term taken out:
s^2 = (RSS_0 - tr(M J Sigma J'))/(n - p_0), M = I - H the initial fit's
residual maker (floored at `NOISE_FLOOR_FRACTION` of RSS_0/(n - p_0)). The
same J, Sigma and s^2 serve every model of the loop, so nested fits stay
comparable.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from labdata.errors import InputError

from .dem_surrogate import (PSI_PA, DemSurrogate, _check_cutters, _check_positive,
                            default_cutters_per_track, dem_step_predictions, dem_ucs_mpa,
                            fit_dem_surrogate, read_dem_sweep)
from .rom import BOUNCE_LOAD_RATIO, EFFECT_LAWS, BitRockROM, _col, is_rigid

__all__ = ["DemRopModel", "DEM_EFFECT_LAWS", "as_surrogate", "NOISE_FLOOR_FRACTION"]

NOISE_FLOOR_FRACTION = 0.01  # s^2 never below 1 % of the initial model's residual variance

DEM_EFFECT_LAWS = dict(EFFECT_LAWS, dem_scale=(
    ("dem_scale",), "wob_kN", "2-D DEM to bit: depth of cut x s (cutter width, geometry)"),
    tool_benefit=(("kappa_tool",), "compliance",
                  "DEM compliance benefit scaled: g <- 1 + kappa (g - 1)"))
_DEM_ONLY = ("dem_scale", "tool_benefit")


def as_surrogate(sweep, law="power") -> DemSurrogate:
    """A `DemSurrogate` from a surrogate, a sweep table or a sweep CSV path."""
    if isinstance(sweep, DemSurrogate):
        return sweep
    if isinstance(sweep, pd.DataFrame):
        return fit_dem_surrogate(sweep, law=law)
    return fit_dem_surrogate(read_dem_sweep(sweep), str(sweep), law=law)


@dataclass(frozen=True)
class DemRopModel(BitRockROM):
    """Step ROP from the DEM surrogate, plus the effects the loop adds.

    Parameters
    ----------
    surrogate : DemSurrogate
        Fitted on a DEM sweep.
    ucs_dem_mpa : float, optional
        UCS of the DEM specimen; default `dem_ucs_mpa`. [MPa]
    cutters_per_track : int, optional
        See `dem_step_predictions`. [-]
    setting_map : tuple of (str, str), optional
        Step compliance label -> surrogate setting.
    noise_var : float, optional
        The measured steps' own variance on the log scale; given (and ``gls``),
        fits are GLS with the surrogate's parameter covariance (module notes). [-]
    jac_effects : tuple of str
        Effects of the model at which the surrogate Jacobian J is evaluated.
    jac_params : tuple of (str, float)
        Their parameter values there.
    """

    surrogate: DemSurrogate = None
    ucs_dem_mpa: float = None
    cutters_per_track: int = None
    setting_map: tuple = ()
    noise_var: float = None
    jac_effects: tuple = ()
    jac_params: tuple = ()
    name = "dem-surrogate"

    def __post_init__(self):
        super().__post_init__()
        if not isinstance(self.surrogate, DemSurrogate):
            raise InputError("DemRopModel: surrogate must be a fitted DemSurrogate "
                             "(fit_dem_surrogate)")
        if self.ucs_dem_mpa is None:
            object.__setattr__(self, "ucs_dem_mpa", dem_ucs_mpa())

    def with_effect(self, effect):
        if effect in _DEM_ONLY:
            return replace(self, effects=self.effects + (effect,))
        return super().with_effect(effect)

    def used_columns(self) -> set:
        cols = {"wob_kN", "ucs_mpa", "compliance", "rated_rpm", "cutters", self.target}
        if self.surrogate.pressure_term:
            cols.add("bhp_psi")
        for e in self.effects:
            cols.add(DEM_EFFECT_LAWS[e][1])
        return cols | set(self.generic) | set(self.groups)

    def describe(self) -> list[str]:
        form = ("ln d = a_s + b_s ln W_c - c P" if self.surrogate.law == "power"
                else "d = b_s (W_c - W0_s) - c P")
        sur = self.surrogate
        warn = (f"; {sur.n_unsettled} of {sur.n_rows} DEM runs had not settled within the cut "
                "(transient DOC)" if sur.n_unsettled else "")
        gls = ([f"GLS: residual covariance s^2 I + J Sigma J' (the surrogate's parameter "
                f"covariance through the DOC->ROP mapping), s = {np.sqrt(self.noise_var):.3g} "
                "on ln ROP"] if self._uses_gls() else [])
        return [f"base: DEM surrogate ({sur.source}) {form}, "
                f"d x UCS_DEM/UCS ({self.ucs_dem_mpa:.4g} MPa), ROP = n_track d N_rated{warn}"] + \
            [f"{e}: {DEM_EFFECT_LAWS[e][2]}" for e in self.effects] + \
            [f"generic: exp(beta z({c}))" for c in self.generic] + gls

    def _fixed(self, d):
        return {}

    def _level_is_free(self):
        return "dem_scale" in self.effects

    def _few_parameters(self):
        return True

    def _spec(self, d):
        names, x0, lo, hi = [], [], [], []

        def add(n, v, a, b):
            names.append(n); x0.append(v); lo.append(a); hi.append(b)  # noqa: E702
        rest = replace(self, effects=tuple(e for e in self.effects if e not in _DEM_ONLY))
        if "dem_scale" in self.effects:
            add("dem_scale", 1.0, 1e-3, 1e3)
        if "tool_benefit" in self.effects:
            add("kappa_tool", 1.0, 0.0, 10.0)
        BitRockROM._spec_effects(rest, d, add)
        return names, np.array(x0, float), np.array(lo, float), np.array(hi, float)

    def calibrate(self, table):
        raise InputError("the DEM model takes no constant from measured data (calibrate "
                         "applies to the reduced-order model)")

    def _data(self, table, where="DemRopModel"):
        d = BitRockROM._data(replace(self, effects=tuple(e for e in self.effects
                                                         if e not in _DEM_ONLY)), table, where)
        sur = self.surrogate
        d["cutters"] = _col(table, "cutters", where)
        smap = dict(self.setting_map)
        setting = np.array([str(smap.get(str(c), c)) for c in d["label"]], dtype=object)
        unknown = sorted(set(setting) - set(sur.seed_sd))
        if unknown:
            raise InputError(f"{where}: compliance setting(s) {unknown} not in the DEM sweep "
                             f"{sur.source} (swept: {sur.settings})")
        p_mpa = (np.maximum(_col(table, "bhp_psi", where), 0.0) * PSI_PA / 1e6
                 if sur.pressure_term and "bhp_psi" in table.columns else np.zeros(len(table)))
        d["setting"], d["p_mpa"] = setting, p_mpa
        d.update(self._surrogate_terms(setting, p_mpa, sur.params))
        if "ra" not in d and {"spring_closure", "tool_benefit"} & set(self.effects):
            raise InputError(f"{where}: spring_closure and tool_benefit need a rigid setting "
                             f"in the DEM sweep (swept: {sur.settings})")
        _check_positive(where, {"wob_kN": d["wob_kN"], "rated_rpm": d["rated_rpm"],
                                "ucs_mpa": d["ucs_mpa"]})
        _check_cutters(where, d["cutters"])
        d["wc"] = d["wob_kN"] / d["cutters"]
        d["u"] = self.ucs_dem_mpa / d["ucs_mpa"]
        d["nt"] = (default_cutters_per_track(d["cutters"]) if self.cutters_per_track is None
                   else np.full(len(table), float(self.cutters_per_track)))
        if "bit_bounce" in self.effects:
            d["bounce"] = (d["wob_sd_kN"] / np.maximum(d["wob_kN"], 1e-9) > BOUNCE_LOAD_RATIO) \
                & ~np.array([is_rigid(v) for v in d["label"]])
        return d

    def _surrogate_terms(self, setting, p_mpa, pr):
        """Per-row surrogate terms (a_s, b_s, c P and the rigid setting's a, b) for the
        surrogate parameters ``pr``."""
        out = {"sa": np.array([pr[f"a_{s}"] for s in setting]),
               "sb": np.array([pr.get(f"b_{s}", pr.get("b", np.nan)) for s in setting]),
               "cp": pr.get("c_per_MPa", 0.0) * p_mpa}
        rigid = [s for s in self.surrogate.settings if is_rigid(s)]
        if rigid:
            r = rigid[0]
            out["ra"] = np.full(len(setting), pr[f"a_{r}"])
            out["rb"] = np.full(len(setting), pr.get(f"b_{r}", pr.get("b", np.nan)))
        return out

    # -- the surrogate's parameter uncertainty (module notes) --------------------------
    def _uses_gls(self):
        return bool(self.gls and self.noise_var is not None and self.noise_var > 0)

    def surrogate_jacobian(self, d):
        """J = d ln ROP / d theta (rows: steps of data ``d``; columns: the surrogate's
        parameters in `DemSurrogate.names`), by central differences at the Jacobian
        point (``jac_effects`` with ``jac_params``). [ln(m/h) per parameter unit]"""
        sur = self.surrogate
        at = replace(self, effects=tuple(self.jac_effects), generic=(), groups=(), gls=False)
        p = dict(self.jac_params)
        sub = {k: v for k, v in d.items() if k != "_cache"}
        jac = np.empty((len(d["wob_kN"]), len(sur.names)))
        for j, name in enumerate(sur.names):
            h = 1e-5 * max(1.0, abs(sur.params[name]))
            lp = []
            for sign in (1.0, -1.0):
                pr = dict(sur.params)
                pr[name] += sign * h
                dd = dict(sub, **self._surrogate_terms(d["setting"], d["p_mpa"], pr))
                lp.append(np.log(np.maximum(at.predict_arrays(dd, p), 1e-300)))
            jac[:, j] = (lp[0] - lp[1]) / (2.0 * h)
        return jac

    def surrogate_covariance(self, table) -> np.ndarray:
        """Covariance of the steps' log ROP predictions from the surrogate's parameter
        covariance: J Sigma J' (delta method). [ln(m/h)^2]"""
        jac = self.surrogate_jacobian(self._data(table, "DemRopModel.surrogate_covariance"))
        return jac @ np.asarray(self.surrogate.cov, float) @ jac.T

    def _whitener(self, d):
        """L^-1 with L L' = I + J Sigma J'/s^2 (module notes)."""
        jac = self.surrogate_jacobian(d)
        v = np.eye(len(jac)) + jac @ np.asarray(self.surrogate.cov, float) @ jac.T \
            / self.noise_var
        return np.linalg.inv(np.linalg.cholesky(v))

    def with_surrogate_uncertainty(self, table) -> "DemRopModel":
        """A copy whose fits are GLS with the surrogate's parameter covariance.

        The Jacobian point is this model at its least-squares fit on ``table``;
        the steps' own log-scale variance is estimated from that fit by moments,
        s^2 = (RSS_0 - tr(M J Sigma J'))/(n - p_0) (module notes).

        Parameters
        ----------
        table : pandas.DataFrame
            The measured steps the loop runs on.
        """
        ols = replace(self, gls=False, noise_var=None)
        f0 = ols.fit(table)
        at = replace(ols, jac_effects=self.effects,
                     jac_params=tuple((k, float(f0.params[k])) for k in f0.free))
        cov = at.surrogate_covariance(table)
        dof = max(f0.n - f0.n_free, 1)
        tr_m = float(np.trace(cov))
        if f0.n_free:
            q = np.linalg.qr(f0.jac)[0]
            tr_m -= float(np.trace(q.T @ cov @ q))
        s2_ols = f0.rss / dof
        if not s2_ols > 0:  # an exact fit leaves no residual to weight
            return replace(at, gls=self.gls, noise_var=None)
        s2 = max((f0.rss - tr_m) / dof, NOISE_FLOOR_FRACTION * s2_ols)
        return replace(at, gls=self.gls, noise_var=float(s2))

    def predict_arrays(self, d, p):
        """ROP from the surrogate with the active effects. [m/h]"""
        wc = d["wc"] / p["rho"] if "load_sharing" in self.effects else d["wc"]
        law = self.surrogate.doc_m_from_terms
        doc = law(d["sa"], d["sb"], wc, d["cp"]) * d["u"]  # [m] in the measured rock
        if {"spring_closure", "tool_benefit"} & set(self.effects):
            dr = law(d["ra"], d["rb"], wc, d["cp"]) * d["u"]
            gm1 = doc / dr - 1.0
            if "tool_benefit" in self.effects:
                gm1 = gm1 * p["kappa_tool"]
            if "spring_closure" in self.effects:
                wf = p["w_open_kN"] + p["span_kN"]
                gm1 = gm1 * np.clip((wf - d["wob_kN"]) / p["span_kN"], 0.0, 1.0)
            doc = dr * (1.0 + gm1)
        if "dem_scale" in self.effects:
            doc = doc * p["dem_scale"]
        if "bhp_holddown" in self.effects:
            doc = doc / (1.0 + p["q_per_100psi"] * d["bhp_psi"] / 100.0)
        if "bit_wear" in self.effects:
            doc = doc / (1.0 + p["omega_per_m"] * d["cum_depth_m"])
        if "bit_bounce" in self.effects:
            doc = doc * np.where(d["bounce"], 1.0 - p["beta_bounce"], 1.0)
        n = d["rated_rpm"]
        if "rpm_sag" in self.effects:
            n = n * (d["rpm"] / n) ** p["theta"]
        return self._rop_effects(d["nt"] * doc * n * 60.0, d, p)

    def prediction_interval(self, table, confidence=0.95) -> pd.DataFrame:
        """The base DEM prediction per step with its seed-scatter interval (no effects;
        `BitRockROM`-style constants such as ``dem_scale`` are not in it, so the loop
        attaches it only to an initial model without effects)."""
        return dem_step_predictions(self.surrogate, table, self.ucs_dem_mpa,
                                    self.cutters_per_track, dict(self.setting_map), confidence)
