"""Neighbour search: a cell list with a Verlet skin, and a brute-force reference.

The Verlet list holds every pair (i < j) whose centre distance is below
``r_i + r_j + skin``; `dem.engine.Simulation` rebuilds it when the largest
displacement since the last build exceeds half the skin (two particles moving
towards each other then still cannot meet unseen), carrying the shear history
of every surviving pair across the rebuild.
"""
from __future__ import annotations

import numpy as np

from .errors import DemError
from .kernels.build import build_pairs

__all__ = ["verlet_pairs", "brute_force_pairs", "touching_pairs"]


def _check(x_m, y_m, r_m):
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    y = np.ascontiguousarray(y_m, dtype=np.float64)
    r = np.ascontiguousarray(r_m, dtype=np.float64)
    if not (x.shape == y.shape == r.shape and x.ndim == 1):
        raise DemError(f"neighbour search: x_m, y_m, r_m must be 1-D of equal length, got "
                       f"{x.shape}, {y.shape}, {r.shape}")
    return x, y, r


def verlet_pairs(x_m, y_m, r_m, skin_m):
    """Pairs within ``r_i + r_j + skin`` by a cell list (cells of ``2 r_max + skin``).

    Parameters
    ----------
    x_m, y_m, r_m : array_like
        Centres and radii. [m]
    skin_m : float
        Verlet skin, >= 0. [m]

    Returns
    -------
    numpy.ndarray, shape (M, 2)
        Pairs (i, j), i < j, sorted by i then j. [-]
    """
    x, y, r = _check(x_m, y_m, r_m)
    if not (float(skin_m) >= 0):
        raise DemError(f"verlet_pairs: skin_m={skin_m!r} must be >= 0")
    _, pi, pj = build_pairs(x, y, r, float(skin_m))
    return np.stack([pi, pj], axis=1)


def brute_force_pairs(x_m, y_m, r_m, skin_m):
    """The same pairs as `verlet_pairs` by an O(N^2) NumPy reference. [-]"""
    x, y, r = _check(x_m, y_m, r_m)
    i, j = np.triu_indices(x.size, k=1)
    lim = r[i] + r[j] + float(skin_m)
    keep = (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 < lim * lim
    return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)


def touching_pairs(x_m, y_m, r_m, gap_ratio=1e-3):
    """Pairs whose gap ``d - (r_i + r_j)`` is at most ``gap_ratio (r_i + r_j)``
    (overlapping pairs included).

    Parameters
    ----------
    x_m, y_m, r_m : array_like
        Centres and radii. [m]
    gap_ratio : float
        Largest gap as a fraction of ``r_i + r_j``, >= 0. [-]

    Returns
    -------
    numpy.ndarray, shape (M, 2)
        Pairs (i, j), i < j. [-]
    """
    x, y, r = _check(x_m, y_m, r_m)
    g = float(gap_ratio)
    if not (g >= 0):
        raise DemError(f"touching_pairs: gap_ratio={gap_ratio!r} must be >= 0")
    if x.size < 2:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = verlet_pairs(x, y, r, 2.0 * float(r.max()) * g)
    i, j = pairs[:, 0], pairs[:, 1]
    dx, dy = x[j] - x[i], y[j] - y[i]
    d = np.sqrt(dx * dx + dy * dy)  # not hypot: see dem.exactness
    return pairs[d <= (r[i] + r[j]) * (1.0 + g)]
