"""AE hits stored as ADC counts: STEIM2 int32 + side-car step, exact round trip, float
fallback, and the side-car step's validation."""
import json

import numpy as np
import obspy
import pytest
from obspy import Stream, Trace, UTCDateTime

from labdata.errors import FormatError, InputError
from labdata.io import read_ae, write_ae
from labdata.io.miniseed import detect_adc_step
from labdata.records import AEHits
from labdata.virtuallab import ae as vae

LSB_V = 10.0 / 2 ** 16  # 16 bits over 10 V peak-to-peak, by hand: 1.52587890625e-4 V
T0_NS = 1_765_620_000_123_456_789


def _bits(a):
    return a.view(f"u{a.itemsize}")


def _counts_stream(rng, step, dtype=np.float64, ntr=4, npts=3000):
    trs = []
    for i in range(ntr):
        c = np.round(rng.normal(0, 40, npts)).astype(np.int64)
        c[:2] = (1, -1)  # the step itself occurs, as in any noisy record
        trs.append(Trace((c * step).astype(dtype) + 0.0, header={
            "network": "AE", "station": f"S{i + 1}", "channel": "HHZ",
            "sampling_rate": 10e6, "starttime": UTCDateTime(ns=T0_NS + i * 1_234)}))
    return AEHits(Stream(trs), {"gain_db": 20.0, "run": "r1"})


@pytest.fixture(scope="module")
def vlab_run():
    rec, _ = vae.simulate_ae_run(np.random.default_rng(3), duration_s=0.5, run="run-c")
    assert len(rec.data) >= 8
    return rec


def test_generator_records_round_trip_bit_for_bit_as_steim2(vlab_run, tmp_path):
    rec = vlab_run
    assert rec.meta["adc_step_v"] == LSB_V
    p = tmp_path / "run.mseed"
    write_ae(rec, p)
    raw = obspy.read(str(p))
    assert {tr.stats.mseed.encoding for tr in raw} == {"STEIM2"}
    assert {tr.data.dtype for tr in raw} == {np.dtype(np.int32)}
    car = json.loads((tmp_path / "run.mseed.json").read_text())
    assert car["adc_step_v"] == LSB_V and car["adc_float_dtype"] == "float32"
    back = read_ae(p)
    assert len(back.data) == len(rec.data)
    for a, b in zip(rec.data, back.data):
        assert a.id == b.id and a.stats.starttime.ns == b.stats.starttime.ns
        assert b.data.dtype == np.float32 and b.stats.calib == 1.0
        np.testing.assert_array_equal(_bits(b.data), _bits(a.data))
    assert back.meta["adc_step_v"] == LSB_V
    # The same stream as float32 MiniSEED, for the size: counts take under a third.
    ref = tmp_path / "ref.mseed"
    rec.data.write(str(ref), format="MSEED", reclen=4096)
    assert p.stat().st_size < ref.stat().st_size / 3


def test_rewriting_a_loaded_record_stays_exact(vlab_run, tmp_path):
    write_ae(vlab_run, tmp_path / "a.mseed")
    once = read_ae(tmp_path / "a.mseed")
    write_ae(once, tmp_path / "b.mseed")
    twice = read_ae(tmp_path / "b.mseed")
    assert (tmp_path / "a.mseed").read_bytes() == (tmp_path / "b.mseed").read_bytes()
    for a, b in zip(vlab_run.data, twice.data):
        np.testing.assert_array_equal(_bits(b.data), _bits(a.data))


@pytest.mark.parametrize("step", [3e-4, 2.5e-4, 1e-3 / 7])
def test_step_detected_without_metadata(rng, tmp_path, step):
    rec = _counts_stream(rng, step)
    q, counts = detect_adc_step(rec.data)
    assert q == pytest.approx(step, rel=1e-12)
    np.testing.assert_array_equal(counts[0][:2], [1, -1])
    p = tmp_path / "d.mseed"
    write_ae(rec, p)
    car = json.loads((tmp_path / "d.mseed.json").read_text())
    assert car["adc_step_v"] == pytest.approx(step, rel=1e-12)
    assert car["adc_float_dtype"] == "float64"
    assert obspy.read(str(p))[0].stats.mseed.encoding == "STEIM2"
    back = read_ae(p)
    for a, b in zip(rec.data, back.data):
        assert b.data.dtype == np.float64
        np.testing.assert_array_equal(_bits(b.data), _bits(a.data))


def test_off_grid_records_stay_float32(rng, tmp_path):
    rec = _counts_stream(rng, LSB_V, dtype=np.float32)
    rec.meta["adc_step_v"] = LSB_V
    rec.data[2].data[100] += np.float32(1e-6)  # one sample off the grid (an edited record)
    p = tmp_path / "f.mseed"
    write_ae(rec, p)
    assert obspy.read(str(p))[0].stats.mseed.encoding == "FLOAT32"
    car = json.loads((tmp_path / "f.mseed.json").read_text())
    assert "adc_step_v" not in car and "adc_float_dtype" not in car  # the stale step is dropped
    back = read_ae(p)
    for a, b in zip(rec.data, back.data):
        np.testing.assert_array_equal(_bits(b.data), _bits(a.data))


def test_random_floats_and_negative_zero_are_not_counts(rng, tmp_path):
    rec = _counts_stream(rng, LSB_V, dtype=np.float32)
    rec.data[0].data[7] = -0.0  # a count cannot carry the sign of zero
    write_ae(rec, tmp_path / "z.mseed")
    back = read_ae(tmp_path / "z.mseed")
    assert back.data[0].stats.mseed.encoding == "FLOAT32"
    assert np.signbit(back.data[0].data[7])
    noise = Stream([Trace(rng.normal(0, 0.01, 2000).astype(np.float32))])
    assert detect_adc_step(noise) == (None, None)


def test_float_file_with_a_step_in_its_sidecar_reads_as_before(rng, tmp_path):
    # a lab side-car may note the DAQ's step while its waveforms are volts already
    tr = Trace(rng.normal(0, 0.01, 1000).astype(np.float32),
               header={"sampling_rate": 10e6, "station": "S1", "network": "AE",
                       "channel": "HHZ"})
    p = tmp_path / "lab.mseed"
    tr.write(str(p), format="MSEED")
    (tmp_path / "lab.mseed.json").write_text(json.dumps({"adc_step_v": LSB_V}))
    back = read_ae(p)
    np.testing.assert_array_equal(back.data[0].data, tr.data)


def test_integer_file_without_a_step_stays_counts(tmp_path):
    tr = Trace(np.arange(-50, 50, dtype=np.int32), header={"sampling_rate": 10e6})
    p = tmp_path / "cnt.mseed"
    tr.write(str(p), format="MSEED", encoding="STEIM2")
    back = read_ae(p)
    assert back.data[0].data.dtype == np.int32
    np.testing.assert_array_equal(back.data[0].data, tr.data)


def _gse2(tmp_path, calib):
    # GSE2 stores integer counts and calib (MiniSEED cannot store calib)
    tr = Trace(np.arange(-500, 500, dtype=np.int32), header={"sampling_rate": 1000.0})
    tr.stats.calib = calib
    p = tmp_path / "c.gse2"
    tr.write(str(p), format="GSE2")
    return p


def test_gse2_counts_with_matching_calib_become_volts(tmp_path):
    p = _gse2(tmp_path, 2.5e-4)
    (tmp_path / "c.gse2.json").write_text(json.dumps({"adc_step_v": 2.5e-4}))
    back = read_ae(p)
    tr = back.data[0]
    assert tr.data.dtype == np.float64 and tr.stats.calib == 1.0
    np.testing.assert_array_equal(tr.data, np.arange(-500, 500) * 2.5e-4)


def test_sidecar_step_disagreeing_with_calib_is_refused(tmp_path):
    p = _gse2(tmp_path, 2.5e-4)
    (tmp_path / "c.gse2.json").write_text(json.dumps({"adc_step_v": LSB_V}))
    with pytest.raises(FormatError, match=r"c\.gse2\.json.*'adc_step_v' = 0\.000152587890625 V "
                                          r"disagrees with stats\.calib = 0\.00025"):
        read_ae(p)


@pytest.mark.parametrize("value, match", [
    ("0", r"'adc_step_v' \(ADC step\) must be > 0 V, got 0"),
    ("-1.5e-4", r"'adc_step_v' \(ADC step\) must be > 0 V, got -0\.00015"),
    ("NaN", r"'adc_step_v' must be finite, got nan"),
    ("Infinity", r"'adc_step_v' must be finite, got inf"),
    ("true", r"'adc_step_v' \(ADC step of the integer-coded samples \[V\]\) must be int or "
             r"float, got True"),
    ('"1e-4"', r"'adc_step_v' .* must be int or float, got '1e-4'"),
])
def test_bad_sidecar_step_is_a_format_error(vlab_run, tmp_path, value, match):
    p = tmp_path / "b.mseed"
    write_ae(vlab_run, p)
    car = tmp_path / "b.mseed.json"
    text = car.read_text()
    assert '"adc_step_v": 0.000152587890625' in text
    car.write_text(text.replace('"adc_step_v": 0.000152587890625', f'"adc_step_v": {value}'))
    with pytest.raises(FormatError, match=r"b\.mseed\.json.*" + match):
        read_ae(p)


def test_bad_sidecar_dtype_is_a_format_error(vlab_run, tmp_path):
    p = tmp_path / "t.mseed"
    write_ae(vlab_run, p)
    car = tmp_path / "t.mseed.json"
    car.write_text(car.read_text().replace('"float32"', '"int8"'))
    with pytest.raises(FormatError, match=r"t\.mseed\.json.*'adc_float_dtype' must be one of "
                                          r"\('float32', 'float64'\), got 'int8'"):
        read_ae(p)


@pytest.mark.parametrize("step", [0.0, -1e-4, float("nan"), float("inf"), True, "1e-4"])
def test_bad_metadata_step_refused_by_the_writer(rng, tmp_path, step):
    rec = _counts_stream(rng, LSB_V)
    rec.meta["adc_step_v"] = step
    with pytest.raises(InputError, match=r"write_ae: meta\['adc_step_v'\] \(ADC step\) must be "
                                         r"a finite step > 0 V, got"):
        write_ae(rec, tmp_path / "x.mseed")


def test_records_overlapping_in_time_on_one_channel_round_trip(rng, tmp_path):
    # a record's pre-trigger samples may precede the end of the previous record: pieces
    # of split records could not be told apart, so each trace is one record
    trs = []
    for k, start in enumerate((0, 12_000, 24_100)):  # overlaps of 4384 and 4284 samples
        c = np.round(rng.normal(0, 40, 16384)) + 0.0
        trs.append(Trace((c * LSB_V).astype(np.float32), header={
            "network": "AE", "station": "S1", "channel": "HHZ", "sampling_rate": 10e6,
            "starttime": UTCDateTime(ns=T0_NS + start * 100)}))
    rec = AEHits(Stream(trs), {"adc_step_v": LSB_V})
    p = tmp_path / "o.mseed"
    write_ae(rec, p)
    assert len(obspy.read(str(p), headonly=True)) == 3  # not split
    back = read_ae(p)
    for a, b in zip(rec.data, back.data):
        assert a.stats.starttime.ns == b.stats.starttime.ns
        np.testing.assert_array_equal(_bits(b.data), _bits(a.data))


def test_trace_longer_than_a_record_is_split_and_joined(rng, tmp_path):
    # ~1.3 MB of STEIM2 frames: more than the longest record (1 MiB)
    c = np.round(rng.normal(0, 200, 1_100_000)) + 0.0
    tr = Trace(c * 2.5e-4, header={"station": "S1", "network": "AE", "channel": "HHZ",
                                   "sampling_rate": 10e6, "starttime": UTCDateTime(ns=T0_NS)})
    p = tmp_path / "long.mseed"
    write_ae(AEHits(Stream([tr]), {"adc_step_v": 2.5e-4}), p)
    assert len(obspy.read(str(p), headonly=True)) > 1
    back = read_ae(p)
    assert len(back.data) == 1
    np.testing.assert_array_equal(_bits(back.data[0].data), _bits(tr.data))
