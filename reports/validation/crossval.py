"""Held-out error: grouped folds, cross-validated predictions, errors with intervals.

Folds hold out whole groups (a run, a test series) so that a model is never
scored on a step of a run it was fitted on: leave-one-group-out when there are
at most `LOGO_MAX_GROUPS` groups, else grouped K-fold with a seeded shuffle.
Error intervals come from a bootstrap over the held-out groups (the groups,
not the rows, are the independent units).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labdata.errors import InputError

__all__ = ["make_folds", "cv_predict", "working_residual", "error_metrics", "ErrorSummary",
           "bootstrap_errors", "LOGO_MAX_GROUPS"]

LOGO_MAX_GROUPS = 30


def make_folds(groups, n_folds=None, seed=0):
    """Test-index arrays holding out whole groups.

    Parameters
    ----------
    groups : array_like
        Group label of each row (e.g. the run).
    n_folds : int, optional
        Number of folds; default leave-one-group-out up to `LOGO_MAX_GROUPS`
        groups, else 10.
    seed : int
        Seed of the group shuffle for K-fold.

    Returns
    -------
    list of numpy.ndarray
        Row indices of each held-out fold.
    """
    g = np.asarray([str(v) for v in groups], dtype=object)
    uniq = np.array(sorted(set(g)), dtype=object)
    if len(uniq) < 3:
        raise InputError(f"cross-validation needs at least 3 groups (runs); got {len(uniq)}")
    if n_folds is None:
        n_folds = len(uniq) if len(uniq) <= LOGO_MAX_GROUPS else 10
    n_folds = int(min(max(n_folds, 2), len(uniq)))
    order = np.random.default_rng(seed).permutation(len(uniq))
    fold_of = {uniq[j]: i % n_folds for i, j in enumerate(order)}
    which = np.array([fold_of[v] for v in g])
    return [np.flatnonzero(which == k) for k in range(n_folds)]


def working_residual(y, pred, transform):
    """Residual on the model's working scale (log for the ROM)."""
    y = np.asarray(y, float)
    pred = np.asarray(pred, float)
    if transform == "log":
        return np.log(y) - np.log(np.maximum(pred, 1e-12))
    return y - pred


def cv_predict(model, table, folds, start=None):
    """Held-out predictions: each fold predicted by the model fitted on the others.

    ``start`` (the full-data solution) is passed to models that accept it
    (``supports_start``), so each fold is one local solve.

    Returns
    -------
    numpy.ndarray
        Prediction for every row (target units).
    """
    if hasattr(model, "cv_predict"):
        return model.cv_predict(table, folds, start)
    pred = np.full(len(table), np.nan)
    for test in folds:
        train = np.setdiff1d(np.arange(len(table)), test)
        sub = table.iloc[train].reset_index(drop=True)
        fit = model.fit(sub, start=start) if getattr(model, "supports_start", False) and \
            start is not None else model.fit(sub)
        pred[test] = fit.predict(table.iloc[test].reset_index(drop=True))
    return pred


def error_metrics(y, pred) -> dict:
    """RMSE, MAE and maximum absolute error (target units)."""
    e = np.asarray(y, float) - np.asarray(pred, float)
    return {"rmse": float(np.sqrt(np.mean(e ** 2))), "mae": float(np.mean(np.abs(e))),
            "max": float(np.max(np.abs(e)))}


@dataclass
class ErrorSummary:
    """Held-out errors with bootstrap intervals (target units)."""

    rmse: float
    mae: float
    max: float
    rmse_ci: tuple
    mae_ci: tuple
    max_ci: tuple

    def to_dict(self):
        return {"rmse": self.rmse, "mae": self.mae, "max": self.max,
                "rmse_ci": list(self.rmse_ci), "mae_ci": list(self.mae_ci),
                "max_ci": list(self.max_ci)}


def bootstrap_errors(y, pred, groups, n_boot=500, confidence=0.95, seed=0) -> ErrorSummary:
    """Errors of held-out predictions with a group bootstrap interval.

    Parameters
    ----------
    y, pred : array_like
        Measured and held-out predicted values (same units).
    groups : array_like
        Group of each row; groups are resampled with replacement.
    n_boot : int
        Bootstrap resamples.
    confidence : float
        Interval level. [-]
    seed : int
        Seed of the resampling.
    """
    y = np.asarray(y, float)
    pred = np.asarray(pred, float)
    e = y - pred
    g = np.asarray([str(v) for v in groups], dtype=object)
    uniq = sorted(set(g))
    rows = [np.flatnonzero(g == u) for u in uniq]
    rng = np.random.default_rng(seed)
    # per-group sums make one resample a few array operations
    se2 = np.array([np.sum(e[r] ** 2) for r in rows])
    sab = np.array([np.sum(np.abs(e[r])) for r in rows])
    mx = np.array([np.max(np.abs(e[r])) for r in rows])
    cnt = np.array([len(r) for r in rows], float)
    pick = rng.integers(0, len(rows), (n_boot, len(rows)))
    nn = cnt[pick].sum(axis=1)
    stats_ = np.column_stack([np.sqrt(se2[pick].sum(axis=1) / nn), sab[pick].sum(axis=1) / nn,
                              mx[pick].max(axis=1)])
    lo, hi = 50 * (1 - confidence), 50 * (1 + confidence)
    q = np.percentile(stats_, [lo, hi], axis=0)
    m = error_metrics(y, pred)
    return ErrorSummary(m["rmse"], m["mae"], m["max"], (float(q[0, 0]), float(q[1, 0])),
                        (float(q[0, 1]), float(q[1, 1])), (float(q[0, 2]), float(q[1, 2])))
