"""The whole pipeline on virtual-lab runs with known bursts: the issue's acceptance figures.

SNR of a burst at a sensor (truth): ``20 log10(gain * peak_at_sensor / noise_rms)``, with
``noise_rms`` the broadband RMS of the recorded noise (2 mV after the preamp by default).

Hits are matched to true arrivals on the same channel within 20 us; arrivals in the
first and last 100 us of a record (the filter's edge transients, not searched) are left
out of the recall, and hits flagged ``onset_unknown`` (an earlier burst's coda already
above threshold where the search starts) out of the precision.
"""
import numpy as np
import pandas as pd
import pytest
from obspy import Stream, Trace

from acoustic.analysis import AEConfig, analyse_run
from acoustic.conditioning import edge_samples
from labdata.virtuallab import ae

TOL_NS = 20_000


def match(res, truth):
    """Per true arrival: matched hit (or NaN); per hit: whether it is true."""
    a = pd.DataFrame(truth["arrivals"])
    h = res.hits
    edge = edge_samples(min(res.config.band_hz[0], res.config.measure_band_hz[0]), 10e6)
    idx = (a["arrival_ns"] - a["record_start_ns"]) / 100
    a["searchable"] = (idx >= edge) & (idx < 16384 - edge - 200)
    cols = {"dt_ns": [], "energy_V2s": [], "amplitude_V": [], "alone": [], "hit": []}
    for _, r in a.iterrows():
        hh = h[h.channel == r.channel]
        d = (hh.arrival_ns - r.arrival_ns).to_numpy()
        j = int(np.argmin(np.abs(d))) if len(d) else None
        ok = j is not None and abs(d[j]) <= TOL_NS
        cols["hit"].append(ok)
        cols["dt_ns"].append(d[j] if ok else np.nan)
        x = hh.iloc[j] if ok else None
        cols["energy_V2s"].append(x.energy_V2s if ok else np.nan)
        cols["amplitude_V"].append(x.amplitude_V if ok else np.nan)
        if ok:
            # no other true arrival on this channel inside the hit's energy window (+ tail)
            w0 = r.record_start_ns + x.window_start_sample * 100 - 300_000
            w1 = r.record_start_ns + x.window_end_sample * 100 + 300_000
            same = a[(a.channel == r.channel) & (a.arrival_ns > w0) & (a.arrival_ns < w1)]
            cols["alone"].append(len(same) == 1 and not x.truncated and not x.clipped)
        else:
            cols["alone"].append(False)
    for k, v in cols.items():
        a[k] = v
    true_hit = []
    # hits flagged onset_unknown (a coda running into the searched window) claim no arrival
    for _, x in h[~h.onset_unknown].iterrows():
        ta = a[a.channel == x.channel].arrival_ns.to_numpy()
        true_hit.append(bool(len(ta)) and np.min(np.abs(ta - x.arrival_ns)) <= TOL_NS)
    return a, np.array(true_hit)


@pytest.fixture(scope="module")
def nominal():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(2026), 6.0, event_rate_per_s=30,
                                    overlap_fraction=0.15, rig_rate_per_s=4.0)
    res = analyse_run(rec)
    a, true_hit = match(res, truth)
    return rec, truth, res, a, true_hit


def test_the_run_holds_what_the_test_claims(nominal):
    rec, truth, res, a, _ = nominal
    assert a.follower.sum() >= 10                           # overlapping bursts
    assert len(truth["rig_time_ns"]) >= 10                  # rig-noise transients
    assert (a.snr_db.between(10, 25)).sum() >= 20           # a range of SNRs
    assert res.summary["records"] == len(rec.data)


def test_precision_and_recall_at_least_95_percent_above_10_db(nominal):
    _, _, res, a, true_hit = nominal
    sel = a[a.searchable & (a.snr_db >= 10)]
    recall = sel.hit.mean()
    precision = true_hit.mean()
    assert recall >= 0.95, f"recall {recall:.3f} over {len(sel)} arrivals"
    assert precision >= 0.95, f"precision {precision:.3f} over {len(true_hit)} hits"


def test_energy_within_5_percent_and_arrival_within_2_us(nominal):
    _, _, _, a, _ = nominal
    sel = a[a.searchable & a.hit & (a.snr_db >= 10) & a.complete & a.alone]
    assert len(sel) >= 50
    rel = sel.energy_V2s / sel.energy_v2s - 1
    assert np.percentile(np.abs(rel), 95) <= 0.05
    assert abs(np.median(rel)) <= 0.01
    dt_us = np.abs(a[a.searchable & a.hit & (a.snr_db >= 10)].dt_ns) / 1e3
    assert np.percentile(dt_us, 95) <= 2.0
    assert np.median(dt_us) <= 0.5
    amp = sel.amplitude_V / sel.peak_v - 1
    assert np.percentile(np.abs(amp), 95) <= 0.05


def test_detection_degrades_at_low_snr():
    # Same source process, 16x the noise (24 dB less SNR). The band-pass gains ~13 dB over
    # the broadband SNR, so detection holds down to ~0 dB and fails below; the picks
    # degrade earlier (median error ~0.5 us at 10-15 dB, ~2 us at 0-5 dB, seed 2026).
    rec, truth = ae.simulate_ae_run(np.random.default_rng(2026), 6.0, event_rate_per_s=30,
                                    overlap_fraction=0.15, rig_rate_per_s=4.0,
                                    noise_rms_v=32e-3)
    res = analyse_run(rec)
    a, true_hit = match(res, truth)
    s = a[a.searchable]
    below = s[s.snr_db < 0]
    assert len(below) >= 20
    assert below.hit.mean() < 0.5, f"recall {below.hit.mean():.2f} below 0 dB"
    assert s[s.snr_db >= 5].hit.mean() >= 0.9
    assert true_hit.mean() >= 0.95                 # what is found is still real
    d = s[s.hit]
    low = np.abs(d[d.snr_db.between(0, 5)].dt_ns)
    high = np.abs(d[d.snr_db >= 10].dt_ns)
    assert np.median(low) > 3 * np.median(high)            # seed 2026: 1.9 vs 0.23 us
    assert np.percentile(low, 95) > 4000                   # seed 2026: ~10 us
    # the 2 us figure in detail: at 10-15 dB 90 % (not 95 %) of picks within 2 us
    # (seed 2026: 97 %, other seeds 93-95 %); from 15 dB on, p95 is below 2 us (0.6 us)
    mid = np.abs(d[(d.snr_db >= 10) & (d.snr_db < 15)].dt_ns)
    assert len(mid) >= 20 and np.median(mid) < 1000 and np.mean(mid <= 2000) >= 0.9
    assert np.percentile(np.abs(d[d.snr_db >= 15].dt_ns), 95) <= 2000


def test_a_pure_ramp_onset_defeats_the_2_us_picks():
    # Without an impulsive first motion (onset_fraction 0) the burst rises from zero and
    # the first microseconds are below the noise: AIC picks late. A limit, shown honestly.
    rec, truth = ae.simulate_ae_run(np.random.default_rng(7), 3.0, event_rate_per_s=30,
                                    onset_fraction=0.0)
    res = analyse_run(rec)
    a, _ = match(res, truth)
    dt_us = a[a.searchable & a.hit & a.snr_db.between(10, 25)].dt_ns / 1e3
    assert np.percentile(np.abs(dt_us), 95) > 2.0
    assert np.median(dt_us) > 0.3          # late, not scattered


def test_triggered_and_continuous_recordings_agree():
    d = ae.simulate_ae_continuous(np.random.default_rng(31), 0.1, event_rate_per_s=300)
    rt = analyse_run(d["triggered"][0])
    rc = analyse_run(d["continuous"][0])
    # events touching a record's searched edges may miss channels (flagged incomplete)
    et, ec = rt.events[~rt.events.incomplete], rc.events
    assert len(et) >= 5 and rt.events.incomplete.sum() < len(et)
    tc = ec.first_arrival_ns.to_numpy()
    dt, de = [], []
    dts = [c for c in et.columns if c.startswith("dt_")]
    for _, e in et.iterrows():
        k = int(np.argmin(np.abs(tc - e.first_arrival_ns)))
        dt.append(tc[k] - e.first_arrival_ns)
        de.append(ec.energy_V2s.iloc[k] / e.energy_V2s - 1)
        second = np.sort(e[dts].to_numpy(float))[1]
        if second > 2e-6:        # first channel unambiguous beyond the pick accuracy
            assert ec.first_channel.iloc[k] == e.first_channel
    dt = np.abs(np.array(dt))
    assert np.median(dt) <= 500 and np.mean(dt <= 2000) >= 0.9     # same events, in 2 us
    assert np.median(np.abs(de)) <= 0.02
    assert np.mean(np.abs(np.array(de)) <= 0.05) >= 0.8
    # the continuous record also holds the events the DAQ did not trigger on
    assert len(ec) >= len(et)


def test_74_db_ae_at_the_trigger_level():
    # 0.05 V after a 20 dB preamp is 5 mV at the sensor: 20 log10(5e-3 / 1e-6) = 73.98 dB.
    n = np.arange(16384)
    x = np.random.default_rng(0).normal(0, 1e-4, 16384)
    m = (n >= 5000) & (n < 8000)
    k = n[m] - 5000
    # raised-cosine edges (50 us): an abrupt start would make the band-pass overshoot
    env = np.minimum(1.0, np.minimum(k, 2999 - k) / 500.0)
    env = 0.5 - 0.5 * np.cos(np.pi * env)
    x[m] += 0.05 * env * np.sin(2 * np.pi * 150e3 * k / 10e6)
    st = Stream()
    for ch in ("S1", "S2"):
        tr = Trace(x.copy())
        tr.stats.update({"network": "AE", "station": ch, "channel": "HHZ",
                         "sampling_rate": 10e6})
        st.append(tr)
    res = analyse_run(st, {"gain_db": 20, "pretrigger_samples": 4096, "run": "t74"})
    assert res.hits.amplitude_dB.iloc[0] == pytest.approx(73.98, abs=0.05)
    assert res.hits.amplitude_V.iloc[0] == pytest.approx(5e-3, rel=0.005)


def test_summary_and_config_are_json_ready(nominal):
    from labdata import jsonio
    _, truth, res, _, _ = nominal
    text = jsonio.dumps(res.to_dict(hits=True))
    assert '"event_rate_per_s"' in text and '"energy_V2s"' in text
    s = res.summary
    assert s["events"] > 0 and s["b_value"] > 0 and s["b_value_error"] > 0
    assert s["mean_energy_V2s"] > s["median_energy_V2s"] > 0
    assert not s["capped"] and not s["event_rate_censored"]
    assert res.config == AEConfig()
    # events/s over the 6 s window: at most the records, at least the triggering bursts
    assert s["event_rate_per_s"] * 6.0 <= s["records_per_channel"]["AE.S1..HHZ"] + 5
