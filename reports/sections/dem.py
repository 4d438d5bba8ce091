"""DEM predictions against the measured ROP of the drill-off steps.

The DEM cutting environment and its sweeps produce a table of ROP per compliance
setting (tool) and WOB; this section reads such a table (``[dem] predictions`` in the
configuration: a CSV with ``compliance, wob_kN, rop_m_per_h`` and optionally
``rop_sd_m_per_h``, the scatter over seeds), interpolates it at each measured step's
WOB for the same setting and reports the error.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from labdata.errors import FormatError

from .content import Section, unavailable

TITLE = "DEM predictions vs measured ROP"

REQUIRED = ("compliance", "wob_kN", "rop_m_per_h")


def from_sweep(rows: pd.DataFrame, cutters_sharing_wob=2, tool_compliance=None,
               where="sweep") -> pd.DataFrame:
    """A DEM sweep's rows (``bitrock dem sweep``) as predictions in the measured terms.

    Parameters
    ----------
    rows : pandas.DataFrame
        One row per DEM run: ``tool``, ``wob_N`` (the static load on one cutter),
        ``rop_m_per_h`` and optionally ``seed`` and ``pressure_Pa``.
    cutters_sharing_wob : int
        Cutters sharing the bit's WOB (the lab bit: 2, as in `dem.cutting.outputs`):
        bit WOB = wob_N x this. [-]
    tool_compliance : dict, optional
        Tool name -> the measured compliance setting it stands for (default: the same
        name, e.g. ``rigid`` -> ``rigid``).
    where : str
        Name for error messages.

    Returns
    -------
    pandas.DataFrame
        ``compliance, wob_kN, rop_m_per_h`` (mean over seeds), ``rop_sd_m_per_h``
        (standard deviation over seeds; NaN for a single seed), ``n_seeds`` and, if
        given, ``pressure_Pa`` (one group per pressure).
    """
    need = [c for c in ("tool", "wob_N", "rop_m_per_h") if c not in rows.columns]
    if need:
        raise FormatError(where, f"not a DEM sweep table: missing column(s) {', '.join(need)}")
    df = rows.copy()
    mapping = dict(tool_compliance or {})
    df["compliance"] = [mapping.get(str(t), str(t)) for t in df["tool"]]
    df["wob_kN"] = pd.to_numeric(df["wob_N"], errors="coerce") * cutters_sharing_wob / 1e3
    df["rop_m_per_h"] = pd.to_numeric(df["rop_m_per_h"], errors="coerce")
    keys = ["compliance", "wob_kN"] + (["pressure_Pa"] if "pressure_Pa" in df else [])
    out = df.groupby(keys, sort=True)["rop_m_per_h"].agg(
        rop_m_per_h="mean", rop_sd_m_per_h="std", n_seeds="count").reset_index()
    if "pressure_Pa" in out and out["pressure_Pa"].nunique() > 1:
        raise FormatError(where, "the sweep has several confining pressures "
                          f"({', '.join(map(str, sorted(out['pressure_Pa'].unique())))} Pa): "
                          "give the rows of the pressure the lab runs had")
    return out


def read_predictions(path, cutters_sharing_wob=2) -> pd.DataFrame:
    """Read DEM predictions: a CSV in the measured terms, or a DEM sweep (CSV or JSON).

    A table with ``compliance, wob_kN, rop_m_per_h`` (and optionally ``rop_sd_m_per_h``)
    is used as given; a table with ``tool, wob_N, rop_m_per_h`` -- the rows of
    ``bitrock dem sweep`` saved as CSV, or its ``--json`` output -- goes through
    `from_sweep`.

    Raises
    ------
    FormatError
        Not readable, missing columns or non-numeric WOB/ROP (names the file, line and
        column).
    """
    import json
    p = Path(path)
    try:
        if p.suffix.lower() == ".json":
            df = pd.DataFrame(json.loads(p.read_text(encoding="utf-8")))
        else:
            df = pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError,
            json.JSONDecodeError, ValueError) as exc:
        raise FormatError(p, f"not a readable table: {exc}") from None
    if "compliance" not in df.columns and {"tool", "wob_N"} <= set(df.columns):
        df = from_sweep(df, cutters_sharing_wob, where=str(p))
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise FormatError(p, f"missing column(s) {', '.join(missing)} (has "
                          f"{', '.join(map(str, df.columns))})")
    for c in ("wob_kN", "rop_m_per_h") + (("rop_sd_m_per_h",) if "rop_sd_m_per_h" in df
                                          else ()):
        v = pd.to_numeric(df[c], errors="coerce")
        bad = v.isna() & (df[c].notna() if c == "rop_sd_m_per_h" else True)
        if bad.any():
            line = int(np.flatnonzero(bad.to_numpy())[0]) + 2
            raise FormatError(p, f"non-numeric value {df[c].iloc[line - 2]!r}", line=line,
                              channel=c)
        df[c] = v.astype(float)
    df["compliance"] = df["compliance"].astype(str)
    return df


def compare(measured: pd.DataFrame, predictions: pd.DataFrame) -> pd.DataFrame:
    """Measured steps with the DEM ROP interpolated (linearly in WOB) for their setting.

    Steps outside the WOB range of their setting's predictions, or of a setting without
    predictions, get NaN (no extrapolation).
    """
    rows = []
    for _, m in measured.iterrows():
        g = predictions[predictions["compliance"] == str(m["compliance"])].sort_values("wob_kN")
        pred = sd = np.nan
        if len(g) and g["wob_kN"].min() <= m["wob_kN"] <= g["wob_kN"].max():
            pred = float(np.interp(m["wob_kN"], g["wob_kN"], g["rop_m_per_h"]))
            if "rop_sd_m_per_h" in g:
                sd = float(np.interp(m["wob_kN"], g["wob_kN"], g["rop_sd_m_per_h"]))
        rows.append({"compliance": m["compliance"], "run": m["run"], "step": m["step"],
                     "wob_kN": m["wob_kN"], "measured_rop_m_per_h": m["rop_m_per_h"],
                     "measured_ci_low_m_per_h": m["rop_ci_low_m_per_h"],
                     "measured_ci_high_m_per_h": m["rop_ci_high_m_per_h"],
                     "dem_rop_m_per_h": pred, "dem_sd_m_per_h": sd,
                     "residual_m_per_h": m["rop_m_per_h"] - pred})
    return pd.DataFrame(rows)


def _figure(cmp, predictions):
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    settings = sorted(set(cmp["compliance"].astype(str)) | set(predictions["compliance"]))
    for i, comp in enumerate(settings):
        g = cmp[cmp["compliance"].astype(str) == comp]
        if len(g):
            y = g["measured_rop_m_per_h"].to_numpy(float)
            err = np.vstack([y - g["measured_ci_low_m_per_h"],
                             g["measured_ci_high_m_per_h"] - y])
            ax.errorbar(g["wob_kN"], y, yerr=np.clip(err, 0, None), fmt="o", capsize=3,
                        color=f"C{i}", label=f"{comp} measured")
        p = predictions[predictions["compliance"] == comp].sort_values("wob_kN")
        if len(p):
            ax.plot(p["wob_kN"], p["rop_m_per_h"], "-", color=f"C{i}", label=f"{comp} DEM")
            if "rop_sd_m_per_h" in p and p["rop_sd_m_per_h"].notna().any():
                sd = p["rop_sd_m_per_h"].fillna(0.0)
                ax.fill_between(p["wob_kN"], p["rop_m_per_h"] - sd, p["rop_m_per_h"] + sd,
                                color=f"C{i}", alpha=0.15)
    ax.set_xlabel("WOB [kN]")
    ax.set_ylabel("ROP [m/h]")
    ax.legend(fontsize=8)
    return fig


def build(ctx) -> Section:
    path = ctx.config["dem"]["predictions"]
    if not path:
        return unavailable("dem", TITLE, "no DEM predictions configured: run the DEM sweep "
                           "(bitrock dem sweep) and give its rows (CSV, or its --json output) "
                           "or a table of compliance, wob_kN, rop_m_per_h with [dem] "
                           "predictions in the report configuration")
    curves = ctx.results.get("drilloff_curves")
    if curves is None:
        return unavailable("dem", TITLE, "no measured drill-off steps to compare the DEM "
                           "predictions with")
    pred = read_predictions(path, ctx.config["dem"]["cutters_sharing_wob"])
    s = Section("dem", TITLE)
    s.text(f"DEM predictions from {Path(path).name}: {len(pred)} rows over "
           f"{pred['compliance'].nunique()} setting(s); interpolated linearly in WOB at each "
           "measured step (no extrapolation).")
    s.table("dem_predictions", pred, "DEM ROP predictions as given")
    unmatched = sorted(set(pred["compliance"]) - set(curves["compliance"].astype(str)))
    if unmatched:
        s.text(f"DEM setting(s) {', '.join(unmatched)} match no measured compliance setting "
               f"({', '.join(sorted(set(curves['compliance'].astype(str))))}): shown in the "
               "figure, not compared.", "note")
    cmp = compare(curves, pred)
    s.table("dem_vs_measured", cmp, "Measured ROP per step against the DEM prediction")
    ok = cmp.dropna(subset=["residual_m_per_h"])
    if len(ok):
        err = ok.groupby("compliance")["residual_m_per_h"].agg(
            n="count", rmse_m_per_h=lambda r: float(np.sqrt(np.mean(r ** 2))),
            mae_m_per_h=lambda r: float(np.mean(np.abs(r))),
            bias_m_per_h="mean").reset_index()
        s.table("dem_error", err, "Error of the DEM ROP per setting (measured - DEM)")
    else:
        s.gap("no measured step lies within the WOB range of the DEM predictions of its "
              "setting")
    s.figure("dem_vs_measured", _figure(cmp, pred),
             "Measured ROP (points, intervals) and DEM ROP (lines, band: scatter over seeds)")
    return s
