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


# --- pickers and location on the lab-earthquake events --------------------------------
# The source's picks (side-car picks_rel_ms, ms after the origin; the record starts
# pretrigger_s = 0.1 ms before it) are compared with our AIC picks on the sensors within
# 0.5 m of the catalogue source (z = 0 on the fault, sensors at z = 70 mm). The corpus
# README: near-sensor picks sit within about 1 us of the first clear rise; on far
# sensors they come from the relocation model. Tolerance 2 us (issue 23): 20 samples.

V_P = 6200.0                       # the catalogue's P speed (AE_obs_location.csv, m/s)
FAULT = [[0.0, 4.1], [-0.05, 0.05], [0.0, 0.0]]   # along the 4 m fault, between the rows


@pytest.fixture(scope="module")
def located():
    from acoustic.location import pick_and_locate
    from acoustic.noise import sensor_positions_m
    from labdata.io import load
    out = []
    for f in _events():
        rec = load(f)
        m = rec.meta
        pos = sensor_positions_m(m, [tr.id for tr in rec.data])
        pre = int(round(m["pretrigger_s"] * 10e6))
        r = pick_and_locate(rec.data, pos, V_P, origin_sample=pre, region_m=FAULT)
        out.append((f, rec, pos, r))
    return out


def _catalogue():
    import pandas as pd
    c = pd.read_csv(OKUBO / "AE_obs_location.csv", skipinitialspace=True)
    return c.set_index("gougeevent_id")


def test_aic_picks_match_the_source_picks_on_the_near_sensors(located):
    from acoustic.picking import highpass_causal, onset_snr
    err, clear, visible = [], [], []
    for f, rec, pos, r in located:
        m = rec.meta
        X, Y = m["event_location"]["X"], m["event_location"]["Y"]
        for _, p in r.picks.iterrows():
            q = pos[p.channel]
            if np.sqrt((q[0] - X) ** 2 + (q[1] - Y) ** 2 + q[2] ** 2) > 0.5:
                continue
            sta = p.channel.split(".")[1]
            src = m["pretrigger_s"] + m["picks_rel_ms"][sta] * 1e-3
            err.append(abs(p.pick_s - src))
            clear.append(bool(p.clear))
            # is the P visible at the source's own pick? (independent of our pick)
            y = highpass_causal(rec.data.select(station=sta)[0].data, 10e6, 300e3)
            visible.append(onset_snr(y, int(round(src * 10e6)), p.noise_rms_V) >= 3)
    err, clear, visible = map(np.array, (err, clear, visible))
    assert len(err) == 96                        # 8 sensors within 0.5 m, 12 events
    ok = err <= 2e-6
    # the P is visible (>= 3 x noise in the 2 us after the source's pick): our picks agree
    assert ok[visible].mean() >= 0.90, f"{ok[visible].mean():.3f} of {visible.sum()}"
    assert ok[clear].mean() >= 0.90, f"{ok[clear].mean():.3f} of {clear.sum()}"
    # over all near sensors the target is missed because the P is buried in noise on a
    # quarter of them (the source's picks there are its relocation model's)
    assert 0.6 <= ok.mean() < 0.9 and (~visible).sum() >= 15
    assert ok[~visible].mean() < 0.5


def test_located_x_against_the_catalogue(located):
    cat = _catalogue()
    dx, unc = [], []
    for f, rec, pos, r in located:
        gid = int(f.stem.split("__")[1])
        X = cat.loc[gid, "X"]
        assert X == pytest.approx(rec.meta["event_location"]["X"], abs=1e-8)
        dx.append(r.location.xyz_m[0] - X)
        unc.append(r.location.uncertainty_m[0])
        assert FAULT[1][0] <= r.location.xyz_m[1] <= FAULT[1][1]
    dx, unc = np.abs(dx), np.array(unc)
    assert np.sum(dx <= 0.050) >= 10, np.round(dx * 1e3, 1)
    assert np.median(dx) <= 0.005
    # where it is good, the reported uncertainty covers the error (3 sigma + 2 mm)
    good = dx <= 0.050
    assert np.all(dx[good] <= 3 * unc[good] + 0.002)


def test_bitrock_acoustic_locate_event_on_the_fault_plane(tmp_path):
    import json
    f = _events()[0]                                    # gouge event 4: X = 1.7475 m
    r = _cli("acoustic", "--json", "--hits", "--locate-event", "--wave-speed", "6200",
             "--plane-z-mm", "0", str(f))
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)["runs"][0]
    loc = run["event_location"]
    assert abs(loc["x_m"] - 1.7475) <= 0.050 and loc["z_m"] == 0.0
    assert loc["n_picks"] >= 5 and loc["x_uncertainty_m"] < 0.02
    assert loc["first_sample_utc"].startswith("2023-05-29T00:00:42.4746")
    assert len(run["event_picks"]) == 32
    # a record without enough sensor coordinates: a clear error, no traceback
    from labdata.io import write_ae
    from labdata.virtuallab import ae
    rec, _ = ae.simulate_ae_run(np.random.default_rng(1), 0.2, event_rate_per_s=20)
    write_ae(rec, tmp_path / "v.mseed")
    r = _cli("acoustic", "--locate-event", str(tmp_path / "v.mseed"))
    assert r.returncode == 2 and "--locate-event needs sensor_locations_mm" in r.stderr
    assert "Traceback" not in r.stderr
