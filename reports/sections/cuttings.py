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
    recs, wb_failed = _expand_workbooks(recs)
    psds, failed, lab = [], list(wb_failed), []
    for rec in ctx.iterate(recs, "sieve results"):
        try:
            psds.append(percent_passing(rec))
        except BitrockError as exc:
            failed.append({"file": ctx.rel(rec.source), "reason": ctx.rel_text(exc)})
            continue
        lab.append(rec.meta or {})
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
    _lab_values(ctx, s, psds, lab, table)
    return s


_WORKBOOKS = (".xlsx", ".xlsm", ".ods")


def _expand_workbooks(recs):
    """Every sample of each sieve workbook (the campaign loader keeps one record a file)."""
    from labdata.io import read_sieve_workbook
    out, failed, seen = [], [], set()
    for rec in recs:
        src = str(rec.source)
        if not src.lower().endswith(_WORKBOOKS):
            out.append(rec)
            continue
        if src in seen:
            continue
        seen.add(src)
        try:
            out += list(read_sieve_workbook(src))
        except BitrockError as exc:
            failed.append({"file": src, "reason": str(exc)})
            out.append(rec)
    return out, failed


_LAB = (("d10", 10), ("d30", 30), ("d60", 60))


def _lab_values(ctx, s, psds, lab, table):
    """The lab's own d-values (``lab_d10_mm`` ... in the metadata) against ours, and the
    size curves with both marked."""
    rows = []
    for p, meta, (_, r) in zip(psds, lab, table.iterrows()):
        if not any(meta.get(f"lab_{d}_mm") is not None for d, _ in _LAB):
            continue
        row = {"sample": p.name}
        for d, _ in _LAB:
            ours = r.get(f"{d}_um")
            row[f"lab_{d}_mm"] = meta.get(f"lab_{d}_mm")
            row[f"{d}_mm"] = None if ours is None or pd.isna(ours) else ours / 1e3
            if row[f"lab_{d}_mm"] is not None and row[f"{d}_mm"] is not None:
                row[f"{d}_diff_pct"] = 100 * (row[f"{d}_mm"] / row[f"lab_{d}_mm"] - 1)
        for c in ("cu", "cc"):
            row[f"lab_{c}"], row[c] = meta.get(f"lab_{c}"), r.get(c)
        rows.append(row)
    if not rows:
        return
    tab = pd.DataFrame(rows)
    ctx.results["sieve_lab_values"] = tab
    worst = max((abs(v) for c in tab if c.endswith("_diff_pct") for v in tab[c].dropna()),
                default=float("nan"))
    s.text(f"{len(tab)} sample(s) carry the lab's own d-values: ours differ from them by at "
           f"most {worst:.2g} % (same interpolation as the lab where the workbook says so).")
    s.table("sieve_lab_values", tab, "The lab's d10, d30, d60, Cu, Cc against ours [mm, %]")
    s.figure("sieve_lab_values", _lab_figure(psds, lab),
             "Size curves (percent passing vs size) with the lab's d10, d30 and d60 marked "
             "(open diamonds)")


def _lab_figure(psds, lab):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7.5, 5))
    ax = fig.subplots()
    for i, (p, meta) in enumerate(zip(psds, lab)):
        t = p.table
        ok = t["size_um"].astype(float) > 0
        ax.semilogx(t.loc[ok, "size_um"] / 1e3, t.loc[ok, "passing_pct"], "o-", ms=3, lw=0.8,
                    color=f"C{i % 10}", label=p.name)
        for d, pct in _LAB:
            v = meta.get(f"lab_{d}_mm")
            if v is not None:
                ax.plot([v], [pct], "D", mfc="none", mec=f"C{i % 10}", ms=8)
    for pct in (10, 30, 60):
        ax.axhline(pct, color="0.7", lw=0.5, ls=":")
    ax.set_xlabel("sieve size [mm]")
    ax.set_ylabel("passing [%]")
    ax.set_ylim(0, 100)
    ax.grid(True, which="both", lw=0.2)
    ax.legend(fontsize=6, ncol=2)
    return fig
