"""`bitrock damper analyze` on the measured MR-damper folders, as a user runs it: through
the shipped format profiles (``--format examples/real/profiles/*.toml``), the folder read
in place from ../shared/real (issue 22's acceptance: every test analysed, exit 0).

References: ../shared/real/README.md (independent first-harmonic values of three UTFSM
tests; the 1 A tests show a yield force) and the file listing (30 UTFSM tests, 82 UTFPR
.mat records; ``boucwen_parameters.mat`` is a parameter file the profile ignores).
"""
import json

import pytest

from reports.cli import main
from tests.conftest import REAL_DATA, needs_real
from tests.damper.real_actuator import PROFILES

pytestmark = needs_real


def _analyze(capsys, folder, profile, *extra):
    rc = main(["damper", "analyze", "--format", str(PROFILES / profile), str(folder),
               "--json", *extra])
    out, err = capsys.readouterr()
    return rc, json.loads(out), err


def test_utfsm_folder_through_the_profile(capsys):
    folder = REAL_DATA / "actuator" / "mr_damper_utfsm"
    rc, doc, err = _analyze(capsys, folder, "utfsm.toml")
    assert rc == 0 and doc["failures"] == [], err
    rows = {r["record"]: r for r in doc["records"]}
    assert len(rows) == len(list(folder.glob("*mm*Hz*A.txt"))) == 30
    for name, k_n_mm, c_ns_mm in (("10mm1Hz0A", 1.38, 3.35), ("10mm1Hz1A", 17.6, 26.9),
                                  ("2mm5Hz0A", 14.4, 4.1)):
        r = rows[name]          # README values within 5 % (their stated precision + method)
        assert r["harmonic_stiffness_kN_mm"] * 1e3 == pytest.approx(k_n_mm, rel=0.05), name
        assert r["harmonic_damping_Ns_mm"] == pytest.approx(c_ns_mm, rel=0.05), name
        assert r["sample_rate_hz"] == pytest.approx(1000.0 if "1Hz" in name or "3Hz" in name
                                                    else 200.0, rel=1e-6), name
    for name, r in rows.items():
        assert r["current_a"] in (0.0, 0.25, 0.5, 0.75, 1.0), name
        if r["current_a"] == 1.0:
            assert r["yield_friction_flagged"] and r["yield_force_ci_low_kN"] > 0, name


def test_utfpr_folder_through_the_profile(capsys):
    folder = REAL_DATA / "actuator" / "mr_damper_utfpr"
    rc, doc, err = _analyze(capsys, folder, "utfpr.toml", "--model", "dahl")
    assert rc == 0 and doc["failures"] == [], err
    assert len(doc["records"]) == len(list(folder.glob("*.mat"))) == 82
    for r in doc["records"]:
        # no frequency in the files: estimated from the data, 0.46-2.4 Hz (README)
        assert 0.4 < r["frequency_hz"] < 2.5, r["record"]
        assert r["metadata_frequency_hz"] is None, r["record"]
        assert r["dahl_correlation"] > 0.95, r["record"]
