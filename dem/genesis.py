"""Specimen genesis: a bonded-disk rock specimen built the PFC way.

The procedure is the material-genesis procedure of Potyondy & Cundall (2004), §2.2,
for a 2D assembly of disks in a rectangular vessel of frictionless walls:

1. *Compact initial assembly* -- radii drawn uniformly in ``[R_min, ratio R_min]``
   until the disk area fills ``(1 - n)`` of the vessel (``n`` the target 2D porosity),
   disks placed at random, without overlap, at half their final radius, then grown
   to full size and allowed to rearrange without friction.
2. *Install the isotropic stress* -- all radii are scaled by one common factor
   (a servo on the radii, so the vessel keeps its size) until the mean wall stress is
   ``sigma_0`` (about 1 % of UCS: low, but not zero, which limits locked-in forces);
   the stress is read only at static equilibrium (mean unbalanced force below
   ``equilibrium_ratio`` of the mean contact force).
3. *Eliminate floaters* -- a particle with fewer than ``n_f = 3`` contacts (balls
   or walls) is moved and grown to the largest disk that fits in its cage, which
   touches three neighbours, then enlarged by half the bond gap so the touches
   count while adding a negligible force; repeated until no floater is left.
   (P&C grow floaters in place; filling the cage reaches three contacts without
   pushing neighbours apart, so no re-relaxation is needed.)
4. *Install bonds* -- a parallel bond at every ball pair whose gap is at most
   ``bond_gap_rel`` times the mean radius.

The packing uses its own small Numba kernel (frictionless linear springs, local
damping, four fixed walls, a cell list rebuilt every step): it needs none of the
bonded machinery of :mod:`dem.engine`, and keeping it here lets genesis run before
an engine is configured. The result, :class:`Specimen`, is plain arrays plus the
settings and seed that made them; ``Specimen.to_npz``/``from_npz`` store it
without pickle so a calibrated specimen is reused, not rebuilt.

*Graded specimens* (``fine_layer_m > 0``, ``fine_factor = k > 1``): the top layer
of thickness ``h_f`` (a cutting zone) gets radii drawn in ``[R_min/k, ratio
R_min/k]`` for ``(1 - n) W h_f`` of solid area, the body below the usual ones; each
particle is placed in its own layer at step 1 and the whole assembly is then
grown, stressed, cleared of floaters and bonded together in the one vessel, so
the interface is packed and bonded like the bulk (no wall between the layers).
The time step and the equilibration budget follow the fine particles. Fine
particles 3x smaller than the coarse ones cannot pass through the pores of the
body (the largest disk in the throat of three touching disks of radius R is 0.15 R);
beyond about k = 6 the finest can, so the grading is then looser near the interface.

Porosity is the 2D porosity ``1 - (covered area)/(window area)``, measured in the
interior window two largest radii in from the walls (the band along a wall is
looser and layered; P&C measure in interior circles too). DOMAIN.md's 18 % is a
3D/PFC3D figure; PFC2D practice, and the default target here, is ``n = 0.16``.
The target sets the number of disks; radius scaling to ``sigma_0`` then ends at
the jamming density of a frictionless random packing, which for these disks is
close to it (measured 0.157-0.170), and genesis raises if the achieved interior
porosity is further than ``porosity_tolerance`` (0.02) from the target.

References
----------
Potyondy, D.O. and Cundall, P.A. (2004). A bonded-particle model for rock.
International Journal of Rock Mechanics and Mining Sciences 41(8), 1329-1364.
https://doi.org/10.1016/j.ijrmms.2004.09.011
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import DemError
from .jit import njit

__all__ = ["GenesisSettings", "Specimen", "make_specimen", "ball_contacts",
           "count_ball_contacts", "specimen_porosity"]

_FORMAT_VERSION = 1


@dataclass(frozen=True)
class GenesisSettings:
    """Everything that determines a specimen (with the seed).

    Parameters
    ----------
    width_m : float
        Inner width of the vessel. [m]
    height_m : float
        Inner height of the vessel. [m]
    r_min_m : float
        Smallest particle radius. [m]
    radius_ratio : float
        Largest over smallest radius, ``R_max / R_min``. [-]
    porosity : float
        Target 2D porosity; sets the number of disks, ``sum(pi r^2) = (1 - n) W H``. [-]
    isotropic_stress_Pa : float
        Isotropic stress installed by radius scaling (P&C: about 1 % of UCS). [Pa]
    stress_tolerance : float
        Relative tolerance on the installed isotropic stress. [-]
    contact_modulus_Pa : float
        Contact modulus ``E_c`` of the packing springs (ball stiffness ``2 t E_c``,
        so a ball-ball contact of two balls in series is ``t E_c``). [Pa]
    density_kg_m3 : float
        Particle density. [kg/m^3]
    thickness_m : float
        Out-of-plane thickness of every disk (PFC2D: 1 m). [m]
    min_contacts : int
        Floater threshold ``n_f``: fewer ball contacts than this is a floater. [-]
    bond_gap_rel : float
        Largest gap, relative to the mean radius, of a pair that is bonded. [-]
    local_damping : float
        Local damping coefficient of the packing phase (P&C: 0.7). [-]
    equilibrium_ratio : float
        Static equilibrium: mean unbalanced force below this fraction of the mean
        contact force. The stress is read only at equilibrium; a servo reading a
        still-moving packing overshoots into an unjammed state near jamming. [-]
    max_floater_passes : int
        Floater-elimination passes before giving up. [-]
    porosity_tolerance : float
        Largest accepted ``|achieved - target|`` porosity; genesis raises beyond. [-]
    fine_layer_m : float
        Thickness of a top layer (``y > H - fine_layer_m``) of finer particles, a
        graded specimen (0: uniform). [m]
    fine_factor : float
        Coarse over fine radius, ``R_min / R_min,fine``, in the top layer; the fine
        radii keep ``radius_ratio``. [-]
    """

    width_m: float = 25.0e-3
    height_m: float = 50.0e-3
    r_min_m: float = 0.35e-3
    radius_ratio: float = 1.8
    porosity: float = 0.16
    isotropic_stress_Pa: float = 0.1e6
    stress_tolerance: float = 0.1
    contact_modulus_Pa: float = 40.0e9
    density_kg_m3: float = 2650.0
    thickness_m: float = 1.0
    min_contacts: int = 3
    bond_gap_rel: float = 1.0e-6
    local_damping: float = 0.7
    equilibrium_ratio: float = 1.0e-3
    max_floater_passes: int = 20
    porosity_tolerance: float = 0.02
    fine_layer_m: float = 0.0
    fine_factor: float = 1.0

    def __post_init__(self):
        positive = ("width_m", "height_m", "r_min_m", "isotropic_stress_Pa",
                    "stress_tolerance", "contact_modulus_Pa", "density_kg_m3",
                    "thickness_m")
        for name in positive:
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise DemError(f"GenesisSettings.{name} must be a positive finite "
                               f"number, got {value!r}")
        if not 1.0 <= self.radius_ratio <= 10.0:
            raise DemError(f"GenesisSettings.radius_ratio must be in [1, 10], "
                           f"got {self.radius_ratio!r}")
        if not 0.05 <= self.porosity <= 0.5:
            raise DemError(f"GenesisSettings.porosity must be a 2D porosity in "
                           f"[0.05, 0.5], got {self.porosity!r}")
        if not 0.0 <= self.local_damping < 1.0:
            raise DemError(f"GenesisSettings.local_damping must be in [0, 1), "
                           f"got {self.local_damping!r}")
        if self.min_contacts < 0 or self.bond_gap_rel < 0:
            raise DemError("GenesisSettings.min_contacts and bond_gap_rel must be >= 0, "
                           f"got {self.min_contacts!r}, {self.bond_gap_rel!r}")
        if not (np.isfinite(self.fine_layer_m) and 0.0 <= self.fine_layer_m < self.height_m):
            raise DemError(f"GenesisSettings.fine_layer_m must be in [0, height_m="
                           f"{self.height_m}), got {self.fine_layer_m!r}")
        if not (np.isfinite(self.fine_factor) and 1.0 <= self.fine_factor <= 10.0):
            raise DemError(f"GenesisSettings.fine_factor must be in [1, 10], "
                           f"got {self.fine_factor!r}")
        if self.graded:
            coarse_h = self.height_m - self.fine_layer_m
            if min(self.fine_layer_m, coarse_h) < 4 * self.r_max_m:
                raise DemError(f"graded specimen: fine layer {self.fine_layer_m} m and "
                               f"coarse body {coarse_h} m must each be at least 4 coarse "
                               f"radii, 2 diameters ({4 * self.r_max_m} m) thick")
        size = min(self.width_m, self.height_m) / (self.r_min_m * self.radius_ratio)
        if size < 8:
            raise DemError(f"vessel {self.width_m} m x {self.height_m} m is under 8 "
                           f"particle diameters across (r_min_m={self.r_min_m})")

    @property
    def r_max_m(self) -> float:
        """Largest particle radius. [m]"""
        return self.r_min_m * self.radius_ratio

    @property
    def graded(self) -> bool:
        """True for a specimen with a finer top layer. [-]"""
        return self.fine_layer_m > 0 and self.fine_factor > 1.0

    @property
    def r_min_fine_m(self) -> float:
        """Smallest radius of the fine top layer (``R_min`` if not graded). [m]"""
        return self.r_min_m / self.fine_factor if self.graded else self.r_min_m

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- kernels
@njit
def _build_cells(x, y, cell, ncx, ncy, head, nxt):
    head[:] = -1
    for i in range(x.shape[0]):
        cx = min(max(int(x[i] / cell), 0), ncx - 1)
        cy = min(max(int(y[i] / cell), 0), ncy - 1)
        c = cy * ncx + cx
        nxt[i] = head[c]
        head[c] = i


@njit
def _forces(x, y, r, W, H, kbb, kbw, cell, ncx, ncy, head, nxt, fx, fy, fwall):
    """Frictionless linear springs between overlapping disks and with the 4 walls.

    ``fwall`` gets the compressive force on the left, right, bottom, top walls.
    """
    n = x.shape[0]
    fx[:] = 0.0
    fy[:] = 0.0
    fwall[:] = 0.0
    _build_cells(x, y, cell, ncx, ncy, head, nxt)
    for i in range(n):
        cx = min(max(int(x[i] / cell), 0), ncx - 1)
        cy = min(max(int(y[i] / cell), 0), ncy - 1)
        for dy in range(-1, 2):
            ky = cy + dy
            if ky < 0 or ky >= ncy:
                continue
            for dx in range(-1, 2):
                kx = cx + dx
                if kx < 0 or kx >= ncx:
                    continue
                j = head[ky * ncx + kx]
                while j >= 0:
                    if j > i:
                        ddx = x[j] - x[i]
                        ddy = y[j] - y[i]
                        d2 = ddx * ddx + ddy * ddy
                        rs = r[i] + r[j]
                        if d2 < rs * rs and d2 > 0.0:
                            d = np.sqrt(d2)
                            f = kbb * (rs - d)
                            ux = ddx / d
                            uy = ddy / d
                            fx[i] -= f * ux
                            fy[i] -= f * uy
                            fx[j] += f * ux
                            fy[j] += f * uy
                    j = nxt[j]
        ov = r[i] - x[i]
        if ov > 0:
            fx[i] += kbw * ov
            fwall[0] += kbw * ov
        ov = x[i] + r[i] - W
        if ov > 0:
            fx[i] -= kbw * ov
            fwall[1] += kbw * ov
        ov = r[i] - y[i]
        if ov > 0:
            fy[i] += kbw * ov
            fwall[2] += kbw * ov
        ov = y[i] + r[i] - H
        if ov > 0:
            fy[i] -= kbw * ov
            fwall[3] += kbw * ov


@njit
def _relax(x, y, vx, vy, r, m, W, H, kbb, kbw, dt, alpha, nsteps, grow, ratio_tol):
    """Leapfrog cycles with local damping; radii multiplied by ``grow`` each step.

    Stops early (checked every 50 cycles) once the mean unbalanced force is below
    ``ratio_tol`` times the mean wall-and-contact force scale, i.e. at static
    equilibrium. Returns the wall forces (left, right, bottom, top) of the last
    cycle, the kinetic energy and the number of cycles run.
    """
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, r[i])
    rmax *= grow ** nsteps
    cell = 2.0 * rmax
    ncx = max(int(W / cell), 1)
    ncy = max(int(H / cell), 1)
    cell = max(W / ncx, H / ncy)
    head = np.empty(ncx * ncy, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    fx = np.empty(n)
    fy = np.empty(n)
    fw = np.zeros(4)
    step = 0
    while step < nsteps:
        if grow != 1.0:
            for i in range(n):
                r[i] *= grow
        _forces(x, y, r, W, H, kbb, kbw, cell, ncx, ncy, head, nxt, fx, fy, fw)
        for i in range(n):
            # local damping (P&C eq. 2): a force opposing motion, a fraction of |F|
            gx = fx[i] - alpha * abs(fx[i]) * np.sign(vx[i])
            gy = fy[i] - alpha * abs(fy[i]) * np.sign(vy[i])
            vx[i] += dt * gx / m[i]
            vy[i] += dt * gy / m[i]
            x[i] += dt * vx[i]
            y[i] += dt * vy[i]
        step += 1
        if ratio_tol > 0.0 and step % 50 == 0:
            unbalanced = 0.0
            for i in range(n):
                unbalanced += np.sqrt(fx[i] * fx[i] + fy[i] * fy[i])
            # force scale: the mean contact force implied by the wall stress
            scale = (fw[0] + fw[1] + fw[2] + fw[3]) * 2.0 * rmax / (W + H)
            if scale > 0.0 and unbalanced / n < ratio_tol * scale:
                break
    ke = 0.0
    for i in range(n):
        ke += 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i])
    return fw, ke, step


@njit
def _place_without_overlap(cand, r, W, ylo, yhi, placed_x, placed_y, n_placed, cell, ncx,
                           ncy, head, nxt):
    """Random sequential placement: accept a candidate centre if it overlaps nothing.

    Particle ``i`` is placed in the band ``ylo[i] <= y <= yhi[i]`` (its layer).
    Returns the number of particles placed and candidates used.
    """
    n = r.shape[0]
    used = 0
    while n_placed < n and used < cand.shape[0]:
        i = n_placed
        px = r[i] + cand[used, 0] * (W - 2 * r[i])
        py = ylo[i] + r[i] + cand[used, 1] * ((yhi[i] - ylo[i]) - 2 * r[i])
        used += 1
        cx = min(max(int(px / cell), 0), ncx - 1)
        cy = min(max(int(py / cell), 0), ncy - 1)
        ok = True
        for dy in range(-1, 2):
            ky = cy + dy
            if ky < 0 or ky >= ncy or not ok:
                continue
            for dx in range(-1, 2):
                kx = cx + dx
                if kx < 0 or kx >= ncx:
                    continue
                j = head[ky * ncx + kx]
                while j >= 0:
                    ddx = placed_x[j] - px
                    ddy = placed_y[j] - py
                    rs = r[i] + r[j]
                    if ddx * ddx + ddy * ddy < rs * rs:
                        ok = False
                        break
                    j = nxt[j]
                if not ok:
                    break
        if ok:
            placed_x[i] = px
            placed_y[i] = py
            c = cy * ncx + cx
            nxt[i] = head[c]
            head[c] = i
            n_placed += 1
    return n_placed, used


@njit
def _pairs_within(x, y, r, gap_max):
    """All pairs ``i < j`` with surface gap ``d - r_i - r_j <= gap_max`` (cell list)."""
    n = x.shape[0]
    rmax = 0.0
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for i in range(n):
        rmax = max(rmax, r[i])
        xmin = min(xmin, x[i])
        ymin = min(ymin, y[i])
        xmax = max(xmax, x[i])
        ymax = max(ymax, y[i])
    cell = 2.0 * rmax + gap_max
    ncx = int((xmax - xmin) / cell) + 1
    ncy = int((ymax - ymin) / cell) + 1
    head = -np.ones(ncx * ncy, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = int((y[i] - ymin) / cell) * ncx + int((x[i] - xmin) / cell)
        nxt[i] = head[c]
        head[c] = i
    cap = 8 * n + 16
    out = np.empty((cap, 2), dtype=np.int64)
    gaps = np.empty(cap)
    k = 0
    for i in range(n):
        cx = int((x[i] - xmin) / cell)
        cy = int((y[i] - ymin) / cell)
        for dy in range(-1, 2):
            ky = cy + dy
            if ky < 0 or ky >= ncy:
                continue
            for dx in range(-1, 2):
                kx = cx + dx
                if kx < 0 or kx >= ncx:
                    continue
                j = head[ky * ncx + kx]
                while j >= 0:
                    if j > i:
                        ddx = x[j] - x[i]
                        ddy = y[j] - y[i]
                        g = np.sqrt(ddx * ddx + ddy * ddy) - r[i] - r[j]
                        if g <= gap_max:
                            if k == cap:
                                cap *= 2
                                out2 = np.empty((cap, 2), dtype=np.int64)
                                out2[:k] = out[:k]
                                out = out2
                                gaps2 = np.empty(cap)
                                gaps2[:k] = gaps[:k]
                                gaps = gaps2
                            out[k, 0] = i
                            out[k, 1] = j
                            gaps[k] = g
                            k += 1
                    j = nxt[j]
    return out[:k], gaps[:k]


# --------------------------------------------------------------------------- helpers
def ball_contacts(positions_m, radii_m, gap_max_m=0.0):
    """Ball pairs whose surface gap is at most ``gap_max_m``, sorted.

    Parameters
    ----------
    positions_m : ndarray, shape (N, 2)
        Particle centres. [m]
    radii_m : ndarray, shape (N,)
        Particle radii. [m]
    gap_max_m : float
        Largest gap ``|x_i - x_j| - r_i - r_j`` counted as a contact. [m]

    Returns
    -------
    pairs : ndarray of int64, shape (M, 2)
        ``i < j``, lexicographically sorted.
    gaps_m : ndarray, shape (M,)
        The gap of each pair (negative = overlap). [m]
    """
    pos = np.ascontiguousarray(positions_m, dtype=float)
    rad = np.ascontiguousarray(radii_m, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2 or rad.shape != (pos.shape[0],):
        raise DemError(f"positions_m must be (N, 2) and radii_m (N,), got "
                       f"{pos.shape} and {rad.shape}")
    if pos.shape[0] < 2:
        return np.empty((0, 2), dtype=np.int64), np.empty(0)
    pairs, gaps = _pairs_within(pos[:, 0].copy(), pos[:, 1].copy(), rad, float(gap_max_m))
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order], gaps[order]


def count_ball_contacts(n, pairs):
    """Number of pairs each of ``n`` particles belongs to. [-]"""
    return np.bincount(np.asarray(pairs, dtype=np.int64).ravel(), minlength=n)


@njit
def _covered_fraction(x, y, r, x0, y0, x1, y1, h):
    """Fraction of the points of a square grid of spacing ``h`` in the window
    ``[x0, x1] x [y0, y1]`` that lie inside at least one disk."""
    nx = max(int((x1 - x0) / h), 1)
    ny = max(int((y1 - y0) / h), 1)
    hx = (x1 - x0) / nx
    hy = (y1 - y0) / ny
    cov = np.zeros((ny, nx), dtype=np.bool_)
    for k in range(x.shape[0]):
        ia = max(int((x[k] - r[k] - x0) / hx - 0.5), 0)
        ib = min(int((x[k] + r[k] - x0) / hx + 0.5), nx - 1)
        ja = max(int((y[k] - r[k] - y0) / hy - 0.5), 0)
        jb = min(int((y[k] + r[k] - y0) / hy + 0.5), ny - 1)
        r2 = r[k] * r[k]
        for j in range(ja, jb + 1):
            py = y0 + (j + 0.5) * hy - y[k]
            for i in range(ia, ib + 1):
                px = x0 + (i + 0.5) * hx - x[k]
                if px * px + py * py <= r2:
                    cov[j, i] = True
    return cov.sum() / (nx * ny)


def specimen_porosity(radii_m, width_m, height_m, positions_m=None, inset_m=0.0):
    """2D porosity of disks in the box ``[0, W] x [0, H]``. [-]

    Parameters
    ----------
    radii_m : array_like
        Disk radii. [m]
    width_m, height_m : float
        Box size. [m]
    positions_m : array_like, shape (N, 2), optional
        Disk centres; needed with ``inset_m``. [m]
    inset_m : float
        With ``inset_m > 0``, the porosity of the interior window inset by this
        distance from the walls, measured as the uncovered fraction of a grid of
        points of spacing ``R_min / 20``: it leaves out the looser, layered band
        along the walls, as P&C's interior measurement circles do. [m]

    Notes
    -----
    Without inset: ``n = 1 - sum(pi r_i^2) / (W H)`` (overlaps counted twice,
    negligible at the installed stress).
    """
    r = np.asarray(radii_m, dtype=float)
    if positions_m is None or inset_m <= 0:
        return 1.0 - float(np.sum(np.pi * r ** 2)) / (width_m * height_m)
    p = np.asarray(positions_m, dtype=float)
    if width_m <= 2 * inset_m or height_m <= 2 * inset_m:
        raise DemError(f"specimen_porosity: inset_m={inset_m} leaves no interior in "
                       f"{width_m} x {height_m} m")
    frac = _covered_fraction(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
                             r, inset_m, inset_m, width_m - inset_m, height_m - inset_m,
                             float(r.min()) / 20.0)
    return 1.0 - float(frac)


def _contact_counts(x, y, r, W, H, gap_tol):
    """Contacts per particle, ball-ball and ball-wall (a floater counts both, as in PFC)."""
    pairs, _ = ball_contacts(np.column_stack([x, y]), r, gap_tol)
    counts = count_ball_contacts(x.shape[0], pairs)
    for gap in (x - r, W - x - r, y - r, H - y - r):
        counts += gap <= gap_tol
    return counts


def _fill_cage(i, x, y, r, W, H, reach, overlap):
    """Move particle ``i`` and grow it to the largest disk that fits among its neighbours.

    The largest inscribed disk touches at least three neighbours (or walls), so the
    particle stops being a floater; it is then enlarged by ``overlap`` [m] so the
    touches count as contacts while carrying only a negligible force. The problem
    ``max rho  s.t.  |p - x_j| - r_j >= rho`` is solved with SLSQP from the
    particle's own position (a feasible start).
    """
    from scipy.optimize import minimize

    ri = r[i]
    d = np.hypot(x - x[i], y - y[i])
    nb = np.flatnonzero((d < reach + r) & (np.arange(x.shape[0]) != i))
    # unknowns scaled by the particle radius: SLSQP's tolerances are absolute
    xn, yn, rn = (x[nb] - x[i]) / ri, (y[nb] - y[i]) / ri, r[nb] / ri
    x0, y0 = x[i] / ri, y[i] / ri
    Ws, Hs = W / ri, H / ri

    def cons(z):
        px, py, rho = z
        balls = np.hypot(xn - px, yn - py) - rn - rho
        walls = np.array([x0 + px - rho, Ws - x0 - px - rho, y0 + py - rho,
                          Hs - y0 - py - rho])
        return np.concatenate([balls, walls])

    # the cage is searched only out to `reach`, so the disk may not outgrow it
    rho_max = 0.5 * reach / ri
    res = minimize(lambda z: -z[2], np.array([0.0, 0.0, 1.0]), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": cons}],
                   bounds=[(-rho_max, rho_max), (-rho_max, rho_max), (1.0, rho_max)],
                   options={"ftol": 1e-14, "maxiter": 300})
    z = res.x
    worst = float(np.min(cons(z)))
    if worst < -1e-3 or z[2] < 1.0:
        return  # keep the feasible start rather than a failed solve
    x[i] = x[i] + z[0] * ri
    y[i] = y[i] + z[1] * ri
    r[i] = (z[2] + min(worst, 0.0)) * ri + overlap


# --------------------------------------------------------------------------- specimen
@dataclass(frozen=True, eq=False)
class Specimen:
    """A bonded-disk specimen: arrays plus the settings and seed that made them.

    Attributes
    ----------
    positions_m : ndarray, shape (N, 2)
        Particle centres; the vessel is ``[0, width_m] x [0, height_m]``. [m]
    radii_m : ndarray, shape (N,)
        Particle radii. [m]
    bonds : ndarray of int64, shape (M, 2)
        Bonded pairs ``i < j``. [-]
    width_m, height_m, thickness_m : float
        Vessel width and height, disk thickness. [m]
    density_kg_m3 : float
        Particle density. [kg/m^3]
    seed : int
        Seed of ``numpy.random.default_rng`` that made it. [-]
    settings : dict
        :class:`GenesisSettings` as a dict.
    info : dict
        Achieved porosity, isotropic stress, floaters grown, cycles, run time.
    """

    positions_m: np.ndarray
    radii_m: np.ndarray
    bonds: np.ndarray
    width_m: float
    height_m: float
    thickness_m: float
    density_kg_m3: float
    seed: int
    settings: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def n_particles(self) -> int:
        return int(self.radii_m.shape[0])

    @property
    def n_bonds(self) -> int:
        return int(self.bonds.shape[0])

    @property
    def porosity(self) -> float:
        """2D porosity of the interior (inset two largest radii from the vessel). [-]"""
        return specimen_porosity(self.radii_m, self.width_m, self.height_m,
                                 self.positions_m, 2.0 * float(self.radii_m.max()))

    @property
    def masses_kg(self) -> np.ndarray:
        """Disk masses ``rho pi r^2 t``. [kg]"""
        return self.density_kg_m3 * np.pi * self.radii_m ** 2 * self.thickness_m

    @property
    def sha256(self) -> str:
        """Digest of the arrays (positions, radii, bonds): the specimen's identity."""
        h = hashlib.sha256()
        for a in (self.positions_m, self.radii_m, self.bonds):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()

    def carve_disk(self, diameter_m, centre_m=None) -> "Specimen":
        """A Brazilian disk: particles whose centre is inside the circle, and their bonds.

        Parameters
        ----------
        diameter_m : float
            Disk diameter. [m]
        centre_m : tuple of float, optional
            Disk centre; default the vessel centre. [m]
        """
        cx, cy = centre_m if centre_m is not None else (self.width_m / 2, self.height_m / 2)
        rad = diameter_m / 2.0
        if (rad <= 0 or cx - rad < 0 or cx + rad > self.width_m or cy - rad < 0
                or cy + rad > self.height_m):
            raise DemError(f"carve_disk: diameter_m={diameter_m} at {cx, cy} does not fit "
                           f"in the {self.width_m} x {self.height_m} m specimen")
        keep = np.hypot(self.positions_m[:, 0] - cx, self.positions_m[:, 1] - cy) \
            + self.radii_m <= rad
        return self._subset(keep, shape={"kind": "disk", "diameter_m": float(diameter_m),
                                         "centre_m": [float(cx), float(cy)]})

    def _subset(self, keep, shape):
        index = -np.ones(self.n_particles, dtype=np.int64)
        index[keep] = np.arange(int(keep.sum()))
        both = keep[self.bonds[:, 0]] & keep[self.bonds[:, 1]]
        info = dict(self.info)
        info["shape"] = shape
        info["parent_sha256"] = self.sha256
        return Specimen(self.positions_m[keep].copy(), self.radii_m[keep].copy(),
                        index[self.bonds[both]], self.width_m, self.height_m,
                        self.thickness_m, self.density_kg_m3, self.seed,
                        dict(self.settings), info)

    # -- storage (no pickle: arrays plus one JSON string) --------------------------
    def to_npz(self, file):
        """Write the specimen to an ``.npz`` (path or binary file object)."""
        meta = {"format_version": _FORMAT_VERSION, "width_m": self.width_m,
                "height_m": self.height_m, "thickness_m": self.thickness_m,
                "density_kg_m3": self.density_kg_m3, "seed": int(self.seed),
                "settings": self.settings, "info": self.info, "sha256": self.sha256}
        np.savez(file, positions_m=self.positions_m, radii_m=self.radii_m,
                 bonds=self.bonds, meta_json=np.array(json.dumps(meta, sort_keys=True)))

    @classmethod
    def from_npz(cls, file) -> "Specimen":
        """Read a specimen written by :meth:`to_npz`; the digest is checked."""
        name = getattr(file, "name", file if isinstance(file, str) else "<buffer>")
        try:
            with np.load(file, allow_pickle=False) as z:
                missing = {"positions_m", "radii_m", "bonds", "meta_json"} - set(z.files)
                if missing:
                    raise DemError(f"{name}: not a specimen file, missing arrays "
                                   f"{sorted(missing)}")
                pos, rad, bonds = z["positions_m"], z["radii_m"], z["bonds"]
                meta = json.loads(str(z["meta_json"]))
        except (ValueError, OSError) as exc:
            raise DemError(f"{name}: cannot read specimen: {exc}") from exc
        if meta.get("format_version") != _FORMAT_VERSION:
            raise DemError(f"{name}: specimen format_version "
                           f"{meta.get('format_version')!r}, expected {_FORMAT_VERSION}")
        spec = cls(pos, rad, bonds.astype(np.int64), float(meta["width_m"]),
                   float(meta["height_m"]), float(meta["thickness_m"]),
                   float(meta["density_kg_m3"]), int(meta["seed"]), meta["settings"],
                   meta["info"])
        if spec.sha256 != meta["sha256"]:
            raise DemError(f"{name}: specimen arrays do not match their sha256 "
                           "(file altered or truncated)")
        return spec


# --------------------------------------------------------------------------- genesis
def _draw_layer(rng, s: GenesisSettings, r_min, height):
    target_area = (1.0 - s.porosity) * s.width_m * height
    mean_area = np.pi * (r_min ** 2) * (1 + s.radius_ratio + s.radius_ratio ** 2) / 3
    n_guess = int(target_area / mean_area * 1.2) + 16
    radii = rng.uniform(r_min, r_min * s.radius_ratio, size=n_guess)
    n = int(np.searchsorted(np.cumsum(np.pi * radii ** 2), target_area)) + 1
    if n > n_guess:
        raise DemError("internal: radius draw too short")  # pragma: no cover
    return radii[:n]


def _draw_radii(rng, s: GenesisSettings):
    """Radii and the y band each is placed in: the coarse body, then the fine layer."""
    H = s.height_m
    if not s.graded:
        radii = _draw_layer(rng, s, s.r_min_m, H)
        return radii, np.zeros(radii.size), np.full(radii.size, H)
    y_split = H - s.fine_layer_m
    coarse = _draw_layer(rng, s, s.r_min_m, y_split)
    fine = _draw_layer(rng, s, s.r_min_fine_m, s.fine_layer_m)
    radii = np.concatenate([coarse, fine])
    ylo = np.concatenate([np.zeros(coarse.size), np.full(fine.size, y_split)])
    yhi = np.concatenate([np.full(coarse.size, y_split), np.full(fine.size, H)])
    return radii, ylo, yhi


def _initial_placement(rng, r_half, s: GenesisSettings, ylo, yhi):
    n = r_half.shape[0]
    W, H = s.width_m, s.height_m
    cell = 2.0 * float(r_half.max())
    ncx, ncy = max(int(W / cell), 1), max(int(H / cell), 1)
    cell = max(W / ncx, H / ncy)
    head = -np.ones(ncx * ncy, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    px, py = np.empty(n), np.empty(n)
    placed = 0
    for _ in range(200):
        cand = rng.random((4 * n, 2))
        placed, _used = _place_without_overlap(cand, r_half, W, ylo, yhi, px, py, placed,
                                               cell, ncx, ncy, head, nxt)
        if placed == n:
            return px, py
    raise DemError(f"could not place {n} particles without overlap in the "
                   f"{W} x {H} m vessel")  # pragma: no cover


def make_specimen(settings: GenesisSettings | None = None, seed: int = 0,
                  **overrides) -> Specimen:
    """Build a bonded specimen by the Potyondy-Cundall genesis procedure.

    Parameters
    ----------
    settings : GenesisSettings, optional
        Vessel, radii, porosity, isotropic stress; defaults are Ledgerwood's
        micro-geometry (``R_min`` 0.35 mm, ratio 1.8) in a 25 mm x 50 mm vessel.
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives identical arrays.
    **overrides
        Fields of :class:`GenesisSettings` replacing those of ``settings``.

    Returns
    -------
    Specimen

    Raises
    ------
    DemError
        Bad settings, or the isotropic stress / floater elimination did not converge.

    Notes
    -----
    Contact stiffness of the packing phase: ``k = t E_c`` between balls (two balls of
    stiffness ``2 t E_c`` in series) and ``2 t E_c`` against a wall. The isotropic
    stress is the mean of the four wall stresses, ``sigma_0 = (F_l + F_r)/(4 H t)
    + (F_b + F_t)/(4 W t)``. The radius servo uses the mean-field relation
    ``d sigma ~ (Z phi / pi) E_c d r / r`` with ``Z ~ 4``; its gain is halved for
    stability.
    """
    s = settings if settings is not None else GenesisSettings()
    if overrides:
        unknown = set(overrides) - {f.name for f in dataclasses.fields(GenesisSettings)}
        if unknown:
            raise DemError(f"make_specimen: unknown settings {sorted(unknown)}")
        s = dataclasses.replace(s, **overrides)
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DemError(f"make_specimen: seed must be a non-negative int, got {seed!r}")
    t0 = time.perf_counter()
    rng = np.random.default_rng(int(seed))
    W, H, t = s.width_m, s.height_m, s.thickness_m
    radii, ylo, yhi = _draw_radii(rng, s)
    n = radii.shape[0]
    r = 0.5 * radii
    x, y = _initial_placement(rng, r, s, ylo, yhi)
    vx, vy = np.zeros(n), np.zeros(n)
    m = s.density_kg_m3 * np.pi * radii ** 2 * t
    kbb = t * s.contact_modulus_Pa
    kbw = 2.0 * t * s.contact_modulus_Pa
    # 0.3 of sqrt(m_min/k): well inside the critical step of a particle with ~6 contacts
    dt = 0.3 * np.sqrt(m.min() / kbw)
    alpha = s.local_damping
    cycles = 0

    # 1. grow from half to full size while the assembly rearranges without friction
    n_grow = 4000
    _relax(x, y, vx, vy, r, m, W, H, kbb, kbw, dt, alpha, n_grow,
           2.0 ** (1.0 / n_grow), 0.0)
    r[:] = radii
    cycles += n_grow

    def stress_of(fw):
        return 0.25 * ((fw[0] + fw[1]) / (H * t) + (fw[2] + fw[3]) / (W * t))

    def equilibrate():
        nonlocal cycles
        fw, _ke, steps = _relax(x, y, vx, vy, r, m, W, H, kbb, kbw, dt, alpha,
                                max_cycles, 1.0, s.equilibrium_ratio)
        cycles += steps
        return stress_of(fw)

    phi = 1.0 - s.porosity
    gain = 0.5 * np.pi / (4.0 * phi * s.contact_modulus_Pa)
    sigma0 = s.isotropic_stress_Pa
    max_cycles = 40 * int(np.ceil(max(W, H) / (2 * s.r_min_fine_m))) * 20

    def install_stress(max_rounds):
        sigma = np.nan
        for _ in range(max_rounds):
            sigma = equilibrate()
            if abs(sigma - sigma0) <= s.stress_tolerance * sigma0:
                return sigma
            # clipped: far from jamming the mean-field gain would overshoot
            r[:] *= 1.0 + float(np.clip(gain * (sigma0 - sigma), -2e-3, 2e-3))
        raise DemError(f"genesis seed {seed}: isotropic stress did not converge to "
                       f"{sigma0:.3g} Pa (last {sigma:.3g} Pa) in {max_rounds} rounds")

    # 2. isotropic stress by uniform radius scaling
    sigma = install_stress(200)

    # 3. floaters: each is moved and grown to the largest disk its cage holds
    gap_tol = s.bond_gap_rel * float(np.mean(r))
    n_grown = 0
    passes = 0
    while s.min_contacts > 0:
        floaters = np.flatnonzero(_contact_counts(x, y, r, W, H, gap_tol)
                                  < s.min_contacts)
        if floaters.size == 0:
            break
        if passes >= s.max_floater_passes:
            raise DemError(f"genesis seed {seed}: {floaters.size} floaters left after "
                           f"{passes} elimination passes")
        passes += 1
        for i in floaters:
            _fill_cage(i, x, y, r, W, H, 2.5 * s.r_max_m, 0.5 * gap_tol)
        n_grown += floaters.size

    porosity = specimen_porosity(r, W, H, np.column_stack([x, y]), 2.0 * s.r_max_m)
    if abs(porosity - s.porosity) > s.porosity_tolerance:
        raise DemError(f"genesis seed {seed}: porosity {porosity:.4f} at "
                       f"{sigma0:.3g} Pa is outside {s.porosity} +- "
                       f"{s.porosity_tolerance} (a frictionless random packing of "
                       "these disks jams near 0.17)")

    # 4. bonds at every pair within the gap tolerance
    pos = np.column_stack([x, y])
    bonds, _ = ball_contacts(pos, r, gap_tol)
    info = {"porosity": porosity, "vessel_porosity": specimen_porosity(r, W, H),
            "isotropic_stress_Pa": float(sigma),
            "floaters_grown": int(n_grown), "floater_passes": int(passes),
            "cycles": int(cycles), "time_step_s": float(dt),
            "wall_time_s": time.perf_counter() - t0,
            "mean_coordination": 2.0 * bonds.shape[0] / n, "bond_gap_m": gap_tol,
            "shape": {"kind": "rectangle"}}
    if s.graded:
        # the fine layer as placed (particles may cross the interface a little)
        info["n_fine"] = int(np.count_nonzero(ylo > 0))
        info["fine_layer_m"] = float(s.fine_layer_m)
    return Specimen(pos, r.copy(), bonds, W, H, t, s.density_kg_m3, int(seed),
                    s.to_dict(), info)
