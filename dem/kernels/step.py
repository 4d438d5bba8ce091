"""The time-step loop: velocity Verlet with contact, bond and wall forces.

One step (state x_n, v_n, F_n known):

1. half kick ``v += dt/2 (F_n + Fd_n)/m`` and drift ``x += dt v`` (free DOFs);
   fixed DOFs keep their prescribed velocity;
2. if the largest displacement since the last list build exceeds half the skin
   (or a wall moved too far) return to Python for a rebuild, then resume;
3. forces at ``x_{n+1}`` with ``v_{n+1/2}`` (shear, bond and viscous increments
   use the mid-step velocity); each of ``nchunk`` work chunks accumulates into its
   own force buffer (no races, and the summation order does not depend on the
   number of threads);
4. sum the buffers, add the external (applied) loads ``E`` if any, local
   damping ``Fd = -alpha |F| sign(v)`` per DOF on that total unbalanced force (as
   PFC does: damping acts on applied loads too, so a loaded particle at rest
   settles), second half kick.

How the step is laid out for speed (issue 26; `dem.kernels.layout` has the rows):

- ``prepare`` packs, at the start of every `advance` call, kernel-private blocks
  from the public arrays, which stay the master copy: a gather block ``Q`` (position,
  velocity, radius, mass: one 64-byte line per particle), the intact bonds as rows in
  order of their lower particle (``BH``, ``BC``, ``BX``), and the work chunks. ``finish``
  copies the bonds' state back. A failing bond is recorded in the public arrays at once.
- Chunk c owns particles ``[c n / nchunk, (c + 1) n / nchunk)``, the pairs whose first
  particle and the bonds whose lower particle it owns, and the wall candidates of its
  particles; its force buffer ``G[c]`` (one line per particle) is summed into a
  particle only where the chunk's pairs and bonds reach (``CH_HI``).
- The bond loop, the contact law of the bonds' trial forces and failure tests, and the
  kick run in blocks of ``BLK`` in three stages: gather into a flat stage buffer, a
  loop without branches that the compiler vectorises (each lane does the scalar
  operations, so the results are the same bits), scatter. Failing, softening and
  broken bonds take the scalar path (`_bond_scalar`). With one bond type (every bond
  the same constants) the vectorised stage reads the constants once (`_bond_lanes`).
- The second half kick of a step, the first of the next and the drift are one pass;
  the nine force rows of ``P`` are stored on a call's last step only (within a call
  the next half kick has used them already).
- With a profile array, `advance` adds cycle-counter ticks per phase
  (`dem.kernels.ticks`, ``bitrock dem bench --profile``).

Energy: the work of local damping and of prescribed DOFs is accumulated per half
kick as ``F . (v_before + v_after)/2 . dt/2``, which is exactly the kinetic-energy
change each half kick produces; dashpot (viscous) forces are kept in their own rows so their work is
accumulated the same way; friction dissipation in a slipping step is the
trapezoidal work done on the shear spring minus its energy change (zero when it
sticks); wall work uses the trapezoidal rule on the wall's displacement, and the
work of the external loads the trapezoidal rule on each particle's step
displacement, ``(E_n + E_{n+1})/2 . (x_{n+1} - x_n)`` (and ``M dtheta``), booked at
the drift; ``E`` changes only between calls, and `dem.engine.Simulation` makes a
change act at once (it patches the stored force), so within a step ``E_n = E_{n+1}``.

Rolling resistance (``S_MUR > 0``, `dem.params.ContactParams.rolling_friction`):
each touching pair carries a rolling moment ``pmr`` (history carried across
rebuilds like the shear force), an elastic-plastic spring on the relative
rotation; its slip dissipation is booked with the contact friction (trapezoidal
work minus the spring's energy change, as for the shear spring) and its energy
with the contact strain energy. With ``S_MUR = 0`` the pair loop never reads it.

Softening bonds (``B_KAPPAF > 0``, `dem.params`) keep the incremental trial
forces in ``B_FN, B_FS, B_M`` and apply ``(1 - D)`` times them; their step's
dissipation ``(D_1 - D_0) F_0 F_1 / (2k)`` (summed over normal, shear and
bending, old times new trial force) is what the trapezoidal work of the applied
forces minus the change of the stored ``(1 - D) F^2/(2k)`` leaves, so the balance
closes as for brittle bonds. Brittle bonds (``B_KAPPAF = 0``) take the original
path, bit for bit.
"""
import math

import numpy as np

from ..jit import njit, pnjit, prange
from .ticks import ticks
from .layout import (QX, QY, QVX, QVY, QW, QR, QM, GFX, GFY, GMZ, GVX, GVY, GVZ,
                     H_KN, H_KS, H_KB, H_FN, H_FS, H_M, H_INERT, H_RAD, H_AREA,
                     H_C1, H_C2, H_C3, H_GN, H_GS, H_GR, H_FLAG, C_KF, C_KAPPA, C_ESOFT,
                     X_I, X_J, X_B, T_DX, T_DY, T_RI, T_RJ, T_WI, T_WJ, T_DVX, T_DVY,
                     T_FX, T_FY, T_MZI, T_MZJ, T_GX, T_GY, T_GZI, T_GZJ, T_FN, T_FS, T_M,
                     T_SLOW, BLK, K_FX, K_FY, K_MZ, K_GX, K_GY, K_GZ, K_E0, K_E1, K_E2,
                     K_VX, K_VY, K_W, K_X, K_Y, K_TH, K_FDX, K_FDY, K_FDZ, K_WL, K_WF, K_WV,
                     K_WE, K_SD, K_D2, CH_A, CH_B, CH_P0, CH_P1, CH_B0, CH_B1,
                     CH_W0, CH_W1, CH_HI, PR_PAIRS, PR_BONDS, PR_WALLS, PR_KICK,
                     PR_FORCE_REGION, PR_KICK_REGION, PR_SERIAL, PR_STEPS,
                     X, Y, VX, VY, TH, W, R, M, IM, II, FX, FY, MZ, FDX, FDY, FDZ, XREF,
                     YREF, FVX, FVY, FVZ, B_KN, B_KS, B_KB, B_RAD, B_AREA, B_INERT, B_SIGC,
                     B_COH, B_TANPHI, B_GN, B_GS, B_GR, B_FN, B_FS, B_M, B_TBREAK, B_XBREAK, B_YBREAK,
                     B_EBREAK, B_KAPPAF, B_KAPPA, B_ESOFT, B_I, B_J, B_STEP, B_MODE, B_CRIT,
                     FIX_X, FIX_Y, FIX_ROT,
                     WAX, WAY, WBX, WBY, WVX, WVY, WKN, WKS, WMU, WZN, WZS, WFX, WFY, WWORK,
                     WFPX, WFPY, WDX, WDY, WFVX, WFVY, A_FIXWORK, A_LOCAL, A_VISC,
                     A_VISCW, A_FRIC, A_FRICW, A_BREAK, A_NBREAK, A_EXTWORK, A_SOFT, S_KN, S_KS,
                     S_MU, S_MUR,
                     S_ZN, S_ZS, S_ALPHA, S_DT, S_TIME, S_SKIN, S_STEPFRAC, ST_DONE,
                     ST_REBUILD, ST_UNSTABLE)


@njit
def _move_walls(WF, dt):
    wmax = 0.0
    for w in range(WF.shape[1]):
        mx = WF[WVX, w] * dt
        my = WF[WVY, w] * dt
        WF[WAX, w] += mx
        WF[WBX, w] += mx
        WF[WAY, w] += my
        WF[WBY, w] += my
        WF[WDX, w] += mx
        WF[WDY, w] += my
        wmax = max(wmax, WF[WDX, w] ** 2 + WF[WDY, w] ** 2)
    return wmax


@njit
def _after_drift(P, WF, dbuf, S, dt, skin, frac2):
    """Advance the walls and the clock, then test stability and the skin:
    returns (status, worst particle)."""
    wmax = _move_walls(WF, dt)
    S[S_TIME] += dt
    n = P.shape[1]
    dmax = 0.0
    smax = 0.0
    for c in range(dbuf.shape[0]):
        dmax = max(dmax, dbuf[c, 0])
        if not (dbuf[c, 1] <= smax):   # NaN propagates
            smax = dbuf[c, 1]
    if not (smax <= frac2):
        worst = 0
        wv = -1.0
        for i in range(n):
            sd = ((P[VX, i] * dt) ** 2 + (P[VY, i] * dt) ** 2) / P[R, i] ** 2
            if not (sd <= wv):
                wv = sd
                worst = i
                if not (sd == sd):
                    break
        return ST_UNSTABLE, worst
    dm = math.sqrt(dmax)
    if 2.0 * dm > skin or dm + math.sqrt(wmax) > skin:
        return ST_REBUILD, 0
    return ST_DONE, 0


@njit
def _wall_reduce(WF, wbuf, ebuf, dt, forces_only):
    for w in range(WF.shape[1]):
        fx = 0.0
        fy = 0.0
        gx = 0.0
        gy = 0.0
        for c in range(wbuf.shape[0]):
            fx += wbuf[c, w, 0]
            fy += wbuf[c, w, 1]
            gx += wbuf[c, w, 2]
            gy += wbuf[c, w, 3]
            wbuf[c, w, 0] = 0.0
            wbuf[c, w, 1] = 0.0
            wbuf[c, w, 2] = 0.0
            wbuf[c, w, 3] = 0.0
        if not forces_only:
            WF[WWORK, w] += 0.5 * ((WF[WFPX, w] + fx) * WF[WVX, w]
                                   + (WF[WFPY, w] + fy) * WF[WVY, w]) * dt
            ebuf[0, A_VISCW] += 0.5 * ((WF[WFVX, w] + gx) * WF[WVX, w]
                                       + (WF[WFVY, w] + gy) * WF[WVY, w]) * dt
        WF[WFPX, w] = fx
        WF[WFPY, w] = fy
        WF[WFVX, w] = gx
        WF[WFVY, w] = gy
        WF[WFX, w] = -fx
        WF[WFY, w] = -fy


@njit(inline="always")
def _scatter(F, i, j, c0, fx, fy, mi, mj):
    """Add the force (fx, fy) on j and its reaction on i to columns ``c0, c0 + 1`` of
    the buffer `F`, and the moments `mi`, `mj` to column ``c0 + 2``."""
    F[j, c0] += fx
    F[j, c0 + 1] += fy
    F[i, c0] -= fx
    F[i, c0 + 1] -= fy
    F[j, c0 + 2] += mj
    F[i, c0 + 2] += mi


@njit(inline="always")
def _kinematics(Q, i, j, dx, dy, d, ri, rj):
    """Unit normal i -> j, the distances of the contact point from both centres
    (split in the ratio of the radii) and the normal and tangential relative
    velocity (tangent (-ny, nx)) of the pair at centre distance `d`."""
    inv = 1.0 / d
    nx = dx * inv
    ny = dy * inv
    li = ri * d / (ri + rj)
    lj = d - li
    wi = Q[i, QW]
    wj = Q[j, QW]
    dvx = Q[j, QVX] - Q[i, QVX]
    dvy = Q[j, QVY] - Q[i, QVY]
    vn = dvx * nx + dvy * ny
    vt = -dvx * ny + dvy * nx - wi * li - wj * lj
    return nx, ny, li, lj, vn, vt, wi, wj


@njit
def _pair_forces(k0, k1, Q, F, pi, pj, pfs, pmr, S, e, dti):
    """Contact forces of pairs ``k0 <= k < k1`` into the chunk's buffer `F` (n, NG).

    The pair, bond and wall laws are written out inside their loops: the same
    code called once per pair as a Numba function (even with ``inline="always"``)
    ran about 10x slower, measured on the 5k benchmark. The small inlined pieces
    shared with the bonds (`_kinematics`, `_scatter`) cost nothing measurable."""
    kn = S[S_KN]
    ks = S[S_KS]
    mu = S[S_MU]
    zn = S[S_ZN]
    zs = S[S_ZS]
    mur = S[S_MUR]
    for k in range(k0, k1):
        i = pi[k]
        j = pj[k]
        dx = Q[j, QX] - Q[i, QX]
        dy = Q[j, QY] - Q[i, QY]
        ri = Q[i, QR]
        rj = Q[j, QR]
        rs = ri + rj
        d2 = dx * dx + dy * dy
        if d2 >= rs * rs or d2 == 0.0:
            fs0 = pfs[k]
            if fs0 != 0.0:
                # the shear spring's energy is lost when the contact opens
                e[A_FRIC] += 0.5 * fs0 * fs0 / ks
                pfs[k] = 0.0
            if mur > 0.0:
                m0 = pmr[k]
                if m0 != 0.0:
                    # so is the rolling spring's
                    rb = ri * rj / rs
                    e[A_FRIC] += 0.5 * m0 * m0 / (ks * rb * rb)
                    pmr[k] = 0.0
            continue
        d = math.sqrt(d2)
        nx, ny, li, lj, vn, vt, wi, wj = _kinematics(Q, i, j, dx, dy, d, ri, rj)
        fn = kn * (rs - d)
        fs0 = pfs[k]
        dus = vt * dti
        fs = fs0 - ks * dus
        fmax = mu * fn
        if fs > fmax or fs < -fmax:
            fs = fmax if fs > 0.0 else -fmax
            # work done on the shear spring (trapezoidal) minus its energy change
            e[A_FRIC] += -0.5 * (fs0 + fs) * dus - 0.5 * (fs * fs - fs0 * fs0) / ks
        pfs[k] = fs
        _scatter(F, i, j, GFX, fn * nx - fs * ny, fn * ny + fs * nx, -(li * fs), -(lj * fs))
        if mur > 0.0:
            # rolling resistance (PFC rrlinear): an elastic-plastic moment on the
            # relative rotation, k_r = ks Rb^2, |M| <= mur Rb Fn, Rb = ri rj/(ri + rj)
            rb = ri * rj / rs
            kr = ks * rb * rb
            m0 = pmr[k]
            dth = (wj - wi) * dti
            mr = m0 - kr * dth
            mmax = mur * rb * fn
            if mr > mmax or mr < -mmax:
                mr = mmax if mr > 0.0 else -mmax
                e[A_FRIC] += -0.5 * (m0 + mr) * dth - 0.5 * (mr * mr - m0 * m0) / kr
            pmr[k] = mr
            F[j, GMZ] += mr
            F[i, GMZ] -= mr
        if zn > 0.0 or zs > 0.0:
            mi = Q[i, QM]
            mj = Q[j, QM]
            meff = mi * mj / (mi + mj)
            gn = -2.0 * zn * math.sqrt(meff * kn) * vn
            gt = -2.0 * zs * math.sqrt(meff * ks) * vt
            _scatter(F, i, j, GVX, gn * nx - gt * ny, gn * ny + gt * nx, -(li * gt),
                     -(lj * gt))


@njit(inline="always")
def _bond_lanes(kb, m, BH, BX, TA, TB, dti, U, uniform):
    """Stage 2 of `_bond_forces` for bonds ``kb .. kb + m``. With `uniform` (a constant:
    inlined, the branch folds away) every bond has the constants ``U[row]`` of the
    first packed bond (one bond type, as LAMMPS stores coefficients per type), so
    the loop reads only the bonds' state rows, 40 bytes a bond instead of 144."""
    u_area = U[H_AREA]
    u_c1 = U[H_C1]
    u_c2 = U[H_C2]
    u_c3 = U[H_C3]
    u_flag = U[H_FLAG]
    u_gn = U[H_GN]
    u_gr = U[H_GR]
    u_gs = U[H_GS]
    u_inert = U[H_INERT]
    u_kb = U[H_KB]
    u_kn = U[H_KN]
    u_ks = U[H_KS]
    u_rad = U[H_RAD]
    # unsigned indices: no negative-index wrap-around on kb + t, so the loads are
    # affine in t and the loop vectorises
    ub = np.uint64(kb)
    for t in range(np.uint64(m)):
        k = ub + np.uint64(t)  # uint64 + int is float64 in NumPy < 2 (pure-Python mode)
        dx = TA[T_DX * BLK + t]
        dy = TA[T_DY * BLK + t]
        d = math.sqrt(dx * dx + dy * dy)
        # d = 0 (a broken bond's stand-in, coincident centres) takes the scalar path;
        # the guard only keeps the pure-Python kernels (NUMBA_DISABLE_JIT) from raising
        inv = 1.0 / d if d != 0.0 else 0.0
        nx = dx * inv
        ny = dy * inv
        ri = TA[T_RI * BLK + t]
        rj = TA[T_RJ * BLK + t]
        li = ri * d / (ri + rj)
        lj = d - li
        wi = TA[T_WI * BLK + t]
        wj = TA[T_WJ * BLK + t]
        dvx = TA[T_DVX * BLK + t]
        dvy = TA[T_DVY * BLK + t]
        vn = dvx * nx + dvy * ny
        vt = -dvx * ny + dvy * nx - wi * li - wj * lj
        dw = wj - wi
        fn = BH[H_FN, k] + (u_kn if uniform else BH[H_KN, k]) * vn * dti
        fs = BH[H_FS, k] - (u_ks if uniform else BH[H_KS, k]) * vt * dti
        mb = BH[H_M, k] - (u_kb if uniform else BH[H_KB, k]) * dw * dti
        inert = (u_inert if uniform else BH[H_INERT, k])
        rad = u_rad if uniform else BH[H_RAD, k]
        mra = abs(mb) * rad * (u_area if uniform else BH[H_AREA, k])
        sai = fn * inert + mra
        afs = abs(fs) * inert
        c1 = (u_c1 if uniform else BH[H_C1, k])
        c2 = (u_c2 if uniform else BH[H_C2, k])
        c3 = (u_c3 if uniform else BH[H_C3, k])
        flag = (u_flag if uniform else BH[H_FLAG, k])
        # both brittle criteria on the bond's three strength terms, then the right one
        pc = (sai >= c1) | (afs >= c2 - sai * c3)
        tens = (max(fn, 0.0) * inert + mra) * c2
        bpm = tens + afs * c3 >= c1
        fails = bpm if flag == 1.0 else pc
        slow = fails | (flag >= 2.0) | (d == 0.0) | (BX[X_I, k] < 0)
        TB[T_SLOW * BLK + t] = 1.0 if slow else 0.0
        TB[T_FN * BLK + t] = fn
        TB[T_FS * BLK + t] = fs
        TB[T_M * BLK + t] = mb
        # tension pulls j towards i
        TB[T_FX * BLK + t] = -fn * nx - fs * ny
        TB[T_FY * BLK + t] = -fn * ny + fs * nx
        TB[T_MZJ * BLK + t] = mb - lj * fs
        TB[T_MZI * BLK + t] = -mb - li * fs
        vfn = -(u_gn if uniform else BH[H_GN, k]) * vn
        vfs = -(u_gs if uniform else BH[H_GS, k]) * vt
        vm = -(u_gr if uniform else BH[H_GR, k]) * dw
        TB[T_GX * BLK + t] = vfn * nx - vfs * ny
        TB[T_GY * BLK + t] = vfn * ny + vfs * nx
        TB[T_GZJ * BLK + t] = vm - lj * vfs
        TB[T_GZI * BLK + t] = -vm - li * vfs


@njit
def _bond_forces(k0, k1, Q, F, BH, BC, BX, BF, BI, TA, TB, e, dti, step, time, U, uniform):
    """Forces of the packed bonds ``k0 <= k < k1`` into the chunk's buffer `F`; a
    bond that fails is recorded in the public arrays `BF`, `BI` at once.

    Blocks of `BLK` bonds in three stages: gather the particles' data into the
    stage buffer `TA`; the trial forces, the brittle failure tests and the force
    components into `TB` in a loop the compiler vectorises (each lane does exactly
    the scalar operations, so the results are the same bits); then scatter the
    forces. The stage buffers are flat, with rows at compile-time offsets
    ``row * BLK``, and the block's bond index is unsigned: both are needed for the
    compiler to prove the loop's accesses independent (measured: with 2-D buffers
    or a signed index it stays scalar). A bond that fails, softens, has coincident centres or is
    broken takes the scalar path (`_bond_scalar`), which also does the bookkeeping
    of failures. `U`, `uniform`: see `_bond_lanes`."""
    for kb in range(k0, k1, BLK):
        m = min(BLK, k1 - kb)
        for t in range(m):
            k = kb + t
            i = BX[X_I, k]
            j = BX[X_J, k]
            if i < 0:
                i = j
            TA[T_DX * BLK + t] = Q[j, QX] - Q[i, QX]
            TA[T_DY * BLK + t] = Q[j, QY] - Q[i, QY]
            TA[T_RI * BLK + t] = Q[i, QR]
            TA[T_RJ * BLK + t] = Q[j, QR]
            TA[T_WI * BLK + t] = Q[i, QW]
            TA[T_WJ * BLK + t] = Q[j, QW]
            TA[T_DVX * BLK + t] = Q[j, QVX] - Q[i, QVX]
            TA[T_DVY * BLK + t] = Q[j, QVY] - Q[i, QVY]
        if uniform:
            _bond_lanes(kb, m, BH, BX, TA, TB, dti, U, True)
        else:
            _bond_lanes(kb, m, BH, BX, TA, TB, dti, U, False)
        for t in range(m):
            k = kb + t
            if TB[T_SLOW * BLK + t] != 0.0:
                _bond_scalar(k, Q, F, BH, BC, BX, BF, BI, e, dti, step, time)
                continue
            i = BX[X_I, k]
            j = BX[X_J, k]
            BH[H_FN, k] = TB[T_FN * BLK + t]
            BH[H_FS, k] = TB[T_FS * BLK + t]
            BH[H_M, k] = TB[T_M * BLK + t]
            _scatter(F, i, j, GFX, TB[T_FX * BLK + t], TB[T_FY * BLK + t],
                     TB[T_MZI * BLK + t], TB[T_MZJ * BLK + t])
            _scatter(F, i, j, GVX, TB[T_GX * BLK + t], TB[T_GY * BLK + t],
                     TB[T_GZI * BLK + t], TB[T_GZJ * BLK + t])


@njit
def _bond_scalar(k, Q, F, BH, BC, BX, BF, BI, e, dti, step, time):
    """One packed bond, every case: brittle, softening, failing (recorded in `BF`,
    `BI`), coincident centres, broken (skipped)."""
    i = BX[X_I, k]
    if i < 0:
        return
    j = BX[X_J, k]
    dx = Q[j, QX] - Q[i, QX]
    dy = Q[j, QY] - Q[i, QY]
    d = math.sqrt(dx * dx + dy * dy)
    if d == 0.0:
        return
    nx, ny, li, lj, vn, vt, wi, wj = _kinematics(Q, i, j, dx, dy, d, Q[i, QR], Q[j, QR])
    dw = wj - wi
    kn = BH[H_KN, k]
    ks = BH[H_KS, k]
    kb = BH[H_KB, k]
    fn0 = BH[H_FN, k]
    fs0 = BH[H_FS, k]
    mb0 = BH[H_M, k]
    fn = fn0 + kn * vn * dti
    fs = fs0 - ks * vt * dti
    mb = mb0 - kb * dw * dti
    # stresses compared after multiplying by A*I (no divisions):
    # sigma A I = Fn I + |M| Rb A,  tau A I = |Fs| I
    inert = BH[H_INERT, k]
    mra = abs(mb) * BH[H_RAD, k] * BH[H_AREA, k]
    kf = BC[C_KF, k]
    bpm = BH[H_FLAG, k] == 1.0 or BH[H_FLAG, k] == 3.0
    # sd: the factor (1 - D) on a softening bond's trial forces; exactly 1 for a
    # brittle bond (x 1.0 is exact, so the brittle path is bit-identical)
    sd = 1.0
    mode = 0
    eb = 0.0
    etot = 0.0
    k1v = 0.0
    if kf > 0.0:
        # softening bond: failure index of the trial (undamaged) state, isotropic
        # damage from its history, forces (1 - D) x trial (see the module doc)
        if not bpm:
            sai = fn * inert + mra
            pt = sai / BH[H_C1, k]
            # Mohr-Coulomb as (tau + sigma tan phi) / c: 1 on the brittle bond's
            # surface and linear in the trial state (tau / (c - sigma tan phi) would
            # blow up at sigma = c / tan phi while a pure-tension bond softens)
            ps = (abs(fs) * inert + sai * BH[H_C3, k]) / BH[H_C2, k]
            phi = max(pt, ps)
            smode = 1 if pt >= ps else 2
        else:
            tens = (max(fn, 0.0) * inert + mra) * BH[H_C2, k]
            shr = abs(fs) * inert * BH[H_C3, k]
            phi = (tens + shr) / BH[H_C1, k]
            smode = 1 if tens >= shr else 2
        k0v = BC[C_KAPPA, k]
        d0 = 0.0 if k0v <= 1.0 else kf * (k0v - 1.0) / (k0v * (kf - 1.0))
        k1v = phi if phi > k0v else k0v
        # trial energy as the product of the old and new trial forces: with the
        # trapezoidal work of the applied forces the step's dissipation is exactly
        # (D1 - D0) times this (and the break release (1 - D0) times it)
        ecross = 0.5 * (fn0 * fn / kn + fs0 * fs / ks + mb0 * mb / kb)
        BC[C_KAPPA, k] = k1v
        if k1v >= kf:
            mode = smode
            eb = (1.0 - d0) * ecross
            etot = eb + BC[C_ESOFT, k]
        else:
            d1 = 0.0 if k1v <= 1.0 else kf * (k1v - 1.0) / (k1v * (kf - 1.0))
            if d1 > d0:
                ds = (d1 - d0) * ecross
                BC[C_ESOFT, k] += ds
                e[A_SOFT] += ds
            sd = 1.0 - d1
    else:
        if not bpm:
            sai = fn * inert + mra
            if sai >= BH[H_C1, k]:
                mode = 1
            elif abs(fs) * inert >= BH[H_C2, k] - sai * BH[H_C3, k]:
                mode = 2
        else:
            tens = (max(fn, 0.0) * inert + mra) * BH[H_C2, k]
            shr = abs(fs) * inert * BH[H_C3, k]
            if tens + shr >= BH[H_C1, k]:
                mode = 1 if tens >= shr else 2
        if mode != 0:
            eb = 0.5 * (fn * fn / kn + fs * fs / ks + mb * mb / kb)
            etot = eb
    if mode != 0:
        b = BX[X_B, k]
        BF[B_EBREAK, b] = etot
        BF[B_TBREAK, b] = time
        BF[B_XBREAK, b] = Q[i, QX] + li * nx
        BF[B_YBREAK, b] = Q[i, QY] + li * ny
        BF[B_FN, b] = 0.0
        BF[B_FS, b] = 0.0
        BF[B_M, b] = 0.0
        if kf > 0.0:
            BF[B_KAPPA, b] = k1v
            BF[B_ESOFT, b] = BC[C_ESOFT, k]
        BI[B_STEP, b] = step
        BI[B_MODE, b] = mode
        BX[X_I, k] = -1
        e[A_BREAK] += eb
        e[A_NBREAK] += 1.0
        return
    BH[H_FN, k] = fn
    BH[H_FS, k] = fs
    BH[H_M, k] = mb
    fn *= sd
    fs *= sd
    mb *= sd
    # tension pulls j towards i
    _scatter(F, i, j, GFX, -fn * nx - fs * ny, -fn * ny + fs * nx, -mb - li * fs, mb - lj * fs)
    gn = BH[H_GN, k] * sd
    gs = BH[H_GS, k] * sd
    gr = BH[H_GR, k] * sd
    if gn > 0.0 or gs > 0.0 or gr > 0.0:
        vfn = -gn * vn
        vfs = -gs * vt
        vm = -gr * dw
        _scatter(F, i, j, GVX, vfn * nx - vfs * ny, vfn * ny + vfs * nx, -vm - li * vfs,
                 vm - lj * vfs)


@njit
def _wall_forces(w0, w1, Q, F, wb, WF, cp, cw, cfs, corder, e, dti):
    """Wall-contact forces of the candidates ``corder[w0:w1]`` into `F` and the
    chunk's wall buffer `wb`."""
    for kk in range(w0, w1):
        k = corder[kk]
        p = cp[k]
        w = cw[k]
        px = Q[p, QX]
        py = Q[p, QY]
        ax = WF[WAX, w]
        ay = WF[WAY, w]
        ex = WF[WBX, w] - ax
        ey = WF[WBY, w] - ay
        L2 = ex * ex + ey * ey
        s = 0.0
        if L2 > 0.0:
            s = ((px - ax) * ex + (py - ay) * ey) / L2
            s = min(1.0, max(0.0, s))
        dx = px - (ax + s * ex)
        dy = py - (ay + s * ey)
        d2 = dx * dx + dy * dy
        r = Q[p, QR]
        ks = WF[WKS, w]
        if d2 >= r * r or d2 == 0.0:
            fs0 = cfs[k]
            if fs0 != 0.0:
                e[A_FRICW] += 0.5 * fs0 * fs0 / ks
                cfs[k] = 0.0
            continue
        d = math.sqrt(d2)
        inv = 1.0 / d
        nx = dx * inv
        ny = dy * inv
        kn = WF[WKN, w]
        dvx = Q[p, QVX] - WF[WVX, w]
        dvy = Q[p, QVY] - WF[WVY, w]
        vn = dvx * nx + dvy * ny
        vt = -dvx * ny + dvy * nx - Q[p, QW] * d
        fn = kn * (r - d)
        fs0 = cfs[k]
        dus = vt * dti
        fs = fs0 - ks * dus
        fmax = WF[WMU, w] * fn
        if fs > fmax or fs < -fmax:
            fs = fmax if fs > 0.0 else -fmax
            e[A_FRICW] += -0.5 * (fs0 + fs) * dus - 0.5 * (fs * fs - fs0 * fs0) / ks
        cfs[k] = fs
        fx = fn * nx - fs * ny
        fy = fn * ny + fs * nx
        F[p, GFX] += fx
        F[p, GFY] += fy
        F[p, GMZ] -= d * fs
        wb[w, 0] += fx
        wb[w, 1] += fy
        zn = WF[WZN, w]
        zs = WF[WZS, w]
        if zn > 0.0 or zs > 0.0:
            m = Q[p, QM]
            gn = -2.0 * zn * math.sqrt(m * kn) * vn
            gt = -2.0 * zs * math.sqrt(m * ks) * vt
            fx = gn * nx - gt * ny
            fy = gn * ny + gt * nx
            F[p, GVX] += fx
            F[p, GVY] += fy
            F[p, GVZ] -= d * gt
            wb[w, 0] += fx
            wb[w, 1] += fy
            wb[w, 2] += fx
            wb[w, 3] += fy


#: the packed bond rows that are constants of the bond (not its state)
_CONST_ROWS = (H_KN, H_KS, H_KB, H_INERT, H_RAD, H_AREA, H_C1, H_C2, H_C3, H_GN, H_GS, H_GR,
               H_FLAG)


@njit
def prepare(P, BF, BI, border, Q, BH, BC, BX, U, CH, rowstart, pj, cp, corder):
    """Pack the kernel blocks from the public arrays before an `advance` call.

    `Q` from ``P``; the intact bonds of `border` (public bond indices sorted by
    their lower particle index) into `BH`, `BC`, `BX`; the work chunks `CH`: chunk
    c owns particles ``[c n / nchunk, (c + 1) n / nchunk)``, the pairs whose first
    particle and the bonds whose lower particle it owns, and the wall candidates of
    its particles; `U` the first bond's constant rows. Returns the number of packed
    bonds (-1 if `border` does not sort them by lower particle) and whether every bond
    has those constants (`_bond_lanes`). The partition
    depends on the number of chunks only, never on the number of threads."""
    n = P.shape[1]
    nchunk = CH.shape[0]
    for i in range(n):
        Q[i, QX] = P[X, i]
        Q[i, QY] = P[Y, i]
        Q[i, QVX] = P[VX, i]
        Q[i, QVY] = P[VY, i]
        Q[i, QW] = P[W, i]
        Q[i, QR] = P[R, i]
        Q[i, QM] = P[M, i]
    nbl = 0
    for q in range(border.size):
        b = border[q]
        if BI[B_STEP, b] >= 0:
            continue
        BH[H_KN, nbl] = BF[B_KN, b]
        BH[H_KS, nbl] = BF[B_KS, b]
        BH[H_KB, nbl] = BF[B_KB, b]
        BH[H_FN, nbl] = BF[B_FN, b]
        BH[H_FS, nbl] = BF[B_FS, b]
        BH[H_M, nbl] = BF[B_M, b]
        area = BF[B_AREA, b]
        inert = BF[B_INERT, b]
        sigc = BF[B_SIGC, b]
        coh = BF[B_COH, b]
        ai = area * inert
        BH[H_INERT, nbl] = inert
        BH[H_RAD, nbl] = BF[B_RAD, b]
        BH[H_AREA, nbl] = area
        kf = BF[B_KAPPAF, b]
        if BI[B_CRIT, b] == 0:
            BH[H_C1, nbl] = sigc * ai
            BH[H_C2, nbl] = coh * ai
            BH[H_C3, nbl] = BF[B_TANPHI, b]
            BH[H_FLAG, nbl] = 2.0 if kf > 0.0 else 0.0
        else:
            BH[H_C1, nbl] = sigc * coh * ai
            BH[H_C2, nbl] = coh
            BH[H_C3, nbl] = sigc
            BH[H_FLAG, nbl] = 3.0 if kf > 0.0 else 1.0
        BH[H_GN, nbl] = BF[B_GN, b]
        BH[H_GS, nbl] = BF[B_GS, b]
        BH[H_GR, nbl] = BF[B_GR, b]
        BC[C_KF, nbl] = kf
        BC[C_KAPPA, nbl] = BF[B_KAPPA, b]
        BC[C_ESOFT, nbl] = BF[B_ESOFT, b]
        BX[X_I, nbl] = BI[B_I, b]
        BX[X_J, nbl] = BI[B_J, b]
        BX[X_B, nbl] = b
        if nbl > 0 and (min(BX[X_I, nbl], BX[X_J, nbl])
                        < min(BX[X_I, nbl - 1], BX[X_J, nbl - 1])):
            # `border` is stale (the bond table changed in place): the chunks need the
            # bonds by lower particle, so the caller re-sorts and packs again
            return -1, False
        nbl += 1
    # one bond type? (every constant row equal to the first bond's; NaN never is)
    uniform = nbl > 0
    for r in _CONST_ROWS:
        U[r] = BH[r, 0] if nbl > 0 else 0.0
        for k in range(1, nbl):
            if BH[r, k] != U[r]:
                uniform = False
                break
    kb = 0
    kw = 0
    nc = corder.size
    for c in range(nchunk):
        a = (c * n) // nchunk
        z = ((c + 1) * n) // nchunk
        CH[c, CH_A] = a
        CH[c, CH_B] = z
        CH[c, CH_P0] = rowstart[a]
        CH[c, CH_P1] = rowstart[z]
        hi = z - 1
        for k in range(rowstart[a], rowstart[z]):
            hi = max(hi, pj[k])
        CH[c, CH_B0] = kb
        while kb < nbl and min(BX[X_I, kb], BX[X_J, kb]) < z:
            hi = max(hi, max(BX[X_I, kb], BX[X_J, kb]))
            kb += 1
        CH[c, CH_B1] = kb
        CH[c, CH_W0] = kw
        while kw < nc and cp[corder[kw]] < z:
            kw += 1
        CH[c, CH_W1] = kw
        CH[c, CH_HI] = hi
    return nbl, uniform


@njit
def finish(BF, BH, BC, BX, nbl):
    """Copy the packed bonds' state (forces, softening history) back to `BF`."""
    for k in range(nbl):
        if BX[X_I, k] < 0:
            continue
        b = BX[X_B, k]
        BF[B_FN, b] = BH[H_FN, k]
        BF[B_FS, b] = BH[H_FS, k]
        BF[B_M, b] = BH[H_M, k]
        BF[B_KAPPA, b] = BC[C_KAPPA, k]
        BF[B_ESOFT, b] = BC[C_ESOFT, k]


@njit(inline="always")
def _first_kick_drift(i, P, Q, fixed, hdt, dt, E, ext):
    """First half kick and drift of particle i (its forces in ``P``); returns the
    work of local damping, of the prescribed DOFs, of the dashpots and of the
    external loads `E` (if `ext`) on the drift, the squared step length over r^2
    and the squared displacement since the last list build."""
    f = fixed[i]
    wloc = 0.0
    wfix = 0.0
    wvis = 0.0
    v0 = P[VX, i]
    if f & FIX_X:
        wfix -= P[FX, i] * v0 * hdt
        wvis -= P[FVX, i] * v0 * hdt
    else:
        v1 = v0 + hdt * (P[FX, i] + P[FDX, i]) * P[IM, i]
        wloc -= P[FDX, i] * (v0 + v1) * 0.5 * hdt
        wvis -= P[FVX, i] * (v0 + v1) * 0.5 * hdt
        P[VX, i] = v1
    v0 = P[VY, i]
    if f & FIX_Y:
        wfix -= P[FY, i] * v0 * hdt
        wvis -= P[FVY, i] * v0 * hdt
    else:
        v1 = v0 + hdt * (P[FY, i] + P[FDY, i]) * P[IM, i]
        wloc -= P[FDY, i] * (v0 + v1) * 0.5 * hdt
        wvis -= P[FVY, i] * (v0 + v1) * 0.5 * hdt
        P[VY, i] = v1
    v0 = P[W, i]
    if f & FIX_ROT:
        wfix -= P[MZ, i] * v0 * hdt
        wvis -= P[FVZ, i] * v0 * hdt
    else:
        v1 = v0 + hdt * (P[MZ, i] + P[FDZ, i]) * P[II, i]
        wloc -= P[FDZ, i] * (v0 + v1) * 0.5 * hdt
        wvis -= P[FVZ, i] * (v0 + v1) * 0.5 * hdt
        P[W, i] = v1
    vx = P[VX, i]
    vy = P[VY, i]
    w = P[W, i]
    ddx = vx * dt
    ddy = vy * dt
    x = P[X, i] + ddx
    y = P[Y, i] + ddy
    P[X, i] = x
    P[Y, i] = y
    P[TH, i] += w * dt
    Q[i, QX] = x
    Q[i, QY] = y
    Q[i, QVX] = vx
    Q[i, QVY] = vy
    Q[i, QW] = w
    wext = 0.0
    if ext:
        wext = E[0, i] * ddx + E[1, i] * ddy + E[2, i] * w * dt
    rr = P[R, i]
    sd = (ddx * ddx + ddy * ddy) / (rr * rr)
    ex = x - P[XREF, i]
    ey = y - P[YREF, i]
    return wloc, wfix, wvis, wext, sd, ex * ex + ey * ey


@njit(inline="always")
def _dof_kicks(fr, v0, force, dash, inv_m, hdt, alpha, more, wl, wf, wv):
    """The half kick(s) of one degree of freedom without branches (`fr`: fixed);
    returns its local damping force, its new velocity and the three work sums."""
    fd = 0.0 if fr | (v0 == 0.0) else -math.copysign(alpha * abs(force), v0)
    v1 = v0 if fr else v0 + hdt * (force + fd) * inv_m
    wl -= 0.0 if fr else fd * (v0 + v1) * 0.5 * hdt
    wf -= force * v0 * hdt if fr else 0.0
    wv -= dash * v0 * hdt if fr else dash * (v0 + v1) * 0.5 * hdt
    if more:
        v2 = v1 if fr else v1 + hdt * (force + fd) * inv_m
        wl -= 0.0 if fr else fd * (v1 + v2) * 0.5 * hdt
        wf -= force * v1 * hdt if fr else 0.0
        wv -= dash * v1 * hdt if fr else dash * (v1 + v2) * 0.5 * hdt
        v1 = v2
    return fd, v1, wl, wf, wv


@njit(inline="always")
def _kick_lanes(i0, m, P, fixed, KA, KB, hdt, dt, alpha, more):
    """Stage 2 of `_kick_block`. Called with a constant `more`: inlined, the branch on it
    folds away; a branch left inside the loop keeps the compiler from vectorising it."""
    ui = np.uint64(i0)
    for t in range(np.uint64(m)):
        i = ui + np.uint64(t)
        f = fixed[i]
        im = P[IM, i]
        fdx, vx, wl, wf, wv = _dof_kicks((f & FIX_X) != 0, P[VX, i], KA[K_FX * BLK + t],
                                         KA[K_GX * BLK + t], im, hdt, alpha, more,
                                         0.0, 0.0, 0.0)
        fdy, vy, wl, wf, wv = _dof_kicks((f & FIX_Y) != 0, P[VY, i], KA[K_FY * BLK + t],
                                         KA[K_GY * BLK + t], im, hdt, alpha, more, wl, wf, wv)
        fdz, w, wl, wf, wv = _dof_kicks((f & FIX_ROT) != 0, P[W, i], KA[K_MZ * BLK + t],
                                        KA[K_GZ * BLK + t], P[II, i], hdt, alpha, more, wl,
                                        wf, wv)
        KB[K_FDX * BLK + t] = fdx
        KB[K_FDY * BLK + t] = fdy
        KB[K_FDZ * BLK + t] = fdz
        KB[K_VX * BLK + t] = vx
        KB[K_VY * BLK + t] = vy
        KB[K_W * BLK + t] = w
        KB[K_WL * BLK + t] = wl
        KB[K_WF * BLK + t] = wf
        KB[K_WV * BLK + t] = wv
        if more:
            ddx = vx * dt
            ddy = vy * dt
            x = P[X, i] + ddx
            y = P[Y, i] + ddy
            KB[K_X * BLK + t] = x
            KB[K_Y * BLK + t] = y
            KB[K_TH * BLK + t] = P[TH, i] + w * dt
            KB[K_WE * BLK + t] = (KA[K_E0 * BLK + t] * ddx + KA[K_E1 * BLK + t] * ddy
                                  + KA[K_E2 * BLK + t] * w * dt)
            rr = P[R, i]
            KB[K_SD * BLK + t] = (ddx * ddx + ddy * ddy) / (rr * rr)
            ex = x - P[XREF, i]
            ey = y - P[YREF, i]
            KB[K_D2 * BLK + t] = ex * ex + ey * ey


@njit
def _kick_block(i0, m, c, P, fixed, Q, G, CH, E, ext, KA, KB, hdt, dt, alpha, more,
                forces_only):
    """Second half kick of particles ``i0 <= i < i0 + m`` and, if `more`, the first
    half kick and drift of the next step; returns the block's work of local damping,
    prescribed DOFs, dashpots and external loads, the largest squared step over r^2
    (NaN propagates) and the largest squared displacement since the list build.

    Three stages as in `_bond_forces`: sum the chunk buffers into the flat stage
    buffer `KA` (and zero them); both kicks and the drift in a loop without
    branches that the compiler vectorises (into `KB`; each lane does the scalar
    operations, fixed DOFs by selection); store the results in ``P`` and `Q` and
    sum the work terms in particle order. `forces_only`: store the forces and the
    local damping force of the current velocity, move nothing."""
    for t in range(m):
        i = i0 + t
        fx = 0.0
        fy = 0.0
        mz = 0.0
        gx = 0.0
        gy = 0.0
        gz = 0.0
        for q in range(c + 1):
            if CH[q, CH_HI] >= i:
                fx += G[q, i, GFX]
                fy += G[q, i, GFY]
                mz += G[q, i, GMZ]
                gx += G[q, i, GVX]
                gy += G[q, i, GVY]
                gz += G[q, i, GVZ]
                G[q, i, GFX] = 0.0
                G[q, i, GFY] = 0.0
                G[q, i, GMZ] = 0.0
                G[q, i, GVX] = 0.0
                G[q, i, GVY] = 0.0
                G[q, i, GVZ] = 0.0
        fx += gx
        fy += gy
        mz += gz
        e0 = 0.0
        e1 = 0.0
        e2 = 0.0
        if ext:
            e0 = E[0, i]
            e1 = E[1, i]
            e2 = E[2, i]
            fx += e0
            fy += e1
            mz += e2
        KA[K_FX * BLK + t] = fx
        KA[K_FY * BLK + t] = fy
        KA[K_MZ * BLK + t] = mz
        KA[K_GX * BLK + t] = gx
        KA[K_GY * BLK + t] = gy
        KA[K_GZ * BLK + t] = gz
        KA[K_E0 * BLK + t] = e0
        KA[K_E1 * BLK + t] = e1
        KA[K_E2 * BLK + t] = e2
    if more:
        _kick_lanes(i0, m, P, fixed, KA, KB, hdt, dt, alpha, True)
    else:
        _kick_lanes(i0, m, P, fixed, KA, KB, hdt, dt, alpha, False)
    if forces_only:
        for t in range(m):
            i = i0 + t
            KB[K_VX * BLK + t] = P[VX, i]
            KB[K_VY * BLK + t] = P[VY, i]
            KB[K_W * BLK + t] = P[W, i]
            KB[K_WL * BLK + t] = 0.0
            KB[K_WF * BLK + t] = 0.0
            KB[K_WV * BLK + t] = 0.0
    swl = 0.0
    swf = 0.0
    swv = 0.0
    swe = 0.0
    smax = 0.0
    dmax = 0.0
    for t in range(m):
        i = i0 + t
        if not more:
            # the forces, dashpot and local damping forces are read by the first half
            # kick of the next call and by the user; within a call the fused loop has
            # used them already, so they are stored on a call's last step only
            P[FX, i] = KA[K_FX * BLK + t]
            P[FY, i] = KA[K_FY * BLK + t]
            P[MZ, i] = KA[K_MZ * BLK + t]
            P[FVX, i] = KA[K_GX * BLK + t]
            P[FVY, i] = KA[K_GY * BLK + t]
            P[FVZ, i] = KA[K_GZ * BLK + t]
            P[FDX, i] = KB[K_FDX * BLK + t]
            P[FDY, i] = KB[K_FDY * BLK + t]
            P[FDZ, i] = KB[K_FDZ * BLK + t]
        vx = KB[K_VX * BLK + t]
        vy = KB[K_VY * BLK + t]
        w = KB[K_W * BLK + t]
        P[VX, i] = vx
        P[VY, i] = vy
        P[W, i] = w
        swl += KB[K_WL * BLK + t]
        swf += KB[K_WF * BLK + t]
        swv += KB[K_WV * BLK + t]
        if more:
            x = KB[K_X * BLK + t]
            y = KB[K_Y * BLK + t]
            P[X, i] = x
            P[Y, i] = y
            P[TH, i] = KB[K_TH * BLK + t]
            Q[i, QX] = x
            Q[i, QY] = y
            Q[i, QVX] = vx
            Q[i, QVY] = vy
            Q[i, QW] = w
            swe += KB[K_WE * BLK + t]
            sd = KB[K_SD * BLK + t]
            if not (sd <= smax):
                smax = sd
            dmax = max(dmax, KB[K_D2 * BLK + t])
    return swl, swf, swv, swe, smax, dmax


@pnjit
def advance(nsteps, mode, step0, P, fixed, Q, G, BH, BC, BX, U, uniform, TA, TB, KA, KB, BF, BI,
            CH, pi, pj, pfs, pmr, WF, cp, cw, cfs, corder, S, wbuf, ebuf, dbuf, E, prof):
    """Run up to `nsteps` steps (after `prepare` packed `Q`, the bond blocks and `CH`).

    `E` (3, N): external force x, y and moment per particle, added to the
    unbalanced force at every force evaluation; ``(3, 0)`` for none (the loops
    then skip it). `prof` (nchunk + 1, NPR) int64 accumulates cycle-counter ticks
    per phase (`dem.kernels.ticks`); ``(0, NPR)`` for none.

    mode 0: normal; 1: resume after a rebuild (the drift of the first step is
    done); 2: forces only at the current state (no increments, no motion).
    Returns ``(steps_done, status, info)``; status ST_DONE, ST_REBUILD (the drift
    of step ``steps_done + 1`` is done, its forces pending) or ST_UNSTABLE (info =
    the particle that moved too far in one step).

    The second half kick of a step and the first half kick and drift of the next
    are fused into one pass over the particles. Each chunk accumulates its forces
    into its own buffer ``G[c]`` (no races); a particle's forces are the sum of the
    buffers of the chunks whose forces reach it, in chunk order.
    """
    nchunk = CH.shape[0]
    n = P.shape[1]
    dt = S[S_DT]
    hdt = 0.5 * dt
    alpha = S[S_ALPHA]
    skin = S[S_SKIN]
    frac2 = S[S_STEPFRAC] * S[S_STEPFRAC]
    forces_only = mode == 2
    ext = E.shape[1] == n and n > 0
    timing = prof.shape[0] > 0
    dti = 0.0 if forces_only else dt
    if mode == 0 and nsteps > 0:
        for c in prange(nchunk):
            dmax = 0.0
            smax = 0.0
            wl = 0.0
            wf = 0.0
            wv = 0.0
            we = 0.0
            for i in range(CH[c, CH_A], CH[c, CH_B]):
                a1, a2, a3, a4, sd, d2 = _first_kick_drift(i, P, Q, fixed, hdt, dt, E, ext)
                wl += a1
                wf += a2
                wv += a3
                we += a4
                if not (sd <= smax):
                    smax = sd
                dmax = max(dmax, d2)
            dbuf[c, 0] = dmax
            dbuf[c, 1] = smax
            ebuf[c, A_LOCAL] += wl
            ebuf[c, A_FIXWORK] += wf
            ebuf[c, A_VISC] += wv
            ebuf[c, A_EXTWORK] += we
        status, info = _after_drift(P, WF, dbuf, S, dt, skin, frac2)
        if status != ST_DONE:
            return 0, status, info
    done = 0
    while done < nsteps or forces_only:
        step = step0 + done + 1
        time = S[S_TIME]
        t0 = ticks() if timing else 0
        for c in prange(nchunk):
            F = G[c]
            e = ebuf[c]
            u0 = ticks() if timing else 0
            _pair_forces(CH[c, CH_P0], CH[c, CH_P1], Q, F, pi, pj, pfs, pmr, S, e, dti)
            u1 = ticks() if timing else 0
            _bond_forces(CH[c, CH_B0], CH[c, CH_B1], Q, F, BH, BC, BX, BF, BI, TA[c], TB[c], e,
                         dti, step, time, U, uniform)
            u2 = ticks() if timing else 0
            _wall_forces(CH[c, CH_W0], CH[c, CH_W1], Q, F, wbuf[c], WF, cp, cw, cfs, corder, e,
                         dti)
            if timing:
                u3 = ticks()
                prof[c, PR_PAIRS] += u1 - u0
                prof[c, PR_BONDS] += u2 - u1
                prof[c, PR_WALLS] += u3 - u2
        t1 = ticks() if timing else 0
        more = (not forces_only) and done + 1 < nsteps
        for c in prange(nchunk):
            u0 = ticks() if timing else 0
            dmax = 0.0
            smax = 0.0
            wl = 0.0
            wf = 0.0
            wv = 0.0
            we = 0.0
            KAc = KA[c]
            KBc = KB[c]
            for i0 in range(CH[c, CH_A], CH[c, CH_B], BLK):
                m = min(BLK, CH[c, CH_B] - i0)
                a1, a2, a3, a4, sd, d2 = _kick_block(i0, m, c, P, fixed, Q, G, CH, E, ext, KAc,
                                                     KBc, hdt, dt, alpha, more, forces_only)
                wl += a1
                wf += a2
                wv += a3
                we += a4
                if not (sd <= smax):
                    smax = sd
                dmax = max(dmax, d2)
            dbuf[c, 0] = dmax
            dbuf[c, 1] = smax
            if not forces_only:
                ebuf[c, A_LOCAL] += wl
                ebuf[c, A_FIXWORK] += wf
                ebuf[c, A_VISC] += wv
                ebuf[c, A_EXTWORK] += we
            if timing:
                prof[c, PR_KICK] += ticks() - u0
        t2 = ticks() if timing else 0
        _wall_reduce(WF, wbuf, ebuf, dt, forces_only)
        if forces_only:
            return 0, ST_DONE, 0
        done += 1
        status = ST_DONE
        info = 0
        if more:
            status, info = _after_drift(P, WF, dbuf, S, dt, skin, frac2)
        if timing:
            t3 = ticks()
            prof[nchunk, PR_FORCE_REGION] += t1 - t0
            prof[nchunk, PR_KICK_REGION] += t2 - t1
            prof[nchunk, PR_SERIAL] += t3 - t2
            prof[nchunk, PR_STEPS] += 1
        if status != ST_DONE:
            return done, status, info
    return done, ST_DONE, 0


@njit
def strain_energy(P, pi, pj, pfs, pmr, BF, BI, WF, cp, cw, cfs, kn, ks, mur):
    """(contacts, bonds, walls) elastic energy ``F^2/(2k)`` summed (a softening
    bond's times ``1 - D``; a contact's rolling spring ``M^2/(2 k_r)`` when
    ``mur > 0``). [J]"""
    ec = 0.0
    for k in range(pi.size):
        i = pi[k]
        j = pj[k]
        rs = P[R, i] + P[R, j]
        d2 = (P[X, j] - P[X, i]) ** 2 + (P[Y, j] - P[Y, i]) ** 2
        if d2 < rs * rs:
            ov = rs - math.sqrt(d2)
            ec += 0.5 * kn * ov * ov + 0.5 * pfs[k] ** 2 / ks
            if mur > 0.0:
                rb = P[R, i] * P[R, j] / rs
                ec += 0.5 * pmr[k] ** 2 / (ks * rb * rb)
    eb = 0.0
    for b in range(BI.shape[1]):
        if BI[B_STEP, b] < 0:
            eu = 0.5 * (BF[B_FN, b] ** 2 / BF[B_KN, b] + BF[B_FS, b] ** 2 / BF[B_KS, b]
                        + BF[B_M, b] ** 2 / BF[B_KB, b])
            kf = BF[B_KAPPAF, b]
            k = BF[B_KAPPA, b]
            if kf > 0.0 and k > 1.0:
                # a damaged bond stores (1 - D) times its trial energy
                eu *= 1.0 - kf * (k - 1.0) / (k * (kf - 1.0))
            eb += eu
    ew = 0.0
    for k in range(cp.size):
        p = cp[k]
        w = cw[k]
        ax = WF[WAX, w]
        ay = WF[WAY, w]
        ex = WF[WBX, w] - ax
        ey = WF[WBY, w] - ay
        L2 = ex * ex + ey * ey
        s = 0.0
        if L2 > 0.0:
            s = min(1.0, max(0.0, ((P[X, p] - ax) * ex + (P[Y, p] - ay) * ey) / L2))
        d2 = (P[X, p] - ax - s * ex) ** 2 + (P[Y, p] - ay - s * ey) ** 2
        r = P[R, p]
        if d2 < r * r:
            ov = r - math.sqrt(d2)
            ew += 0.5 * WF[WKN, w] * ov * ov + 0.5 * cfs[k] ** 2 / WF[WKS, w]
    return ec, eb, ew


@njit
def stiffness_sums(P, pi, pj, BF, BI, WF, cp, cw, kn, ks, min_contacts, rolling):
    """Per-particle translational (N/m) and rotational (N m/rad) stiffness sums.

    ``rolling`` 1 adds each contact's rolling spring ``k_r = ks Rb^2`` at its bound
    ``ks R_i^2`` (0: no rolling resistance).

    Contacts counted per particle: the largest of its touching pairs, its intact
    bonds (a bonded pair's contact engages as soon as it is compressed) and
    `min_contacts`; plus the bonds' own stiffness and touching walls."""
    n = P.shape[1]
    nc = np.zeros(n)
    nbd = np.zeros(n)
    kt = np.zeros(n)
    kr = np.zeros(n)
    for k in range(pi.size):
        i = pi[k]
        j = pj[k]
        rs = P[R, i] + P[R, j]
        if (P[X, j] - P[X, i]) ** 2 + (P[Y, j] - P[Y, i]) ** 2 < rs * rs:
            nc[i] += 1.0
            nc[j] += 1.0
    for b in range(BI.shape[1]):
        if BI[B_STEP, b] < 0:
            i = BI[B_I, b]
            j = BI[B_J, b]
            nbd[i] += 1.0
            nbd[j] += 1.0
            kt[i] += BF[B_KN, b] + BF[B_KS, b]
            kt[j] += BF[B_KN, b] + BF[B_KS, b]
            kr[i] += BF[B_KS, b] * P[R, i] ** 2 + BF[B_KB, b]
            kr[j] += BF[B_KS, b] * P[R, j] ** 2 + BF[B_KB, b]
    for i in range(n):
        c = max(nc[i], nbd[i], min_contacts)
        kt[i] += c * (kn + ks)
        kr[i] += c * ks * P[R, i] ** 2 * (1.0 + rolling)
    for k in range(cp.size):
        p = cp[k]
        w = cw[k]
        kt[p] += WF[WKN, w] + WF[WKS, w]
        kr[p] += WF[WKS, w] * P[R, p] ** 2
    return kt, kr


@njit
def active_contacts(P, pi, pj, pfs, kn):
    """Indices into the pair list of touching pairs, their overlap and normal force."""
    m = 0
    for k in range(pi.size):
        i = pi[k]
        j = pj[k]
        rs = P[R, i] + P[R, j]
        if (P[X, j] - P[X, i]) ** 2 + (P[Y, j] - P[Y, i]) ** 2 < rs * rs:
            m += 1
    idx = np.empty(m, dtype=np.int64)
    ov = np.empty(m)
    q = 0
    for k in range(pi.size):
        i = pi[k]
        j = pj[k]
        rs = P[R, i] + P[R, j]
        d2 = (P[X, j] - P[X, i]) ** 2 + (P[Y, j] - P[Y, i]) ** 2
        if d2 < rs * rs:
            idx[q] = k
            ov[q] = rs - math.sqrt(d2)
            q += 1
    return idx, ov, kn * ov
