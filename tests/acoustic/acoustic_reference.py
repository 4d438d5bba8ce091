"""Slow, obviously-correct references for the acoustic kernels (pure Python loops)."""
import math

import numpy as np


def sosfilt_py(sos, x):
    """Direct form II transposed cascade, one sample at a time."""
    y = [float(v) for v in x]
    for b0, b1, b2, _a0, a1, a2 in sos:
        z1 = z2 = 0.0
        for i, xi in enumerate(y):
            out = b0 * xi + z1
            z1 = b1 * xi - a1 * out + z2
            z2 = b2 * xi - a2 * out
            y[i] = out
    return np.array(y)


def zerophase_py(sos, x):
    return sosfilt_py(sos, sosfilt_py(sos, x)[::-1])[::-1]


def aic_py(x):
    """Maeda's AIC by explicit variances of both sides."""
    x = np.asarray(x, float)
    n = len(x)
    out = np.full(n, np.inf)
    for k in range(2, n - 1):
        v1, v2 = np.var(x[:k]), np.var(x[k:])
        out[k] = k * math.log(max(v1, 1e-300)) + (n - k) * math.log(max(v2, 1e-300))
    return out


def threshold_hits_py(x, thr, lo, hi, hdt, pdt, hlt, nsta=0, nlta=0, on=4.0, off=1.5):
    """The ASTM hit rules written out sample by sample (one record).

    Returns a list of (start, end, peak, counts, split, truncated).
    """
    hits = []
    state = None          # dict while inside a hit
    lock = lo
    split_next = 0

    def stalta(i):
        if nsta <= 0 or i < nlta:
            return None
        sta = sum(v * v for v in x[i + 1 - nsta:i + 1]) / nsta
        lta = sum(v * v for v in x[i + 1 - nlta:i + 1]) / nlta
        return sta, (sta / lta if lta > 0 else 0.0)

    i = lo
    while i < hi:
        v = x[i]
        a = abs(v)
        if state is None:
            ok = a >= thr and i >= lock
            if a >= thr and not ok:
                s = stalta(i)
                if s is not None and s[1] >= on and math.sqrt(2 * s[0]) >= 2 * thr:
                    ok, split_next = True, 1
            if ok:
                state = {"start": i, "last": i, "peak": i, "frozen": False, "armed": False,
                         "counts": 1 if (v >= thr and x[i - 1] < thr) else 0}
            i += 1
            continue
        s = stalta(i)
        if s is not None:
            if not state["armed"]:
                if s[1] < off:
                    state["armed"] = True
            elif s[1] >= on and math.sqrt(2 * s[0]) >= 2 * thr:
                hits.append((state["start"], state["last"], state["peak"], state["counts"],
                             split_next, 0))
                state, split_next, lock = None, 1, i
                continue
        if not state["frozen"]:
            if i - state["peak"] > pdt:
                state["frozen"] = True
            elif a > abs(x[state["peak"]]):
                state["peak"] = i
        if a >= thr:
            state["last"] = i
            if v >= thr and x[i - 1] < thr:
                state["counts"] += 1
        elif i - state["last"] > hdt:
            hits.append((state["start"], state["last"], state["peak"], state["counts"],
                         split_next, 0))
            lock = state["last"] + hdt + hlt
            state, split_next = None, 0
        i += 1
    if state is not None:
        hits.append((state["start"], state["last"], state["peak"], state["counts"],
                     split_next, 1))
    return hits


def analytic_py(x):
    """Analytic signal of one window, zero-padded to a fast FFT length (one FFT pair)."""
    import scipy.fft
    n = x.size
    nf = scipy.fft.next_fast_len(n)
    spec = scipy.fft.fft(x, nf)
    h = np.zeros(nf)
    h[0] = 1.0
    if nf % 2 == 0:
        h[nf // 2] = 1.0
        h[1:nf // 2] = 2.0
    else:
        h[1:(nf + 1) // 2] = 2.0
    return scipy.fft.ifft(spec * h)[:n]


def hit_features_py(hits, detect, measure, fs, record_start_ns, noise_rms_v, *, hdt_s=200e-6,
                    pdt_s=50e-6, pick_window_s=200e-6, search=None, pick_on="auto",
                    switch_ratio=12.0, flatness_band_hz=None):
    """`acoustic.features.hit_features` one hit at a time with numpy (the formulas of its
    docstring written out); returns the same table."""
    import scipy.fft
    from acoustic.features import FEATURE_COLUMNS, REFERENCE_V
    from acoustic.picking import aic_pick
    dt, sample_ns = 1.0 / fs, 1e9 / fs
    m = detect.shape[1]
    lo, hi = (0, m) if search is None else (int(search[0]), int(search[1]))
    hdt, pdt = int(round(hdt_s * fs)), int(round(pdt_s * fs))
    pre, margin = int(round(pick_window_s * fs)), int(round(2e-6 * fs))
    sig = np.asarray(noise_rms_v, dtype=float)
    h = hits.sort_values(["row", "start"]).reset_index(drop=True)
    k = len(h)
    cols = {c: np.full(k, np.nan) for c in FEATURE_COLUMNS}
    cols["arrival_ns"] = np.zeros(k, dtype=np.int64)
    cols["counts"] = h["counts"].to_numpy() if k else np.zeros(0, np.int64)
    extra = {c: np.zeros(k, dtype=np.int64) for c in ("onset_sample", "window_start",
                                                       "window_end")}
    extra["spectral_flatness"] = np.full(k, np.nan)
    rows, st, en, pk = (h[c].to_numpy() for c in ("row", "start", "end", "peak"))
    split = h["split"].to_numpy()
    for j in range(k):
        r = rows[j]
        prev = j > 0 and rows[j - 1] == r
        nxt = j + 1 < k and rows[j + 1] == r
        floor = max(lo, (pk[j - 1] if split[j] else en[j - 1]) + 1) if prev else lo
        e_floor = max(lo, en[j - 1] + 1) if prev else lo
        ceil_ = min(hi, st[j + 1]) if nxt else hi
        src = detect[r] if pick_on == "detect" else measure[r]
        if pick_on == "auto":
            weak = np.max(np.abs(measure[r, st[j]:pk[j] + 1])) < switch_ratio * sig[r]
            src = detect[r] if weak else measure[r]
        onset = aic_pick(src, max(floor, st[j] - pre), max(pk[j], st[j] + margin) + 1)
        w0, w1 = max(e_floor, onset - margin), min(ceil_, en[j] + hdt + 1)
        extra["onset_sample"][j], extra["window_start"][j], extra["window_end"][j] = \
            onset, w0, w1
        v = measure[r, w0:w1]
        cols["arrival_ns"][j] = record_start_ns[r] + int(round(onset * sample_ns))
        a = np.abs(measure[r, w0:min(w1, pk[j] + pdt + 1)])
        cols["amplitude_V"][j] = float(a.max()) if a.size else np.nan
        cols["energy_V2s"][j] = float(np.dot(v, v)) * dt - sig[r] ** 2 * v.size * dt
        p0, p1 = max(0, st[j] - 128), min(m, en[j] + 129)
        env = np.abs(analytic_py(measure[r, p0:p1]))[st[j] - p0:en[j] + 1 - p0]
        cols["marse_Vs"][j] = float(env.sum()) * dt
        cols["signal_strength_Vs"][j] = float(np.abs(measure[r, st[j]:en[j] + 1]).sum()) * dt
        nfft = scipy.fft.next_fast_len(max(v.size, 2), real=True)
        spec = np.abs(scipy.fft.rfft(v, nfft))
        cols["peak_frequency_Hz"][j] = float(np.argmax(spec[1:]) + 1) * fs / nfft
        f = np.arange(spec.size) * fs / nfft
        lo_f, hi_f = (0.0, np.inf) if flatness_band_hz is None else flatness_band_hz
        pw = spec[(f > 0) & (f >= lo_f) & (f <= hi_f)] ** 2
        # Wiener entropy: geometric over arithmetic mean of the power spectrum
        extra["spectral_flatness"][j] = np.exp(np.mean(np.log(np.maximum(
            pw, np.finfo(float).tiny)))) / np.mean(pw) if pw.size else np.nan
    dur, rise = (en - st) * dt, (pk - st) * dt
    cols["duration_s"], cols["rise_time_s"] = dur, rise
    cols["arrival_s"] = cols["arrival_ns"] * 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["amplitude_dB"] = 20 * np.log10(cols["amplitude_V"] / REFERENCE_V)
        cols["ra_s_per_V"] = rise / cols["amplitude_V"]
        cols["average_frequency_Hz"] = np.where(dur > 0, cols["counts"] / dur, np.nan)
    out = h.copy()
    for c in FEATURE_COLUMNS:
        out[c] = cols[c]
    for c, v in extra.items():
        out[c] = v
    return out


def clipped_records_py(raw, full_scale_v=None, run_length=3):
    """Records with ``run_length`` consecutive samples at the rail, sample by sample."""
    out = []
    for row in np.asarray(raw, float):
        a = [abs(float(v)) for v in row]
        top = max(a) if full_scale_v is None else full_scale_v * 0.999
        run = best = 0
        for v in a:
            run = run + 1 if top > 0 and v >= top * (1 - 1e-6) else 0
            best = max(best, run)
        out.append(best >= run_length)
    return np.array(out, bool)
