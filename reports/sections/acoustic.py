"""Acoustic emission: hits, events, event rate, energy and b-value per run, against WOB and ROP."""
from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

from labdata.errors import BitrockError

from .ae_location import locatable, locate_events
from .content import Section

TITLE = "Acoustic emission"

_SHOWN = ["run", "compliance", "wob_kN", "rop_m_per_h", "records", "hits", "noise_hits",
          "events",
          "event_rate_per_s", "event_rate_censored", "mean_energy_V2s", "median_energy_V2s",
          "b_value", "b_value_error", "qc_codes", "source"]


def _rate_energy_figure(table):
    """Event rate and mean event energy vs WOB, one colour per setting."""
    fig = Figure(figsize=(9, 3.8))
    ax1, ax2 = fig.subplots(1, 2)
    groups = table.groupby("compliance", sort=True) if "compliance" in table \
        else [("all", table)]
    for i, (comp, g) in enumerate(groups):
        g = g.sort_values("wob_kN")
        cens = g["event_rate_censored"].astype(bool) if "event_rate_censored" in g \
            else pd.Series(False, index=g.index)
        ax1.plot(g["wob_kN"], g["event_rate_per_s"], "o-", color=f"C{i}", label=str(comp))
        if cens.any():  # a capped rate is only a lower bound
            ax1.plot(g.loc[cens, "wob_kN"], g.loc[cens, "event_rate_per_s"], "^",
                     color=f"C{i}", ms=10, mfc="none")
        ax2.plot(g["wob_kN"], g["mean_energy_V2s"], "s-", color=f"C{i}", label=str(comp))
    ax1.set_xlabel("WOB [kN]")
    ax1.set_ylabel("event rate [1/s] (open triangle: lower bound)")
    ax2.set_xlabel("WOB [kN]")
    ax2.set_ylabel("mean event energy [V$^2$ s]")
    ax2.set_yscale("log")
    ax1.legend(title="compliance", fontsize=8)
    fig.tight_layout()
    return fig


def build(ctx) -> Section:
    s = Section("acoustic", TITLE)
    recs = ctx.campaign.by_kind("ae")
    if not recs:
        s.status, s.reason = "unavailable", "no AE record in the campaign"
        s.gap("no AE record in the campaign")
        return s
    if not ctx.config["acoustic"]["enabled"]:
        s.status, s.reason = "unavailable", "switched off in the configuration " \
            "([acoustic] enabled = false)"
        s.gap("AE analysis switched off in the configuration ([acoustic] enabled = false)")
        return s
    from acoustic.analysis import analyse_run, summary_table
    from acoustic.drilling import fit_ae_vs_drilling, join_drilloff
    from acoustic.figures import plot_energy_vs_rop

    results, failed, meta = [], [], {}
    for rec in ctx.iterate(recs, "AE runs"):
        try:
            r = analyse_run(rec)
        except BitrockError as exc:
            failed.append({"file": ctx.rel(rec.source), "reason": ctx.rel_text(exc)})
            continue
        results.append(r)
        meta[str(r.run)] = {"compliance": rec.meta.get("compliance"),
                            "wob_kN": rec.meta.get("wob_kn")}
    s.text(f"{len(results)} of {len(recs)} AE runs analysed: band-pass conditioning, "
           "threshold hits with AIC onsets, features, events by coincidence over the "
           "sensors, event rate (a lower bound where the DAQ's record cap was reached), "
           "energies and the Aki-Utsu b-value.")
    if failed:
        s.text(f"{len(failed)} AE run(s) could not be analysed:", "warn")
        s.table("ae_failures", pd.DataFrame(failed), "AE runs that could not be analysed")
    if not results:
        s.gap("no AE run could be analysed (see the table above)")
        return s
    summary = summary_table(results)
    n_noise = int(summary["noise_hits"].sum()) if "noise_hits" in summary else 0
    s.text(f"Electrical transients (every channel within less than the smallest physical "
           f"arrival spread, or a flat spectrum) are marked noise and left out of the rates, "
           f"energies and b-values: {n_noise} of {int(summary['hits'].sum())} hits. Hit and "
           f"event times are run-relative (arrival_s) and absolute (arrival_utc, from each "
           f"run's time_origin_utc).")
    if "source" in summary:
        summary["source"] = [ctx.rel(p) for p in summary["source"]]
    if "qc_codes" in summary:
        summary["qc_codes"] = [",".join(v) if isinstance(v, (list, tuple)) else v
                               for v in summary["qc_codes"]]
    curves = ctx.results.get("drilloff_curves")
    joined = None
    if curves is not None:
        try:
            joined = join_drilloff(summary, curves[["run", "compliance", "wob_kN",
                                                    "rop_m_per_h"]])
        except BitrockError as exc:
            s.text(f"AE runs not joined to the drill-off steps: {exc}", "note")
    events = [r for r in recs if locatable(r)]
    if events:
        s.text(f"{len(events)} record(s) hold one event each with a sensor layout in the "
               "side-car: P picks and source location on the sensor layout.")
        locate_events(ctx, s, events)
    if joined is None and events and curves is None:
        s.text("AE vs ROP: not applicable: the AE records are event windows from a "
               "friction rig, with no drill-off steps to join by run id.", "note")
    elif joined is None:
        s.gap("AE vs ROP: no drill-off steps to join the AE runs to (by run id)")
    if joined is None:
        joined = summary.copy()
        joined["compliance"] = [meta.get(str(r), {}).get("compliance") for r in joined["run"]]
        joined["wob_kN"] = [meta.get(str(r), {}).get("wob_kN") for r in joined["run"]]
    ctx.results["ae_table"] = joined
    s.table("ae_runs", joined, "One row per AE run (joined to its drill-off step)",
            html_columns=_SHOWN)
    hits = pd.concat([r.hits.assign(run=r.run) for r in results], ignore_index=True)
    s.table("ae_hits", hits, "Every hit of every run (features; the HTML shows the first "
            "rows)", html_columns=["run", "channel", "record", "arrival_s", "amplitude_dB",
                                   "energy_V2s", "duration_s", "rise_time_s", "counts",
                                   "average_frequency_Hz", "peak_frequency_Hz", "event"])
    if joined["wob_kN"].notna().any():
        s.figure("ae_rate_energy_wob", _rate_energy_figure(joined),
                 "Event rate and mean event energy vs WOB per compliance setting")
    if "rop_m_per_h" in joined and joined["rop_m_per_h"].notna().any():
        s.figure("ae_energy_rop", plot_energy_vs_rop(joined),
                 "Mean event energy vs ROP per compliance setting")
        try:
            fit = fit_ae_vs_drilling(joined)
        except BitrockError as exc:
            s.gap(f"regression of AE energy on WOB and ROP: {exc}")
        else:
            rows = []
            for name, res in (("energy", fit.energy), ("rate", fit.rate)):
                if res is None:
                    continue
                ci = res.conf_int()
                for term in res.params.index:
                    rows.append({"model": name, "formula": res.model.formula, "term": term,
                                 "estimate": res.params[term], "se": res.bse[term],
                                 "ci_low": ci.loc[term, 0], "ci_high": ci.loc[term, 1],
                                 "p_value": res.pvalues[term], "nobs": int(res.nobs),
                                 "r_squared": res.rsquared})
            s.table("ae_regressions", pd.DataFrame(rows), "OLS of AE energy on WOB and ROP, "
                    "and of event rate on the setting and WOB (censored runs left out)")
    return s
