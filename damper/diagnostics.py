"""Nonlinearity and rig diagnostics: each gives a number and a plain-language verdict.

Per record (`record_diagnostics`):

``force_distortion``
    Total harmonic distortion of the force (harmonics 2-5, filter gain divided out) beyond
    that of the displacement drive: how far the loop departs from an ellipse.
``restoring_force``
    Restoring-force surface: OLS of force on ``1, x, xdot, x^2, x^3, sign(xdot)`` (the
    nonlinear regressors filtered exactly like the force, cluster-robust by cycle); each
    nonlinear term's share of the force amplitude and its p-value.
``coulomb_friction``
    The friction term's share of the energy dissipated per cycle ``4 Fc X / W_d``.
``yield_friction``
    Dry friction / yield force: the force's switch at each velocity reversal (a rectangular
    loop), ``Fy`` of ``F = F0 + K x + C xdot + Fy sign(xdot)`` fitted cycle by cycle, with its
    cycle-level 95 % interval, as a share of the first-harmonic force amplitude.
``amplitude_shortfall``, ``channel_skew``, ``fixture_inertia``
    Rig checks: measured vs commanded amplitude; how much C would move per 0.1 ms of
    unrecorded channel skew (``dC = K tau``); the inertia ``m w^2`` against K.
``agreement``
    Whether the four estimators agree (K within 1 %, C within 5 %, or within their combined
    random error).

Across records (`dependence_tests`): stiffness or damping against amplitude, preload,
frequency (and any other metadata column, e.g. temperature), with the stack as a fixed effect.

A term counts as present only when it is both statistically significant and large enough to
matter (thresholds below): with 20,000 samples a physically irrelevant 0.1 % effect can be
"significant".

References
----------
Masri, S. F. and Caughey, T. K. (1979). A nonparametric identification technique for
nonlinear dynamic problems. J. Appl. Mech. 46(2), 433-447.
Worden, K. and Tomlinson, G. R. (2001). Nonlinearity in Structural Dynamics. IOP (ch. 7).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .conditioning import Conditioned
from .estimators import _Lazy
from .lsq import lstsq
from .numba_kernels import column_std
from .ols import cluster_ols

__all__ = ["Diagnostic", "force_distortion", "restoring_force", "coulomb_friction",
           "yield_friction",
           "amplitude_shortfall", "channel_skew", "fixture_inertia", "agreement",
           "record_diagnostics", "dependence_tests", "THRESHOLDS"]

THRESHOLDS = {
    "thd_pct": 1.5,              # force THD beyond the drive's that marks a non-elliptical loop
    "term_pct": 1.0,             # nonlinear term's share of the force amplitude
    "p_value": 1e-3,             # significance of a nonlinear term
    "friction_energy_pct": 5.0,  # Coulomb share of the dissipated energy
    "yield_pct": 2.5,            # yield/friction force's share of the force amplitude
    "shortfall_pct": 2.0,        # measured amplitude below commanded
    "agreement_k_pct": 1.0,      # estimators' K spread
    "agreement_c_pct": 5.0,      # estimators' C spread
    "dependence_pct": 2.0,       # change over the tested range
    "dependence_p": 0.01,
}


@dataclass
class Diagnostic:
    """One diagnostic.

    Attributes
    ----------
    name : str
        Stable identifier.
    value : float
        The number behind the verdict (unit in ``unit``).
    unit : str
        Unit of ``value``.
    flagged : bool
        True when the diagnostic found what it tests for (nonlinearity, disagreement ...).
    verdict : str
        Plain-language conclusion with the numbers.
    details : dict
        Supporting numbers.
    """

    name: str
    value: float
    unit: str
    flagged: bool
    verdict: str
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "unit": self.unit,
                "flagged": self.flagged, "verdict": self.verdict,
                "details": {k: v for k, v in self.details.items()
                            if np.isscalar(v) or v is None or isinstance(v, (list, dict))}}


def _kept(cond):
    idx, labels = cond.cycle_index()
    return idx, labels


def _column_std(a):
    """``a.std(axis=0)`` of a C-ordered 2-D array, bit for bit, several times faster.

    numpy reduces axis 0 of a C-ordered array row by row, i.e. sums each column strictly in
    order, with a slow inner loop of length ``k``; a running sum down each column adds in
    the same order. The rest is `numpy.var`'s arithmetic.
    """
    # (one column is contiguous: numpy then sums pairwise, so it keeps its own path)
    if a.ndim != 2 or a.shape[1] < 2 or not a.flags.c_contiguous or a.shape[0] == 0 \
            or a.dtype != np.float64:
        return a.std(axis=0)
    # (the two running sums, strictly in row order, compiled: damper.numba_kernels)
    return column_std(a)


def force_distortion(cond: Conditioned, harmonics=5) -> Diagnostic:
    """THD of force and displacement over the kept cycles.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    harmonics : int
        Highest harmonic fitted. [-]

    Returns
    -------
    Diagnostic
        ``value``: force THD in excess of the displacement's [%].

    Notes
    -----
    ``THD = sqrt(sum_{k=2..n} |A_k|^2) / |A_1|`` with ``A_k`` the least-squares amplitude of
    harmonic k divided by the filter gain ``|H(k f0)|^2``.
    """
    idx, _ = _kept(cond)
    z1 = cond.cos_theta[idx] + 1j * cond.sin_theta[idx]
    design = np.empty((len(idx), 2 * harmonics + 1))
    design[:, 0] = 1.0
    zk = z1
    for k in range(1, harmonics + 1):  # e^{ik theta} by recurrence: one trig evaluation
        design[:, 2 * k - 1] = zk.real
        design[:, 2 * k] = zk.imag
        zk = zk * z1
    ys = np.column_stack([cond.force_kN[idx], cond.displacement_mm[idx]])
    coef = lstsq(design, ys)
    resid = ys - design @ coef
    amps = np.hypot(coef[1::2], coef[2::2])  # (harmonics, 2)
    gains = cond.filter_gain(cond.frequency_hz * np.arange(1, harmonics + 1))
    ok = gains > 0.05  # a harmonic the filter removed cannot be restored
    amps = amps[ok] / gains[ok, None]
    thd = np.sqrt((amps[1:] ** 2).sum(axis=0)) / amps[0]
    n = len(idx)
    floor = np.sqrt(2 * (len(amps) - 1) / n) * _column_std(resid) / amps[0]
    thd_f, thd_x = 100 * thd[0], 100 * thd[1]
    excess = max(0.0, thd_f - thd_x)
    limit = max(THRESHOLDS["thd_pct"], 300 * floor[0])
    flagged = excess > limit
    parts = [f"force THD {thd_f:.2f} % (harmonics 2-{int(ok.sum())}), displacement THD "
             f"{thd_x:.2f} %"]
    if flagged:
        k_max = int(np.argmax(amps[1:, 0])) + 2
        parts.append(f"the loop is not an ellipse: the force carries {excess:.2f} % more "
                     f"distortion than the drive (largest: harmonic {k_max}); the element is "
                     "nonlinear, so K and C are first-harmonic equivalents at this amplitude")
    else:
        parts.append("the loop is an ellipse within the noise: linear behaviour at this "
                     "amplitude")
    return Diagnostic("force_distortion", float(excess), "pct", bool(flagged), "; ".join(parts),
                      {"force_thd_pct": float(thd_f), "displacement_thd_pct": float(thd_x),
                       "noise_floor_pct": float(100 * floor[0]),
                       "harmonic_amplitudes_kN": [float(a) for a in amps[:, 0]]})


class _TermTable(dict):
    """A dict whose lazy entries (the statsmodels results) are built on first read."""

    def set_lazy(self, key, source, attribute):
        super().__setitem__(key, _Lazy(source, attribute))

    def __getitem__(self, key):
        v = super().__getitem__(key)
        if isinstance(v, _Lazy):
            v = v.make()
            super().__setitem__(key, v)
        return v

    def get(self, key, default=None):
        return self[key] if key in self else default

    def items(self):
        return [(k, self[k]) for k in self]

    def values(self):
        return [self[k] for k in self]

    def copy(self):
        return dict(self.items())


_RFS_TERMS = ("x2", "x3", "sign_v")
_RFS_LABEL = {"x2": "x^2 (asymmetric stiffness)", "x3": "x^3 (stiffness changing with "
              "amplitude)", "sign_v": "sign(xdot) (Coulomb friction)"}


def restoring_force(cond: Conditioned) -> tuple[Diagnostic, dict]:
    """Restoring-force surface fit with nonlinear terms (statsmodels OLS, cluster by cycle).

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.

    Returns
    -------
    Diagnostic
        ``value``: largest significant nonlinear share of the force amplitude [%].
    dict
        Per term: ``coef``, ``p_value``, ``share_pct`` and the statsmodels ``results``.

    Notes
    -----
    ``F = F0 + K x + C xdot + k2 x^2 + k3 x^3 + Fc sign(xdot)``. Shares at the measured
    amplitude X: ``k2 X^2``, ``k3 X^3``, ``Fc`` over the force amplitude; the cubic term alone
    changes the equivalent stiffness by ``3/4 k3 X^2 / K``. The nonlinear regressors are passed
    through the same zero-phase low-pass as the force, so their coefficients are not biased
    by the filter.
    """
    x, v = cond.displacement_mm, cond.velocity_mm_s
    xa = cond.amplitude_mm

    def cube(x, v):
        u = x / xa
        return u * u * u  # (not u**3: pow() is ten times slower than two products)

    filt = cond.filtered_regressors((lambda x, v: (x / xa) ** 2, cube, lambda x, v: np.sign(v)))
    idx, labels = _kept(cond)
    # filled in place: the same C-ordered matrix np.column_stack would build, one copy less
    design = np.empty((len(idx), 3 + filt.shape[1]))
    design[:, 0] = 1.0
    design[:, 1] = x[idx]
    design[:, 2] = v[idx]
    design[:, 3:] = filt[idx]
    res = cluster_ols(cond.force_kN[idx], design, labels)  # = statsmodels, see damper.ols
    f_amp = float(np.hypot(res.params[1] * xa, res.params[2] * cond.omega * xa))
    terms = {}
    significant = []
    for j, term in enumerate(_RFS_TERMS, start=3):
        coef = float(res.params[j])  # force at |x| = X (scaled regressors) [kN]
        share = 100 * abs(coef) / f_amp if f_amp else np.nan
        p = float(res.pvalues[j])
        terms[term] = {"coef_kN": coef, "p_value": p, "share_pct": share}
        if p < THRESHOLDS["p_value"] and share > THRESHOLDS["term_pct"]:
            significant.append(term)
    k_lin = float(res.params[1])
    terms["x3"]["equivalent_stiffness_change_pct"] = (
        100 * 0.75 * terms["x3"]["coef_kN"] / xa / k_lin if k_lin else np.nan)
    terms["sign_v"]["coulomb_kN"] = terms["sign_v"]["coef_kN"]
    value = max([terms[t]["share_pct"] for t in significant], default=0.0)
    if significant:
        desc = []
        for t in significant:
            d = terms[t]
            extra = ""
            if t == "x3":
                extra = (f", equivalent stiffness {d['equivalent_stiffness_change_pct']:+.1f} % "
                         "from the cubic term")
            desc.append(f"{_RFS_LABEL[t]}: {d['coef_kN']:+.4g} kN at the amplitude = "
                        f"{d['share_pct']:.1f} % of the force amplitude (p = {d['p_value']:.1e})"
                        f"{extra}")
        verdict = "nonlinear restoring force: " + "; ".join(desc)
    else:
        biggest = max(_RFS_TERMS, key=lambda t: terms[t]["share_pct"])
        verdict = (f"linear restoring force: no nonlinear term both significant (p < "
                   f"{THRESHOLDS['p_value']:g}) and above {THRESHOLDS['term_pct']:g} % of the "
                   f"force (largest: {_RFS_LABEL[biggest]} at {terms[biggest]['share_pct']:.2f} "
                   "%)")
    diag = Diagnostic("restoring_force", float(value), "pct", bool(significant), verdict,
                      {f"{t}_{k}": v for t, d in terms.items() for k, v in d.items()})
    terms = _TermTable(terms)
    terms.set_lazy("results", res, "statsmodels")
    return diag, terms


def coulomb_friction(cond: Conditioned, rfs_terms: dict, energy_J: float) -> Diagnostic:
    """Share of the dissipated energy that a Coulomb (friction) force explains.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    rfs_terms : dict
        Second output of `restoring_force`.
    energy_J : float
        Mean loop area per cycle (energy-ellipse estimator). [J]

    Returns
    -------
    Diagnostic
        ``value``: ``100 * 4 Fc X / W_d`` [%].

    Notes
    -----
    A Coulomb force Fc dissipates ``4 Fc X`` per cycle (kN mm = J); its equivalent viscous
    damping ``4 Fc / (pi w X)`` falls as 1/amplitude, unlike a viscous C.
    """
    d = rfs_terms["sign_v"]
    fc = d["coef_kN"]
    share = 100 * 4 * fc * cond.amplitude_mm / energy_J if energy_J > 0 else np.nan
    flagged = (d["p_value"] < THRESHOLDS["p_value"]
               and np.isfinite(share) and share > THRESHOLDS["friction_energy_pct"])
    c_eq = 4 * fc / (np.pi * cond.omega * cond.amplitude_mm) * 1e3
    if flagged:
        verdict = (f"friction-like damping: a Coulomb force of {fc:.4g} kN explains {share:.0f} % "
                   f"of the energy dissipated per cycle (p = {d['p_value']:.1e}); its "
                   f"equivalent damping ({c_eq:.3g} N s/mm here) falls as 1/amplitude, so C "
                   "from this record does not transfer to other amplitudes")
    else:
        verdict = (f"no friction-like damping: the Coulomb term explains {share:.1f} % of the "
                   f"dissipated energy (p = {d['p_value']:.2g}); damping is viscous-like")
    return Diagnostic("coulomb_friction", float(share), "pct", bool(flagged), verdict,
                      {"coulomb_kN": float(fc), "p_value": float(d["p_value"]),
                       "equivalent_damping_Ns_mm": float(c_eq)})


def yield_friction(cond: Conditioned) -> Diagnostic:
    """Dry-friction / yield force from the force's switch at velocity reversals.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.

    Returns
    -------
    Diagnostic
        ``value``: ``100 Fy / |F1|`` [%], the yield force over the first-harmonic force
        amplitude; ``details``: ``yield_force_kN`` and its 95 % interval.

    Notes
    -----
    Per cycle, ``F = F0 + K x + C xdot + Fy s`` by least squares, ``s`` = sign(xdot) passed
    through the force's own low-pass (so a band-limited switch is not mistaken for a smaller
    one). A rectangular loop (Coulomb friction, an MR damper's yield stress) switches by
    ``2 Fy`` at each reversal; an ellipse has ``Fy = 0``. Flagged when ``Fy`` is above
    2.5 % of the force amplitude and its cycle-level t interval (``cycles - 1`` df) excludes
    zero. With fewer than 2 cycles no interval exists and nothing is flagged.
    """
    from .estimators import cycle_interval
    from .lsq import batched_lstsq
    idx, labels = _kept(cond)
    sgn = cond.filtered_regressors((lambda x, v: np.sign(v),))[:, 0]
    coef = batched_lstsq((1.0, cond.displacement_mm[idx], cond.velocity_mm_s[idx], sgn[idx]),
                         cond.force_kN[idx], labels, cond.n_cycles)
    fy, ci, df = cycle_interval(coef[:, 3])
    k, c = coef[:, 1].mean(), coef[:, 2].mean()
    x = cond.amplitude_mm
    f1 = float(np.hypot(k * x + 4 / np.pi * fy, c * cond.omega * x))
    share = 100 * fy / f1 if f1 > 0 else np.nan
    significant = bool(np.isfinite(ci[0]) and (ci[0] > 0 or ci[1] < 0))
    flagged = bool(significant and abs(share) > THRESHOLDS["yield_pct"])
    band = f"[{ci[0]:.4g}, {ci[1]:.4g}] kN" if np.isfinite(ci[0]) else "(no interval)"
    if flagged:
        verdict = (f"yield/friction force: the force switches by 2 x {fy:.4g} kN (95 % CI {band}) "
                   f"at each velocity reversal, {share:.1f} % of the force amplitude: a "
                   "rectangular (dry-friction, yield or MR) loop; K and C are first-harmonic "
                   "equivalents at this amplitude; fit a force law (--model) to describe it")
    else:
        verdict = (f"no yield/friction switch: Fy = {fy:.3g} kN {band}, {share:.2f} % of the "
                   f"force amplitude (flagged above {THRESHOLDS['yield_pct']:g} % when the "
                   "interval excludes 0)")
    return Diagnostic("yield_friction", float(share), "pct", flagged, verdict,
                      {"yield_force_kN": float(fy), "yield_force_ci_low_kN": float(ci[0]),
                       "yield_force_ci_high_kN": float(ci[1]), "df": int(df),
                       "force_amplitude_kN": f1})


def amplitude_shortfall(cond: Conditioned, commanded_mm) -> Diagnostic:
    """Measured against commanded amplitude (results are labelled by the measured one).

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    commanded_mm : float or None
        Commanded amplitude from the metadata. [mm]

    Returns
    -------
    Diagnostic
        ``value``: shortfall ``100 (1 - X_measured / X_commanded)`` [%].
    """
    if commanded_mm is None or not np.isfinite(commanded_mm) or commanded_mm <= 0:
        return Diagnostic("amplitude_shortfall", float("nan"), "pct", False,
                          f"no commanded amplitude in the metadata; measured amplitude "
                          f"{cond.amplitude_mm:.4g} mm")
    short = 100 * (1 - cond.amplitude_mm / commanded_mm)
    flagged = abs(short) > THRESHOLDS["shortfall_pct"]
    verdict = (f"measured amplitude {cond.amplitude_mm:.4g} mm vs commanded {commanded_mm:.4g} mm "
               f"({short:+.1f} % short); results are labelled by the measured amplitude")
    return Diagnostic("amplitude_shortfall", float(short), "pct", bool(flagged), verdict,
                      {"measured_mm": cond.amplitude_mm, "commanded_mm": float(commanded_mm)})


def channel_skew(cond: Conditioned, stiffness_kN_mm, damping_Ns_mm, recorded: bool) -> Diagnostic:
    """Sensitivity of C to an unknown force/displacement sampling skew.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record (``channel_skew_s`` is the skew that was corrected).
    stiffness_kN_mm : float
        Record stiffness. [kN/mm]
    damping_Ns_mm : float
        Record damping. [N s/mm]
    recorded : bool
        Whether the metadata gave a skew.

    Returns
    -------
    Diagnostic
        ``value``: C shift per 0.1 ms of skew [N s/mm]; never flagged (information).

    Notes
    -----
    Force sampled ``tau`` late multiplies ``K*`` by ``exp(i w tau)``:
    ``C_apparent = (K sin(w tau) + C w cos(w tau)) / w ~ C + K tau``; per 0.1 ms that is
    ``K [N/mm] * 1e-4 s``. Skew and viscous damping both give a phase growing with frequency,
    so the skew cannot be estimated from the force and displacement alone; it has to come from
    the DAQ (multiplexed converters: one conversion interval per channel).
    """
    dc = stiffness_kN_mm * 1e3 * 1e-4
    rel = 100 * dc / damping_Ns_mm if damping_Ns_mm else np.inf
    if recorded and cond.channel_skew_s:
        verdict = (f"channel skew {cond.channel_skew_s * 1e3:.3g} ms from the metadata was "
                   f"corrected (uncorrected it would have shifted C by "
                   f"{dc * cond.channel_skew_s / 1e-4:+.3g} N s/mm)")
    else:
        verdict = (f"{'no skew recorded' if not recorded else 'recorded skew is 0'}: each 0.1 ms "
                   f"that force lags displacement would add {dc:.3g} N s/mm to C ({rel:.1f} % of "
                   "C); confirm the DAQ samples both channels simultaneously")
    return Diagnostic("channel_skew", float(dc), "Ns_mm_per_0.1ms", False, verdict,
                      {"skew_s": cond.channel_skew_s, "recorded": bool(recorded),
                       "damping_shift_pct_per_0.1ms": float(rel)})


def fixture_inertia(cond: Conditioned, stiffness_kN_mm) -> Diagnostic:
    """The fixture's inertia ``m w^2`` relative to K, and whether it was removed.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record (``fixture_mass_kg`` is the mass corrected).
    stiffness_kN_mm : float
        Record stiffness. [kN/mm]

    Returns
    -------
    Diagnostic
        ``value``: ``m w^2`` [kN/mm] (``kg/s^2 = 1e-6 kN/mm``); never flagged (information).
    """
    m = cond.fixture_mass_kg
    dk = 1e-6 * m * cond.omega**2  # kg/s^2 = N/m = 1e-6 kN/mm
    rel = 100 * dk / stiffness_kN_mm if stiffness_kN_mm else np.nan
    if m:
        verdict = (f"fixture mass {m:g} kg corrected (its inertia m w^2 = {dk:.4g} kN/mm, "
                   f"{rel:.2f} % of K, would have lowered the apparent stiffness)")
    else:
        verdict = ("no fixture mass in the metadata: each kg between load cell and specimen "
                   f"lowers the apparent K by {1e-6 * cond.omega**2:.3g} kN/mm at this frequency "
                   f"({100e-6 * cond.omega**2 / stiffness_kN_mm:.2f} % of K)" if stiffness_kN_mm
                   else "no fixture mass in the metadata")
    return Diagnostic("fixture_inertia", float(dk), "kN_mm", False, verdict,
                      {"fixture_mass_kg": m, "stiffness_change_pct": float(rel)})


def agreement(estimates: dict, reference="harmonic") -> Diagnostic:
    """Do the estimators agree? K within 1 %, C within 5 % of the reference method, or within
    three combined standard errors.

    Parameters
    ----------
    estimates : dict of str to Estimate
        Output of `damper.estimators.estimate_all`.
    reference : str
        Method the others are compared with (the harmonic fit is unbiased by velocity noise).

    Returns
    -------
    Diagnostic
        ``value``: the largest relative K or C difference [%].
    """
    ref = estimates[reference]
    worst = 0.0
    worst_by = {"K": 0.0, "C": 0.0}
    problems = []
    details = {}
    for name, est in estimates.items():
        if name == reference:
            continue
        for qty, tol, val, rval, se, rse in (
                ("K", THRESHOLDS["agreement_k_pct"], est.stiffness_kN_mm, ref.stiffness_kN_mm,
                 est.stiffness_se_kN_mm, ref.stiffness_se_kN_mm),
                ("C", THRESHOLDS["agreement_c_pct"], est.damping_Ns_mm, ref.damping_Ns_mm,
                 est.damping_se_Ns_mm, ref.damping_se_Ns_mm)):
            diff = val - rval
            rel = 100 * diff / abs(rval) if rval else np.inf
            details[f"{name}_{qty}_diff_pct"] = float(rel)
            worst = max(worst, abs(rel))
            worst_by[qty] = max(worst_by[qty], abs(rel))
            if abs(rel) > tol and abs(diff) > 3 * np.hypot(se, rse):
                problems.append(f"{name} {qty} is {rel:+.1f} % from the {reference} value")
    if problems:
        verdict = ("estimators disagree: " + "; ".join(problems) + " -- the loop is not the "
                   "ellipse of a linear spring-damper (read the nonlinearity diagnostics); the "
                   f"{reference} value is the first-harmonic equivalent")
    else:
        verdict = (f"estimators agree: K within {worst_by['K']:.2f} % (limit "
                   f"{THRESHOLDS['agreement_k_pct']:g} %), C within {worst_by['C']:.2f} % "
                   f"(limit {THRESHOLDS['agreement_c_pct']:g} %) of the {reference} values")
    return Diagnostic("agreement", float(worst), "pct", bool(problems), verdict, details)


def record_diagnostics(cond: Conditioned, estimates: dict, *, commanded_amplitude_mm=None,
                       skew_recorded=False) -> tuple[dict, dict]:
    """All per-record diagnostics.

    Parameters
    ----------
    cond : Conditioned
        Conditioned record.
    estimates : dict of str to Estimate
        Output of `damper.estimators.estimate_all`.
    commanded_amplitude_mm : float, optional
        Commanded amplitude. [mm]
    skew_recorded : bool
        Whether the metadata gave a channel skew.

    Returns
    -------
    dict of str to Diagnostic
    dict
        Restoring-force term table (with the statsmodels results under ``results``).
    """
    h = estimates.get("harmonic") or next(iter(estimates.values()))
    out = {"force_distortion": force_distortion(cond)}
    rfs, terms = restoring_force(cond)
    out["restoring_force"] = rfs
    if "energy" in estimates:
        energy = float(np.mean(estimates["energy"].cycle_values("energy_J")))
    else:
        energy = np.pi * h.damping_Ns_mm * 1e-3 * cond.omega * cond.amplitude_mm**2
    out["coulomb_friction"] = coulomb_friction(cond, terms, energy)
    out["yield_friction"] = yield_friction(cond)
    out["amplitude_shortfall"] = amplitude_shortfall(cond, commanded_amplitude_mm)
    out["channel_skew"] = channel_skew(cond, h.stiffness_kN_mm, h.damping_Ns_mm, skew_recorded)
    out["fixture_inertia"] = fixture_inertia(cond, h.stiffness_kN_mm)
    if len(estimates) > 1:
        out["agreement"] = agreement(estimates)
    return out, terms


# ------------------------------------------------------------------ across records
def dependence_tests(table: pd.DataFrame, target="stiffness_kN_mm",
                     variables=("amplitude_mm", "preload_kn", "frequency_hz"),
                     group=("element", "rings")) -> dict[str, Diagnostic]:
    """Does ``target`` change with each variable across records, stack by stack?

    Parameters
    ----------
    table : pandas.DataFrame
        One row per record (e.g. `damper.analysis.results_table`), holding ``target``,
        ``variables`` and ``group`` columns.
    target : str
        Column tested (``stiffness_kN_mm``, ``damping_Ns_mm`` or a method's column).
    variables : sequence of str
        Columns tested jointly (each adjusted for the others). [their units]
    group : sequence of str
        Columns identifying one stack (fixed effect).

    Returns
    -------
    dict of str to Diagnostic
        One per variable; ``value`` is the change of the target over the variable's tested
        range, in % of the stack mean.

    Notes
    -----
    OLS of ``y / mean_group(y) - 1 ~ C(group) + v_1 + v_2 + ...`` with HC3 standard errors
    (between-record scatter, not the tiny per-record intervals, sets the noise). A variable is
    flagged when ``p < 0.01`` and the change over its range exceeds 2 %.
    """
    import statsmodels.formula.api as smf
    from labdata.errors import InputError
    missing = [c for c in (target, *variables, *group) if c not in table.columns]
    if missing:
        raise InputError(f"dependence_tests: table lacks columns {missing}")
    df = table[[target, *variables, *group]].dropna().copy()
    df["_group"] = df[list(group)].astype(str).agg("/".join, axis=1)
    mean = df.groupby("_group")[target].transform("mean")
    df["_y"] = df[target] / mean.abs() - np.sign(mean)
    used = [v for v in variables if df.groupby("_group")[v].nunique().max() > 1]
    out = {}
    for v in variables:
        if v not in used:
            out[v] = Diagnostic(f"{target}_vs_{v}", float("nan"), "pct", False,
                                f"{target} vs {v}: not tested ({v} does not vary within a stack)")
    if not used or len(df) < len(used) + df["_group"].nunique() + 2:
        for v in used:
            out[v] = Diagnostic(f"{target}_vs_{v}", float("nan"), "pct", False,
                                f"{target} vs {v}: not tested (too few records)")
        return out
    safe = {v: f"v{i}" for i, v in enumerate(used)}
    data = df.rename(columns=safe)
    rhs = " + ".join(safe.values())
    formula = f"_y ~ {rhs}" + (" + C(_group)" if df["_group"].nunique() > 1 else "")
    res = smf.ols(formula, data=data).fit(cov_type="HC3")
    for v in used:
        name = safe[v]
        beta, p = float(res.params[name]), float(res.pvalues[name])
        lo, hi = (float(q) for q in res.conf_int().loc[name])
        rng = float(df[v].max() - df[v].min())
        change = 100 * beta * rng
        flagged = p < THRESHOLDS["dependence_p"] and abs(change) > THRESHOLDS["dependence_pct"]
        span = f"{df[v].min():.4g}-{df[v].max():.4g}"
        if flagged:
            verdict = (f"{target} depends on {v}: {change:+.1f} % over {span} (95 % CI "
                       f"{100 * lo * rng:+.1f} to {100 * hi * rng:+.1f} %, p = {p:.1e}); a single "
                       f"value does not describe the element across {v}")
        else:
            verdict = (f"no material dependence of {target} on {v}: {change:+.2f} % over {span} "
                       f"(p = {p:.2g})")
        out[v] = Diagnostic(f"{target}_vs_{v}", float(change), "pct", bool(flagged), verdict,
                            {"slope_per_unit": beta, "p_value": p, "range": rng,
                             "records": int(len(df)), "stacks": int(df["_group"].nunique())})
    return out
