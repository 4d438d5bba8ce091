"""Named materials: published micro-parameters, JSON round trip, shipped calibration."""
import dataclasses
import json
from importlib import resources

import numpy as np
import pytest

from dem.errors import DemError
from dem.genesis import Specimen
from dem.materials import (LEDGERWOOD_TARGETS, Material, calibrated_ledgerwood,
                           lac_du_bonnet, ledgerwood)


def test_ledgerwood_matches_domain_brief():
    m = ledgerwood()
    assert (m.r_min_m, m.radius_ratio, m.density_kg_m3) == (0.35e-3, 1.8, 2650.0)
    assert m.contact.modulus_Pa == m.bond.modulus_Pa == 40e9
    assert m.contact.stiffness_ratio == m.bond.stiffness_ratio == 2.5
    assert m.contact.friction == 0.5
    assert m.bond.tensile_strength_Pa == m.bond.cohesion_Pa == 44e6
    assert m.targets == {"ucs_Pa": 55e6, "youngs_modulus_Pa": 40e9}


def test_lac_du_bonnet_matches_potyondy_cundall_table_1():
    m = lac_du_bonnet()
    assert (m.r_min_m, m.radius_ratio) == (0.27e-3, 1.66)
    assert m.contact.modulus_Pa == m.bond.modulus_Pa == 62e9
    assert m.bond.tensile_strength_Pa == m.bond.cohesion_Pa == 157e6
    assert m.bond.tensile_strength_sd_Pa == m.bond.cohesion_sd_Pa == 36e6
    assert m.bond.radius_multiplier == 1.0 and m.contact.friction == 0.5


def test_json_round_trip_is_exact():
    m = lac_du_bonnet().replace(achieved={"ucs_Pa_mean": 1.5e8}, provenance={"a": [1, 2]})
    back = Material.from_json(m.to_json())
    assert back == m
    assert json.loads(m.to_json())["format"] == "bitrock.dem.material/1"


def test_to_json_refuses_nan():
    m = ledgerwood().replace(achieved={"poisson_ratio": float("nan")})
    with pytest.raises(DemError, match="use None, not NaN"):
        m.to_json()


def test_scaled_multiplies_moduli_and_all_strengths():
    m = lac_du_bonnet().scaled(modulus_factor=0.5, strength_factor=2.0, name="x")
    assert m.name == "x"
    assert m.contact.modulus_Pa == m.bond.modulus_Pa == 31e9
    assert m.bond.tensile_strength_Pa == m.bond.cohesion_Pa == 314e6
    assert m.bond.tensile_strength_sd_Pa == m.bond.cohesion_sd_Pa == 72e6
    assert m.contact.stiffness_ratio == 2.5 and m.contact.friction == 0.5


def test_from_json_errors():
    with pytest.raises(DemError, match=r"mat.json, line 1: not JSON"):
        Material.from_json("{oops", source="mat.json")
    with pytest.raises(DemError, match="not a material"):
        Material.from_json('{"format": "something"}', source="mat.json")
    d = ledgerwood().to_dict()
    del d["r_min_m"]
    with pytest.raises(DemError, match="lacks the field 'r_min_m'"):
        Material.from_dict(d, source="mat.json")
    d = ledgerwood().to_dict()
    d["bond"]["strength"] = 1.0
    with pytest.raises(DemError, match="bad material field"):
        Material.from_dict(d, source="mat.json")
    d = ledgerwood().to_dict()
    d["contact"]["modulus_Pa"] = -1.0
    with pytest.raises(DemError, match="modulus_Pa=-1.0"):
        Material.from_dict(d)
    with pytest.raises(DemError, match="r_min_m=0 must be > 0"):
        dataclasses.replace(ledgerwood(), r_min_m=0)


_SHIPPED = resources.files("dem") / "data" / "ledgerwood_calibrated.json"


@pytest.mark.skipif(not _SHIPPED.is_file(), reason="calibration not shipped yet")
def test_shipped_calibration_meets_targets_over_its_seeds():
    m = calibrated_ledgerwood()
    rows = m.achieved["per_seed"]
    assert len(rows) == 5 and len({r["seed"] for r in rows}) == 5
    ucs = np.mean([r["ucs_MPa"] for r in rows]) * 1e6
    E = np.mean([r["youngs_modulus_GPa"] for r in rows]) * 1e9
    assert abs(ucs / LEDGERWOOD_TARGETS["ucs_Pa"] - 1) <= 0.10
    assert abs(E / LEDGERWOOD_TARGETS["youngs_modulus_Pa"] - 1) <= 0.10
    assert m.provenance["script"] == "bench/dem_calibrate.py"
    spec_file = resources.files("dem") / "data" / "ledgerwood_specimen_seed0.npz"
    spec = Specimen.from_npz(str(spec_file))
    assert spec.sha256 == m.achieved["specimen"]["sha256"][0]
