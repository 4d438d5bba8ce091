"""The bench's step profile, byte count and triad (issue 26), and the work-chunk
partition of the step: results do not depend on how bonds are ordered or oriented
beyond round-off, and profiling changes no result."""
import json

import numpy as np
import pytest

import dem
from dem.bench import PROFILE_PHASES, peer_case, step_bytes, time_engine, triad_bandwidth
from dem.kernels.ticks import profiling_supported
from reports.cli import main


def _tiny(seed=0):
    st = dem.State.hex_lattice(30, 14, 0.45e-3, origin_m=(0.5e-3, 0.5e-3))
    pairs = dem.touching_pairs(st.x_m, st.y_m, st.r_m, 1e-3)
    return st, pairs


needs_x86 = pytest.mark.skipif(not profiling_supported(),
                               reason="the step profile reads the x86-64 cycle counter")


@needs_x86
def test_profile_splits_the_whole_run_and_changes_nothing():
    st, pairs = _tiny()

    def make():
        return peer_case(st.x_m, st.y_m, st.r_m, pairs)
    plain = time_engine(make, 400, 1, warmup_steps=0)
    prof = time_engine(make, 400, 1, warmup_steps=0, profile=True)
    p = prof["profile"]
    assert p["steps_counted"] == 400
    assert all(p[k] >= 0.0 for k in PROFILE_PHASES)
    # the phases add up to the run's time ("other" is the rest; 2 % for a clipped one)
    assert sum(p[k] for k in PROFILE_PHASES) == pytest.approx(prof["seconds"], rel=0.02)
    assert p["pairs"] > 0 and p["bonds"] > 0 and p["kick"] > 0
    # a counter of 1e8-1e10 ticks per second (constant-rate TSC of any x86-64 CPU)
    assert 1e8 < p["tick_rate_hz"] < 1e10
    # reading the counter changes no result
    for k in ("bonds_broken", "rebuilds", "energy_residual_fraction"):
        assert prof[k] == plain[k]


def test_step_bytes_by_hand():
    # 3 particles in a row, bonds (0,1) and (1,2), no walls, one chunk
    # (radii 0.5 and 0.6 mm: the two bonds differ, so every bond row is read)
    st = dem.State.from_arrays([0.0, 1e-3, 2.1e-3], [0.0, 0.0, 0.0], [0.5e-3, 0.5e-3, 0.6e-3])
    dem.add_bonds(st, np.array([[0, 1], [1, 2]]), dem.BondParams())
    sim = dem.Simulation(st, n_chunks=1)
    npair = sim._pi.size
    assert npair == 2 and not sim._bonds_uniform
    n, nb = 3, 2
    read = n * (21 * 8 + 1 + 56 + 48) + nb * (16 * 8 + 16) + npair * 24
    written = n * (6 * 8 + 40 + 48) + nb * 24 + npair * 8
    b = step_bytes(sim)
    assert (b["read"], b["written"]) == (read, written)
    assert b["per_particle_step"] == pytest.approx((read + written) / n)
    # a second chunk adds its force buffer; rolling resistance the pairs' moments
    sim2 = dem.Simulation(st.copy(), contact=dem.ContactParams(rolling_friction=0.1),
                          n_chunks=2)
    b2 = step_bytes(sim2)
    assert b2["total"] == b["total"] + 2 * 48 * n + 16 * npair
    # one bond type: the step reads the bonds' 3 state rows, not all 16
    st3 = dem.State.from_arrays([0.0, 1e-3, 2e-3], [0.0, 0.0, 0.0], [0.5e-3] * 3)
    dem.add_bonds(st3, np.array([[0, 1], [1, 2]]), dem.BondParams())
    sim3 = dem.Simulation(st3, n_chunks=1)
    assert sim3._bonds_uniform
    assert step_bytes(sim3)["read"] == read - nb * 13 * 8


def test_triad_bandwidth_is_a_positive_rate_and_refuses_bad_arguments():
    bw = triad_bandwidth(1, n_elements=1 << 16, repeats=2)
    assert np.isfinite(bw) and bw > 1e8          # > 0.1 GB/s on any machine
    with pytest.raises(dem.DemError, match="must be >= 1"):
        triad_bandwidth(0)


def _block(order=None, flip=None, n_chunks=1):
    st = dem.State.hex_lattice(16, 10, 0.5e-3)
    rng = np.random.default_rng(2)
    st.set_radii(st.r_m * (1.0 - 0.08 * rng.random(st.n)))
    pairs = dem.touching_pairs(st.x_m, st.y_m, st.r_m, 0.2)
    if order is not None:
        pairs = pairs[order]
    if flip is not None:
        pairs[flip] = pairs[flip][:, ::-1]
    dem.add_bonds(st, pairs, dem.BondParams(tensile_strength_Pa=30e6, cohesion_Pa=40e6,
                                            normal_viscosity_N_s_m=40.0))
    st.vx_m_s = rng.normal(0, 0.05, st.n)
    walls = dem.Walls()
    walls.add(-1e-3, -0.6e-3, 20e-3, -0.6e-3, friction=0.4, name="bottom")
    walls.add(-0.502e-3, 3e-3, -0.502e-3, 12e-3, velocity_m_s=(4.0, 0.0), name="rake")
    sim = dem.Simulation(st, contact=dem.ContactParams(normal_damping_ratio=0.1),
                         walls=walls, n_chunks=n_chunks, threads=1, skin_m=3e-5)
    sim.run(300)
    return st, sim


def test_chunks_and_bond_order_change_only_roundoff():
    """Chunks own particle ranges and a bond belongs to its lower particle's chunk;
    shuffled and reversed bonds reach particles in other chunks' ranges, which the
    force buffers must sum. Every variant gives the same motion to round-off."""
    st0, s0 = _block()
    nb = len(st0.bonds)
    rng = np.random.default_rng(5)
    order = rng.permutation(nb)
    flip = rng.random(nb) < 0.5
    for kw in ({"n_chunks": 3}, {"order": order, "flip": flip, "n_chunks": 1},
               {"order": order, "flip": flip, "n_chunks": 4}):
        st, s = _block(**kw)
        assert s.n_bonds_broken == s0.n_bonds_broken and s.n_bonds_broken > 0
        np.testing.assert_allclose(st.P[:4], st0.P[:4], rtol=1e-9, atol=1e-15)
        assert s.energy().residual_J == pytest.approx(s0.energy().residual_J, abs=1e-9)


@needs_x86
def test_bench_cli_prints_the_profile_and_the_roofline(tmp_path, capsys):
    st, pairs = _tiny()
    np.savetxt(tmp_path / "tiny.xyr", np.c_[st.x_m, st.y_m, st.r_m])
    np.savetxt(tmp_path / "tiny.bonds", pairs, fmt="%d")
    rc = main(["dem", "bench", "--case", str(tmp_path / "tiny"), "--steps", "100",
               "--threads", "1,2", "--profile"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "roofline 1 thread(s):" in out and "of the memory bandwidth" in out
    assert "profile 2 thread(s)" in out and "bonds" in out
    rc = main(["dem", "bench", "--case", str(tmp_path / "tiny"), "--steps", "50",
               "--threads", "1", "--json", "--no-roofline"])
    r = json.loads(capsys.readouterr().out)["numba"][0]
    assert rc == 0 and r["speedup"] == 1.0 and "roofline_fraction" not in r
    assert r["bytes_per_particle_step"] > 0


def test_one_bond_type_path_is_the_per_bond_path(monkeypatch):
    """With one bond type the vectorised stage reads the constants once instead of per
    bond; it does the same operations on the same values, so the results are the
    same bits on any machine."""
    import dem.engine as eng

    def run():
        st = dem.State.hex_lattice(16, 10, 0.5e-3)
        dem.bond_touching(st, dem.BondParams(tensile_strength_Pa=20e6, cohesion_Pa=40e6,
                                             radius_m=0.45e-3, length_m=1e-3,
                                             failure="bpm_additive",
                                             normal_viscosity_N_s_m=40.0), gap_ratio=1e-3)
        st.vx_m_s = np.random.default_rng(3).normal(0, 0.5, st.n)
        walls = dem.Walls()
        walls.add(-0.51e-3, -1e-3, -0.51e-3, 12e-3, velocity_m_s=(5.0, 0.0), name="rake")
        sim = dem.Simulation(st, walls=walls, n_chunks=2, threads=1)
        sim.run(400)
        return st, sim
    st1, sim1 = run()
    assert sim1._bonds_uniform and sim1.n_bonds_broken > 0
    real = eng.prepare
    monkeypatch.setattr(eng, "prepare", lambda *a: (real(*a)[0], False))
    st2, sim2 = run()
    assert not sim2._bonds_uniform
    np.testing.assert_array_equal(st1.P, st2.P)
    np.testing.assert_array_equal(st1.bonds.I, st2.bonds.I)
    assert sim1.energy().as_dict() == sim2.energy().as_dict()


def test_bench_runs_the_engine_before_and_after_the_peer(tmp_path, capsys, monkeypatch):
    """With LAMMPS the engine runs again after the peer, and its figure is the mean
    of both runs (both printed); the ratio uses that mean. LAMMPS itself is replaced
    here by a stand-in that returns a fixed throughput."""
    import dem.cli as dcli
    st, pairs = _tiny()
    np.savetxt(tmp_path / "bonded_5k.xyr", np.c_[st.x_m, st.y_m, st.r_m])
    np.savetxt(tmp_path / "bonded_5k.bonds", pairs, fmt="%d")
    calls = []

    def fake_lammps(work, venv, data, steps):
        calls.append((data, steps))
        return {"loop_time_s": 1.0, "wall_s": 1.1, "particle_steps_per_s": 1.0e5,
                "bonds_broken": 0}
    monkeypatch.setattr(dcli, "_run_lammps", fake_lammps)
    rc = main(["dem", "bench", "--n", "5000", "--work", str(tmp_path), "--steps", "60",
               "--threads", "1", "--json", "--no-roofline"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and calls == [("bonded_5k.data", 60)]
    r = out["numba"][0]
    a, b = r["particle_steps_per_s_runs"]
    assert r["particle_steps_per_s"] == pytest.approx(0.5 * (a + b))
    assert out["ratio_per_thread"] == pytest.approx(r["particle_steps_per_s"] / 1.0e5)


def test_profile_on_a_cpu_without_the_counter_is_refused(monkeypatch):
    import dem.bench as bench
    st, pairs = _tiny()
    monkeypatch.setattr(bench, "profiling_supported", lambda: False)
    with pytest.raises(dem.DemError, match="cycle counter; this CPU is not x86-64"):
        bench.time_engine(lambda: peer_case(st.x_m, st.y_m, st.r_m, pairs), 10, 1,
                          warmup_steps=0, profile=True)
    with pytest.raises(dem.DemError, match="threads=0 must be >= 1"):
        bench.time_engine(lambda: peer_case(st.x_m, st.y_m, st.r_m, pairs), 10, 0)


def test_bonds_edited_in_place_are_packed_in_their_new_order():
    """The packing order is cached per bond table; a table edited in place (its
    particles renumbered) must not be packed in the stale order, which would give a
    bond to the wrong work chunk and lose its force on a particle."""
    st_a, s_a = _block(n_chunks=3)
    st_b, s_b = _block(n_chunks=3)
    # reverse b's table in place: the same bonds in another order under the same arrays
    b = st_b.bonds
    b.I[:] = b.I[:, ::-1].copy()
    b.F[:] = b.F[:, ::-1].copy()
    s_a.run(200)
    s_b.run(200)
    np.testing.assert_allclose(st_b.P[:4], st_a.P[:4], rtol=1e-9, atol=1e-15)
