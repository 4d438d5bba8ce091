"""Cases of the engine-equivalence test (`test_engine_reference.py`).

Each case builds a small assembly that exercises one part of the step (contacts
with friction, dashpots and rolling resistance, brittle and softening bonds that
break, moving and fixed walls, prescribed DOFs, external loads, local damping), runs
it for a short horizon and returns its state. ``make_engine_reference.py`` ran these
cases on the engine before the issue-26 rewrite (commit in the ``.npz``'s
``source_commit``) and stored the results in ``data/engine_reference.npz``.
"""
import numpy as np

import dem

#: steps of each case (short: before chaotic divergence amplifies round-off)
STEPS = 400


def _block(nx, ny, seed, r=0.5e-3, shrink=0.08):
    st = dem.State.hex_lattice(nx, ny, r)
    rng = np.random.default_rng(seed)
    st.set_radii(st.r_m * (1.0 - shrink * rng.random(st.n)))
    return st, rng


def case_cut(rolling=0.0, softening=None, failure="potyondy_cundall", uniform=False):
    """A bonded block pushed by a moving rake wall: contacts, bonds, walls. `uniform`:
    one bond type (fixed radius and length, no strength scatter), as in the benchmark."""
    st, rng = _block(14, 10, 3)
    if uniform:
        bp = dem.BondParams(tensile_strength_Pa=20e6, cohesion_Pa=40e6, radius_m=0.45e-3,
                            length_m=1e-3, failure=failure, normal_viscosity_N_s_m=40.0,
                            shear_viscosity_N_s_m=20.0, bending_viscosity_N_m_s=1e-6)
    else:
        bp = dem.BondParams(tensile_strength_Pa=30e6, cohesion_Pa=40e6,
                            tensile_strength_sd_Pa=8e6, cohesion_sd_Pa=8e6,
                            friction_angle_deg=25, normal_viscosity_N_s_m=40.0,
                            shear_viscosity_N_s_m=20.0, bending_viscosity_N_m_s=1e-6,
                            failure=failure, softening_ratio=softening)
    dem.bond_touching(st, bp, gap_ratio=0.2, rng=rng)
    st.vx_m_s = rng.normal(0, 0.02, st.n)
    st.omega_rad_s = rng.normal(0, 20.0, st.n)
    walls = dem.Walls()
    W = float(st.x_m.max()) + 0.6e-3
    walls.add(-2e-3, -0.6e-3, W + 2e-3, -0.6e-3, friction=0.4, name="bottom")
    walls.add(W, -1e-3, W, 12e-3, friction=0.2, normal_damping_ratio=0.05, name="right")
    yc = float(st.y_m.max()) - 2e-3
    walls.add(-0.502e-3, yc, -0.502e-3, 14e-3, velocity_m_s=(4.0, 0.0), friction=0.5,
              normal_damping_ratio=0.1, name="rake")
    cp = dem.ContactParams(friction=0.5, normal_damping_ratio=0.1, shear_damping_ratio=0.05,
                           rolling_friction=rolling)
    sim = dem.Simulation(st, contact=cp, walls=walls, damping=dem.DampingParams(0.0),
                         n_chunks=2, threads=1, skin_m=3e-5)
    return sim


def case_damped_fixed_loaded():
    """Local damping, prescribed DOFs and external loads on an unbonded block."""
    st, rng = _block(12, 8, 5)
    bottom = st.y_m < st.y_m.min() + 1e-4
    st.fixed[bottom] = dem.FIX_ALL
    top = st.y_m > st.y_m.max() - 1e-4
    st.fixed[top] = dem.FIX_Y
    st.vy_m_s[top] = -0.5
    st.vx_m_s[~bottom & ~top] = rng.normal(0, 0.05, int((~bottom & ~top).sum()))
    cp = dem.ContactParams(friction=0.3)
    sim = dem.Simulation(st, contact=cp, damping=dem.DampingParams(0.4), n_chunks=1,
                         threads=1, skin_m=4e-5)
    sim.external_force_N[:] = np.stack([rng.normal(0, 5.0, st.n), np.full(st.n, -20.0)], 1)
    sim.external_moment_N_m[:] = rng.normal(0, 1e-3, st.n)
    return sim


CASES = {
    "cut_pc": lambda: case_cut(),
    "cut_rolling": lambda: case_cut(rolling=0.3),
    "cut_softening": lambda: case_cut(softening=3.0),
    "cut_bpm": lambda: case_cut(failure="bpm_additive"),
    "cut_bpm_one_type": lambda: case_cut(failure="bpm_additive", uniform=True),
    "damped_fixed_loaded": case_damped_fixed_loaded,
}


def run_case(name, steps=STEPS):
    """Run case `name`; returns a dict of arrays (state, bonds, walls, energy)."""
    sim = CASES[name]()
    sim.run(steps)
    st = sim.state
    e = sim.energy().as_dict()
    keys = sorted(e)
    return {"P": st.P.copy(), "BF": st.bonds.F.copy(), "BI": st.bonds.I.copy(),
            "walls_F": sim.walls.F.copy(), "energy_keys": np.array(keys),
            "energy": np.array([e[k] for k in keys], dtype=float),
            "n_broken": np.array(sim.n_bonds_broken), "n_rebuilds": np.array(sim.n_rebuilds)}
