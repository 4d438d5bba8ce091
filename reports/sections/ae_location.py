"""AE, one event per record (a lab-earthquake window): P picks, the located source and
the sensor layout, against the catalogue the record's side-car carries (used by
`reports.sections.acoustic`)."""
from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from labdata.errors import BitrockError

__all__ = ["locatable", "locate_events", "MAX_FIGURES"]

MAX_FIGURES = 4  # events drawn (first N); every event is in the tables


def locatable(rec) -> bool:
    """The record has a sensor layout and a pre-trigger (one event a record)."""
    m = rec.meta or {}
    return bool(m.get("sensor_locations_mm")) and (m.get("pretrigger_s") is not None
                                                   or m.get("pretrigger_samples") is not None)


def _wave_speed(meta):
    v = meta.get("wave_speed_m_s")
    loc = meta.get("event_location")
    if not v and isinstance(loc, dict):
        v = loc.get("V")  # the catalogue's P speed (okubo side-car) [m/s]
    return float(v) if v else None


def locate_events(ctx, s, recs):
    """Pick and locate each event record; a table and a figure per event."""
    from acoustic.cli import locate_record
    from acoustic.noise import sensor_positions_m
    rows, n_fig = [], 0
    for rec in ctx.iterate(recs, "AE events"):
        meta = rec.meta or {}
        v = _wave_speed(meta)
        if v is None:
            s.text(f"{ctx.rel(rec.source)}: not located: no P-wave speed in the side-car "
                   "(wave_speed_m_s or event_location.V)", "warn")
            continue
        pos = sensor_positions_m(meta, [tr.id for tr in rec.data])
        zs = {p[2] for p in pos.values()}
        # sensors on one face of a fault block: locate on the fault plane z = 0
        plane = 0.0 if len(zs) == 1 else None
        try:
            res = locate_record(rec, wave_speed_m_s=v, plane_z_m=plane)
        except BitrockError as exc:
            s.text(f"{ctx.rel(rec.source)}: not located: {ctx.rel_text(exc)}", "warn")
            continue
        loc, picks = res["location"], res["picks"].copy()
        cat = meta.get("event_location") if isinstance(meta.get("event_location"), dict) \
            else {}
        pre = meta.get("pretrigger_s")
        cat_picks = meta.get("picks_rel_ms") or {}
        if cat_picks and pre is not None:
            # the catalogue's picks are ms after its origin, which sits at the pre-trigger
            sta = [c.split(".")[1] if c.count(".") >= 2 else c for c in picks["channel"]]
            picks["catalogue_pick_s"] = [float(pre) + 1e-3 * cat_picks[k]
                                         if k in cat_picks else np.nan for k in sta]
            picks["pick_minus_catalogue_us"] = 1e6 * (picks["pick_s"]
                                                      - picks["catalogue_pick_s"])
        xyz = np.array([pos[c] for c in picks["channel"]])
        picks["distance_m"] = np.linalg.norm(xyz - [loc["x_m"], loc["y_m"], loc["z_m"]],
                                             axis=1)
        row = {"event": rec.name, "wave_speed_m_s": v, "plane_z_m": plane,
               "x_m": loc["x_m"], "y_m": loc["y_m"], "z_m": loc["z_m"],
               "x_uncertainty_m": loc["x_uncertainty_m"],
               "y_uncertainty_m": loc["y_uncertainty_m"], "origin_s": loc["origin_s"],
               "residual_rms_us": 1e6 * loc["residual_rms_s"], "picks_used": loc["n_picks"],
               "clear_picks": int(picks["clear"].sum()), "channels": len(picks),
               "catalogue_x_m": cat.get("X"), "catalogue_y_m": cat.get("Y")}
        if cat.get("X") is not None and cat.get("Y") is not None:
            row["offset_from_catalogue_mm"] = 1e3 * float(np.hypot(loc["x_m"] - cat["X"],
                                                                   loc["y_m"] - cat["Y"]))
        if "pick_minus_catalogue_us" in picks:
            d = picks.loc[picks["clear"].astype(bool), "pick_minus_catalogue_us"].dropna()
            row["clear_pick_vs_catalogue_median_abs_us"] = float(d.abs().median()) \
                if len(d) else np.nan
        rows.append(row)
        s.table(f"ae_picks_{rec.name}", picks.assign(event=rec.name),
                f"{rec.name}: P picks per channel (AIC; clear = onset SNR >= 3), the "
                "catalogue's pick and the distance to the located source [s, us, m]")
        if n_fig < MAX_FIGURES:
            s.figure(f"ae_location_{rec.name}", _figure(rec.name, pos, loc, cat, picks, v),
                     f"{rec.name}: sensor layout with the located source and the "
                     "catalogue's; pick times against distance")
            n_fig += 1
    if not rows:
        return None
    tab = pd.DataFrame(rows)
    ctx.results["ae_locations"] = tab
    s.table("ae_event_locations", tab, "Located events (P picks, least squares on the "
            "catalogue's P speed) against the catalogue location [m, mm, us]")
    return tab


def _figure(name, pos, loc, cat, picks, v):
    fig = Figure(figsize=(10, 3.8))
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2.2, 1]})
    p = np.array(list(pos.values()))
    ax1.plot(1e3 * p[:, 0], 1e3 * p[:, 1], "^", color="0.4", ms=6, label="sensors")
    clear = set(picks.loc[picks["clear"].astype(bool), "channel"])
    q = np.array([pos[c] for c in pos if c in clear]) if clear else np.empty((0, 3))
    if len(q):
        ax1.plot(1e3 * q[:, 0], 1e3 * q[:, 1], "^", color="C2", ms=7, label="clear P pick")
    ax1.errorbar([1e3 * loc["x_m"]], [1e3 * loc["y_m"]],
                 xerr=[1e3 * np.nan_to_num(loc["x_uncertainty_m"])],
                 yerr=[1e3 * np.nan_to_num(loc["y_uncertainty_m"])], fmt="*", color="C3",
                 ms=14, capsize=3, label="located (±1 s.d.)")
    if cat.get("X") is not None:
        ax1.plot([1e3 * cat["X"]], [1e3 * cat["Y"]], "x", color="k", ms=10, mew=2,
                 label="catalogue")
    ax1.set_xlabel("x along the fault [mm]")
    ax1.set_ylabel("y [mm]")
    ax1.legend(fontsize=7, loc="best")
    ax1.grid(True, lw=0.3)
    ok = picks["pick_s"].notna()
    c = picks.loc[ok, "clear"].astype(bool)
    d, t = picks.loc[ok, "distance_m"], picks.loc[ok, "pick_s"]
    ax2.plot(1e3 * d[c], 1e3 * t[c], "o", color="C2", ms=4, label="clear pick")
    ax2.plot(1e3 * d[~c], 1e3 * t[~c], "o", mfc="none", color="0.5", ms=4, label="unclear")
    dd = np.linspace(0, float(d.max()) if len(d) else 1.0, 50)
    ax2.plot(1e3 * dd, 1e3 * (loc["origin_s"] + dd / v), "-", color="C3", lw=1,
             label=f"origin + d / {v:.0f} m/s")
    ax2.set_xlabel("distance to the located source [mm]")
    ax2.set_ylabel("pick time in the window [ms]")
    ax2.legend(fontsize=7)
    ax2.grid(True, lw=0.3)
    fig.suptitle(name, fontsize=10)
    fig.tight_layout()
    return fig
