"""Ordinary least squares with cluster-robust (CRV1) covariance, the statsmodels way, fast.

Every record runs two such fits (the joint estimator and the restoring-force diagnostic) on a
few thousand rows. ``statsmodels.OLS(...).fit(cov_type="cluster")`` spends milliseconds per
fit on data handling, constant detection and the results machinery; `cluster_ols` computes
the same numbers from plain arrays in a fraction of that, and `ClusterOLS.statsmodels`
builds the genuine statsmodels results object only when someone asks for it (its
``summary()``, ``f_test`` ...). `statsmodels_cluster_ols` is that reference path; the tests
check that both agree to 1e-10.

Notes
-----
Coefficients ``b`` from the column-scaled normal equations plus one step of iterative
refinement (accurate to ~1e-14 on these well-conditioned designs, like a QR solve);
``(X'X)^-1`` as statsmodels' ``normalized_cov_params``. With residuals ``e`` and cluster
score sums ``s_g = sum_{i in g} x_i e_i``, the CRV1 covariance is

``V = G/(G-1) (n-1)/(n-k) (X'X)^-1 (sum_g s_g s_g') (X'X)^-1``

(statsmodels' ``use_correction=True``), inference with ``t(G - 1)`` (``df_resid_inference``).
R² is centred (the design carries a constant column).

References
----------
Cameron, A. C. and Miller, D. L. (2015). A practitioner's guide to cluster-robust inference.
J. Human Resources 50(2), 317-372.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import special, stats

from .numba_kernels import group_score_sums

__all__ = ["ClusterOLS", "cluster_ols", "statsmodels_cluster_ols"]


@lru_cache(maxsize=512)
def _t_ppf(p, df):
    return float(stats.t.ppf(p, df))


class ClusterOLS:
    """Result of `cluster_ols` (attribute names as statsmodels' ``RegressionResults``).

    Attributes
    ----------
    params, bse, tvalues, pvalues : ndarray
        Coefficients, cluster-robust standard errors, t statistics, two-sided p-values.
    cov_params_default : ndarray
        Cluster-robust covariance of the coefficients.
    normalized_cov_params : ndarray
        ``(X'X)^-1``.
    nobs, df_resid, df_resid_inference : float
        Observations, ``n - k`` and ``G - 1``.
    rsquared, ssr, mse_resid : float
        Centred R², residual sum of squares, ``ssr / df_resid``.
    """

    def __init__(self, y, design, groups, params, normalized_cov, cov, n_groups, ssr, tss):
        self._y, self._design, self._groups = y, design, groups
        self.params = params
        self.normalized_cov_params = normalized_cov
        self.cov_params_default = cov
        self.nobs = float(len(y))
        self.df_resid = float(len(y) - design.shape[1])
        self.df_resid_inference = n_groups - 1
        self.ssr = float(ssr)
        self.mse_resid = self.ssr / self.df_resid
        self.rsquared = 1.0 - self.ssr / tss if tss > 0 else np.nan
        self.bse = np.sqrt(np.diag(cov))
        with np.errstate(divide="ignore", invalid="ignore"):
            self.tvalues = params / self.bse
        # stats.t.sf(|t|, df) is special.stdtr(df, -|t|); the direct call skips the
        # distribution machinery's argument handling (a tenth of a millisecond)
        self.pvalues = 2 * special.stdtr(self.df_resid_inference, -np.abs(self.tvalues))
        self._sm = None

    def conf_int(self, alpha=0.05):
        """t intervals ``params +- t(1 - alpha/2, G-1) bse``, shape (k, 2)."""
        q = _t_ppf(1 - alpha / 2, self.df_resid_inference)
        return np.column_stack([self.params - q * self.bse, self.params + q * self.bse])

    @property
    def statsmodels(self):
        """The same fit as a statsmodels results object (built on first access)."""
        if self._sm is None:
            self._sm = statsmodels_cluster_ols(self._y, self._design, self._groups)
        return self._sm


def cluster_ols(y, design, groups) -> ClusterOLS:
    """OLS of ``y`` on ``design`` with covariance clustered by ``groups``.

    Parameters
    ----------
    y : ndarray, shape (n,)
        Response. [any]
    design : ndarray, shape (n, k)
        Regressors; one column must be the constant. [any]
    groups : ndarray of int, shape (n,)
        Cluster label of each row, ``0 .. G-1``. [-]

    Returns
    -------
    ClusterOLS
    """
    y = np.asarray(y, float)
    design = np.asarray(design, float)
    groups = np.asarray(groups)
    # column scaling applied to the Gram matrix rather than to a copy of the design: the
    # same scaled system (up to rounding), one pass over the data less
    gram = design.T @ design
    scale = np.sqrt(np.diagonal(gram)).copy()
    scale[scale == 0] = 1.0
    gram_inv = np.linalg.inv(gram / np.multiply.outer(scale, scale))
    coef = gram_inv @ ((design.T @ y) / scale)
    resid = y - design @ (coef / scale)
    coef = coef + gram_inv @ ((design.T @ resid) / scale)  # one refinement step: QR accuracy
    params = coef / scale
    resid = y - design @ params
    normalized_cov = gram_inv / np.multiply.outer(scale, scale)
    n_groups = int(groups.max()) + 1 if len(groups) else 0
    # cluster score sums s_g in one pass (the numbers np.bincount(groups, design[:, j] *
    # resid) gives column by column); a cluster label with no rows does not count
    if groups.dtype.kind in "iu" and len(groups) and groups.min() >= 0:
        sums, counts = group_score_sums(groups, np.ascontiguousarray(design), resid, n_groups)
    else:
        scores = np.multiply(design.T, resid, order="C")
        sums = np.empty((n_groups, design.shape[1]))
        for j in range(design.shape[1]):
            sums[:, j] = np.bincount(groups, scores[j], minlength=n_groups)
        counts = np.bincount(groups, minlength=n_groups)
    n_groups = int(np.count_nonzero(counts))
    meat = sums.T @ sums
    n, k = design.shape
    cov = normalized_cov @ meat @ normalized_cov.T
    cov *= n_groups / (n_groups - 1.0) * ((n - 1.0) / float(n - k))
    ssr = float(resid @ resid)
    yc = y - y.mean()
    return ClusterOLS(y, design, groups, params, normalized_cov, cov, n_groups, ssr,
                      float(yc @ yc))


def statsmodels_cluster_ols(y, design, groups):
    """The reference path: ``sm.OLS(y, design).fit(method="qr", cov_type="cluster", ...)``."""
    import statsmodels.api as sm
    return sm.OLS(y, design).fit(method="qr", cov_type="cluster", cov_kwds={"groups": groups},
                                 use_t=True)
