"""Cleaning: deletion of loose particles and detached clusters near the cutter.

In PFC2D cutting models, particles cut loose pile up in front of the cutter
and, unlike real cuttings carried away by the mud, keep loading it. A
`Cleaning` deletes them: in a half-disc zone above the cutter's lowest point, each
cluster of particles held together by intact bonds (a single unbonded
particle is a cluster of one), other than the rock body (the largest
cluster), is deleted when it has at most ``level`` contacts with particles
outside itself, wall contacts (the cutter) included. Level 1 (the thesis's
choice, DOMAIN.md section 6) deletes a particle left with one contact; levels
2 and 3 clean more aggressively.
Deleted clusters are recorded as fragments with their solid area, so the
removed volume from deleted particles can be compared with the cutter-path
estimate and their sizes with sieve results.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..errors import DemError

__all__ = ["Cleaning", "clusters", "external_contacts", "segment_distance"]


def clusters(n, bond_i, bond_j):
    """Connected clusters of the intact-bond graph.

    Parameters
    ----------
    n : int
        Number of particles. [-]
    bond_i, bond_j : array_like of int
        Intact bonds. [-]

    Returns
    -------
    labels : ndarray of int, shape (n,)
        Cluster label of each particle. [-]
    main : int
        Label of the largest cluster (the rock body). [-]
    """
    i = np.asarray(bond_i, np.int64)
    j = np.asarray(bond_j, np.int64)
    g = coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    return lab, int(np.argmax(np.bincount(lab)))


def external_contacts(labels, contact_i, contact_j):
    """Number of contacts of each cluster with particles of other clusters.

    Parameters
    ----------
    labels : ndarray of int
        Cluster label per particle. [-]
    contact_i, contact_j : array_like of int
        Touching pairs. [-]

    Returns
    -------
    ndarray of int
        Per cluster label. [-]
    """
    li = labels[np.asarray(contact_i, np.int64)]
    lj = labels[np.asarray(contact_j, np.int64)]
    cross = li != lj
    m = int(labels.max()) + 1
    return np.bincount(li[cross], minlength=m) + np.bincount(lj[cross], minlength=m)


class Cleaning:
    """Deletion rule for a `CuttingRun`.

    Parameters
    ----------
    level : int
        Efficiency level 1, 2 or 3: a cluster with at most this many external
        contacts is deleted. [-]
    zone_m : float
        Radius of the cleaning zone, a half disc above the cutter's lowest point
        (a cluster is in it when its centroid is). [m]
    every_steps : int
        DEM steps between cleanings (a multiple of the run's chunk). [-]
    """

    def __init__(self, level=1, zone_m=6e-3, every_steps=500):
        if int(level) not in (1, 2, 3) or int(level) != level:
            raise DemError(f"Cleaning: level={level!r} must be 1, 2 or 3")
        if not (float(zone_m) > 0 and math.isfinite(float(zone_m))):
            raise DemError(f"Cleaning: zone_m={zone_m!r} must be > 0")
        if int(every_steps) < 1:
            raise DemError(f"Cleaning: every_steps={every_steps!r} must be >= 1")
        self.level, self.zone_m, self.every_steps = int(level), float(zone_m), int(every_steps)

    def select_arrays(self, x_m, y_m, bond_i, bond_j, contact_i, contact_j, tip_x_m, tip_y_m,
                      wall_contacts=None):
        """Particles to keep and clusters to delete, from plain arrays.

        `wall_contacts` (per particle, optional) counts contacts with walls such
        as the cutter: a chip pushed by the cutter face is held, not loose.

        Returns
        -------
        keep : ndarray of bool
            False for deleted particles. [-]
        fragments : list of ndarray
            Particle indices of each deleted cluster. [-]
        """
        x = np.asarray(x_m, float)
        n = x.size
        lab, main = clusters(n, bond_i, bond_j)
        ext = external_contacts(lab, contact_i, contact_j)
        m = ext.size
        if wall_contacts is not None:
            ext = ext + np.bincount(lab, np.asarray(wall_contacts, float), m).astype(np.int64)
        sx = np.bincount(lab, x, m)
        sy = np.bincount(lab, np.asarray(y_m, float), m)
        cnt = np.bincount(lab, minlength=m)
        cx, cy = sx / cnt, sy / cnt
        # the zone is the half disc above the lowest point of the cutter: what lies below
        # the groove is rock the cutter has not reached
        ex, ey = cx - tip_x_m, cy - tip_y_m   # sqrt, not hypot: see dem.exactness
        near = (np.sqrt(ex * ex + ey * ey) <= self.zone_m) & (cy >= tip_y_m)
        doomed = near & (ext <= self.level)
        doomed[main] = False
        keep = ~doomed[lab]
        frags = [np.flatnonzero(lab == c) for c in np.flatnonzero(doomed)]
        return keep, frags

    def select(self, run):
        """`select_arrays` for the current state of a `CuttingRun`."""
        st = run.state
        b = st.bonds
        ok = b.intact
        c = run.sim.contacts()
        tx, ty = run.tip_m
        w = run.sim.walls
        walls = np.zeros(st.n)
        for seg in w.segments_m:
            walls += segment_distance(st.x_m, st.y_m, *seg) < st.r_m
        return self.select_arrays(st.x_m, st.y_m, b.i[ok], b.j[ok], c["i"].to_numpy(),
                                  c["j"].to_numpy(), tx, ty, wall_contacts=walls)


def segment_distance(x_m, y_m, x0_m, y0_m, x1_m, y1_m):
    """Distance from points to the segment (x0, y0)-(x1, y1). [m]"""
    dx, dy = x1_m - x0_m, y1_m - y0_m
    t = np.clip(((x_m - x0_m) * dx + (y_m - y0_m) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    ex, ey = x_m - (x0_m + t * dx), y_m - (y0_m + t * dy)
    return np.sqrt(ex * ex + ey * ey)  # not hypot: see dem.exactness
