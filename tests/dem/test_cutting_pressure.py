"""Mud pressure on the free-surface chain: exact totals and a static block."""
import numpy as np
import pytest

import dem
from dem.cutting.pressure import PressureLoad, free_surface, pressure_forces, surface_chain_forces
from dem.errors import DemError


def _block(nx=16, ny=10, r=1e-3):
    return dem.State.hex_lattice(nx, ny, r, origin_m=(r, r)), 2 * r * nx


def test_flat_surface_total_is_p_times_chord_and_only_top_row_loaded():
    st, L = _block()
    p = 5e6
    fx, fy, s = pressure_forces(st, p, 0.0, L)
    assert fy.sum() == pytest.approx(-p * st.thickness_m * L, rel=1e-12)
    assert fx.sum() == pytest.approx(p * st.thickness_m * (s.y_m[-1] - s.y_m[0]), abs=1e-6)
    top = st.y_m > st.y_m.max() - 1e-9
    assert set(np.flatnonzero(np.hypot(fx, fy) > 0)) <= set(np.flatnonzero(top))
    assert top.sum() == s.exposed.size


def test_rough_surface_total_equals_rotated_chord():
    rng = np.random.default_rng(3)
    n = 300
    x = rng.uniform(0, 0.05, n)
    y = rng.uniform(0, 0.01, n) + 0.002 * np.sin(60 * x)
    r = rng.uniform(0.4e-3, 0.8e-3, n)
    st = dem.State.from_arrays(x, y, r, thickness_m=0.013)
    p = 3.4e6
    fx, fy, s = pressure_forces(st, p, 0.0, 0.05)
    t = st.thickness_m
    assert fx.sum() == pytest.approx(p * t * (s.y_m[-1] - s.y_m[0]), rel=1e-9, abs=1e-9)
    assert fy.sum() == pytest.approx(-p * t * 0.05, rel=1e-12)
    # the chain is a height function sitting on or above every particle's top
    top = np.interp(x, s.x_m, s.y_m)
    assert np.all(top >= y + r - 1e-12)


def test_closed_chain_has_no_net_force_or_moment():
    rng = np.random.default_rng(1)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 40))
    rad = 0.01 * (1 + 0.3 * rng.uniform(size=40))
    # clockwise traversal keeps the interior (the rock) on the right-hand side
    x, y = rad[::-1] * np.cos(ang[::-1]) + 0.3, rad[::-1] * np.sin(ang[::-1]) - 0.1
    owner = np.arange(40)
    fx, fy = surface_chain_forces(x, y, owner, 2e6, thickness_m=1.0, closed=True)
    scale = 2e6 * 0.01
    assert abs(fx.sum()) < 1e-12 * scale and abs(fy.sum()) < 1e-12 * scale
    moment = np.sum(x * fy - y * fx)
    assert abs(moment) < 1e-12 * scale * 0.3
    # inward: the force pushes towards the interior
    cx, cy = x.mean(), y.mean()
    assert np.sum((x - cx) * fx + (y - cy) * fy) < 0


def test_surface_is_refound_when_a_particle_leaves():
    st, L = _block(8, 4)
    s0 = free_surface(st.x_m, st.y_m, st.r_m, 0.0, L, probe_m=0.5e-3)
    k = int(s0.exposed[3])
    keep = np.ones(st.n, bool)
    keep[k] = False
    st2 = st.subset(keep)
    s1 = free_surface(st2.x_m, st2.y_m, st2.r_m, 0.0, L, probe_m=0.5e-3)
    # the two particles of the row below that supported k are now exposed (a probe
    # smaller than the particles enters the one-particle notch)
    below = np.flatnonzero((np.abs(st2.y_m - (st.y_m[k] - np.sqrt(3) * 1e-3)) < 1e-9)
                           & (np.abs(st2.x_m - st.x_m[k]) < 1.1e-3))
    assert below.size == 2 and set(below) <= set(s1.exposed)


def test_pressure_on_a_settled_block_gives_interior_stress_minus_p():
    r, nx, ny = 1e-3, 16, 10
    st, W = _block(nx, ny, r)
    H = st.y_m.max() + r
    walls = dem.Walls()
    walls.add(0, 0, W, 0, name="bottom")
    walls.add(0, 0, 0, 2 * H, name="left")
    walls.add(W, 0, W, 2 * H, name="right")
    sim = dem.Simulation(st, dem.ContactParams(friction=0.0), walls=walls,
                         damping=dem.DampingParams(0.7), threads=1)
    p = 10e6
    load = PressureLoad(p, 0.0, W)
    for _ in range(800):
        load.apply(sim, 5)
        sim.run(5)
    bottom = -sim.walls.force_N[sim.walls.index("bottom"), 1]
    assert -bottom == pytest.approx(-p * W * st.thickness_m, rel=0.05)
    # interior stress: the traction on a horizontal section between two rows (exact in a
    # static state: every contact crossing it carries part of the load)
    c = sim.contacts()
    i, j = c["i"].to_numpy(), c["j"].to_numpy()
    y0 = r + 4.5 * np.sqrt(3.0) * r
    cross = (np.minimum(st.y_m[i], st.y_m[j]) < y0) & (np.maximum(st.y_m[i], st.y_m[j]) > y0)
    syy = -np.sum((c["normal_force_N"] * np.abs(c["ny"]))[cross]) / (W * st.thickness_m)
    assert cross.sum() >= 2 * nx - 2
    assert syy == pytest.approx(-p, rel=0.05)
    # the energy balance closes with the kicks booked as injected energy
    e = sim.energy()
    assert abs(e.residual_J) < 0.01 * abs(e.injected_J)
    assert e.injected_J > 0


def test_pressure_errors():
    st, L = _block(4, 2)
    with pytest.raises(DemError, match="must exceed x_left_m"):
        free_surface(st.x_m, st.y_m, st.r_m, L, 0.0)
    with pytest.raises(DemError, match="chain is broken"):
        free_surface(st.x_m, st.y_m, st.r_m, 0.0, 10 * L, probe_m=0.0)
    with pytest.raises(DemError, match="must be >= 0"):
        PressureLoad(-1.0, 0.0, L)
    with pytest.raises(DemError, match="not finite"):
        surface_chain_forces([0, 1], [0, 0], [0, 1], float("nan"))
