"""Vallen .tradb/.pridb through vallenae: files written with vallenae's own writers."""
from __future__ import annotations

import numpy as np
import pytest

from labdata.errors import FormatError, InputError
from labdata.io import load
from labdata.io.vallen import read_vallen, read_vallen_hits, write_vallen
from labdata.virtuallab import ae


@pytest.fixture(scope="module")
def vrun():
    return ae.simulate_ae_run(np.random.default_rng(21), 0.6, event_rate_per_s=40,
                              variable_length=True)[0]


@pytest.mark.parametrize("flac", [False, True])
def test_a_variable_length_run_round_trips_bit_for_bit_with_exact_times(vrun, tmp_path, flac):
    tra, pri = write_vallen(vrun, tmp_path / "run", compression=flac,
                            labels=[(0.1, "start"), (0.3, "pencil lead")])
    back = load(tra)
    assert back.kind == "ae" and back.provenance["format"] == "vallen"
    assert len(back.data) == len(vrun.data)
    assert back.meta["run_start_ns"] == vrun.meta["run_start_ns"] == ae.RUN_EPOCH.ns
    for a, b in zip(vrun.data, back.data):
        assert b.id == f"VA.CH0{a.stats.station[1]}..HHZ"
        assert b.stats.ae.record_start_ns == a.stats.ae.record_start_ns   # exact ns
        assert b.stats.npts == a.stats.npts
        np.testing.assert_array_equal(b.data, a.data.astype(np.float64))
    assert [x["text"] for x in back.meta["vallen_labels"]] == ["start", "pencil lead"]
    assert back.meta["vallen_labels"][1]["time_ns"] == 300_000_000
    codes = {q.code for q in back.qc}
    assert "calibration_missing" in codes and "time_zone" in codes
    # the .pridb opens the same pair
    assert len(load(pri).data) == len(vrun.data)


def test_a_tradb_written_directly_with_vallenae(tmp_path):
    """Two records of different lengths at 5 MHz, times in 100 ns ticks: by hand."""
    from vallenae.io import TraDatabase, TraRecord
    p = tmp_path / "hand.tradb"
    TraDatabase.create(str(p))
    step_mv = 0.0305    # 1 count = 30.5 uV
    with TraDatabase(str(p), mode="rw") as db:
        with db.connection() as con:
            con.execute('INSERT INTO tr_params (ID, SetupID, Chan, "ADC_µV", TR_mV) '
                        "VALUES (1, 1, 3, 30.5, ?)", (step_mv,))
        for trai, (t, n) in enumerate([(1.0000003, 1000), (2.5, 1400)], start=1):
            counts = (np.arange(n) % 200 - 100).astype(np.int16)
            db.write(TraRecord(time=t, channel=3, param_id=1, pretrigger=250, threshold=0.01,
                               samplerate=5_000_000, samples=n,
                               data=counts * step_mv * 1e-3, trai=trai))
    rec = read_vallen(p)
    a, b = rec.data
    assert (a.stats.npts, b.stats.npts) == (1000, 1400)
    assert a.stats.sampling_rate == 5e6 and a.id == "VA.CH03..HHZ"
    # Time 10,000,003 ticks of 100 ns, minus 250 samples of 200 ns
    assert a.stats.ae.record_start_ns == 1_000_000_300 - 50_000
    assert b.stats.ae.record_start_ns == 2_500_000_000 - 50_000
    np.testing.assert_allclose(a.data, (np.arange(1000) % 200 - 100) * step_mv * 1e-3,
                               rtol=1e-12)
    assert rec.meta["pretrigger_samples"] == 250 and rec.meta["run_start_ns"] == 0
    assert any(q.code == "no_absolute_time" for q in rec.qc)          # no pridb


def test_the_pridb_hits_come_back_with_units(vrun, tmp_path):
    import pandas as pd
    hits = pd.DataFrame({"channel": ["AE.S1..HHZ", "AE.S2..HHZ"], "row": [0, 1],
                         "time_ns": [104_762_800, 104_800_000], "amplitude_V": [0.01, 0.02],
                         "duration_s": [1e-4, 2e-4], "energy_V2s": [3e-9, 4e-9],
                         "rise_time_s": [1e-5, 2e-5], "counts": [12, 30],
                         "threshold_V": [1e-3, 1e-3], "rms_V": [1e-4, 1e-4]})
    write_vallen(vrun, tmp_path / "h", hits=hits)
    h = read_vallen_hits(tmp_path / "h.pridb")
    assert h["channel"].tolist() == ["VA.CH01..HHZ", "VA.CH02..HHZ"]
    assert h["time_ns"].tolist() == [104_762_800, 104_800_000]
    np.testing.assert_allclose(h["amplitude_V"], [0.01, 0.02], rtol=1e-6)
    np.testing.assert_allclose(h["amplitude_dB"], [80.0, 20 * np.log10(2e4)], atol=1e-4)
    np.testing.assert_allclose(h["energy_V2s"], [3e-9, 4e-9], rtol=1e-6)
    np.testing.assert_allclose(h["rise_time_s"], [1e-5, 2e-5], rtol=1e-6)
    assert h["counts"].tolist() == [12, 30] and h["trai"].tolist() == [1, 2]


def test_bad_vallen_input(tmp_path, vrun):
    bad = tmp_path / "x.tradb"
    bad.write_bytes(b"not a database at all")
    with pytest.raises(FormatError, match="no SQLite header"):
        load(bad)
    write_vallen(vrun, tmp_path / "only")
    (tmp_path / "only.tradb").unlink()
    with pytest.raises(FormatError, match="no .tradb beside it"):
        load(tmp_path / "only.pridb")
    write_vallen(vrun, tmp_path / "twice")
    with pytest.raises(InputError, match="exists; not overwritten"):
        write_vallen(vrun, tmp_path / "twice")
    noisy = type(vrun)(vrun.data.copy(), dict(vrun.meta), vrun.source)
    noisy.data[0].data = noisy.data[0].data + np.float32(1e-7)
    with pytest.raises(InputError, match="not int16 ADC counts"):
        write_vallen(noisy, tmp_path / "offgrid")


def test_a_folder_with_a_vallen_pair_gives_one_ae_record(vrun, tmp_path):
    from labdata.campaign import load_campaign
    write_vallen(vrun, tmp_path / "run")
    camp = load_campaign(tmp_path)
    ae_recs = [r for r in camp.records if r.kind == "ae"]
    assert len(ae_recs) == 1 and not camp.failures
    assert ae_recs[0].provenance["format"] == "vallen"
