"""The cutting benchmark of issue 9: a bonded 2D rectangle cut by a rigid flat
cutter, the same assembly, physics and steps as the LAMMPS peer
(``shared/bench/lammps/bench.in``).

This module works on arrays (the CLI `dem.cli` reads the peer's ``.xyr`` and
``.bonds`` tables and runs LAMMPS). Peer model, reproduced here:

* particles: disks, t = 1 m, rho = 2650 kg/m^3;
* contacts: ``kn = E t = 4e10 N/m``, ``ks = kn/2.5``, mu = 0.5, viscous damping
  from restitution 0.5 (``zeta_n = -ln e / sqrt(pi^2 + ln^2 e)``), tangential
  dashpot coefficient equal to the normal one (LAMMPS ``damping 1.0``);
* bonds: one type, ``kr = E 2R t / L = 3.6e10 N/m``, ``ks = kr/2.5``,
  ``kb = E (2R)^3 t / (12 L) = 2430 N m/rad`` (R = 0.45 mm, L = 1 mm),
  additive failure ``Fr/Frc + |Fs|/Fsc + |M|/Mc >= 1`` with
  ``Frc = 20 MPa 2R t``, ``Fsc = 40 MPa 2R t``, ``Mc = 20 MPa (2R)^2 t / 6``;
  dashpots ``gn = 1e3 N s/m``, ``gs = 4e2 N s/m``, ``gr = 2.5e-4 N m s``;
  the contact acts in parallel (LAMMPS ``overlay/pair yes``);
* walls (same contact law): bottom y = 0, right x = W, left x = 0 below
  ``H - DOC - 0.5 mm``; W and H are the largest centre coordinates + 0.7 mm;
* cutter: a rigid block, rake face at x = 0 and bottom at y = H - DOC at t = 0,
  moving +x at 5 m/s (two segments here);
* dt = 2e-8 s; 20,000 steps for 5k particles, 5,000 for 20k.

Differences that remain: LAMMPS evaluates the bond with 3D quaternion
kinematics (total, not incremental) and applies each wall only to the particles
that started within 2 mm of it; here every wall acts on every particle and the
cutter corner is the shared end of two segments.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .bonds import add_bonds
from .engine import Simulation
from .errors import DemError
from .jit import get_threads, njit, pnjit, prange, set_threads
from .kernels.layout import (NPR, PR_BONDS, PR_FORCE_REGION, PR_KICK, PR_KICK_REGION,
                             PR_PAIRS, PR_SERIAL, PR_STEPS, PR_WALLS)
from .kernels.ticks import profiling_supported, ticks
from .params import BondParams, ContactParams, DampingParams, restitution_to_damping_ratio
from .state import State
from .walls import Walls
from .kernels.layout import B_KAPPAF as _B_KAPPAF, S_MUR as _S_MUR

__all__ = ["BenchCase", "peer_case", "time_engine", "parse_lammps_log", "PEER_STEPS",
           "step_bytes", "triad_bandwidth", "PROFILE_PHASES"]

#: phases of the step profile (`time_engine(profile=True)`), in print order
PROFILE_PHASES = ("pairs", "bonds", "walls", "kick", "wait", "serial", "rebuild", "other")

#: step counts of the peer definition, by particle count
PEER_STEPS = {5000: 20000, 20000: 5000}

E_PA = 40e9
BOND_R_M, BOND_L_M = 0.45e-3, 1.0e-3


@dataclass
class BenchCase:
    """Inputs of one benchmark run (rebuilt fresh for each timing)."""

    state: State
    walls: Walls
    contact: ContactParams
    damping: DampingParams
    dt_s: float
    width_m: float
    height_m: float


def peer_contact() -> ContactParams:
    """The peer's contact law (restitution 0.5, tangential dashpot = normal one)."""
    zn = restitution_to_damping_ratio(0.5)
    return ContactParams(modulus_Pa=E_PA, stiffness_ratio=2.5, friction=0.5,
                         normal_damping_ratio=zn, shear_damping_ratio=zn * math.sqrt(2.5))


def peer_bonds() -> BondParams:
    """The peer's single bond type."""
    return BondParams(modulus_Pa=E_PA, stiffness_ratio=2.5, tensile_strength_Pa=20e6,
                      cohesion_Pa=40e6, radius_m=BOND_R_M, length_m=BOND_L_M,
                      failure="bpm_additive", normal_viscosity_N_s_m=1e3,
                      shear_viscosity_N_s_m=4e2, bending_viscosity_N_m_s=2.5e-4)


def peer_case(x_m, y_m, r_m, pairs, doc_m=3e-3, speed_m_s=5.0, dt_s=2e-8,
              sort=True) -> BenchCase:
    """Build the benchmark assembly from the peer's particle and bond tables.

    Parameters
    ----------
    x_m, y_m, r_m : array_like
        Particle centres and radii (``bonded_*.xyr``). [m]
    pairs : array_like of int, shape (M, 2)
        0-based bonded pairs (``bonded_*.bonds``). [-]
    doc_m : float
        Depth of cut. [m]
    speed_m_s : float
        Cutter speed (+x). [m/s]
    dt_s : float
        Time step. [s]
    sort : bool
        Renumber the particles in cell order for memory locality. [-]
    """
    st = State.from_arrays(x_m, y_m, r_m, thickness_m=1.0, density_kg_m3=2650.0)
    add_bonds(st, np.asarray(pairs, dtype=np.int64), peer_bonds())
    if sort:
        st = st.permuted(st.cell_order())
    W = float(st.x_m.max()) + 0.7e-3
    H = float(st.y_m.max()) + 0.7e-3
    yc = H - doc_m
    big = 0.05 * max(W, H)
    walls = Walls()
    walls.add(-big, 0.0, W + big, 0.0, name="bottom")
    walls.add(W, -big, W, H + big, name="right")
    walls.add(0.0, -2e-3, 0.0, yc - 0.5e-3, name="left")
    walls.add(0.0, yc, 0.0, H + 8e-3, velocity_m_s=(speed_m_s, 0.0), name="rake")
    walls.add(-9e-3, yc, 0.0, yc, velocity_m_s=(speed_m_s, 0.0), name="cutter_bottom")
    cp = peer_contact()
    return BenchCase(st, walls, cp, DampingParams(0.0), float(dt_s), W, H)


@njit
def _read_ticks():
    return ticks()


def time_engine(make_case, n_steps: int, threads: int, warmup_steps: int = 20,
                profile: bool = False) -> dict:
    """Time `n_steps` steps of a fresh case on `threads` Numba threads.

    Parameters
    ----------
    make_case : callable
        Returns a new `BenchCase` (the run modifies it).
    n_steps : int
        Timed steps. [-]
    threads : int
        Numba threads. [-]
    warmup_steps : int
        Untimed steps on a separate case first (compilation, caches). [-]
    profile : bool
        Also split the run's time by phase (`PROFILE_PHASES`) with the CPU's cycle
        counter, read a few times per step inside the kernels (x86-64 only). [-]

    Returns
    -------
    dict
        ``n_particles, n_bonds, bonds_per_particle, steps, threads, seconds,
        particle_steps_per_s, bonds_broken, rebuilds, energy_residual_fraction,
        bytes_per_particle_step`` (`step_bytes`) and, with `profile`, ``profile``:
        seconds per phase, a dict. Phases: ``pairs``, ``bonds``, ``walls``, ``kick``
        (the busy time of the work chunks, averaged over them), ``wait`` (time the
        chunks of a parallel region wait for the slowest), ``serial`` (walls, clock,
        stability and skin checks between the regions), ``rebuild`` (neighbour and
        wall lists), ``other`` (the rest: packing the kernel blocks, the energy
        checks, Python).
    """
    if threads < 1:
        raise DemError(f"time_engine: threads={threads} must be >= 1")
    if profile and not profiling_supported():
        raise DemError("time_engine: the step profile reads the x86-64 cycle counter; "
                       "this CPU is not x86-64")
    old = get_threads()
    set_threads(threads)
    try:
        # one work chunk per thread: the chunks' force buffers are then summed only
        # where two chunks' particles meet
        if warmup_steps:
            c = make_case()
            Simulation(c.state, c.contact, c.walls, c.damping, dt_s=c.dt_s, threads=threads,
                       n_chunks=threads).run(warmup_steps)
        c = make_case()
        sim = Simulation(c.state, c.contact, c.walls, c.damping, dt_s=c.dt_s, threads=threads,
                         n_chunks=threads)
        rebuild_s = [0.0]
        if profile:
            sim._prof = np.zeros((threads + 1, NPR), dtype=np.int64)
            inner = sim._rebuild

            def timed_rebuild():
                t = time.perf_counter()
                inner()
                rebuild_s[0] += time.perf_counter() - t
            sim._rebuild = timed_rebuild
        k0 = _read_ticks() if profile else 0
        t0 = time.perf_counter()
        sim.run(int(n_steps))
        sec = time.perf_counter() - t0
        k1 = _read_ticks() if profile else 0
    finally:
        set_threads(old)
    e = sim.energy()
    n = c.state.n
    nb = len(c.state.bonds)
    out = {"n_particles": n, "n_bonds": nb, "bonds_per_particle": 2.0 * nb / n,
           "steps": int(n_steps), "threads": int(threads), "seconds": sec,
           "particle_steps_per_s": n * n_steps / sec, "bonds_broken": sim.n_bonds_broken,
           "rebuilds": sim.n_rebuilds,
           "energy_residual_fraction": e.residual_J / max(e.boundary_work_J, 1e-300),
           "bytes_per_particle_step": step_bytes(sim)["per_particle_step"]}
    if profile:
        out["profile"] = _profile_seconds(sim._prof, (k1 - k0) / sec, sec, rebuild_s[0])
    return out


def _profile_seconds(prof, rate_hz, total_s, rebuild_s):
    """Seconds per phase from the kernels' tick counters (rows: chunks, then the master)."""
    nch = prof.shape[0] - 1
    busy = prof[:nch].astype(np.float64) / rate_hz
    master = prof[nch].astype(np.float64) / rate_hz
    out = {"pairs": float(busy[:, PR_PAIRS].mean()), "bonds": float(busy[:, PR_BONDS].mean()),
           "walls": float(busy[:, PR_WALLS].mean()), "kick": float(busy[:, PR_KICK].mean())}
    force_busy = busy[:, PR_PAIRS] + busy[:, PR_BONDS] + busy[:, PR_WALLS]
    out["wait"] = float(max(master[PR_FORCE_REGION] - force_busy.mean(), 0.0)
                        + max(master[PR_KICK_REGION] - busy[:, PR_KICK].mean(), 0.0))
    out["serial"] = float(master[PR_SERIAL])
    out["rebuild"] = float(rebuild_s)
    out["other"] = float(max(total_s - sum(out.values()), 0.0))
    out["steps_counted"] = int(prof[nch, PR_STEPS])
    out["tick_rate_hz"] = float(rate_hz)
    return out


def step_bytes(sim) -> dict:
    """Bytes one time step reads and writes in the arrays it touches, each counted
    once per step (the traffic if nothing stayed in cache between steps).

    Counted: the particle rows of ``State.P`` the step reads (21 of 22) and writes
    (6: velocities, positions, rotation; the 9 force rows are stored on a call's
    last step only), the fixed flags, the gather block and force buffers, the packed
    bond rows (16 read, or the 3 state rows when every bond has the same constants;
    3 written; the 3 softening rows when a bond softens), the bond
    particle indices, the pair list (indices read, shear force read and written, the
    rolling moment too when rolling resistance is on), the wall candidates and the
    external loads if set. The per-block stage buffers (a few kB, in L1) are not
    counted.

    Returns
    -------
    dict
        ``read``, ``written``, ``total`` per step and ``per_particle_step``. [B]
    """
    n = sim.state.n
    b = sim.state.bonds
    nb = b.n_intact
    npair = int(sim._pi.size)
    ncand = int(sim._cp.size)
    soft = bool(len(b) and np.any(b.F[_B_KAPPAF] > 0))
    rolling = sim._S[_S_MUR] > 0.0
    d = 8
    read = (21 * d + 1 + 7 * d + sim._nchunk * 6 * d) * n      # P rows, fixed, Q, G
    written = (6 * d + 5 * d + sim._nchunk * 6 * d) * n        # P rows, Q, G (zeroed)
    # bond rows (only the 3 state rows with one bond type, `step._bond_lanes`), indices
    read += ((3 if sim._bonds_uniform else 16) * d + 2 * d) * nb + (3 * d if soft else 0) * nb
    written += 3 * d * nb + (2 * d if soft else 0) * nb
    read += (2 * d + d + (d if rolling else 0)) * npair          # pi, pj, shear (rolling)
    written += (d + (d if rolling else 0)) * npair
    read += 4 * d * ncand                                        # cp, cw, cfs, order
    written += d * ncand
    if sim.has_external_loads:
        read += 3 * d * n
    return {"read": read, "written": written, "total": read + written,
            "per_particle_step": (read + written) / n}


@pnjit
def _triad(a, b, c, s, nchunk):
    n = a.size
    for k in prange(nchunk):
        for i in range((k * n) // nchunk, ((k + 1) * n) // nchunk):
            a[i] = b[i] + s * c[i]


def triad_bandwidth(threads: int, n_elements: int = 1 << 23, repeats: int = 5) -> float:
    """Memory bandwidth by a STREAM-like triad ``a = b + s c`` on `threads` threads.

    Three float64 arrays of `n_elements` each (64 MiB each by default, together six
    times a 32 MiB L3, so the triad runs from memory); the best of `repeats`
    timings; STREAM's count of 24 bytes per element (two reads, one write; the
    write-allocate read is not counted). [B/s]
    """
    if threads < 1 or n_elements < 1 or repeats < 1:
        raise DemError("triad_bandwidth: threads, n_elements and repeats must be >= 1")
    old = get_threads()
    set_threads(threads)
    try:
        a = np.zeros(n_elements)
        b = np.ones(n_elements)
        c = np.full(n_elements, 2.0)
        _triad(a, b, c, 3.0, threads)
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            _triad(a, b, c, 3.0, threads)
            best = min(best, time.perf_counter() - t0)
    finally:
        set_threads(old)
    if not np.all(a[:: max(1, n_elements // 97)] == 7.0):
        raise DemError("triad_bandwidth: the triad computed a wrong result")
    return 24.0 * n_elements / best


def parse_lammps_log(text: str) -> dict:
    """Loop time, steps, atoms and the final bond count from LAMMPS screen output.

    Returns
    -------
    dict
        ``loop_time_s, procs, steps, atoms, bonds_initial, bonds_final``.
    """
    import re
    m = re.search(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                  text)
    if not m:
        raise DemError("LAMMPS output has no 'Loop time of ...' line (the run failed?)")
    rows = re.findall(r"^\s+\d+\s+\d+\s+[\d.eE+-]+\s+(\d+)\s+[\d.eE+-]+\s+[\d.eE+-]+\s*$",
                      text, re.M)
    return {"loop_time_s": float(m.group(1)), "procs": int(m.group(2)),
            "steps": int(m.group(3)), "atoms": int(m.group(4)),
            "bonds_initial": int(rows[0]) if rows else None,
            "bonds_final": int(rows[-1]) if rows else None}
