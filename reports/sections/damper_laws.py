"""Damper, the measured-record view: nonlinear force laws over the loops, the
equivalent-linear K and C with intervals, and the yield/friction force against the coil
current -- what an MR-damper lab looks at first (used by `reports.sections.damper`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from labdata.errors import BitrockError

__all__ = ["fit_laws", "law_hysteresis_figure", "control_table", "control_figure", "CONTROLS"]

# coil control metadata (labdata.nomenclature keys, lower case) -> axis label
CONTROLS = (("current_a", "coil current [A]"), ("coil_voltage_v", "coil voltage [V]"))


def fit_laws(pairs, law, limit, iterate=lambda x, d: x):
    """Fit ``law`` to the records flagged nonlinear (first ``limit``).

    Parameters
    ----------
    pairs : list of (record, damper.analysis.RecordAnalysis)
    law : str
        ``auto`` or one of `damper.models.MODELS`.
    limit : int
        Records fitted at most. [-]

    Returns
    -------
    fitted : list of (record, analysis) whose ``analysis.model_fit`` is set
    table : pandas.DataFrame
        One row per record and law: NRMSE [% of the peak force], correlation, parameters
        with 95 % intervals (units in the names), which law was chosen and why.
    failed : list of (str, str)
        Record name and why no law could be fitted.
    """
    from damper.models import fit_force_law
    todo = [(r, a) for r, a in pairs if a.nonlinear][:limit]
    fitted, rows, failed = [], [], []
    for rec, a in iterate(todo, "force laws"):
        d = rec.data
        try:
            sel = fit_force_law(d["time_s"].to_numpy(float),
                                d["displacement_mm"].to_numpy(float),
                                d["force_kN"].to_numpy(float), a.conditioned, model=law)
        except BitrockError as exc:
            failed.append((a.name, str(exc)))
            continue
        a.model_fit = sel
        fitted.append((rec, a))
        for m, fit in sel.fits.items():
            row = {"record": a.name, "law": m, "chosen": m == sel.chosen,
                   "nrmse_pct": 100 * fit.nrmse, "correlation": fit.correlation,
                   "cycles": fit.cycles, "converged": fit.success,
                   "why_chosen": sel.reason if m == sel.chosen else ""}
            for k, v in fit.params.items():
                row[k] = v
                row[f"{k}_ci_low"], row[f"{k}_ci_high"] = fit.ci[k]
            rows.append(row)
    return fitted, pd.DataFrame(rows), failed


def _model_loop(rec, a, n_cycles):
    """Displacement and modelled force (mean removed) over the last steady cycles. [mm, kN]"""
    cond, fit = a.conditioned, a.model_fit.best
    fm = np.asarray(fit.model_force_kN, float)
    if cond.full_rate is not None and len(cond.full_rate[0]) == len(fm):
        x = np.asarray(cond.full_rate[0], float)
        t = np.asarray(rec.data["time_s"], float)
        t = t[np.isfinite(t)]
        grid = t[0] + np.arange(len(fm)) / (cond.sample_rate_hz * cond.decimation)
    else:
        x, grid = np.asarray(cond.displacement_mm, float), np.asarray(cond.time_s, float)
    tc = cond.time_s
    cyc = cond.cycles[-n_cycles:]
    t0, t1 = tc[cyc[0][0]], tc[min(cyc[-1][1], len(tc) - 1)]
    m = (grid >= t0) & (grid <= t1)
    return x[m], fm[m] - cond.mean_force_kN


def law_hysteresis_figure(rec, a, max_cycles=3) -> Figure:
    """Measured force-displacement loops, the chosen nonlinear law and the harmonic
    (equivalent-linear) ellipse over them; forces in N (a lab's MR damper: tens to
    thousands of N)."""
    cond = a.conditioned
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.add_subplot()
    for i, (lo, hi) in enumerate(cond.cycles[-max_cycles:]):
        ax.plot(cond.displacement_mm[lo:hi + 1], 1e3 * cond.force_kN[lo:hi + 1], lw=0.9,
                color="0.35", label="measured" if i == 0 else None)
    h = a.estimates.get("harmonic")
    if h is not None:
        th = np.linspace(0, 2 * np.pi, 361)
        x = cond.amplitude_mm * np.cos(th)
        v = -cond.amplitude_mm * cond.omega * np.sin(th)
        ax.plot(x, 1e3 * (h.stiffness_kN_mm * x + 1e-3 * h.damping_Ns_mm * v), "--",
                color="C0", lw=1.2, label=f"equivalent linear: K' {1e3 * h.stiffness_kN_mm:.3g}"
                                          f" N/mm, C {h.damping_Ns_mm:.3g} N s/mm")
    if a.model_fit is not None:
        fit = a.model_fit.best
        x, f = _model_loop(rec, a, max_cycles)
        ax.plot(x, 1e3 * f, color="C3", lw=1.4,
                label=f"{fit.model} law: NRMSE {100 * fit.nrmse:.2g} % of peak force")
    ax.set_xlabel("displacement (mean removed) [mm]")
    ax.set_ylabel("force (mean removed) [N]")
    ctrl = ", ".join(f"{lab.split(' [')[0]} {rec.meta[k]:.3g} {lab.split('[')[1][:-1]}"
                     for k, lab in CONTROLS if rec.meta.get(k) is not None)
    ax.set_title(f"{a.name}: {cond.frequency_hz:.3g} Hz, {cond.amplitude_mm:.3g} mm"
                 + (f", {ctrl}" if ctrl else ""), fontsize=10)
    ax.legend(loc="upper left", fontsize=7)
    ax.grid(True, lw=0.3)
    return fig


def control_table(pairs) -> pd.DataFrame:
    """Per record: the coil control, yield/friction force and equivalent-linear K, C with
    their 95 % intervals. [A or V, N, N/mm, N s/mm]"""
    rows = []
    for rec, a in pairs:
        r = a.row()
        row = {"record": a.name, "folder": Path(str(rec.source)).parent.name,
               "current_a": rec.meta.get("current_a"),
               "coil_voltage_v": rec.meta.get("coil_voltage_v"),
               "frequency_hz": r.get("frequency_hz"), "amplitude_mm": r.get("amplitude_mm")}
        for k in ("yield_force", "yield_force_ci_low", "yield_force_ci_high"):
            v = r.get(f"{k}_kN")
            row[f"{k}_N"] = None if v is None else 1e3 * v
        row["yield_friction_flagged"] = r.get("yield_friction_flagged")
        for k in ("stiffness", "stiffness_ci_low", "stiffness_ci_high"):
            v = r.get(f"harmonic_{k}_kN_mm")
            row[f"{k}_N_mm"] = None if v is None else 1e3 * v
        for k in ("damping", "damping_ci_low", "damping_ci_high"):
            row[f"{k}_Ns_mm"] = r.get(f"harmonic_{k}_Ns_mm")
        row["law"] = a.model_fit.chosen if a.model_fit is not None else ""
        rows.append(row)
    return pd.DataFrame(rows)


def control_figure(tab) -> Figure | None:
    """Yield/friction force, K' and C_eq (95 % intervals) against the coil current or
    voltage; one column per control, None when no record states one."""
    ctrls = [(k, lab) for k, lab in CONTROLS if k in tab and tab[k].notna().any()]
    if not ctrls:
        return None
    tab = tab.assign(test_hz=tab["frequency_hz"].astype(float).round(1))  # one series a test
    fig = Figure(figsize=(4.2 * len(ctrls), 8.4))
    axes = fig.subplots(3, len(ctrls), squeeze=False)
    panels = (("yield_force", "N", "yield/friction force [N]"),
              ("stiffness", "N_mm", "K' (first harmonic) [N/mm]"),
              ("damping", "Ns_mm", "C_eq (first harmonic) [N s/mm]"))
    for j, (key, lab) in enumerate(ctrls):
        g = tab[tab[key].notna()]
        for i, (q, u, ylab) in enumerate(panels):
            ax = axes[i][j]
            for k, (f, gg) in enumerate(g.groupby("test_hz", sort=True, dropna=False)):
                gg = gg.sort_values(key)
                y = gg[f"{q}_{u}"].astype(float)
                lo = y - gg[f"{q}_ci_low_{u}"].astype(float)
                hi = gg[f"{q}_ci_high_{u}"].astype(float) - y
                ax.errorbar(gg[key].astype(float), y, yerr=[lo.clip(lower=0), hi.clip(lower=0)],
                            fmt="o-", color=f"C{k}", capsize=3, ms=4,
                            label=f"{f:.3g} Hz")
            ax.set_ylabel(ylab)
            ax.grid(True, lw=0.3)
            if i == 2:
                ax.set_xlabel(lab)
            if i == 0:
                ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
