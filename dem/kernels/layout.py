"""Row indices of the packed wall array and the energy accumulators.

Particle and bond rows are defined in `dem.state` and re-exported here so the
kernels import every layout constant from one place.
"""
from ..state import (X, Y, VX, VY, TH, W, R, M, IM, I, II, FX, FY, MZ, FDX, FDY, FDZ,  # noqa: F401
                     XREF, YREF, FVX, FVY, FVZ, NPF, B_KN, B_KS, B_KB, B_RAD, B_AREA, B_INERT, B_SIGC,
                     B_COH, B_TANPHI, B_GN, B_GS, B_GR, B_FN, B_FS, B_M, B_TBREAK, B_XBREAK,
                     B_YBREAK, B_EBREAK, B_KAPPAF, B_KAPPA, B_ESOFT, NBF, B_I, B_J, B_STEP,
                     B_MODE, B_CRIT, NBI,
                     FIX_X, FIX_Y, FIX_ROT)

# wall rows of Walls.F: segment ends, velocity, contact law, force on the wall,
# boundary work, force on the particles at the previous step, motion since rebuild
(WAX, WAY, WBX, WBY, WVX, WVY, WKN, WKS, WMU, WZN, WZS, WFX, WFY, WWORK, WFPX, WFPY,
 WDX, WDY, WFVX, WFVY) = range(20)
NWF = 20


# energy accumulators (J) and counters
# A_VISC: minus the work of all dashpot forces on the particles; A_VISCW: work of
# the wall dashpots' force through the walls' own motion (dissipation = A_VISC + A_VISCW);
# A_EXTWORK: work of the external (applied) particle loads, trapezoidal on each step's motion;
# A_SOFT: dissipation of softening bonds before they break
(A_WALLWORK, A_FIXWORK, A_LOCAL, A_VISC, A_VISCB, A_VISCW, A_FRIC, A_FRICW, A_BREAK,
 A_NBREAK, A_EXTWORK, A_SOFT) = range(12)
NACC = 12

# scalar parameters of a run (float array S); S_MUR: rolling friction coefficient
S_KN, S_KS, S_MU, S_ZN, S_ZS, S_ALPHA, S_DT, S_TIME, S_SKIN, S_STEPFRAC, S_MUR = range(11)
NS = 11

# status codes of advance()
ST_DONE, ST_REBUILD, ST_UNSTABLE = 0, 1, 2

# ---- kernel-private packed layouts (issue 26): one cache line per particle and per
# bond for the gathers and scatters of the force loops; built by `step.prepare` at the
# start of every `advance` call from the public arrays, which stay the master copy
# gather block Q (n, NQ): position, velocity, radius, mass of each particle
QX, QY, QVX, QVY, QW, QR, QM = range(7)
NQ = 8
# force buffers G (nchunk, n, NG): contact + bond + wall force and moment, and the
# dashpot part of each kept apart for the energy balance
GFX, GFY, GMZ, GVX, GVY, GVZ = range(6)
NG = 8
# packed bond blocks, rows of the intact bonds in packing order (structure of arrays, so
# the vectorised stage of `step._bond_forces` reads each row contiguously):
# BH (NH, nb): stiffness, state, geometry, the three strength terms of the bond's
# criterion, dashpots and H_FLAG (0: Potyondy-Cundall, 1: BPM additive, + 2 when the bond
# softens). Potyondy-Cundall: C1 = sigma_c A I, C2 = c A I, C3 = tan phi; BPM additive:
# C1 = sigma_c c A I, C2 = c, C3 = sigma_c (16 rows: 128 bytes a bond and step)
(H_KN, H_KS, H_KB, H_FN, H_FS, H_M, H_INERT, H_RAD, H_AREA, H_C1, H_C2, H_C3, H_GN, H_GS,
 H_GR, H_FLAG) = range(16)
NH = 16
# BC (NC, nb): the softening ratio and state, read by the scalar path only
C_KF, C_KAPPA, C_ESOFT = range(3)
NC = 3
# BX (NX, nb): particles (X_I = -1 once broken), public bond index
X_I, X_J, X_B = range(3)
NX = 3
# flat stage buffers of the vectorised bond loop, row r of bond t at r * BLK + t:
# TA (NTA * BLK): the gathered particle data; TB (NT * BLK): the trial state and the
# force components to scatter
T_DX, T_DY, T_RI, T_RJ, T_WI, T_WJ, T_DVX, T_DVY = range(8)
NTA = 8
(T_FX, T_FY, T_MZI, T_MZJ, T_GX, T_GY, T_GZI, T_GZJ, T_FN, T_FS, T_M, T_SLOW) = range(12)
NT = 12
# flat stage buffers of the vectorised kick (`step._kick_block`): KA (NKA * BLK) the
# summed forces, dashpot forces and external loads; KB (NKB * BLK) the new velocities,
# positions, local damping forces, work terms, step length and displacement
K_FX, K_FY, K_MZ, K_GX, K_GY, K_GZ, K_E0, K_E1, K_E2 = range(9)
NKA = 9
(K_VX, K_VY, K_W, K_X, K_Y, K_TH, K_FDX, K_FDY, K_FDZ, K_WL, K_WF, K_WV, K_WE, K_SD,
 K_D2) = range(15)
NKB = 15
#: bonds (particles) per block of the vectorised bond loop (kick)
BLK = 64
# work chunks CH (nchunk, NCH): particle range [CH_A, CH_B), pairs [CH_P0, CH_P1),
# packed bonds [CH_B0, CH_B1), wall candidates (in particle order) [CH_W0, CH_W1),
# highest particle index the chunk's forces touch (CH_HI)
CH_A, CH_B, CH_P0, CH_P1, CH_B0, CH_B1, CH_W0, CH_W1, CH_HI = range(9)
NCH = 9
# profile rows (kernel ticks per phase, `advance(..., prof)`): per chunk, and the
# master thread's region times in the last row
(PR_PAIRS, PR_BONDS, PR_WALLS, PR_KICK, PR_FORCE_REGION, PR_KICK_REGION, PR_SERIAL,
 PR_STEPS) = range(8)
NPR = 8

__all__ = [n for n in dir() if n.isupper()]  # every layout constant, used by the kernels
