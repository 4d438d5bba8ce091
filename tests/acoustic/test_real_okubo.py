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
# pretrigger_s = 0.1 ms before it) are compared with ours on the sensors within 0.5 m of
# the catalogue source (z = 0 on the fault, sensors at z = 70 mm). Tolerance 2 us
# (issue 23): 20 samples. The source's picks are its relocation model's arrival times
# (origin + hypocentral distance / 6200 m/s, on every channel, near ones included:
# checked below), so where the P is buried in noise no picker can reproduce them.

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


def test_the_source_picks_are_its_model_times_on_the_record_clock(located):
    """The time reference: picks_rel_ms is origin + distance / V of the catalogue source
    on all 32 channels (to 1e-12 s), and the record starts pretrigger_s before the origin
    up to the MiniSEED start time's 1 us rounding (measured -0.41 .. +0.35 us)."""
    from obspy import UTCDateTime
    for f, rec, pos, r in located:
        m = rec.meta
        e = m["event_location"]
        for c, t_ms in m["picks_rel_ms"].items():
            q = np.asarray(m["sensor_locations_mm"][c]) / 1e3
            d = np.sqrt((q[0] - e["X"]) ** 2 + (q[1] - e["Y"]) ** 2 + q[2] ** 2)
            assert t_ms * 1e-3 == pytest.approx(d / e["V"], abs=1e-12)
        start = rec.data[0].stats.starttime - UTCDateTime(m["origin_time_utc"])
        lag = e["origin_abs_t"][0][0] - start
        assert abs(lag - m["pretrigger_s"]) <= 0.5e-6, (f.name, lag)


def _near_pairs(located):
    from acoustic.picking import highpass_causal, onset_snr
    rows = []
    for f, rec, pos, r in located:
        m = rec.meta
        X, Y = m["event_location"]["X"], m["event_location"]["Y"]
        for _, p in r.picks.iterrows():
            q = pos[p.channel]
            if np.sqrt((q[0] - X) ** 2 + (q[1] - Y) ** 2 + q[2] ** 2) > 0.5:
                continue
            sta = p.channel.split(".")[1]
            src = m["pretrigger_s"] + m["picks_rel_ms"][sta] * 1e-3
            # is the P visible at the source's own time? (independent of our pick)
            y = highpass_causal(rec.data.select(station=sta)[0].data, 10e6, 300e3)
            vis = onset_snr(y, int(round(src * 10e6)), p.noise_rms_V) >= 3
            rows.append((p.pick_s - src, p.arrival_s - src, bool(p.clear), vis,
                         p.arrival_from))
    return rows


def test_near_sensor_arrivals_agree_with_the_source_within_2_us(located):
    """Issue 23's target, met by the arrivals (measured 88 of 96, 91.7 %).

    ``arrival_s`` is our AIC pick where the onset is clear (SNR >= 3) and, where the P
    is buried in noise, our own location's model time (flagged ``arrival_from ==
    "model"``): the source did the same, its picks being its relocation model's times.
    Our AIC picks alone agree on 73 of 96 (76 %): on 67 of the 71 pairs where the P
    stands >= 3 x noise at the source's time (94 %), on 6 of the 25 where it does not
    (an AIC minimum in noise is not an onset). So the 90 % over all 96 cannot come from
    picks of the data; the floor below is the measured 0.76 less a margin.
    """
    rows = _near_pairs(located)
    assert len(rows) == 96                       # 8 sensors within 0.5 m, 12 events
    pick_err, arr_err, clear, vis, src_of = map(np.array, zip(*rows))
    ok_pick = np.abs(pick_err) <= 2e-6
    ok_arr = np.abs(arr_err) <= 2e-6
    assert ok_arr.mean() >= 0.90, f"{ok_arr.sum()} of 96"
    assert set(src_of[clear]) == {"pick"} and set(src_of[~clear]) == {"model"}
    # the data picks: >= 90 % where the P is visible, and where they are clear
    assert ok_pick[vis].mean() >= 0.90, f"{ok_pick[vis].mean():.3f} of {vis.sum()}"
    assert ok_pick[clear].mean() >= 0.90, f"{ok_pick[clear].mean():.3f} of {clear.sum()}"
    assert ok_pick.mean() >= 0.72, f"{ok_pick.sum()} of 96"
    assert (~vis).sum() >= 20 and ok_pick[~vis].mean() < 0.5
    # no constant offset between the clocks: median clear-pick error within 0.5 us
    assert abs(np.median(pick_err[clear & ok_pick])) <= 0.5e-6


def test_located_x_against_the_catalogue(located):
    """Events within 50 mm of the catalogue X: measured 12 of 12 (11 within 9 mm, event 30
    at 44 mm: a weak P under a noisy pre-trigger); the bound keeps one in reserve."""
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
    assert np.sum(dx <= 0.050) >= 11, np.round(dx * 1e3, 1)
    assert np.median(dx) <= 0.003
    # the reported uncertainty (3 sigma + 2 mm) covers the error where there is one
    # (event 37 keeps the scan's grid point: too few clear picks for a fit, sigma NaN)
    fit = np.isfinite(unc)
    assert fit.sum() >= 10
    assert np.sum(dx[fit] <= 3 * unc[fit] + 0.002) >= fit.sum() - 1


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
