"""bitrock acoustic on a Vallen pair: its features against the pridb's, hit by hit.

The pridb's hit features are computed here with vallenae's own feature functions
(`vallenae.features`: peak amplitude, energy = sum v^2 / fs, counts) on each hit's window
of the record conditioned trace by trace by obspy (measurement band, gain removed): an
independent implementation of the same definitions. bitrock's energy subtracts the noise
floor's share, sigma^2 n dt, so its ratio to vallenae's is 1 - sigma^2 n / sum v^2.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from obspy import Stream

from acoustic.analysis import AEConfig, analyse_run
from acoustic.conditioning import condition_stream
from labdata.io.vallen import write_vallen
from labdata.virtuallab import ae

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    import vallenae.features as vf
    rec, _ = ae.simulate_ae_run(np.random.default_rng(33), 0.8, event_rate_per_s=40,
                                variable_length=True)
    res = analyse_run(rec)
    cfg, g, fs = AEConfig(), rec.meta["gain_db"], 10e6
    rows, expect = [], []
    sig = dict(zip(res.noise["channel"], res.noise["noise_rms_measure_V"]))
    for row, grp in res.hits.groupby("row"):
        v = condition_stream(Stream([rec.data[int(row)]]), g, cfg.measure_band_hz)[0].data
        for _, h in grp.iterrows():
            w0, w1 = int(h.window_start_sample), int(h.window_end_sample)
            pdt = int(round(cfg.pdt_s * fs))
            amp = vf.peak_amplitude(v[w0:min(w1, int(h.peak_sample) + pdt + 1)])
            e_eu = vf.energy(v[w0:w1], int(fs))
            rows.append({"channel": h.channel, "row": int(row),
                         "time_ns": int(h.first_crossing_ns), "amplitude_V": float(amp),
                         "energy_V2s": e_eu * 1e-14, "duration_s": h.duration_s,
                         "rise_time_s": h.rise_time_s,
                         "counts": vf.counts(v[int(h.start_sample):int(h.end_sample) + 1],
                                             h.threshold_V),
                         "threshold_V": h.threshold_V, "rms_V": vf.rms(v[w0:w1])})
            expect.append(((h.channel.replace("AE.S", "VA.CH0"), int(h.first_crossing_ns)),
                           1 - sig[h.channel] ** 2 * (w1 - w0) / fs / (e_eu * 1e-14)))
    d = tmp_path_factory.mktemp("vallen")
    tra, _ = write_vallen(rec, d / "run", hits=pd.DataFrame(rows), compression=True)
    return tra, res, dict(expect)


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "reports.cli", "acoustic", *args],
                          capture_output=True, text=True, env=env, timeout=300)


def test_bitrock_acoustic_reports_its_features_against_the_pridb(pair):
    tra, res, expect = pair
    r = _cli("--json", "--hits", "--gain-db", "20", str(tra))
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)["runs"][0]
    c = run["acquisition_comparison"]
    n = res.summary["hits"]
    assert n > 20 and c["pairs"] == n
    assert c["unmatched_acquisition"] == 0 and c["unmatched_bitrock"] == 0
    p = pd.DataFrame(run["acquisition_pairs"]).sort_values("time_ns")
    assert np.all(np.abs(p["d_amplitude_dB"]) < 0.1)
    # energy: ours / vallenae's = 1 - noise share, within 1 %
    exp = np.array([expect[(ch, t)] for ch, t in zip(p["channel"], p["time_ns"])])
    np.testing.assert_allclose(p["energy_ratio"], exp, rtol=0.01)
    assert (exp < 1).all() and exp.min() > 0.3
    # counts: vallenae counts the measurement band, bitrock the detection band
    assert (p["d_counts"].abs() <= 0.2 * p["counts"] + 3).all()
    assert c["median_abs_d_counts"] <= 1


def test_the_text_output_names_the_comparison(pair):
    tra, _, _ = pair
    r = _cli("--gain-db", "20", str(tra))
    assert r.returncode == 0, r.stderr
    assert "vs the acquisition's hits" in r.stdout and "median |d amplitude|" in r.stdout
