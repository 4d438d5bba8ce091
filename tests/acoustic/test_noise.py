"""Noise rejection: electrical transients (all channels at one sample, flat spectrum).

Acceptance (issue 23): on virtual-lab runs with electrical transients switched on,
transient hits marked noise >= 99 %, real burst hits marked noise <= 1 %, and hit
precision and recall >= 95 % at SNR >= 10 dB (matching as in test_analysis: same channel,
20 us).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from acoustic.analysis import AEConfig, analyse_run
from acoustic.noise import mark_noise, min_arrival_spread_s, sensor_positions_m
from labdata.errors import InputError
from labdata.virtuallab import ae
from tests.acoustic.test_analysis import TOL_NS, match

RUN = dict(duration_s=6.0, event_rate_per_s=30, overlap_fraction=0.15, rig_rate_per_s=4.0)


@pytest.fixture(scope="module")
def noisy():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(2026), electrical_rate_per_s=25,
                                    **RUN)
    res = analyse_run(rec)
    h = res.hits
    start = np.array([rec.data[int(r)].stats.ae.run_time_ns for r in h.row])
    w0 = start + h.window_start_sample.to_numpy() * 100 - 5_000
    w1 = start + h.window_end_sample.to_numpy() * 100
    et = np.array(truth["electrical_time_ns"])
    a = pd.DataFrame(truth["arrivals"])
    trans = np.array([np.any((et >= x0) & (et <= x1)) for x0, x1 in zip(w0, w1)])
    burst = np.array([np.any(np.abs(a[a.channel == c].arrival_ns.to_numpy() - t) <= TOL_NS)
                      for c, t in zip(h.channel, h.arrival_ns)])
    return rec, truth, res, trans & ~burst, burst & ~trans


def test_the_run_holds_what_the_test_claims(noisy):
    _, truth, res, trans, burst = noisy
    assert len(truth["electrical_time_ns"]) >= 120          # like the 140
    assert trans.sum() >= 300 and burst.sum() >= 200
    assert res.summary["noise_spread_basis"].startswith("smallest arrival spread")


def test_transients_are_noise_and_bursts_are_not(noisy):
    _, _, res, trans, burst = noisy
    h = res.hits
    assert h.noise[trans].mean() >= 0.99, h[trans & ~h.noise].head()
    assert h.noise[burst].mean() <= 0.01, h[burst & h.noise].head()
    assert all(r.startswith(("simultaneous", "broadband")) for r in h.noise_reason[h.noise])
    assert (h.noise_reason[~h.noise] == "").all()
    s = res.summary
    assert s["noise_hits"] == int(h.noise.sum()) == s["hits"] - s["hits_signal"]
    assert s["noise_hits"] == s["noise_hits_simultaneous"] + s["noise_hits_broadband"]
    assert s["noise_events"] == int(res.events.noise.sum()) > 50
    assert s["events"] == int((~res.events.noise).sum())


def test_precision_and_recall_at_least_95_percent_above_10_db_with_transients(noisy):
    rec, truth, res, _, _ = noisy
    sig = res.hits[~res.hits.noise].reset_index(drop=True)
    clean = type(res)(res.run, sig, res.events, res.summary, res.qc, res.config, res.noise)
    a, true_hit = match(clean, truth)
    sel = a[a.searchable & (a.snr_db >= 10)]
    assert len(sel) > 200
    assert sel.hit.mean() >= 0.95, f"recall {sel.hit.mean():.3f}"
    assert true_hit.mean() >= 0.95, f"precision {true_hit.mean():.3f}"
    # without the rejection the transients ruin the precision
    raw = analyse_run(rec, config=AEConfig(noise_rejection=False))
    _, raw_true = match(raw, truth)
    assert raw_true.mean() < 0.8


def test_rates_energies_and_b_value_leave_the_noise_out(noisy):
    rec, truth, res, _, _ = noisy
    s, ev = res.summary, res.events
    sig = ev[~ev.noise]
    t0, t1 = s["drilling_window_s"]
    inside = sig.first_arrival_s.between(t0, t1, inclusive="left")
    assert s["event_rate_per_s"] == pytest.approx(inside.sum() / (t1 - t0), rel=1e-12)
    e = sig[~sig.clipped].energy_V2s
    assert s["mean_energy_V2s"] == pytest.approx(e.mean(), rel=1e-12)
    assert s["energy_events"] == len(e)
    # the signal events are the bursts': first arrival within 20 us of a true arrival
    a = pd.DataFrame(truth["arrivals"])
    ok = [np.any(np.abs(a[a.channel == c].arrival_ns.to_numpy() - t) <= TOL_NS)
          for c, t in zip(sig.first_channel, sig.first_arrival_ns)]
    assert np.mean(ok) >= 0.95
    raw = analyse_run(rec, config=AEConfig(noise_rejection=False)).summary
    assert raw["event_rate_per_s"] > 1.3 * s["event_rate_per_s"]
    assert raw["noise_hits"] == 0 and raw["events"] > s["events"]
    # b-value (truth 1.2) with the spikes out; with them in it is pulled far off
    assert abs(s["b_value"] - 1.2) <= 3 * s["b_value_error"]
    assert abs(raw["b_value"] - 1.2) > abs(s["b_value"] - 1.2)


def test_a_run_without_transients_loses_no_burst_to_the_rejection():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(2026), **RUN)
    res = analyse_run(rec)
    assert res.summary["noise_hits"] <= 0.01 * res.summary["hits"]
    off = analyse_run(rec, config=AEConfig(noise_rejection=False))
    assert res.summary["events"] >= 0.99 * off.summary["events"]


def test_the_smallest_arrival_spread_against_hand_values():
    pos = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    # sources on the line beyond sensor 2: the spread is the whole spacing, 1 m / 1000 m/s
    assert min_arrival_spread_s(pos, 1000.0, [[2, 3], [0, 0], [0, 0]]) == \
        pytest.approx(1e-3, rel=1e-9)
    # box x 2..3, y 0..1: minimum at (2, 1): sqrt(5) - sqrt(2) m
    assert min_arrival_spread_s(pos, 1000.0, [[2, 3], [0, 1], [0, 0]]) == \
        pytest.approx((np.sqrt(5) - np.sqrt(2)) * 1e-3, rel=1e-6)
    # between the sensors a source can be equidistant: no lower bound
    assert min_arrival_spread_s(pos, 1000.0) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(InputError, match="wave_speed_m_s"):
        min_arrival_spread_s(pos, 0.0)
    with pytest.raises(InputError, match="expected \\(n >= 2, 3\\)"):
        min_arrival_spread_s(pos[:1], 1000.0)


def test_sensor_positions_by_station_or_id_and_bad_ones():
    meta = {"sensor_locations_mm": {"OL01": [190.0, 50.0, 70.0], "AE.S2..HHZ": [1.0, 2.0]}}
    p = sensor_positions_m(meta, ["FB.OL01..Z", "AE.S2..HHZ", "X.Y..Z"])
    np.testing.assert_allclose(p["FB.OL01..Z"], [0.19, 0.05, 0.07])
    np.testing.assert_allclose(p["AE.S2..HHZ"], [0.001, 0.002, 0.0])
    assert "X.Y..Z" not in p
    with pytest.raises(InputError, match="sensor_locations_mm\\['OL01'\\]"):
        sensor_positions_m({"sensor_locations_mm": {"OL01": [1, "a", 2]}}, ["FB.OL01..Z"])


def test_without_geometry_the_default_is_a_few_samples(noisy):
    rec, _, _, _, _ = noisy
    meta = {k: v for k, v in rec.meta.items() if k != "sensor_locations_mm"}
    res = analyse_run(rec.data, meta)
    assert res.summary["noise_spread_s"] == pytest.approx(3e-7)
    assert "no sensor geometry" in res.summary["noise_spread_basis"]


def test_mark_noise_on_a_hand_made_table():
    hits = pd.DataFrame({"channel": ["a", "b", "c", "a", "b", "c"],
                         "arrival_ns": [0, 100, 200, 10_000, 30_000, 50_000],
                         "event": [0, 0, 0, 1, 1, 1], "amplitude_V": [1.0] * 6,
                         "spectral_flatness": [0.01] * 6})
    events = pd.DataFrame({"event": [0, 1], "n_channels": [3, 3]})
    c = mark_noise(hits, events, 3, 1e-6)
    assert hits.noise.tolist() == [True] * 3 + [False] * 3
    assert events.noise.tolist() == [True, False]
    assert "3 channels within 0.20 us" in hits.noise_reason[0]
    assert c == {"noise_hits": 3, "noise_events": 1, "noise_hits_simultaneous": 3,
                 "noise_hits_broadband": 0}
    # two of three channels only: not "all channels"
    c = mark_noise(hits, events, 4, 1e-6)
    assert c["noise_hits"] == 0
