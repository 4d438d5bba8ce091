"""``bitrock damper``: analyse actuator tests and fit response surfaces from the command line.

``bitrock damper analyze FILE_OR_FOLDER... [--json]``
    One row per record: element, rings, drive frequency, measured amplitude, preload, K and C
    by each estimator with 95 % intervals, loss factor and the flagged diagnostics.
``bitrock damper surface FILE_OR_FOLDER... [--target K|C] [--formula F] [--json]``
    Analyse the records, then fit the thesis 8-term polynomial (or a formula) to K or C and
    compare it with the thesis coefficients.

Files are read with `labdata.io.read_actuator`, folders with `labdata.campaign.load_campaign`
(actuator records only). Exit status: 0 every record analysed; 1 some records could not be
read or analysed (each is listed with its reason); 2 nothing could be analysed.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from labdata.errors import BitrockError, InputError

__all__ = ["register", "load_actuator_records", "ANALYZE_JSON_FIELDS", "SURFACE_JSON_FIELDS"]

ANALYZE_JSON_FIELDS = """\
JSON (--json): an object with
  records   list, one object per analysed record: record, source, element, rings,
            frequency_hz (measured), metadata_frequency_hz, amplitude_mm (measured),
            commanded_amplitude_mm, preload_kn, mean_force_kN, cycles,
            stiffness_kN_mm / damping_Ns_mm (headline = harmonic), and per method
            M in slope, energy, harmonic, joint_ls: M_stiffness_kN_mm,
            M_stiffness_ci_low_kN_mm, M_stiffness_ci_high_kN_mm, M_damping_Ns_mm,
            M_damping_ci_low_Ns_mm, M_damping_ci_high_Ns_mm; loss_factor (+ _ci_low,
            _ci_high), phase_deg; per diagnostic D: D_value_<unit>, D_flagged, D_verdict;
            nonlinear (any nonlinearity diagnostic or the agreement check flagged);
            ramp_up_cycles, ramp_down_cycles (excluded from the steady cycles);
            yield_force_kN (+ _ci_low_kN, _ci_high_kN); with --model: model (the
            chosen law) and per fitted law L: L_nrmse_pct (RMS residual over the peak
            force), L_correlation, L_<parameter with unit> (+ _ci_low, _ci_high)
  failures  list of {source, message} for files or records that could not be analysed
  dependence  per target (stiffness_kN_mm, damping_Ns_mm) and variable (amplitude_mm,
            preload_kn, frequency_hz): {value (change over the range, %), flagged,
            verdict}; present when at least 6 records were analysed
"""

SURFACE_JSON_FIELDS = """\
JSON (--json): an object with
  fit        formula, target, n, r_squared, adj_r_squared, rmse, loo_rmse, press,
             predicted_r_squared, coefficients (term, letter, estimate, se, ci_low,
             ci_high, p_value)
  reference  (8-term fit of K or C only) name and, per letter a-h: estimate, ci_low,
             ci_high, reference, within_ci, z; wald_p_value of the joint test
  failures   list of {source, message}
"""


def load_actuator_records(paths):
    """Actuator records from files and folders; returns ``(records, failures)``."""
    from labdata import io
    records, failures = [], []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            from labdata.campaign import load_campaign
            camp = load_campaign(path)
            records += [r for r in camp.records if getattr(r, "kind", None) == "actuator"]
            failures += [(str(a), str(b)) for a, b in camp.failures]
        elif path.exists():
            try:
                records.append(io.read_actuator(path))
            except BitrockError as exc:
                failures.append((str(path), str(exc)))
        else:
            failures.append((str(path), "no such file or folder"))
    return records, failures


def _analyse(paths, args):
    from .analysis import analyze_records
    records, failures = load_actuator_records(paths)
    if args.min_cycles < 2:
        raise InputError(f"--min-cycles {args.min_cycles}: at least 2 whole cycles are needed "
                         "for an interval")
    analyses, bad = analyze_records(records, min_cycles=args.min_cycles,
                                    correct_skew=not args.no_skew_correction,
                                    correct_fixture=not args.no_fixture_correction,
                                    strict=args.strict, model=getattr(args, "model", None))
    failures += bad
    if not analyses:
        if failures:
            src, msg = failures[0]
            more = f" (and {len(failures) - 1} more failures)" if len(failures) > 1 else ""
            raise InputError(f"no actuator record could be analysed: {msg}{more}"
                             if src in msg else f"no actuator record could be analysed: "
                             f"{src}: {msg}{more}")
        raise InputError(f"no actuator records found in {', '.join(map(str, paths))}")
    return analyses, failures


def _print_failures(failures):
    for src, msg in failures:
        print(f"bitrock damper: could not analyse {src}: {msg}", file=sys.stderr)


def _cmd_analyze(args) -> int:
    """Handler of ``bitrock damper analyze``."""
    from labdata import jsonio

    from .analysis import results_table
    from .diagnostics import dependence_tests
    analyses, failures = _analyse(args.paths, args)
    table = results_table(analyses)
    dep = {}
    if len(analyses) >= 6:
        for target in ("stiffness_kN_mm", "damping_Ns_mm"):
            variables = [v for v in ("amplitude_mm", "preload_kn", "frequency_hz")
                         if v in table.columns]
            group = [g for g in ("element", "rings") if g in table.columns] or ["record"]
            try:
                res = dependence_tests(table, target, variables, group)
            except BitrockError:
                continue
            dep[target] = {k: {"value": d.value, "flagged": d.flagged, "verdict": d.verdict}
                           for k, d in res.items()}
    if args.figures:
        from .figures import hysteresis_figure
        out = Path(args.figures)
        out.mkdir(parents=True, exist_ok=True)
        for a in analyses:
            hysteresis_figure(a).savefig(out / f"{_safe(a.name)}_loop.png", dpi=100)
    if args.json:
        print(jsonio.dumps({"records": table, "dependence": dep,
                            "failures": [{"source": s, "message": m} for s, m in failures]}))
    else:
        print(_format_table(table))
        flagged = [(a.name, d) for a in analyses for d in a.diagnostics.values() if d.flagged
                   and d.name != "amplitude_shortfall"]
        for name, d in flagged:
            print(f"! {name}: {d.name}: {d.verdict}")
        for a in analyses:
            if a.model_fit is not None:
                print(f"{a.name}: force law {a.model_fit.chosen} ({a.model_fit.reason})")
                for fit in a.model_fit.fits.values():
                    print(f"  {fit.summary()}")
        for target, res in dep.items():
            for v, d in res.items():
                if d["flagged"]:
                    print(f"! across records: {d['verdict']}")
        _print_failures(failures)
    return 1 if failures else 0


def _safe(name):
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(name))


def _format_table(table):
    import pandas as pd
    cols = {"record": "record", "element": "element", "rings": "rings",
            "frequency_hz": "f_Hz", "amplitude_mm": "X_mm", "preload_kn": "preload_kN"}
    out = pd.DataFrame({v: table[k] for k, v in cols.items() if k in table.columns})
    for m in ("slope", "energy", "harmonic", "joint_ls"):
        if f"{m}_stiffness_kN_mm" not in table.columns:
            continue
        k, klo, khi = (table[f"{m}_stiffness{s}_kN_mm"] for s in ("", "_ci_low", "_ci_high"))
        c, clo, chi = (table[f"{m}_damping{s}_Ns_mm"] for s in ("", "_ci_low", "_ci_high"))
        out[f"K_{m}_kN_mm"] = [f"{a:.4g}±{(h - lo) / 2:.2g}" for a, lo, h in zip(k, klo, khi)]
        out[f"C_{m}_Ns_mm"] = [f"{a:.4g}±{(h - lo) / 2:.2g}" for a, lo, h in zip(c, clo, chi)]
    if "loss_factor" in table.columns:
        out["tan_delta"] = table["loss_factor"].map(lambda v: f"{v:.3g}")
    from .analysis import QC_DIAGNOSTICS
    flags, qc = [], []
    for _, row in table.iterrows():
        f = [c[:-len("_flagged")] for c in table.columns
             if c.endswith("_flagged") and row[c] and not c.startswith("amplitude_shortfall")]
        flags.append(",".join(d for d in f if d not in QC_DIAGNOSTICS) or "linear")
        qc.append(",".join(d for d in f if d in QC_DIAGNOSTICS) or "-")
    out["diagnostics"] = flags
    out["qc"] = qc
    return out.to_string(index=False)


def _cmd_surface(args) -> int:
    """Handler of ``bitrock damper surface``."""
    from labdata import jsonio

    from .analysis import results_table
    from .surfaces import THESIS_C_SURFACE, THESIS_K_SURFACE, fit_surface
    analyses, failures = _analyse(args.paths, args)
    table = results_table(analyses)
    if args.element:
        if "element" not in table.columns or not (table["element"] == args.element).any():
            raise InputError(f"--element {args.element}: no analysed record of that element")
        table = table[table["element"] == args.element]
    target = args.target.upper() if args.target.upper() in ("K", "C") else args.target
    fit = fit_surface(table, target=target, formula=args.formula)
    doc = {"fit": fit.to_dict(),
           "failures": [{"source": s, "message": m} for s, m in failures]}
    ref = {"K": THESIS_K_SURFACE, "C": THESIS_C_SURFACE}.get(target) \
        if fit.poly8 else None
    if ref is not None:
        cmp = fit.compare(ref)
        doc["reference"] = {"name": ref.name, "coefficients": cmp.to_dict(orient="records"),
                            "wald_p_value": float(fit.wald_test(ref).pvalue)}
    if args.figure:
        from .figures import surface_figure
        surface_figure(fit).savefig(args.figure, dpi=100)
    if args.json:
        print(jsonio.dumps(doc))
    else:
        print(fit.summary())
        if ref is not None:
            print(f"\ncompared with the {ref.name} surface (joint Wald test p = "
                  f"{doc['reference']['wald_p_value']:.3g}):")
            print(cmp.to_string(index=False))
        _print_failures(failures)
    return 1 if failures else 0


def _common(p):
    p.add_argument("paths", nargs="+", metavar="FILE_OR_FOLDER",
                   help="actuator files (.csv/.txt/.lvm/.tdms) or campaign folders")
    p.add_argument("--json", action="store_true", help="print one JSON document (see below)")
    p.add_argument("--min-cycles", type=int, default=2,
                   help="fewest whole steady-state cycles a record must hold (default 2, what "
                        "the estimators need; fewer than 5 get a QC warning and wide intervals)")
    p.add_argument("--strict", action="store_true",
                   help="refuse a record whose drive frequency disagrees with its metadata by "
                        "more than 2 %% or that holds fewer than 5 steady cycles (default: a "
                        "QC warning with the numbers)")
    p.add_argument("--no-skew-correction", action="store_true",
                   help="ignore channel_skew_s in the metadata")
    p.add_argument("--no-fixture-correction", action="store_true",
                   help="ignore fixture_mass_kg in the metadata")


def register(subparsers) -> None:
    """Add ``damper analyze`` and ``damper surface`` to the ``bitrock`` command line."""
    raw = argparse.RawDescriptionHelpFormatter
    p = subparsers.add_parser("damper", help="stiffness and damping from actuator tests",
                              description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="damper_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])
    a = sub.add_parser("analyze", help="K and C of each record by four estimators, with "
                       "intervals and diagnostics",
                       description="Analyse actuator records: conditioning, slope / energy / "
                       "harmonic / joint least-squares estimators with 95 % intervals, "
                       "nonlinearity and rig diagnostics.", epilog=ANALYZE_JSON_FIELDS,
                       formatter_class=raw)
    _common(a)
    a.add_argument("--figures", metavar="DIR", help="save a hysteresis-loop PNG per record")
    a.add_argument("--model", choices=("linear", "bingham", "dahl", "boucwen", "auto"),
                   default=None, help="also fit a force law to the measured force "
                   "(scipy.optimize.least_squares): linear spring-dashpot, Bingham (Coulomb + "
                   "viscous), Dahl, Bouc-Wen, or auto (the simplest law the data support); "
                   "reports NRMSE of the peak force and parameter intervals")
    a.set_defaults(func=_cmd_analyze)
    s = sub.add_parser("surface", help="fit the 8-term response surface (or a formula) to K "
                       "or C", description="Analyse the records, then fit a response surface "
                       "with statsmodels and compare it with the thesis coefficients.",
                       epilog=SURFACE_JSON_FIELDS, formatter_class=raw)
    _common(s)
    s.add_argument("--target", default="K",
                   help="K (stiffness_kN_mm), C (damping_Ns_mm) or any results column")
    s.add_argument("--formula", default=None,
                   help="statsmodels formula or right-hand side over the results columns "
                        "(x = amplitude_mm, y = frequency_hz); default the thesis polynomial")
    s.add_argument("--element", default=None, help="fit only records of this element "
                   "(spring, rubber)")
    s.add_argument("--figure", metavar="PNG", help="save the surface contour plot")
    s.set_defaults(func=_cmd_surface)
