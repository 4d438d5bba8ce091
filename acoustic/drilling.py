"""AE tied to the drilling runs: join per-run AE summaries to drill-off runs and regress.

The thesis plotted average event energy against WOB and ROP and event rate
against the compliance setting. `join_drilloff` joins the per-run AE summary
(`acoustic.analysis.summary_table`) to a table of drill-off runs (one row per
run, or per WOB step with a ``run`` column; e.g. the drill-off package's step
summaries) on the run id, and `join_by_time` counts the AE events of each drill-off step in
absolute time windows where both sides have clocks; `fit_ae_vs_drilling` fits, with statsmodels' formula
API, ordinary least squares of

- ``mean_energy_V2s ~ wob_kN + rop_m_per_h`` (energy vs WOB and ROP), and
- ``event_rate_per_s ~ C(compliance) + wob_kN`` (rate vs setting at given WOB),

and returns the statsmodels results objects (``summary()``, confidence
intervals, p-values). Runs whose event rate is censored by the DAQ's record cap
are left out of the rate fit by default (their rate is only a lower bound).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf

from labdata.errors import InputError

__all__ = ["join_drilloff", "join_by_time", "fit_ae_vs_drilling", "AEDrillingFit",
           "ENERGY_FORMULA", "RATE_FORMULA"]

ENERGY_FORMULA = "mean_energy_V2s ~ wob_kN + rop_m_per_h"
RATE_FORMULA = "event_rate_per_s ~ C(compliance) + wob_kN"


def join_drilloff(ae_summary: pd.DataFrame, drilloff: pd.DataFrame, on="run") -> pd.DataFrame:
    """Join per-run AE figures to drill-off runs.

    Parameters
    ----------
    ae_summary : pandas.DataFrame
        One row per run: ``run``, ``mean_energy_V2s``, ``event_rate_per_s``,
        ``event_rate_censored`` ...
    drilloff : pandas.DataFrame
        Drill-off runs or steps: ``run`` and e.g. ``compliance``, ``wob_kN``,
        ``rop_m_per_h``; several rows per run (WOB steps) are averaged (numeric columns)
        or must agree (text columns).
    on : str
        Join key. [-]

    Returns
    -------
    pandas.DataFrame
        One row per run found in both (inner join), AE columns first.

    Raises
    ------
    InputError
        A table without the key, or no run in common (the message lists a few of each).
    """
    for name, df in (("ae_summary", ae_summary), ("drilloff", drilloff)):
        if on not in df.columns:
            raise InputError(f"{name}: no {on!r} column to join on (columns: "
                             f"{', '.join(map(str, df.columns))})")
    d = drilloff.copy()
    d[on] = d[on].astype(str)
    if d[on].duplicated().any():
        num = d.select_dtypes("number").columns.tolist()
        txt = [c for c in d.columns if c not in num and c != on]
        for c in txt:
            bad = d.groupby(on)[c].nunique(dropna=False)
            if (bad > 1).any():
                raise InputError(f"drilloff: column {c!r} differs between the rows of run "
                                 f"{bad[bad > 1].index[0]!r}; cannot reduce to one row per run")
        agg = {c: "mean" for c in num} | {c: "first" for c in txt}
        d = d.groupby(on, as_index=False).agg(agg)
    a = ae_summary.copy()
    a[on] = a[on].astype(str)
    dup = [c for c in d.columns if c in a.columns and c != on]
    out = a.merge(d.drop(columns=dup), on=on, how="inner")
    if out.empty:
        raise InputError(f"no run in common between the AE summary "
                         f"({', '.join(a[on].head(4))}...) and the drill-off runs "
                         f"({', '.join(d[on].head(4))}...)")
    return out


def join_by_time(events: pd.DataFrame, steps: pd.DataFrame, steps_origin_ns=None,
                 exclude_noise=True) -> pd.DataFrame:
    """AE events per drill-off step by absolute time windows (both sides with clocks).

    Parameters
    ----------
    events : pandas.DataFrame
        AE events with ``first_arrival_abs_ns`` (ns since 1970, UTC; from
        `acoustic.analysis.analyse_run`), ``energy_V2s`` and optionally ``noise``,
        ``clipped``.
    steps : pandas.DataFrame
        Drill-off steps or intervals: ``start_ns``/``end_ns`` (absolute), or
        ``t_start_s``/``t_end_s`` on a clock whose zero is ``steps_origin_ns``.
    steps_origin_ns : int, optional
        Absolute time of the steps' zero (ns since 1970, UTC). [ns]
    exclude_noise : bool
        Leave events marked ``noise`` out.

    Returns
    -------
    pandas.DataFrame
        ``steps`` with ``start_ns``, ``end_ns``, ``ae_events`` (first arrival in
        ``[start, end)``), ``ae_event_rate_per_s`` and ``ae_mean_energy_V2s`` (clipped
        events left out; NaN without events).

    Raises
    ------
    InputError
        Steps without absolute times and no ``steps_origin_ns``, events without
        ``first_arrival_abs_ns``, a window whose end is not after its start.
    """
    if "first_arrival_abs_ns" not in events:
        raise InputError("join_by_time: the AE events have no first_arrival_abs_ns column "
                         "(absolute times come from acoustic.analysis.analyse_run)")
    st = steps.copy()
    if not {"start_ns", "end_ns"} <= set(st.columns):
        if steps_origin_ns is None or not {"t_start_s", "t_end_s"} <= set(st.columns):
            raise InputError("join_by_time: the steps need start_ns/end_ns (absolute) or "
                             "t_start_s/t_end_s with steps_origin_ns (their clock's zero)")
        st["start_ns"] = int(steps_origin_ns) + np.rint(st["t_start_s"] * 1e9).astype(np.int64)
        st["end_ns"] = int(steps_origin_ns) + np.rint(st["t_end_s"] * 1e9).astype(np.int64)
    if (st["end_ns"] <= st["start_ns"]).any():
        i = int(np.flatnonzero((st["end_ns"] <= st["start_ns"]).to_numpy())[0])
        raise InputError(f"join_by_time: step row {i} ends before it starts")
    ev = events
    if exclude_noise and "noise" in ev:
        ev = ev[~ev["noise"].astype(bool)]
    t = ev["first_arrival_abs_ns"].to_numpy(dtype=np.int64)
    e = ev["energy_V2s"].to_numpy(dtype=float)
    ok = ~ev["clipped"].to_numpy(bool) if "clipped" in ev else np.ones(len(ev), bool)
    n, rate, mean_e = [], [], []
    for a, b in zip(st["start_ns"], st["end_ns"]):
        sel = (t >= a) & (t < b)
        n.append(int(sel.sum()))
        rate.append(sel.sum() / ((b - a) * 1e-9))
        mean_e.append(float(e[sel & ok].mean()) if (sel & ok).any() else np.nan)
    st["ae_events"], st["ae_event_rate_per_s"], st["ae_mean_energy_V2s"] = n, rate, mean_e
    return st


@dataclass
class AEDrillingFit:
    """Regressions of AE figures on drilling parameters.

    Attributes
    ----------
    data : pandas.DataFrame
        The joined table the fits used.
    energy : statsmodels RegressionResults
        Fit of `ENERGY_FORMULA` (or the formula given).
    rate : statsmodels RegressionResults or None
        Fit of `RATE_FORMULA` over uncensored runs; None when too few runs remain.
    excluded_censored : list of str
        Runs left out of the rate fit (capped).
    """

    data: pd.DataFrame
    energy: object
    rate: object
    excluded_censored: list

    def to_dict(self) -> dict:
        def one(res):
            if res is None:
                return None
            return {"formula": res.model.formula, "nobs": int(res.nobs),
                    "rsquared": float(res.rsquared), "params": res.params.to_dict(),
                    "bse": res.bse.to_dict(), "pvalues": res.pvalues.to_dict()}
        return {"energy": one(self.energy), "rate": one(self.rate),
                "excluded_censored": self.excluded_censored}


def fit_ae_vs_drilling(joined: pd.DataFrame, energy_formula=ENERGY_FORMULA,
                       rate_formula=RATE_FORMULA, drop_censored=True) -> AEDrillingFit:
    """OLS fits of energy vs WOB and ROP and event rate vs compliance (statsmodels).

    Parameters
    ----------
    joined : pandas.DataFrame
        From `join_drilloff`.
    energy_formula, rate_formula : str
        Patsy formulas (statsmodels formula API).
    drop_censored : bool
        Leave runs with ``event_rate_censored`` out of the rate fit.

    Returns
    -------
    AEDrillingFit

    Raises
    ------
    InputError
        Fewer runs than the energy model has parameters plus one, or missing columns.
    """
    df = joined.copy()
    for c in ("mean_energy_V2s", "event_rate_per_s"):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce")
    try:
        energy_model = smf.ols(energy_formula, data=df.dropna(subset=["mean_energy_V2s"]))
    except Exception as exc:  # patsy names the missing column
        raise InputError(f"energy_formula {energy_formula!r}: {exc}") from None
    if energy_model.nobs <= energy_model.exog.shape[1]:
        raise InputError(f"energy fit: {int(energy_model.nobs)} runs for "
                         f"{energy_model.exog.shape[1]} parameters; need more runs")
    energy = energy_model.fit()
    censored = (df["event_rate_censored"].astype(bool) if "event_rate_censored" in df
                else pd.Series(False, index=df.index))
    excluded = df.loc[censored, "run"].astype(str).tolist() if drop_censored else []
    rdf = df[~censored] if drop_censored else df
    rate = None
    try:
        rate_model = smf.ols(rate_formula, data=rdf.dropna(subset=["event_rate_per_s"]))
        if rate_model.nobs > rate_model.exog.shape[1] and np.linalg.matrix_rank(
                rate_model.exog) == rate_model.exog.shape[1]:
            rate = rate_model.fit()
    except Exception as exc:
        raise InputError(f"rate_formula {rate_formula!r}: {exc}") from None
    return AEDrillingFit(df, energy, rate, excluded)
