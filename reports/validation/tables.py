"""Drill-off campaigns -> one table of steps with everything recorded about them.

`campaign_step_table` analyses every drill-off log of a campaign with
`labdata.analysis.analyse_drilloff` and adds, per step, what the loop needs
beyond the analysis's columns: the log's metadata (``ucs_mpa, cutters,
rated_rpm``... and any extra key), the mean over the step's fit window of
every extra numeric channel (``bhp_psi, flow_gpm, spp_psi`` and whatever else
the file carried), the run order and the cumulative depth drilled before the
step (the bit's wear state).
"""
from __future__ import annotations

import re

import numpy as np
import pandas as pd

from labdata.analysis import analyse_drilloff
from labdata.errors import InputError

__all__ = ["campaign_step_table", "wob_windows", "natural_key"]

_ANALYSED_CHANNELS = {"time_s", "depth_mm", "wob_kN", "rpm", "torque_Nm", "vibration_mm",
                      "rop_m_per_h"}


def natural_key(s):
    """Sort key that orders ``run-2`` before ``run-10``."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(s))]


def wob_windows(log, fraction=0.5, trim_fraction=0.15):
    """Fit window of a one-step log: where WOB exceeds a fraction of its top level.

    A fast alternative to change-point detection for the lab's one-step runs.

    Parameters
    ----------
    log : DrillOffLog
        The record.
    fraction : float
        On-bottom threshold as a fraction of the 99th-percentile WOB. [-]
    trim_fraction : float
        Fraction dropped at both ends of the on-bottom span (transients). [-]

    Returns
    -------
    list of (float, float)
        One ``(t_start_s, t_end_s)`` window. [s]
    """
    t = log.data["time_s"].to_numpy(float)
    w = log.data["wob_kN"].to_numpy(float)
    on = np.flatnonzero(w > fraction * np.nanpercentile(w, 99))
    if on.size < 10:
        raise InputError(f"{log.source}: channel 'wob_kN' has no on-bottom part above "
                         f"{fraction:.0%} of its top level")
    a, b = t[on[0]], t[on[-1]]
    return [(a + trim_fraction * (b - a), b - trim_fraction * (b - a))]


def campaign_step_table(records, windows="detect", order=None, **analyse_kwargs):
    """Analyse drill-off logs and join their steps into one table.

    Parameters
    ----------
    records : list of DrillOffLog
        The campaign's drill-off logs (other kinds are skipped).
    windows : {"detect", "wob"}
        Step windows: change-point detection (any log), or the fast WOB-threshold
        window of `wob_windows` (one-step logs only).
    order : list of str, optional
        Run names in drilling order; default ``meta["order"]`` when every log has
        it, else the natural order of the run names.
    **analyse_kwargs
        Passed to `labdata.analysis.analyse_drilloff`.

    Returns
    -------
    pandas.DataFrame
        The analysis's step columns plus metadata, mean extra channels,
        ``run_order`` and ``cum_depth_m`` [m] (depth drilled before the step).

    Raises
    ------
    InputError
        No drill-off log, a run named twice in ``order``, or a log without a run.
    """
    logs = [r for r in records if getattr(r, "kind", "drilloff") == "drilloff"
            and hasattr(r, "data")]
    if not logs:
        raise InputError("campaign_step_table: no drill-off log among the records")
    if windows not in ("detect", "wob"):
        raise InputError(f"windows: expected 'detect' or 'wob', got {windows!r}")
    names = [str(r.meta.get("run", r.source)) for r in logs]
    if order is None:
        if all("order" in r.meta for r in logs):
            order = [n for _, n in sorted(zip([float(r.meta["order"]) for r in logs], names))]
        else:
            order = sorted(names, key=natural_key)
    rank = {}
    for i, n in enumerate(order):
        if n in rank:
            raise InputError(f"order: run {n!r} is listed twice")
        rank[n] = i + 1
    frames = []
    for rec, name in zip(logs, names):
        if name not in rank:
            raise InputError(f"order: run {name!r} of {rec.source} is not in the given order")
        kw = dict(analyse_kwargs)
        if windows == "wob":
            kw["steps"] = wob_windows(rec)
        res = analyse_drilloff(rec, **kw)
        st = res.steps.copy()
        st["run"] = name
        df = rec.data
        t = df["time_s"].to_numpy(float)
        for col in df.columns:
            if col in _ANALYSED_CHANNELS or col in st.columns:
                continue
            if not pd.api.types.is_numeric_dtype(df[col]):
                continue
            v = df[col].to_numpy(float)
            means = []
            for a, b in zip(st["fit_start_s"], st["fit_end_s"]):
                sel = (t >= a) & (t <= b) & np.isfinite(v)
                means.append(float(np.median(v[sel])) if sel.any() else np.nan)
            st[col] = means
        for k, v in rec.meta.items():
            if k in st.columns or k in ("run",):
                continue
            if isinstance(v, (int, float, str, bool)) and not isinstance(v, bool):
                st[k] = v
        st["run_order"] = rank[name]
        # depth drilled in each step: its ROP x duration, scaled so that the run's steps add
        # up to the depth range the LVDT saw (the fit windows are trimmed, the bit is not)
        z = df["depth_mm"].to_numpy(float)
        z = z[np.isfinite(z)]
        total_m = float(np.percentile(z, 99.5) - np.percentile(z, 0.5)) * 1e-3
        share = st["rop_m_per_h"].to_numpy(float) * \
            (st["t_end_s"] - st["t_start_s"]).to_numpy(float)
        st["drilled_m"] = total_m * share / share.sum() if share.sum() > 0 else 0.0
        frames.append(st)
    table = pd.concat(frames, ignore_index=True)
    table = table.sort_values(["run_order", "step"], kind="stable").reset_index(drop=True)
    drilled = table["drilled_m"].to_numpy(float)
    table["cum_depth_m"] = np.concatenate([[0.0], np.cumsum(drilled)[:-1]])
    return table
