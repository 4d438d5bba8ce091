"""The lab-earthquake AE of Okubo et al. (../shared/real/ae/labquake_okubo, MIT).

Facts from the corpus README: 12 events, each 32 channels (FB.OL01..Z ... FB.OL32..Z),
10 MHz, 4000 samples (0.4 ms), 0.1 ms pre-trigger, float32 volts at the digitiser; the
side-car has no preamp gain. Source: kura-okubo/4mNonSelfSim_Paper (Zenodo
10.5281/zenodo.15288780).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REAL_DATA, needs_real

OKUBO = REAL_DATA / "ae" / "labquake_okubo"
ROOT = Path(__file__).resolve().parents[2]

pytestmark = needs_real


def _events():
    return sorted(OKUBO.glob("event_*.mseed"))


def test_the_twelve_events_load_with_the_readme_facts_and_a_gain_warning():
    from labdata.io import load
    files = _events()
    assert len(files) == 12
    for f in files:
        rec = load(f)
        assert rec.kind == "ae"
        st = rec.data
        assert len(st) == 32
        assert [tr.id for tr in st] == [f"FB.OL{i:02d}..Z" for i in range(1, 33)]
        assert {tr.stats.sampling_rate for tr in st} == {10e6}
        assert {tr.stats.npts for tr in st} == {4000}
        assert {tr.data.dtype for tr in st} == {np.dtype("float32")}
        # 16-bit +-10 V digitiser: nothing beyond the rail
        assert max(float(np.abs(tr.data).max()) for tr in st) <= 10.0 + 1e-3
        gain = [q for q in rec.qc if q.code == "calibration_missing" and q.channel == "gain_db"]
        assert gain and gain[0].severity == "warning" and "--gain-db" in gain[0].message
        assert rec.meta["pretrigger_s"] == pytest.approx(1e-4)


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "reports.cli", *args], capture_output=True,
                          text=True, env=env, timeout=300)


def test_bitrock_inspect_and_acoustic_run_on_an_event_without_a_gain():
    f = str(_events()[0])
    r = _cli("inspect", f)
    assert r.returncode == 0, r.stderr
    assert "32 traces" in r.stdout and "ae" in r.stdout
    r = _cli("acoustic", "--json", f)
    assert r.returncode == 0, r.stderr
    import json
    s = json.loads(r.stdout)["runs"][0]["summary"]
    assert s["gain_db"] is None and s["gain_applied_db"] == 0.0
    assert "calibration_missing" in s["qc_codes"]
    r = _cli("acoustic", "--json", "--gain-db", "40", f)
    s40 = json.loads(r.stdout)["runs"][0]["summary"]
    assert s40["gain_db"] == 40.0 and "calibration_missing" not in s40["qc_codes"]
    r = _cli("acoustic", "--gain-db", "inf", f)
    assert r.returncode == 2 and "--gain-db" in r.stderr and "Traceback" not in r.stderr
