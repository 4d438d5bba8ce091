"""The energy balance closes within 1 % of the boundary work in a platen
compression (UCS-like) test and a cutting-like test on bonded hex blocks."""
import numpy as np
import pytest

import dem

R = 0.5e-3


def _block(nx, ny, sigma_c, seed=5):
    st = dem.State.hex_lattice(nx, ny, R)
    # a little size disorder so the lattice is not perfectly symmetric
    rng = np.random.default_rng(seed)
    st.set_radii(st.r_m * rng.uniform(0.995, 1.0, st.n))
    dem.bond_touching(st, dem.BondParams(tensile_strength_Pa=sigma_c, cohesion_Pa=2 * sigma_c,
                                         tensile_strength_sd_Pa=0.2 * sigma_c,
                                         cohesion_sd_Pa=0.4 * sigma_c), gap_ratio=1e-2,
                      rng=rng)
    return st


def _assert_closes(sim):
    e = sim.energy()
    assert e.boundary_work_J > 0
    assert abs(e.residual_J) < 0.01 * e.boundary_work_J, e.as_dict()
    return e


def test_energy_balance_platen_compression():
    st = _block(16, 18, 8e6)
    x0, x1 = st.x_m.min() - R, st.x_m.max() + R
    y0, y1 = st.y_m.min() - R, st.y_m.max() + R
    walls = dem.Walls()
    walls.add(x0 - 5e-3, y0, x1 + 5e-3, y0, friction=0.5, name="bottom")
    walls.add(x0 - 5e-3, y1, x1 + 5e-3, y1, velocity_m_s=(0.0, -0.5), friction=0.5, name="top")
    sim = dem.Simulation(st, walls=walls, damping=dem.DampingParams(0.5),
                         contact=dem.ContactParams(normal_damping_ratio=0.05))
    peak = [0.0]

    def track(s):
        peak[0] = max(peak[0], s.walls.force_N[1, 1])

    sim.run(16000, callback=track, every=200)
    e = _assert_closes(sim)
    assert sim.n_bonds_broken > 10 and e.bonds_broken_J > 0
    assert e.local_damping_J > 0 and e.friction_contacts_J > 0 and e.viscous_J > 0
    # the top platen is pushed up by the sample, and its work is the input
    assert peak[0] > 0
    assert e.wall_work_J == pytest.approx(sim.walls.work_J.sum())
    assert sim.walls.work_J[0] == 0.0        # the fixed platen does no work


def test_energy_balance_cutting():
    st = _block(30, 12, 10e6)
    W = st.x_m.max() + R
    H = st.y_m.max() + R
    doc = 4 * R
    walls = dem.Walls()
    walls.add(-5e-3, -R, W + 5e-3, -R, name="bottom")
    walls.add(W, -R, W, H + 5e-3, name="right")
    walls.add(-R, -R, -R, H - doc - R, name="left")
    walls.add(-R, H - doc, -R, H + 5e-3, velocity_m_s=(5.0, 0.0), friction=0.3, name="rake")
    walls.add(-6e-3, H - doc, -R, H - doc, velocity_m_s=(5.0, 0.0), friction=0.3,
              name="cutter_bottom")
    sim = dem.Simulation(st, walls=walls, damping=dem.DampingParams(0.2))
    sim.run(25000)
    e = _assert_closes(sim)
    assert sim.n_bonds_broken > 10
    br = sim.bond_breaks()
    assert set(br["mode"]) <= {"tension", "shear"}
    assert np.all(np.diff(br["time_s"]) >= 0)
    # breaks near the cutter path, above the bottom of the cut minus a few rows
    assert br["y_m"].median() > H - doc - 6 * R
    assert e.bonds_broken_J == pytest.approx(br["energy_J"].sum(), rel=1e-9)
    assert sim.walls.work_J[3] > 0


def test_stress_free_bonded_lattice_is_not_called_unstable():
    # Only round-off energy exists here; the balance check must not divide noise by noise.
    import dem
    st = dem.State.hex_lattice(12, 8, 0.5e-3)
    dem.bond_touching(st, dem.BondParams())
    sim = dem.Simulation(st, contact=dem.ContactParams(), walls=dem.Walls(),
                         damping=dem.DampingParams(0.0))
    sim.run(2 * sim.CHECK_EVERY + 10)
    e = sim.energy()
    assert sim.n_bonds_broken == 0
    assert abs(e.kinetic_J) < 1e-15 and abs(e.residual_J) < 1e-15
