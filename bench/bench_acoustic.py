"""Throughput of the AE pipeline on a full run: 250 records x 4 channels x 16,384 samples.

Run: ``python bench/bench_acoustic.py [--repeat N]``. Prints samples/s for the whole
`acoustic.analysis.analyse_run` and for its stages, one core (BLAS/numba threads pinned to
1 before numpy is imported), then for a run of Vallen-style variable-length records of the
same count. Target: the full run in under 1 s.
"""
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from acoustic.analysis import analyse_run
    from acoustic.conditioning import bandpass_sos, condition_stream, detrend_linear
    from acoustic.kernels import sos_zerophase_rows
    from acoustic.stack import stack_stream
    from labdata.virtuallab import ae

    t = time.perf_counter()
    rec, truth = ae.simulate_ae_run(np.random.default_rng(1), 12.0, event_rate_per_s=120,
                                    max_records=250)
    gen = time.perf_counter() - t
    n_tr = len(rec.data)
    samples = n_tr * rec.data[0].stats.npts
    print(f"run: {n_tr} traces ({n_tr // 4} records x 4 channels) x "
          f"{rec.data[0].stats.npts} samples = {samples / 1e6:.1f} M samples "
          f"(generated in {gen:.2f} s)")
    analyse_run(rec)                       # JIT warm-up (cached on disk after the first run)

    # CPU time of this (single-threaded) process is what one core spends; wall time on a
    # shared machine also counts other people's work.
    best = best_cpu = np.inf
    for _ in range(args.repeat):
        t, c = time.perf_counter(), time.process_time()
        res = analyse_run(rec)
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.process_time() - c)
    print(f"analyse_run: wall {best:.3f} s, CPU {best_cpu:.3f} s  -> "
          f"{samples / best_cpu / 1e6:.1f} M samples/s per core "
          f"({res.summary['hits']} hits, {res.summary['events']} events)  "
          f"target < 1 s: {'met' if best_cpu < 1.0 else 'NOT met'}")

    st = stack_stream(rec)
    t = time.perf_counter()
    flat = detrend_linear(st.data)
    t_det = time.perf_counter() - t
    sos = bandpass_sos(50e3, 300e3, 10e6)
    t = time.perf_counter()
    sos_zerophase_rows(sos, flat)
    t_filt = time.perf_counter() - t
    sub = rec.data[:40]
    t = time.perf_counter()
    condition_stream(sub, 20.0)
    t_obspy = (time.perf_counter() - t) * n_tr / len(sub)
    from acoustic.analysis import AEConfig
    from acoustic.conditioning import condition_stack, noise_floor
    from acoustic.features import hit_features
    from acoustic.hits import threshold_hits
    cfg = AEConfig()
    fs = st.sampling_rate_hz
    det = condition_stack(st.with_data(flat), 20.0, cfg.band_hz, detrend=False).data
    mea = condition_stack(st.with_data(flat), 20.0, cfg.measure_band_hz, detrend=False).data
    search = (1000, det.shape[1] - 1000)
    thr = 6 * np.median(noise_floor(det, (1000, 4500)))
    t = time.process_time()
    hits = threshold_hits(det, thr, fs, search=search)
    t_hits = time.process_time() - t
    t = time.process_time()
    hit_features(hits, det, mea, fs, st.start_ns, noise_floor(mea, (1000, 4500)),
                 search=search, pick_window_s=cfg.pick_window_s)
    t_feat = time.process_time() - t
    print(f"  detrend (stack):        {t_det:.3f} s")
    print(f"  band-pass (numba, 1x):  {t_filt:.3f} s   vs obspy per trace (est.): "
          f"{t_obspy:.3f} s  ({t_obspy / t_filt:.1f}x)")
    print(f"  threshold hits (CPU):   {t_hits:.3f} s   ({len(hits)} hits)")
    print(f"  hit features (CPU):     {t_feat:.3f} s")

    # Vallen-style records whose length follows the hit: grouped by length, not padded.
    vrec, _ = ae.simulate_ae_run(np.random.default_rng(1), 12.0, event_rate_per_s=120,
                                 max_records=250, variable_length=True)
    n_v = sum(tr.stats.npts for tr in vrec.data)
    lens = {tr.stats.npts for tr in vrec.data}
    analyse_run(vrec)
    best_v = np.inf
    for _ in range(args.repeat):
        c = time.process_time()
        res_v = analyse_run(vrec)
        best_v = min(best_v, time.process_time() - c)
    print(f"variable-length run: {len(vrec.data)} traces, {len(lens)} distinct lengths "
          f"({min(lens)}-{max(lens)} samples), {n_v / 1e6:.1f} M samples: CPU {best_v:.3f} s "
          f"({n_v / best_v / 1e6:.1f} M samples/s; {res_v.summary['hits']} hits)")


if __name__ == "__main__":
    main()
