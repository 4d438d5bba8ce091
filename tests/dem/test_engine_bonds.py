"""A parallel-bonded pair driven to failure at prescribed velocities.

Exact answers (Potyondy & Cundall 2004, 2D, thickness t): kbn = Eb/L,
A = 2 Rb t, I = (2 Rb)^3 t/12. Tension: Fn = kbn A u, fails at u* = sigma_c/kbn.
Bending (relative rotation theta): sigma = kbn Rb theta, theta* = sigma_c/(kbn Rb).
Shear: tau = kbs u_s, u_s* = c/kbs. Shear under compression u_n with friction
angle phi: kbs u_s = c + kbn u_n tan(phi).
"""
import math

import numpy as np
import pytest

import dem

R = 0.5e-3
L = 2 * R
BP = dem.BondParams(modulus_Pa=40e9, stiffness_ratio=2.5, tensile_strength_Pa=44e6,
                    cohesion_Pa=44e6)
KBN = BP.modulus_Pa / L
KBS = KBN / BP.stiffness_ratio
A = 2 * R * 1.0
INERT = (2 * R) ** 3 / 12


def _drive(vx=0.0, vy=0.0, w0=0.0, w1=0.0, params=BP, max_time=1e-3, gap=0.0):
    st = dem.State.from_arrays([0.0, L + gap], [0.0, 0.0], [R, R])
    dem.add_bonds(st, [[0, 1]], params)
    st.fixed[:] = dem.FIX_ALL
    st.vx_m_s[1], st.vy_m_s[1] = vx, vy
    st.omega_rad_s[0], st.omega_rad_s[1] = w0, w1
    sim = dem.Simulation(st, safety=0.5)
    history = []

    def watch(s):
        history.append((s.time_s, st.bonds.normal_force_N[0], st.bonds.shear_force_N[0],
                        st.bonds.moment_N_m[0]))
        return not st.bonds.intact[0]

    sim.run(int(max_time / sim.dt_s), callback=watch, every=1)
    return st, sim, np.array(history)


def _check_break(sim, t_exact, mode, rel_dt=1.5, rtol=0.0):
    br = sim.bond_breaks()
    assert len(br) == 1
    assert br["mode"][0] == mode
    # failure at the first step whose stress reaches the strength (rtol: the
    # analytic answer neglects the turn of the bond axis, second order)
    t = br["time_s"][0]
    assert t_exact * (1 - rtol) - 1e-12 <= t <= t_exact * (1 + rtol) + rel_dt * sim.dt_s
    return br


def test_tension_failure_load_and_displacement():
    v = 0.01
    st, sim, h = _drive(vx=v)
    u_star = BP.tensile_strength_Pa / KBN
    br = _check_break(sim, u_star / v, "tension")
    # the last intact step carried the analytic force for its displacement
    t_last, fn_last = h[-2, 0], h[-2, 1]
    assert fn_last == pytest.approx(KBN * A * v * t_last, rel=1e-9)
    assert fn_last <= BP.tensile_strength_Pa * A <= fn_last + KBN * A * v * sim.dt_s * 1.01
    # released energy = F^2/(2 k) at failure, located at the bond centre
    f_break = KBN * A * v * br["time_s"][0]
    assert br["energy_J"][0] == pytest.approx(f_break ** 2 / (2 * KBN * A), rel=1e-6)
    assert br["x_m"][0] == pytest.approx(st.x_m[1] / 2, rel=1e-9)
    assert br["y_m"][0] == pytest.approx(0.0, abs=1e-15)
    assert sim.energy().bonds_broken_J == pytest.approx(br["energy_J"][0], rel=1e-12)


def test_bending_failure():
    w = 5.0    # rotate the disks in opposite senses: relative rotation 2 w t, no shear
    st, sim, h = _drive(w0=-w, w1=w)
    theta_star = BP.tensile_strength_Pa / (KBN * R)
    _check_break(sim, theta_star / (2 * w), "tension")
    t_last, fs_last, m_last = h[-2, 0], h[-2, 2], h[-2, 3]
    assert m_last == pytest.approx(-KBN * INERT * 2 * w * t_last, rel=1e-9)
    assert abs(fs_last) < 1e-9 * abs(m_last) / R
    assert abs(m_last) * R / INERT <= BP.tensile_strength_Pa


def test_shear_failure():
    v = 0.01
    st, sim, h = _drive(vy=v)
    us_star = BP.cohesion_Pa / KBS
    _check_break(sim, us_star / v, "shear")
    t_last, fn_last, fs_last = h[-2, 0], h[-2, 1], h[-2, 2]
    assert fs_last == pytest.approx(-KBS * A * v * t_last, rel=1e-5)
    assert abs(fn_last) / A < 1e-2 * BP.tensile_strength_Pa   # second-order stretch only


def test_tension_plus_bending():
    v, w = 0.01, 4.0
    st, sim, h = _drive(vx=v, w0=-w, w1=w)
    # sigma = kbn (v + 2 w Rb) t
    t_star = BP.tensile_strength_Pa / (KBN * (v + 2 * w * R))
    _check_break(sim, t_star, "tension")


def test_shear_under_compression_with_friction_angle():
    bp = dem.BondParams(modulus_Pa=40e9, stiffness_ratio=2.5, tensile_strength_Pa=44e6,
                        cohesion_Pa=20e6, friction_angle_deg=30.0)
    vn, vs = 0.004, 0.01          # approach and slide
    st, sim, h = _drive(vx=-vn, vy=vs, params=bp)
    tan = math.tan(math.radians(30.0))
    t_star = bp.cohesion_Pa / (KBS * vs - KBN * vn * tan)
    _check_break(sim, t_star, "shear", rtol=1e-2)
    # compression made the bond stronger than its cohesion
    assert t_star > bp.cohesion_Pa / (KBS * vs)
    # the linear contact acted in parallel (the disks overlap)
    assert st.fx_N[0] < -0.5 * KBN * A * vn * t_star


def test_additive_failure_rule():
    bp = dem.BondParams(modulus_Pa=40e9, stiffness_ratio=2.5, tensile_strength_Pa=20e6,
                        cohesion_Pa=40e6, failure="bpm_additive")
    v, vs = 0.01, 0.01
    st, sim, h = _drive(vx=v, vy=vs, params=bp)
    # KBN A v t/(sc A) + KBS A vs t/(c A) = 1
    t_star = 1.0 / (KBN * v / bp.tensile_strength_Pa + KBS * vs / bp.cohesion_Pa)
    _check_break(sim, t_star, "tension", rtol=1e-3)


def test_broken_bond_becomes_frictional_contact():
    v = 0.01
    st, sim, h = _drive(vx=v)
    assert st.bonds.n_intact == 0
    # pull further: nothing holds the disks together any more
    sim.run(50)
    assert st.fx_N[0] == 0.0 and st.fx_N[1] == 0.0
    # push them into each other: the ordinary contact acts
    st.vx_m_s[1] = -1.0
    sim.run(int(5e-6 / sim.dt_s))
    overlap = 2 * R - (st.x_m[1] - st.x_m[0])
    assert overlap > 0
    kn = dem.ContactParams().kn_N_m(1.0)
    assert st.fx_N[1] == pytest.approx(kn * overlap, rel=1e-9)
    assert st.bonds.normal_force_N[0] == 0.0


def test_bond_geometry_and_installation_errors():
    g = dem.bond_geometry([R], [2 * R], BP, 1.0)
    assert g["radius_m"][0] == R
    assert g["kn_N_m"][0] == pytest.approx(40e9 / (3 * R) * 2 * R)
    assert g["kb_N_m_rad"][0] == pytest.approx(40e9 / (3 * R) * (2 * R) ** 3 / 12)
    st = dem.State.from_arrays([0.0, L], [0.0, 0.0], [R, R])
    with pytest.raises(dem.DemError, match=r"pair 0 = \[0, 2\] refers to a particle outside"):
        dem.add_bonds(st, [[0, 2]])
    with pytest.raises(dem.DemError, match="bonds particle 1 to itself"):
        dem.add_bonds(st, [[1, 1]])
    dem.add_bonds(st, [[1, 0]])
    assert st.bonds.i[0] == 0 and st.bonds.j[0] == 1
    with pytest.raises(dem.DemError, match=r"pair \(0, 1\) is bonded twice"):
        dem.add_bonds(st, [[0, 1]])
    with pytest.raises(dem.DemError, match="needs a seeded rng"):
        dem.add_bonds(dem.State.from_arrays([0.0, L], [0.0, 0.0], [R, R]), [[0, 1]],
                      dem.BondParams(tensile_strength_sd_Pa=5e6))
    with pytest.raises(dem.DemError, match="must be an \\(M, 2\\) integer array"):
        dem.add_bonds(st, [[0.5, 1.0]])
    with pytest.raises(dem.DemError, match="failure='mohr'"):
        dem.BondParams(failure="mohr")


def test_random_strengths_are_seeded():
    bp = dem.BondParams(tensile_strength_Pa=157e6, tensile_strength_sd_Pa=36e6,
                        cohesion_Pa=157e6, cohesion_sd_Pa=36e6)
    a = dem.State.hex_lattice(8, 8, R)
    b = dem.State.hex_lattice(8, 8, R)
    dem.bond_touching(a, bp, rng=np.random.default_rng(3))
    dem.bond_touching(b, bp, rng=np.random.default_rng(3))
    assert np.array_equal(a.bonds.tensile_strength_Pa, b.bonds.tensile_strength_Pa)
    s = a.bonds.tensile_strength_Pa
    assert len(s) > 100 and abs(s.mean() - 157e6) < 4 * 36e6 / math.sqrt(len(s))
