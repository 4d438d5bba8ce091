"""A 2D bonded-particle simulation: ``Simulation(state, ...)`` with ``step``/``run``.

API summary (stable; SI units everywhere)
-----------------------------------------
Build an assembly::

    import dem
    from dem import State, BondParams, ContactParams, DampingParams, Walls, Simulation
    st = State.from_arrays(x_m, y_m, r_m, thickness_m=1.0, density_kg_m3=2650.0)
    st = State.hex_lattice(nx, ny, radius_m, gap_ratio=0.0)   # regular test blocks
    st.fixed[k] = dem.FIX_ALL          # bits FIX_X | FIX_Y | FIX_ROT: prescribed DOFs keep
    st.vx_m_s[k] = 0.1                 # their velocity; fields are views of st.P: x_m, y_m,
                                       # vx_m_s, vy_m_s, omega_rad_s, theta_rad, r_m, mass_kg,
                                       # inertia_kg_m2, fx_N, fy_N, moment_N_m (last step)
    st.set_radii(new_r)                # radius expansion (masses follow); then
                                       # sim.invalidate_neighbors()
    dem.add_bonds(st, pairs, BondParams(...), rng=None)     # -> new bond indices
    dem.bond_touching(st, BondParams(...), gap_ratio=1e-3, rng=None)
    st.subset(mask), st.permuted(order), st.cell_order(), st.copy(), st.n
    st.bonds: i, j, normal_force_N (tension +), shear_force_N, moment_N_m, intact, n_intact,
              mode (0/1 tension/2 shear), break_step, break_time_s, break_x_m, break_y_m,
              break_energy_J, kn_N_m, ks_N_m, kb_N_m_rad, radius_m, area_m2, inertia_m4,
              tensile_strength_Pa, cohesion_Pa, tan_phi   (strength rows may be edited)
    walls = Walls(); k = walls.add(x0, y0, x1, y1, velocity_m_s=(vx, vy), friction=0.0,
                                   kn_N_m=None, ks_N_m=None, normal_damping_ratio=0.0,
                                   name="top")
    dem.critical_timestep(st, ContactParams(), walls, min_contacts=1.0)

Run it::

    sim = Simulation(st, contact=ContactParams(), walls=walls, damping=DampingParams(0.7),
                     dt_s=None, safety=0.8, skin_m=None, threads=None)
    sim.step(); sim.run(n_steps, callback=f, every=100)   # f(sim) -> True stops early
    sim.walls.set_velocity("top", 0.0, -0.05)              # servo: change it in callbacks
    sim.walls.force_N[k]      # (fx, fy) force the particles exert ON wall k, last step
    sim.walls.work_J[k]       # cumulative work done BY wall k on the particles
    sim.walls.segments_m      # current end points (x0, y0, x1, y1) per wall
    sim.time_s, sim.step_count, sim.dt_s, sim.critical_timestep(), sim.n_bonds_broken
    sim.external_force_N[k] = (fx, fy)   # applied loads, (n, 2) view, zero by default;
    sim.external_moment_N_m[k] = mz      # (n,) view; kept until changed (see below)
    sim.energy() -> EnergyBalance: initial_J, injected_J, boundary_work_J (= wall_work_J +
                    prescribed_work_J), external_work_J, kinetic_J, strain_J (contacts,
                    bonds, walls),
                    local_damping_J, viscous_J, friction_contacts_J, friction_walls_J,
                    bonds_broken_J, dissipated_J, residual_J, as_dict()
    sim.bond_breaks() -> DataFrame(bond, i, j, step, time_s, x_m, y_m, mode, energy_J)
    sim.contacts()    -> DataFrame(i, j, overlap_m, normal_force_N, shear_force_N, nx, ny)
    sim.invalidate_neighbors()   # after moving particles, changing radii or adding bonds
    sim.book_injected_energy(J)  # energy added by hand (velocity edits), keeps the balance
    sim.set_threads(n)           # Numba threads (None: 1 below 2000 particles, else Numba's)

Errors are `dem.DemError` (a ValueError) naming the argument; a diverging run
raises it with the step, the time step and the critical step.

Model: see `dem.params` (linear contact, parallel bonds, failure rules),
`dem.integrate` (velocity Verlet, critical step), `dem.energy` (balance),
`dem.walls`. External loads: a force (and moment) per particle added to the
unbalanced force at every force evaluation, so local damping acts on it (PFC's
convention for applied loads); its work is ``external_work_J``, trapezoidal on
each step's displacement like the wall work. The neighbour list is a cell list
with a Verlet skin (`dem.neighbors`), rebuilt when a particle has moved more than half the skin,
shear history carried across rebuilds.
"""
from __future__ import annotations

import math

import numpy as np

from .energy import EnergyBalance
from .errors import DemError
from .integrate import timestep_from_stiffness
from .jit import get_threads, set_threads
from .kernels.build import build_pairs, build_wall_candidates, carry_history
from .kernels.layout import (A_BREAK, A_EXTWORK, A_SOFT, A_FIXWORK, A_FRIC, A_FRICW, A_LOCAL,
                             A_NBREAK, A_VISC,
                             A_VISCW, NACC, NS, S_ALPHA, S_DT, S_KN, S_KS, S_MU, S_MUR,
                             S_SKIN, S_STEPFRAC, S_TIME, S_ZN, S_ZS, ST_REBUILD, ST_UNSTABLE,
                             WDX, WDY, WWORK, X, XREF, Y, YREF,
                             FX, FY, MZ, FDX, FDY, FDZ, VX, VY, W, FIX_X, FIX_Y, FIX_ROT)
from .kernels.layout import BLK, NCH, NG, NH, NC, NKA, NKB, NPR, NQ, NT, NTA, NX
from .kernels.step import (active_contacts, advance, finish, prepare, stiffness_sums,
                           strain_energy)
from .params import ContactParams, DampingParams
from .state import MODE_SHEAR, MODE_TENSION, State
from .walls import Walls

__all__ = ["Simulation"]


def _aligned_zeros(shape, align=64):
    """Zeroed float64 array whose data start on an `align`-byte boundary (a packed
    row of 8 doubles is then exactly one cache line). [-]"""
    shape = tuple(int(s) for s in shape)
    count = int(np.prod(shape)) if shape else 1
    raw = np.zeros(count + align // 8, dtype=np.float64)
    off = (-raw.ctypes.data % align) // 8
    return raw[off:off + count].reshape(shape)


class Simulation:
    """Velocity-Verlet DEM of a `State` with contacts, parallel bonds and walls.

    Parameters
    ----------
    state : State
        The assembly; integrated in place.
    contact : ContactParams
        Particle-particle contact law (walls default to its stiffness).
    walls : Walls, optional
        Segment walls.
    damping : DampingParams
        Local damping.
    dt_s : float, optional
        Time step; default ``safety * critical_timestep()``. [s]
    safety : float
        Fraction of the critical step used when `dt_s` is None. [-]
    skin_m : float, optional
        Verlet skin; default 0.25 of the smallest radius. [m]
    n_chunks : int
        Fixed number of work chunks of the parallel kernels; results do not
        depend on the thread count for a given value. [-]
    min_contacts : float
        Contacts assumed per particle in the critical step (see
        `dem.integrate.critical_timestep`). [-]
    max_step_fraction : float
        A particle moving more than this fraction of its radius in one step is
        reported as a numerical instability (`DemError`). [-]
    threads : int, optional
        Numba threads for this simulation; default 1 below `PARALLEL_MIN_N`
        particles (thread start-up costs more than it saves there, and far more
        on an oversubscribed machine), else Numba's current setting. [-]
    max_residual_fraction : float
        The energy balance is checked every `CHECK_EVERY` steps; a residual larger
        than this fraction of the energy scale (initial + boundary work +
        dissipated, absolute values) means the integration diverged (`DemError`). [-]
    """

    #: below this many particles a simulation runs on one thread unless told otherwise
    PARALLEL_MIN_N = 2000
    #: steps between energy-balance checks for divergence
    CHECK_EVERY = 2000

    def __init__(self, state: State, contact: ContactParams = ContactParams(),
                 walls: Walls | None = None, damping: DampingParams = DampingParams(),
                 dt_s=None, safety=0.8, skin_m=None, n_chunks=2, min_contacts=1.0,
                 max_step_fraction=0.1, threads=None, max_residual_fraction=0.2):
        if not isinstance(state, State):
            raise DemError(f"Simulation: state must be a dem.State, got {type(state).__name__}")
        if state.n == 0:
            raise DemError("Simulation: the state has no particles")
        if not isinstance(contact, ContactParams):
            raise DemError("Simulation: contact must be a dem.ContactParams")
        if not isinstance(damping, DampingParams):
            raise DemError("Simulation: damping must be a dem.DampingParams")
        if not (0 < float(safety) <= 10):
            raise DemError(f"Simulation: safety={safety!r} must be in (0, 10]")
        if int(n_chunks) < 1:
            raise DemError(f"Simulation: n_chunks={n_chunks!r} must be >= 1")
        self.state = state
        self.threads = None if threads is None else int(threads)
        if self.threads is not None and self.threads < 1:
            raise DemError(f"Simulation: threads={threads!r} must be >= 1")
        self.max_residual_fraction = float(max_residual_fraction)
        self._injected_J = 0.0
        self._since_check = 0
        # external loads (3, n): fx, fy, moment; allocated on first use so the plain
        # path passes empty arrays and the kernel skips them
        self._ext = None
        self._ext_applied = None
        self._no_ext = np.zeros((3, 0))
        self.contact = contact
        self.damping = damping
        self.walls = walls if walls is not None else Walls()
        t = state.thickness_m
        self._kn, self._ks = contact.kn_N_m(t), contact.ks_N_m(t)
        self.walls._fill_defaults(self._kn, self._ks)
        skin = 0.25 * float(state.r_m.min()) if skin_m is None else float(skin_m)
        if not (skin > 0 and math.isfinite(skin)):
            raise DemError(f"Simulation: skin_m={skin_m!r} must be > 0")
        self.skin_m = skin
        self.min_contacts = float(min_contacts)
        S = np.zeros(NS)
        S[S_KN], S[S_KS], S[S_MU] = self._kn, self._ks, contact.friction
        S[S_MUR] = contact.rolling_friction
        S[S_ZN], S[S_ZS] = contact.normal_damping_ratio, contact.shear_damping_ratio
        S[S_ALPHA] = damping.local
        S[S_SKIN] = skin
        S[S_STEPFRAC] = float(max_step_fraction)
        self._S = S
        self._nchunk = int(n_chunks)
        self.step_count = 0
        self._acc = np.zeros(NACC)
        n = state.n
        # kernel-private packed blocks (`dem.kernels.layout`): the gather block, the
        # chunks' force buffers (one 64-byte line per particle each), the work chunks
        self._Q = _aligned_zeros((n, NQ))
        self._G = _aligned_zeros((self._nchunk, n, NG))
        self._CH = np.zeros((self._nchunk, NCH), dtype=np.int64)
        self._U = np.zeros(NH)
        self._bonds_uniform = False
        self._TA = _aligned_zeros((self._nchunk, NTA * BLK))
        self._TB = _aligned_zeros((self._nchunk, NT * BLK))
        self._KA = _aligned_zeros((self._nchunk, NKA * BLK))
        self._KB = _aligned_zeros((self._nchunk, NKB * BLK))
        self._bonds_packed_for = None
        self._prof = np.zeros((0, NPR), dtype=np.int64)
        self._corder = np.zeros(0, dtype=np.int64)
        self._ebuf = np.zeros((self._nchunk, NACC))
        self._dbuf = np.zeros((self._nchunk, 2))
        self._rowstart = np.zeros(n + 1, dtype=np.int64)
        self._pi = np.zeros(0, dtype=np.int64)
        self._pj = np.zeros(0, dtype=np.int64)
        self._pfs = np.zeros(0)
        self._pmr = np.zeros(0)
        self._wrow = np.zeros(len(self.walls) + 1, dtype=np.int64)
        self._cp = np.zeros(0, dtype=np.int64)
        self._cw = np.zeros(0, dtype=np.int64)
        self._cfs = np.zeros(0)
        self.n_rebuilds = 0
        self._rebuild()
        crit = self.critical_timestep()
        self.dt_s = float(safety) * crit if dt_s is None else float(dt_s)
        if not (self.dt_s > 0 and math.isfinite(self.dt_s)):
            raise DemError(f"Simulation: dt_s={dt_s!r} must be > 0")
        S[S_DT] = self.dt_s
        self._forces_only()
        e = self.energy()
        self._initial_J = e.kinetic_J + e.strain_J
        self._end_J = self._initial_J

    # ------------------------------------------------------------------ lists
    def _rebuild(self):
        # the list kernels are parallel too: on this simulation's threads, so a
        # 1-thread run never wakes the other OpenMP threads (they would spin, see
        # dem.jit, and take a core from a parallel sweep's other worker)
        self._threaded(self._rebuild_lists)

    def _rebuild_lists(self):
        st = self.state
        P = st.P
        n = st.n
        if self._Q.shape[0] != n:
            raise DemError("Simulation: the number of particles changed; build a new Simulation")
        x, y, r = P[X], P[Y], st.r_m
        rowstart, pi, pj = build_pairs(x, y, r, self.skin_m)
        self._pfs = carry_history(self._rowstart, self._pj, self._pfs, rowstart, pj)
        if self._S[S_MUR] > 0.0:
            self._pmr = carry_history(self._rowstart, self._pj, self._pmr, rowstart, pj)
        else:
            self._pmr = np.zeros(pj.size)
        self._rowstart, self._pi, self._pj = rowstart, pi, pj
        WF = self.walls.F
        nw = WF.shape[1]
        if nw:
            wrow, cw, cp = build_wall_candidates(x, y, r, WF, self.skin_m)
            if self._wrow.size == nw + 1:
                self._cfs = carry_history(self._wrow, self._cp, self._cfs, wrow, cp)
            else:
                self._cfs = np.zeros(cp.size)
            self._wrow, self._cw, self._cp = wrow, cw, cp
            # the candidates in particle order (walls ascending for one particle): each
            # work chunk takes those of its own particles
            self._corder = np.argsort(cp, kind="stable").astype(np.int64)
            WF[WDX] = 0.0
            WF[WDY] = 0.0
        self._wbuf = np.zeros((self._nchunk, nw, 4))
        P[XREF] = P[X]
        P[YREF] = P[Y]
        self.n_rebuilds += 1

    def invalidate_neighbors(self):
        """Rebuild the lists and recompute forces after the caller moved particles,
        changed radii or added bonds (no time passes).

        The energy this injects (strain of new overlaps, kinetic energy of changed
        velocities) is booked as ``EnergyBalance.injected_J`` so the balance still
        closes."""
        self._rebuild()
        self._refresh_forces_booking_injection()

    def _refresh_forces_booking_injection(self):
        # forces of the current state at once; the energy the caller's change added
        # (or removed) is booked as injected, so the balance still closes
        self._forces_only()
        after = self.energy()
        self._injected_J += (after.kinetic_J + after.strain_J) - self._end_J
        self._end_J = after.kinetic_J + after.strain_J

    def _threads_now(self):
        if self.threads is not None:
            return self.threads
        return 1 if self.state.n < self.PARALLEL_MIN_N else get_threads()

    def _threaded(self, fn, *args):
        want = self._threads_now()
        old = get_threads()
        if want != old:
            set_threads(want)
        try:
            return fn(*args)
        finally:
            if want != old:
                set_threads(old)

    def _call(self, nsteps, mode):
        return self._threaded(self._advance_kernel, nsteps, mode)

    def _bond_blocks(self, force=False):
        """The packing order of the bonds (by lower particle index, then index) and
        the packed blocks, rebuilt when the bond table changed (or `force`)."""
        b = self.state.bonds
        key = (id(b), len(b), id(b.F), id(b.I))
        if force or self._bonds_packed_for != key:
            lo = np.minimum(b.i, b.j)
            self._border = np.lexsort((np.arange(len(b)), lo)).astype(np.int64)
            nb = len(b)
            self._BH = _aligned_zeros((NH, nb))
            self._BC = _aligned_zeros((NC, nb))
            self._BX = np.zeros((NX, nb), dtype=np.int64)
            self._bonds_packed_for = key
        return self._border, self._BH, self._BC, self._BX

    def _advance_kernel(self, nsteps, mode):
        st = self.state
        b = st.bonds
        E = self._no_ext if self._ext is None else self._ext
        border, BH, BC, BX = self._bond_blocks()
        nbl, uniform = prepare(st.P, b.F, b.I, border, self._Q, BH, BC, BX, self._U, self._CH,
                               self._rowstart, self._pj, self._cp, self._corder)
        if nbl < 0:
            # the order was stale (bonds edited in place, or a new table at a recycled id)
            border, BH, BC, BX = self._bond_blocks(force=True)
            nbl, uniform = prepare(st.P, b.F, b.I, border, self._Q, BH, BC, BX, self._U,
                                   self._CH, self._rowstart, self._pj, self._cp, self._corder)
        try:
            out = advance(int(nsteps), int(mode), int(self.step_count), st.P, st.fixed, self._Q,
                          self._G, BH, BC, BX, self._U, uniform, self._TA, self._TB, self._KA,
                          self._KB, b.F, b.I, self._CH, self._pi, self._pj,
                          self._pfs, self._pmr, self.walls.F, self._cp, self._cw, self._cfs,
                          self._corder, self._S, self._wbuf, self._ebuf, self._dbuf, E,
                          self._prof)
        finally:
            finish(b.F, BH, BC, BX, nbl)
        self._bonds_uniform = bool(uniform)
        if self._ext is not None:
            self._ext_applied[:] = E
        return out

    def _apply_load_changes(self):
        """Make external loads changed since the last force evaluation act now: the
        stored unbalanced force (used by the next half kick) and its local damping
        are patched, so a load set before `run` acts from the current time, and
        within every step the load is constant (its work is then exactly
        ``E . dx``)."""
        E, A = self._ext, self._ext_applied
        # A holds finite values only, and NaN != NaN: a non-finite load counts as changed
        if np.array_equal(E, A):
            return
        changed = np.flatnonzero(np.any(E != A, axis=0))
        bad = ~np.isfinite(E[:, changed])
        if bad.any():
            row, k = np.unravel_index(int(np.argmax(bad)), bad.shape)
            what = "external_moment_N_m" if row == 2 else f"external_force_N[:, {row}]"
            raise DemError(f"Simulation: {what} of particle {changed[k]} is not finite")
        P, fixed, alpha = self.state.P, self.state.fixed[changed], self._S[S_ALPHA]
        for row, frow, drow, bit in ((0, FX, FDX, FIX_X), (1, FY, FDY, FIX_Y),
                                     (2, MZ, FDZ, FIX_ROT)):
            f = P[frow, changed] + (E[row, changed] - A[row, changed])
            P[frow, changed] = f
            v = P[VX if row == 0 else VY if row == 1 else W, changed]
            fd = np.where(v == 0.0, 0.0, -np.copysign(alpha * np.abs(f), v))
            P[drow, changed] = np.where(fixed & bit, 0.0, fd)
        A[:, changed] = E[:, changed]

    # ------------------------------------------------------------------ external loads
    def _ext_rows(self):
        if self._ext is None:
            n = self.state.n
            self._ext = np.zeros((3, n))
            self._ext_applied = np.zeros((3, n))
        return self._ext

    @property
    def external_force_N(self) -> np.ndarray:
        """Applied force on each particle, shape (n, 2), zero by default (a
        writable view: ``sim.external_force_N[k] = (fx, fy)``). [N]

        Added to the contact, bond and wall force at every force evaluation, so it
        enters the local damping like any unbalanced force (PFC's convention for
        applied loads). It is kept until changed; a change acts from the current
        time (the next `step`/`run` patches the stored force), and its work
        (``EnergyBalance.external_work_J``) is integrated with the trapezoidal
        rule over each step's displacement, like the wall work (the load is
        constant within a step, so that is ``E . dx`` exactly).
        On a fixed DOF the prescription's reaction absorbs it (booked as
        prescribed work)."""
        return self._ext_rows()[:2].T

    @external_force_N.setter
    def external_force_N(self, value):
        v = np.asarray(value, dtype=np.float64)
        n = self.state.n
        if v.shape not in ((2,), (n, 2)):
            raise DemError(f"Simulation.external_force_N: shape {v.shape}, need ({n}, 2)")
        self._check_finite_loads(v, "external_force_N")
        self._ext_rows()[:2] = np.broadcast_to(v, (n, 2)).T

    @property
    def external_moment_N_m(self) -> np.ndarray:
        """Applied moment on each particle, shape (n,), zero by default
        (writable view; see `external_force_N`). [N m]"""
        return self._ext_rows()[2]

    @external_moment_N_m.setter
    def external_moment_N_m(self, value):
        v = np.asarray(value, dtype=np.float64)
        n = self.state.n
        if v.shape not in ((), (n,)):
            raise DemError(f"Simulation.external_moment_N_m: shape {v.shape}, need ({n},)")
        self._check_finite_loads(v, "external_moment_N_m")
        self._ext_rows()[2] = v

    @staticmethod
    def _check_finite_loads(v, name):
        bad = ~np.isfinite(v)
        if bad.any():
            k = np.unravel_index(int(np.argmax(bad)), v.shape)
            raise DemError(f"Simulation.{name}: value at index {tuple(int(a) for a in k)} "
                           f"is not finite")

    @property
    def external_work_J(self) -> float:
        """Work of the external loads so far (as in `energy`, without computing the
        rest of the balance). [J]"""
        return float(self._acc[A_EXTWORK])

    @property
    def has_external_loads(self) -> bool:
        """Whether external loads have been set up (`external_force_N` or
        `external_moment_N_m` accessed). [-]"""
        return self._ext is not None

    def clear_external_loads(self) -> None:
        """Set every external force and moment to zero (their work so far stays
        booked)."""
        if self._ext is not None:
            self._ext[:] = 0.0

    def _collect(self):
        self._acc += self._ebuf.sum(axis=0)
        self._ebuf[:] = 0.0

    def _forces_only(self):
        self._call(0, 2)
        self._collect()

    def contact_history(self) -> dict:
        """The contacts' history: the shear force (and rolling moment) of every pair and
        wall candidate in the current lists, keyed by particle (and wall) index.

        Returns
        -------
        dict of ndarray
            ``i``, ``j`` (pairs, i < j), ``shear_force_N`` [N], ``rolling_moment_N_m``
            [N m]; ``wall``, ``particle``, ``wall_shear_force_N`` [N].
        """
        return {"i": self._pi.copy(), "j": self._pj.copy(), "shear_force_N": self._pfs.copy(),
                "rolling_moment_N_m": self._pmr.copy(), "wall": self._cw.copy(),
                "particle": self._cp.copy(), "wall_shear_force_N": self._cfs.copy()}

    def set_contact_history(self, history: dict, index_map=None) -> None:
        """Take over the contact history of another simulation (`contact_history`),
        for example of the state this one's state was cut from by ``State.subset``.

        Parameters
        ----------
        history : dict
            From `contact_history`; walls are matched by their index (the same
            walls, in the same order).
        index_map : array_like of int, optional
            New index of each old particle, -1 for one that is gone (default: the
            same indices). [-]

        Pairs and wall contacts present in both keep their shear force (and
        rolling moment); the rest start from 0. The forces are recomputed at once;
        the spring energy this adds or removes is booked as
        ``EnergyBalance.injected_J``, as `invalidate_neighbors` does.
        """
        n = self.state.n
        pi = np.asarray(history["i"], np.int64)
        pj = np.asarray(history["j"], np.int64)
        cw = np.asarray(history["wall"], np.int64)
        cp = np.asarray(history["particle"], np.int64)
        if index_map is not None:
            m = np.asarray(index_map, np.int64)
            if m.ndim != 1 or (pi.size and max(pi.max(), pj.max()) >= m.size) or \
                    (cp.size and cp.max() >= m.size):
                raise DemError("Simulation.set_contact_history: index_map does not cover "
                               "the history's particles")
            pi, pj, cp = m[pi], m[pj], m[cp]
        if (pi.size and max(pi.max(), pj.max()) >= n) or (cp.size and cp.max() >= n):
            raise DemError(f"Simulation.set_contact_history: particle index beyond this "
                           f"state's {n} particles")

        def carry(rows, cols, vals, new_rowstart, new_cols):
            # the rebuild's merge (`carry_history`) on the old entries in CSR order
            order = np.lexsort((cols, rows))
            rowstart = np.searchsorted(rows[order], np.arange(new_rowstart.size))
            return carry_history(rowstart, cols[order], np.asarray(vals, float)[order],
                                 new_rowstart, new_cols)

        ok = (pi >= 0) & (pj >= 0)
        lo, hi = np.minimum(pi, pj)[ok], np.maximum(pi, pj)[ok]
        self._pfs = carry(lo, hi, np.asarray(history["shear_force_N"])[ok], self._rowstart,
                          self._pj)
        self._pmr = (carry(lo, hi, np.asarray(history["rolling_moment_N_m"])[ok],
                           self._rowstart, self._pj)
                     if self._S[S_MUR] > 0.0 else np.zeros(self._pj.size))
        okw = (cp >= 0) & (cw < len(self.walls))
        self._cfs = carry(cw[okw], cp[okw], np.asarray(history["wall_shear_force_N"])[okw],
                          self._wrow, self._cp)
        self._refresh_forces_booking_injection()

    # ------------------------------------------------------------------ running
    def set_threads(self, n: int | None) -> None:
        """Numba threads for this simulation's kernels (None: automatic). [-]"""
        if n is not None and int(n) < 1:
            raise DemError(f"Simulation.set_threads: n={n!r} must be >= 1")
        self.threads = None if n is None else int(n)

    @property
    def time_s(self) -> float:
        """Simulated time since the start. [s]"""
        return float(self._S[S_TIME])

    def step(self) -> None:
        """Advance one time step."""
        self._advance(1)

    def book_injected_energy(self, energy_J: float) -> None:
        """Book energy the caller added outside the contact laws (an applied
        pressure, a velocity kick) as ``EnergyBalance.injected_J``. [J]"""
        e = float(energy_J)
        if not np.isfinite(e):
            raise DemError(f"Simulation.book_injected_energy: energy_J={energy_J!r} must be finite")
        self._injected_J += e

    def _check_balance(self):
        e = self.energy()
        scale = (abs(e.initial_J) + abs(e.boundary_work_J) + abs(e.injected_J)
                 + abs(e.external_work_J)
                 + abs(e.dissipated_J) + abs(e.bonds_broken_J))
        # An absolute floor: a stress-free assembly has only round-off energy, and a relative
        # test alone would call it unstable. 1e-9 of the energy of every particle moving its
        # own radius per step is far below any blow-up (which the per-step check catches).
        st = self.state
        scale += 1e-9 * float(np.sum(st.mass_kg * (st.r_m / self.dt_s) ** 2))
        r = e.residual_J
        if not (abs(r) <= self.max_residual_fraction * scale):
            raise DemError(
                f"numerically unstable by step {self.step_count} (t={self.time_s:.6g} s): the "
                f"energy balance is off by {r:.4g} J of {scale:.4g} J (dt_s={self.dt_s:.4g}, "
                f"critical ~{self.critical_timestep():.4g} s); reduce dt_s or safety")

    def _advance(self, n):
        if self._ext is not None:
            self._apply_load_changes()
        mode = 0
        left = int(n)
        while left > 0:
            chunk = min(left, self.CHECK_EVERY)
            done, status, info = self._call(chunk, mode)
            self.step_count += done
            left -= done
            self._since_check += done
            if self._since_check >= self.CHECK_EVERY:
                self._collect()
                self._check_balance()
                self._since_check = 0
            mode = 0
            if status == ST_REBUILD:
                self._rebuild()
                mode = 1
            elif status == ST_UNSTABLE:
                self._collect()
                st = self.state
                i = int(info)
                v = math.hypot(st.vx_m_s[i], st.vy_m_s[i])
                raise DemError(
                    f"numerically unstable at step {self.step_count + 1} (t={self.time_s:.6g} s):"
                    f" particle {i} moved {v * self.dt_s / st.r_m[i]:.3g} of its radius in one "
                    f"step (dt_s={self.dt_s:.4g}, critical ~{self.critical_timestep():.4g} s);"
                    f" reduce dt_s or safety")
        self._collect()
        # energy at the end of the step, the reference for invalidate_neighbors()
        e = self.energy()
        self._end_J = e.kinetic_J + e.strain_J

    def run(self, n_steps, callback=None, every=1):
        """Advance `n_steps` steps, calling ``callback(sim)`` every `every` steps.

        Parameters
        ----------
        n_steps : int
            Number of steps, >= 0. [-]
        callback : callable, optional
            Called with the simulation after every `every` steps (and at the end
            of an incomplete block); returning True stops the run early.
        every : int
            Steps between callbacks. [-]

        Returns
        -------
        int
            Steps actually run. [-]
        """
        n_steps = int(n_steps)
        if n_steps < 0:
            raise DemError(f"Simulation.run: n_steps={n_steps} must be >= 0")
        every = int(every)
        if every < 1:
            raise DemError(f"Simulation.run: every={every} must be >= 1")
        if callback is None:
            self._advance(n_steps)
            return n_steps
        done = 0
        while done < n_steps:
            k = min(every, n_steps - done)
            self._advance(k)
            done += k
            if callback(self):
                break
        return done

    # ------------------------------------------------------------------ read-outs
    def critical_timestep(self) -> float:
        """PFC2D critical time step in the current configuration
        (`dem.integrate.critical_timestep`). [s]"""
        st = self.state
        kt, kr = stiffness_sums(st.P, self._pi, self._pj, st.bonds.F, st.bonds.I,
                                self.walls.F, self._cp, self._cw, self._kn, self._ks,
                                self.min_contacts, 1.0 if self._S[S_MUR] > 0 else 0.0)
        return timestep_from_stiffness(st, kt, kr)

    def energy(self) -> EnergyBalance:
        """Energy totals since the start (see `dem.energy`)."""
        st = self.state
        kt, kr = st.kinetic_energy_J()
        ec, eb, ew = strain_energy(st.P, self._pi, self._pj, self._pfs, self._pmr,
                                   st.bonds.F, st.bonds.I, self.walls.F, self._cp, self._cw,
                                   self._cfs, self._kn, self._ks, self._S[S_MUR])
        a = self._acc
        return EnergyBalance(
            initial_J=getattr(self, "_initial_J", kt + kr + ec + eb + ew),
            injected_J=self._injected_J,
            wall_work_J=float(self.walls.F[WWORK].sum()), prescribed_work_J=float(a[A_FIXWORK]),
            kinetic_translational_J=kt, kinetic_rotational_J=kr, strain_contacts_J=ec,
            strain_bonds_J=eb, strain_walls_J=ew, local_damping_J=float(a[A_LOCAL]),
            viscous_J=float(a[A_VISC] + a[A_VISCW]), friction_contacts_J=float(a[A_FRIC]),
            friction_walls_J=float(a[A_FRICW]), bonds_broken_J=float(a[A_BREAK]),
            external_work_J=float(a[A_EXTWORK]), softening_J=float(a[A_SOFT]))

    @property
    def n_bonds_broken(self) -> int:
        """Bonds broken since the start of this simulation. [-]"""
        return int(round(self._acc[A_NBREAK]))

    def bond_breaks(self):
        """Every bond failure so far, in order of time.

        Returns
        -------
        pandas.DataFrame
            Columns ``bond, i, j, step, time_s, x_m, y_m, mode`` ("tension" or
            "shear") and ``energy_J`` (the bond's fracture energy: strain energy
            released at the break plus its softening dissipation, `dem.energy`).
        """
        import pandas as pd
        b = self.state.bonds
        k = np.flatnonzero(b.break_step >= 0)
        k = k[np.lexsort((k, b.break_step[k]))]
        mode = np.where(b.mode[k] == MODE_TENSION, "tension",
                        np.where(b.mode[k] == MODE_SHEAR, "shear", "?"))
        return pd.DataFrame({"bond": k, "i": b.i[k], "j": b.j[k], "step": b.break_step[k],
                             "time_s": b.break_time_s[k], "x_m": b.break_x_m[k],
                             "y_m": b.break_y_m[k], "mode": mode,
                             "energy_J": b.break_energy_J[k]})

    def contacts(self):
        """Touching particle pairs now.

        Returns
        -------
        pandas.DataFrame
            ``i, j, overlap_m, normal_force_N`` (compression positive, elastic part),
            ``shear_force_N`` (on j along t = (-ny, nx)), ``nx, ny`` (unit normal i -> j).
        """
        import pandas as pd
        st = self.state
        idx, ov, fn = active_contacts(st.P, self._pi, self._pj, self._pfs, self._kn)
        i, j = self._pi[idx], self._pj[idx]
        dx, dy = st.x_m[j] - st.x_m[i], st.y_m[j] - st.y_m[i]
        d = np.hypot(dx, dy)
        return pd.DataFrame({"i": i, "j": j, "overlap_m": ov, "normal_force_N": fn,
                             "shear_force_N": self._pfs[idx], "nx": dx / d, "ny": dy / d})
