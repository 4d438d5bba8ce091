"""Residual analysis: is there structure left that the model does not explain?

`residual_structure` runs, on the residuals of a fitted model, the standard
diagnostics of regression (all from statsmodels): a trend and a curvature
against every numeric variable and the run order (OLS t tests), differences
between groups of every categorical variable (one-way ANOVA), heteroscedasticity
(Breusch-Pagan against the fitted values) and autocorrelation along the run
order (Durbin-Watson statistic and Ljung-Box test). The p-values are not
corrected here; they describe, and the loop decides with held-out error and
Holm-corrected nested tests (`reports.validation.loop`).

References
----------
Breusch, T. S., Pagan, A. R. (1979). A simple test for heteroscedasticity and random
coefficient variation. Econometrica 47(5), 1287-1294. https://doi.org/10.2307/1911963
Ljung, G. M., Box, G. E. P. (1978). On a measure of lack of fit in time series models.
Biometrika 65(2), 297-303. https://doi.org/10.1093/biomet/65.2.297
"""
from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import statsmodels.api as sm
from statsmodels.stats.diagnostic import acorr_ljungbox, het_breuschpagan
from statsmodels.stats.stattools import durbin_watson

from labdata.errors import InputError

__all__ = ["residual_structure", "STRUCTURE_COLUMNS"]

STRUCTURE_COLUMNS = ("test", "variable", "statistic", "p_value", "detail")


def _ols_p(r, cols):
    x = sm.add_constant(np.column_stack(cols), has_constant="add")
    res = sm.OLS(r, x).fit()
    return float(res.tvalues[-1]), float(res.pvalues[-1])


def residual_structure(resid, table, fitted=None, order=None, variables=None,
                       groups=None) -> pd.DataFrame:
    """Tests for structure in residuals.

    Parameters
    ----------
    resid : array_like
        Residuals (working scale of the model, e.g. log ROP). [-]
    table : pandas.DataFrame
        The rows the residuals belong to.
    fitted : array_like, optional
        Fitted values (for Breusch-Pagan); default: no heteroscedasticity test.
    order : array_like, optional
        Run order of the rows (trend, Durbin-Watson, Ljung-Box); default the row order.
    variables : list of str, optional
        Numeric columns to test trend and curvature against; default every numeric
        column that varies.
    groups : list of str, optional
        Categorical columns for the ANOVA; default the non-numeric columns with
        2 to n/2 levels.

    Returns
    -------
    pandas.DataFrame
        One row per test: ``test, variable, statistic, p_value, detail``.

    Raises
    ------
    InputError
        Fewer than 5 residuals, or a residual count that does not match the table.
    """
    r = np.asarray(resid, float)
    n = len(r)
    if n != len(table):
        raise InputError(f"residual_structure: {n} residuals for {len(table)} table rows")
    if n < 5:
        raise InputError(f"residual_structure: {n} residuals; need at least 5")
    rows = []
    ordv = np.arange(n, dtype=float) if order is None else np.asarray(order, float)
    if variables is None:
        variables = [c for c in table.columns if pd.api.types.is_numeric_dtype(table[c])
                     and not pd.api.types.is_bool_dtype(table[c])
                     and np.all(np.isfinite(table[c].to_numpy(float)))
                     and np.std(table[c].to_numpy(float)) > 0]
    tests = [("run_order", ordv)] + [(c, table[c].to_numpy(float)) for c in variables]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, v in tests:
            if np.std(v) == 0:
                continue
            z = (v - v.mean()) / v.std()
            t, p = _ols_p(r, [z])
            rows.append(("trend", name, t, p, "OLS slope of residual on the variable"))
            if len(np.unique(v)) >= 3:
                t2, p2 = _ols_p(r, [z, z * z])
                rows.append(("curvature", name, t2, p2, "quadratic term given the slope"))
        if groups is None:
            groups = [c for c in table.columns if not pd.api.types.is_numeric_dtype(table[c])
                      and 2 <= table[c].nunique() <= n // 2]
        for g in groups:
            lev = pd.Categorical(table[g].astype(str))
            dummies = pd.get_dummies(lev, drop_first=True).to_numpy(float)
            if dummies.shape[1] == 0:
                continue
            res = sm.OLS(r, sm.add_constant(dummies, has_constant="add")).fit()
            rows.append(("anova", g, float(res.fvalue), float(res.f_pvalue),
                         f"one-way ANOVA over {lev.categories.size} levels"))
        if fitted is not None:
            f = np.asarray(fitted, float)
            if np.std(f) > 0:
                lm, lm_p, _, _ = het_breuschpagan(r, sm.add_constant(f, has_constant="add"))
                rows.append(("breusch_pagan", "fitted", float(lm), float(lm_p),
                             "LM test of residual variance against the fitted values"))
        ro = r[np.argsort(ordv, kind="stable")]
        rows.append(("durbin_watson", "run_order", float(durbin_watson(ro)), np.nan,
                     "2 = no lag-1 autocorrelation; < 1 or > 3 is strong"))
        lags = max(1, min(5, n // 4))
        lb = acorr_ljungbox(ro, lags=[lags])
        rows.append(("ljung_box", "run_order", float(lb["lb_stat"].iloc[0]),
                     float(lb["lb_pvalue"].iloc[0]), f"lags {lags}"))
    return pd.DataFrame(rows, columns=list(STRUCTURE_COLUMNS))
