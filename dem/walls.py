"""Rigid line-segment walls (platens, side walls, cutter faces).

Each wall is a segment A-B that translates with a velocity the caller may change
between steps (servo control: change `Walls.set_velocity` in a `Simulation.run`
callback). Contacts with disks use the linear law of `dem.params` with the
wall's own stiffness, friction and damping; the contact point is the closest
point of the segment, so a convex corner made of two segments acts on a disk
touching both ends (use overlapping segments only where the corner matters).

After each step the wall holds the force the particles exert on it
(``force_N``) and the cumulative work it has done on them (``work_J``:
``sum F_wall->particles . v_wall dt``, trapezoidal), the boundary work of the
energy balance.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import DemError
from .kernels.layout import (WAX, WAY, WBX, WBY, WVX, WVY, WKN, WKS, WMU, WZN, WZS, WFX,
                             WFY, WWORK, NWF)

__all__ = ["Walls"]


class Walls:
    """A set of segment walls (SoA rows of the float array ``F``, see
    `dem.kernels.layout`)."""

    def __init__(self):
        self.F = np.zeros((NWF, 0))
        self.names: list[str] = []

    def __len__(self):
        return self.F.shape[1]

    def add(self, x0_m, y0_m, x1_m, y1_m, velocity_m_s=(0.0, 0.0), friction=0.0,
            kn_N_m=None, ks_N_m=None, normal_damping_ratio=0.0, shear_damping_ratio=0.0,
            name=None) -> int:
        """Add a segment wall; returns its index.

        Parameters
        ----------
        x0_m, y0_m, x1_m, y1_m : float
            End points A and B. [m]
        velocity_m_s : (float, float)
            Translation velocity (vx, vy). [m/s]
        friction : float
            Coulomb friction coefficient with particles. [-]
        kn_N_m, ks_N_m : float, optional
            Contact stiffnesses; default the particle contact's ``kn = t E_c`` and ``ks``. [N/m]
        normal_damping_ratio, shear_damping_ratio : float
            Viscous damping, fraction of critical with the particle mass. [-]
        name : str, optional
            Label used in messages and `Simulation.wall_table`. [-]
        """
        vals = [x0_m, y0_m, x1_m, y1_m, *velocity_m_s]
        if len(vals) != 6 or not all(math.isfinite(float(v)) for v in vals):
            raise DemError(f"Walls.add: end points and velocity must be finite numbers, got {vals}")
        if (x0_m, y0_m) == (x1_m, y1_m):
            raise DemError(f"Walls.add: wall {name or len(self)} has zero length")
        if not (float(friction) >= 0):
            raise DemError(f"Walls.add: friction={friction!r} must be >= 0")
        for nm, v in (("kn_N_m", kn_N_m), ("ks_N_m", ks_N_m)):
            if v is not None and not (float(v) > 0):
                raise DemError(f"Walls.add: {nm}={v!r} must be > 0")
        for nm, v in (("normal_damping_ratio", normal_damping_ratio),
                      ("shear_damping_ratio", shear_damping_ratio)):
            if not (0.0 <= float(v) < 1.0):
                raise DemError(f"Walls.add: {nm}={v!r} must be in [0, 1)")
        col = np.zeros((NWF, 1))
        col[WAX], col[WAY], col[WBX], col[WBY] = x0_m, y0_m, x1_m, y1_m
        col[WVX], col[WVY] = velocity_m_s
        col[WKN] = np.nan if kn_N_m is None else kn_N_m
        col[WKS] = np.nan if ks_N_m is None else ks_N_m
        col[WMU], col[WZN], col[WZS] = friction, normal_damping_ratio, shear_damping_ratio
        self.F = np.concatenate([self.F, col], axis=1)
        self.names.append(str(name) if name is not None else f"wall{len(self.names)}")
        return len(self) - 1

    def index(self, wall) -> int:
        """Index of a wall given by index or name."""
        if isinstance(wall, str):
            if wall not in self.names:
                raise DemError(f"wall {wall!r} not found; walls are {self.names}")
            return self.names.index(wall)
        k = int(wall)
        if not (0 <= k < len(self)):
            raise DemError(f"wall index {wall} out of range 0..{len(self) - 1}")
        return k

    def set_velocity(self, wall, vx_m_s, vy_m_s) -> None:
        """Change the translation velocity of a wall (takes effect next step). [m/s]"""
        k = self.index(wall)
        if not (math.isfinite(vx_m_s) and math.isfinite(vy_m_s)):
            raise DemError(f"Walls.set_velocity: wall {self.names[k]}: velocity must be finite")
        self.F[WVX, k] = vx_m_s
        self.F[WVY, k] = vy_m_s

    @property
    def segments_m(self) -> np.ndarray:
        """Current end points, one row (x0, y0, x1, y1) per wall. [m]"""
        return self.F[[WAX, WAY, WBX, WBY]].T.copy()

    @property
    def velocity_m_s(self) -> np.ndarray:
        """Velocities, one row (vx, vy) per wall. [m/s]"""
        return self.F[[WVX, WVY]].T.copy()

    @property
    def force_N(self) -> np.ndarray:
        """Force exerted by the particles on each wall at the last step, rows (fx, fy). [N]"""
        return self.F[[WFX, WFY]].T.copy()

    @property
    def work_J(self) -> np.ndarray:
        """Cumulative work done by each wall on the particles. [J]"""
        return self.F[WWORK].copy()

    def _fill_defaults(self, kn, ks):
        F = self.F
        F[WKN] = np.where(np.isnan(F[WKN]), kn, F[WKN])
        F[WKS] = np.where(np.isnan(F[WKS]), ks, F[WKS])
