"""Variable-length triggered records (Vallen-style): grouped by length, never padded."""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from obspy import Stream, Trace

from acoustic.analysis import AEConfig, analyse_run
from acoustic.conditioning import condition_stream
from acoustic.stack import stack_records, stack_stream
from labdata.errors import InputError
from labdata.records import AEHits
from labdata.virtuallab import ae


@pytest.fixture(scope="module")
def vrun():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(21), 1.5, event_rate_per_s=40,
                                    variable_length=True)
    return rec, truth, analyse_run(rec)


def test_the_virtual_lab_writes_records_whose_length_follows_the_hit(vrun):
    rec, truth, res = vrun
    n = np.array([tr.stats.npts for tr in rec.data])
    assert n.min() >= ae.MIN_RECORD_SAMPLES and n.max() <= ae.RECORD_SAMPLES
    assert len(set(n.tolist())) > 10
    assert res.summary["variable_length"] and res.summary["record_samples_min"] == n.min()
    assert res.summary["hits"] > 20 and res.summary["events"] > 5


def test_hit_amplitude_and_energy_match_a_direct_computation_on_each_record(vrun):
    """Each hit against its own record alone, conditioned trace by trace by obspy."""
    rec, _, res = vrun
    cfg = AEConfig()
    g = rec.meta["gain_db"]
    fs = 10e6
    pdt = int(round(cfg.pdt_s * fs))
    sig = dict(zip(res.noise["channel"], res.noise["noise_rms_measure_V"]))
    h = res.hits
    assert len(h) > 20
    for row, grp in h.groupby("row"):
        tr = condition_stream(Stream([rec.data[int(row)]]), g, cfg.measure_band_hz)[0]
        v = tr.data
        assert tr.stats.npts == rec.data[int(row)].stats.npts
        for _, x in grp.iterrows():
            w0, w1 = int(x.window_start_sample), int(x.window_end_sample)
            amp = np.max(np.abs(v[w0:min(w1, int(x.peak_sample) + pdt + 1)]))
            e = np.sum(v[w0:w1] ** 2) / fs - sig[x.channel] ** 2 * (w1 - w0) / fs
            assert 20 * np.log10(x.amplitude_V / amp) == pytest.approx(0, abs=0.1)
            assert x.energy_V2s == pytest.approx(e, rel=0.01)


def test_cropping_a_record_leaves_the_hits_far_from_its_end_unchanged():
    rec, _ = ae.simulate_ae_run(np.random.default_rng(5), 1.0, event_rate_per_s=40)
    full = analyse_run(rec)
    cut = AEHits(rec.data.copy(), dict(rec.meta), rec.source)
    keep = 12000
    for tr in cut.data[::3]:
        tr.data = tr.data[:keep]
    res = analyse_run(cut)
    assert res.summary["variable_length"]
    # hits that end well before the cut (filter edge 1000 samples + HDT 2000)
    a = full.hits[full.hits.window_end_sample < keep - 3000].set_index(["row", "start_sample"])
    b = res.hits.set_index(["row", "start_sample"])
    common = a.index.intersection(b.index)
    assert len(common) >= 0.9 * len(a) and len(common) > 10
    np.testing.assert_allclose(b.loc[common, "amplitude_dB"], a.loc[common, "amplitude_dB"],
                               atol=0.1)
    np.testing.assert_allclose(b.loc[common, "energy_V2s"], a.loc[common, "energy_V2s"],
                               rtol=0.01)


def test_memory_follows_the_samples_not_the_longest_record_times_the_count():
    rng = np.random.default_rng(0)
    lens = [200_000] + [5_000 + 7 * i for i in range(60)]
    trs = []
    for i, m in enumerate(lens):
        tr = Trace(rng.normal(0, 1e-3, m).astype(np.float32))
        tr.stats.sampling_rate = 10e6
        tr.stats.station = f"S{i % 4 + 1}"
        trs.append(tr)
    samples = sum(lens)
    padded = len(lens) * max(lens) * 8
    tracemalloc.start()
    g = stack_records(Stream(trs))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert sum(st.data.nbytes for _, st in g.groups) == samples * 8
    assert peak < 2.5 * samples * 8 < 0.2 * padded
    assert sorted(np.concatenate([r for r, _ in g.groups]).tolist()) == list(range(len(lens)))
    for rows, st in g.groups:
        for r, x in zip(rows, st.data):
            np.testing.assert_array_equal(x, trs[r].data)
    with pytest.raises(InputError, match="different lengths"):
        stack_stream(Stream(trs))


def test_a_variable_length_run_survives_the_miniseed_round_trip(vrun, tmp_path):
    from labdata.io import read_ae, write_ae
    rec, _, res = vrun
    write_ae(rec, tmp_path / "v.mseed")
    back = read_ae(tmp_path / "v.mseed")
    assert [tr.stats.npts for tr in back.data] == [tr.stats.npts for tr in rec.data]
    r2 = analyse_run(back)
    np.testing.assert_array_equal(r2.hits["arrival_ns"], res.hits["arrival_ns"])
    np.testing.assert_allclose(r2.hits["energy_V2s"], res.hits["energy_V2s"], rtol=1e-12)


def test_the_waveform_figure_draws_each_record_at_its_own_length(vrun):
    import matplotlib
    matplotlib.use("Agg")
    from acoustic.figures import plot_waveform_with_picks
    rec, _, res = vrun
    rows = res.hits["row"].unique()
    lens = {int(r): rec.data[int(r)].stats.npts for r in rows}
    short, long_ = min(lens, key=lens.get), max(lens, key=lens.get)
    assert lens[short] < lens[long_]
    for r in (short, long_):
        fig = plot_waveform_with_picks(rec.data[r], res.hits[res.hits.row == r])
        x = fig.axes[0].lines[0].get_xdata()
        assert len(x) == lens[r] and x[-1] == pytest.approx((lens[r] - 1) / 10.0)  # us
