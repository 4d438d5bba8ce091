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

or, with ``tool_law="kc"``, a factor driven by the tool's measured axial
stiffness K [N/m] and damping C [N s/m] (from the campaign metadata, damper
results or a DEM sweep's tool columns; `attach_tool_kc`): the dynamic
compliance of the spring-damper element at the axial vibration frequency
omega (the step's ``vib_freq_Hz``, else 4.5 Hz) relative to K_ref = 1 kN/mm,

    phi = K_ref / |K - m omega^2 + i C omega|,     g = 1 + (c0 + c1 x) phi

(m the cutter mass below the spring, `TOOL_CUTTER_MASS_KG`; rigid: phi = 0).
Two shared constants replace the two per setting, so a tool setting never
drilled in the calibration campaign is predicted from its K and C alone.

or, with ``tool_law="axial"``, the factor simulated by the time-domain axial
model (`reports.validation.axial.simulate_axial`: a Detournay cutting/friction
law, calibrated e.g. on DEM cuts, driving the rigid and the pVARD tool with the
step's measured K and C at its WOB and rated rpm): with r the simulated ratio
ROP_pVARD / ROP_rigid,

    g = 1 + a (r - 1)

(a = 1: the simulation's own factor; calibrated like the other constants, so
it measures how much of the simulated compliance effect the data carry; rigid:
r = 1). Options in ``axial`` (dict): ``law`` (a `DetournayLaw`, required),
``cutters`` (2), ``cutters_per_track`` (= cutters), ``mass_kg`` (W/g),
``bit_mass_kg``, ``string_damping_ratio`` (0.1: c_s = 2 x 0.1 sqrt(n_c zeta eps
w (M + m)), the drill-string damping that keeps the bouncing bit bounded;
`AxialTool`), ``revolutions`` (160; fewer leave a bouncing bit's mean ROP
dependent on the start, `simulate_axial`). A step whose simulation has no bounded
drilling state (``runaway``) raises InputError: no factor is made up for it.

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
- group (a categorical column or metadata key g: a rock batch, an operator, a
  bit serial): ROP <- ROP exp(b_g), one offset per level on log ROP; with the
  level (kappa) fitted on the table the offsets sum to zero (L - 1 free
  parameters, the last level's offset minus the sum of the others), with a
  calibrated model every level has its own offset (L free). A level absent from the rows a model
  was fitted on gets offset 0 when predicted (held-out rows of an unseen batch:
  the effect is never learned from its own rows).

Calibration is least squares on log ROP (multiplicative scatter, e.g. the
rock's strength varying between cylinders, becomes additive).

Calibration uncertainty (``gls=True``, a calibrated model): the constants come
from a finite calibration table, so on a new campaign the base model's log
prediction carries a correlated error J S J' (J its derivative with respect to
the constants, S their covariance from the calibration fit). The effect
parameters are then fitted by generalised least squares with the residual
covariance s^2 (I + J S J'/s^2_cal) (s^2_cal the calibration's residual
variance): residuals are whitened by the Cholesky factor, so the nested test
and the effect-size intervals count a pattern the calibration error could
produce (a slightly different threshold, gain or founder point) as noise, not
as an effect.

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

__all__ = ["group_labels", "group_levels", "group_offsets", "BitRockROM", "RomFit", "EFFECT_LAWS", "BOUNCE_LOAD_RATIO", "ROM_COLUMNS",
           "founder_depth_of_cut_mm", "is_rigid", "tool_dynamic_compliance", "attach_tool_kc",
           "TOOL_KC_COLUMNS", "K_REF_N_M", "TOOL_CUTTER_MASS_KG", "DEFAULT_VIB_FREQ_HZ"]

TOOL_KC_COLUMNS = ("tool_stiffness_N_m", "tool_damping_N_s_m")
K_REF_N_M = 1.0e6           # 1 kN/mm: the lab pVARD's order of stiffness (DOMAIN.md: 2e6 N/m)
TOOL_CUTTER_MASS_KG = 0.5   # cutter below the spring (dem.cutting.tool default)
DEFAULT_VIB_FREQ_HZ = 4.5   # the lab's dominant axial vibration (DOMAIN.md)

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


def tool_dynamic_compliance(stiffness_N_m, damping_N_s_m, freq_Hz=DEFAULT_VIB_FREQ_HZ,
                            mass_kg=TOOL_CUTTER_MASS_KG):
    """Dynamic compliance of the tool's spring-damper relative to `K_REF_N_M`.

    Parameters
    ----------
    stiffness_N_m : array_like
        Axial stiffness K; non-finite or non-positive = rigid tool. [N/m]
    damping_N_s_m : array_like
        Axial damping C. [N s/m]
    freq_Hz : array_like
        Axial vibration frequency. [Hz]
    mass_kg : float
        Mass below the spring (the cutter). [kg]

    Returns
    -------
    numpy.ndarray
        phi = K_ref / |K - m omega^2 + i C omega|; 0 for a rigid tool. [-]
    """
    k = np.asarray(stiffness_N_m, float)
    c = np.nan_to_num(np.asarray(damping_N_s_m, float), nan=0.0)
    om = 2.0 * np.pi * np.asarray(freq_Hz, float)
    rigid = ~np.isfinite(k) | (k <= 0)
    ks = np.where(rigid, 1.0, k)
    mag = np.hypot(ks - mass_kg * om ** 2, c * om)
    return np.where(rigid, 0.0, K_REF_N_M / np.maximum(mag, 1e-300))


def attach_tool_kc(steps, kc, where="tool K and C"):
    """Copy of ``steps`` with `TOOL_KC_COLUMNS` from a compliance -> (K, C) map.

    Parameters
    ----------
    steps : pandas.DataFrame
        Step table with ``compliance``.
    kc : dict
        Label -> (stiffness [N/m], damping [N s/m]); rigid labels may be left out.
    where : str
        Name for the messages.

    Raises
    ------
    InputError
        A compliant label without K and C.
    """
    out = steps.copy()
    labels = [str(v) for v in out["compliance"]]
    miss = sorted({lab for lab in labels if lab not in kc and not is_rigid(lab)})
    if miss:
        raise InputError(f"{where}: no stiffness and damping for compliance setting(s) {miss} "
                         f"(known: {sorted(kc)})")
    out["tool_stiffness_N_m"] = [np.inf if is_rigid(lab) else float(kc[lab][0])
                                 for lab in labels]
    out["tool_damping_N_s_m"] = [0.0 if is_rigid(lab) else float(kc[lab][1]) for lab in labels]
    return out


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
    groups : tuple of str
        Categorical columns entered as per-level offsets on log ROP (sum to zero).
    target : str
        Measured ROP column. [m/h]
    """

    base: dict = field(default_factory=dict)
    effects: tuple = ()
    generic: tuple = ()
    target: str = "rop_m_per_h"
    groups: tuple = ()
    tool_law: str = "gain"
    calibration: dict = field(default_factory=dict)
    gls: bool = True
    axial: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.tool_law not in ("gain", "kc", "axial"):
            raise InputError(f"tool_law: expected 'gain' or 'kc', got {self.tool_law!r} "
                             "(or 'axial', with axial={'law': DetournayLaw(...)})")
        if self.tool_law == "axial":
            from .axial import DetournayLaw
            if not isinstance(self.axial.get("law"), DetournayLaw):
                raise InputError("tool_law='axial' needs axial={'law': DetournayLaw(...), ...} "
                                 "(e.g. fit_from_dem_cuts(cuts).law())")
            bad = sorted(set(self.axial) - set(_AXIAL_OPTIONS))
            if bad:
                raise InputError(f"axial: unknown option(s) {bad}; valid: {list(_AXIAL_OPTIONS)}")

    transform = "log"
    name = "bitrock-rom"

    # -- structure ------------------------------------------------------------------------
    def with_effect(self, effect):
        """A copy with one more effect (or generic variable ``generic:<col>``)."""
        if effect.startswith("generic:"):
            return replace(self, generic=self.generic + (effect.split(":", 1)[1],))
        if effect.startswith("group:"):
            return replace(self, groups=self.groups + (effect.split(":", 1)[1],))
        if effect not in EFFECT_LAWS:
            raise InputError(f"effect {effect!r}: not a ROM effect; valid: {sorted(EFFECT_LAWS)}")
        return replace(self, effects=self.effects + (effect,))

    def used_columns(self) -> set:
        cols = set(ROM_COLUMNS) | {self.target}
        if self.tool_law in ("kc", "axial"):
            cols |= set(TOOL_KC_COLUMNS)
        for e in self.effects:
            need = EFFECT_LAWS[e][1]
            cols.add(need)
        return cols | set(self.generic) | set(self.groups)

    def describe(self) -> list[str]:
        tool = {"kc": "K/C dynamic-compliance tool factor",
                "axial": "simulated axial-dynamics (pVARD/rigid) tool factor"}.get(
                    self.tool_law, "axial tool factor per setting")
        return [f"base: threshold-founder cutting law x {tool} x nominal rpm"] + \
            [f"{e}: {EFFECT_LAWS[e][2]}" for e in self.effects] + \
            [f"generic: exp(beta z({c}))" for c in self.generic] + \
            [f"group: exp(b[{c}]) per level of {c}" for c in self.groups]

    # -- parameters -----------------------------------------------------------------------
    def _spec(self, d):
        """Free parameters: (names, x0, lower, upper)."""
        names, x0, lo, hi = [], [], [], []

        def add(n, v, a, b):
            names.append(n); x0.append(v); lo.append(a); hi.append(b)  # noqa: E702
        if not self.base:
            self._spec_base(d, add)
        self._spec_effects(d, add)
        return names, np.array(x0, float), np.array(lo, float), np.array(hi, float)

    def _spec_base(self, d, add):
        w = d["wob_kN"]
        add("log_kappa", np.log(80.0), np.log(1e-3), np.log(1e6))
        add("threshold_kN", 0.3 * w.min(), 0.0, w.min())
        add("founder_kN", np.quantile(w, 0.7), w.min(), 2 * w.max())
        add("founder_ratio", 0.5, 0.0, 1.0)
        if self.tool_law == "kc":
            if np.any(d["phi"] > 0):
                add("kc_c0", 0.0, -0.9 / d["phi"].max(), 3.0 / d["phi"].max())
                add("kc_c1", 0.0, -0.9 / d["phi"].max(), 3.0 / d["phi"].max())
            return
        if self.tool_law == "axial":
            if np.any(d["phi"] != 0):
                add("ax_gain", 1.0, 0.0, 3.0)
            return
        for lab in sorted(d["masks"]):
            add(f"gain_{lab}_b0", 0.0, -0.9, 3.0)
            add(f"gain_{lab}_b1", 0.0, -0.9, 3.0)

    def _spec_effects(self, d, add):
        w = d["wob_kN"]
        for e in self.effects:
            # physical ranges: wear, hold-down and regrinding only take ROP away (a bit
            # does not sharpen with depth), the rpm exponent lies between no and twice
            # the kinematic effect
            if e == "rpm_sag":
                add("theta", 0.5, 0.0, 2.0)
            elif e == "bit_wear":
                add("omega_per_m", 0.0, 0.0, 1e4)
            elif e == "bhp_holddown":
                add("q_per_100psi", 0.0, 0.0, 1e4)
            elif e == "spring_closure":
                span = max(w.max() - w.min(), 1e-6)
                add("w_open_kN", w.max(), w.min() - span, w.max())
                add("span_kN", 0.5 * span, 0.05 * span, 5 * span)
            elif e == "bit_bounce":
                add("beta_bounce", 0.0, 0.0, 0.95)
            elif e == "poor_cleaning":
                add("c_h_per_m", 0.0, 0.0, 1e3)
            elif e == "load_sharing":
                add("rho", 1.0, 0.0, 3.0)
        for c in self.generic:
            add(f"beta_{c}", 0.0, -5.0, 5.0)
        for c in getattr(self, "groups", ()):
            # a model whose level is fixed (calibrated) gets an offset for every level;
            # one with a fitted level gets L - 1 summing to zero with the last
            n_lv = len(group_levels(d[c]))
            for j in range(n_lv - (1 if self._level_is_free() else 0)):
                add(f"group_{c}_{j}", 0.0, -3.0, 3.0)

    def _data(self, table, where="BitRockROM"):
        d = {c: _col(table, c, where) for c in ("wob_kN", "ucs_mpa", "bit_diameter_mm",
                                                 "rated_rpm")}
        if "compliance" not in table.columns:
            raise InputError(f"{where}: the table has no 'compliance' column")
        d["label"] = np.array([str(v) for v in table["compliance"]], dtype=object)
        d["masks"] = {lab: d["label"] == lab for lab in set(d["label"]) if not is_rigid(lab)}
        if self.tool_law == "kc":
            k = _kc_col(table, TOOL_KC_COLUMNS[0], where)
            c = _kc_col(table, TOOL_KC_COLUMNS[1], where)
            f = (pd.to_numeric(table["vib_freq_Hz"], errors="coerce").to_numpy(float)
                 if "vib_freq_Hz" in table.columns else np.full(len(table), np.nan))
            f = np.where(np.isfinite(f) & (f > 0), f, DEFAULT_VIB_FREQ_HZ)
            d["phi"] = tool_dynamic_compliance(k, c, f)
            d["masks"] = {}
        elif self.tool_law == "axial":
            k = _kc_col(table, TOOL_KC_COLUMNS[0], where, "axial")
            c = _kc_col(table, TOOL_KC_COLUMNS[1], where, "axial")
            d["phi"] = _axial_ratio(self.axial, 1e3 * d["wob_kN"], d["rated_rpm"], k, c,
                                    where) - 1.0
            d["masks"] = {}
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
        for c in self.groups:
            if c not in table.columns:
                raise InputError(f"{where}: the table has no {c!r} column (group effect)")
            d[c] = group_labels(table[c])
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
               *(v for k, v in sorted(p.items()) if k.startswith(("gain_", "kc_", "ax_"))))
        cache = d.setdefault("_cache", {})
        if cache.get("key") != key:
            x = (w - p["wob_lo_kN"]) / max(p["wob_hi_kN"] - p["wob_lo_kN"], 1e-12)
            gm1 = np.zeros_like(w)
            if self.tool_law == "kc":
                gm1 = (p.get("kc_c0", 0.0) + p.get("kc_c1", 0.0) * x) * d["phi"]
            elif self.tool_law == "axial":
                gm1 = p.get("ax_gain", 1.0) * d["phi"]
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
        return self._rop_effects(0.06 * doc * n, d, p)

    def _rop_effects(self, rop, d, p):
        """The effects that act on the ROP itself: regrinding and the generic terms."""
        if "poor_cleaning" in self.effects:
            rop = rop / (1.0 + p["c_h_per_m"] * rop)
        for c in self.generic:
            mu, sd = p[f"_z_{c}"]
            rop = rop * np.exp(p[f"beta_{c}"] * (d[c] - mu) / sd)
        for c in getattr(self, "groups", ()):
            lv = p[f"_lv_{c}"]
            free = [p[f"group_{c}_{j}"] for j in range(len(lv)) if f"group_{c}_{j}" in p]
            rop = rop * np.exp(group_offsets(d[c], lv, free))
        return rop

    def _level_is_free(self):
        """Whether the fit has a free overall level (kappa): then group offsets sum to
        zero; a calibrated model's level is fixed and every level gets its offset."""
        return not self.base

    # -- fitting --------------------------------------------------------------------------
    supports_start = True

    def fit(self, table, start=None, init=None) -> "RomFit":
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
        init : dict, optional
            Values of some free parameters to start the multi-start search from
            (the current model's solution when an effect is added: the grid
            search for the new effect's kink is then done around the fitted
            model, not around the null values of every effect).

        Returns
        -------
        RomFit

        Raises
        ------
        InputError
            A missing or non-numeric column, a non-positive measured ROP, or fewer
            rows than free parameters.
        """
        return self._fit_data(self._data(table), start, init)

    def _fit_data(self, d, start=None, init=None):
        y = d["rop_meas"]
        if not np.all(np.isfinite(y) & (y > 0)):
            bad = int(np.flatnonzero(~(np.isfinite(y) & (y > 0)))[0])
            raise InputError(f"BitRockROM.fit: target {self.target!r} must be a positive "
                             f"number in every row; row {bad} is {y[bad]!r}")
        fixed = self._fixed(d)
        for c in self.generic:
            sd = float(np.std(d[c]))
            fixed[f"_z_{c}"] = (float(np.mean(d[c])), sd if sd > 0 else 1.0)
        for c in getattr(self, "groups", ()):
            fixed[f"_lv_{c}"] = group_levels(d[c])
        names, x0, lo, hi = self._spec(d)
        if init:
            x0 = np.clip([float(init.get(n, v)) for n, v in zip(names, x0)], lo, hi)
        if len(y) <= len(names):
            raise InputError(f"BitRockROM.fit: {len(y)} rows for {len(names)} free parameters")
        ly = np.log(y)

        def full(x):
            p = dict(fixed)
            p.update(zip(names, x))
            return p

        white = self._whitener(d) if self._uses_gls() else None

        def res(x):
            r = ly - np.log(np.maximum(self.predict_arrays(d, full(x)), 1e-12))
            return r if white is None else white @ r

        if start is not None and len(start) == len(names):
            starts = [np.asarray(start, float)]
        else:
            starts = self._starts(names, x0, d, ly, full)
        best = None
        for s in starts:
            if len(names) == 0:
                break
            s = np.clip(s, lo, hi)
            if self._few_parameters() or start is not None:  # a local solve: small LM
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

    def _uses_gls(self):
        """Whether the fit is generalised least squares (a calibrated model with its
        calibration covariance; module notes)."""
        return bool(self.gls and self.base and self.calibration)

    def _whitener(self, d):
        """L^-1 with L L' = I + J S J'/s^2_cal (calibration uncertainty; module notes)."""
        cal = self.calibration
        names = [n for n in cal["names"] if n in self.base]
        if not names:
            return None
        cov = np.asarray(cal["cov"], float)
        keep = [cal["names"].index(n) for n in names]
        cov = cov[np.ix_(keep, keep)]
        base_model = replace(self, effects=(), generic=(), groups=(), gls=False)
        p0 = dict(self.base)
        sub = {k: v for k, v in d.items() if k != "_cache"}
        f0 = np.log(np.maximum(base_model.predict_arrays(sub, p0), 1e-300))
        jac = np.empty((len(f0), len(names)))
        for j, n in enumerate(names):
            h = 1e-6 * max(1.0, abs(p0[n]))
            p1 = dict(p0)
            p1[n] = p0[n] + h
            jac[:, j] = (np.log(np.maximum(base_model.predict_arrays(sub, p1), 1e-300)) - f0) / h
        v = np.eye(len(f0)) + jac @ cov @ jac.T / max(cal["s2"], 1e-300)
        return np.linalg.inv(np.linalg.cholesky(v))

    def _fixed(self, d):
        return dict(self.base) if self.base else self._calibration_constants(d)

    def _few_parameters(self):
        """Only effect parameters are free (a calibrated model)."""
        return bool(self.base)

    def _starts(self, names, x0, d, ly, full):
        """Initial points: the null values, plus a coarse grid where the law has a kink."""
        starts = [x0]
        grids = []
        w = d["wob_kN"]
        levels = np.unique(np.round(w, 3))
        span = w.max() - w.min()
        if "spring_closure" in self.effects:
            i = names.index("w_open_kN")
            mids = np.concatenate([levels[:-1], 0.5 * (levels[:-1] + levels[1:])])
            grids.append([(i, wl, i + 1, f * span) for wl in mids
                          for f in (0.15, 0.25, 0.5, 1.0)])
        if "founder_kN" in names:
            i = names.index("founder_kN")
            grids.append([(i, np.quantile(w, q) + 1e-6, None, None) for q in (0.5, 0.85, 1.0)])
        for grid in grids:  # grid points of least RSS (cheap: one prediction each)
            cand = []
            for i, v, j, u in grid:
                s = x0.copy()
                s[i] = v
                if j is not None:
                    s[j] = u
                r = ly - np.log(np.maximum(self.predict_arrays(d, full(s)), 1e-12))
                cand.append((float(np.sum(r * r)), len(cand), s))
            cand.sort(key=lambda c: (c[0], c[1]))
            # a kinked law has local minima next to each other: polish the best three
            # (one when every base constant is free: each polish is then a full solve)
            starts.extend(c[2] for c in cand[:3 if self._few_parameters() else 1])
            x0 = cand[0][2]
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
        f = replace(self, effects=(), generic=(), groups=()).fit(table)
        base = {k: v for k, v in f.params.items() if not k.startswith(("_z_", "_lv_"))}
        if self.tool_law == "kc":
            base.setdefault("kc_c0", 0.0)
            base.setdefault("kc_c1", 0.0)
        if self.tool_law == "axial":
            base.setdefault("ax_gain", 1.0)
        cal = {"names": list(f.free), "cov": f.cov().tolist(),
               "s2": f.rss / max(f.n - f.n_free, 1), "n": f.n}
        return replace(self, base=base, calibration=cal)


@dataclass
class _Solution:
    x: np.ndarray
    cost: float
    jac: np.ndarray


def group_labels(values) -> np.ndarray:
    """Level labels of a categorical column as strings (missing values: ``"<missing>"``)."""
    return np.array(["<missing>" if pd.isna(v) else str(v) for v in values], dtype=object)


def group_levels(labels) -> tuple:
    """The sorted distinct levels of ``labels`` (the coding of a group effect)."""
    return tuple(sorted(set(labels)))


def group_offsets(labels, levels, free):
    """Per-row offset of a group effect: ``free`` for every level, or for the first L - 1
    with minus their sum for the last (sum to zero); 0 for a level not in ``levels``.
    [log ROP]"""
    free = list(free)
    vals = dict(zip(levels, free if len(free) == len(levels) else free + [-float(np.sum(free))]))
    return np.array([vals.get(v, 0.0) for v in labels], float)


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


def _kc_col(table, name, where, law="kc"):
    if name not in table.columns:
        raise InputError(f"{where}: tool_law={law!r} needs column {name!r} (the tool's measured "
                         "K [N/m] and C [N s/m] per step; attach_tool_kc adds them from a "
                         "compliance -> (K, C) map)")
    v = pd.to_numeric(table[name], errors="coerce").to_numpy(float)
    if np.isnan(v).any():
        raise InputError(f"{where}: column {name!r} has a missing or non-numeric value in row "
                         f"{int(np.flatnonzero(np.isnan(v))[0])}")
    return v


_AXIAL_OPTIONS = ("law", "cutters", "cutters_per_track", "mass_kg", "bit_mass_kg",
                  "string_damping_ratio", "revolutions")
_AXIAL_CACHE: dict = {}


def _axial_ratio(opts, wob_N, rpm, stiffness_N_m, damping_N_s_m, where):
    """Simulated ROP_pVARD / ROP_rigid per step (1 for a rigid step); module notes."""
    from .axial import AxialTool, simulate_axial
    law = opts["law"]
    nc = int(opts.get("cutters", 2))
    nt = opts.get("cutters_per_track")
    zs = float(opts.get("string_damping_ratio", 0.1))
    revs = float(opts.get("revolutions", 160.0))
    cfg = (law, nc, nt, opts.get("mass_kg"), opts.get("bit_mass_kg"), zs, revs)

    def rop(w, n, k, c, row):
        key = cfg + (float(w), float(n), float(k), float(c))
        if key not in _AXIAL_CACHE:
            kind = "rigid" if not np.isfinite(k) or k <= 0 else "pvard"
            tool = AxialTool(kind, k if kind == "pvard" else np.nan,
                             c if kind == "pvard" else 0.0, opts.get("mass_kg"),
                             opts.get("bit_mass_kg"))
            # string damping as a ratio of the rigid string on the cutting stiffness
            m_top, m_bit = tool.masses_kg(w, nc)
            cs = 2.0 * zs * np.sqrt(nc * law.cutting_stiffness_N_m * (m_top + m_bit))
            tool = replace(tool, string_damping_N_s_m=cs)
            s = simulate_axial(law, tool, w, n, nc, nt, revolutions=revs).summary
            if s["runaway"]:
                raise InputError(
                    f"{where}: row {row}: the axial simulation of the {kind} tool (WOB {w:.0f} "
                    f"N, {n:g} rpm, K {k:g} N/m, C {c:g} N s/m) has no bounded drilling state "
                    f"(runaway: max lift {s['max_lift_m']:.3g} m, mean ROP "
                    f"{s['rop_m_per_h']:.3g} m/h); raise string_damping_ratio or use a worn "
                    "law")
            if len(_AXIAL_CACHE) > 4096:
                _AXIAL_CACHE.clear()
            _AXIAL_CACHE[key] = s["rop_m_per_h"]
        return _AXIAL_CACHE[key]

    out = np.ones(len(wob_N))
    for i, (w, n, k, c) in enumerate(zip(wob_N, rpm, stiffness_N_m,
                                          np.nan_to_num(damping_N_s_m, nan=0.0))):
        if np.isfinite(k) and k > 0:
            out[i] = rop(w, n, k, c, i) / rop(w, n, np.inf, 0.0, i)
    return out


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
