"""Throughput of `damper.analysis.analyze_record`: records of 20,000 samples per second.

Generates virtual-lab records (30 dB SNR, offsets, drift, 14-bit DAQ) of exactly 20,000
samples at 2 kHz over the five drive frequencies, then times the full per-record analysis
(conditioning, four estimators with intervals, diagnostics) on one core. Loading is not
timed (the records are in memory). Prints records/s with and without the diagnostics, and
the ratio to the 100 records/s target, by wall clock and by the process's CPU time (on a
shared, loaded machine the CPU-time figure is the steadier one).

``--baseline DIR`` also times another copy of the ``damper`` package (``DIR/damper``, for
example the last commit's, see below), imported under another name and run record by record
alternately with the working tree's in the same process, so that both see the same machine
load; it prints the speed ratio and the largest relative difference of the record rows'
numbers between the two.

Run: ``OMP_NUM_THREADS=1 python bench/bench_damper.py [--records N] [--repeat R]``

Baseline: ``mkdir -p /tmp/base/damper && for f in $(git ls-files damper); do
git show HEAD:$f > /tmp/base/$f; done`` then ``--baseline /tmp/base``.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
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


def _load_baseline(folder):
    """``folder/damper`` imported as the package ``damper_baseline``."""
    init = Path(folder) / "damper" / "__init__.py"
    if not init.is_file():
        sys.exit(f"--baseline {folder}: no damper/__init__.py there")
    spec = importlib.util.spec_from_file_location("damper_baseline", init,
                                                  submodule_search_locations=[str(init.parent)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["damper_baseline"] = mod
    spec.loader.exec_module(mod)
    return importlib.import_module("damper_baseline.analysis").analyze_record


def run(records, fn=analyze_record, **kwargs):
    """(records/s by wall clock, records/s by CPU time)."""
    fn(records[0], **kwargs)  # warm-up (imports, caches, compilation)
    t0, c0 = time.perf_counter(), time.process_time()
    for r in records:
        fn(r, **kwargs)
    return (len(records) / (time.perf_counter() - t0),
            len(records) / (time.process_time() - c0))


def run_pair(records, fns, **kwargs):
    """CPU seconds per record and function, the functions alternating record by record."""
    for fn in fns:
        fn(records[0], **kwargs)
    spent = np.zeros((len(records), len(fns)))
    for i, r in enumerate(records):
        order = range(len(fns)) if i % 2 == 0 else reversed(range(len(fns)))
        for j in order:
            c0 = time.process_time()
            fns[j](r, **kwargs)
            spent[i, j] = time.process_time() - c0
    return spent


def _row_difference(records, new, old):
    """Largest relative difference of the numeric row entries both rows hold, over the
    records."""
    worst = 0.0
    for r in records:
        a, b = new(r).row(), old(r).row()
        for k, v in a.items():
            if k in b and isinstance(v, (float, np.floating)) and np.isfinite(v) and v != 0:
                worst = max(worst, abs(float(b[k]) - v) / abs(v))
    return worst


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--records", type=int, default=100)
    p.add_argument("--repeat", type=int, default=1, help="timing repeats; the best is kept")
    p.add_argument("--baseline", help="folder holding another damper/ to compare with")
    args = p.parse_args(argv)
    recs = make_records(args.records)
    n = len(recs[0].data)
    full = max((run(recs) for _ in range(args.repeat)), key=lambda t: t[1])
    bare = max((run(recs, diagnostics=False) for _ in range(args.repeat)), key=lambda t: t[1])
    load = open("/proc/loadavg").read().split()[:3] if os.path.exists("/proc/loadavg") \
        else ["nan"]
    print(f"records: {len(recs)} x {n} samples, one core; load average {' '.join(load)} "
          "(a loaded machine measures lower; CPU-time figures are steadier)")
    for label, (wall, cpu) in (("full analysis (4 estimators + diagnostics):", full),
                               ("estimators only (no diagnostics):          ", bare)):
        print(f"{label} {wall:8.1f} records/s ({wall / TARGET_PER_S:.2f} x target "
              f"{TARGET_PER_S:g}/s); by CPU time {cpu:8.1f} records/s")
    if args.baseline:
        old = _load_baseline(args.baseline)
        for label, kw in (("full analysis", {}), ("estimators only", {"diagnostics": False})):
            spent = np.concatenate([run_pair(recs, (analyze_record, old), **kw)
                                    for _ in range(args.repeat)])
            new_s, old_s = spent.sum(axis=0)
            # (the median of the per-record ratios shrugs off a burst of load on a few records)
            print(f"{label}: working tree {len(spent) / new_s:8.1f} records/s, baseline "
                  f"{len(spent) / old_s:8.1f} records/s (CPU time, interleaved): speed-up "
                  f"{old_s / new_s:.2f} x (median per record "
                  f"{np.median(spent[:, 1] / spent[:, 0]):.2f} x)")
        print(f"largest relative difference of the record rows' numbers vs the baseline: "
              f"{_row_difference(recs[:20], analyze_record, old):.2e}")


if __name__ == "__main__":
    main()
