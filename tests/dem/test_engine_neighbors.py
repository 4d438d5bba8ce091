"""Cell-list Verlet pairs against brute force; shear history across rebuilds."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st_

import dem
from dem.kernels.build import build_wall_candidates, carry_history, segment_distance2


def _as_set(p):
    return set(map(tuple, np.asarray(p).tolist()))


@settings(max_examples=40, deadline=None)
@given(n=st_.integers(0, 120), seed=st_.integers(0, 2 ** 31), spread=st_.floats(1e-3, 5e-2),
       skin_ratio=st_.floats(0.0, 0.5))
def test_grid_pairs_equal_brute_force(n, seed, spread, skin_ratio):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, spread, n)
    y = rng.uniform(0, spread / 3, n)
    r = rng.uniform(0.2e-3, 0.6e-3, n)
    skin = skin_ratio * 0.2e-3
    grid = dem.verlet_pairs(x, y, r, skin)
    brute = dem.brute_force_pairs(x, y, r, skin)
    assert _as_set(grid) == _as_set(brute)
    assert len(grid) == len(brute)            # no duplicates
    assert np.all(grid[:, 0] < grid[:, 1])
    # rows sorted by i, then j (needed by the history merge)
    assert np.all(np.lexsort((grid[:, 1], grid[:, 0])) == np.arange(len(grid)))


def test_far_outlier_does_not_blow_up_the_grid():
    rng = np.random.default_rng(0)
    x = np.r_[rng.uniform(0, 0.01, 200), 1e3]
    y = np.r_[rng.uniform(0, 0.01, 200), -1e3]
    r = np.full(201, 0.4e-3)
    assert _as_set(dem.verlet_pairs(x, y, r, 1e-4)) == _as_set(dem.brute_force_pairs(x, y, r, 1e-4))


def test_touching_pairs():
    st = dem.State.hex_lattice(4, 3, 1e-3, gap_ratio=5e-4)
    p = dem.touching_pairs(st.x_m, st.y_m, st.r_m, gap_ratio=1e-3)
    d = np.hypot(*(np.c_[st.x_m, st.y_m][p[:, 0]] - np.c_[st.x_m, st.y_m][p[:, 1]]).T)
    assert np.allclose(d, 2e-3 * (1 + 5e-4))
    # 4+3+4 disks: 3+2+3 in rows, 2*(3+3) between rows = 20 pairs
    assert len(p) == 20
    assert len(dem.touching_pairs(st.x_m, st.y_m, st.r_m, gap_ratio=1e-4)) == 0
    with pytest.raises(dem.DemError, match="gap_ratio=-1 must be >= 0"):
        dem.touching_pairs(st.x_m, st.y_m, st.r_m, gap_ratio=-1)
    with pytest.raises(dem.DemError, match="must be 1-D of equal length"):
        dem.verlet_pairs([0.0, 1.0], [0.0], [1.0, 1.0], 0.0)


def test_wall_candidates_equal_brute_force(rng):
    x = rng.uniform(-0.01, 0.01, 300)
    y = rng.uniform(-0.01, 0.01, 300)
    r = rng.uniform(2e-4, 6e-4, 300)
    walls = dem.Walls()
    walls.add(-0.005, -0.002, 0.006, 0.003)
    walls.add(0.0, 0.0, 0.0, 0.008)
    skin = 1e-4
    rowstart, cw, cp = build_wall_candidates(x, y, r, walls.F, skin)
    for w, (ax, ay, bx, by) in enumerate(walls.segments_m):
        # brute force: distance to the segment sampled densely (independent of the kernel)
        s = np.linspace(0, 1, 20001)[:, None]
        px, py = ax + s * (bx - ax), ay + s * (by - ay)
        dmin = np.sqrt(((x[None] - px) ** 2 + (y[None] - py) ** 2).min(axis=0))
        expect = set(np.flatnonzero(dmin < r + skin - 1e-9).tolist())
        got = set(cp[rowstart[w]:rowstart[w + 1]].tolist())
        near = set(np.flatnonzero(np.abs(dmin - (r + skin)) < 1e-6).tolist())
        assert expect - near <= got <= expect | near
    d2, cx, cy = segment_distance2(3.0, 4.0, 0.0, 0.0, 0.0, 1.0)
    assert (d2, cx, cy) == (9.0 + 9.0, 0.0, 1.0)


def test_history_carry_over():
    old_row = np.array([0, 2, 3, 3])
    old_col = np.array([1, 3, 2])
    old_val = np.array([10.0, 13.0, 12.0])
    new_row = np.array([0, 3, 3, 4])
    new_col = np.array([1, 2, 3, 3])
    out = carry_history(old_row, old_col, old_val, new_row, new_col)
    assert out.tolist() == [10.0, 0.0, 13.0, 0.0]


def test_shear_history_survives_rebuilds():
    """A disk sliding on a row of disks under gravity-free confinement: the run
    with many list rebuilds (small skin) equals the one with none (huge skin)."""
    def run(skin):
        st = dem.State.hex_lattice(12, 1, 0.5e-3)
        st2 = dem.State.from_arrays(np.r_[st.x_m, 1.5e-3], np.r_[st.y_m, 0.999e-3 * np.sqrt(3) / 2],
                                    np.r_[st.r_m, 0.5e-3], vx_m_s=np.r_[np.zeros(12), 0.5],
                                    vy_m_s=np.r_[np.zeros(12), -0.05])
        st2.fixed[:12] = dem.FIX_ALL
        sim = dem.Simulation(st2, dt_s=2e-8, skin_m=skin)
        sim.run(6000)
        return st2, sim
    a, sa = run(2e-6)
    b, sb = run(2e-3)
    assert sa.n_rebuilds > 20 and sb.n_rebuilds == 1
    assert sa.energy().friction_contacts_J > 0
    from dem.state import XREF, YREF
    rows = [k for k in range(a.P.shape[0]) if k not in (XREF, YREF)]   # list-build bookkeeping
    np.testing.assert_array_equal(a.P[rows], b.P[rows])
