"""Confining (bottom-hole mud) pressure on the free rock surface.

The free surface is the upper envelope of the particles dilated by a probe
radius (a ball of that radius rolled over the rock from above cannot enter
gaps narrower than itself): sampled on a grid, it is a connected chain of
short segments, each owned by the exposed particle whose dilated circle
forms it. A segment of direction (dx, dy), traversed with the rock below,
carries the pressure force ``p t (dy, -dx)``; each particle receives the sum
over its segments at its centre (the envelope arcs are centred on their
owners, so the force has no moment about the particle: mud carries no shear).

Notes
-----
For any open chain from A to B the total is ``p t (B_y - A_y, A_x - B_x)``,
i.e. ``p t`` times the chord, whatever the shape; a closed chain gets no net
force, and the segment forces (at the segment mid-points) no net moment,
because ``sum m_k x (dy_k, -dx_k) = -sum d(|r|^2 / 2) = 0``. The surface is
re-found each time forces are computed, so it follows the cut. Limitation:
the envelope is a height function y(x), so overhangs get no pressure from
below.

The engine has no external-force input (see /tmp/dem_requests.md), so
`PressureLoad` applies the forces as velocity impulses ``F dt_chunk / m`` at
the start of each chunk of DEM steps and books the kinetic energy each kick adds into the
simulation's injected energy so its energy balance still closes; ``work_J``
reports the work ``sum F . dx`` of the pressure forces.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DemError
from ..state import FIX_X, FIX_Y

__all__ = ["Surface", "free_surface", "surface_chain_forces", "pressure_forces",
           "PressureLoad"]


@dataclass
class Surface:
    """A sampled free surface: vertices ``x_m, y_m`` and the owner particle of each."""

    x_m: np.ndarray
    y_m: np.ndarray
    owner: np.ndarray

    @property
    def exposed(self) -> np.ndarray:
        """Indices of the particles on the chain, left to right, no repeats. [-]"""
        o = self.owner[np.r_[True, self.owner[1:] != self.owner[:-1]]]
        _, first = np.unique(o, return_index=True)
        return o[np.sort(first)]


def free_surface(x_m, y_m, r_m, x_left_m, x_right_m, probe_m=None, spacing_m=None,
                 members=None) -> Surface:
    """The free-surface chain between two abscissae.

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
    """
    x = np.asarray(x_m, float)
    y = np.asarray(y_m, float)
    r = np.asarray(r_m, float)
    if not (x.shape == y.shape == r.shape):
        raise DemError("free_surface: x_m, y_m and r_m must have the same shape")
    if not (x_right_m > x_left_m):
        raise DemError(f"free_surface: x_right_m={x_right_m} must exceed x_left_m={x_left_m}")
    idx = np.arange(x.size) if members is None else np.flatnonzero(np.asarray(members, bool))
    if idx.size == 0:
        raise DemError("free_surface: no member particles")
    rmin = float(r[idx].min())
    probe = rmin if probe_m is None else float(probe_m)
    h = 0.25 * rmin if spacing_m is None else float(spacing_m)
    if not (probe >= 0 and h > 0):
        raise DemError(f"free_surface: probe_m={probe_m!r} must be >= 0, spacing_m > 0")
    n = max(2, int(np.ceil((x_right_m - x_left_m) / h)) + 1)
    xg = np.linspace(x_left_m, x_right_m, n)
    R = r[idx] + probe
    # only particles near the top of their column can own the envelope
    top = y[idx] + R
    best = np.full(n, -np.inf)
    own = np.full(n, -1, dtype=np.int64)
    order = np.argsort(-top)
    for k in order:
        lo = np.searchsorted(xg, x[idx[k]] - R[k])
        hi = np.searchsorted(xg, x[idx[k]] + R[k], side="right")
        if lo >= hi or top[k] <= best[lo:hi].min():
            continue
        dx = xg[lo:hi] - x[idx[k]]
        hk = y[idx[k]] + np.sqrt(np.maximum(R[k] ** 2 - dx ** 2, 0.0))
        better = hk > best[lo:hi]
        best[lo:hi] = np.where(better, hk, best[lo:hi])
        own[lo:hi] = np.where(better, idx[k], own[lo:hi])
    if np.any(own < 0):
        k = int(np.argmax(own < 0))
        raise DemError(f"free_surface: no particle under x = {xg[k]:.6g} m; the chain is broken")
    return Surface(xg, best, own)


def surface_chain_forces(x_m, y_m, owner, pressure_Pa, thickness_m=1.0, closed=False,
                         n_particles=None):
    """Pressure forces of a chain of vertices owned by particles.

    Each segment's force ``p t (dy, -dx)`` is shared equally by the owners of
    its two end vertices.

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

    Returns
    -------
    fx_N, fy_N : ndarray
        Force on each particle. [N]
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
    sx, sy = 0.5 * p * thickness_m * dy, -0.5 * p * thickness_m * dx
    n = int(o.max()) + 1 if n_particles is None else int(n_particles)
    fx = np.bincount(o[:-1], sx, n) + np.bincount(o[1:], sx, n)
    fy = np.bincount(o[:-1], sy, n) + np.bincount(o[1:], sy, n)
    return fx, fy


def pressure_forces(state, pressure_Pa, x_left_m, x_right_m, probe_m=None, spacing_m=None,
                    members=None):
    """Pressure force on every particle of a state (zero off the surface).

    Parameters
    ----------
    state : dem.State
        The assembly.
    pressure_Pa : float
        Mud pressure. [Pa]
    x_left_m, x_right_m : float
        Ends of the chain. [m]
    probe_m, spacing_m, members
        See `free_surface`.

    Returns
    -------
    fx_N, fy_N : ndarray, shape (N,)
        [N]
    surface : Surface
    """
    s = free_surface(state.x_m, state.y_m, state.r_m, x_left_m, x_right_m, probe_m,
                     spacing_m, members)
    fx, fy = surface_chain_forces(s.x_m, s.y_m, s.owner, pressure_Pa, state.thickness_m,
                                  n_particles=state.n)
    return fx, fy, s


class PressureLoad:
    """Applies the mud pressure to a running `dem.Simulation` between chunks.

    Call ``apply(sim, n_steps)`` before each chunk of `n_steps` DEM steps: it
    re-finds the surface, kicks the free degrees of freedom by
    ``F n_steps dt / m`` and books the work of the previous chunk's forces.

    Parameters
    ----------
    pressure_Pa : float
        Mud pressure. [Pa]
    x_left_m, x_right_m : float
        Ends of the chain. [m]
    probe_m, spacing_m : float, optional
        See `free_surface`. [m]
    members : callable, optional
        ``members(sim) -> bool array`` choosing the rock particles each time.
    refresh_steps : int
        DEM steps between re-finding the surface (the forces are kept in
        between: the surface moves little in that time, and finding it costs
        far more than a few DEM steps). [-]
    """

    def __init__(self, pressure_Pa, x_left_m, x_right_m, probe_m=None, spacing_m=None,
                 members=None, refresh_steps=100):
        p = float(pressure_Pa)
        if not (np.isfinite(p) and p >= 0):
            raise DemError(f"PressureLoad: pressure_Pa={pressure_Pa!r} must be >= 0")
        self.pressure_Pa = p
        self.x_left_m, self.x_right_m = float(x_left_m), float(x_right_m)
        self.probe_m, self.spacing_m, self.members = probe_m, spacing_m, members
        self._f = None
        self._x0 = None
        self.surface = None
        self.work_J = 0.0
        self.refresh_steps = int(refresh_steps)
        if self.refresh_steps < 1:
            raise DemError(f"PressureLoad: refresh_steps={refresh_steps!r} must be >= 1")
        self._since = None
        self._forces = None

    def _book(self, sim):
        st = sim.state
        if self._f is not None:
            w = float(np.dot(self._f[0], st.x_m - self._x0[0])
                      + np.dot(self._f[1], st.y_m - self._x0[1]))
            self.work_J += w

    def apply(self, sim, n_steps):
        """Book the last chunk's work and kick for the next `n_steps` steps."""
        st = sim.state
        self._book(sim)
        if self.pressure_Pa == 0.0:
            self._f = None
            return
        if (self._forces is None or self._forces[0].size != st.n
                or self._since >= self.refresh_steps):
            mem = None if self.members is None else self.members(sim)
            fx, fy, self.surface = pressure_forces(st, self.pressure_Pa, self.x_left_m,
                                                   self.x_right_m, self.probe_m,
                                                   self.spacing_m, mem)
            self._forces = (fx, fy)
            self._since = 0
        self._since += int(n_steps)
        fx, fy = self._forces
        fx = np.where(st.fixed & FIX_X, 0.0, fx)
        fy = np.where(st.fixed & FIX_Y, 0.0, fy)
        tau = int(n_steps) * sim.dt_s
        ke0 = float(np.sum(st.mass_kg * (st.vx_m_s ** 2 + st.vy_m_s ** 2)))
        st.vx_m_s[:] += fx * tau / st.mass_kg
        st.vy_m_s[:] += fy * tau / st.mass_kg
        ke1 = float(np.sum(st.mass_kg * (st.vx_m_s ** 2 + st.vy_m_s ** 2)))
        # the engine has no external-force term: the kick's kinetic energy is what
        # the pressure injects, booked so the engine's energy balance still closes
        sim._injected_J += 0.5 * (ke1 - ke0)
        self._f = (fx, fy)
        self._x0 = (st.x_m.copy(), st.y_m.copy())
