"""External (applied) particle loads: exact motion, damping, statics, energy, threads."""
import math

import numpy as np
import pytest

import dem
from dem.errors import DemError


def _disk(r=1e-3, **kw):
    return dem.State.from_arrays([0.0], [0.0], [r], **kw)


def test_constant_force_and_moment_on_a_free_disk_is_exact():
    st = _disk()
    sim = dem.Simulation(st, damping=dem.DampingParams(0.0), dt_s=1e-6, threads=1)
    assert not sim.has_external_loads and sim.energy().external_work_J == 0.0
    F, M = np.array([3.0, -4.0]), 2e-4
    sim.external_force_N[0] = F
    sim.external_moment_N_m[0] = M
    n = 1000
    sim.run(n)
    t = n * sim.dt_s
    m, inertia = st.mass_kg[0], st.inertia_kg_m2[0]
    # velocity Verlet integrates a constant force exactly
    assert st.x_m[0] == pytest.approx(F[0] * t * t / (2 * m), rel=1e-12)
    assert st.y_m[0] == pytest.approx(F[1] * t * t / (2 * m), rel=1e-12)
    assert st.vx_m_s[0] == pytest.approx(F[0] * t / m, rel=1e-12)
    assert st.omega_rad_s[0] == pytest.approx(M * t / inertia, rel=1e-12)
    assert st.theta_rad[0] == pytest.approx(M * t * t / (2 * inertia), rel=1e-9)
    e = sim.energy()
    w = F[0] * st.x_m[0] + F[1] * st.y_m[0] + M * st.theta_rad[0]
    assert e.external_work_J == pytest.approx(w, rel=1e-12)
    assert e.external_work_J == pytest.approx(e.kinetic_J, rel=1e-9)
    assert abs(e.residual_J) < 1e-9 * e.external_work_J
    assert e.as_dict()["external_work_J"] == e.external_work_J
    # the stored unbalanced force includes the applied load
    assert st.fx_N[0] == F[0] and st.moment_N_m[0] == M


def test_local_damping_acts_on_the_applied_load():
    # PFC convention: Fd = -alpha |F_unbalanced| sign(v), applied load included.
    # From rest (Fd = 0 while v = 0): v_n = F/m ((1 - alpha) n dt + alpha dt/2).
    st = _disk()
    alpha = 0.7
    sim = dem.Simulation(st, damping=dem.DampingParams(alpha), dt_s=1e-6, threads=1)
    F = 2.0
    sim.external_force_N[0] = (F, 0.0)
    n = 500
    sim.run(n)
    m = st.mass_kg[0]
    dt = sim.dt_s
    assert st.vx_m_s[0] == pytest.approx(F / m * ((1 - alpha) * n * dt + alpha * dt / 2),
                                         rel=1e-12)
    e = sim.energy()
    assert e.local_damping_J > 0
    # the damping force jumps from 0 to -alpha F after the first half kick: the
    # displacement-based work then differs from the kicks' work by O(dt / t)
    assert abs(e.residual_J) < 1e-5 * e.external_work_J


def test_a_loaded_disk_settles_on_a_wall_at_the_static_overlap():
    r = 1e-3
    st = dem.State.from_arrays([0.0], [r], [r])
    walls = dem.Walls()
    k = walls.add(-0.01, 0.0, 0.01, 0.0, name="floor")
    cp = dem.ContactParams()
    # a small step: local damping switches sign with the velocity, and the balance error
    # of those switches is O(dt^2) of the oscillation
    sim = dem.Simulation(st, cp, walls=walls, damping=dem.DampingParams(0.7), threads=1,
                         safety=0.05)
    P = 5e3
    sim.external_force_N[0] = (0.0, -P)
    sim.run(20000)
    kn = cp.kn_N_m(st.thickness_m)
    assert r - st.y_m[0] == pytest.approx(P / kn, rel=1e-6)
    assert sim.walls.force_N[k, 1] == pytest.approx(-P, rel=1e-6)
    assert abs(st.vy_m_s[0]) < 1e-9
    e = sim.energy()
    # the load's work went into the wall spring and the damping
    assert e.external_work_J == pytest.approx(P * P / kn, rel=1e-6)
    assert abs(e.residual_J) < 1e-3 * e.external_work_J


def _bonded_block(nx=10, ny=6, r=1e-3):
    st = dem.State.hex_lattice(nx, ny, r)
    dem.bond_touching(st, dem.BondParams(tensile_strength_Pa=1e9, cohesion_Pa=1e9))
    return st


def _varying_load_run(threads, steps=60, chunk=10, safety=0.8, change=True):
    st = _bonded_block()
    st.fixed[0] = dem.FIX_ALL                          # a load on a prescribed particle too
    st.vx_m_s[0] = 0.01
    sim = dem.Simulation(st, damping=dem.DampingParams(0.3), threads=threads, n_chunks=2,
                         safety=safety)
    rng = np.random.default_rng(5)
    f = rng.normal(0.0, 200.0, (st.n, 2))
    for _ in range(steps // chunk):
        if change:
            f = rng.normal(0.0, 200.0, (st.n, 2))
        sim.external_force_N = f
        sim.external_moment_N_m[:] = rng.normal(0.0, 0.05, st.n) if change else 0.01
        sim.run(chunk)
    return st, sim


def _residual_fraction(sim):
    e = sim.energy()
    assert e.external_work_J != 0.0 and e.prescribed_work_J != 0.0
    return abs(e.residual_J) / (abs(e.external_work_J) + abs(e.prescribed_work_J))


def test_energy_balance_closes_with_loads():
    # constant loads (on a bonded block, one particle prescribed): closes like the walls
    assert _residual_fraction(_varying_load_run(1, 400, 20, change=False)[1]) < 2e-4
    # loads that jump every 20 steps (random, 200 N on 8 g disks): the jumps leave an
    # integration error that is second order in dt, as the rest of the balance
    r1 = _residual_fraction(_varying_load_run(1, 400, 20, safety=0.8)[1])
    r2 = _residual_fraction(_varying_load_run(1, 800, 40, safety=0.4)[1])
    assert r1 < 0.02
    assert 3.0 < r1 / r2 < 5.0


def test_one_thread_equals_two_threads_with_loads():
    if dem.jit.JIT_DISABLED:
        pytest.skip("NUMBA_DISABLE_JIT: the threaded kernels are not compiled")
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip(f"needs >= 2 Numba threads (NUMBA_NUM_THREADS="
                    f"{numba.config.NUMBA_NUM_THREADS})")
    a, sa = _varying_load_run(1)
    b, sb = _varying_load_run(2)
    np.testing.assert_array_equal(a.P, b.P)
    assert sa.energy() == sb.energy()


def test_zero_loads_leave_the_trajectory_unchanged():
    a = _bonded_block()
    b = _bonded_block()
    for st in (a, b):
        st.vx_m_s[:] = np.random.default_rng(1).normal(0, 1e-2, st.n)
    sa = dem.Simulation(a, threads=1)
    sb = dem.Simulation(b, threads=1)
    sb.external_force_N[:] = 0.0
    sa.run(200)
    sb.run(200)
    np.testing.assert_array_equal(a.P, b.P)
    assert sb.energy().external_work_J == 0.0


def test_external_load_errors():
    st = _bonded_block(3, 2)
    sim = dem.Simulation(st, threads=1)
    with pytest.raises(DemError, match=r"external_force_N: shape \(3,\), need \(5, 2\)"):
        sim.external_force_N = np.zeros(3)
    with pytest.raises(DemError, match=r"external_force_N: value at index \(1, 0\) is not finite"):
        sim.external_force_N = [[0, 0], [math.inf, 0], [0, 0], [0, 0], [0, 0]]
    with pytest.raises(DemError, match=r"external_moment_N_m: shape \(2,\), need \(5,\)"):
        sim.external_moment_N_m = [1.0, 2.0]
    sim.external_force_N[3, 1] = math.nan             # written into the view: caught at run
    with pytest.raises(DemError, match=r"external_force_N\[:, 1\] of particle 3 is not finite"):
        sim.run(1)
    sim.clear_external_loads()
    sim.run(1)
