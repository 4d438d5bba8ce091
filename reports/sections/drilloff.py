"""Drill-off: ROP per WOB step with intervals, curves per compliance setting, MSE, vibration."""
from __future__ import annotations

import pandas as pd

from labdata.errors import BitrockError

from .content import Section

TITLE = "Drill-off tests"

_SHOWN = ["compliance", "run", "step", "wob_kN", "wob_kgf", "rop_m_per_h",
          "rop_ci_low_m_per_h", "rop_ci_high_m_per_h", "rpm", "rop_norm_m_per_h", "doc_mm",
          "torque_Nm", "mse_torque", "mse_MPa", "mse_ci_low_MPa", "mse_ci_high_MPa",
          "vib_freq_Hz", "vib_amplitude_mm", "source"]


def _options(cfg):
    c = cfg["drilloff"]
    return {"rated_rpm": c["rated_rpm"] or None, "bit_diameter_mm": c["bit_diameter_mm"] or None,
            "mu": c["mu"] or None, "torque_location": c["torque_location"] or None,
            "confidence": c["confidence"]}


def build(ctx) -> Section:
    from labdata.analysis import analyse_drilloff, drilloff_curves, founder_point
    from labdata.analysis import figures as dfig
    from labdata.analysis.vibration import vibration_window

    s = Section("drilloff", TITLE)
    logs = ctx.campaign.by_kind("drilloff")
    if not logs:
        s.gap("no drill-off log in the campaign")
        s.status = "unavailable"
        s.reason = "no drill-off log in the campaign"
        return s
    from labdata.analysis.drilloff import NoStepsError
    opts = _options(ctx.config)
    results, failed, field = [], [], []
    for log in ctx.iterate(logs, "drill-off logs"):
        try:
            results.append((log, analyse_drilloff(log, **opts)))
        except NoStepsError as exc:
            field.append((log, ctx.rel_text(exc)))
        except BitrockError as exc:
            failed.append({"file": ctx.rel(log.source), "reason": ctx.rel_text(exc)})
    if field:
        _intervals(ctx, s, field, opts)
    s.text(f"{len(results)} of {len(logs)} drill-off logs analysed: constant-WOB steps (PELT), "
           f"ROP by robust regression of depth on time with a "
           f"{ctx.config['drilloff']['confidence']:.0%} HAC interval, ROP normalised to the "
           "rated rpm, depth of cut, Teale's MSE and the dominant axial vibration.")
    if failed:
        s.text(f"{len(failed)} log(s) could not be analysed:", "warn")
        s.table("drilloff_failures", pd.DataFrame(failed), "Logs that could not be analysed")
    if not results:
        if field:
            s.text("No drill-off steps in the depth-indexed field log(s): interval table "
                   "instead (above); no step table, founder point or drill-off curve.", "note")
            return s
        s.gap("no drill-off log could be analysed (see the table above)")
        return s
    curves = drilloff_curves([r for _, r in results])
    curves["source"] = [ctx.rel(p) for p in curves["source"]]
    ctx.results["drilloff_curves"] = curves
    s.table("drilloff_steps", curves, "One row per WOB step of every log (all columns in the "
            "CSV)", html_columns=_SHOWN)

    founder_rows, founder = [], {}
    for comp, g in curves.groupby("compliance", sort=True):
        if g["wob_kN"].round(3).nunique() < 5:
            founder_rows.append({"compliance": comp, "n_steps": len(g),
                                 "note": "fewer than 5 distinct WOBs: no founder point"})
            continue
        try:
            fr = founder_point(g["wob_kN"], g["rop_norm_m_per_h"].fillna(g["rop_m_per_h"]))
        except BitrockError as exc:
            founder_rows.append({"compliance": comp, "n_steps": len(g), "note": str(exc)})
            continue
        founder[comp] = fr
        founder_rows.append({"compliance": comp, "n_steps": len(g),
                             "founder_kN": fr.founder_kN, "founder_ci_low_kN": fr.ci_kN[0],
                             "founder_ci_high_kN": fr.ci_kN[1],
                             "slope_below_m_per_h_per_kN": fr.slope_below,
                             "slope_above_m_per_h_per_kN": fr.slope_above,
                             "p_value": fr.p_value, "detected": fr.detected, "note": ""})
    s.table("founder_points", pd.DataFrame(founder_rows),
            "Founder point per setting (two-segment regression, Lerman 1980)")

    s.figure("drilloff_curves", dfig.drilloff_curve_figure(curves, founder=founder or None),
             "Normalised ROP vs WOB per compliance setting, with the ROP intervals "
             "(dashed: founder points)")
    if curves["mse_MPa"].notna().any():
        s.figure("drilloff_mse", dfig.mse_figure(curves), "Teale's MSE vs WOB per setting")
    else:
        s.gap("MSE: no bit diameter in the logs' metadata or the configuration")
    if "vib_amplitude_mm" in curves and curves["vib_amplitude_mm"].notna().any():
        s.table("vibration_window", vibration_window(curves),
                "Vibration amplitude peak and working window per setting")
        s.figure("drilloff_vibration", dfig.vibration_figure(curves),
                 "Dominant axial vibration amplitude vs WOB per setting")
    else:
        s.gap("vibration: no vibration channel in the drill-off logs")

    nfig = ctx.config["drilloff"]["max_log_figures"]
    for i, (log, res) in enumerate(results[:nfig]):
        stem = f"drilloff_log_{i:02d}"
        s.figure(stem + "_depth", dfig.depth_time_figure(log, res),
                 f"{ctx.rel(log.source)}: depth and WOB vs time with the fitted steps")
        if "vibration_mm" in log.data and log.data["vibration_mm"].notna().sum() >= 64:
            try:
                s.figure(stem + "_spectra", dfig.spectra_figure(log, res),
                         f"{ctx.rel(log.source)}: vibration spectra per step")
            except BitrockError as exc:
                s.text(f"{ctx.rel(log.source)}: no vibration spectra: {exc}", "note")
    if len(results) > nfig:
        s.text(f"Time series of the first {nfig} logs shown ([drilloff] max_log_figures).",
               "note")
    return s


def _intervals(ctx, s, field, opts):
    """Depth-indexed logs (MWD field logs): drilling parameters per depth interval."""
    from labdata.analysis.drilloff import DEFAULT_INTERVAL_M, analyse_depth_intervals
    tabs = []
    for log, why in field:
        s.text(f"{ctx.rel(log.source)}: no drill-off steps in a depth-indexed field log: "
               f"interval table instead ({why}).", "note")
        try:
            res = analyse_depth_intervals(log, interval_m=DEFAULT_INTERVAL_M,
                                          bit_diameter_mm=opts["bit_diameter_mm"],
                                          torque_location=opts["torque_location"],
                                          reason=why)
        except BitrockError as exc:
            s.text(f"{ctx.rel(log.source)}: no interval table either: {ctx.rel_text(exc)}",
                   "warn")
            continue
        tabs.append(res.intervals.assign(source=ctx.rel(log.source)))
    if not tabs:
        return
    tab = pd.concat(tabs, ignore_index=True)
    ctx.results["drilloff_intervals"] = tab
    s.table("drilloff_intervals", tab, f"Field logs per {DEFAULT_INTERVAL_M:g} m depth "
            "interval: mean WOB, rpm, torque of the valid rows, ROP as drilled length over "
            "time, Teale's MSE (with [drilloff] bit_diameter_mm) and the masked rows")
    if "mse_MPa" in tab and tab["mse_MPa"].isna().all():
        s.gap("MSE of the field logs: no bit diameter in the logs ([drilloff] "
              "bit_diameter_mm)")
