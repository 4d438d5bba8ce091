"""Time integration: local damping, stability limit, energy drift."""
import math

import numpy as np
import pytest

import dem

R = 0.5e-3


def _oscillator(alpha, safety=0.02):
    """Disk 1 on a bond spring to a fixed disk 0 (a 1% gap keeps the contact out)."""
    st = dem.State.from_arrays([0.0, 2 * R * 1.01], [0.0, 0.0], [R, R])
    dem.add_bonds(st, [[0, 1]], dem.BondParams(tensile_strength_Pa=1e12, cohesion_Pa=1e12))
    st.fixed[0] = dem.FIX_ALL
    st.fixed[1] = dem.FIX_Y | dem.FIX_ROT
    st.vx_m_s[1] = 0.01
    return st, dem.Simulation(st, damping=dem.DampingParams(alpha), safety=safety)


@pytest.mark.parametrize("alpha", [0.1, 0.5, 0.7])
def test_local_damping_energy_ratio_per_half_cycle(alpha):
    st, sim = _oscillator(alpha)
    k = st.bonds.kn_N_m[0]
    energies, last_v = [], st.vx_m_s[1]

    def turning(s):
        nonlocal last_v
        v = st.vx_m_s[1]
        if v * last_v < 0:      # velocity reversal: all energy is in the spring
            energies.append(st.bonds.normal_force_N[0] ** 2 / (2 * k) + 0.5 * st.mass_kg[1] * v * v)
        last_v = v
    period = 2 * math.pi * math.sqrt(st.mass_kg[1] / k)
    sim.run(int(3.2 * period / sim.dt_s), callback=turning, every=1)
    ratios = np.array(energies[1:]) / np.array(energies[:-1])
    assert len(ratios) >= 4
    np.testing.assert_allclose(ratios, (1 - alpha) / (1 + alpha), rtol=2e-2)
    bal = sim.energy()
    assert bal.local_damping_J > 0
    assert abs(bal.residual_J) < 1e-3 * bal.initial_J


def _lattice(gap=0.0, seed=1, v=0.05, nx=6, ny=6, friction=0.0, safety=0.8, **kw):
    st = dem.State.hex_lattice(nx, ny, R, gap_ratio=gap)
    dem.bond_touching(st, dem.BondParams(), gap_ratio=2 * gap + 1e-3)
    rng = np.random.default_rng(seed)
    st.vx_m_s = rng.normal(0, v, st.n)
    st.vy_m_s = rng.normal(0, v, st.n)
    st.omega_rad_s = rng.normal(0, v / R, st.n)
    return st, dem.Simulation(st, contact=dem.ContactParams(friction=friction), safety=safety,
                              **kw)


def test_stable_at_08_of_critical():
    st, sim = _lattice(friction=0.5)
    sim.run(20000)
    bal = sim.energy()
    assert np.all(np.isfinite(st.x_m)) and sim.n_bonds_broken == 0
    assert abs(bal.residual_J) < 0.02 * bal.initial_J
    assert bal.kinetic_J < bal.initial_J


@pytest.mark.parametrize("factor", [3.0, 4.0])
def test_blow_up_above_critical_is_detected(factor):
    st, sim = _lattice(friction=0.5, safety=0.8 * factor)
    with pytest.raises(dem.DemError, match="numerically unstable by step .* reduce dt_s"):
        sim.run(20000)


def test_per_step_jump_is_detected():
    st = dem.State.from_arrays([0.0], [0.0], [R], vx_m_s=[1e6])
    walls = dem.Walls()
    walls.add(-1.0, -R, 1.0, -R)
    sim = dem.Simulation(st, walls=walls)
    with pytest.raises(dem.DemError, match=r"particle 0 moved .* of its radius in one step"):
        sim.run(10)


def _drift(st, sim, steps):
    res = []
    sim.run(steps, callback=lambda s: res.append(s.energy().residual_J), every=steps // 100)
    res = np.array(res) / sim.energy().initial_J
    return abs(res[-10:].mean() - res[:10].mean()), abs(res).max()


def test_undamped_energy_drift_bond_network():
    """A bond network (1 % gaps, no contacts) at 0.8 of the critical step."""
    st, sim = _lattice(gap=0.01, nx=5, ny=5)
    drift, worst = _drift(st, sim, 100_000)
    assert drift < 1e-3
    assert worst < 0.05           # Verlet's bounded energy oscillation at this step


def test_undamped_energy_drift_with_contacts():
    """Touching bonded lattice: contacts open and close (a kink in the force);
    Verlet's error there grows like dt^2.5, so this runs at 0.1 of critical."""
    st, sim = _lattice(nx=5, ny=5, safety=0.1)
    drift, worst = _drift(st, sim, 100_000)
    assert drift < 1e-3 and worst < 2e-3


def test_critical_timestep_two_disks():
    st = dem.State.from_arrays([0.0, 2 * R], [0.0, 0.0], [R, R])
    dem.add_bonds(st, [[0, 1]])
    dt = dem.critical_timestep(st)
    b = st.bonds
    cp = dem.ContactParams()
    kt = b.kn_N_m[0] + b.ks_N_m[0] + cp.kn_N_m(1.0) + cp.ks_N_m(1.0)
    kr = b.ks_N_m[0] * R ** 2 + b.kb_N_m_rad[0] + cp.ks_N_m(1.0) * R ** 2
    assert dt == pytest.approx(min(math.sqrt(st.mass_kg[0] / kt),
                                   math.sqrt(st.inertia_kg_m2[0] / kr)), rel=1e-12)
    sim = dem.Simulation(st, safety=0.5)
    assert sim.dt_s == pytest.approx(0.5 * dt, rel=1e-12)
