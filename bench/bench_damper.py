"""Throughput of `damper.analysis.analyze_record`: records of 20,000 samples per second.

Generates virtual-lab records (30 dB SNR, offsets, drift, 14-bit DAQ) of exactly 20,000
samples at 2 kHz over the five drive frequencies, then times the full per-record analysis
(conditioning, four estimators with intervals, diagnostics) on one core. Prints records/s
with and without the diagnostics, and the ratio to the 100 records/s target.

Run: ``OMP_NUM_THREADS=1 python bench/bench_damper.py [--records N]``
"""
from __future__ import annotations

import argparse
import os
import time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")  # one core, as the target says

import numpy as np  # noqa: E402

from damper.analysis import analyze_record  # noqa: E402
from labdata.virtuallab.actuator import LinearElement, Rig, simulate_actuator_test  # noqa: E402

TARGET_PER_S = 100.0
SAMPLES = 20_000


def make_records(n, seed=0):
    rng = np.random.default_rng(seed)
    freqs = (4.5, 7.0, 14.0, 17.0, 19.0)
    recs = []
    for i in range(n):
        f = freqs[i % len(freqs)]
        rig = Rig(startup_cycles=2.0)
        # n_cycles so that ramp + cycles span 20,000 samples at 2 kHz (10 s)
        n_cycles = int(np.floor(10.0 * f - rig.startup_cycles))
        rec, _ = simulate_actuator_test(LinearElement(7.5, 11.7), f, 1.0, 5.0, rig=rig, rng=rng,
                                        n_cycles=n_cycles)
        rec.data = rec.data.iloc[:SAMPLES]
        recs.append(rec)
    return recs


def run(records, **kwargs):
    analyze_record(records[0], **kwargs)  # warm-up (imports, caches)
    t0 = time.perf_counter()
    for r in records:
        analyze_record(r, **kwargs)
    return len(records) / (time.perf_counter() - t0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--records", type=int, default=100)
    args = p.parse_args(argv)
    recs = make_records(args.records)
    n = len(recs[0].data)
    full = run(recs)
    bare = run(recs, diagnostics=False)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"records: {len(recs)} x {n} samples, one core; machine load average {load:.1f} "
          "(a loaded machine measures lower)")
    print(f"full analysis (4 estimators + diagnostics): {full:8.1f} records/s "
          f"({full / TARGET_PER_S:.2f} x target {TARGET_PER_S:g}/s)")
    print(f"estimators only (no diagnostics):           {bare:8.1f} records/s "
          f"({bare / TARGET_PER_S:.2f} x target)")


if __name__ == "__main__":
    main()
