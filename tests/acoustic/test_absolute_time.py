"""Absolute UTC times of hits and events beside the run-relative ones."""
from __future__ import annotations

import numpy as np
import pandas as pd

from acoustic.analysis import analyse_run
from acoustic.stack import utc_iso
from labdata.virtuallab import ae


def test_utc_iso_is_exact_to_the_nanosecond():
    # 2014-06-02T09:00:00Z is 1401699600 s after the epoch (hand count: 16223 days)
    assert 16223 * 86400 + 9 * 3600 == 1401699600
    ns = 1401699600 * 10**9 + 123456789
    assert utc_iso(ns) == "2014-06-02T09:00:00.123456789Z"
    got = utc_iso([ns, ns + 1, 0])
    assert list(got) == ["2014-06-02T09:00:00.123456789Z", "2014-06-02T09:00:00.123456790Z",
                         "1970-01-01T00:00:00.000000000Z"]
    assert pd.Timestamp(utc_iso(ns)).value == ns  # pandas parses ns (obspy keeps us)


def test_hits_and_events_carry_absolute_times_and_the_summary_names_the_origin():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(4), 1.0, event_rate_per_s=30)
    res = analyse_run(rec)
    s = res.summary
    assert s["time_origin_ns"] == ae.RUN_EPOCH.ns == rec.meta["run_start_ns"]
    assert s["time_origin_utc"] == "2014-06-02T09:00:00.000000000Z"
    assert "run_start_ns" in s["time_origin"]
    h = res.hits
    np.testing.assert_array_equal(h["arrival_abs_ns"], h["arrival_ns"] + ae.RUN_EPOCH.ns)
    assert [pd.Timestamp(t).value for t in h["arrival_utc"]] == h["arrival_abs_ns"].tolist()
    e = res.events
    assert len(e) > 5
    np.testing.assert_array_equal(e["first_arrival_abs_ns"],
                                  e["first_arrival_ns"] + ae.RUN_EPOCH.ns)
    assert all(u.endswith("Z") and len(u) == 30 for u in e["first_arrival_utc"])
    # against the truth: each event's first arrival, on the absolute clock, within 2 us of
    # a true arrival on that channel
    arr = truth["arrivals"]
    true_abs = {}
    for c, t in zip(arr["channel"], arr["arrival_ns"]):
        true_abs.setdefault(c, []).append(t + ae.RUN_EPOCH.ns)
    err = [min(abs(np.array(true_abs[c]) - t)) for c, t in
           zip(e["first_channel"], e["first_arrival_abs_ns"])]
    assert np.median(err) < 2000


def test_without_a_side_car_origin_the_first_record_start_is_the_origin():
    rec, _ = ae.simulate_ae_run(np.random.default_rng(4), 0.5, event_rate_per_s=30)
    meta = dict(rec.meta)
    meta.pop("run_start_ns")
    res = analyse_run(rec.data, meta)
    first = min(tr.stats.ae.record_start_ns for tr in rec.data)
    assert res.summary["time_origin_ns"] == first
    assert "first record start" in res.summary["time_origin"]
    np.testing.assert_array_equal(res.hits["arrival_abs_ns"], res.hits["arrival_ns"] + first)
