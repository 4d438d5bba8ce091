"""``bitrock drilloff`` and ``bitrock sieve``: the drill-off and cuttings analyses.

`drilloff_report` and `sieve_report` are the functions behind the commands,
usable from Python; the handlers only parse arguments and print.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from . import jsonio
from .errors import BitrockError, InputError

__all__ = ["register", "drilloff_report", "sieve_report", "collect_records"]

DRILLOFF_EPILOG = """\
One row per constant-WOB step of every drill-off log (files, or folders walked
recursively; other record kinds in a folder are ignored).

Columns / JSON fields of each step (units in the names):
  run, compliance, step, source
  t_start_s, t_end_s        the detected step [s]
  fit_start_s, fit_end_s    the window used for the fits (transients trimmed) [s]
  n_samples                 samples in the ROP regression
  wob_kN, wob_kgf, wob_sd_kN  mean WOB (outliers > 6 sigma cut) and its robust sigma
  rop_m_per_h, rop_se_m_per_h, rop_ci_low_m_per_h, rop_ci_high_m_per_h
                            ROP (Huber RLM weights, WLS with Newey-West HAC interval)
  rated_rpm, rpm, rpm_sd    rated and measured rotary speed [rpm]
  rop_norm_m_per_h (+ _ci_low/_ci_high)  ROP x rated_rpm / rpm
  doc_mm                    depth of cut per revolution [mm]
  torque_Nm, torque_used_Nm measured mean torque, torque used in the MSE [N m]
  mse_torque                which torque: bit | surface-off-bottom | surface |
                            pessier-fear mu=... | none
  mse_MPa (+ mse_ci_low_MPa/mse_ci_high_MPa)  Teale's MSE [MPa]
  vib_freq_Hz, vib_amplitude_mm  dominant axial vibration (Welch; the frequency is
                            null when the spectrum has no line 10x above its median)
  rop_logged_m_per_h        mean of the logger's own ROP channel, if any (a cross-check)
  bit_diameter_mm
Logs without WOB steps (a depth-indexed MWD field log with no time column, or a
time log whose load never holds) get one row per depth interval (--interval-m,
default 10 m) instead, and the output says why:
  interval, depth_top_m, depth_base_m, n_rows
  wob_kN, rpm, torque_Nm    means of the valid rows (each row one depth step)
  rop_m_per_h               drilled length / drilling time (harmonic mean of rows)
  flow_gpm, spp_psi         means
  mse_MPa, n_mse            mean of the rows' Teale MSE (needs --bit-diameter-mm
                            when the log has no bit_diameter_mm); mse_torque says
                            which torque (default surface for a rig log)
  n_<q>, n_masked_<q>       valid rows, rows the loader masked (negative/sentinel)
JSON: {"steps": [...], "founder": {compliance: {founder_kN, ci_kN, slope_below,
slope_above, p_value, detected}}, "vibration_window": [{compliance, n_steps,
peak_wob_kN, peak_amplitude_mm, mean_freq_Hz, window_low_kN, window_high_kN}],
"intervals": [{source, reason, note, interval_m, bit_diameter_mm, torque_location,
rows: [...]}], "failures": [{path, message}]}.
"""

SIEVE_EPILOG = """\
One row per sieve result (files, or folders walked recursively).

Columns / JSON fields (units in the names):
  sample, run, compliance, wob_kN, source
  dry_mass_g, sieved_mass_g, mass_loss_pct   mass balance (loss in % of the dry mass)
  layout                                     retained (masses) | passing (a lab's % passing)
  interpolation                              how the D-values were read off the curve:
      log (percent passing vs log10 size; default for retained-mass cuttings samples) or
      linear (vs size, as soil-lab sheets do; default for percent-passing sheets);
      --interpolation sets it for all
  d10_um, d30_um, d50_um, d60_um, d90_um     interpolated sizes [um]; d10_mm, d30_mm, d60_mm
  cu, cc                                     D60/D10 and D30^2/(D10 D60)
  lab_d10_mm, lab_d30_mm, lab_d60_mm, lab_cu, lab_cc  the lab's own values from the sheet
  best_model                                 lowest AIC of rosin-rammler, ggs, lognormal
  rr_x0_um, rr_n, ggs_k_um, ggs_m, ln_d50_um, ln_sigma  fitted parameters, each with
      _ci_low / _ci_high (e.g. rr_x0_ci_low_um)
  rr_r2, rr_rmse_pct, rr_aic (same for ggs_, ln_)  goodness of fit
  warnings                                   mass-balance notes
JSON: {"samples": [...], "passing": {sample: [{aperture_um, size_um, retained_g,
retained_pct, passing_pct}]}, "d50_trend": [{compliance, n, slope_um_per_kN,
slope_ci_low_um_per_kN, slope_ci_high_um_per_kN, p_value, r2}] (OLS of D50 on WOB),
"lab_comparison": [{sample, quantity, computed, lab, lab_cell, decimals, abs_diff, agree,
rule, interpolation}], "failures": [{path, message}]}.
A workbook (.xlsx, .xlsm, .ods) gives every sample it holds (several sheets, or several
sample columns/rows in one sheet); what each sheet was read as is in the record's
provenance (bitrock inspect).
"""


def collect_records(paths, kind):
    """Records of ``kind`` from files and folders, and the failures of folder files.

    A file named explicitly that cannot be read raises; in a folder the failures
    are collected and returned.
    """
    from .campaign import load_campaign
    from .io import load
    records, failures = [], []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            camp = load_campaign(path)
            records += camp.by_kind(kind)
            failures += [(str(a), str(b)) for a, b in camp.failures if _may_be(a, kind)]
        else:
            if not path.exists():
                raise FileNotFoundError(2, "No such file or directory", str(path))
            rec = load(path)
            if rec.kind != kind:
                raise InputError(f"{path}: is a {rec.kind} record, not a {kind} record")
            records.append(rec)
    return records, failures


def _may_be(path, kind):
    """True unless the failed file is recognisably of another record kind."""
    from .io import detect_kind
    try:
        return detect_kind(path) == kind
    except (BitrockError, OSError, ValueError):
        return True


def drilloff_report(paths, *, rated_rpm=None, bit_diameter_mm=None, mu=None,
                    torque_location=None, confidence=0.95, interval_m=None):
    """Analyse every drill-off log in ``paths``.

    A log with WOB steps gets the step analysis; a log without them (a depth-indexed
    field log, or a time log whose load never holds) gets the depth-interval table of
    `labdata.analysis.drilloff.analyse_depth_intervals` (``interval_m`` [m], default
    `DEFAULT_INTERVAL_M`), with the reason.

    Returns ``(steps, founder, failures, vibration_window, intervals)``: the step table
    of all stepped logs, founder points per setting (with at least 5 distinct WOBs), the
    ``(path, message)`` of logs that failed,
    `labdata.analysis.vibration.vibration_window`, and the list of
    `labdata.analysis.drilloff.IntervalResult` of the logs without steps.
    """
    from .analysis.drilloff import (DEFAULT_INTERVAL_M, STEP_TABLE_COLUMNS, NoStepsError,
                                    analyse_depth_intervals, analyse_drilloff,
                                    drilloff_curves, founder_point)
    records, failures = collect_records(paths, "drilloff")
    explicit = {str(Path(p)) for p in paths if not Path(p).is_dir()}
    results, intervals = [], []
    for rec in records:
        try:
            reason = None
            if "time_s" not in rec.data:
                reason = (f"depth-indexed log ({rec.provenance.get('las_index', 'depth')}) "
                          "with no time column: WOB steps and ROP fits need a clock")
            else:
                try:
                    results.append(analyse_drilloff(
                        rec, rated_rpm=rated_rpm, bit_diameter_mm=bit_diameter_mm, mu=mu,
                        torque_location=torque_location, confidence=confidence))
                except NoStepsError as exc:
                    if "depth_mm" not in rec.data:
                        raise
                    reason = f"no constant-WOB steps ({exc})"
            if reason is not None:
                intervals.append(analyse_depth_intervals(
                    rec, interval_m=DEFAULT_INTERVAL_M if interval_m is None else interval_m,
                    bit_diameter_mm=bit_diameter_mm, torque_location=torque_location,
                    reason=reason))
        except BitrockError as exc:
            if str(Path(rec.source)) in explicit:
                raise
            failures.append((rec.source, str(exc)))
    if not results and not intervals:
        if failures:
            raise InputError("no drill-off log could be analysed: " + "; ".join(
                f"{a}: {b}" for a, b in failures[:3]))
        raise InputError(f"no drill-off log found in {', '.join(map(str, paths))}")
    if not results:
        return pd.DataFrame(columns=list(STEP_TABLE_COLUMNS)), {}, failures, None, intervals
    curves = drilloff_curves(results)
    founder = {}
    for comp, g in curves.groupby("compliance"):
        if g["wob_kN"].round(3).nunique() >= 5:
            try:
                fr = founder_point(g["wob_kN"], g["rop_norm_m_per_h"].fillna(g["rop_m_per_h"]))
            except InputError:
                continue
            founder[comp] = {"founder_kN": fr.founder_kN, "ci_kN": list(fr.ci_kN),
                             "slope_below": fr.slope_below, "slope_above": fr.slope_above,
                             "p_value": fr.p_value, "detected": fr.detected}
    from .analysis.vibration import vibration_window
    window = vibration_window(curves) if "vib_amplitude_mm" in curves else None
    return curves, founder, failures, window, intervals


def sieve_report(paths, confidence=0.95, interpolation="auto", layout="auto"):
    """Analyse every sieve result in ``paths``; return ``(table, psds, failures, d50_trend)``.

    Every sample of a workbook is analysed (`labdata.io.excel.sieve_records`);
    ``interpolation`` and ``layout`` as in `labdata.analysis.cuttings.sieve_table` and
    `labdata.io.excel.read_sieve_workbook`.
    """
    from .analysis.cuttings import percent_passing, sieve_table
    from .io.excel import sieve_records
    records, failures = sieve_records(paths, collect_records, layout=layout)
    explicit = {str(Path(p)) for p in paths if not Path(p).is_dir()}
    psds = []
    for rec in records:
        try:
            psds.append(percent_passing(rec))
        except BitrockError as exc:
            if str(Path(rec.source)) in explicit:
                raise
            failures.append((rec.source, str(exc)))
    if not psds:
        raise InputError(f"no sieve result could be analysed in {', '.join(map(str, paths))}"
                         + ("".join(f"; {a}: {b}" for a, b in failures[:3])))
    from .analysis.cuttings import d50_trend
    table = sieve_table(psds, confidence, interpolation=interpolation)
    return table, psds, failures, d50_trend(table, confidence=confidence)


def _print_table(df, cols):
    with pd.option_context("display.width", 200, "display.max_columns", 50):
        print(df[[c for c in cols if c in df.columns]].to_string(
            index=False, float_format=lambda v: f"{v:.4g}"))


def _interval_note(res) -> str:
    m = res.meta
    mse = (f"MSE = mean of the rows' Teale MSE ({m['torque_location']} torque, bit "
           f"{m['bit_diameter_mm']:g} mm)" if m["bit_diameter_mm"] else
           "no bit diameter in the log: MSE not computed (give --bit-diameter-mm)")
    return (f"{res.source}: {res.reason}; analysed by {m['interval_m']:g} m depth interval "
            f"instead of WOB steps. WOB, rpm, torque: means of the valid rows; ROP: drilled "
            f"length / time (harmonic mean); {mse}; n_masked_*: rows the loader masked "
            f"(negative or sentinel values), never averaged in.")


def _drilloff(args) -> int:
    steps, founder, failures, window, intervals = drilloff_report(
        args.paths, rated_rpm=args.rated_rpm, bit_diameter_mm=args.bit_diameter_mm, mu=args.mu,
        torque_location=args.torque_location, confidence=args.confidence,
        interval_m=args.interval_m)
    if args.json:
        print(jsonio.dumps({
            "steps": steps, "founder": founder, "vibration_window": window,
            "intervals": [{"source": r.source, "reason": r.reason, "note": _interval_note(r),
                           **r.meta, "rows": r.intervals} for r in intervals],
            "failures": [{"path": a, "message": b} for a, b in failures]}))
        return 0
    if len(steps):
        _print_table(steps, ["run", "compliance", "step", "wob_kN", "wob_kgf", "rop_m_per_h",
                             "rop_ci_low_m_per_h", "rop_ci_high_m_per_h", "rpm",
                             "rop_norm_m_per_h", "doc_mm", "torque_used_Nm", "mse_MPa",
                             "mse_torque", "vib_freq_Hz", "vib_amplitude_mm"])
    for res in intervals:
        print(_interval_note(res))
        _print_table(res.intervals, ["interval", "depth_top_m", "depth_base_m", "n_rows",
                                     "wob_kN", "n_masked_wob", "rpm", "torque_Nm",
                                     "n_masked_torque", "rop_m_per_h", "mse_MPa", "n_mse"])
    for comp, fr in founder.items():
        state = "detected" if fr["detected"] else "not detected"
        print(f"founder point ({comp}): {fr['founder_kN']:.4g} kN "
              f"[{fr['ci_kN'][0]:.4g}, {fr['ci_kN'][1]:.4g}], {state} (p = {fr['p_value']:.3g})")
    for a, b in failures:
        print(f"failed: {a}: {b}")
    return 0


def _sieve(args) -> int:
    from .analysis.cuttings import lab_comparison, sieve_summary_lines
    table, psds, failures, trend = sieve_report(args.paths, confidence=args.confidence,
                                                interpolation=args.interpolation,
                                                layout=args.layout)
    lab = lab_comparison(table, psds)
    if args.json:
        passing = {p.name: p.table for p in psds}
        print(jsonio.dumps({"samples": table, "passing": passing, "d50_trend": trend,
                            "lab_comparison": lab,
                            "failures": [{"path": a, "message": b} for a, b in failures]}))
        return 0
    _print_table(table, ["sample", "compliance", "wob_kN", "dry_mass_g", "mass_loss_pct",
                         "d10_um", "d30_um", "d50_um", "d60_um", "d90_um", "cu", "cc",
                         "best_model", "rr_x0_um", "rr_n", "rr_r2"])
    for line in sieve_summary_lines(table, lab):
        print(line)
    for a, b in failures:
        print(f"failed: {a}: {b}")
    return 0


def _confidence(text):
    v = float(text)
    if not 0 < v < 1:
        raise argparse.ArgumentTypeError(f"expected 0 < confidence < 1, got {text}")
    return v


def _positive_m(text):
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive depth interval [m], got {text}")
    return v


def register(subparsers) -> None:
    """Add the ``drilloff`` and ``sieve`` sub-commands."""
    p = subparsers.add_parser(
        "drilloff", help="per-step ROP, normalised ROP, DOC, torque and MSE of drill-off logs",
        description="Split drill-off logs into constant-WOB steps and analyse each step.",
        epilog=DRILLOFF_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="+", metavar="FILE_OR_FOLDER")
    p.add_argument("--json", action="store_true", help="JSON output (fields below)")
    p.add_argument("--rated-rpm", type=float, default=None,
                   help="rated rotary speed [rpm] (default: the log's rated_rpm)")
    p.add_argument("--bit-diameter-mm", type=float, default=None,
                   help="bit diameter [mm] (default: the log's bit_diameter_mm)")
    p.add_argument("--mu", type=float, default=None,
                   help="Pessier-Fear friction coefficient when there is no torque (default 0.3)")
    p.add_argument("--torque-location", choices=("bit", "surface"), default=None,
                   help="where the torque was measured (default: the log's torque_location, "
                        "else bit)")
    p.add_argument("--confidence", type=_confidence, default=0.95, help="interval level")
    p.add_argument("--interval-m", type=_positive_m, default=None,
                   help="depth interval [m] for logs without WOB steps (default 10)")
    p.set_defaults(func=_drilloff)

    s = subparsers.add_parser(
        "sieve", help="percent passing, D-values, Cu/Cc and distribution fits of sieve results",
        description="ASTM D6913 gradation of cuttings samples with Rosin-Rammler, "
                    "Gates-Gaudin-Schuhmann and log-normal fits.",
        epilog=SIEVE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("paths", nargs="+", metavar="FILE_OR_FOLDER")
    s.add_argument("--json", action="store_true", help="JSON output (fields below)")
    s.add_argument("--confidence", type=_confidence, default=0.95, help="interval level")
    s.add_argument("--interpolation", choices=("auto", "linear", "log"), default="auto",
                   help="D-values from percent passing interpolated against size (linear) or "
                        "log10 size (log); auto: linear for percent-passing sheets, log for "
                        "retained-mass samples (default)")
    s.add_argument("--layout", choices=("auto", "passing", "retained"), default="auto",
                   help="what workbook sample columns without a unit hold (default: read "
                        "from the header cells)")
    s.set_defaults(func=_sieve)


