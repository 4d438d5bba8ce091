"""Confining (bottom-hole mud) pressure on the rock, as particle forces.

The loaded surface (`mud_surface`, the default finder) is the interface between
the rock and the mud that reaches it: the disks are dilated by a probe radius
(a mud ball of that radius cannot pass a gap narrower than twice it), painted
on a node grid (spacing ``r_min / 3`` by default), and the empty nodes
connected to the borehole (the top row; all sides for a body in free space)
are flooded (`scipy.ndimage.label`); marching squares traces the boundary of
the flooded region into oriented chains, with each vertex exactly where a grid
edge first enters a dilated circle, owned by that particle, then moved back
onto the particle's own circle. The mud so follows every open crack connected
to the borehole (both faces are loaded), gets under overhangs, and surrounds
loose fragments (pressure all round: no resultant, no moment); voids it cannot
reach stay dry. A chain ends where it meets a wall (side walls ``x_left_m``,
``x_right_m``, bottom ``y_bottom_m``): where a crack reaches the bottom wall,
the mud in it presses on the wall, not on the rock. Nothing it cannot build
passes silently: each failure is a `DemError` naming the step (rasterising,
flooding, tracing) and the place.

The former finder (``finder="chain"``: `free_surface`, a height function y(x)
between two abscissae, and `closed_surface`, a radius function r(phi) about a
centre) is kept for comparison; it cannot load crack faces or overhangs, it
presses loose fragments down, and it fails ("the chain is broken") where a
crack opens through the layer.

Forces (`surface_chain_forces`): a chain segment of direction (dx, dy),
traversed with the rock on its right, carries ``f = p t (dy, -dx)`` (normal,
inward: mud carries no shear). A segment between two vertices of one particle
is a chord of that particle's circle, whose normal passes through its centre:
its force goes to that particle. A segment bridging two particles a, b is split
``lambda f`` to a and ``(1 - lambda) f`` to b with lambda chosen so that the two
parts, applied at the centres, have the segment's own line of action (the lever
rule: ``lambda = ((m - c_b) x f) / ((c_a - c_b) x f)``, m the mid-point; 1/2
where that is undefined or outside [0, 1]). A vertex that lies on two circles
(a cusp on a grid line, or a circle tangent to a wall) is given to both, in
chain order. Every particle's force therefore acts at its centre (no moment on
it), each particle gets p times its share of the chain, and the forces are
statically equivalent to the pressure on the polygon (except on a bridging
segment where lambda falls back to 1/2: there the total force is still exact
but its line of action is shifted).

Notes
-----
For an open chain from A to B the total is ``p t (B_y - A_y, A_x - B_x)``,
``p t`` times the chord rotated, whatever the shape: an open chain is extended
along the wall it ends on (horizontally to a side wall, vertically to the
bottom), so a specimen between side walls with no crack to the bottom gets
``F_y = -p t (x_right - x_left)`` exactly. A closed chain gets no net force and
no net moment: ``sum m_k x f_k = -p t sum m_k . d_k = -p t sum d(|r|^2 / 2) = 0``.
The surface is re-found every `PressureLoad.refresh_steps` steps (optionally
only once a particle has moved more than `PressureLoad.move_m`), so it follows
the cut. Resolution: gaps and channels narrower than about one grid spacing
beyond twice the probe may be missed; the cutter is not an obstacle to the mud
(particles against its face are loaded as if the mud reached them).

`PressureLoad` sets the forces as the simulation's external loads
(`dem.Simulation.external_force_N`); the engine adds them to the unbalanced
force at every step (local damping acts on them, as PFC does) and books their
work as ``EnergyBalance.external_work_J``, so the energy balance closes.

References
----------
Lorensen, W.E. and Cline, H.E. (1987). Marching cubes: a high resolution 3D
surface construction algorithm. Computer Graphics 21(4), 163-169.
https://doi.org/10.1145/37402.37422 (its 2D form, marching squares).
Wyllie, J.C. (1979). The complexity of parallel computations. PhD thesis, Cornell
University (list ranking by pointer jumping).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DemError

__all__ = ["Surface", "MudSurface", "free_surface", "closed_surface", "mud_surface",
           "surface_chain_forces", "mud_forces", "pressure_forces", "PressureLoad"]


@dataclass
class Surface:
    """A sampled free surface: vertices ``x_m, y_m`` (on the dilated envelope) and
    the owner particle of each; ``closed`` for a chain around a body."""

    x_m: np.ndarray
    y_m: np.ndarray
    owner: np.ndarray
    closed: bool = False
    ends: tuple = (None, None)

    @property
    def exposed(self) -> np.ndarray:
        """Indices of the particles on the chain, in chain order, no repeats. [-]"""
        o = self.owner[np.r_[True, self.owner[1:] != self.owner[:-1]]]
        _, first = np.unique(o, return_index=True)
        return o[np.sort(first)]


def _arrays(x_m, y_m, r_m, members, where):
    x = np.asarray(x_m, float)
    y = np.asarray(y_m, float)
    r = np.asarray(r_m, float)
    if not (x.shape == y.shape == r.shape) or x.ndim != 1:
        raise DemError(f"{where}: x_m, y_m and r_m must be 1-D of the same shape")
    idx = np.arange(x.size) if members is None else np.flatnonzero(np.asarray(members, bool))
    if idx.size == 0:
        raise DemError(f"{where}: no member particles")
    return x, y, r, idx


def free_surface(x_m, y_m, r_m, x_left_m, x_right_m, probe_m=None, spacing_m=None,
                 members=None) -> Surface:
    """The free-surface chain on top of a specimen, between two abscissae.

    Parameters
    ----------
    x_m, y_m, r_m : array_like
        Particle centres and radii. [m]
    x_left_m, x_right_m : float
        Ends of the chain (e.g. the side walls). [m]
    probe_m : float, optional
        Probe (rolling-ball) radius; default the smallest radius. [m]
    spacing_m : float, optional
        Grid spacing; default a quarter of the smallest radius. [m]
    members : array_like of bool, optional
        Particles that belong to the rock (e.g. the main cluster); default all.

    Returns
    -------
    Surface
        Vertices left to right (the rock below: on the right of the traversal),
        from the first to the last grid point over the rock (the end abscissae
        where the rock reaches them).
    """
    x, y, r, idx = _arrays(x_m, y_m, r_m, members, "free_surface")
    if not (x_right_m > x_left_m):
        raise DemError(f"free_surface: x_right_m={x_right_m} must exceed x_left_m={x_left_m}")
    rmin = float(r[idx].min())
    probe = rmin if probe_m is None else float(probe_m)
    h = 0.25 * rmin if spacing_m is None else float(spacing_m)
    if not (probe >= 0 and h > 0):
        raise DemError(f"free_surface: probe_m={probe_m!r} must be >= 0, spacing_m > 0")
    n = max(2, int(np.ceil((x_right_m - x_left_m) / h)) + 1)
    xg = np.linspace(x_left_m, x_right_m, n)
    R = r[idx] + probe
    # every (particle, grid point) pair the dilated circle covers, vectorised; the
    # highest circle owns the point (ties: the particle with the higher top, then
    # the lower index)
    lo = np.searchsorted(xg, x[idx] - R)
    hi = np.searchsorted(xg, x[idx] + R, side="right")
    cnt = np.maximum(hi - lo, 0)
    k = np.repeat(np.arange(idx.size), cnt)
    start = np.cumsum(cnt) - cnt
    g = np.arange(k.size) - np.repeat(start, cnt) + np.repeat(lo, cnt)
    if k.size == 0:
        raise DemError(f"free_surface: no particle between x = {x_left_m:.6g} and "
                       f"{x_right_m:.6g} m")
    hk = y[idx[k]] + np.sqrt(np.maximum(R[k] ** 2 - (xg[g] - x[idx[k]]) ** 2, 0.0))
    order = np.lexsort((k, -(y[idx] + R)[k], -hk, g))
    first = order[np.r_[True, g[order][1:] != g[order][:-1]]]
    best = np.full(n, -np.inf)
    own = np.full(n, -1, dtype=np.int64)
    best[g[first]] = hk[first]
    own[g[first]] = idx[k[first]]
    cov = np.flatnonzero(own >= 0)
    if cov.size < 2:
        raise DemError(f"free_surface: no particle between x = {x_left_m:.6g} and "
                       f"{x_right_m:.6g} m")
    a, b = int(cov[0]), int(cov[-1])
    if cov.size != b - a + 1:
        k = a + int(np.argmax(own[a:b + 1] < 0))
        raise DemError(f"free_surface: no particle under x = {xg[k]:.6g} m; the chain is broken")
    # the rock may have moved off the end abscissae (cut away, or pulled from a wall):
    # the chain then ends where the rock does
    return Surface(xg[a:b + 1], best[a:b + 1], own[a:b + 1])


def closed_surface(x_m, y_m, r_m, centre_m=None, probe_m=None, n_vertices=None,
                   members=None) -> Surface:
    """The free-surface chain around a body in free space (a radius function about
    a centre: the body must be star-shaped from it).

    Parameters
    ----------
    x_m, y_m, r_m : array_like
        Particle centres and radii. [m]
    centre_m : (float, float), optional
        Centre the rays start from; default the members' centroid. [m]
    probe_m : float, optional
        Probe (rolling-ball) radius; default the smallest radius. [m]
    n_vertices : int, optional
        Number of rays; default a vertex every quarter of the smallest radius. [-]
    members : array_like of bool, optional
        Particles of the body; default all.

    Returns
    -------
    Surface
        Vertices clockwise (the body on the right of the traversal), ``closed``.
    """
    x, y, r, idx = _arrays(x_m, y_m, r_m, members, "closed_surface")
    rmin = float(r[idx].min())
    probe = rmin if probe_m is None else float(probe_m)
    if not probe >= 0:
        raise DemError(f"closed_surface: probe_m={probe_m!r} must be >= 0")
    cx, cy = ((float(x[idx].mean()), float(y[idx].mean())) if centre_m is None
              else (float(centre_m[0]), float(centre_m[1])))
    qx, qy, R = x[idx] - cx, y[idx] - cy, r[idx] + probe
    reach = float(np.max(np.sqrt(qx * qx + qy * qy) + R))  # not hypot: see dem.exactness
    n = (int(np.ceil(2 * np.pi * reach / (0.25 * rmin))) if n_vertices is None
         else int(n_vertices))
    if n < 3:
        raise DemError(f"closed_surface: n_vertices={n_vertices!r} must be >= 3")
    phi = -2 * np.pi * np.arange(n) / n                  # clockwise
    ux, uy = np.cos(phi)[:, None], np.sin(phi)[:, None]
    s = qx[None, :] * ux + qy[None, :] * uy              # along the ray
    h2 = (qx[None, :] * uy - qy[None, :] * ux) ** 2      # squared distance off the ray
    t = np.where(h2 <= R[None, :] ** 2, s + np.sqrt(np.maximum(R[None, :] ** 2 - h2, 0.0)),
                 -np.inf)
    k = np.argmax(t, axis=1)
    tk = t[np.arange(n), k]
    if not np.all(tk > 0):
        bad = int(np.argmax(~(tk > 0)))
        raise DemError(f"closed_surface: the ray at {np.degrees(-phi[bad]):.4g} deg (clockwise) "
                       f"from ({cx:.6g}, {cy:.6g}) m meets no particle ahead; the body is not "
                       f"star-shaped from that centre")
    return Surface(cx + tk * ux[:, 0], cy + tk * uy[:, 0], idx[k], closed=True)


def _onto_particles(surface, x, y, r):
    """Vertices moved radially from the dilated envelope onto the owners' circles."""
    o = surface.owner
    dx, dy = surface.x_m - x[o], surface.y_m - y[o]
    d = np.sqrt(dx * dx + dy * dy)  # not hypot: see dem.exactness
    f = np.where(d > 0, r[o] / np.where(d > 0, d, 1.0), 0.0)
    return x[o] + f * dx, y[o] + f * dy


def surface_chain_forces(x_m, y_m, owner, pressure_Pa, thickness_m=1.0, closed=False,
                         n_particles=None, centre_x_m=None, centre_y_m=None):
    """Pressure forces of a chain of vertices owned by particles (see the module
    docstring for the sharing rule).

    Parameters
    ----------
    x_m, y_m : array_like
        Chain vertices, in order with the rock on the right-hand side. [m]
    owner : array_like of int
        Owner particle of each vertex. [-]
    pressure_Pa : float
        Pressure p (compression positive). [Pa]
    thickness_m : float
        Out-of-plane thickness t. [m]
    closed : bool
        Whether the last vertex connects back to the first. [-]
    n_particles : int, optional
        Length of the returned arrays; default ``max(owner) + 1``. [-]
    centre_x_m, centre_y_m : array_like, optional
        Particle centres (indexed by owner): segments between two particles are
        split by the lever rule about them; without them each such segment is
        shared equally by its two owners. [m]

    Returns
    -------
    fx_N, fy_N : ndarray
        Force on each particle, acting at its centre. [N]
    """
    x = np.asarray(x_m, float)
    y = np.asarray(y_m, float)
    o = np.asarray(owner, np.int64)
    if not (x.shape == y.shape == o.shape) or x.ndim != 1 or x.size < 2:
        raise DemError("surface_chain_forces: x_m, y_m, owner must be 1-D of equal length >= 2")
    p = float(pressure_Pa)
    if not np.isfinite(p):
        raise DemError(f"surface_chain_forces: pressure_Pa={pressure_Pa!r} is not finite")
    if closed:
        x, y, o = np.r_[x, x[0]], np.r_[y, y[0]], np.r_[o, o[0]]
    dx, dy = np.diff(x), np.diff(y)
    sx, sy = p * thickness_m * dy, -p * thickness_m * dx
    a, b = o[:-1], o[1:]
    lam = np.full(a.size, 0.5)
    lam[a == b] = 1.0
    if centre_x_m is not None:
        cx = np.asarray(centre_x_m, float)
        cy = np.asarray(centre_y_m, float)
        mx, my = 0.5 * (x[:-1] + x[1:]), 0.5 * (y[:-1] + y[1:])
        br = np.flatnonzero(a != b)
        num = (mx[br] - cx[b[br]]) * sy[br] - (my[br] - cy[b[br]]) * sx[br]
        den = (cx[a[br]] - cx[b[br]]) * sy[br] - (cy[a[br]] - cy[b[br]]) * sx[br]
        with np.errstate(divide="ignore", invalid="ignore"):
            lb = num / den
        ok = np.isfinite(lb) & (lb >= 0.0) & (lb <= 1.0)
        lam[br[ok]] = lb[ok]
    n = int(o.max()) + 1 if n_particles is None else int(n_particles)
    fx = np.bincount(a, lam * sx, n) + np.bincount(b, (1.0 - lam) * sx, n)
    fy = np.bincount(a, lam * sy, n) + np.bincount(b, (1.0 - lam) * sy, n)
    return fx, fy


# ------------------------------------------------------------------ the mud finder

#: default limit on the grid of `mud_surface` (nodes); a grid this size costs
#: about a second and some hundred MB
MAX_NODES = 20_000_000

_EDGE_CORNERS = ((0, 1), (1, 2), (2, 3), (3, 0))   # bottom, right, top, left


def _cell_table():
    """Marching-squares segments of a cell by the code of its mud corners (bit 0
    bottom-left, 1 bottom-right, 2 top-right, 3 top-left): ``table[code, s] =
    (from, to)`` local edges (0 bottom, 1 right, 2 top, 3 left), -1 where unused,
    oriented with the mud on the left (the rock on the right). In the two saddles
    each mud corner is cut off on its own: the mud is labelled 4-connected, so it
    does not pass between two diagonal rock corners."""
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    mid = 0.5 * (corner[[0, 1, 2, 3]] + corner[[1, 2, 3, 0]])
    table = np.full((16, 2, 2), -1, np.int64)
    for code in range(16):
        mud = [(code >> c) & 1 for c in range(4)]
        cross = [e for e, (a, b) in enumerate(_EDGE_CORNERS) if mud[a] != mud[b]]
        if not cross:
            continue
        if len(cross) == 4:
            parts = [([e for e in cross if c in _EDGE_CORNERS[e]], corner[c], 1.0)
                     for c in range(4) if mud[c]]
        else:
            rock = corner[[c for c in range(4) if not mud[c]]].mean(axis=0)
            parts = [(cross, rock, -1.0)]
        for s, (es, ref, side) in enumerate(parts):
            a, b = es
            d, w = mid[b] - mid[a], ref - mid[a]
            if side * (d[0] * w[1] - d[1] * w[0]) < 0:     # ref on the wrong side
                a, b = b, a
            table[code, s] = (a, b)
    return table


_CELL_TABLE = _cell_table()


@dataclass
class MudSurface:
    """The mud/rock interface found by `mud_surface`: one `Surface` per chain (open
    chains from boundary to boundary first, then closed ones), the grid box
    ``(x0, x1, y0, y1)``, the spacing and probe used, and the particles left out as
    debris (above a clear band of mud: loaded all round, no resultant)."""

    chains: list
    box_m: tuple
    spacing_m: float
    probe_m: float
    debris: np.ndarray = None

    @property
    def exposed(self) -> np.ndarray:
        """Indices of the particles the mud touches, in chain order, no repeats. [-]"""
        if not self.chains:
            return np.zeros(0, np.int64)
        o = np.concatenate([c.exposed for c in self.chains])
        _, first = np.unique(o, return_index=True)
        return o[np.sort(first)]

    @property
    def closed(self) -> bool:
        """Whether every chain is closed (a body surrounded by mud). [-]"""
        return all(c.closed for c in self.chains)


def mud_surface(x_m, y_m, r_m, x_left_m=None, x_right_m=None, y_bottom_m=None,
                probe_m=None, spacing_m=None, members=None, closed=False,
                max_nodes=MAX_NODES) -> MudSurface:
    """The interface between the rock and the mud that reaches it: every open space
    connected to the borehole that a probe ball can enter.

    Parameters
    ----------
    x_m, y_m, r_m : array_like
        Particle centres and radii. [m]
    x_left_m, x_right_m : float
        Side walls (required unless `closed`). [m]
    y_bottom_m : float, optional
        Bottom wall; default the lowest particle bottom. [m]
    probe_m : float, optional
        Probe (mud ball) radius: gaps narrower than twice it stay dry; default
        the smallest radius. [m]
    spacing_m : float, optional
        Grid spacing; default a third of the smallest radius (adjusted so that the
        nodes fall on the side walls). [m]
    members : array_like of bool, optional
        Particles that are rock; default all.
    closed : bool
        A body in free space: mud all round (no walls). [-]
    max_nodes : int
        Largest grid accepted. [-]

    Returns
    -------
    MudSurface
        Chains of vertices on the envelope of the disks dilated by the probe, each
        vertex owned by the particle whose dilated circle it lies on (a vertex on
        two circles is given to both, in chain order), the rock on the right of
        the traversal; an open chain's ``ends`` name the walls it ends on.

    Notes
    -----
    Steps: (1) (open surface) grains above the first horizontal band of clear mud
    (two grid spacings tall across the whole width) are debris surrounded by mud
    (no resultant, no moment on any of their clusters; their internal compression
    is neglected) and are left out, so chips flung upwards do not inflate the
    grid; (2) *rasterising*: the dilated disks
    are painted row by row on the node grid (a node interval per disk and row,
    summed as a difference array); (3) *flooding*: the empty nodes 4-connected to
    the top row (all four sides when `closed`) are mud (`scipy.ndimage.label`);
    enclosed, unreached voids stay dry; (4) *tracing*: marching squares on the
    mud indicator gives oriented segments between grid edges that join a mud node
    and a dry one; each such edge's vertex is where it first enters a dilated
    circle, exactly (the nearest chord end of a circle on that grid line, from
    the chords per disk and row and per disk and column), and the segments are
    linked into chains by list ranking (pointer jumping). Any inconsistency raises
    a `DemError` that names the step and the position.
    """
    from scipy import ndimage

    where = "mud_surface"
    x, y, r, idx = _arrays(x_m, y_m, r_m, members, where)
    rmin = float(r[idx].min())
    probe = rmin if probe_m is None else float(probe_m)
    h = rmin / 3.0 if spacing_m is None else float(spacing_m)
    if not (np.isfinite(probe) and probe >= 0):
        raise DemError(f"{where}: probe_m={probe_m!r} must be >= 0")
    if not (np.isfinite(h) and h > 0):
        raise DemError(f"{where}: spacing_m={spacing_m!r} must be > 0")
    if not closed:
        if x_left_m is None or x_right_m is None:
            raise DemError(f"{where}: an open surface needs x_left_m and x_right_m")
        if not (float(x_right_m) > float(x_left_m)):
            raise DemError(f"{where}: x_right_m={x_right_m} must exceed x_left_m={x_left_m}")
    cx, cy, R = x[idx], y[idx], r[idx] + probe
    if not closed:
        x0, x1 = float(x_left_m), float(x_right_m)
        y0 = float(np.min(cy - r[idx])) if y_bottom_m is None else float(y_bottom_m)
    debris = np.zeros(0, np.int64)
    if not closed:
        # (1) debris: the grains above the first horizontal band of clear mud (2 grid
        # spacings tall, over the whole width) are loose, surrounded by mud (no
        # resultant, no moment on any of their clusters) and are left out, so that
        # chips flung upwards do not inflate the grid
        lo, hi = cy - R, cy + R
        o = np.argsort(lo, kind="stable")
        reach = np.maximum.accumulate(hi[o])
        gap = np.flatnonzero(lo[o][1:] > reach[:-1] + 2.0 * h)
        if gap.size:
            out = o[gap[0] + 1:]
            debris = idx[out]
            keep = np.ones(idx.size, bool)
            keep[out] = False
            idx, cx, cy, R = idx[keep], cx[keep], cy[keep], R[keep]
    else:
        x0, x1 = float(np.min(cx - R)) - 2 * h, float(np.max(cx + R)) + 2 * h
        y0 = float(np.min(cy - R)) - 2 * h
    nx = max(2, int(np.ceil((x1 - x0) / h - 1e-9)) + 1)
    h = (x1 - x0) / (nx - 1)
    y1 = float(np.max(cy + R)) + 2 * h
    ny = int(np.ceil((y1 - y0) / h)) + 1
    box = (x0, x1, y0, y0 + (ny - 1) * h)
    if nx * ny > max_nodes:
        k = int(np.argmax(cy + R))
        raise DemError(f"{where}: rasterising: a grid of {nx} x {ny} nodes (spacing {h:.4g} m, "
                       f"x {x0:.6g} to {x1:.6g} m, y {y0:.6g} to {box[3]:.6g} m) exceeds "
                       f"max_nodes={max_nodes}; the highest particle is at "
                       f"({cx[k]:.6g}, {cy[k]:.6g}) m")
    # (2) rasterising: one node interval per (disk, row), summed as a difference array;
    # the same per (disk, column) gives the crossings of the vertical grid lines
    rk, rj, rxa, rxb, rqa, rqb = _chords(cx, cy, R, x0, y0, h, ny)
    ria, rib = np.ceil(rqa).astype(np.int64), np.floor(rqb).astype(np.int64)
    ok = (ria <= rib) & (rib >= 0) & (ria <= nx - 1)
    ia, ib = np.clip(ria[ok], 0, nx - 1), np.clip(rib[ok], 0, nx - 1)
    m = ny * (nx + 1)
    diff = (np.bincount(rj[ok] * (nx + 1) + ia, minlength=m)
            - np.bincount(rj[ok] * (nx + 1) + ib + 1, minlength=m))
    dry = np.cumsum(diff.reshape(ny, nx + 1), axis=1)[:, :nx] > 0
    # (3) flooding from the borehole side
    lab, nlab = ndimage.label(~dry)
    src = lab[-1] if not closed else np.r_[lab[0], lab[-1], lab[:, 0], lab[:, -1]]
    wet = np.zeros(nlab + 1, bool)
    wet[src] = True
    wet[0] = False
    if not wet.any():
        raise DemError(f"{where}: flooding: no empty node on the top row y = {box[3]:.6g} m")
    mud = wet[lab]
    # (4) tracing: crossing edges, horizontal H(i, j) then vertical V(i, j)
    nh = ny * (nx - 1)
    jh, ih = np.nonzero(mud[:, :-1] != mud[:, 1:])
    jv, iv = np.nonzero(mud[:-1, :] != mud[1:, :])
    eid = np.r_[jh * (nx - 1) + ih, nh + jv * nx + iv]
    if eid.size == 0:
        return MudSurface([], box, h, probe, debris)
    ea_i, ea_j = np.r_[ih, iv], np.r_[jh, jv]
    eb_i, eb_j = np.r_[ih + 1, iv], np.r_[jh, jv + 1]
    a_mud = mud[ea_j, ea_i]
    # the cells next to a crossing edge (the others are all mud or all dry)
    cell = np.unique(np.r_[np.maximum(jh - 1, 0) * (nx - 1) + ih,
                           np.minimum(jh, ny - 2) * (nx - 1) + ih,
                           jv * (nx - 1) + np.maximum(iv - 1, 0),
                           jv * (nx - 1) + np.minimum(iv, nx - 2)])
    cj, ci = np.divmod(cell, nx - 1)
    cc = (mud[cj, ci] * 1 + mud[cj, ci + 1] * 2 + mud[cj + 1, ci + 1] * 4
          + mud[cj + 1, ci] * 8)
    act = (cc > 0) & (cc < 15)
    cj, ci, cc = cj[act], ci[act], cc[act]
    loc = np.stack([cj * (nx - 1) + ci, nh + cj * nx + ci + 1, (cj + 1) * (nx - 1) + ci,
                    nh + cj * nx + ci], axis=1)
    seg = _CELL_TABLE[cc]                                   # (cells, 2, 2)
    use = seg[:, :, 0] >= 0
    rows = np.repeat(np.arange(cc.size), 2).reshape(-1, 2)[use]
    fr = np.searchsorted(eid, loc[rows, seg[use][:, 0]])
    to = np.searchsorted(eid, loc[rows, seg[use][:, 1]])
    n_in = np.bincount(to, minlength=eid.size)
    n_out = np.bincount(fr, minlength=eid.size)
    on_wall = ((ea_j == eb_j) & ((ea_j == 0) | (ea_j == ny - 1))) | (
        (ea_i == eb_i) & ((ea_i == 0) | (ea_i == nx - 1)))
    bad = (n_in > 1) | (n_out > 1) | (n_in + n_out != np.where(on_wall, 1, 2))
    if bad.any():
        b = int(np.argmax(bad))
        raise DemError(f"{where}: tracing: the interface is inconsistent at "
                       f"({x0 + 0.5 * (ea_i[b] + eb_i[b]) * h:.6g}, "
                       f"{y0 + 0.5 * (ea_j[b] + eb_j[b]) * h:.6g}) m")
    # vertices: where each edge, from its mud node, first enters a dilated circle: the
    # nearest chord end on the edge (a chord's ends lie on the edges (ia - 1, ia) and
    # (ib, ib + 1) of its line); kinds 0/1 the left/right ends on a row, 2/3 the
    # lower/upper ends on a column
    ck, ci_, cxa, cxb, cqa, cqb = _chords(cy, cx, R, y0, x0, h, nx)
    slot = np.full(nh + (ny - 1) * nx, -1, np.int64)
    slot[eid] = np.arange(eid.size)
    horiz = np.arange(eid.size) < jh.size
    need = np.where(horiz, np.where(a_mud, 0, 1), np.where(a_mud, 2, 3))
    parts = []
    ends = ((0, rqa, rxa, rk, rj, True), (1, rqb, rxb, rk, rj, True),
            (2, cqa, cxa, ck, ci_, False), (3, cqb, cxb, ck, ci_, False))
    for kind, q, at, kk, line, row in ends:
        # an end's edge from its node index; an end within round-off of a node is
        # also offered to the edge beyond that node
        near = np.flatnonzero(np.abs(q - np.rint(q)) < 1e-7)
        for sel, shift in ((slice(None), 0.0), (near, -1e-7), (near, 1e-7)):
            qq, ln = q[sel] + shift, line[sel]
            node = np.ceil(qq).astype(np.int64) - 1 if kind % 2 == 0 else np.floor(
                qq).astype(np.int64)
            top = (nx - 2) if row else (ny - 2)
            ok = (node >= 0) & (node <= top)
            e = np.where(row, ln * (nx - 1) + node, nh + node * nx + ln)
            sl = np.where(ok, slot[np.where(ok, e, 0)], -1)
            hit = np.flatnonzero(sl >= 0)
            hit = hit[need[sl[hit]] == kind]
            parts.append((sl[hit], kk[sel][hit], at[sel][hit], np.full(hit.size, kind)))
    pe = np.concatenate([q[0] for q in parts])
    pk = np.concatenate([q[1] for q in parts])
    at = np.concatenate([q[2] for q in parts])
    kind = np.concatenate([q[3] for q in parts])
    key = np.where(kind % 2 == 0, at, -at)                 # nearest to the mud node first
    o = np.lexsort((pk, key, pe))
    pe, pk, key, kind = pe[o], pk[o], key[o], kind[o]
    once = np.r_[True, (pe[1:] != pe[:-1]) | (pk[1:] != pk[:-1])]   # offered twice
    pe, pk, key, kind = pe[once], pk[once], key[once], kind[once]
    first = np.r_[True, pe[1:] != pe[:-1]]
    got = np.zeros(eid.size, bool)
    got[pe[first]] = True
    if not got.all():
        b = int(np.argmin(got))
        raise DemError(f"{where}: tracing: no dilated circle crosses the edge from "
                       f"({x0 + ea_i[b] * h:.6g}, {y0 + ea_j[b] * h:.6g}) m to "
                       f"({x0 + eb_i[b] * h:.6g}, {y0 + eb_j[b] * h:.6g}) m between mud "
                       f"and rock")
    fi = np.flatnonzero(first)
    o1 = pk[fi]
    # a second circle through the same point (a cusp on an edge, or a wall tangent)
    o2 = np.full(eid.size, -1, np.int64)
    nx2 = fi + 1
    tie = nx2 < pe.size
    tie[tie] = (pe[nx2[tie]] == pe[fi[tie]]) & (key[nx2[tie]] - key[fi[tie]] <= 1e-6 * h)
    o2[tie] = pk[nx2[tie]]
    along = np.where(kind[fi] % 2 == 0, key[fi], -key[fi])
    vx = np.where(horiz, along, x0 + ea_i * h)
    vy = np.where(horiz, y0 + ea_j * h, along)
    # chains: link the segments, cut each cycle at its smallest edge, rank by pointer
    # jumping (list ranking)
    n = eid.size
    nxt = np.full(n, -1, np.int64)
    nxt[fr] = to
    prv = np.full(n, -1, np.int64)
    prv[to] = fr
    ar = np.arange(n)
    P = np.where(nxt < 0, ar, nxt)
    low = ar.copy()
    for _ in range(int(np.ceil(np.log2(max(n, 2)))) + 1):
        low = np.minimum(low, low[P])
        P = P[P]
    on_path = nxt[P] < 0                     # P is then the path's last edge
    comp = np.where(on_path, P, n + low)
    is_closed = ~on_path
    heads = ar[is_closed & (low == ar)]
    nxt[prv[heads]] = -1
    dist = (nxt >= 0).astype(np.int64)
    jump = nxt.copy()
    while np.any(jump >= 0):
        on = jump >= 0
        dist = np.where(on, dist + dist[np.maximum(jump, 0)], dist)
        jump = np.where(on, jump[np.maximum(jump, 0)], -1)
    order = np.lexsort((-dist, comp))
    cut = np.flatnonzero(np.diff(comp[order])) + 1
    wall_of = np.where(ea_i == eb_i, np.where(ea_i == 0, 0, 1), np.where(ea_j == 0, 2, 3))
    names = ("left", "right", "bottom", "top")
    chains = []
    for part in np.split(order, cut):
        c = bool(is_closed[part[0]])
        own, rep = _share_ties(idx[o1[part]], np.where(o2[part] >= 0, idx[o2[part]], -1), c)
        ends = (None, None) if c else (names[wall_of[part[0]]], names[wall_of[part[-1]]])
        chains.append(Surface(vx[part][rep], vy[part][rep], own, closed=c, ends=ends))
    opened = sorted((s for s in chains if not s.closed), key=lambda s: (s.x_m[0], s.y_m[0]))
    shut = [s for s in chains if s.closed]
    return MudSurface(opened + shut, box, h, probe, debris)


def _chords(u, v, R, u0, v0, h, n_lines):
    """Chords of circles (centres u, v; radii R) on the grid lines v = v0 + j h,
    j = 0 .. n_lines - 1: per (circle, line) the circle index, j, the chord's ends
    along u and the same in grid units from u0 (clipped far outside the grid).
    A circle grazing a line (to 1e-9 of a spacing) still gets its one-point chord."""
    ja = np.clip(np.ceil((v - R - v0) / h - 1e-9), 0, n_lines).astype(np.int64)
    jb = np.clip(np.floor((v + R - v0) / h + 1e-9), -1, n_lines - 1).astype(np.int64)
    cnt = np.maximum(jb - ja + 1, 0)
    k = np.repeat(np.arange(u.size), cnt)
    j = np.arange(k.size) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(ja, cnt)
    w = np.sqrt(np.maximum(R[k] ** 2 - (v0 + j * h - v[k]) ** 2, 0.0))
    a, b = u[k] - w, u[k] + w
    big = 2.0 ** 40
    return k, j, a, b, np.clip((a - u0) / h, -big, big), np.clip((b - u0) / h, -big, big)


def _share_ties(o1, o2, closed):
    """Owners of a chain whose vertices may lie on two circles: such a vertex is
    given to the owner of the vertex before it and to that of the vertex after it
    (where they are among its two), so that the chain passes from one particle to
    the next exactly there. Returns the owners and the vertex index of each."""
    n = o1.size
    ties = np.flatnonzero(o2 >= 0)
    if ties.size == 0:
        return o1, np.arange(n)
    picks = {}
    for v in ties:
        pair = (int(o1[v]), int(o2[v]))
        before = int(o1[v - 1]) if (v > 0 or closed) else None
        after = int(o1[(v + 1) % n]) if (v < n - 1 or closed) else None
        pk = [q for q in (before, after) if q in pair]
        pk = list(dict.fromkeys(pk)) or [pair[0]]
        picks[int(v)] = pk
    cnt = np.ones(n, np.int64)
    for v, pk in picks.items():
        cnt[v] = len(pk)
    rep = np.repeat(np.arange(n), cnt)
    own = np.repeat(o1, cnt)
    start = np.cumsum(cnt) - cnt
    for v, pk in picks.items():
        own[start[v]:start[v] + len(pk)] = pk
    return own, rep


def mud_forces(surface: MudSurface, x_m, y_m, r_m, pressure_Pa, thickness_m=1.0,
               n_particles=None):
    """Pressure forces of every chain of a `MudSurface` (see `surface_chain_forces`).

    Each chain's vertices are moved onto their owners' circles; an open chain is
    extended along the wall it ends on (horizontally to a side wall, vertically to
    the bottom), so a surface from wall to wall carries exactly ``p t`` times its
    chord rotated, and a closed chain none.

    Parameters
    ----------
    surface : MudSurface
    x_m, y_m, r_m : array_like
        Particle centres and radii (indexed by the owners). [m]
    pressure_Pa : float
        Mud pressure. [Pa]
    thickness_m : float
        Out-of-plane thickness. [m]
    n_particles : int, optional
        Length of the returned arrays; default ``len(x_m)``. [-]

    Returns
    -------
    fx_N, fy_N : ndarray
        Force on each particle, at its centre. [N]
    """
    x = np.asarray(x_m, float)
    y = np.asarray(y_m, float)
    r = np.asarray(r_m, float)
    n = x.size if n_particles is None else int(n_particles)
    fx, fy = np.zeros(n), np.zeros(n)
    if not np.isfinite(float(pressure_Pa)):
        raise DemError(f"mud_forces: pressure_Pa={pressure_Pa!r} is not finite")
    for s in surface.chains:
        vx, vy = _onto_particles(s, x, y, r)
        o = s.owner
        if not s.closed:
            px, py = [], []
            for k, end in ((0, s.ends[0]), (-1, s.ends[1])):
                if end in ("left", "right"):
                    px.append(surface.box_m[0 if end == "left" else 1])
                    py.append(vy[k])
                elif end == "bottom":
                    px.append(vx[k])
                    py.append(surface.box_m[2])
                else:
                    raise DemError(f"mud_forces: an open chain ends on the {end!r} of the "
                                   f"grid at ({s.x_m[k]:.6g}, {s.y_m[k]:.6g}) m")
            vx, vy = np.r_[px[0], vx, px[1]], np.r_[py[0], vy, py[1]]
            o = np.r_[o[0], o, o[-1]]
        if vx.size < 2:
            continue
        gx, gy = surface_chain_forces(vx, vy, o, pressure_Pa, thickness_m, closed=s.closed,
                                      n_particles=n, centre_x_m=x, centre_y_m=y)
        fx += gx
        fy += gy
    return fx, fy


def pressure_forces(state, pressure_Pa, x_left_m=None, x_right_m=None, probe_m=None,
                    spacing_m=None, members=None, closed=False, centre_m=None,
                    y_bottom_m=None, finder="mud"):
    """Pressure force on every particle of a state (zero where the mud does not reach).

    Parameters
    ----------
    state : dem.State
        The assembly.
    pressure_Pa : float
        Mud pressure. [Pa]
    x_left_m, x_right_m : float
        Side walls (required unless `closed`). [m]
    probe_m, spacing_m, members
        See `mud_surface` (``finder="chain"``: `free_surface`; `spacing_m` is
        not used for its closed chain).
    closed : bool
        A body in free space, loaded all round. [-]
    centre_m : (float, float), optional
        ``finder="chain"`` only: see `closed_surface`. [m]
    y_bottom_m : float, optional
        Bottom wall (`mud_surface`); default the lowest particle bottom. [m]
    finder : {"mud", "chain"}
        ``"mud"`` (default): the flooded interface (`mud_surface`), which follows
        the mud into open cracks and round loose fragments; ``"chain"``: the former
        height-function chain (`free_surface` / `closed_surface`), kept for
        comparison; it fails where a crack opens through the layer. [-]

    Returns
    -------
    fx_N, fy_N : ndarray, shape (N,)
        [N]
    surface : MudSurface or Surface
        As found (vertices on the dilated envelope).
    """
    x, y, r = state.x_m, state.y_m, state.r_m
    if finder == "mud":
        if centre_m is not None:
            raise DemError("pressure_forces: centre_m belongs to finder='chain'; the mud "
                           "finder needs no centre")
        if not closed and (x_left_m is None or x_right_m is None):
            raise DemError("pressure_forces: an open chain needs x_left_m and x_right_m")
        s = mud_surface(x, y, r, x_left_m, x_right_m, y_bottom_m, probe_m, spacing_m,
                        members, closed=closed)
        fx, fy = mud_forces(s, x, y, r, pressure_Pa, state.thickness_m, state.n)
        return fx, fy, s
    if finder != "chain":
        raise DemError(f"pressure_forces: finder={finder!r} must be 'mud' or 'chain'")
    if closed:
        s = closed_surface(x, y, r, centre_m, probe_m, None, members)
    else:
        if x_left_m is None or x_right_m is None:
            raise DemError("pressure_forces: an open chain needs x_left_m and x_right_m")
        s = free_surface(x, y, r, x_left_m, x_right_m, probe_m, spacing_m, members)
    vx, vy = _onto_particles(s, x, y, r)
    o = s.owner
    if not closed:
        # extend to the chain's end abscissae at the end heights (the chord is then
        # exact: p t (x_right - x_left) where the rock spans the ends)
        vx = np.r_[s.x_m[0], vx, s.x_m[-1]]
        vy = np.r_[vy[0], vy, vy[-1]]
        o = np.r_[o[0], o, o[-1]]
    fx, fy = surface_chain_forces(vx, vy, o, pressure_Pa, state.thickness_m, closed=closed,
                                  n_particles=state.n, centre_x_m=x, centre_y_m=y)
    return fx, fy, s


class PressureLoad:
    """Keeps the mud pressure on a running `dem.Simulation` as its external forces.

    Call ``apply(sim, n_steps)`` before each chunk of `n_steps` DEM steps: every
    `refresh_steps` steps (and whenever `sim` is a new simulation) it re-finds
    the surface (with `move_m`: only if something moved that much) and sets
    ``sim.external_force_N`` to the pressure forces (zero elsewhere); in between
    the forces stay on the particles they were found for. The load owns the
    simulation's external forces.

    Parameters
    ----------
    pressure_Pa : float
        Mud pressure. [Pa]
    x_left_m, x_right_m : float, optional
        Side walls (required unless `closed`). [m]
    probe_m, spacing_m : float, optional
        See `mud_surface`. [m]
    members : callable, optional
        ``members(sim) -> bool array`` choosing the rock particles each time.
    refresh_steps : int
        DEM steps between re-finding the surface (finding it costs far more than
        a few DEM steps, and the surface moves little in that time). [-]
    closed : bool
        Load a body in free space all round instead of a specimen in walls. [-]
    centre_m : (float, float), optional
        ``finder="chain"`` only: centre of the closed chain. [m]
    y_bottom_m : float, optional
        Bottom wall; default the lowest particle bottom each time. [m]
    finder : {"mud", "chain"}
        See `pressure_forces`. [-]
    move_m : float
        When a refresh is due, the surface is re-found only if some particle has
        moved more than this since the last find (the surface cannot change
        otherwise; meanwhile the forces ride on their particles, as between
        refreshes); 0 (default): re-find every time. A quarter of the mud finder's
        grid spacing (``r_min / 12``) is below its resolution. A new simulation,
        `invalidate` or ten refreshes kept in a row (``max_kept``) always re-find;
        the motion of debris (`MudSurface.debris`) does not count. [m]
    """

    def __init__(self, pressure_Pa, x_left_m=None, x_right_m=None, probe_m=None,
                 spacing_m=None, members=None, refresh_steps=100, closed=False,
                 centre_m=None, y_bottom_m=None, finder="mud", move_m=0.0):
        p = float(pressure_Pa)
        if not (np.isfinite(p) and p >= 0):
            raise DemError(f"PressureLoad: pressure_Pa={pressure_Pa!r} must be >= 0")
        if not closed and (x_left_m is None or x_right_m is None):
            raise DemError("PressureLoad: an open chain needs x_left_m and x_right_m")
        if finder not in ("mud", "chain"):
            raise DemError(f"PressureLoad: finder={finder!r} must be 'mud' or 'chain'")
        self.pressure_Pa = p
        self.x_left_m = None if x_left_m is None else float(x_left_m)
        self.x_right_m = None if x_right_m is None else float(x_right_m)
        self.y_bottom_m = None if y_bottom_m is None else float(y_bottom_m)
        self.probe_m, self.spacing_m, self.members = probe_m, spacing_m, members
        self.closed, self.centre_m, self.finder = bool(closed), centre_m, finder
        self.refresh_steps = int(refresh_steps)
        if self.refresh_steps < 1:
            raise DemError(f"PressureLoad: refresh_steps={refresh_steps!r} must be >= 1")
        if not (np.isfinite(float(move_m)) and float(move_m) >= 0):
            raise DemError(f"PressureLoad: move_m={move_m!r} must be >= 0")
        self.move_m = float(move_m)
        self.surface = None
        self.n_refresh = 0
        self.n_kept = 0
        self.max_kept = 10
        self._kept_in_a_row = 0
        self._sim = None
        self._since = 0
        self._work_before_J = 0.0
        self._at = None

    @property
    def work_J(self) -> float:
        """Work of the pressure forces on the rock so far, over every simulation
        this load has driven. [J]"""
        w = self._work_before_J
        if self._sim is not None:
            w += self._sim.external_work_J
        return w

    def invalidate(self) -> None:
        """Re-find the surface at the next `apply` (after particles were removed)."""
        self._since = self.refresh_steps
        self._at = None

    def _moved_little(self, st) -> bool:
        """Whether no particle has moved more than the tolerance since the last find."""
        tol = self.move_m
        if (tol <= 0.0 or self._at is None or self._at[0].size != st.n
                or self._kept_in_a_row >= self.max_kept):
            return False
        d2 = (st.x_m - self._at[0]) ** 2 + (st.y_m - self._at[1]) ** 2
        deb = getattr(self.surface, "debris", None)
        if deb is not None and deb.size:
            # debris flying in the mud carries no resultant: its motion alone does not
            # call for a new surface (`max_kept` bounds the wait for it to land)
            d2[deb] = 0.0
        return bool(np.max(d2) < tol * tol)

    def apply(self, sim, n_steps) -> None:
        """Refresh the pressure forces if due, before `n_steps` DEM steps of `sim`."""
        if sim is not self._sim:
            if self._sim is not None:
                self._work_before_J += self._sim.external_work_J
            self._sim = sim
            self._since = self.refresh_steps
            self._at = None
        if self.pressure_Pa == 0.0:
            return
        if self._since >= self.refresh_steps and self._moved_little(sim.state):
            self._since = 0
            self.n_kept += 1
            self._kept_in_a_row += 1
        if self._since >= self.refresh_steps:
            mem = None if self.members is None else self.members(sim)
            fx, fy, self.surface = pressure_forces(
                sim.state, self.pressure_Pa, self.x_left_m, self.x_right_m, self.probe_m,
                self.spacing_m, mem, closed=self.closed, centre_m=self.centre_m,
                y_bottom_m=self.y_bottom_m, finder=self.finder)
            sim.external_force_N = np.column_stack([fx, fy])
            self._at = (sim.state.x_m.copy(), sim.state.y_m.copy())
            self._kept_in_a_row = 0
            self._since = 0
            self.n_refresh += 1
        self._since += int(n_steps)
