"""Cuttings: percent passing (ASTM D6913), D-values, Cu/Cc, distribution fits, D50 vs WOB."""
from __future__ import annotations

import pandas as pd

from labdata.errors import BitrockError

from .content import Section

TITLE = "Cuttings size distributions"

_SHOWN = ["sample", "run", "compliance", "wob_kN", "dry_mass_g", "sieved_mass_g",
          "mass_loss_pct", "d10_um", "d50_um", "d90_um", "cu", "cc", "best_model",
          "rr_x0_um", "rr_n", "rr_r2", "warnings"]


def build(ctx) -> Section:
    from labdata.analysis import figures as dfig
    from labdata.analysis.cuttings import d50_trend, fit_all, percent_passing, sieve_table

    s = Section("cuttings", TITLE)
    recs = ctx.campaign.by_kind("sieve")
    if not recs:
        s.status, s.reason = "unavailable", "no sieve result in the campaign"
        s.gap("no sieve result in the campaign")
        return s
    conf = ctx.config["cuttings"]["confidence"]
    psds, failed = [], []
    for rec in ctx.iterate(recs, "sieve results"):
        try:
            psds.append(percent_passing(rec))
        except BitrockError as exc:
            failed.append({"file": ctx.rel(rec.source), "reason": ctx.rel_text(exc)})
    if failed:
        s.text(f"{len(failed)} sieve result(s) could not be analysed:", "warn")
        s.table("sieve_failures", pd.DataFrame(failed), "Sieve results that could not be used")
    if not psds:
        s.gap("no sieve result could be analysed (see the table above)")
        return s
    try:
        table = sieve_table(psds, confidence=conf)
    except BitrockError as exc:
        s.gap(f"distribution fits failed: {exc}")
        return s
    table["source"] = [ctx.rel(p) for p in table["source"]]
    ctx.results["sieve_table"] = table
    methods = {"log": "log-linear interpolation (against log10 size)",
               "linear": "linear interpolation (against size, as soil-lab sheets do)"}
    used = [m for m in ("log", "linear") if (table["interpolation"] == m).any()]
    how = " or ".join(f"{methods[m]} for {int((table['interpolation'] == m).sum())}"
                      for m in used)
    s.text(f"{len(psds)} samples: percent passing on the sieved mass, D10-D90 by {how}, "
           "Cu and Cc, and Rosin-Rammler, GGS and log-normal laws fitted by "
           f"multinomial maximum likelihood ({conf:.0%} intervals; best by AIC; no fit "
           "where a curve rises toward a finer sieve).")
    s.table("sieve_samples", table, "One row per sample (all fit parameters in the CSV)",
            html_columns=_SHOWN)
    passing = pd.concat([p.table.assign(sample=p.name, source=ctx.rel(p.source))
                         for p in psds], ignore_index=True)
    s.table("sieve_passing", passing, "Percent passing per sieve of every sample")
    trend = d50_trend(table, confidence=conf)
    s.table("d50_trend", trend, "D50 vs WOB per setting (OLS; needs 3 samples per setting)")
    if trend["slope_um_per_kN"].isna().all():
        s.text("No setting has 3 samples at 2 or more WOBs: the D50 trend is not estimated.",
               "note")
    fits = []
    for p, best in zip(psds, table["best_model"]):
        # sieve_table fitted no law to a non-monotonic curve (best_model ""): none drawn
        fits.append(fit_all(p, conf)[0][best] if best else None)
    s.figure("sieve_passing", dfig.psd_figure(psds, fits),
             "Percent passing vs size, with the best-fitting law of each sample")
    return s
