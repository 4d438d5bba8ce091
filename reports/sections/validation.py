"""The validation loop's findings: effects found, with the held-out error before and after.

The loop lives in `reports.validation`. If that package defines a hook
``report_section(ctx) -> reports.sections.content.Section`` the section is its own;
otherwise this module runs the loop's public API itself:

- drill-off: the campaign's step table (`reports.validation.tables.campaign_step_table`)
  against the reduced-order bit-rock model (`reports.validation.loop.loop_drilloff`) and,
  when a DEM sweep table is at hand (``ctx.results["dem_sweep_table"]``, a DataFrame of
  ``bitrock dem sweep`` rows put there by the DEM section, else the shipped
  ``dem/data/lab_sweep.csv``), against the DEM surrogate (`reports.validation.loop.loop_dem`)
  with the DEM's level and compliance benefit fitted on the steps first (``DEM_CALIBRATE``);
- damper: the stiffness of each element and stack size with enough tests against the
  thesis's 8-term surface (`reports.validation.loop.loop_surface`).

Each loop's conclusion, iterations (effect, p-values, held-out gain, size with its
interval, error before and after) and figures are shown; a loop that cannot run on the
data (too few rows) says why.
"""
from __future__ import annotations

import importlib

import pandas as pd

from labdata.errors import BitrockError

from .content import Section, unavailable

TITLE = "Validation loop: model vs measured"

_MIN_SURFACE_ROWS = 12  # 8 surface terms + candidates + held-out folds
# DEM-to-bit constants fitted on the measured steps before the DEM loop traces effects
DEM_CALIBRATE = ("dem_scale", "tool_benefit")


def build(ctx) -> Section:
    try:
        mod = importlib.import_module("reports.validation")
    except ModuleNotFoundError as exc:
        if exc.name not in ("reports.validation",):
            raise
        return unavailable("validation", TITLE, "the validation loop (reports.validation) is "
                           "not part of this installation")
    hook = getattr(mod, "report_section", None)
    if callable(hook):
        sec = hook(ctx)
        if not isinstance(sec, Section):
            raise TypeError("reports.validation.report_section must return a "
                            f"reports.sections.content.Section, got {type(sec).__name__}")
        sec.key, sec.title = "validation", sec.title or TITLE
        return sec
    if not ctx.config["validation"]["enabled"]:
        return unavailable("validation", TITLE, "switched off in the configuration "
                           "([validation] enabled = false)")
    return _builtin(ctx)


def _error_row(label, e):
    return {"model": label, "rmse": e.rmse, "rmse_ci_low": e.rmse_ci[0],
            "rmse_ci_high": e.rmse_ci[1], "mae": e.mae, "mae_ci_low": e.mae_ci[0],
            "mae_ci_high": e.mae_ci[1], "max": e.max, "max_ci_low": e.max_ci[0],
            "max_ci_high": e.max_ci[1]}


def _frames(loop, result):
    """Iterations, errors and candidate scores of one loop, each row tagged ``loop``."""
    rows = []
    for it in result.iterations:
        size = "; ".join(f"{z['parameter']} = {z['estimate']:.4g} [{z['ci_low']:.4g}, "
                         f"{z['ci_high']:.4g}]" for z in (it.size or []))
        rows.append({"loop": loop, "target": result.target, "iteration": it.index,
                     "effect": it.effect or "none passes",
                     "named": it.named or "none passes",
                     "role": getattr(it, "role", None),
                     "confounding": getattr(it, "confounding", None), "mechanism": it.mechanism,
                     "change": it.change, "p_value": it.p_value, "p_adjusted": it.p_adjusted,
                     "cv_gain": it.cv_gain, "size": size, "rmse_before": it.error_before.rmse,
                     "rmse_after": None if it.error_after is None else it.error_after.rmse})
    errors = pd.DataFrame([_error_row("initial", result.error_initial),
                           _error_row("final", result.error_final)])
    errors.insert(0, "loop", loop)
    errors.insert(1, "target", result.target)
    scores = [it.scores.assign(loop=loop, iteration=it.index) for it in result.iterations
              if isinstance(it.scores, pd.DataFrame) and len(it.scores)]
    return pd.DataFrame(rows), errors, scores


def _figures(s, stem, what, result, table):
    from reports.validation.figures import (plot_error_bars, plot_measured_vs_predicted,
                                            plot_residuals_before_after)
    s.figure(f"{stem}_errors", plot_error_bars(result),
             f"{what}: held-out RMSE, MAE and max error per iteration")
    s.figure(f"{stem}_measured_vs_predicted", plot_measured_vs_predicted(result),
             f"{what}: measured vs held-out predicted, initial and final model")
    s.figure(f"{stem}_residuals", plot_residuals_before_after(result, table),
             f"{what}: held-out residuals before and after")


def _render(s, stem, what, result, table):
    """One loop as a section part: conclusion, tables and figures."""
    _render_all(s, [(stem, what, result, table)], max_figures=1)


def _render_all(s, loops, max_figures):
    """Several loops: one line each, stacked tables, figures of the loops that found an
    effect first (at most ``max_figures`` loops drawn)."""
    its, errs, scores = [], [], []
    for stem, what, result, _ in loops:
        s.text(f"{what}: {result.conclusion}.")
        for m in getattr(result, "messages", ()):
            s.text(f"{what}: {m}", "note")
        a, b, c = _frames(stem, result)
        its.append(a)
        errs.append(b)
        scores += c
    front = ["loop", "iteration"]
    if len(loops) == 1:
        stem = loops[0][0]
        names = (f"{stem}_iterations", f"{stem}_errors", f"{stem}_candidates")
    else:
        names = ("loop_iterations", "loop_errors", "loop_candidates")
    s.table(names[0], pd.concat(its, ignore_index=True), "Iterations of the loop(s): the "
            "effect added, its p-value (Holm-adjusted), held-out gain, size with its interval "
            "and the held-out RMSE before and after (target units)")
    s.table(names[1], pd.concat(errs, ignore_index=True), "Held-out error before and after "
            "each loop, with bootstrap intervals (target units)")
    if scores:
        sc = pd.concat(scores, ignore_index=True)
        s.table(names[2], sc[front + [c for c in sc.columns if c not in front]],
                "Every candidate effect scored in every iteration")
    drawn = sorted(loops, key=lambda lp: (not lp[2].found, loops.index(lp)))[:max_figures]
    for stem, what, result, table in drawn:
        _figures(s, stem, what, result, table)
    if len(loops) > max_figures:
        s.text(f"Figures of {max_figures} of {len(loops)} loops shown (those that found an "
               "effect first; [validation] max_figures); every loop is in the tables.", "note")


def _dem_sweep(ctx):
    """The DEM sweep for the DEM loop: the DEM section's table, else the shipped one."""
    t = ctx.results.get("dem_sweep_table")
    if isinstance(t, pd.DataFrame) and len(t):
        return t, "the DEM section's sweep"
    from reports.validation.dem_surrogate import default_sweep_path, read_dem_sweep
    p = default_sweep_path()
    if p.is_file():
        return read_dem_sweep(p), p.name
    return None, None


def _builtin(ctx) -> Section:
    s = Section("validation", TITLE)
    s.text("The loop compares a model with the measurements, tests the residual for "
           "structure, scores candidate physical effects by held-out error reduction and a "
           "nested test (Holm control across candidates), adds the effect that passes and "
           "repeats until none does.")
    loops = []
    logs = ctx.campaign.by_kind("drilloff")
    if logs:
        from reports.validation.loop import loop_drilloff
        from reports.validation.tables import campaign_step_table
        try:
            steps = campaign_step_table(logs)
            result = loop_drilloff(steps)
        except BitrockError as exc:
            s.gap(f"drill-off loop (ROP vs the bit-rock model): {exc}")
        else:
            loops.append(("loop_drilloff", "ROP vs the reduced-order bit-rock model", result,
                          steps))
            ctx.results["loop_drilloff"] = result
            try:
                sweep, where = _dem_sweep(ctx)
            except BitrockError as exc:
                sweep, where = None, None
                s.gap(f"drill-off loop against the DEM surrogate: {exc}")
            if sweep is not None:
                from reports.validation.loop import loop_dem
                try:
                    # the 2-D single cutter gives neither the bit's absolute depth of cut
                    # nor (with tools that have not settled in the cut) the size of the
                    # compliance benefit: both are fitted on the steps first, so the loop
                    # traces what is left instead of naming the DEM's level as an effect
                    dres = loop_dem(steps, sweep, calibrate=DEM_CALIBRATE)
                except BitrockError as exc:
                    s.gap(f"drill-off loop against the DEM surrogate ({where}): {exc}")
                else:
                    loops.append(("loop_dem", f"ROP vs the DEM surrogate ({where}; its level "
                                  "and compliance benefit fitted on the steps)", dres, steps))
                    ctx.results["loop_dem"] = dres
                    sur = getattr(dres.initial_model, "surrogate", None)
                    if sur is not None and sur.n_unsettled > 0.5 * max(sur.n_rows, 1):
                        s.text(f"DEM loop: {sur.n_unsettled} of {sur.n_rows} DEM runs of the "
                               "sweep had not settled within the cut (the tool's momentum "
                               "changed over the window), so the surrogate follows start-up "
                               "depths of cut, not steady cutting: read the DEM loop's "
                               "findings as the DEM's misfit, not as evidence about the "
                               "rig.", "warn")
    else:
        s.gap("drill-off loop: no drill-off log in the campaign")
    table = ctx.results.get("damper_table")
    if table is not None:
        from reports.validation.loop import loop_surface
        keys = [k for k in ("element", "rings") if k in table and table[k].notna().all()]
        groups = list(table.groupby(keys, sort=True)) if keys else [(("all",), table)]
        big = [(k, g) for k, g in groups if len(g) >= _MIN_SURFACE_ROWS]
        if not big:
            s.gap(f"damper loop: no element and stack size has {_MIN_SURFACE_ROWS} tests "
                  f"(largest: {max(len(g) for _, g in groups)})")
        for gkey, g in ctx.iterate(big, "validation loops"):
            gkey = gkey if isinstance(gkey, tuple) else (gkey,)
            label = "-".join(f"{v}{'r' if k == 'rings' else ''}" for k, v in zip(keys, gkey)) \
                if keys else "all"
            g = g.reset_index(drop=True)
            try:
                result = loop_surface(g, "stiffness_kN_mm")
            except BitrockError as exc:
                s.gap(f"damper loop on {label}: {exc}")
                continue
            loops.append((f"loop_damper_{label}", f"stiffness of {label} vs the 8-term "
                          "surface", result, g))
    else:
        s.gap("damper loop: no analysed actuator records")
    if not loops:
        ctx.results["loop_findings"] = ["Validation loop: no loop could run on this "
                                        "campaign's data (too few rows; see its section)."]
        s.status = "unavailable"
        s.reason = "no loop could run on this campaign's data (see the notes above)"
        return s
    found = [(lp[1], lp[2]) for lp in loops if lp[2].found]
    ctx.results["loop_findings"] = [
        f"Validation loop, {w}: {', '.join(r.found)} added; held-out RMSE "
        f"{_rmse(r)}" for w, r in found] or \
        [f"Validation loop: {len(loops)} loop(s) run, no effect passes."]
    s.text(f"{len(loops)} loop(s) run; {len(found)} found an effect"
           + (": " + "; ".join(f"{w}: {', '.join(r.found)} (held-out RMSE {_rmse(r)})"
                              for w, r in found) if found else "") + ".")
    _render_all(s, loops, ctx.config["validation"]["max_figures"])
    return s


def _rmse(result) -> str:
    """Held-out RMSE before -> after, in the target's unit (``0.0222 -> 0.00223 kN/mm``)."""
    k = result.report_factor
    return (f"{k * result.error_initial.rmse:.4g} -> {k * result.error_final.rmse:.4g} "
            f"{result.report_unit}")
