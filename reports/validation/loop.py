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
   cuts the held-out error by at least ``min_gain``; of those that pass the one
   with the largest held-out gain is added (the decision rests on held-out
   error, the evidence on the corrected test); its size is reported with a
   confidence interval;
5. repeat until no candidate passes; then the loop says so plainly.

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

from .candidates import (DAMPER_EXCLUDE, DRILLING_EXCLUDE, Candidate, damper_candidates,
                         drilling_candidates, generic_candidates)
from .crossval import (ErrorSummary, bootstrap_errors, cv_predict, make_folds,
                       working_residual)
from .formula import FormulaModel, named_formula
from .residuals import residual_structure
from .rom import BitRockROM

__all__ = ["close_loop", "LoopResult", "Iteration", "loop_drilloff", "loop_surface",
           "nested_holdout_error", "SCORE_COLUMNS", "adjust_pvalues"]

SCORE_COLUMNS = ("candidate", "kind", "applicable", "reason", "q", "f_stat", "p_value",
                 "p_adjusted", "cv_rmse_work", "cv_gain", "passed")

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

    def to_dict(self) -> dict:
        return {"iteration": self.index, "effect": self.effect, "kind": self.kind,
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
        return (f"effects added: {', '.join(self.found)}; held-out RMSE "
                f"{self.error_initial.rmse:.4g} -> {self.error_final.rmse:.4g} {self.target} "
                "units; after that no further candidate passes")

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
        for c in ("run", "step", "compliance"):
            if c in table.columns:
                out.insert(0, c, table[c].to_numpy())
        return out

    def summary(self) -> str:
        lines = [f"Validation loop on {self.target} ({len(self.y)} rows, "
                 f"{self.elapsed_s:.2f} s)", self.conclusion, ""]
        for it in self.iterations:
            if it.effect is None:
                lines.append(f"iteration {it.index}: nothing passes")
                continue
            lines.append(f"iteration {it.index}: {it.effect} ({it.mechanism}); change: "
                         f"{it.change}")
            lines.append(f"  p = {it.p_value:.3g} (Holm-adjusted {it.p_adjusted:.3g}), "
                         f"held-out gain {100 * it.cv_gain:.1f} %")
            for s in it.size:
                lines.append(f"  {s['parameter']} = {s['estimate']:.4g} "
                             f"[{s['ci_low']:.4g}, {s['ci_high']:.4g}]")
            b, a = it.error_before, it.error_after
            lines.append(f"  held-out RMSE {b.rmse:.4g} [{b.rmse_ci[0]:.3g}, {b.rmse_ci[1]:.3g}]"
                         f" -> {a.rmse:.4g} [{a.rmse_ci[0]:.3g}, {a.rmse_ci[1]:.3g}]; MAE "
                         f"{b.mae:.4g} -> {a.mae:.4g}; max {b.max:.4g} -> {a.max:.4g}")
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
        return {"target": self.target, "conclusion": self.conclusion, "found": self.found,
                "n_rows": int(len(self.y)), "elapsed_s": self.elapsed_s,
                "model": list(self.model.describe()), "settings": self.settings,
                "error_initial": self.error_initial.to_dict(),
                "error_final": self.error_final.to_dict(),
                "final_sizes": self.final_sizes(),
                "iterations": [it.to_dict() for it in self.iterations]}


def _size(fit, cand, confidence):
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


def close_loop(model, table, candidates, *, groups=None, order=None, alpha=0.05, min_gain=0.10,
               max_iterations=5, generic=True, exclude=(), correction="holm", n_folds=None,
               seed=0, confidence=0.95, n_boot=500, diagnostics=True) -> LoopResult:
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

    Returns
    -------
    LoopResult

    Raises
    ------
    InputError
        An empty table, a missing target, fewer than 3 groups, a bad ``alpha``,
        ``min_gain`` or ``correction``.
    """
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

    initial = model
    fit = model.fit(table)
    pred_cv = cv_predict(model, table, folds, getattr(fit, 'x', None))
    err0 = bootstrap_errors(y, pred_cv, groups, n_boot, confidence, seed)
    err_initial, pred_initial = err0, pred_cv
    used = set()
    iterations = []
    for it in range(1, max_iterations + 1):
        e0 = _work_rmse(y, pred_cv, transform)
        pool = [c for c in candidates if c.name not in used]
        if generic:
            pool += [c for c in generic_candidates(table, model, claimed, exclude)
                     if c.name not in used]
        rows, fits, preds = [], {}, {}
        for c in pool:
            ok, why = c.applicable(table)
            row = dict.fromkeys(SCORE_COLUMNS, np.nan)
            row.update(candidate=c.name, kind=c.kind, applicable=ok, reason=why, passed=False)
            if ok:
                try:
                    ext = model.with_effect(c.effect)
                    f1 = ext.fit(table)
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
                               cv_gain=1.0 - e1 / e0 if e0 > 0 else 0.0)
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
        model, fit = fits[cand.name]
        pred_cv = preds[cand.name]
        err1 = bootstrap_errors(y, pred_cv, groups, n_boot, confidence, seed)
        iterations.append(Iteration(it, cand.name, cand.kind, cand.mechanism, cand.change,
                                    float(best["p_value"]), float(best["p_adjusted"]),
                                    float(best["cv_gain"]), _size(fit, cand, confidence),
                                    err0, err1, scores, structure, cand))
        used.add(cand.name)
        err0 = err1
    return LoopResult(iterations, model, fit, initial, err_initial, err0, pred_initial,
                      pred_cv, y, target, time.perf_counter() - t0,
                      {"alpha": alpha, "min_gain": min_gain, "correction": correction,
                       "n_folds": len(folds), "confidence": confidence})


def loop_drilloff(steps, calibration=None, candidates=None, target="rop_m_per_h",
                  **kwargs) -> LoopResult:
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
    **kwargs
        Passed to `close_loop`.
    """
    rom = BitRockROM(target=target)
    if calibration is not None:
        rom = rom.calibrate(calibration)
    lib = drilling_candidates()
    if candidates is not None:
        lib = _select(lib, candidates)
        kwargs.setdefault("generic", "generic" in candidates)
    kwargs.setdefault("exclude", DRILLING_EXCLUDE)
    return close_loop(rom, steps, lib, **kwargs)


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
