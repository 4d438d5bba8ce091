"""Bad input and the 10 MHz pitfalls: a clear error or a QC flag, never a silent number."""
import numpy as np
import pytest
from obspy import Stream, Trace

from acoustic.analysis import analyse_run, clipped_records
from acoustic.stack import stack_stream
from labdata.errors import InputError
from labdata.virtuallab import ae


@pytest.fixture(scope="module")
def small():
    return ae.simulate_ae_run(np.random.default_rng(8), 1.0, event_rate_per_s=40)


def _copy(rec):
    from labdata.records import AEHits
    return AEHits(rec.data.copy(), dict(rec.meta), rec.source)


def test_empty_trace_is_refused(small):
    rec = _copy(small[0])
    rec.data[3].data = np.zeros(0, dtype=np.float32)
    with pytest.raises(InputError, match=r"trace 3 \(AE\.S4\.\.HHZ\) is empty"):
        analyse_run(rec)
    with pytest.raises(InputError, match="holds no traces"):
        stack_stream(Stream())


def test_sampling_rate_disagreeing_with_metadata_is_refused(small):
    rec = _copy(small[0])
    rec.meta["sampling_rate_hz"] = 1e6
    with pytest.raises(InputError, match=r"trace 0 .*10000000 Hz, the metadata's is 1000000"):
        analyse_run(rec)
    rec = _copy(small[0])
    rec.data[5].stats.sampling_rate = 5e6
    with pytest.raises(InputError, match=r"trace 5 .* 5000000 Hz, trace 0's is 10000000"):
        analyse_run(rec)
    # a float32 delta read back (SAC) is rounding, not another rate: accepted
    rec = _copy(small[0])
    for tr in rec.data:
        tr.stats.sampling_rate = 1.0 / float(np.float32(1e-7))
    assert analyse_run(rec).summary["records"] == len(rec.data)


def test_channel_of_zeros_is_flagged_and_yields_no_hits():
    rec, _ = ae.simulate_ae_run(np.random.default_rng(9), 1.0, event_rate_per_s=40,
                                effects=frozenset({"ae_dead_channel"}))
    res = analyse_run(rec)
    flags = [f for f in res.qc if f.code == "dead_channel"]
    assert len(flags) == 1 and flags[0].channel == "AE.S4..HHZ" and flags[0].severity == "error"
    assert "dead_channel" in res.summary["qc_codes"]
    assert (res.hits.channel == "AE.S4..HHZ").sum() == 0
    assert res.noise.set_index("channel").loc["AE.S4..HHZ", "dead"]
    assert res.summary["events"] > 0                        # the other three still work


def test_clipped_channels_are_flagged_and_left_out_of_energy_means():
    rec, _ = ae.simulate_ae_run(np.random.default_rng(10), 1.5, event_rate_per_s=40,
                                effects=frozenset({"ae_clipping"}))
    res = analyse_run(rec)
    clip = [f for f in res.qc if f.code == "clipping"]
    assert clip and "ADC rail" in clip[0].message
    assert res.hits.clipped.any()
    assert res.summary["energy_events"] == int((~res.events.clipped).sum())
    assert res.summary["energy_events"] < res.summary["events"]
    # the detector itself: a flat top at the rail
    x = np.zeros((2, 100))
    x[0, 40:45] = 5.0
    x[1, 40] = 5.0
    assert clipped_records(x).tolist() == [True, False]
    assert clipped_records(x, full_scale_v=5.0).tolist() == [True, False]
    assert clipped_records(x * 0.5, full_scale_v=5.0).tolist() == [False, False]


def test_capped_run_is_flagged_and_its_rate_censored():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(12), 2.0, event_rate_per_s=120,
                                    max_records=15)
    assert truth["capped"]
    res = analyse_run(rec)
    s = res.summary
    assert s["capped"] and s["event_rate_censored"]
    assert any(f.code == "capped" and "lower bound" in f.message for f in res.qc)
    assert s["event_rate_live_per_s"] > s["event_rate_per_s"]


def test_band_mismatch_is_flagged():
    rec, _ = ae.simulate_ae_run(np.random.default_rng(13), 1.0, event_rate_per_s=40,
                                effects=frozenset({"ae_sensor_resonance"}))
    res = analyse_run(rec)
    assert any(f.code == "band_mismatch" and "check the spectra" in f.message for f in res.qc)
    good = analyse_run(_copy(ae.simulate_ae_run(np.random.default_rng(13), 1.0)[0]))
    assert not any(f.code == "band_mismatch" for f in good.qc)


def test_missing_gain_is_analysed_at_the_recorded_volts_with_a_warning(small):
    rec = _copy(small[0])
    gain = rec.meta.pop("gain_db")
    res = analyse_run(rec)
    flag = [f for f in res.qc if f.code == "calibration_missing"]
    assert flag and flag[0].severity == "warning" and flag[0].channel == "gain_db"
    assert res.summary["gain_db"] is None and res.summary["gain_applied_db"] == 0.0
    ref = analyse_run(_copy(small[0]))
    assert ref.summary["gain_db"] == gain and ref.summary["hits"] == res.summary["hits"]
    # same hits, amplitudes referred to the recorded volts: + gain dB
    d = res.hits["amplitude_dB"].to_numpy() - ref.hits["amplitude_dB"].to_numpy()
    np.testing.assert_allclose(d, gain, atol=1e-9)
    # gain_db= sets it for a record without one
    assert analyse_run(rec, gain_db=gain).summary["gain_db"] == gain


def test_short_pretrigger_is_a_warning_and_the_whole_record_gives_the_noise(small):
    rec = _copy(small[0])
    rec.meta["pretrigger_samples"] = 1200
    res = analyse_run(rec)
    flag = [f for f in res.qc if f.code == "short_pretrigger"]
    assert flag and flag[0].severity == "warning" and "pretrigger_samples: 1200" in \
        flag[0].message
    ref = analyse_run(_copy(small[0]))
    # the block median of whole records (bursts in a minority of blocks) is the
    # pre-trigger noise within 10 %
    np.testing.assert_allclose(res.noise["noise_rms_V"], ref.noise["noise_rms_V"], rtol=0.1)


def test_sidecar_times_must_match_the_stream(small):
    rec = _copy(small[0])
    for tr in rec.data:
        del tr.stats.ae
    rec.meta["record_start_ns"] = rec.meta["record_start_ns"][:-1]
    with pytest.raises(InputError, match="side-car lists .* record start times but the "
                                         "stream holds"):
        analyse_run(rec)


def test_mixed_record_lengths_are_refused():
    st = Stream([Trace(np.ones(100)), Trace(np.ones(200))])
    for tr in st:
        tr.stats.sampling_rate = 10e6
    with pytest.raises(InputError, match="different lengths"):
        stack_stream(st)


def test_miniseed_keeps_microseconds_and_the_sidecar_restores_ns(small, tmp_path):
    # Write through the lab's writer (MiniSEED + side-car) and read back.
    from labdata.io import read_ae, write_ae
    rec, _ = small
    path = tmp_path / "run.mseed"
    write_ae(rec, path)
    back = read_ae(path)
    assert "record_start_ns" in back.meta
    ref = analyse_run(rec)
    got = analyse_run(back)
    assert got.summary["time_source"] in ("stats.ae", "side-car")     # both exact
    np.testing.assert_array_equal(np.sort(got.hits.arrival_ns), np.sort(ref.hits.arrival_ns))
    # MiniSEED keeps microseconds: what a reader without the side-car's ns list sees.
    from obspy import UTCDateTime
    assert any(tr.stats.starttime.ns % 1000 for tr in rec.data)
    for tr in back.data:
        tr.stats.starttime = UTCDateTime(ns=int(round(tr.stats.starttime.ns, -3)))
        tr.stats.pop("ae", None)
    meta = {k: v for k, v in back.meta.items() if k != "record_start_ns"}
    meta["run_start_ns"] = rec.meta["run_start_ns"]
    bare = analyse_run(back.data, meta)
    assert bare.summary["time_source"] == "starttime"
    assert any(f.code == "time_precision" for f in bare.qc)
    off = np.sort(bare.hits.arrival_ns.to_numpy()) - np.sort(ref.hits.arrival_ns.to_numpy())
    assert np.any(off != 0) and np.max(np.abs(off)) <= 1000


def test_noise_only_run_reports_no_numbers_it_does_not_have():
    rng = np.random.default_rng(3)
    st = Stream()
    for ch in ("S1", "S2", "S3", "S4"):
        tr = Trace(rng.normal(0, 2e-3, 16384))
        tr.stats.update({"network": "AE", "station": ch, "channel": "HHZ",
                         "sampling_rate": 10e6})
        st.append(tr)
    res = analyse_run(st, {"gain_db": 20, "pretrigger_samples": 4096})
    s = res.summary
    assert s["hits"] == 0 and s["events"] == 0 and s["event_rate_per_s"] == 0.0
    assert s["mean_energy_V2s"] is None and s["b_value"] is None
