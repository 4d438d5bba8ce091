"""Geometric similarity of the cutting model (`dem.cutting.specimens.scaled_specimen`).

Reference (dimensional analysis, no fit): with the out-of-plane thickness kept, the
2D contact stiffness k = t E_c does not depend on the radius; a disk's mass scales as
R^2, a bond's area as R and its second moment as R^3; the brittle bond and the
size-scaled softening bond (one softening ratio kappa_f for every bond) are stress
laws. So a specimen scaled by s, cut s times deeper with a cutter, cleaning zone and
travel scaled by s, at the same speed and mud pressure, is the same run in scaled
units: time and positions times s, forces times s, specific energy unchanged. With
s = 2 every floating-point operation of the run scales exactly on any IEEE-754 CPU and
library build (``dem.exactness`` says which operations the run may use and why: +, -,
*, /, sqrt and comparisons on scaled quantities, no libm function such as hypot whose
rounding differs between machines), so the force history must agree bit for bit. The
claim is exact, not a tolerance: the cut is chaotic from the first contact (a 2^-50
relative change of the initial velocities moves the force by 0.1 % at the first contact
sample and the mean Fs by 10-37 % over the cut), so no tolerance over the run would test
the similarity, and a single differing rounding anywhere fails this test.

A bond with a fixed fracture energy G has a length of its own (G E / sigma^2) and must
not be similar: its softening ratio halves when the bond doubles (exact, tested on the
built bonds); the cut itself differs only in a several-seed mean (slow test).
"""
import dataclasses
import math

import numpy as np
import pytest

import dem
from dem.calibration import build_state
from dem.cutting import Cleaning, Cutter, CuttingRun, scratch_plateau_end, summarize
from dem.cutting.specimens import load_specimen, scaled_specimen
from dem.errors import DemError
from dem.materials import material_by_name

DEPTH_M = 0.3e-3      # depth of cut at scale 1 [m]
TRAVEL_M = 2.0e-3     # cutter travel at scale 1 [m]


def _material(kind):
    mat = material_by_name("calibrated_ledgerwood_soft_fine")
    if kind == "size-scaled":
        return mat.replace(bond=dataclasses.replace(mat.bond, fracture_energy_J_m2=None,
                                                    softening_ratio=20.0))
    if kind == "brittle":
        return material_by_name("calibrated_ledgerwood")
    assert kind == "fixed-G" and mat.bond.fracture_energy_J_m2 is not None
    return mat


def _cut(mat, s, cleaning=True, pressure_Pa=5e6, seed=0):
    """A 3 mm x 5 mm block of the shipped graded specimen scaled by s, cut s x 0.3 mm
    deep over s x 2 mm (146 disks)."""
    sp = scaled_specimen(load_specimen("ledgerwood_graded_seed0"), s)
    st = build_state(sp, mat)
    st = st.subset((st.y_m > sp.height_m - 3e-3 * s) & (st.x_m < 5e-3 * s))
    st.vx_m_s[:] = np.random.default_rng(seed).normal(0.0, 1e-4, st.n)
    cl = Cleaning(1, zone_m=2.5e-3 * s, every_steps=200) if cleaning else None
    run = CuttingRun(st, mat.contact, dem.DampingParams(mat.local_damping),
                     Cutter(length_m=4e-3 * s, second="up", friction=0.5),
                     speed_m_s=1.0, depth_m=DEPTH_M * s, cleaning=cl,
                     pressure_Pa=pressure_Pa, safety=0.8)
    return run.run(TRAVEL_M * s), run


@pytest.mark.parametrize("kind", ["size-scaled", "brittle"])
def test_scaled_cut_is_the_same_run_in_scaled_units(kind):
    mat = _material(kind)
    a, ra = _cut(mat, 1.0)
    b, rb = _cut(mat, 2.0)
    assert rb.sim.dt_s == 2.0 * ra.sim.dt_s
    sa, sb = a.series, b.series
    assert len(sa) == len(sb) > 1000
    # forces x2, times and positions x2, areas x4, counts equal: exactly
    for col, f in (("fx_N", 2.0), ("fy_N", 2.0), ("time_s", 2.0), ("tip_x_m", 2.0),
                   ("tip_y_m", 2.0), ("doc_m", 2.0), ("cutter_work_J", 4.0),
                   ("deleted_area_m2", 4.0), ("bonds_broken", 1.0)):
        np.testing.assert_array_equal(sb[col].to_numpy(), f * sa[col].to_numpy(), err_msg=col)
    assert sa["fx_N"].abs().max() > 0 and sa["bonds_broken"].iloc[-1] > 10
    assert len(a.deleted) == len(b.deleted) > 0          # the cleaning deleted particles
    assert len(a.breaks) == len(b.breaks)
    ka, kb = summarize(a, porosity=mat.porosity), summarize(b, porosity=mat.porosity)
    assert kb["fs_mean_N"] == 2.0 * ka["fs_mean_N"]
    assert math.isclose(kb["specific_energy_Pa"], ka["specific_energy_Pa"], rel_tol=1e-12)
    assert math.isclose(kb["mse_thesis_Pa"], ka["mse_thesis_Pa"], rel_tol=1e-12)
    assert kb["crack_events"] == ka["crack_events"]


@pytest.mark.parametrize("kind, factor", [("fixed-G", 0.5), ("size-scaled", 1.0),
                                          ("brittle", 1.0)])
def test_fixed_fracture_energy_bonds_carry_a_length_of_their_own(kind, factor):
    # Reference (hand derivation): kappa_f = 2 G kbn / sigma_c^2 with kbn = E / L, so a
    # fixed G halves every bond's softening ratio when its length L doubles; the
    # size-scaled bond stores one kappa_f for all, the brittle bond 0. Exact: kbn and
    # the products scale by powers of 2 only.
    mat = _material(kind)
    k1, k2 = (build_state(scaled_specimen(load_specimen("ledgerwood_graded_seed0"), s),
                          mat).bonds.softening_ratio for s in (1.0, 2.0))
    assert k1.size == k2.size > 100
    np.testing.assert_allclose(k2, factor * k1, rtol=1e-12, atol=0.0)
    if kind == "fixed-G":
        assert np.all(k1 > 1.0) and np.ptp(k1) > 0    # per-bond, from each bond's length


@pytest.mark.slow
def test_fixed_fracture_energy_cut_is_not_similar():
    # The cut is chaotic (module docstring): one cut's scaled/original mean-force ratio
    # ranged 1.91-3.79 over run seeds 0-4 (numpy 1.26/numba 0.59: 2.41, 1.91, 3.76, 3.19,
    # 3.37; numpy 2.4/numba 0.68: 3.42, 3.79, 2.60, 2.36, 3.14), so a single cut cannot
    # decide. The ratio of the 5-seed mean forces was 2.86 and 3.05; a similar model
    # gives 2. The test asks for 15 % above 2 (the seed means' standard error is about
    # 0.27, so 2.3 lies 2.4 of them below the measured ratios).
    mat = _material("fixed-G")
    mean = {s: np.mean([_cut(mat, s, cleaning=False, pressure_Pa=0.0, seed=k)[0]
                        .series["fx_N"].mean() for k in range(5)]) for s in (1.0, 2.0)}
    ratio = mean[2.0] / mean[1.0]
    assert ratio > 2.3, ratio


def test_plateau_end_of_a_scaled_series_is_scaled():
    # with Fs(s d) = s Fs(d), the change point moves to s d*: the estimator must be
    # scale-equivariant (exact on a power-of-2 scale)
    rng = np.random.default_rng(3)
    d = np.repeat([0.3, 0.45, 0.6, 0.9, 1.3, 1.8, 2.6, 3.2], 3) * 1e-3
    eps = np.where(d < 1.31e-3, 40e6, 40e6 * np.sqrt(1.3e-3 / d) * 0.5)
    fs = eps * d * np.exp(rng.normal(0.0, 0.05, d.size))
    e1 = scratch_plateau_end(d, fs, n_boot=200, seed=0)
    e2 = scratch_plateau_end(2 * d, 2 * fs, n_boot=200, seed=0)
    assert e1.transition_resolved and e2.transition_resolved
    assert e1.last_plateau_depth_m == pytest.approx(1.3e-3)
    assert e2.last_plateau_depth_m == 2 * e1.last_plateau_depth_m
    assert e2.first_deep_depth_m == 2 * e1.first_deep_depth_m
    assert e2.transition_depth_m == pytest.approx(2 * e1.transition_depth_m, rel=1e-12)
    assert e2.plateau_energy_Pa == pytest.approx(e1.plateau_energy_Pa, rel=1e-12)


def test_scaled_specimen_metadata_and_original_untouched():
    sp = load_specimen("ledgerwood_graded_seed0")
    x0 = sp.positions_m.copy()
    s2 = scaled_specimen(scaled_specimen(sp, 2.0), 1.5)
    np.testing.assert_array_equal(sp.positions_m, x0)
    assert s2.width_m == pytest.approx(3.0 * sp.width_m)
    assert s2.height_m == pytest.approx(3.0 * sp.height_m)
    np.testing.assert_allclose(s2.radii_m, 3.0 * sp.radii_m, rtol=1e-15)
    np.testing.assert_array_equal(s2.bonds, sp.bonds)
    assert s2.thickness_m == sp.thickness_m and s2.density_kg_m3 == sp.density_kg_m3
    assert s2.info["scaled_by"] == pytest.approx(3.0)
    assert s2.settings["fine_layer_m"] == pytest.approx(3.0 * sp.settings["fine_layer_m"])
    assert s2.settings["r_min_m"] == pytest.approx(3.0 * sp.settings["r_min_m"])
    assert s2.settings["fine_factor"] == sp.settings["fine_factor"]
    assert s2.settings["thickness_m"] == sp.settings["thickness_m"]
    assert s2.info["fine_layer_m"] == pytest.approx(3.0 * sp.info["fine_layer_m"])
    assert s2.info["bond_gap_m"] == pytest.approx(3.0 * sp.info["bond_gap_m"])
    assert s2.info["time_step_s"] == sp.info["time_step_s"]   # genesis's own record
    # nested lengths (a carved disk's shape) are scaled too
    disk = dataclasses.replace(sp, info=dict(sp.info, shape={
        "kind": "disk", "diameter_m": 0.02, "centre_m": [0.01, 0.025]}))
    assert scaled_specimen(disk, 2.0).info["shape"] == {
        "kind": "disk", "diameter_m": 0.04, "centre_m": [0.02, 0.05]}
    assert disk.info["shape"]["diameter_m"] == 0.02


@pytest.mark.parametrize("bad", [0.0, -2.0, float("nan"), float("inf"), "two", None])
def test_scaled_specimen_refuses_bad_factor(bad):
    sp = load_specimen("ledgerwood_graded_seed0")
    with pytest.raises(DemError, match=r"scaled_specimen: factor="):
        scaled_specimen(sp, bad)


def test_scaled_specimen_refuses_a_non_specimen():
    with pytest.raises(DemError, match=r"must be a dem.genesis.Specimen, got dict"):
        scaled_specimen({"positions_m": np.zeros((1, 2))}, 2.0)
