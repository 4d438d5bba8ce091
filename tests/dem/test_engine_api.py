"""API contracts and error paths of the engine, and the bench CLI on a tiny case."""
import json

import numpy as np
import pytest

import dem
from dem.bench import parse_lammps_log, peer_case, time_engine
from reports.cli import main

R = 0.5e-3


def test_state_from_arrays_and_errors():
    st = dem.State.from_arrays([0.0, 1e-3], [0.0, 0.0], [R, R], thickness_m=0.01,
                               density_kg_m3=2000.0)
    assert st.mass_kg[0] == pytest.approx(2000.0 * np.pi * R ** 2 * 0.01)
    assert st.inertia_kg_m2[0] == pytest.approx(0.5 * st.mass_kg[0] * R ** 2)
    st.set_radii([2 * R, R])
    assert st.mass_kg[0] == pytest.approx(4 * st.mass_kg[1])
    with pytest.raises(dem.DemError, match="y_m has 1 values, x_m has 2"):
        dem.State.from_arrays([0.0, 1.0], [0.0], [R, R])
    with pytest.raises(dem.DemError, match=r"r_m\[1\]=0.0: radii must be > 0"):
        dem.State.from_arrays([0.0, 1.0], [0.0, 0.0], [R, 0.0])
    with pytest.raises(dem.DemError, match=r"x_m\[0\] is not finite"):
        dem.State.from_arrays([np.nan], [0.0], [R])
    with pytest.raises(dem.DemError, match="thickness_m=0 must be > 0"):
        dem.State.from_arrays([0.0], [0.0], [R], thickness_m=0)
    with pytest.raises(dem.DemError, match="need 2 finite radii > 0"):
        st.set_radii([R])


def test_subset_and_permutation_keep_bonds():
    st = dem.State.hex_lattice(4, 3, R)
    dem.bond_touching(st)
    nb = len(st.bonds)
    keep = np.ones(st.n, bool)
    keep[0] = False
    sub = st.subset(keep)
    assert sub.n == st.n - 1 and len(sub.bonds) < nb
    assert np.all(sub.bonds.i < sub.bonds.j)
    order = np.random.default_rng(1).permutation(st.n)
    p = st.permuted(order)
    d0 = np.hypot(st.x_m[st.bonds.i] - st.x_m[st.bonds.j], st.y_m[st.bonds.i] - st.y_m[st.bonds.j])
    d1 = np.hypot(p.x_m[p.bonds.i] - p.x_m[p.bonds.j], p.y_m[p.bonds.i] - p.y_m[p.bonds.j])
    assert np.allclose(np.sort(d0), np.sort(d1))
    assert set(p.cell_order().tolist()) == set(range(st.n))
    with pytest.raises(dem.DemError, match="must be a permutation"):
        st.permuted(np.zeros(st.n, int))
    with pytest.raises(dem.DemError, match="keep has 2 entries, need 11"):
        st.subset([True, False])


def test_params_validation():
    with pytest.raises(dem.DemError, match=r"ContactParams.modulus_Pa=-1.*> 0"):
        dem.ContactParams(modulus_Pa=-1)
    with pytest.raises(dem.DemError, match="normal_damping_ratio=1.0: must be < 1"):
        dem.ContactParams(normal_damping_ratio=1.0)
    with pytest.raises(dem.DemError, match=r"DampingParams.local=1.0: must be in \[0, 1\)"):
        dem.DampingParams(1.0)
    with pytest.raises(dem.DemError, match=r"friction_angle_deg=90.0: must be in \[0, 90\)"):
        dem.BondParams(friction_angle_deg=90)
    cp = dem.ContactParams(modulus_Pa=40e9, stiffness_ratio=2.5)
    assert cp.kn_N_m(1.0) == 40e9 and cp.ks_N_m(2.0) == 32e9


def test_simulation_and_walls_errors():
    st = dem.State.from_arrays([0.0], [0.0], [R])
    with pytest.raises(dem.DemError, match="state must be a dem.State"):
        dem.Simulation("x")
    with pytest.raises(dem.DemError, match="the state has no particles"):
        dem.Simulation(dem.State.from_arrays([], [], []))
    with pytest.raises(dem.DemError, match="no stiffness acts|safety=0"):
        dem.Simulation(st, safety=0)
    sim = dem.Simulation(st)
    with pytest.raises(dem.DemError, match="n_steps=-1 must be >= 0"):
        sim.run(-1)
    with pytest.raises(dem.DemError, match="every=0 must be >= 1"):
        sim.run(10, callback=print, every=0)
    w = dem.Walls()
    with pytest.raises(dem.DemError, match="wall w0 has zero length|wall 0 has zero length"):
        w.add(0.0, 0.0, 0.0, 0.0)
    k = w.add(0.0, 0.0, 1.0, 0.0, name="floor")
    with pytest.raises(dem.DemError, match=r"wall 'roof' not found; walls are \['floor'\]"):
        w.set_velocity("roof", 0.0, 0.0)
    with pytest.raises(dem.DemError, match="friction=-1 must be >= 0"):
        w.add(0.0, 0.0, 1.0, 0.0, friction=-1)
    w.set_velocity(k, 0.0, 1.0)
    assert w.velocity_m_s.tolist() == [[0.0, 1.0]]


def test_wall_servo_callback_and_forces():
    """A disk resting on a floor pushed by a servo-controlled top wall: the wall
    forces balance and the callback changes the wall velocity."""
    st = dem.State.from_arrays([0.0], [0.0], [R])
    w = dem.Walls()
    w.add(-1e-3, -R, 1e-3, -R, name="floor")
    w.add(-1e-3, R, 1e-3, R, velocity_m_s=(0.0, -0.01), name="top")
    sim = dem.Simulation(st, walls=w, damping=dem.DampingParams(0.7))
    target = 1e3

    def servo(s):
        f = s.walls.force_N[1, 1]          # the disk pushes the top wall up (+y)
        s.walls.set_velocity("top", 0.0, -0.01 * (1 - f / target))
    sim.run(20000, callback=servo, every=10)
    f = sim.walls.force_N
    assert f[1, 1] == pytest.approx(target, rel=2e-2)
    assert f[0, 1] == pytest.approx(-f[1, 1], rel=1e-3)
    c = sim.contacts()
    assert len(c) == 0                      # no particle pairs, wall contacts only
    assert sim.energy().wall_work_J > 0


def test_contacts_table():
    st = dem.State.from_arrays([0.0, 2 * R - 1e-6], [0.0, 0.0], [R, R])
    sim = dem.Simulation(st)
    c = sim.contacts()
    assert list(c.columns) == ["i", "j", "overlap_m", "normal_force_N", "shear_force_N", "nx", "ny"]
    assert c["overlap_m"][0] == pytest.approx(1e-6)
    assert c["normal_force_N"][0] == pytest.approx(40e9 * 1e-6)
    assert st.fx_N[1] == pytest.approx(40e9 * 1e-6)


LAMMPS_SAMPLE = """
Step Atoms KinEng c_nb[1] v_dx CPU
         0        5000   0              9904           0              0
      2000        5000   2.1361791      9688           0.0002         11.474531
Loop time of 11.48 on 1 procs for 2000 steps with 5000 atoms
"""


def test_parse_lammps_log():
    r = parse_lammps_log(LAMMPS_SAMPLE)
    assert r == {"loop_time_s": 11.48, "procs": 1, "steps": 2000, "atoms": 5000,
                 "bonds_initial": 9904, "bonds_final": 9688}
    with pytest.raises(dem.DemError, match="no 'Loop time of"):
        parse_lammps_log("ERROR: Lost atoms")


def _tiny_tables(tmp_path):
    st = dem.State.hex_lattice(30, 14, 0.45e-3, origin_m=(0.5e-3, 0.5e-3))
    pairs = dem.touching_pairs(st.x_m, st.y_m, st.r_m, 1e-3)
    np.savetxt(tmp_path / "tiny.xyr", np.c_[st.x_m, st.y_m, st.r_m], header="x y r [m]")
    np.savetxt(tmp_path / "tiny.bonds", pairs, fmt="%d", header="pairs")
    return st, pairs


def test_bench_case_and_cli(tmp_path, capsys):
    st, pairs = _tiny_tables(tmp_path)
    case = peer_case(st.x_m, st.y_m, st.r_m, pairs)
    assert case.state.n == st.n and len(case.state.bonds) == len(pairs)
    assert case.walls.names == ["bottom", "right", "left", "rake", "cutter_bottom"]
    r = time_engine(lambda: peer_case(st.x_m, st.y_m, st.r_m, pairs), 300, 1, warmup_steps=0)
    assert r["steps"] == 300 and r["particle_steps_per_s"] > 0
    rc = main(["dem", "bench", "--case", str(tmp_path / "tiny"), "--steps", "200",
               "--threads", "1", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_particles"] == st.n and out["lammps"] is None
    assert out["numba"][0]["threads"] == 1
    rc = main(["dem", "bench", "--case", str(tmp_path / "missing"), "--steps", "10"])
    assert rc == 2
    assert "missing.xyr: not found" in capsys.readouterr().err
    rc = main(["dem", "bench", "--case", str(tmp_path / "tiny"), "--threads", "x"])
    assert rc == 2
    assert "--threads 'x': need comma-separated integers" in capsys.readouterr().err


def test_radius_growth_is_booked_as_injected_energy():
    """Genesis-style radius expansion in a box: the energy the growth puts into
    new overlaps is booked, so the balance still closes."""
    st = dem.State.hex_lattice(6, 6, R, gap_ratio=0.002)
    w = dem.Walls()
    x0, x1 = st.x_m.min() - R, st.x_m.max() + R
    y0, y1 = st.y_m.min() - R, st.y_m.max() + R
    for seg in ((x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)):
        w.add(*seg)
    sim = dem.Simulation(st, walls=w, damping=dem.DampingParams(0.3), min_contacts=6)
    for _ in range(3):
        st.r_m = st.r_m * 1.004            # property assignment updates the masses
        sim.invalidate_neighbors()
        sim.run(3000)
    e = sim.energy()
    assert st.mass_kg[0] == pytest.approx(2650 * np.pi * st.r_m[0] ** 2)
    assert e.injected_J > 0 and e.boundary_work_J == 0.0
    assert abs(e.residual_J) < 0.01 * e.injected_J
    assert e.dissipated_J > 0 and e.strain_J > 0.5 * e.injected_J   # confined: mostly stored


def test_book_injected_energy():
    st = dem.State.from_arrays([0.0], [0.0], [R], vx_m_s=[1.0])
    sim = dem.Simulation(st)
    st.vx_m_s = [2.0]                     # a kick by hand: 3/2 m v0^2 more kinetic energy
    sim.book_injected_energy(0.5 * st.mass_kg[0] * (4.0 - 1.0))
    sim.run(10)
    assert abs(sim.energy().residual_J) < 1e-12 * sim.energy().kinetic_J
    with pytest.raises(dem.DemError, match="energy_J=nan must be finite"):
        sim.book_injected_energy(float("nan"))
