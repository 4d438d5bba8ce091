"""Full calibration and the published PFC2D benchmark (slow: minutes each).

Run with ``python -m pytest tests/dem/test_calibration_slow.py -m slow``; the
same runs, with the report table, are ``bench/dem_calibrate.py``.
"""
import numpy as np
import pytest

from dem.calibration import calibrate, seed_table, ucs_test
from dem.genesis import make_specimen
from dem.materials import LAC_DU_BONNET_PUBLISHED, LEDGERWOOD_TARGETS, lac_du_bonnet, ledgerwood

pytestmark = pytest.mark.slow


def _specs(m, seeds, w, h):
    return [make_specimen(seed=s, width_m=w, height_m=h, r_min_m=m.r_min_m,
                          radius_ratio=m.radius_ratio, density_kg_m3=m.density_kg_m3,
                          contact_modulus_Pa=m.contact.modulus_Pa) for s in seeds]


def test_ledgerwood_calibration_reaches_targets_over_five_seeds():
    base = ledgerwood()
    specs = _specs(base, range(5), 25e-3, 50e-3)
    cal = calibrate(base, specs[:2], targets=LEDGERWOOD_TARGETS, tolerance=0.03,
                    strain_rate_per_s=1.0)
    table = seed_table([ucs_test(s, cal.material, strain_rate_per_s=1.0) for s in specs])
    assert abs(table["ucs_MPa"].mean() / 55.0 - 1) <= 0.10
    assert abs(table["youngs_modulus_GPa"].mean() / 40.0 - 1) <= 0.10
    # the scatter over seeds is a property of the specimen size: a few per cent
    assert table["ucs_MPa"].std() / table["ucs_MPa"].mean() < 0.10


def test_lac_du_bonnet_reproduces_potyondy_cundall_pfc2d_reduced_size():
    """Half-size specimen (15.85 x 31.7 mm, ~1000 disks) of P&C's 31.7 x 63.4 mm."""
    m = lac_du_bonnet()
    table = seed_table([ucs_test(s, m, strain_rate_per_s=1.0)
                        for s in _specs(m, range(3), 15.85e-3, 31.7e-3)])
    ref = LAC_DU_BONNET_PUBLISHED["pfc2d"]
    assert abs(table["ucs_MPa"].mean() * 1e6 / ref["ucs_Pa"] - 1) <= 0.20
    assert abs(table["youngs_modulus_GPa"].mean() * 1e9 / ref["youngs_modulus_Pa"] - 1) <= 0.20
    assert abs(np.mean(table["poisson_ratio"]) / ref["poisson_ratio"] - 1) <= 0.20


def test_calibrated_micro_parameters_are_size_independent():
    """The graded cutting specimen's fine layer reuses the coarse calibration: bond
    strengths and moduli are stresses and the 2D contact stiffness t E_c does not
    depend on the radius, so an all-fine specimen (radii and vessel 3x smaller, the
    same particles across) must give the coarse specimen's UCS and E."""
    from dem.cutting.specimens import load_specimen
    from dem.genesis import GenesisSettings
    from dem.materials import calibrated_ledgerwood

    mat = calibrated_ledgerwood()
    coarse = ucs_test(load_specimen("ledgerwood_seed0"), mat, strain_rate_per_s=1.0)
    base = GenesisSettings()
    fine = make_specimen(seed=0, width_m=base.width_m / 3, height_m=base.height_m / 3,
                         r_min_m=base.r_min_m / 3)
    res = ucs_test(fine, mat, strain_rate_per_s=1.0)
    # a different packing of the same statistics: the seed-to-seed scatter of the
    # calibration (UCS s.d. 7 %, E s.d. 1 %) bounds the difference
    assert abs(res.peak_stress_Pa / coarse.peak_stress_Pa - 1) <= 0.15
    assert abs(res.youngs_modulus_Pa / coarse.youngs_modulus_Pa - 1) <= 0.05
