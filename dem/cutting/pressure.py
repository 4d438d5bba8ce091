"""Confining (bottom-hole mud) pressure on the free rock surface, as particle forces.

The free surface is found as a chain of exposed particles: the envelope of the
particles dilated by a probe radius (a ball of that radius rolled over the rock
cannot enter gaps narrower than itself), sampled on a grid. For the top of a
specimen it is a height function y(x) between two abscissae (`free_surface`);
for a body in free space a radius function r(phi) about a centre
(`closed_surface`). Each vertex is owned by the particle whose dilated circle
forms it and is then moved back onto that particle's own circle, so the loaded
line runs along the particles' real surfaces where they are exposed and bridges
the gaps between them (mud does not enter those).

Forces (`surface_chain_forces`): a chain segment of direction (dx, dy),
traversed with the rock on its right, carries ``f = p t (dy, -dx)`` (normal,
inward: mud carries no shear). A segment between two vertices of one particle
is a chord of that particle's circle, whose normal passes through its centre:
its force goes to that particle. A segment bridging two particles a, b is split
``lambda f`` to a and ``(1 - lambda) f`` to b with lambda chosen so that the two
parts, applied at the centres, have the segment's own line of action (the lever
rule: ``lambda = ((m - c_b) x f) / ((c_a - c_b) x f)``, m the mid-point; 1/2
where that is undefined or outside [0, 1]). Every particle's force therefore
acts at its centre (no moment on it), each particle gets p times its share of
the chain, and the forces are statically equivalent to the pressure on the
polygon (except on a bridging segment where lambda falls back to 1/2: there the
total force is still exact but its line of action is shifted).

Notes
-----
For an open chain from A to B the total is ``p t (B_y - A_y, A_x - B_x)``,
``p t`` times the chord, whatever the shape (the open chain is extended
horizontally to the end abscissae, so a specimen between side walls gets
``F_y = -p t (x_right - x_left)`` exactly; where the rock has left an end, the
chain stops at the last grid point over the rock). A closed chain gets no net force and
no net moment: ``sum m_k x f_k = -p t sum m_k . d_k = -p t sum d(|r|^2 / 2) = 0``.
The surface is re-found every `PressureLoad.refresh_steps` steps, so it follows
the cut. Limitation: the envelope is a height (or radius) function, so
overhangs get no pressure from below.

`PressureLoad` sets the forces as the simulation's external loads
(`dem.Simulation.external_force_N`); the engine adds them to the unbalanced
force at every step (local damping acts on them, as PFC does) and books their
work as ``EnergyBalance.external_work_J``, so the energy balance closes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DemError

__all__ = ["Surface", "free_surface", "closed_surface", "surface_chain_forces",
           "pressure_forces", "PressureLoad"]


@dataclass
class Surface:
    """A sampled free surface: vertices ``x_m, y_m`` (on the dilated envelope) and
    the owner particle of each; ``closed`` for a chain around a body."""

    x_m: np.ndarray
    y_m: np.ndarray
    owner: np.ndarray
    closed: bool = False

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
    reach = float(np.max(np.hypot(qx, qy) + R))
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
    d = np.hypot(dx, dy)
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


def pressure_forces(state, pressure_Pa, x_left_m=None, x_right_m=None, probe_m=None,
                    spacing_m=None, members=None, closed=False, centre_m=None):
    """Pressure force on every particle of a state (zero off the surface).

    Parameters
    ----------
    state : dem.State
        The assembly.
    pressure_Pa : float
        Mud pressure. [Pa]
    x_left_m, x_right_m : float
        Ends of an open chain (required unless `closed`). [m]
    probe_m, spacing_m, members
        See `free_surface` (`spacing_m` is not used for a closed chain).
    closed : bool
        A chain all round the body (`closed_surface`, about `centre_m`). [-]
    centre_m : (float, float), optional
        See `closed_surface`. [m]

    Returns
    -------
    fx_N, fy_N : ndarray, shape (N,)
        [N]
    surface : Surface
        As found (vertices on the dilated envelope).
    """
    x, y, r = state.x_m, state.y_m, state.r_m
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
    the surface and sets ``sim.external_force_N`` to the chain forces (zero
    elsewhere); in between the forces stay on the particles they were found for.
    The load owns the simulation's external forces.

    Parameters
    ----------
    pressure_Pa : float
        Mud pressure. [Pa]
    x_left_m, x_right_m : float, optional
        Ends of the chain (required unless `closed`). [m]
    probe_m, spacing_m : float, optional
        See `free_surface`. [m]
    members : callable, optional
        ``members(sim) -> bool array`` choosing the rock particles each time.
    refresh_steps : int
        DEM steps between re-finding the surface (finding it costs far more than
        a few DEM steps, and the surface moves little in that time). [-]
    closed : bool
        Load a body all round (`closed_surface`) instead of a top surface. [-]
    centre_m : (float, float), optional
        Centre of the closed chain; default the centroid each time. [m]
    """

    def __init__(self, pressure_Pa, x_left_m=None, x_right_m=None, probe_m=None,
                 spacing_m=None, members=None, refresh_steps=100, closed=False,
                 centre_m=None):
        p = float(pressure_Pa)
        if not (np.isfinite(p) and p >= 0):
            raise DemError(f"PressureLoad: pressure_Pa={pressure_Pa!r} must be >= 0")
        if not closed and (x_left_m is None or x_right_m is None):
            raise DemError("PressureLoad: an open chain needs x_left_m and x_right_m")
        self.pressure_Pa = p
        self.x_left_m = None if x_left_m is None else float(x_left_m)
        self.x_right_m = None if x_right_m is None else float(x_right_m)
        self.probe_m, self.spacing_m, self.members = probe_m, spacing_m, members
        self.closed, self.centre_m = bool(closed), centre_m
        self.refresh_steps = int(refresh_steps)
        if self.refresh_steps < 1:
            raise DemError(f"PressureLoad: refresh_steps={refresh_steps!r} must be >= 1")
        self.surface = None
        self.n_refresh = 0
        self._sim = None
        self._since = 0
        self._work_before_J = 0.0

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

    def apply(self, sim, n_steps) -> None:
        """Refresh the chain forces if due, before `n_steps` DEM steps of `sim`."""
        if sim is not self._sim:
            if self._sim is not None:
                self._work_before_J += self._sim.external_work_J
            self._sim = sim
            self._since = self.refresh_steps
        if self.pressure_Pa == 0.0:
            return
        if self._since >= self.refresh_steps:
            mem = None if self.members is None else self.members(sim)
            fx, fy, self.surface = pressure_forces(
                sim.state, self.pressure_Pa, self.x_left_m, self.x_right_m, self.probe_m,
                self.spacing_m, mem, closed=self.closed, centre_m=self.centre_m)
            sim.external_force_N = np.column_stack([fx, fy])
            self._since = 0
            self.n_refresh += 1
        self._since += int(n_steps)
