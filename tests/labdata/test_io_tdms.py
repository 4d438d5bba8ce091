"""TDMS files via npTDMS: bitrock's layout round trip and an NI-style file."""
import numpy as np
import pandas as pd
import pytest
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

from labdata.errors import FormatError
from labdata.io import load, read_actuator, write_actuator
from labdata.records import ActuatorRecord


def _rec(rng, n=400):
    t = np.arange(n) / 2000.0
    df = pd.DataFrame({"time_s": t, "displacement_mm": np.sin(2 * np.pi * 19 * t),
                       "force_kN": rng.normal(15, 1, n), "velocity_mm_s": rng.normal(0, 1, n)})
    return ActuatorRecord(df, {"element": "spring", "rings": 6, "frequency_hz": 19.0,
                               "amplitude_mm": 1.0, "preload_kn": 15.0, "sample_rate_hz": 2000.0,
                               "batch": "07", "extra": [1, 2], "none": None})


@pytest.mark.parametrize("units", [None, {"force": "lbf", "displacement": "in"}])
def test_round_trip(tmp_path, rng, units):
    rec = _rec(rng)
    p = write_actuator(rec, tmp_path / "a.tdms", units=units)
    back = read_actuator(p)
    pd.testing.assert_frame_equal(back.data, rec.data, rtol=1e-13)
    assert back.meta == rec.meta
    assert back.provenance["format"] == "tdms"
    assert load(p).kind == "actuator"


def test_ni_style_file_unit_string_and_wf_increment(tmp_path):
    """Plain channel names, units in unit_string, time only as wf_increment; metadata in
    root and group properties (group wins)."""
    n, dt = 300, 1 / 500.0
    x = np.linspace(0, 1, n)
    p = tmp_path / "ni.tdms"
    with TdmsWriter(p) as w:
        w.write_segment([
            RootObject({"name": "rig", "element": "rubber", "operator": "jb"}),
            GroupObject("Test 1", {"preload_lbf": 1000.0, "frequency_hz": 4.5, "element": "R2"}),
            ChannelObject("Test 1", "Position", x, {"unit_string": "in", "wf_increment": dt,
                                                    "wf_start_offset": 0.0}),
            ChannelObject("Test 1", "Load Cell", 2 * x, {"unit_string": "N", "wf_increment": dt}),
        ])
    rec = read_actuator(p, qc=False)
    np.testing.assert_allclose(rec.data["time_s"], np.arange(n) * dt, rtol=1e-15)
    np.testing.assert_allclose(rec.data["displacement_mm"], x * 25.4, rtol=1e-15)
    np.testing.assert_allclose(rec.data["force_kN"], 2 * x / 1000, rtol=1e-15)
    assert rec.meta["preload_kn"] == pytest.approx(4.4482216152605, rel=1e-15)
    assert rec.meta["element"] == "R2" and rec.meta["operator"] == "jb"
    assert rec.meta["sample_rate_hz"] == pytest.approx(500.0)


def test_truncated_tdms(tmp_path, rng):
    p = write_actuator(_rec(rng), tmp_path / "a.tdms")
    raw = p.read_bytes() if hasattr(p, "read_bytes") else open(p, "rb").read()
    q = tmp_path / "t.tdms"
    q.write_bytes(raw[: len(raw) // 3])
    with pytest.raises(FormatError, match=r"t\.tdms(, channel .actuator.)?: (corrupt or "
                                          r"truncated|channels of unequal length.*truncated)"):
        read_actuator(q)


def test_garbage_tdms(tmp_path):
    q = tmp_path / "g.tdms"
    q.write_bytes(b"\x00\x01garbage" * 10)
    with pytest.raises(FormatError, match=r"g\.tdms: not a TDMS file"):
        read_actuator(q)


def test_unit_string_conflict(tmp_path):
    p = tmp_path / "c.tdms"
    with TdmsWriter(p) as w:
        w.write_segment([GroupObject("g"), ChannelObject("g", "force_kN", np.ones(5),
                                                         {"unit_string": "lbf",
                                                          "wf_increment": 0.1}),
                         ChannelObject("g", "displacement_mm", np.ones(5), {})])
    with pytest.raises(FormatError, match=r"channel 'force_kN'.*unit_string is 'lbf'"):
        read_actuator(p)


def test_unequal_channels(tmp_path):
    p = tmp_path / "u.tdms"
    with TdmsWriter(p) as w:
        w.write_segment([GroupObject("g"),
                         ChannelObject("g", "force_kN", np.ones(5), {"wf_increment": 0.1}),
                         ChannelObject("g", "displacement_mm", np.ones(4), {})])
    with pytest.raises(FormatError, match=r"channels of unequal length"):
        read_actuator(p)


def test_no_time_base(tmp_path):
    p = tmp_path / "n.tdms"
    with TdmsWriter(p) as w:
        w.write_segment([GroupObject("g"), ChannelObject("g", "force_kN", np.ones(5), {}),
                         ChannelObject("g", "displacement_mm", np.ones(5), {})])
    with pytest.raises(FormatError, match=r"no time channel and no wf_increment"):
        read_actuator(p)


def test_datetime_time_channel(tmp_path):
    p = tmp_path / "dt.tdms"
    stamps = np.datetime64("2026-12-13T10:00:00") + np.arange(5) * np.timedelta64(2, "ms")
    with TdmsWriter(p) as w:
        w.write_segment([GroupObject("g"), ChannelObject("g", "Time", stamps, {}),
                         ChannelObject("g", "force_kN", np.ones(5), {}),
                         ChannelObject("g", "displacement_mm", np.ones(5), {})])
    rec = read_actuator(p, qc=False)
    np.testing.assert_allclose(rec.data["time_s"], np.arange(5) * 0.002, rtol=1e-12)


def test_zero_wf_increment(tmp_path):
    p = tmp_path / "z.tdms"
    with TdmsWriter(p) as w:
        w.write_segment([GroupObject("g"),
                         ChannelObject("g", "force_kN", np.ones(5), {"wf_increment": 0.0}),
                         ChannelObject("g", "displacement_mm", np.ones(5), {})])
    with pytest.raises(FormatError, match=r"channel 'force_kN': wf_increment = 0.0 s is not"):
        read_actuator(p)


def test_binary_formats_from_buffers(tmp_path, rng):
    """Readers take open files / bytes too; the format is sniffed from the content."""
    import io

    from labdata.io import read_sieve, write_sieve
    from labdata.records import SieveResult
    rec = _rec(rng)
    raw = open(write_actuator(rec, tmp_path / "a.tdms"), "rb").read()
    back = read_actuator(io.BytesIO(raw), qc=False)
    pd.testing.assert_frame_equal(back.data, rec.data)
    assert back.provenance["format"] == "tdms"
    s = SieveResult(pd.DataFrame({"aperture_um": [75.0, 0.0], "retained_g": [1.0, 2.0]}), {})
    raw = open(write_sieve(s, tmp_path / "s.xlsx"), "rb").read()
    assert read_sieve(io.BytesIO(raw), qc=False).provenance["format"] == "xlsx"
