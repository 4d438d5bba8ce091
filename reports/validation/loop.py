"""The validation loop: model vs measured, residual, trace, add the effect, repeat.

`close_loop` takes a model (the bit-rock ROM, a formula model, anything with
``fit(table)``, ``with_effect(name)``, ``used_columns()`` and ``transform``), a
table of measured rows and a library of candidate effects, and iterates:

1. fit the current model; held-out (grouped cross-validated) predictions;
2. for every applicable candidate: the model with that effect added is fitted
   (a nested model: the effect's parameters at their null values give the
   current model back) and scored by
   - the nested-model F test, F = ((RSS_0 - RSS_1)/q) / (RSS_1/(n - p_1)),
   - the held-out error reduction, gain = 1 - RMSE_cv,1 / RMSE_cv,0
     (working scale: log ROP for the ROM);
3. the p-values of all candidates of the iteration are adjusted together
   (Holm, or Benjamini-Hochberg), because a candidate chosen as the best of
   many would otherwise pass far too often;
4. a candidate passes when its adjusted p-value is below ``alpha`` **and** it
   cuts the held-out error by at least ``min_gain``. Optionally
   (``gain_test=True``) the held-out gain must also exceed its own noise: the
   one-sided lower ``1 - alpha`` bound of the gain from a paired bootstrap over
   the held-out groups above zero. It is off by default: an effect confined to
   a few runs (a spring stack closing on 4 of 15) fails it in 20 % of
   campaigns, and the spurious second and third effects it was meant to stop
   came from a poor fit of the candidate instead (its kink searched around the
   null values of every effect rather than around the current solution; the
   extended model now starts from the current model's parameters and polishes
   the best three grid points), not from noise;
5. of those that pass the one with the largest held-out gain is added (the
   decision rests on held-out error, the evidence on the corrected test); its
   size is reported with a confidence interval. Another passing candidate
   whose held-out RMSE is within ``min_gain`` of the chosen one's (a smaller
   difference than the loop would act on) and not significantly larger
   (paired group bootstrap, one-sided at ``alpha``) is reported with it as an
   alternative (``Iteration.alternatives``): the data cannot tell the two
   mechanisms apart, and the loop says "A or B" instead of picking one;
6. candidates the data cannot tell apart (`confounded_sets`: |r| >= 0.95, a
   variance-inflation factor >= 10, or the same partition of the rows) are
   grouped before testing; a passing candidate is reported with its whole group
   (``named: "year or back_rake_deg or cutter_diameter_mm"``), a sentence that
   the design cannot separate them and which variable an experiment would have
   to vary alone (``Iteration.confounding``), and its role (physical, design,
   calendar/sequence: "drift or a change of set-up", identifier);
7. repeat until no candidate passes; then the loop says so plainly.

Warnings of the libraries underneath (statsmodels, numpy, scipy) are caught and
turned into the loop's own messages (``LoopResult.messages``): what each means
for the result; none reaches the terminal raw.

Errors before and after each step are held-out (cross-validated) RMSE, MAE and
maximum error in the target's units with group-bootstrap intervals. The
structure chosen on all the data is what is cross-validated, so the "after"
error of the last step is slightly optimistic; `nested_holdout_error` re-runs
the whole selection inside each outer fold when an honest number is needed.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from labdata.errors import BitrockError, InputError

from .candidates import (DAMPER_EXCLUDE, DRILLING_EXCLUDE, ROLES, Candidate, confounded_sets,
                         damper_candidates, dem_candidates, drilling_candidates,
                         generic_candidates)
from .crossval import (ErrorSummary, bootstrap_errors, cv_predict, make_folds,
                       working_residual)
from .formula import FormulaModel, named_formula
from .residuals import residual_structure
from .rom import BitRockROM

__all__ = ["captured_warnings", "display_name", "close_loop", "LoopResult", "Iteration", "loop_drilloff", "loop_dem", "loop_surface",
           "nested_holdout_error", "SCORE_COLUMNS", "adjust_pvalues"]

SCORE_COLUMNS = ("candidate", "kind", "role", "confounded_with", "applicable", "reason", "q",
                 "f_stat", "p_value", "p_adjusted", "cv_rmse_work", "cv_gain", "cv_gain_low",
                 "cv_rmse", "passed")

# sizes in the physical form a reader expects (monotone maps of the fitted parameter)
_DERIVED = {
    "omega_per_m": ("wear_length_m", lambda v: 1.0 / v),
    "q_per_100psi": ("holddown_pressure_psi", lambda v: 100.0 / v),
    "c_h_per_m": ("regrind_rop_m_per_h", lambda v: 1.0 / v),
    "beta_bounce": ("bounce_rop_factor", lambda v: 1.0 - v),
}


@dataclass
class Iteration:
    """One step of the loop."""

    index: int
    effect: str | None
    kind: str | None
    mechanism: str | None
    change: str | None
    p_value: float | None
    p_adjusted: float | None
    cv_gain: float | None
    size: list
    error_before: ErrorSummary
    error_after: ErrorSummary | None
    scores: pd.DataFrame
    structure: pd.DataFrame
    candidate: Candidate | None = None
    alternatives: list = field(default_factory=list)
    confounded: list = field(default_factory=list)
    confounding: str | None = None
    role: str | None = None

    @property
    def named(self) -> str | None:
        """The effect as the loop names it: ``A`` or, when the data cannot tell them
        apart (as good on held-out rows, or collinear within the data), ``A or B``
        (column names without the ``generic:`` / ``group:`` prefix)."""
        if self.effect is None:
            return None
        names = [self.effect] + list(self.alternatives) + list(self.confounded)
        return " or ".join(dict.fromkeys(display_name(n) for n in names))

    def to_dict(self) -> dict:
        return {"iteration": self.index, "effect": self.effect, "named": self.named,
                "alternatives": list(self.alternatives), "confounded": list(self.confounded),
                "confounding": self.confounding, "role": self.role, "kind": self.kind,
                "mechanism": self.mechanism, "change": self.change, "p_value": self.p_value,
                "p_adjusted": self.p_adjusted, "cv_gain": self.cv_gain, "size": self.size,
                "error_before": self.error_before.to_dict(),
                "error_after": None if self.error_after is None else self.error_after.to_dict(),
                "candidates": self.scores.to_dict(orient="records")}


@dataclass
class LoopResult:
    """What the loop found: the iterations, the final model and the conclusion."""

    iterations: list
    model: object
    fit: object
    initial_model: object
    error_initial: ErrorSummary
    error_final: ErrorSummary
    cv_pred_initial: np.ndarray
    cv_pred_final: np.ndarray
    y: np.ndarray
    target: str
    elapsed_s: float
    settings: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    units: dict = field(default_factory=dict)

    @property
    def report_unit(self) -> str:
        """The unit every error is reported in: the target's own unit as read."""
        return self.units.get("unit") or _unit_of(self.target) or f"{self.target} units"

    @property
    def report_factor(self) -> float:
        """Reported error = factor x error in the model's units (1 when not converted)."""
        return float(self.units.get("factor", 1.0))

    def reported(self, err: ErrorSummary) -> dict:
        """An error summary in the target's own unit (``unit`` included)."""
        f = self.report_factor
        d = err.to_dict()
        out = {k: ([f * x for x in v] if isinstance(v, list) else f * v) for k, v in d.items()}
        out["unit"] = self.report_unit
        return out

    @property
    def found(self) -> list:
        """Names of the effects added, in order."""
        return [it.effect for it in self.iterations if it.effect is not None]

    @property
    def conclusion(self) -> str:
        if not self.found:
            return ("no candidate effect passes (Holm-adjusted nested test at alpha = "
                    f"{self.settings.get('alpha')} and a held-out error reduction of at least "
                    f"{100 * self.settings.get('min_gain', 0):.0f} %): the residual shows no "
                    "effect this library can trace; none is forced")
        names = [it.named for it in self.iterations if it.effect is not None]
        amb = [it for it in self.iterations if it.alternatives]
        note = ("; " + "; ".join(f"{it.effect} and {' / '.join(it.alternatives)} explain the "
                                 "residual equally well on these data (the one added is not "
                                 "a proof against the other)" for it in amb)) if amb else ""
        conf = [it.confounding for it in self.iterations if it.confounding]
        note += ("; " + "; ".join(conf)) if conf else ""
        f = self.report_factor
        return (f"effects found: {', '.join(names)}{note}; held-out RMSE "
                f"{f * self.error_initial.rmse:.4g} -> {f * self.error_final.rmse:.4g} "
                f"{self.report_unit}; after that no further candidate passes")

    def final_sizes(self) -> list:
        """Sizes of every added effect in the final model (all refitted together), with
        intervals; an iteration's ``size`` is the value when that effect was added."""
        conf = self.settings.get("confidence", 0.95)
        out = []
        for it in self.iterations:
            if it.candidate is not None:
                for s in _size(self.fit, it.candidate, conf):
                    out.append(dict(s, effect=it.effect))
        return out

    def residual_table(self, table) -> pd.DataFrame:
        """Per row: measured, held-out predicted (initial, final), residuals, uncertainty.

        ``measurement_se`` is the table's standard error of the target when it has
        one (``rop_se_m_per_h`` for ``rop_m_per_h``, ``<target>_se``); ``z_final`` is
        the final held-out residual over the root sum of squares of that error and
        the final model's residual scatter (its RMSE): about N(0, 1) when nothing
        is left.
        """
        if len(table) != len(self.y):
            raise InputError(f"residual_table: table has {len(table)} rows, the loop ran on "
                             f"{len(self.y)}")
        stem = self.target.split("_", 1)
        se_col = next((c for c in (f"{stem[0]}_se_{stem[1]}" if len(stem) == 2 else "",
                                   f"{self.target}_se") if c in table.columns), None)
        se = (table[se_col].to_numpy(float) if se_col else np.zeros(len(table)))
        r1 = self.y - self.cv_pred_final
        scale = np.sqrt(se ** 2 + self.error_final.rmse ** 2)
        out = pd.DataFrame({"measured": self.y, "predicted_initial": self.cv_pred_initial,
                            "predicted_final": self.cv_pred_final,
                            "residual_initial": self.y - self.cv_pred_initial,
                            "residual_final": r1, "measurement_se": se,
                            "z_final": r1 / np.where(scale > 0, scale, np.nan)})
        interval = getattr(self.initial_model, "prediction_interval", None)
        if callable(interval) and not getattr(self.initial_model, "effects", ()):
            # the DEM's seed scatter as the initial model's uncertainty (the band is the
            # bare surrogate's: with constants fitted on the steps it would not apply)
            pi = interval(table, self.settings.get("confidence", 0.95))
            out["model_low_initial"] = pi["rop_lo_m_per_h"].to_numpy()
            out["model_high_initial"] = pi["rop_hi_m_per_h"].to_numpy()
            out["model_log_sd_initial"] = pi["log_sd"].to_numpy()
        for c in ("run", "step", "compliance"):
            if c in table.columns:
                out.insert(0, c, table[c].to_numpy())
        return out

    def summary(self) -> str:
        f, u = self.report_factor, self.report_unit
        lines = [f"Validation loop on {self.units.get('target', self.target)} "
                 f"({len(self.y)} rows, {self.elapsed_s:.2f} s); errors in {u}",
                 self.conclusion, ""]
        for c in self.units.get("conversions", ()):
            if c.get("note"):
                lines.append(f"units: {c['original']}: {c['note']}")
            else:
                lines.append(f"units: {c['original']} -> {c['column']} ({c['unit_from']} -> "
                             f"{c['unit_to']})")
        for m in self.messages:
            lines.append(f"note: {m}")
        fl = self.settings.get("field_log")
        if fl:
            masked = "; ".join(f"{c}: " + ", ".join(f"{v} {k}" for k, v in d.items() if v)
                               for c, d in fl["masked"].items()) or "none"
            lines.append(f"field log {fl['top_m']:.1f}-{fl['bottom_m']:.1f} m, {fl['rows']} rows"
                         f" -> {fl['intervals_used']} intervals of {fl['interval_m']:g} m in "
                         f"{fl['blocks']} held-out blocks of {fl['block_m']:g} m "
                         f"({fl['intervals_dropped']} intervals with too few valid rows and "
                         f"{fl['intervals_missing_a_candidate_curve']} lacking a candidate "
                         "curve dropped)")
            lines.append(f"masked values: {masked}")
            if fl.get("curves_without_coverage"):
                lines.append(f"curves too sparse to test: {fl['curves_without_coverage']}")
            for o in fl.get("outliers", []):
                lines.append(f"outlying interval at {o['depth_m']:.1f} m: ROP "
                             f"{o['rop_m_per_h']:.3g} m/h, held-out residual "
                             f"{o['residual_m_per_h']:+.3g} m/h (kept)")
            if fl.get("note"):
                lines.append(f"closing note: {fl['note']}")
        for it in self.iterations:
            if it.effect is None:
                lines.append(f"iteration {it.index}: nothing passes")
                continue
            lines.append(f"iteration {it.index}: {it.named} ({it.mechanism}); change: "
                         f"{it.change}")
            lines.append(f"  p = {it.p_value:.3g} (Holm-adjusted {it.p_adjusted:.3g}), "
                         f"held-out gain {100 * it.cv_gain:.1f} %")
            for s in it.size:
                lines.append(f"  {s['parameter']} = {s['estimate']:.4g} "
                             f"[{s['ci_low']:.4g}, {s['ci_high']:.4g}]")
            if it.role and it.role != "physical":
                lines.append(f"  role: {it.role} ({ROLES[it.role]})")
            if it.confounding:
                lines.append(f"  confounded: {it.confounding}")
            b, a = it.error_before, it.error_after
            lines.append(f"  held-out RMSE {f * b.rmse:.4g} [{f * b.rmse_ci[0]:.3g}, "
                         f"{f * b.rmse_ci[1]:.3g}] -> {f * a.rmse:.4g} [{f * a.rmse_ci[0]:.3g}, "
                         f"{f * a.rmse_ci[1]:.3g}] {u}; MAE {f * b.mae:.4g} -> {f * a.mae:.4g}; "
                         f"max {f * b.max:.4g} -> {f * a.max:.4g} {u}")
        if self.found:
            lines.append("final model (all effects refitted together):")
            for s in self.final_sizes():
                lines.append(f"  {s['effect']}: {s['parameter']} = {s['estimate']:.4g} "
                             f"[{s['ci_low']:.4g}, {s['ci_high']:.4g}]")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-able result: ``target, conclusion, found, error_initial, error_final,
        iterations`` (each: effect, kind, mechanism, change, p_value, p_adjusted,
        cv_gain, size [parameter, estimate, ci_low, ci_high], error_before,
        error_after, candidates), final_sizes (effect, parameter, estimate, ci_low,
        ci_high in the final model)."""
        its = []
        for it in self.iterations:
            d = it.to_dict()
            d["error_before"] = self.reported(it.error_before)
            d["error_after"] = None if it.error_after is None else self.reported(it.error_after)
            its.append(d)
        return {"target": self.target, "conclusion": self.conclusion, "found": self.found,
                "named": [it.named for it in self.iterations if it.effect is not None],
                "n_rows": int(len(self.y)), "elapsed_s": self.elapsed_s,
                "model": list(self.model.describe()), "settings": self.settings,
                "error_unit": self.report_unit, "units": self.units,
                "messages": list(self.messages),
                "error_initial": self.reported(self.error_initial),
                "error_final": self.reported(self.error_final),
                "final_sizes": self.final_sizes(),
                "iterations": its}


def _unit_of(column):
    from labdata.units import split_name
    return split_name(str(column))[1]


def display_name(effect: str) -> str:
    """A candidate's name as a reader sees it: the column for ``generic:`` / ``group:``."""
    return effect.split(":", 1)[1] if effect.startswith(("generic:", "group:")) else effect


# library warnings -> what they mean for the loop's result
_WARNING_MEANINGS = (
    (r"rank.deficient|singular|SingularMatrix",
     "a design matrix was rank-deficient (two terms carry the same information); the "
     "shared part is counted once and the separate coefficients of those terms are not "
     "identified"),
    (r"divide by zero|invalid value|overflow",
     "a numerical overflow or an undefined value (division by zero, log of zero) occurred "
     "in a fit; a candidate whose prediction was not finite was dropped"),
    (r"converg|ConvergenceWarning|maximum number of iterations",
     "an optimiser stopped before it converged; that fit's p-value and size are "
     "approximate"),
    (r"smallest eigenvalue|condition number|multicollinearity",
     "strong multicollinearity in a fit: individual coefficients are poorly determined"),
    (r"kurtosistest|skewtest|normaltest",
     "too few rows for a normality test of the residuals; its p-value is not reported"),
    (r"Degrees of freedom <= 0|dof",
     "a statistic had no residual degrees of freedom (as many terms as rows)"),
)


class captured_warnings:
    """Context manager: library warnings are recorded, translated (`_WARNING_MEANINGS`)
    and appended to ``messages`` once each, instead of reaching the terminal."""

    def __init__(self, messages, where="loop"):
        self.messages = messages
        self.where = where

    def __enter__(self):
        import warnings
        self._cm = warnings.catch_warnings(record=True)
        self._log = self._cm.__enter__()
        warnings.simplefilter("always")
        return self.messages

    def __exit__(self, *exc):
        import re
        self._cm.__exit__(*exc)
        for w in self._log:
            text = f"{w.category.__name__}: {w.message}"
            meaning = next((m for pat, m in _WARNING_MEANINGS if re.search(pat, text, re.I)),
                           None)
            known = meaning is not None
            meaning = meaning or "the library warned; the result is reported as computed"
            msg = f"{self.where}: {meaning} ({text.splitlines()[0][:160]})"
            # one message per known meaning (statsmodels >= 0.15 and the loop's own rank
            # check both report a rank-deficient design); unknown warnings each their own
            seen = any(m.startswith(f"{self.where}: {meaning} (") for m in self.messages)
            if msg not in self.messages and not (known and seen):
                self.messages.append(msg)
        return False


def _confounding_sentence(effect, members, reasons, roles) -> str:
    """Plain words: the design cannot separate these, and what experiment would."""
    names = [display_name(m) for m in members]
    listed = ", ".join(names[:-1]) + f" and {names[-1]}" if len(names) > 1 else names[0]
    vary = [display_name(m) for m in members if roles.get(m) not in ("calendar", "identifier")]
    cal = [display_name(m) for m in members if roles.get(m) == "calendar"]
    exp = []
    if len(names) <= 3:
        for v in vary:
            rest = [x for x in names if x != v]
            exp.append(f"vary {v} alone with {', '.join(rest)} held fixed")
    elif vary:
        exp.append(f"vary one of {', '.join(vary)} at a time with the others held fixed")
    if cal:
        exp.append(f"repeat one fixed set-up at different {' / '.join(cal)} (a calendar "
                   "variable is separated from a set-up change only by repeating the same "
                   "set-up over time)")
    s = (f"{display_name(effect)} is confounded: the design cannot separate {listed} "
         f"({'; '.join(reasons)}), they changed together in these data, so the effect "
         f"belongs to any of them; an experiment that would tell them apart: "
         f"{'; or '.join(exp) if exp else 'a design in which they vary independently'}")
    if cal:
        s += (f". {' / '.join(cal)} is a calendar or sequence variable: it stands for drift "
              "or a change of set-up, not for a physical cause")
    return s


def _group_size(fit, cand, confidence):
    """Per-level offsets of a group effect on the working scale, with t intervals (the
    last level's offset is minus the sum of the others)."""
    col = cand.needs[0]
    if getattr(fit, "levels", None) is not None:  # a formula model (statsmodels OLS)
        levels = fit.levels.get(col, ())
        free = [f"group[{col}={lev}]" for lev in levels[:-1]]
        cov = np.asarray(fit.results.cov_params().loc[free, free], float)
        est = np.array([fit.params[n] for n in free])
    else:
        levels = fit.params.get(f"_lv_{col}") or ()
        free = [f"group_{col}_{j}" for j in range(len(levels))
                if f"group_{col}_{j}" in fit.params]
        if not free or not hasattr(fit, "cov"):
            return []
        idx = [fit.free.index(n) for n in free]
        cov = fit.cov()[np.ix_(idx, idx)]
        est = np.array([fit.params[n] for n in free])
    t = stats.t.ppf(0.5 + confidence / 2, max(fit.n - fit.n_free, 1))
    out = []
    for j, lev in enumerate(levels):
        if j < len(free):
            e, se = float(est[j]), float(np.sqrt(max(cov[j, j], 0.0)))
        else:
            e, se = -float(est.sum()), float(np.sqrt(max(cov.sum(), 0.0)))
        out.append({"parameter": f"offset[{col}={lev}]", "estimate": e,
                    "ci_low": e - t * se, "ci_high": e + t * se})
    return out


def _size(fit, cand, confidence):
    if cand.kind == "group":
        return _group_size(fit, cand, confidence)
    out = []
    for name in cand.size_params:
        try:
            est, lo, hi = fit.interval(name, confidence)
        except (ValueError, KeyError, BitrockError):
            continue
        out.append({"parameter": name, "estimate": est, "ci_low": lo, "ci_high": hi})
        if name in _DERIVED:
            dname, f = _DERIVED[name]
            vals = [f(v) if v != 0 else np.inf for v in (est, lo, hi)]
            if lo > 0 or name == "beta_bounce":  # a monotone map keeps the interval
                out.append({"parameter": dname, "estimate": float(vals[0]),
                            "ci_low": float(min(vals[1], vals[2])),
                            "ci_high": float(max(vals[1], vals[2]))})
    return out


def adjust_pvalues(p, method="holm"):
    """Holm (step-down) or Benjamini-Hochberg (step-up) adjusted p-values.

    The same numbers as ``statsmodels.stats.multitest.multipletests(p, method=...)[1]``
    (checked in the tests); computed here because that function runs a full
    garbage collection on every call, which dominated the loop's run time.

    References
    ----------
    Holm, S. (1979). A simple sequentially rejective multiple test procedure.
    Scand. J. Statist. 6(2), 65-70.
    Benjamini, Y., Hochberg, Y. (1995). Controlling the false discovery rate.
    J. R. Statist. Soc. B 57(1), 289-300. https://doi.org/10.1111/j.2517-6161.1995.tb02031.x
    """
    p = np.asarray(p, float)
    m = len(p)
    o = np.argsort(p, kind="stable")
    ps = p[o]
    if method == "holm":
        adj = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * ps))
    elif method == "fdr_bh":
        adj = np.minimum(1.0, np.minimum.accumulate((m / np.arange(m, 0, -1) * ps[::-1]))[::-1])
    else:
        raise InputError(f"correction: expected 'holm' or 'fdr_bh', got {method!r}")
    out = np.empty(m)
    out[o] = adj
    return out


def _work_rmse(y, pred, transform):
    r = working_residual(y, pred, transform)
    return float(np.sqrt(np.mean(r ** 2)))


class _GroupBootstrap:
    """Paired bootstrap over held-out groups of sums of squared working residuals."""

    def __init__(self, groups, n_boot, seed):
        g = np.asarray([str(v) for v in groups], dtype=object)
        uniq, self.gidx = np.unique(g, return_inverse=True)
        self.ng = len(uniq)
        # counts of each group in each resample: sums over resamples are one matrix product
        pick = np.random.default_rng(seed + 7919).integers(0, self.ng, (n_boot, self.ng))
        self.counts = np.zeros((n_boot, self.ng))
        np.add.at(self.counts, (np.repeat(np.arange(n_boot), self.ng), pick.ravel()), 1.0)

    def sums(self, r):
        per = np.bincount(self.gidx, weights=np.asarray(r, float) ** 2, minlength=self.ng)
        return self.counts @ per

    def gain_low(self, s0, r1, alpha):
        """One-sided lower (1 - alpha) bound of the gain 1 - RMSE_1/RMSE_0."""
        g = 1.0 - np.sqrt(self.sums(r1) / np.maximum(s0, 1e-300))
        return float(np.quantile(g, alpha))

    def not_worse(self, r_best, r_alt, alpha):
        """True when the alternative's held-out error is not significantly above the best's."""
        d = self.sums(r_alt) - self.sums(r_best)
        return float(np.mean(d <= 0.0)) > alpha


def close_loop(model, table, candidates, *, groups=None, order=None, alpha=0.05, min_gain=0.10,
               max_iterations=5, generic=True, exclude=(), correction="holm", n_folds=None,
               seed=0, confidence=0.95, n_boot=500, diagnostics=True, gain_test=False,
               n_gain_boot=400, target_gain=False) -> LoopResult:
    """Iterate model -> residual -> candidate -> added effect until nothing passes.

    Parameters
    ----------
    model : object
        Initial model (`BitRockROM`, `FormulaModel` or compatible).
    table : pandas.DataFrame
        Measured rows with the model's target column.
    candidates : list of Candidate
        Physical candidates.
    groups : str or array_like, optional
        Grouping for the held-out folds (column name or labels); default the
        ``run`` column, else each row its own group.
    order : str or array_like, optional
        Run order for the residual diagnostics; default ``run_order`` column or rows.
    alpha : float
        Family-wise (Holm) or false-discovery (BH) level per iteration. [-]
    min_gain : float
        Minimum relative held-out RMSE reduction for a candidate to pass. [-]
    max_iterations : int
        Most effects added.
    generic : bool
        Also test every recorded variable the model does not use.
    exclude : iterable of str
        Regexes of columns never used as generic variables (responses, ids).
    correction : {"holm", "fdr_bh"}
        Multiple-testing control across the candidates of an iteration.
    n_folds : int, optional
        Held-out folds; default leave-one-group-out.
    seed : int
        Seed for the fold shuffle and the bootstrap.
    confidence : float
        Level of the intervals. [-]
    n_boot : int
        Bootstrap resamples for the error intervals.
    diagnostics : bool
        Run `residual_structure` on the residuals of every iteration's model
        (``Iteration.structure``); off in large studies.
    gain_test : bool
        Also require the held-out gain's bootstrap lower bound (one-sided,
        level 1 - alpha) to be above zero.
    n_gain_boot : int
        Group-bootstrap resamples of the gain test and of the comparison of the
        chosen candidate with the other passing ones (alternatives).
    target_gain : bool
        Also require the held-out RMSE in the target's own units (``cv_rmse``, m/h
        for ROP) not to rise: the decision is on the working scale (log ROP), where
        a few very slow intervals of a field log can dominate while the error in m/h
        gets worse.

    Returns
    -------
    LoopResult

    Raises
    ------
    InputError
        An empty table, a missing target, fewer than 3 groups, a bad ``alpha``,
        ``min_gain`` or ``correction``.
    """
    messages = []
    with captured_warnings(messages, "loop"):
        return _close_loop(model, table, candidates, groups, order, alpha, min_gain,
                           max_iterations, generic, exclude, correction, n_folds, seed,
                           confidence, n_boot, diagnostics, gain_test, n_gain_boot, messages,
                           target_gain)


def _candidate_column(c):
    """The one recorded variable a candidate stands for (None for a law of several)."""
    return c.needs[0] if len(c.needs) == 1 else None


def _close_loop(model, table, candidates, groups, order, alpha, min_gain, max_iterations,
                generic, exclude, correction, n_folds, seed, confidence, n_boot, diagnostics,
                gain_test, n_gain_boot, messages, target_gain=False):
    t0 = time.perf_counter()
    if not 0 < alpha < 1:
        raise InputError(f"alpha: expected 0 < alpha < 1, got {alpha!r}")
    if not 0 <= min_gain < 1:
        raise InputError(f"min_gain: expected 0 <= min_gain < 1, got {min_gain!r}")
    if correction not in ("holm", "fdr_bh"):
        raise InputError(f"correction: expected 'holm' or 'fdr_bh', got {correction!r}")
    if len(table) == 0:
        raise InputError("close_loop: the table has no rows")
    table = table.reset_index(drop=True)
    target = model.target
    if target not in table.columns:
        raise InputError(f"target column {target!r} not in the table (columns: "
                         f"{', '.join(map(str, table.columns))})")
    y = pd.to_numeric(table[target], errors="coerce").to_numpy(float)
    if isinstance(groups, str):
        groups = table[groups].to_numpy()
    elif groups is None:
        groups = table["run"].to_numpy() if "run" in table.columns else np.arange(len(table))
    if isinstance(order, str):
        order = table[order].to_numpy(float)
    elif order is None and "run_order" in table.columns:
        order = table["run_order"].to_numpy(float)
    folds = make_folds(groups, n_folds, seed)
    claimed = set()
    for c in candidates:
        claimed.update(c.claims)
    n = len(table)
    transform = model.transform

    gboot = _GroupBootstrap(groups, n_gain_boot, seed)
    initial = model
    fit = model.fit(table)
    pred_cv = cv_predict(model, table, folds, getattr(fit, 'x', None))
    err0 = bootstrap_errors(y, pred_cv, groups, n_boot, confidence, seed)
    err_initial, pred_initial = err0, pred_cv
    used = set()
    iterations = []
    conf = None
    for it in range(1, max_iterations + 1):
        e0 = _work_rmse(y, pred_cv, transform)
        r0 = working_residual(y, pred_cv, transform)
        s0 = gboot.sums(r0)
        pool = [c for c in candidates if c.name not in used]
        if generic:
            pool += [c for c in generic_candidates(table, model, claimed, exclude, groups)
                     if c.name not in used]
        if conf is None:  # collinearity of the candidates' variables, once, before testing
            conf = confounded_sets(table, [v for v in map(_candidate_column, pool) if v])
        by_col = {}
        for c in pool:
            v = _candidate_column(c)
            if v is not None and c.applicable(table)[0]:  # only candidates that can be tested
                by_col.setdefault(v, []).append(c.name)

        def twins(c):
            v = _candidate_column(c)
            if v is None or v not in conf:
                return []
            return [n for m in conf[v][0] for n in by_col.get(m, []) if n != c.name]
        rows, fits, preds = [], {}, {}
        for c in pool:
            ok, why = c.applicable(table)
            row = dict.fromkeys(SCORE_COLUMNS, np.nan)
            row.update(candidate=c.name, kind=c.kind, role=c.role,
                       confounded_with=" / ".join(display_name(n) for n in twins(c)),
                       applicable=ok, reason=why, passed=False)
            if ok:
                try:
                    ext = model.with_effect(c.effect)
                    # start the new effect's search from the current solution
                    f1 = (ext.fit(table, init=fit.params) if getattr(ext, "supports_start",
                                                                    False) else ext.fit(table))
                    q = f1.n_free - fit.n_free
                    if q <= 0:
                        raise InputError("adds no parameter")
                    dof = n - f1.n_free
                    if dof <= 0:
                        raise InputError(f"{n} rows for {f1.n_free} parameters")
                    fstat = ((fit.rss - f1.rss) / q) / max(f1.rss / dof, 1e-300)
                    p = float(stats.f.sf(max(fstat, 0.0), q, dof))
                    pc = cv_predict(ext, table, folds, getattr(f1, 'x', None))
                    if not np.all(np.isfinite(pc)):
                        raise InputError("non-finite held-out prediction")
                    e1 = _work_rmse(y, pc, transform)
                    row.update(q=q, f_stat=float(fstat), p_value=p, cv_rmse_work=e1,
                               cv_rmse=float(np.sqrt(np.mean((y - pc) ** 2))),
                               cv_gain=1.0 - e1 / e0 if e0 > 0 else 0.0,
                               cv_gain_low=gboot.gain_low(
                                   s0, working_residual(y, pc, transform), alpha))
                    fits[c.name] = (ext, f1)
                    preds[c.name] = pc
                except BitrockError as exc:
                    row.update(applicable=False, reason=f"fit failed: {exc}")
            rows.append(row)
        scores = pd.DataFrame(rows, columns=list(SCORE_COLUMNS))
        tested = scores["applicable"].to_numpy(bool) & np.isfinite(
            scores["p_value"].to_numpy(float))
        if tested.any():
            scores.loc[tested, "p_adjusted"] = adjust_pvalues(
                scores.loc[tested, "p_value"].to_numpy(float), correction)
            scores["passed"] = (tested & (scores["p_adjusted"].to_numpy(float) < alpha)
                                & (scores["cv_gain"].to_numpy(float) >= min_gain))
            if gain_test:
                scores["passed"] &= scores["cv_gain_low"].to_numpy(float) > 0.0
            if target_gain:
                scores["passed"] &= scores["cv_rmse"].to_numpy(float) <= err0.rmse
        structure = (residual_structure(fit.resid, table, fitted=np.log(fit.predict(table))
                                        if transform == "log" else fit.predict(table),
                                        order=order) if diagnostics else None)
        passed = scores[scores["passed"]]
        if passed.empty:
            iterations.append(Iteration(it, None, None, None, None, None, None, None, [],
                                        err0, None, scores, structure))
            break
        best = passed.sort_values("cv_gain", ascending=False).iloc[0]
        cand = next(c for c in pool if c.name == best["candidate"])
        rb = working_residual(y, preds[cand.name], transform)
        e_best = float(best["cv_rmse_work"])
        alternatives = [str(n) for n, e in zip(passed["candidate"], passed["cv_rmse_work"])
                        if n != cand.name and e <= (1.0 + min_gain) * e_best
                        and gboot.not_worse(rb, working_residual(y, preds[n], transform),
                                            alpha)]
        group = twins(cand)
        confounded = [n for n in group if n not in alternatives]
        sentence = None
        if group:
            v = _candidate_column(cand)
            roles = {c.name: c.role for c in pool}
            sentence = _confounding_sentence(cand.name, [cand.name] + group, conf[v][1],
                                             roles)
        elif cand.role == "calendar":
            sentence = (f"{display_name(cand.name)} is a calendar or sequence variable: it "
                        "stands for drift or a change of set-up, not for a physical cause")
        model, fit = fits[cand.name]
        pred_cv = preds[cand.name]
        err1 = bootstrap_errors(y, pred_cv, groups, n_boot, confidence, seed)
        iterations.append(Iteration(it, cand.name, cand.kind, cand.mechanism, cand.change,
                                    float(best["p_value"]), float(best["p_adjusted"]),
                                    float(best["cv_gain"]), _size(fit, cand, confidence),
                                    err0, err1, scores, structure, cand, alternatives,
                                    confounded, sentence, cand.role))
        used.add(cand.name)
        err0 = err1
    return LoopResult(iterations, model, fit, initial, err_initial, err0, pred_initial,
                      pred_cv, y, target, time.perf_counter() - t0,
                      {"alpha": alpha, "min_gain": min_gain, "correction": correction,
                       "n_folds": len(folds), "confidence": confidence, "gain_test": gain_test,
                       "target_gain": target_gain},
                      messages)


def loop_drilloff(steps, calibration=None, candidates=None, target="rop_m_per_h",
                  tool_kc=None, tool_law=None, axial=None, **kwargs) -> LoopResult:
    """The loop on a drill-off step table with the bit-rock ROM.

    Parameters
    ----------
    steps : pandas.DataFrame
        Step table (`reports.validation.tables.campaign_step_table`).
    calibration : pandas.DataFrame, optional
        A calibration table (a baseline campaign, later a DEM sweep): the ROM's
        constants are fitted on it and fixed, so effects that act on the whole
        campaign (hold-down at a constant BHP) show as residual. Without it the
        constants are fitted on ``steps`` together with each candidate.
    candidates : list of str, optional
        Names from `drilling_candidates` (default all) and/or ``generic``.
    target : str
        Measured ROP column (in ``steps`` and ``calibration``). [m/h]
    tool_kc : dict, optional
        Compliance label -> (K [N/m], C [N s/m]) of the tool (damper results,
        campaign metadata, `reports.validation.dem_surrogate.tool_kc_from_sweep`);
        given, the ROM's tool factor is driven by K and C (``tool_law="kc"``).
    tool_law : {"gain", "kc", "axial"}, optional
        Default ``kc`` when ``tool_kc`` is given or the tables carry
        ``tool_stiffness_N_m, tool_damping_N_s_m``, else ``gain``. ``axial``
        simulates the tool's axial dynamics (`reports.validation.axial`).
    axial : dict, optional
        Settings of the ``axial`` tool law (`BitRockROM`'s ``axial``).
    **kwargs
        Passed to `close_loop`.
    """
    from .rom import TOOL_KC_COLUMNS, attach_tool_kc
    if tool_kc is not None:
        steps = attach_tool_kc(steps, tool_kc, "tool_kc (steps)")
        if calibration is not None:
            calibration = attach_tool_kc(calibration, tool_kc, "tool_kc (calibration)")
    if tool_law is None:
        has = all(set(TOOL_KC_COLUMNS) <= set(t.columns) for t in (steps, calibration)
                  if t is not None)
        tool_law = "kc" if has else "gain"
    rom = BitRockROM(target=target, tool_law=tool_law,
                     **({"axial": axial} if tool_law == "axial" else {}))
    if calibration is not None:
        rom = rom.calibrate(calibration)
    lib = drilling_candidates()
    if candidates is not None:
        lib = _select(lib, candidates)
        kwargs.setdefault("generic", "generic" in candidates)
    kwargs.setdefault("exclude", DRILLING_EXCLUDE)
    return close_loop(rom, steps, lib, **kwargs)


def loop_dem(steps, sweep, candidates=None, target="rop_m_per_h", ucs_dem_mpa=None,
             cutters_per_track=None, setting_map=None, law="power", calibrate=(),
             surrogate_uncertainty=True, **kwargs) -> LoopResult:
    """The loop on a drill-off step table with every step predicted from the DEM.

    Parameters
    ----------
    steps : pandas.DataFrame
        Step table (`reports.validation.tables.campaign_step_table`); needs
        ``wob_kN, cutters, rated_rpm, ucs_mpa, compliance`` and the target.
    sweep : DemSurrogate, pandas.DataFrame or path
        The DEM sweep (rows of ``bitrock dem sweep``) or a fitted surrogate.
    candidates : list of str, optional
        Names from `reports.validation.candidates.dem_candidates` (the drilling
        ones and ``dem_scale``) and/or ``generic``.
    target : str
        Measured ROP column. [m/h]
    ucs_dem_mpa : float, optional
        UCS of the DEM specimen (default the calibrated material's). [MPa]
    cutters_per_track : int, optional
        Cutters per track of the bit (default: the cutter count for a 1- or 2-cutter
        lab bit, else 1, as `reports.validation.dem_surrogate.default_cutters_per_track`). [-]
    setting_map : dict, optional
        Step compliance label -> DEM sweep setting.
    law : {"power", "detournay"}
        The surrogate's depth-of-cut law when ``sweep`` is a table or path.
    calibrate : iterable of str
        DEM-to-bit constants fitted on the measured steps before any effect is traced:
        ``dem_scale`` (the level: a 2-D single cutter cannot give a bit's absolute depth
        of cut) and/or ``tool_benefit`` (the size of the DEM's compliance benefit). They
        are then part of the initial model, not candidates, so the loop traces only what
        is left once the DEM's level is set by the data. Default: none (the DEM as it is).
    surrogate_uncertainty : bool
        Fit by GLS with the surrogate's parameter covariance from the DEM sweep carried
        to every step (delta method; `reports.validation.dem_model`), so a residual
        pattern the DEM's own uncertainty could produce counts as noise.
    **kwargs
        Passed to `close_loop`.

    Raises
    ------
    FormatError
        A sweep file or table that lacks a column (the message names the file).
    InputError
        A compliance setting the sweep does not cover, a missing step column.
    """
    from .dem_model import _DEM_ONLY, DemRopModel, as_surrogate
    calibrate = tuple(dict.fromkeys(calibrate))
    bad = [c for c in calibrate if c not in _DEM_ONLY]
    if bad:
        raise InputError(f"calibrate: {bad} not among the DEM-to-bit constants "
                         f"{list(_DEM_ONLY)}")
    model = DemRopModel(target=target, surrogate=as_surrogate(sweep, law),
                        ucs_dem_mpa=ucs_dem_mpa,
                        cutters_per_track=cutters_per_track,
                        setting_map=tuple(sorted((setting_map or {}).items())),
                        effects=calibrate)
    if surrogate_uncertainty:
        model = model.with_surrogate_uncertainty(steps)
    lib = [c for c in dem_candidates() if c.name not in calibrate]
    if candidates is not None:
        lib = _select(lib, candidates)
        kwargs.setdefault("generic", "generic" in candidates)
    kwargs.setdefault("exclude", DRILLING_EXCLUDE)
    return close_loop(model, steps, lib, **kwargs)


def loop_surface(table, target, rhs="poly8", candidates=None, log=False, **kwargs) -> LoopResult:
    """The loop on a damper results table (or any table) with a formula model.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per record with the target and the recorded variables.
    target : str
        Column to explain (e.g. ``stiffness_kN_mm``).
    rhs : str
        Formula right-hand side or a named model (``poly8``, the thesis surface).
    candidates : list of str, optional
        Names from `damper_candidates` (default all) and/or ``generic``.
    log : bool
        Model log(target).
    """
    if rhs == "poly8":
        rhs = named_formula("poly8", target)
    lib = damper_candidates()
    if candidates is not None:
        lib = _select(lib, candidates)
        kwargs.setdefault("generic", "generic" in candidates)
    kwargs.setdefault("exclude", DAMPER_EXCLUDE)
    if "groups" not in kwargs:
        kwargs["groups"] = np.arange(len(table))
    return close_loop(FormulaModel(target, rhs, log=log), table, lib, **kwargs)


def _select(lib, names):
    known = {c.name: c for c in lib}
    bad = [n for n in names if n not in known and n != "generic"]
    if bad:
        raise InputError(f"candidates: unknown {bad}; known: {sorted(known)} and 'generic'")
    return [known[n] for n in names if n in known]


def nested_holdout_error(make_loop, table, groups, n_folds=5, seed=0) -> dict:
    """Honest held-out error of the whole procedure (selection inside each fold).

    Parameters
    ----------
    make_loop : callable
        ``make_loop(train_table) -> LoopResult``.
    table : pandas.DataFrame
        All rows.
    groups : array_like
        Group labels for the outer folds.

    Returns
    -------
    dict
        ``rmse_initial, rmse_final`` over the outer held-out rows and the effects
        found in each outer fold.
    """
    folds = make_folds(groups, n_folds, seed)
    y = None
    p0 = np.full(len(table), np.nan)
    p1 = np.full(len(table), np.nan)
    found = []
    for test in folds:
        train = np.setdiff1d(np.arange(len(table)), test)
        res = make_loop(table.iloc[train].reset_index(drop=True))
        te = table.iloc[test].reset_index(drop=True)
        p0[test] = res.initial_model.fit(table.iloc[train].reset_index(drop=True)).predict(te)
        p1[test] = res.fit.predict(te)
        found.append(res.found)
        y = res.target
    yv = table[y].to_numpy(float)
    return {"rmse_initial": float(np.sqrt(np.mean((yv - p0) ** 2))),
            "rmse_final": float(np.sqrt(np.mean((yv - p1) ** 2))), "found": found}


__all__ += ["Candidate"]
