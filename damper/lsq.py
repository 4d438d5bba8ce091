"""Small least-squares kernels used on every record (normal equations, column-scaled).

``numpy.linalg.lstsq`` (SVD) costs milliseconds per call on a 20,000 x 7 design; the
designs here are well conditioned once their columns are scaled to unit norm, so the
normal equations are accurate to ~1e-12 and an order of magnitude faster.
"""
from __future__ import annotations

import numpy as np

__all__ = ["lstsq", "batched_lstsq"]


def lstsq(design, y):
    """Least-squares coefficients of ``y ~ design`` (``y`` may have several columns).

    Parameters
    ----------
    design : ndarray, shape (n, k)
        Regressors. [-]
    y : ndarray, shape (n,) or (n, m)
        Responses. [-]
    """
    scale = np.sqrt(np.einsum("ij,ij->j", design, design))
    scale[scale == 0] = 1.0
    a = design / scale
    coef = np.linalg.solve(a.T @ a, a.T @ y)
    return coef / (scale[:, None] if coef.ndim == 2 else scale)


def batched_lstsq(columns, y, labels, n_groups):
    """Per-group least squares through the normal equations, all groups at once.

    Parameters
    ----------
    columns : sequence of ndarray, each shape (n,), or the number 1.0
        Regressors; ``1.0`` stands for a constant column of ones (its products are the
        other columns themselves, so they are not formed). [-]
    y : ndarray, shape (n,), or sequence of such arrays
        Response, or several responses sharing the regressors (the per-group normal matrix
        is then built and factorised once). [-]
    labels : ndarray of int, shape (n,)
        Group of each observation (0 .. n_groups-1). [-]
    n_groups : int
        Number of groups. [-]

    Returns
    -------
    ndarray, shape (n_groups, k), or a list of them (one per response)
    """
    several = not (isinstance(y, np.ndarray) and y.ndim == 1)
    ys = list(y) if several else [y]
    k = len(columns)
    g = np.empty((n_groups, k, k))
    r = np.empty((n_groups, k, len(ys)))
    one = [isinstance(c, float) and c == 1.0 for c in columns]

    def product(i, a):  # columns[i] * a, where 1 * a is a itself (bit for bit)
        return a if one[i] else columns[i] * a

    for i in range(k):
        for m, yy in enumerate(ys):
            r[:, i, m] = np.bincount(labels, product(i, yy), minlength=n_groups)
        for j in range(i, k):
            if one[i] and one[j]:  # a sum of ones: the (exact) count
                w = None
            else:
                w = product(j, columns[i]) if one[j] else product(i, columns[j])
            g[:, i, j] = g[:, j, i] = np.bincount(labels, w, minlength=n_groups)
    coef = np.linalg.solve(g, r)
    return [coef[..., m] for m in range(len(ys))] if several else coef[..., 0]
