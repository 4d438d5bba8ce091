"""Small least-squares kernels used on every record (normal equations, column-scaled).

``numpy.linalg.lstsq`` (SVD) costs milliseconds per call on a 20,000 x 7 design; the
designs here are well conditioned once their columns are scaled to unit norm, so the
normal equations are accurate to ~1e-12 and an order of magnitude faster
(``tests/damper/test_kernels.py`` compares them with ``numpy.linalg.lstsq``).
"""
from __future__ import annotations

import numpy as np

from .numba_kernels import harmonic_normal_equations, label_sums, range_sums, solve_small

__all__ = ["lstsq", "solve_normal", "batched_lstsq", "range_lstsq"]


def lstsq(design, y):
    """Least-squares coefficients of ``y ~ design`` (``y`` may have several columns).

    Parameters
    ----------
    design : ndarray, shape (n, k)
        Regressors. [-]
    y : ndarray, shape (n,) or (n, m)
        Responses. [-]
    """
    # the scaled normal equations from the unscaled products: scaling the Gram matrix and
    # the right-hand side afterwards is the same system as scaling the columns first
    # (equal up to rounding), without the pass that forms the scaled copy of the design
    return solve_normal(design.T @ design, design.T @ y)


def solve_normal(gram, rhs):
    """Solve normal equations ``gram b = rhs`` with the columns scaled to unit norm.

    Parameters
    ----------
    gram : ndarray, shape (k, k)
        ``X'X``. [-]
    rhs : ndarray, shape (k,) or (k, m)
        ``X'y``. [-]
    """
    scale = np.sqrt(np.diagonal(gram)).copy()
    scale[scale == 0] = 1.0
    two = rhs.ndim == 2
    coef = np.linalg.solve(gram / np.multiply.outer(scale, scale),
                           rhs / (scale[:, None] if two else scale))
    return coef / (scale[:, None] if two else scale)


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
    labels = np.asarray(labels)
    n_groups = int(n_groups)
    # the compiled sums index without bounds checks: a label outside the groups would be
    # summed into the wrong group (or written out of bounds) rather than refused
    if labels.size and (labels.min() < 0 or labels.max() >= n_groups):
        raise ValueError(f"batched_lstsq: labels must be in [0, {n_groups}), got "
                         f"[{labels.min()}, {labels.max()}]")
    return _grouped_lstsq(columns, y, lambda stack, pairs: label_sums(
        labels, stack, pairs, n_groups))


def range_lstsq(columns, y, bounds):
    """`batched_lstsq` with the groups given as ``[start, stop)`` rows of ``bounds`` into
    full-length columns (no gathering; the same numbers as gathering the samples and
    labelling them by row).

    Parameters
    ----------
    columns : sequence of ndarray, each shape (n,), or the number 1.0
        Regressors over the whole record. [-]
    y : ndarray, shape (n,), or sequence of such arrays
        Response(s) over the whole record. [-]
    bounds : ndarray of int, shape (g, 2)
        Sample range of each group. [samples]

    Returns
    -------
    ndarray, shape (g, k), or a list of them (one per response)
    """
    bounds = np.ascontiguousarray(bounds, dtype=np.int64)
    n = len(y) if isinstance(y, np.ndarray) and y.ndim == 1 else len(y[0])
    if bounds.size and (bounds[:, 0].min() < 0 or bounds[:, 1].max() > n
                        or (bounds[:, 1] < bounds[:, 0]).any()):
        raise ValueError(f"range_lstsq: bounds must satisfy 0 <= start <= stop <= {n}")
    several = not (isinstance(y, np.ndarray) and y.ndim == 1)
    if len(columns) == 3 and isinstance(columns[0], float) and columns[0] == 1.0 \
            and all(isinstance(c, np.ndarray) for c in columns[1:]):
        # [1, cos, sin], the common case: its sums in one pass per cycle (the same numbers)
        ys = np.stack(list(y)) if several else y[None, :]
        g, r = harmonic_normal_equations(bounds, columns[1], columns[2], ys)
        coef = solve_small(g, r)
        return [coef[..., m] for m in range(ys.shape[0])] if several else coef[..., 0]
    return _grouped_lstsq(columns, y, lambda stack, pairs: range_sums(bounds, stack, pairs))


def _grouped_lstsq(columns, y, sums_of):
    several = not (isinstance(y, np.ndarray) and y.ndim == 1)
    ys = list(y) if several else [y]
    k = len(columns)
    one = [isinstance(c, float) and c == 1.0 for c in columns]
    # every sum the normal equations need, in one pass (the numbers np.bincount(labels, a * b)
    # gives: 1 * a is a itself, and a sum of ones is the exact count)
    stack = [c for c, o in zip(columns, one) if not o] + ys
    # row of each regressor in the stack (-1: the constant)
    row = {i: (-1 if one[i] else sum(1 for j in range(i) if not one[j])) for i in range(k)}
    first_y = k - sum(one)
    pairs = []
    for i in range(k):
        for m in range(len(ys)):
            pairs.append((first_y + m, row[i]))
        for j in range(i, k):
            a, b = row[i], row[j]
            pairs.append((a, b) if a >= 0 and b >= 0 else (max(a, b), -1))
    sums = sums_of(np.stack(stack), np.array(pairs, dtype=np.int64))
    n_groups = sums.shape[0]
    g = np.empty((n_groups, k, k))
    r = np.empty((n_groups, k, len(ys)))
    q = 0
    for i in range(k):
        for m in range(len(ys)):
            r[:, i, m] = sums[:, q]
            q += 1
        for j in range(i, k):
            g[:, i, j] = g[:, j, i] = sums[:, q]
            q += 1
    coef = solve_small(g, r)  # numpy.linalg.solve(g, r), without its per-matrix set-up
    return [coef[..., m] for m in range(len(ys))] if several else coef[..., 0]
