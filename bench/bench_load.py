"""Load throughput of the lab-file readers (a benchmark script, not a test).

Writes N actuator records (20,000 samples each) as CSV and as TDMS, and one MiniSEED AE
run of 250 hits x 4 channels x 16,384 samples (+ side-car), into a temporary folder, then
times loading them with `labdata.io` (QC included unless ``--no-qc``) and prints MB/s
for CSV and TDMS and hits/s for MiniSEED. Best of ``--repeat`` runs.

    python bench/bench_load.py [--records 20] [--samples 20000] [--hits 250] [--no-qc]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from obspy import Stream, Trace, UTCDateTime

from labdata.io import read_actuator, read_ae, write_actuator, write_ae
from labdata.records import ActuatorRecord, AEHits


def actuator_record(rng, n, k):
    fs = 2000.0
    t = np.arange(n) / fs
    f = (4.5, 7.0, 14.0, 17.0, 19.0)[k % 5]
    x = np.round(1.5 * np.sin(2 * np.pi * f * t) / 5e-4) * 5e-4 + rng.normal(0, 1e-3, n)
    F = 15 + 2 * np.sin(2 * np.pi * f * t + 0.3) + rng.normal(0, 0.01, n)
    return ActuatorRecord(pd.DataFrame({"time_s": t, "displacement_mm": x, "force_kN": F}),
                          {"element": "spring", "rings": 6, "frequency_hz": f,
                           "amplitude_mm": 1.5, "preload_kn": 15.0, "sample_rate_hz": fs})


def ae_run(rng, hits, npts):
    t0 = UTCDateTime(2026, 12, 13).ns
    trs = []
    for h in range(hits):
        for c in range(4):
            x = rng.normal(0, 0.01, npts).astype(np.float32)
            trs.append(Trace(x, header={"network": "AE", "station": f"S{c + 1}",
                                        "channel": "HHZ", "sampling_rate": 10e6,
                                        "starttime": UTCDateTime(ns=t0 + h * 3_000_000
                                                                 + c * 1_700)}))
    return AEHits(Stream(trs), {"gain_db": 20.0, "trigger_v": 0.05,
                                "sensor": "P-wave 1.14 MHz", "pretrigger_samples": 4096})


def best_time(fn, repeat):
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=int, default=20)
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--hits", type=int, default=250)
    ap.add_argument("--ae-samples", type=int, default=16384)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-qc", action="store_true")
    a = ap.parse_args(argv)
    qc = not a.no_qc
    rng = np.random.default_rng(2026)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        recs = [actuator_record(rng, a.samples, k) for k in range(a.records)]
        for fmt in ("csv", "tdms"):
            paths = [write_actuator(r, d / f"a{k:03d}.{fmt}") for k, r in enumerate(recs)]
            mb = sum(Path(p).stat().st_size for p in paths) / 1e6
            dt = best_time(lambda: [read_actuator(p, qc=qc) for p in paths], a.repeat)
            print(f"{fmt.upper():5s} actuator: {a.records} records x {a.samples} samples, "
                  f"{mb:7.1f} MB in {dt:6.3f} s -> {mb / dt:7.1f} MB/s "
                  f"({a.records / dt:6.1f} records/s)")
        p = d / "run.mseed"
        write_ae(ae_run(rng, a.hits, a.ae_samples), p)
        mb = p.stat().st_size / 1e6
        dt = best_time(lambda: read_ae(p, qc=qc), a.repeat)
        print(f"MSEED AE run: {a.hits} hits x 4 channels x {a.ae_samples} samples, {mb:7.1f} MB "
              f"in {dt:6.3f} s -> {a.hits / dt:7.1f} hits/s ({mb / dt:7.1f} MB/s)")
    print(f"(QC {'on' if qc else 'off'}; best of {a.repeat})")


if __name__ == "__main__":
    main()
