"""Specimen genesis (Potyondy & Cundall 2004 procedure): determinism, storage and the
properties the procedure promises, each checked by an independent brute-force
computation on the returned arrays."""
import io

import numpy as np
import pytest

from dem.errors import DemError
from dem.genesis import (GenesisSettings, Specimen, ball_contacts, make_specimen,
                         specimen_porosity)

SMALL = dict(width_m=10e-3, height_m=20e-3)


@pytest.fixture(scope="module")
def spec():
    return make_specimen(seed=3, **SMALL)


def _brute_gaps(pos, r):
    d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    g = d - r[:, None] - r[None, :]
    np.fill_diagonal(g, np.inf)
    return g


def test_same_seed_same_arrays_and_other_seed_differs(spec):
    again = make_specimen(seed=3, **SMALL)
    np.testing.assert_array_equal(again.positions_m, spec.positions_m)
    np.testing.assert_array_equal(again.radii_m, spec.radii_m)
    np.testing.assert_array_equal(again.bonds, spec.bonds)
    assert again.sha256 == spec.sha256
    other = make_specimen(seed=4, **SMALL)
    assert other.sha256 != spec.sha256


def test_radii_within_bounds_and_count_from_porosity(spec):
    s = GenesisSettings(**SMALL)
    r = spec.radii_m
    # floaters may grow past R_max (P&C), every other radius is scaled by one factor
    scale = np.median(r / np.clip(r, s.r_min_m, s.r_max_m))
    assert 0.9 < scale < 1.1
    assert r.min() >= 0.9 * s.r_min_m
    # the number of disks fills (1 - n) of the vessel at the drawn radii:
    # N ~ (1 - n) W H / (pi E[r^2]),  E[r^2] = R_min^2 (1 + q + q^2) / 3
    mean_r2 = s.r_min_m ** 2 * (1 + 1.8 + 1.8 ** 2) / 3
    n_expected = (1 - 0.16) * s.width_m * s.height_m / (np.pi * mean_r2)
    assert abs(spec.n_particles - n_expected) < 0.15 * n_expected


def test_save_load_round_trip_is_exact(spec, tmp_path):
    path = tmp_path / "spec.npz"
    spec.to_npz(path)
    back = Specimen.from_npz(path)
    np.testing.assert_array_equal(back.positions_m, spec.positions_m)
    np.testing.assert_array_equal(back.radii_m, spec.radii_m)
    np.testing.assert_array_equal(back.bonds, spec.bonds)
    assert back.seed == spec.seed and back.settings == spec.settings
    assert back.info == spec.info and back.sha256 == spec.sha256
    assert (back.width_m, back.height_m, back.thickness_m, back.density_kg_m3) == \
        (spec.width_m, spec.height_m, spec.thickness_m, spec.density_kg_m3)


def test_load_rejects_altered_file(spec):
    buf = io.BytesIO()
    spec.to_npz(buf)
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["radii_m"] = arrays["radii_m"] * 1.001
    bad = io.BytesIO()
    np.savez(bad, **arrays)
    bad.seek(0)
    with pytest.raises(DemError, match="do not match their sha256"):
        Specimen.from_npz(bad)


def test_load_rejects_foreign_and_pickled_files(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(DemError, match=r"other.npz: not a specimen file, missing arrays"):
        Specimen.from_npz(str(other))
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, positions_m=np.zeros((1, 2)), radii_m=np.ones(1),
             bonds=np.zeros((0, 2), dtype=np.int64),
             meta_json=np.array([{"a": 1}], dtype=object))
    with pytest.raises(DemError, match="cannot read specimen"):
        Specimen.from_npz(str(pickled))


def test_porosity_reached(spec, rng):
    s = GenesisSettings(**SMALL)
    assert abs(spec.porosity - s.porosity) <= s.porosity_tolerance
    # independent estimate: random points in the interior window, brute force
    inset = 2 * spec.radii_m.max()
    pts = np.column_stack([rng.uniform(inset, spec.width_m - inset, 20000),
                           rng.uniform(inset, spec.height_m - inset, 20000)])
    d = np.hypot(pts[:, None, 0] - spec.positions_m[None, :, 0],
                 pts[:, None, 1] - spec.positions_m[None, :, 1])
    mc = 1.0 - np.mean(np.any(d <= spec.radii_m[None, :], axis=1))
    # Monte Carlo s.e. sqrt(n(1-n)/20000) ~ 0.0026
    assert abs(mc - spec.porosity) < 0.01


def test_porosity_helper_on_a_known_layout():
    # one disk of radius 1 in a 4 x 4 box: n = 1 - pi/16 with and without an inset
    pos = np.array([[2.0, 2.0]])
    r = np.array([1.0])
    assert specimen_porosity(r, 4.0, 4.0) == pytest.approx(1 - np.pi / 16)
    # inset 1: the window [1, 3]^2 holds the disk as its inscribed circle,
    # covered area pi of 4 -> porosity 1 - pi/4 (grid estimate, spacing r/20: the
    # lattice-point error of a single disk, O(R^(2/3)) points, is about 0.5 %)
    inner = 1 - np.pi / 4
    assert specimen_porosity(r, 4.0, 4.0, pos, 1.0) == pytest.approx(inner, abs=8e-3)
    with pytest.raises(DemError, match="leaves no interior"):
        specimen_porosity(r, 4.0, 4.0, pos, 2.5)


def test_isotropic_stress_installed(spec):
    s = GenesisSettings(**SMALL)
    # wall forces recomputed from the wall overlaps (wall stiffness 2 t E_c)
    x, y, r = spec.positions_m[:, 0], spec.positions_m[:, 1], spec.radii_m
    kw = 2 * s.thickness_m * s.contact_modulus_Pa
    f = [kw * np.clip(g, 0, None).sum() for g in
         (r - x, x + r - s.width_m, r - y, y + r - s.height_m)]
    sigma = 0.25 * ((f[0] + f[1]) / (s.height_m * s.thickness_m)
                    + (f[2] + f[3]) / (s.width_m * s.thickness_m))
    assert abs(sigma / s.isotropic_stress_Pa - 1) <= s.stress_tolerance + 0.02
    assert spec.info["isotropic_stress_Pa"] == pytest.approx(s.isotropic_stress_Pa,
                                                             rel=s.stress_tolerance)


def test_no_floaters_left(spec):
    s = GenesisSettings(**SMALL)
    assert spec.info["bond_gap_m"] == pytest.approx(s.bond_gap_rel * spec.radii_m.mean(),
                                                    rel=0.05)
    tol = spec.info["bond_gap_m"]
    pos, r = spec.positions_m, spec.radii_m
    g = _brute_gaps(pos, r)
    counts = (g <= tol).sum(axis=1)
    for wall_gap in (pos[:, 0] - r, s.width_m - pos[:, 0] - r, pos[:, 1] - r,
                     s.height_m - pos[:, 1] - r):
        counts += wall_gap <= tol
    assert counts.min() >= s.min_contacts
    assert spec.info["floaters_grown"] > 0  # the step had work to do


def test_bonds_exactly_at_touching_pairs(spec):
    s = GenesisSettings(**SMALL)
    tol = spec.info["bond_gap_m"]
    g = _brute_gaps(spec.positions_m, spec.radii_m)
    i, j = np.nonzero(np.triu(g <= tol, 1))
    expected = set(zip(i.tolist(), j.tolist()))
    got = set(map(tuple, spec.bonds.tolist()))
    assert got == expected
    assert np.all(spec.bonds[:, 0] < spec.bonds[:, 1])
    # a bonded assembly: mean coordination near the isostatic 4 of frictionless disks
    assert 3.0 < 2 * spec.n_bonds / spec.n_particles < 4.5


def test_ball_contacts_equals_brute_force(rng):
    pos = rng.uniform(0, 1e-2, (300, 2))
    r = rng.uniform(2e-4, 5e-4, 300)
    pairs, gaps = ball_contacts(pos, r, 1e-4)
    g = _brute_gaps(pos, r)
    i, j = np.nonzero(np.triu(g <= 1e-4, 1))
    np.testing.assert_array_equal(pairs, np.column_stack([i, j]))
    np.testing.assert_allclose(gaps, g[i, j], rtol=0, atol=1e-15)
    with pytest.raises(DemError, match=r"positions_m must be \(N, 2\)"):
        ball_contacts(pos[:, :1], r)


def test_carve_disk_keeps_bonds_between_kept_particles(spec):
    d = 8e-3
    disk = spec.carve_disk(d)
    c = np.array([spec.width_m / 2, spec.height_m / 2])
    assert np.all(np.hypot(*(disk.positions_m - c).T) + disk.radii_m <= d / 2 + 1e-12)
    # bonds map to the same physical pairs
    key = {tuple(p): k for k, p in enumerate(np.round(spec.positions_m, 12).tolist())}
    orig = set(map(tuple, spec.bonds.tolist()))
    for a, b in disk.bonds:
        ia = key[tuple(np.round(disk.positions_m[a], 12).tolist())]
        ib = key[tuple(np.round(disk.positions_m[b], 12).tolist())]
        assert (min(ia, ib), max(ia, ib)) in orig
    assert disk.info["shape"]["kind"] == "disk" and disk.info["parent_sha256"] == spec.sha256
    with pytest.raises(DemError, match="does not fit"):
        spec.carve_disk(30e-3)


@pytest.mark.parametrize("kw, match", [
    ({"porosity": 0.7}, "porosity must be a 2D porosity"),
    ({"radius_ratio": 0.5}, "radius_ratio must be in"),
    ({"width_m": -1.0}, "width_m must be a positive"),
    ({"width_m": 3e-3}, "under 8 particle diameters"),
    ({"local_damping": 1.0}, "local_damping must be in"),
])
def test_bad_settings(kw, match):
    with pytest.raises(DemError, match=match):
        GenesisSettings(**{**SMALL, **kw})


def test_bad_arguments():
    with pytest.raises(DemError, match="unknown settings"):
        make_specimen(seed=0, wdth_m=1.0)
    with pytest.raises(DemError, match="seed must be a non-negative int"):
        make_specimen(seed=-1, **SMALL)
    with pytest.raises(DemError, match="porosity .* is outside"):
        make_specimen(seed=1, porosity=0.12, porosity_tolerance=0.01, **SMALL)


# --------------------------------------------------------------------------- graded
GRADED = dict(width_m=8e-3, height_m=8e-3, fine_layer_m=3e-3, fine_factor=2.0)


@pytest.fixture(scope="module")
def graded():
    return make_specimen(seed=5, **GRADED)


def test_graded_specimen_is_deterministic(graded):
    again = make_specimen(seed=5, **GRADED)
    np.testing.assert_array_equal(again.positions_m, graded.positions_m)
    np.testing.assert_array_equal(again.radii_m, graded.radii_m)
    assert again.sha256 == graded.sha256


def test_graded_specimen_has_the_grading_asked_for(graded):
    s = GenesisSettings(**GRADED)
    assert s.r_min_fine_m == pytest.approx(0.175e-3)
    y, r = graded.positions_m[:, 1], graded.radii_m
    split = s.height_m - s.fine_layer_m
    # away from the interface (one coarse diameter) each layer holds only its own sizes;
    # floaters may grow past R_max (P&C), the others share one servo scale factor ~1
    top = y > split + s.r_max_m
    body = y < split - 2 * s.r_max_m
    assert np.quantile(r[top], 0.97) <= 1.1 * s.r_min_fine_m * s.radius_ratio
    assert r[top].min() >= 0.9 * s.r_min_fine_m
    assert r[body].min() >= 0.9 * s.r_min_m
    # counts from the porosity: N = (1 - n) W h / (pi E[r^2]), E[r^2] = R^2 (1+q+q^2)/3
    q = s.radius_ratio
    def expected(rmin, h):
        return (1 - s.porosity) * s.width_m * h / (np.pi * rmin ** 2 * (1 + q + q * q) / 3)
    n_fine = int(np.count_nonzero(r < 0.9 * s.r_min_m))
    assert abs(n_fine - expected(s.r_min_fine_m, s.fine_layer_m)) < 0.1 * n_fine
    assert graded.info["n_fine"] == pytest.approx(n_fine, rel=0.02)
    n_coarse = graded.n_particles - n_fine
    assert abs(n_coarse - expected(s.r_min_m, split)) < 0.2 * n_coarse
    assert abs(graded.porosity - s.porosity) <= s.porosity_tolerance


def test_graded_interface_is_bonded(graded):
    s = GenesisSettings(**GRADED)
    fine = graded.radii_m < 0.9 * s.r_min_m
    b = graded.bonds
    cross = np.count_nonzero(fine[b[:, 0]] != fine[b[:, 1]])
    # a bonded interface: on the order of one bond per coarse diameter along it
    assert cross >= 0.5 * s.width_m / (2 * s.r_max_m)


@pytest.mark.parametrize("kw, match", [
    ({"fine_layer_m": 9e-3}, "fine_layer_m must be in"),
    ({"fine_factor": 0.5}, "fine_factor must be in"),
    ({"fine_layer_m": 1e-3}, "must each be at least 4 coarse"),
])
def test_bad_graded_settings(kw, match):
    with pytest.raises(DemError, match=match):
        GenesisSettings(**{**GRADED, **kw})
