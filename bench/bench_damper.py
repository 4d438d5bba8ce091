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
QUIET_REF_S = 1e-4  # np.cos of 20,000 float64 on an unloaded x86-64 core (assumption)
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
    import timeit
    ref = timeit.timeit(lambda: np.cos(np.arange(20_000.0)), number=200) / 200
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"records: {len(recs)} x {n} samples, one core; machine load average {load:.1f}, "
          f"np.cos on 20,000 values {ref * 1e3:.3f} ms (a quiet modern core: ~0.1 ms)")
    print(f"full analysis (4 estimators + diagnostics): {full:8.1f} records/s "
          f"({full / TARGET_PER_S:.2f} x target {TARGET_PER_S:g}/s)")
    print(f"estimators only (no diagnostics):           {bare:8.1f} records/s "
          f"({bare / TARGET_PER_S:.2f} x target)")
    # A shared machine slows every numpy kernel alike; express the cost in units of the
    # reference kernel so that runs on loaded and quiet machines can be compared.
    units = 1.0 / (full * ref)
    print(f"cost per record: {units:.0f} x the np.cos reference; on a core where that "
          f"reference takes {QUIET_REF_S * 1e3:.1f} ms this is about "
          f"{1.0 / (units * QUIET_REF_S):.0f} records/s (an estimate, not a measurement)")


if __name__ == "__main__":
    main()
