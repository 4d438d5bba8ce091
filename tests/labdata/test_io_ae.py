"""AE hits: MiniSEED + side-car round trip, other obspy formats, PICKLE refused, side-car
validation."""
import json

import numpy as np
import obspy
import pytest
from obspy import Stream, Trace, UTCDateTime

from labdata.errors import FormatError
from labdata.io import load, read_ae, write_ae
from labdata.records import AEHits

T0_NS = 1_765_620_000_123_456_789  # a trigger time with sub-microsecond digits


def _hits(rng, nhits=3, npts=512):
    trs = []
    for h in range(nhits):
        for c in range(4):
            data = (rng.normal(0, 0.01, npts) * np.exp(-np.arange(npts) / 100.0))
            trs.append(Trace(data.astype(np.float32), header={
                "network": "AE", "station": f"S{c + 1}", "location": "", "channel": "HHZ",
                "sampling_rate": 10e6,
                "starttime": UTCDateTime(ns=T0_NS + h * 2_000_000_037 + c * 1_234)}))
    return AEHits(Stream(trs), {"gain_db": 20, "trigger_v": 0.05, "sensor": "P-wave 1.14 MHz",
                                "pretrigger_samples": 100, "run": "run-07"})


def test_mseed_round_trip_exact_times_and_order(tmp_path, rng):
    rec = _hits(rng)
    p = tmp_path / "run.mseed"
    write_ae(rec, p)
    assert (tmp_path / "run.mseed.json").is_file()
    back = load(p)
    assert isinstance(back, AEHits) and back.provenance["format"] == "mseed"
    assert len(back.data) == len(rec.data)
    for a, b in zip(rec.data, back.data):
        assert a.id == b.id
        assert a.stats.starttime.ns == b.stats.starttime.ns  # to the nanosecond
        assert b.stats.sampling_rate == 10e6
        np.testing.assert_array_equal(a.data, b.data)
    for k, v in rec.meta.items():
        assert back.meta[k] == v
    assert back.meta["record_start_ns"][5] == T0_NS + 2_000_000_037 + 1_234
    assert back.data[5].stats.ae.record_start_ns == T0_NS + 2_000_000_037 + 1_234
    assert back.data[5].stats.ae.hit_index == 5  # no hit numbers given: stream position
    assert back.qc == []


def test_hit_index_and_run_time_survive(tmp_path, rng):
    from obspy.core.util import AttribDict
    rec = _hits(rng, nhits=2)
    run0 = T0_NS - 5_000_000_000
    rec.meta["run_start_ns"] = run0
    for i, tr in enumerate(rec.data):
        tr.stats.ae = AttribDict(hit_index=i // 4, record_start_ns=tr.stats.starttime.ns)
    p = tmp_path / "h.mseed"
    write_ae(rec, p)
    back = read_ae(p)
    assert [tr.stats.ae.hit_index for tr in back.data] == [0, 0, 0, 0, 1, 1, 1, 1]
    tr = back.data[6]
    assert tr.stats.ae.run_time_ns == tr.stats.starttime.ns - run0
    assert tr.stats.ae.sample_offset == round(tr.stats.ae.run_time_ns / 100)  # 100 ns/sample


@pytest.mark.filterwarnings("ignore:Sample spacing read from SAC")
@pytest.mark.parametrize("fmt, rate", [("SAC", 100e3), ("TSPAIR", 10e6), ("SLIST", 10e6)])
def test_other_obspy_formats_detected(tmp_path, rng, fmt, rate):
    tr = _hits(rng, nhits=1).data[0]
    tr.stats.sampling_rate = rate
    p = tmp_path / f"one.{fmt.lower()}"
    tr.write(str(p), format=fmt)
    rec = read_ae(p)
    assert rec.provenance["format"] == fmt.lower()
    assert rec.data[0].stats.sampling_rate == pytest.approx(rate, rel=1e-12)
    np.testing.assert_allclose(rec.data[0].data, tr.data, rtol=1e-6, atol=1e-9)
    assert rec.meta == {}
    flags = {f.code for f in rec.qc}
    assert ("sampling_rate" in flags) == (rate != 10e6)


@pytest.mark.filterwarnings("ignore:divide by zero")
def test_sac_at_10_mhz_is_refused_not_zero_rate(tmp_path, rng):
    import obspy
    tr = _hits(rng, nhits=1).data[0]
    p = tmp_path / "hf.sac"
    tr.write(str(p), format="SAC")
    if tuple(int(v) for v in obspy.__version__.split(".")[:2]) < (1, 5):
        # obspy 1.4 reads SAC's float32 delta back as 1.0000000117e-07 s: a valid rate,
        # off by float32 rounding only (obspy 1.5 gives 0 Hz with a warning)
        rec = read_ae(p)
        assert rec.data[0].stats.sampling_rate == pytest.approx(1e7, rel=1e-7)
        return
    with pytest.warns(UserWarning), pytest.raises(FormatError, match=r"hf\.sac, channel "
                                                  r"'AE\.S1\.\.HHZ': sampling rate 0\.0 Hz"):
        read_ae(p)


def test_pickle_refused_by_name_by_content_and_in_disguise(tmp_path, rng):
    st = _hits(rng, nhits=1).data
    p = tmp_path / "x.pickle"
    st.write(str(p), format="PICKLE")
    with pytest.raises(FormatError, match=r"refused: the file is a Python pickle"):
        read_ae(p)
    disguised = tmp_path / "x.mseed"
    disguised.write_bytes(p.read_bytes())
    with pytest.raises(FormatError, match=r"x\.mseed: refused: the file is a Python pickle"):
        load(disguised)
    good = tmp_path / "g.mseed"
    st.write(str(good), format="MSEED")
    with pytest.raises(FormatError, match=r"refused format 'pickle'"):
        read_ae(good, format="pickle")


def test_pickle_never_unpickled(tmp_path, monkeypatch):
    """A hostile pickle must be refused before anything unpickles it."""
    import pickle
    calls = []
    monkeypatch.setattr(pickle, "load", lambda *a, **k: calls.append(a) or None)
    monkeypatch.setattr(pickle, "loads", lambda *a, **k: calls.append(a) or None)
    p = tmp_path / "evil.mseed"
    p.write_bytes(pickle.dumps({"obspy.core.stream": 1}, protocol=4))
    with pytest.raises(FormatError, match=r"refused"):
        load(p)
    assert calls == []


def test_garbage_and_empty(tmp_path):
    p = tmp_path / "g.mseed"
    p.write_bytes(b"\x13\x37" * 100)
    with pytest.raises(FormatError, match=r"g\.mseed: (not a waveform format|unreadable)"):
        read_ae(p)
    e = tmp_path / "e.mseed"
    e.write_bytes(b"")
    with pytest.raises(FormatError, match=r"e\.mseed: empty file"):
        read_ae(e)


@pytest.mark.parametrize("car, pattern", [
    ("{not json", r"side-car is not valid JSON"),
    ('__import__("os").system("true")', r"side-car is not valid JSON"),
    ("[1, 2]", r"side-car must be a JSON object"),
    ('{"gain_db": "loud"}', r"channel 'gain_db': side-car 'gain_db' .* must be int or float"),
    ('{"trigger_v": true}', r"side-car 'trigger_v' .* got True"),
    ('{"trigger_v": -0.1}', r"'trigger_v' must be > 0 V"),
    ('{"pretrigger_samples": 1.5}', r"'pretrigger_samples' .* must be int"),
    ('{"record_start_ns": [1, 2]}', r"'record_start_ns' has 2 entries, the waveform file has 4"),
    ('{"gain_db": NaN}', r"'gain_db' must be finite"),
])
def test_bad_sidecar(tmp_path, rng, car, pattern):
    st = _hits(rng, nhits=1).data
    p = tmp_path / "r.mseed"
    st.write(str(p), format="MSEED")
    (tmp_path / "r.mseed.json").write_text(car)
    with pytest.raises(FormatError, match=pattern):
        read_ae(p)


def test_sidecar_times_inconsistent(tmp_path, rng):
    st = _hits(rng, nhits=1).data
    p = tmp_path / "r.mseed"
    st.write(str(p), format="MSEED")
    far = [T0_NS + 10**9] * 4
    (tmp_path / "r.json").write_text(json.dumps({"record_start_ns": far}))  # <stem>.json
    with pytest.raises(FormatError, match=r"inconsistent metadata: record_start_ns gives"):
        read_ae(p)


def test_qc_flags_on_read(tmp_path, rng):
    rec = _hits(rng, nhits=2)
    rec.data[1].data[:] = 0.0       # S2 of hit 0 dead
    rec.data[2].data[10:20] = 5.0   # S3 of hit 0 clipped at +5 V
    p = tmp_path / "q.mseed"
    write_ae(rec, p)
    codes = {(f.code, f.channel) for f in read_ae(p).qc}
    assert ("zero_channel", "AE.S2..HHZ") in codes
    assert ("clipping", "AE.S3..HHZ") in codes


def test_obspy_stream_is_real(tmp_path, rng):
    p = tmp_path / "s.mseed"
    write_ae(_hits(rng, nhits=1), p)
    st = read_ae(p).data
    assert isinstance(st, obspy.Stream)
    assert len(st.select(station="S1")) == 1  # usable as any obspy Stream
    assert st.copy().trim(st[0].stats.starttime, st[0].stats.starttime + 1e-5)[0].stats.npts == 101


def test_records_split_by_a_writer_are_joined(tmp_path, rng):
    """A third-party 10 MHz MiniSEED with small records: obspy splits each trace where a
    record start cannot be written in microseconds; the side-car count joins them back."""
    rec = _hits(rng, nhits=2, npts=3000)
    p = tmp_path / "small.mseed"
    rec.data.write(str(p), format="MSEED", reclen=512)
    assert len(obspy.read(str(p))) > len(rec.data)
    ns = [tr.stats.starttime.ns for tr in rec.data]
    (tmp_path / "small.mseed.json").write_text(json.dumps(
        {"record_start_ns": ns, "record_ids": [tr.id for tr in rec.data]}))
    back = read_ae(p)
    assert len(back.data) == len(rec.data)
    for a, b in zip(rec.data, back.data):
        assert a.id == b.id and a.stats.starttime.ns == b.stats.starttime.ns
        np.testing.assert_array_equal(a.data, b.data)


def test_truncated_mseed(tmp_path, rng):
    p = tmp_path / "t.mseed"
    write_ae(_hits(rng, nhits=1), p)
    raw = p.read_bytes()
    q = tmp_path / "cut.mseed"
    q.write_bytes(raw[:-1000])
    with pytest.raises(FormatError, match=r"cut\.mseed: truncated MiniSEED file"):
        read_ae(q)
