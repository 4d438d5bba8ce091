"""The issue-26 engine (packed layouts, vectorised bond and kick stages, chunk
partition by particle range) against trajectories recorded on the engine before it
(`engine_reference_cases.py`, ``data/engine_reference.npz``; source commit inside).

Tolerance: every pair, bond and particle does the same floating-point operations as
before (the vectorised lanes are the scalar operations), but the forces on a particle
are summed in another order where two work chunks meet and the wall candidates are
visited by particle, so the two engines part at round-off (1e-16 relative) and the
difference grows through 400 steps of contacts, slips and bond breaks. Measured here:
at most 9e-13 of each row's largest value for the particle state, 1e-13 for the bond
state, 4e-12 for the energy terms. The bounds below are 100x that, far below any
physical change (a 1e-10 relative position error is 5e-14 m here); the counts of
broken bonds, their steps and the list rebuilds must agree exactly."""
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from engine_reference_cases import CASES, run_case  # noqa: E402

REF = np.load(HERE / "data" / "engine_reference.npz")
TOL = {"P": 1e-10, "BF": 1e-11, "walls_F": 1e-11, "energy": 1e-9}


def _rel_err(new, old):
    ok = np.isfinite(old)
    assert np.array_equal(np.isfinite(new), ok)
    if new.size == 0:
        return 0.0
    d = np.where(ok, np.abs(new - old), 0.0)
    if new.ndim == 1:
        scale = np.abs(np.where(ok, old, 0.0)).max()
    else:
        scale = np.abs(np.where(ok, old, 0.0)).max(axis=-1, keepdims=True)
    return float((d / np.maximum(scale, 1e-300)).max())


@pytest.mark.parametrize("name", sorted(CASES))
def test_short_horizon_matches_the_previous_engine(name):
    new = run_case(name)
    old = {k.split("/", 1)[1]: REF[k] for k in REF.files if k.startswith(name + "/")}
    assert int(new["n_broken"]) == int(old["n_broken"])
    assert int(new["n_rebuilds"]) == int(old["n_rebuilds"])
    np.testing.assert_array_equal(new["BI"], old["BI"])          # which bonds broke, when, how
    assert list(new["energy_keys"]) == list(old["energy_keys"])
    for key, tol in TOL.items():
        assert _rel_err(new[key], old[key]) <= tol, key


def test_the_reference_exercises_what_it_claims():
    # bonds break in the brittle cases, the softening case softens, the lists rebuild
    assert int(REF["cut_pc/n_broken"]) > 0 and int(REF["cut_bpm/n_broken"]) > 0
    assert int(REF["cut_pc/n_rebuilds"]) > 1
    from dem.state import B_KAPPA
    assert np.nanmax(REF["cut_softening/BF"][B_KAPPA]) > 1.0
    assert len(str(REF["source_commit"])) == 40
