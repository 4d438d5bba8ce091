"""Damper: K and C per actuator test with intervals, hysteresis loops, response surfaces
against the thesis's published surfaces."""
from __future__ import annotations

import pandas as pd

from labdata.errors import BitrockError

from .content import Section

TITLE = "Damper elements (actuator tests)"

_SHOWN = ["record", "element", "rings", "preload_kn", "frequency_hz", "amplitude_mm",
          "cycles", "stiffness_kN_mm", "harmonic_stiffness_ci_low_kN_mm",
          "harmonic_stiffness_ci_high_kN_mm", "damping_Ns_mm", "harmonic_damping_ci_low_Ns_mm",
          "harmonic_damping_ci_high_Ns_mm", "loss_factor", "nonlinear", "source"]


def build(ctx) -> Section:
    from damper.analysis import analyze_records, results_table
    from damper.figures import hysteresis_figure, residual_figure, surface_figure
    from damper.surfaces import THESIS_C_SURFACE, THESIS_K_SURFACE, fit_surface

    s = Section("damper", TITLE)
    recs = ctx.campaign.by_kind("actuator")
    if not recs:
        s.status, s.reason = "unavailable", "no actuator record in the campaign"
        s.gap("no actuator record in the campaign")
        return s
    analyses, failures, pairs = [], [], []
    for rec in ctx.iterate(recs, "actuator records"):
        a, f = analyze_records([rec])
        analyses += a
        failures += f
        pairs += [(rec, x) for x in a]
    s.text(f"{len(analyses)} of {len(recs)} actuator records analysed: conditioning (skew, "
           "fixture mass, steady cycles), four estimators of stiffness K and damping C "
           "(slope, energy per cycle, harmonic complex stiffness, joint least squares) with "
           "95 % intervals, and diagnostics for nonlinearity. Headline K and C: harmonic.")
    if failures:
        s.text(f"{len(failures)} record(s) could not be analysed:", "warn")
        s.table("damper_failures", pd.DataFrame(
            [{"file": ctx.rel(p), "reason": ctx.rel_text(m)} for p, m in failures]),
            "Actuator records that could not be analysed")
    if not analyses:
        s.gap("no actuator record could be analysed (see the table above)")
        return s
    table = results_table(analyses)
    table["source"] = [ctx.rel(p) for p in table["source"]]
    ctx.results["damper_table"] = table
    s.table("damper_records", table, "One row per actuator test (every estimator and "
            "diagnostic in the CSV)", html_columns=_SHOWN)
    flagged = table.loc[table["nonlinear"].astype(bool), "record"].tolist() \
        if "nonlinear" in table else []
    s.text(f"Nonlinearity flagged in {len(flagged)} record(s)"
           + (f": {', '.join(map(str, flagged))}." if flagged else "."))
    _laws_and_control(ctx, s, pairs)
    if "yield_friction_flagged" in table:
        yf = table[table["yield_friction_flagged"].astype(bool)]
        if len(yf):
            s.text(f"Yield/friction force (a rectangular loop: the force switches at each "
                   f"velocity reversal) in {len(yf)} record(s): "
                   + ", ".join(f"{r['record']} {1e3 * r['yield_force_kN']:.3g} N "
                               f"[{1e3 * r['yield_force_ci_low_kN']:.3g}, "
                               f"{1e3 * r['yield_force_ci_high_kN']:.3g}]"
                               for _, r in yf.iterrows())
                   + "; their K and C are first-harmonic equivalents at the tested amplitude.")
    for qc, what in (("frequency_metadata_flagged", "drive frequency differs from the "
                      "metadata by more than 2 % (the measured one is used)"),
                     ("cycle_count_flagged", "fewer than 5 whole steady cycles (wide "
                      "intervals)"),
                     ("sampling_flagged", "fewer than 20 samples a drive cycle")):
        if qc in table and table[qc].astype(bool).any():
            names = table.loc[table[qc].astype(bool), "record"].astype(str).tolist()
            s.text(f"QC: {what}: {', '.join(names)}.", "warn")

    # the thesis surfaces at each test point (they were fitted over 0.5-2 mm, 4.5-19 Hz)
    x, y = table["amplitude_mm"].to_numpy(float), table["frequency_hz"].to_numpy(float)
    dom = THESIS_K_SURFACE.domain
    inside = (x >= dom["amplitude_mm"][0]) & (x <= dom["amplitude_mm"][1]) & \
        (y >= dom["frequency_hz"][0]) & (y <= dom["frequency_hz"][1])
    vs = pd.DataFrame({"record": table["record"], "element": table.get("element"),
                       "amplitude_mm": x, "frequency_hz": y,
                       "stiffness_kN_mm": table["stiffness_kN_mm"],
                       "thesis_stiffness_kN_mm": THESIS_K_SURFACE.evaluate(x, y),
                       "damping_Ns_mm": table["damping_Ns_mm"],
                       "thesis_damping_Ns_mm": THESIS_C_SURFACE.evaluate(x, y),
                       "in_thesis_domain": inside})
    vs["stiffness_minus_thesis_kN_mm"] = vs["stiffness_kN_mm"] - vs["thesis_stiffness_kN_mm"]
    vs["damping_minus_thesis_Ns_mm"] = vs["damping_Ns_mm"] - vs["thesis_damping_Ns_mm"]
    ctx.results["damper_vs_thesis"] = vs
    s.table("damper_vs_thesis", vs, "Measured K and C against the thesis's 8-term surfaces "
            "at each test's amplitude and frequency (the thesis surfaces hold over 0.5-2 mm "
            "and 4.5-19 Hz only)")
    for ref, key in ((THESIS_K_SURFACE, "K"), (THESIS_C_SURFACE, "C")):
        s.figure(f"damper_thesis_{key}", surface_figure(ref, data=table),
                 f"The thesis's {key} surface with the campaign's test points")

    # one surface per element and stack size: a stack of n rings is n times softer, so
    # pooling stack sizes would fit the ring count, not amplitude and frequency
    keys = [k for k in ("element", "rings") if k in table and table[k].notna().all()]
    groups = table.groupby(keys, sort=True) if keys else [(("all",), table)]
    fits, stats, coefs, short = [], [], [], []
    for gkey, g in groups:
        gkey = gkey if isinstance(gkey, tuple) else (gkey,)
        element = "-".join(f"{v}{'r' if k == 'rings' else ''}" for k, v in zip(keys, gkey)) \
            if keys else "all"
        for target, ref in (("K", THESIS_K_SURFACE), ("C", THESIS_C_SURFACE)):
            label = "8-term"
            try:
                if len(g) <= 8:
                    raise BitrockError(f"{len(g)} test(s), more than 8 needed")
                fit = fit_surface(g, target)
            except BitrockError as exc:
                short.append(f"{target} of {element}: {exc}")
                # with too few tests for eight terms, a plane in amplitude and frequency
                # still shows the trend (and says plainly that it is not the thesis form)
                try:
                    fit = fit_surface(g, target, formula="x + y")
                except BitrockError:
                    continue
                label = "plane (x + y)"
            fits.append((element, target, label, fit))
            stats.append({"element": element, "target": fit.target, "surface": label,
                          "n": len(fit.data), "r_squared": fit.r_squared,
                          "adj_r_squared": fit.adj_r_squared, "rmse": fit.rmse,
                          "loo_rmse": fit.loo_rmse,
                          "predicted_r_squared": fit.predicted_r_squared,
                          "over_fits": bool(fit.loo_rmse > 2 * fit.rmse)})
            tab = fit.compare(ref) if fit.poly8 else fit.coefficients.assign(reference=None)
            coefs.append(tab.assign(element=element, target=fit.target, surface=label))
    for msg in short:
        s.gap(f"8-term surface {msg}")
    if not fits:
        s.text("Too few tests per element for any surface fit.", "note")
        return _hysteresis(ctx, s, analyses, hysteresis_figure)
    s.table("damper_surfaces", pd.DataFrame(stats), "Response surfaces per element and stack "
            "size: goodness of fit and leave-one-out (PRESS) error; over_fits: the held-out "
            "error is more than twice the in-sample error")
    coef = pd.concat(coefs, ignore_index=True)
    front = ["element", "target", "surface"]
    s.table("damper_surface_coefficients", coef[front + [c for c in coef if c not in front]],
            "Fitted coefficients with 95 % intervals; for the 8-term fits the thesis's value "
            "(reference) and whether the interval holds it")
    nsurf = ctx.config["damper"]["max_surface_figures"]
    for element, target, label, fit in sorted(fits, key=lambda f: -len(f[3].data))[:nsurf]:
        stem = f"damper_surface_{element}_{target}"
        s.figure(stem, surface_figure(fit), f"{element}: fitted {label} {target} surface")
        s.figure(stem + "_residuals", residual_figure(fit),
                 f"{element}: {target} surface residuals (leave-one-out)")
    if len(fits) > nsurf:
        s.text(f"Surface figures of the {nsurf} fits with the most tests shown "
               "([damper] max_surface_figures); every fit is in the tables.", "note")
    return _hysteresis(ctx, s, analyses, hysteresis_figure)


def _laws_and_control(ctx, s, pairs):
    """Nonlinear force laws of the flagged records, and K, C, yield force vs the coil."""
    from .damper_laws import control_figure, control_table, fit_laws
    cfg = ctx.config["damper"]
    law, limit = cfg["force_law"], cfg["max_force_law_fits"]
    n_flag = sum(1 for _, a in pairs if a.nonlinear)
    if not law or not limit:
        s.text("Nonlinear force laws not fitted ([damper] force_law = \"\" or "
               "max_force_law_fits = 0).", "note")
    elif not n_flag:
        s.text("No record is flagged nonlinear: no nonlinear force law fitted (the "
               "equivalent-linear K and C describe the loops).", "note")
    else:
        fitted, laws, failed = fit_laws(pairs, law, limit, ctx.iterate)
        ctx.results["damper_laws"] = laws
        s.text(f"Force law ({law}: linear, Bingham, Dahl, Bouc-Wen by least squares on the "
               f"steady cycles, 95 % cluster-robust intervals) fitted to {len(fitted)} of the "
               f"{n_flag} records flagged nonlinear"
               + (f" (the first {limit}: [damper] max_force_law_fits)" if n_flag > limit
                  else "") + "; NRMSE in % of the peak dynamic force.")
        for name, msg in failed:
            s.text(f"{name}: no force law fitted: {ctx.rel_text(msg)}", "warn")
        if len(laws):
            s.table("damper_force_laws", laws, "Force laws per record (chosen: the simplest "
                    "within the best's margin); parameter units in the column names")
    ctrl = control_table(pairs)
    if ctrl[["current_a", "coil_voltage_v"]].notna().any().any():
        ctx.results["damper_control"] = ctrl
        s.table("damper_vs_coil", ctrl, "Yield/friction force and equivalent-linear K' and "
                "C_eq with 95 % intervals against the coil current or voltage")
        s.figure("damper_vs_coil", control_figure(ctrl), "Yield/friction force, K' and C_eq "
                 "(95 % intervals) against the coil current (left) or voltage")
    else:
        s.text("No record states a coil current or voltage (current_a, coil_voltage_v): "
               "no force-vs-current view.", "note")
    ctx.results["damper_pairs"] = pairs


def _hysteresis(ctx, s, analyses, hysteresis_figure):
    from .damper_laws import law_hysteresis_figure
    nfig = ctx.config["damper"]["max_hysteresis_figures"]
    pairs = ctx.results.get("damper_pairs") or []
    fitted = [(r, a) for r, a in pairs if a.model_fit is not None]
    if fitted:
        # spread the figures over the folders (one lab each) and the fitted records
        by_folder = {}
        for r, a in fitted:
            by_folder.setdefault(str(r.source).rsplit("/", 1)[0], []).append((r, a))
        chosen, lists = [], list(by_folder.values())
        while len(chosen) < min(nfig, len(fitted)):
            for lst in lists:
                if lst and len(chosen) < nfig:
                    chosen.append(lst.pop(0))
        for i, (r, a) in enumerate(chosen):
            s.figure(f"damper_hysteresis_{i:02d}", law_hysteresis_figure(r, a),
                     f"{a.name}: measured loops, the fitted {a.model_fit.chosen} law and the "
                     "equivalent-linear ellipse")
        if len(fitted) > nfig:
            s.text(f"Loops of {nfig} of the {len(fitted)} fitted records shown "
                   "([damper] max_hysteresis_figures).", "note")
        return s
    for i, a in enumerate(analyses[:nfig]):
        s.figure(f"damper_hysteresis_{i:02d}", hysteresis_figure(a),
                 f"{a.name}: force-displacement loops with the harmonic fit")
    if len(analyses) > nfig:
        s.text(f"Hysteresis loops of the first {nfig} records shown "
               "([damper] max_hysteresis_figures).", "note")
    return s
