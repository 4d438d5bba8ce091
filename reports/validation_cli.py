"""``bitrock loop``: model vs measured, trace the residual to a missing effect, add it, repeat.

`loop_report` is the function behind the command, usable from Python; the
handler only parses arguments and prints.
"""
from __future__ import annotations

import argparse
import re
from pathlib import Path

import pandas as pd

from labdata import jsonio
from labdata.errors import FormatError, InputError

__all__ = ["register", "loop_report", "read_table_or_campaign"]

EPILOG = """\
INPUT is a CSV table (one row per measured item: drill-off steps, damper records,
anything) or a campaign folder (its drill-off logs are loaded with
labdata.campaign.load_campaign and analysed step by step with labdata.analysis).

--model: 'rom' (the bit-rock reduced-order model; target rop_m_per_h), 'dem'
(every step predicted by a surrogate fitted on a DEM sweep, --dem-sweep, default
the shipped dem/data/lab_sweep.csv; no constant fitted on INPUT unless
--dem-calibrate names the DEM-to-bit level or benefit), 'poly8' (the
thesis 8-term surface in x = amplitude_mm, y = frequency_hz) or a statsmodels
formula right-hand side such as 'x + y + I(x**2)'. Default: rom for a campaign or
a drill-off table (a WOB and a ROP column in any units), else poly8.

Units: every column with a unit suffix is converted through labdata.units before
any model sees it (wob_lbf -> wob_kN, rop_ft_per_h -> rop_m_per_h, bit_diameter_in
-> bit_diameter_mm, cutter_diameter_in -> cutter_diameter_mm); --target may name
the column as read (rop_ft_per_h). Every reported error is in the target's own
unit as read (error_unit in the JSON). A drill-off table without compliance,
ucs_mpa, bit_diameter_mm or rated_rpm is run with stated assumptions (a rigid
string, placeholders that only rescale the fitted constant, the measured rpm).

Field logs: a LAS file or a CSV with a depth column (depth_m, depth_ft) and no
run/step columns is a depth-indexed log (reports.validation.fieldlog): sentinels
and impossible negatives are masked and counted, the log is cut into intervals
(--interval-m, default 5) and the held-out folds leave out whole depth blocks
(--block-m, default 50) so neighbouring intervals do not leak; the ROM is fitted
on the log itself and a candidate must also lower the held-out RMSE in m/h.
JSON settings.field_log: masked counts per curve, intervals, blocks, outliers.

Candidates: the physical library, every numeric column (generic term) and every
categorical column or metadata key (group effect, one offset per level, held out
by whole runs), each labelled physical / design / calendar (drift or a change of
set-up) / identifier; candidates collinear within the data are named together.

--tool-law kc (rom): the tool factor is driven by the tool's measured K and C
(columns tool_stiffness_N_m, tool_damping_N_s_m of INPUT and --calibration, or
the stiffness_N_m / damping_N_s_m per compliance setting of --dem-sweep).

JSON fields: target, conclusion, found (effects added, in order), named (each
iteration's 'A or B ...'), n_rows, elapsed_s, model (the final model's laws or
formula), settings (alpha, min_gain, correction, n_folds, confidence, target_gain,
field_log), error_unit (the target's own unit as read), units (target as read,
unit, factor, conversions), messages (library warnings and assumptions in the
loop's words), error_initial / error_final (held-out rmse, mae, max with *_ci
bootstrap intervals, in error_unit), iterations: each with
iteration, effect (null = nothing passed), named ('A' or 'A or B' when the data
cannot tell B from A), alternatives, confounded (collinear candidates), confounding
(the sentence: what the design cannot separate and which experiment would), role, kind, mechanism, change, p_value,
p_adjusted (Holm or BH), cv_gain (relative held-out RMSE reduction on the working
scale), size (parameter, estimate, ci_low, ci_high), error_before, error_after,
candidates (every candidate's kind, role, confounded_with, q, f_stat, p_value,
p_adjusted, cv_rmse_work, cv_gain, cv_gain_low (bootstrap lower bound), cv_rmse
(held-out RMSE in the model's target units), applicable, reason, passed);
final_sizes: each added effect's parameters refitted together in the final model
(effect, parameter, estimate, ci_low, ci_high).
"""


def read_table_or_campaign(path, windows="detect") -> tuple[pd.DataFrame, str]:
    """A table from a CSV file, or the step table of a campaign folder.

    Returns
    -------
    (pandas.DataFrame, str)
        The table and ``"campaign"`` or ``"table"``.

    Raises
    ------
    FileNotFoundError
        The path does not exist.
    FormatError
        A CSV that pandas cannot parse, or an empty one.
    InputError
        A campaign folder without drill-off logs.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{path}: no such file or folder")
    if p.is_dir():
        from labdata.campaign import load_campaign

        from .validation.tables import campaign_step_table
        camp = load_campaign(p)
        logs = camp.by_kind("drilloff")
        if not logs:
            extra = f"; failures: {camp.failures[:3]}" if camp.failures else ""
            raise InputError(f"{path}: the campaign folder has no drill-off log{extra}")
        return campaign_step_table(logs, windows=windows), "campaign"
    try:
        table = pd.read_csv(p, comment="#")
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise FormatError(p, f"not a readable CSV table: {str(exc).splitlines()[0]}") from None
    if table.empty:
        raise FormatError(p, "the table has no rows")
    return table, "table"


def loop_report(path, target=None, model=None, candidates=None, calibration=None,
                alpha=0.05, min_gain=0.10, groups=None, seed=0, dem_sweep=None, tool_law=None,
                dem_law="power", dem_calibrate=(), interval_m=5.0, block_m=50.0):
    """Run the loop on a file or folder and return ``(LoopResult, table)``.

    A LAS file or a depth-indexed CSV runs `reports.validation.fieldlog.loop_field_log`
    (``interval_m``, ``block_m``: its intervals and held-out depth blocks). ``dem_sweep``:
    a DEM sweep CSV (``--model dem``; for ``--tool-law kc`` its
    tool columns give K and C per compliance setting); ``dem_law``: the
    surrogate's depth-of-cut law (power, detournay or auto); ``dem_calibrate``: the
    DEM-to-bit constants (``dem_scale``, ``tool_benefit``) fitted on INPUT before any
    effect is traced (`reports.validation.loop.loop_dem`).
    """
    from .validation.loop import captured_warnings
    messages = []
    with captured_warnings(messages, "input"):
        if _is_field_log(path):
            res, table = _field_report(path, target, model, candidates, calibration, alpha,
                                       min_gain, seed, interval_m, block_m)
        else:
            res, table = _loop_report(path, target, model, candidates, calibration, alpha,
                                      min_gain, groups, seed, dem_sweep, tool_law, dem_law,
                                      dem_calibrate, messages)
    for m in messages:
        if m not in res.messages:
            res.messages.append(m)
    return res, table


def _is_field_log(path):
    p = Path(path)
    if p.is_file() and p.suffix.lower() == ".las":
        return True
    if not p.is_file() or p.suffix.lower() != ".csv":
        return False
    from .validation.fieldlog import is_depth_log
    try:
        head = pd.read_csv(p, comment="#", nrows=2)
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError):
        return False
    return is_depth_log(head)


def _field_report(path, target, model, candidates, calibration, alpha, min_gain, seed,
                  interval_m, block_m):
    """The loop on a depth-indexed field log (LAS or CSV)."""
    from .validation.fieldlog import loop_field_log, read_depth_log
    if model not in (None, "rom"):
        raise InputError(f"--model {model!r}: a depth-indexed field log runs with the rom "
                         "model only")
    if calibration:
        raise InputError("--calibration: a field log's ROM is fitted on the log itself")
    if target not in (None, "rop_m_per_h"):
        raise InputError(f"--target {target!r}: a field log explains rop_m_per_h")
    log, prov = read_depth_log(path)
    res, table, rep = loop_field_log(log, interval_m, block_m, prov.get("null"),
                                     candidates=candidates, where=str(path), alpha=alpha,
                                     min_gain=min_gain, seed=seed)
    rep["source"], rep["sha256"] = prov["source"], prov["sha256"]
    rep["mnemonics"] = prov.get("mnemonics", {})
    res.settings["field_log"] = rep
    rop_col = next((m for c, m in rep["mnemonics"].items() if c.startswith("rop")),
                   "rop_m_per_h")
    res.units = {"target": rop_col, "unit": "m_per_h", "factor": 1.0,
                 "model_target": "rop_m_per_h",
                 "conversions": [c for c in prov["conversions"]
                                 if c["column"] != c["original"] or c["note"]]}
    return res, table


def _loop_target(target, report, table, model):
    """(loop column, column as read, unit as read, factor as-read/loop) of the target."""
    from .validation.tables import unit_factor
    if target is None:
        if model in ("rom", "dem"):
            target = "rop_m_per_h"
        else:
            raise InputError("--target is required with a formula or poly8 model "
                             "(e.g. --target stiffness_kN_mm)")
    col = next((r["column"] for r in report if r["original"] == target), target)
    if col not in table.columns:
        return col, target, None, 1.0
    original, unit, f = unit_factor(report, col)
    if f is None:
        raise InputError(f"--target {target!r}: a unit with an offset ({unit}) cannot carry "
                         "an error; give the column in an absolute unit")
    return col, original, unit, 1.0 / f


def _loop_report(path, target, model, candidates, calibration, alpha, min_gain, groups, seed,
                 dem_sweep, tool_law, dem_law, dem_calibrate, messages):
    from .validation.loop import loop_dem, loop_drilloff, loop_surface
    from .validation.tables import complete_rom_columns, is_drilloff_table, normalise_units
    table, kind = read_table_or_campaign(path)
    table, report = normalise_units(table, str(path))
    if model is None:
        model = "rom" if kind == "campaign" or is_drilloff_table(table) else "poly8"
    target, target_read, unit_read, factor = _loop_target(target, report, table, model)
    if model == "rom" and not calibration and kind == "table":
        table, notes = complete_rom_columns(table)
        messages.extend(notes)
    if groups is not None:
        groups = next((r["column"] for r in report if r["original"] == groups), groups)
    kw = {"alpha": alpha, "min_gain": min_gain, "seed": seed}
    if groups is not None:
        if groups not in table.columns:
            raise InputError(f"--groups: column {groups!r} not in the table")
        kw["groups"] = groups
    if model == "dem":
        from .validation.dem_surrogate import default_sweep_path
        if calibration:
            raise InputError("--calibration applies to the rom model only (the dem model takes "
                             "no constant from measured data)")
        sweep = dem_sweep or default_sweep_path()
        if not Path(sweep).is_file():
            raise FileNotFoundError(f"{sweep}: no DEM sweep table (give --dem-sweep PATH, rows "
                                    "of 'bitrock dem sweep')")
        res = loop_dem(table, sweep, candidates=candidates, target=target,
                       law=dem_law, calibrate=tuple(dem_calibrate or ()), **kw)
    elif model == "rom":
        cal = (normalise_units(read_table_or_campaign(calibration)[0], str(calibration))[0]
               if calibration else None)
        kc = None
        if tool_law == "kc" and dem_sweep:
            from .validation.dem_surrogate import read_dem_sweep, tool_kc_from_sweep
            kc = tool_kc_from_sweep(read_dem_sweep(dem_sweep))
            if not kc:
                raise InputError(f"--tool-law kc: {dem_sweep} has no stiffness_N_m / "
                                 "damping_N_s_m columns")
        res = loop_drilloff(table, calibration=cal, candidates=candidates,
                            target=target, tool_kc=kc, tool_law=tool_law,
                            **kw)
    else:
        if calibration:
            raise InputError("--calibration applies to the rom model only")
        if model != "poly8" and not re.search(r"[A-Za-z_]", model):
            raise InputError(f"--model {model!r}: expected rom, dem, poly8 or a formula")
        res = loop_surface(table, target, rhs=model, candidates=candidates, **kw)
    res.units = {"target": target_read, "unit": unit_read or _unit_label(target),
                 "factor": factor, "model_target": target,
                 "conversions": [r for r in report if r["column"] != r["original"]
                                 or r["note"]]}
    return res, table


def _unit_label(column):
    from labdata.units import split_name
    return split_name(str(column))[1] or f"{column} units"


def _handler(args) -> int:
    res, table = loop_report(args.input, args.target, args.model, args.candidates,
                             args.calibration, args.alpha, args.min_gain, args.groups,
                             args.seed, args.dem_sweep, args.tool_law, args.dem_law,
                             args.dem_calibrate, args.interval_m, args.block_m)
    if args.figures:
        from .validation.figures import (plot_error_bars, plot_measured_vs_predicted,
                                         plot_residuals_before_after)
        out = Path(args.figures)
        out.mkdir(parents=True, exist_ok=True)
        plot_residuals_before_after(res, table).savefig(out / "loop_residuals.png", dpi=120)
        plot_error_bars(res).savefig(out / "loop_errors.png", dpi=120)
        plot_measured_vs_predicted(res).savefig(out / "loop_measured_predicted.png", dpi=120)
    if args.json:
        print(jsonio.dumps(res.to_dict()))
    else:
        print(res.summary())
    return 0


def register(subparsers):
    """Add ``bitrock loop``."""
    p = subparsers.add_parser(
        "loop", help="validation loop: residual -> missing effect -> model -> error before/after",
        description="Model vs measured: find the residual, trace it to a missing effect, add "
                    "it, repeat; error before and after on held-out folds.", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="CAMPAIGN_OR_TABLE", help="campaign folder or CSV table")
    p.add_argument("--target", help="column to explain (default rop_m_per_h for rom)")
    p.add_argument("--model", help="rom, dem, poly8 or a formula right-hand side")
    p.add_argument("--dem-sweep", metavar="CSV",
                   help="DEM sweep table for --model dem (default dem/data/lab_sweep.csv) or "
                        "the K and C of --tool-law kc")
    p.add_argument("--dem-law", choices=("power", "detournay", "auto"), default="power",
                   help="DEM surrogate law: ln d linear in ln W (power), d linear in W above "
                        "a threshold (detournay), or the better-fitting one (auto)")
    p.add_argument("--dem-calibrate", nargs="+", choices=("dem_scale", "tool_benefit"),
                   metavar="NAME", default=(),
                   help="--model dem: fit these DEM-to-bit constants on INPUT first "
                        "(dem_scale: the level; tool_benefit: the size of the compliance "
                        "benefit), so the loop traces what is left")
    p.add_argument("--tool-law", choices=("gain", "kc"),
                   help="rom tool factor: per-setting gain or driven by measured K and C")
    p.add_argument("--candidates", nargs="+", metavar="NAME",
                   help="candidate effects to test (default all, plus 'generic')")
    p.add_argument("--calibration", metavar="PATH",
                   help="calibration table or campaign for the rom's constants (a baseline "
                        "campaign; without it they are fitted on INPUT)")
    p.add_argument("--alpha", type=float, default=0.05, help="Holm level (default 0.05)")
    p.add_argument("--min-gain", type=float, default=0.10,
                   help="minimum held-out RMSE reduction to add an effect (default 0.10)")
    p.add_argument("--groups", help="column holding out whole groups (default: run)")
    p.add_argument("--seed", type=int, default=0, help="seed of folds and bootstrap")
    p.add_argument("--interval-m", type=float, default=5.0,
                   help="field log: depth interval per row of the loop (default 5 m)")
    p.add_argument("--block-m", type=float, default=50.0,
                   help="field log: depth block held out together (default 50 m)")
    p.add_argument("--figures", metavar="DIR", help="write the loop's figures here")
    p.add_argument("--json", action="store_true", help="JSON output (fields in the epilog)")
    p.set_defaults(func=_handler)
