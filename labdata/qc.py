"""Quality control: the findings a lab cares about, as `labdata.records.QCFlag` objects.

`check(record)` runs the checks of the record's kind and returns the flags (the loaders
attach them to ``record.qc``). No check changes the data: a flag says what is wrong,
where and by how much, and analyses decide what to do with it.

=====================  ========  ==========================================================
code                   kinds     finding
=====================  ========  ==========================================================
time_not_monotonic     tables    time steps backwards (count of negative steps)
time_duplicated        tables    repeated time stamps (count of zero steps)
rate_jitter            tables    std of the time step / median step above `JITTER_MAX`
spikes                 drilloff  isolated outliers (depth, WOB, torque) above `SPIKE_MAX_FRACTION`
wob_drift              drilloff  WOB trend within a held step above `WOB_DRIFT_MAX` x level
negative_wob           drilloff  WOB below -`NEGATIVE_WOB_FRACTION` x its 99th percentile
rpm_vs_rated           drilloff  median rotating rpm off ``rated_rpm`` by > `RATED_RPM_TOL`
clipping (wob_kN)      drilloff  WOB flat at its maximum for > `WOB_CLIP_MIN_FRACTION` of the
                                 record: the load cell saturated over a held step
las_header_line        drilloff  (LAS reader) a malformed header line, skipped
masked_values          drilloff  (LAS reader) negative / sentinel values masked as NaN
depth_indexed          drilloff  (info, LAS reader) a depth-indexed log without time
motion_not_checked     actuator  (info) record too short for the motion checks
sieve_no_dry_mass      sieve     (info) no dry mass: the balance cannot be checked
dropout                tables    time gaps above `GAP_FACTOR` x the median step; runs of
                                 exact zeros in a live channel (>= `ZERO_RUN_MIN` samples)
nan_run                all       missing values (count and longest run per channel)
clipping               act, ae   flat tops: the channel sits at its extreme value in runs
                                 longer than a sine's quantised crest allows; AE: |v|
                                 within 2 % of the +-5 V range
drift                  actuator  linear trend of the cycle mean over the record above
                                 `DRIFT_MAX` x the signal amplitude
amplitude_shortfall    actuator  measured displacement amplitude below the commanded one
amplitude_overshoot    actuator  ... above it (both beyond `AMPLITUDE_TOL`)
frequency_mismatch     actuator  spectrum peak of the displacement vs ``frequency_hz``
sample_rate_mismatch   actuator  ``sample_rate_hz`` vs the time column (should not happen:
                                 the loaders refuse files where they disagree)
sieve_mass_loss        sieve     sum retained below ``dry_mass_g`` beyond the D6913
                                 tolerance `SIEVE_MASS_TOL_PCT`
sieve_mass_gain        sieve     sum retained above ``dry_mass_g`` beyond the tolerance
sieve_negative_mass    sieve     a negative retained mass
sieve_order            sieve     apertures not strictly decreasing
passing_not_monotonic  sieve     percent passing rises toward a finer sieve (percent-passing
                                 records: the curve is read as given, D-values may be ambiguous)
passing_out_of_range   sieve     percent passing below 0 or above 100
sieve_passing_only     sieve     (info) percent passing without a dry mass: no retained masses
sieve_value_missing    sieve     (loader) an empty cell between reported sieves of a curve
sieve_more_samples     sieve     (loader, info) read_sieve gave the first of several samples
zero_channel           ae        a trace (or all traces of a channel) entirely zero
sampling_rate          ae        sampling rate differs from `AE_EXPECTED_RATE_HZ`
=====================  ========  ==========================================================

References
----------
ASTM D6913/D6913M-17, Standard Test Methods for Particle-Size Distribution (Gradation)
of Soils Using Sieve Analysis, ASTM International. doi:10.1520/D6913_D6913M-17
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .records import QCFlag

__all__ = ["check", "require_ok", "check_table_time", "check_missing", "check_clipping",
           "check_drift", "check_actuator", "check_drilloff", "check_sieve", "check_passing",
           "check_ae",
           "measured_frequency", "measured_amplitude", "JITTER_MAX", "GAP_FACTOR", "DRIFT_MAX",
           "AMPLITUDE_TOL", "FREQUENCY_TOL", "SIEVE_MASS_TOL_PCT", "AE_RANGE_V",
           "AE_EXPECTED_RATE_HZ", "ZERO_RUN_MIN", "WOB_DRIFT_MAX", "NEGATIVE_WOB_FRACTION",
           "wob_steps", "check_wob_drift", "check_wob_clipping", "check_rated_rpm",
           "RATED_RPM_TOL", "WOB_CLIP_MIN_FRACTION", "check_spikes", "SPIKE_SIGMA", "SPIKE_MAX_FRACTION"]

JITTER_MAX = 0.01          # std(dt) / median(dt); a DAQ clock is far better than 1 %
GAP_FACTOR = 1.5           # a step this many times the median is a lost sample
ZERO_RUN_MIN = 5           # exact zeros in a row, in a channel that is otherwise live
DRIFT_MAX = 0.05           # drift of the mean over the record / amplitude
AMPLITUDE_TOL = 0.10       # |measured / commanded - 1|
FREQUENCY_TOL = 0.02       # |measured / commanded - 1|
# ASTM D6913/D6913M-17 (mass-loss check after sieving): the sum of the retained masses
# must agree with the original dry mass within 2 %; a larger loss invalidates the test.
SIEVE_MASS_TOL_PCT = 2.0
WOB_DRIFT_MAX = 0.04      # change of the WOB over a held step / its level
SPIKE_SIGMA = 8.0          # robust sigmas off the running median that make a spike
SPIKE_MAX_FRACTION = 0.003  # spikes above this fraction of the samples are flagged
NEGATIVE_WOB_FRACTION = 0.05  # of the 99th percentile of |WOB|
# |median measured rpm / rated_rpm - 1| above this is flagged; the lab's motor sags by
# up to 20 % at the top load, a wrong rated speed (300 vs 590 rpm) is ~100 % off
RATED_RPM_TOL = 0.25
WOB_CLIP_MIN_FRACTION = 0.01  # a run at the WOB maximum this long (of the record) clips
AE_RANGE_V = 5.0           # +-5 V = the 10 V peak-to-peak input range
AE_CLIP_FRACTION = 0.98    # |v| >= 98 % of the range counts as clipped
AE_EXPECTED_RATE_HZ = 10e6


def check(record) -> list[QCFlag]:
    """QC flags of ``record`` (any kind); the record is not modified."""
    kind = getattr(record, "kind", None)
    fn = {"actuator": check_actuator, "drilloff": check_drilloff, "sieve": check_sieve,
          "ae": check_ae}.get(kind)
    return fn(record) if fn else []


def require_ok(record, severity: str = "error"):
    """Raise `labdata.errors.QCError` when ``record`` has a QC flag of ``severity`` or worse.

    For callers that want bad data to be fatal (``bitrock ... --strict``); returns the
    record otherwise.
    """
    from .errors import QCError
    from .records import SEVERITIES
    if severity not in SEVERITIES:
        raise ValueError(f"severity {severity!r} not in {SEVERITIES}")
    worst = [f for f in record.qc if SEVERITIES.index(f.severity) >= SEVERITIES.index(severity)]
    if worst:
        listed = "; ".join(f"{f.code} ({f.channel}): {f.message}" if f.channel else
                           f"{f.code}: {f.message}" for f in worst)
        raise QCError(f"{record.source}: {len(worst)} QC flag(s) of severity >= {severity}: "
                      f"{listed}")
    return record


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and lengths of the runs of True in ``mask``."""
    m = np.concatenate(([0], mask.astype(np.int8), [0]))
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def check_table_time(df: pd.DataFrame, severity_jitter="warning") -> list[QCFlag]:
    """Monotonicity, duplicates, jitter and gaps of the ``time_s`` column."""
    out = []
    if "time_s" not in df:
        return out
    t = df["time_s"].to_numpy(dtype=float)
    t = t[np.isfinite(t)]
    if len(t) < 3:
        return out
    dt = np.diff(t)
    nneg, nzero = int((dt < 0).sum()), int((dt == 0).sum())
    if nneg:
        i = int(np.flatnonzero(dt < 0)[0])
        out.append(QCFlag("time_not_monotonic", "error",
                          f"time steps backwards {nneg} time(s); first at row {i + 1} "
                          f"({t[i]:.6g} s -> {t[i + 1]:.6g} s)", "time_s", float(nneg)))
    if nzero:
        out.append(QCFlag("time_duplicated", "error",
                          f"{nzero} duplicated time stamp(s)", "time_s", float(nzero)))
    # gaps and jitter on the sorted, de-duplicated clock, so that one swapped or repeated
    # stamp is reported once (above) and not again as a gap
    pos = np.diff(np.unique(t))
    if len(pos) < 2:
        return out
    med = float(np.median(pos))
    # a jittery clock has long steps too: a gap must also stand out of the jitter
    sigma = 1.4826 * float(np.median(np.abs(pos - med))) / med
    gaps = pos > max(GAP_FACTOR, 1.0 + 6.0 * sigma) * med
    if gaps.any():
        lost = float(np.sum(np.round(pos[gaps] / med) - 1))
        out.append(QCFlag("dropout", "warning",
                          f"{int(gaps.sum())} time gap(s) longer than {GAP_FACTOR} x the median "
                          f"step {med:.6g} s; about {lost:.0f} sample(s) missing; longest gap "
                          f"{pos.max():.6g} s", "time_s", lost))
    regular = pos[~gaps]
    if len(regular) > 2:
        jit = float(np.std(regular) / med)
        if jit > JITTER_MAX:
            out.append(QCFlag("rate_jitter", severity_jitter,
                              f"sample-rate jitter: std of the time step is {100 * jit:.3g} % of "
                              f"the median step {med:.6g} s (limit {100 * JITTER_MAX:g} %)",
                              "time_s", jit))
    return out


def check_missing(df: pd.DataFrame) -> list[QCFlag]:
    """Missing values (NaN) per numeric column and zero runs in live channels."""
    out = []
    n = len(df)
    for c in df.columns:
        if not pd.api.types.is_numeric_dtype(df[c].dtype):
            continue
        x = df[c].to_numpy(dtype=float)
        nan = np.isnan(x)
        k = int(nan.sum())
        if k:
            _, lengths = _runs(nan)
            sev = "error" if k == n else "warning"
            out.append(QCFlag("nan_run", sev,
                              f"{k} missing value(s) of {n} ({100 * k / n:.3g} %); longest run "
                              f"{int(lengths.max())} sample(s)", str(c), float(k)))
        if c == "time_s" or k == n:
            continue
        zero = x == 0
        if zero.any() and not zero.all() and np.nanstd(x[~zero]) > 0:
            starts, lengths = _runs(zero)
            long = lengths >= ZERO_RUN_MIN
            if long.any() and n >= 4 * ZERO_RUN_MIN:
                out.append(QCFlag("dropout", "warning",
                                  f"{int(long.sum())} run(s) of >= {ZERO_RUN_MIN} exact zeros "
                                  f"(longest {int(lengths.max())} samples, first at row "
                                  f"{int(starts[long][0])}): signal lost", str(c),
                                  float(lengths[long].sum())))
    return out


def _crest_plateau(x, fs, f):
    """Samples a clean quantised sine of frequency ``f`` spends at its top level."""
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0]
    if not len(steps) or not f or not fs:
        return 1.0
    q = float(np.min(steps))
    amp = 0.5 * float(np.nanmax(x) - np.nanmin(x))
    if amp <= 0:
        return 1.0
    w = 2 * math.pi * f
    # A (1 - cos(w t)) < q  =>  |t| < sqrt(2 q / A) / w
    return 1.0 + 2.0 * math.sqrt(2 * q / amp) / (w / fs)


def check_clipping(x: np.ndarray, channel: str, fs=None, f=None, sides=("max", "min"),
                   min_runs=2, min_length=None) -> list[QCFlag]:
    """Flat-topping: runs at the channel's extreme value longer than a clean crest.

    A sine sampled with quantisation step ``q`` stays at its top level for about
    ``1 + 2 sqrt(2 q / A) fs / (2 pi f)`` samples; a clipped one stays there much longer,
    cycle after cycle. The channel must be live (at least 10 samples off the extreme,
    not all equal). Flags when at least ``min_runs`` runs at the max (or min, per
    ``sides``) are longer than ``max(3, 2 x`` that plateau, ``min_length)`` samples.
    A held load (a drill-off step) that saturates the load cell is one long run at the
    sensor's limit: ``sides=("max",), min_runs=1`` and a ``min_length`` of a fraction
    of the record.
    """
    x = np.asarray(x, dtype=float)
    fin = x[np.isfinite(x)]
    if len(fin) < 20:
        return []
    lo, hi = float(fin.min()), float(fin.max())
    span = hi - lo
    if span <= 0:
        return []
    limit = max(3.0, 2.0 * _crest_plateau(fin, fs, f), float(min_length or 0))
    out = []
    for side, v in (("max", hi), ("min", lo)):
        if side not in sides:
            continue
        at = np.abs(x - v) <= 1e-9 * span
        rest = x[~at & np.isfinite(x)]
        if len(rest) < 10 or np.ptp(rest) == 0:
            continue  # a flat channel, not a live one that hits a limit
        _, lengths = _runs(at)
        long = lengths[lengths > limit]
        if len(long) >= min_runs:
            frac = float(lengths[lengths > limit].sum()) / len(fin)
            out.append(QCFlag("clipping", "warning",
                              f"flat top at the {side} value {v:.6g}: {len(long)} run(s) of "
                              f"> {limit:.0f} samples ({100 * frac:.3g} % of the record): "
                              f"saturated sensor or actuator", channel, frac))
    return out


def _fs(df, meta):
    fs = meta.get("sample_rate_hz")
    if fs:
        return float(fs)
    t = df["time_s"].to_numpy(dtype=float)
    d = np.diff(t[np.isfinite(t)])
    d = d[d > 0]
    return 1.0 / float(np.median(d)) if len(d) else None


def measured_frequency(x: np.ndarray, fs: float) -> float:
    """Frequency of the spectral peak of ``x`` [Hz] (Hann window, >= 2x zero padding,
    parabolic interpolation of the log magnitude)."""
    x = np.asarray(x, dtype=float)
    x = np.where(np.isfinite(x), x, np.nanmean(x)) - np.nanmean(x)
    n = len(x)
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    spec = np.abs(np.fft.rfft(x * np.hanning(n), nfft))
    spec[0] = 0.0
    k = int(np.argmax(spec))
    if 0 < k < len(spec) - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
        a, b, c = np.log(spec[k - 1]), np.log(spec[k]), np.log(spec[k + 1])
        den = a - 2 * b + c
        k = k + (0.5 * (a - c) / den if den != 0 else 0.0)
    return float(k * fs / nfft)


def measured_amplitude(t: np.ndarray, x: np.ndarray, f: float) -> float:
    """Amplitude of the sinusoid of frequency ``f`` in ``x`` (least squares with offset and
    linear trend) [unit of x]."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    w = 2 * math.pi * f
    A = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return float(math.hypot(coef[0], coef[1]))


def check_spikes(x, channel, window=7) -> list[QCFlag]:
    """Isolated outliers: samples more than `SPIKE_SIGMA` robust sigmas off the running
    median of ``window`` samples; flagged when they exceed `SPIKE_MAX_FRACTION`.

    The robust sigma is 1.4826 x the median absolute residual; a spike is a single
    sample or a short burst, which a 7-sample median removes.
    """
    x = np.asarray(x, dtype=float)
    if np.isfinite(x).sum() < 4 * window:
        return []
    med = pd.Series(x).rolling(window, center=True, min_periods=1).median().to_numpy()
    res = x - med
    sigma = 1.4826 * float(np.nanmedian(np.abs(res)))
    if not sigma > 0:
        return []
    spikes = np.abs(res) > SPIKE_SIGMA * sigma
    k = int(np.nansum(spikes))
    n = int(np.isfinite(x).sum())
    if k > SPIKE_MAX_FRACTION * n:
        return [QCFlag("spikes", "warning",
                       f"{k} spike(s) ({100 * k / n:.3g} % of the samples, limit "
                       f"{100 * SPIKE_MAX_FRACTION:g} %): samples > {SPIKE_SIGMA:g} robust "
                       f"sigma ({sigma:.3g}) off the running median", channel, k / n)]
    return []


def check_drift(t, x, channel, f=None) -> list[QCFlag]:
    """Linear trend of the windowed mean over the record, relative to the amplitude.

    Windows hold whole cycles when ``f`` is known, so the sine does not bias the means.
    """
    t, x = np.asarray(t, float), np.asarray(x, float)
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    if len(x) < 50:
        return []
    dur = t[-1] - t[0]
    if dur <= 0:
        return []
    if f and f * dur < 4:
        return []  # a fraction of a cycle: the trend of the mean is the sine itself
    if f:
        period = 1.0 / f
        ncyc = int(f * dur)
        per_win = max(1, ncyc // 10)
        edges = t[0] + np.arange(0, ncyc + 1, per_win) * period
    else:
        edges = np.linspace(t[0], t[-1], 11)
    idx = np.searchsorted(t, edges)
    means, centres = [], []
    for a, b in zip(idx[:-1], idx[1:]):
        if b - a >= 2:
            means.append(x[a:b].mean())
            centres.append(t[a:b].mean())
    if len(means) < 3:
        return []
    slope = float(np.polyfit(centres, means, 1)[0])
    drift = slope * dur
    lo, hi = np.percentile(x, [0.5, 99.5])
    amp = 0.5 * (hi - lo)
    if amp <= 0:
        return []
    rel = abs(drift) / amp
    if rel > DRIFT_MAX:
        return [QCFlag("drift", "warning",
                       f"the mean drifts by {drift:.4g} over {dur:.4g} s, {100 * rel:.3g} % of "
                       f"the amplitude {amp:.4g} (limit {100 * DRIFT_MAX:g} %)", channel, rel)]
    return []


def _uniform(t, x, fs):
    """``x`` on a uniform grid of rate ``fs`` (linear interpolation over gaps), so that
    lost samples and a jittery clock do not bias the spectrum."""
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    if len(t) < 2:
        return x
    order = np.argsort(t, kind="stable")
    t, x = t[order], x[order]
    grid = t[0] + np.arange(int((t[-1] - t[0]) * fs) + 1) / fs
    return np.interp(grid, t, x)


def check_actuator(record) -> list[QCFlag]:
    """Time base, missing values, clipping, drift and commanded vs measured motion."""
    df, meta = record.data, record.meta
    out = check_table_time(df) + check_missing(df)
    fs = _fs(df, meta)
    f_cmd = meta.get("frequency_hz")
    t = df["time_s"].to_numpy(dtype=float)
    for c in ("displacement_mm", "force_kN"):
        if c in df:
            x = df[c].to_numpy(dtype=float)
            out += check_clipping(x, c, fs, f_cmd)
            out += check_drift(t, x, c, f_cmd)
    if "displacement_mm" not in df or fs is None or len(df) < 20:
        return out
    x = df["displacement_mm"].to_numpy(dtype=float)
    if not np.isfinite(x).sum() > 10 or np.nanstd(x) == 0:
        return out
    dur = float(np.nanmax(t) - np.nanmin(t))
    if f_cmd and float(f_cmd) * dur < 3:
        out.append(QCFlag("motion_not_checked", "info",
                          f"record holds {float(f_cmd) * dur:.2g} cycle(s) at {float(f_cmd):g} "
                          f"Hz: too short to check the commanded amplitude and frequency",
                          "displacement_mm"))
        return out
    f_meas = measured_frequency(_uniform(t, x, fs), fs)
    if f_cmd:
        rel = f_meas / float(f_cmd) - 1
        if abs(rel) > FREQUENCY_TOL:
            sev = "error" if abs(rel) > 5 * FREQUENCY_TOL else "warning"
            out.append(QCFlag("frequency_mismatch", sev,
                              f"displacement spectrum peaks at {f_meas:.4g} Hz, commanded "
                              f"{float(f_cmd):.4g} Hz ({100 * rel:+.3g} %, limit "
                              f"{100 * FREQUENCY_TOL:g} %)", "displacement_mm", f_meas))
    a_cmd = meta.get("amplitude_mm")
    if a_cmd:
        a_meas = measured_amplitude(t, x, f_meas)
        rel = a_meas / float(a_cmd) - 1
        if abs(rel) > AMPLITUDE_TOL:
            code = "amplitude_shortfall" if rel < 0 else "amplitude_overshoot"
            out.append(QCFlag(code, "warning",
                              f"measured displacement amplitude {a_meas:.4g} mm vs commanded "
                              f"{float(a_cmd):.4g} mm ({100 * rel:+.3g} %, limit "
                              f"{100 * AMPLITUDE_TOL:g} %)", "displacement_mm", a_meas))
    return out


def wob_steps(w: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` index ranges over which the WOB is held (drill-off steps).

    A step ends where the running median (window ~1 % of the log) moves by more than
    20 % of the load's 99th percentile within one window; stretches near zero (before
    contact, after pick-up) are not steps.
    """
    n = len(w)
    if n < 20 or not np.isfinite(w).any():
        return []
    k = max(5, n // 100)
    med = pd.Series(w).rolling(k, center=True, min_periods=1).median().to_numpy()
    p99 = float(np.nanpercentile(np.abs(w), 99))
    if p99 <= 0:
        return []
    jump = np.zeros(n, bool)
    jump[k:] = np.abs(med[k:] - med[:-k]) > 0.2 * p99
    steps, start = [], 0
    for s0, length in zip(*_runs(jump)):
        steps.append((start, max(start, s0 - k)))
        start = s0 + length
    steps.append((start, n))
    return [(a, b) for a, b in steps
            if b - a >= 20 and abs(np.nanmedian(w[a:b])) > 0.1 * p99]


def check_wob_drift(t, w) -> list[QCFlag]:
    """Drift of the WOB within each held step, relative to the step's level.

    The first 15 % of a step (the contact transient) is left out; the trend is the
    linear fit of ten window medians (robust to load-cell spikes).
    """
    out = []
    for k, (a, b) in enumerate(wob_steps(w), start=1):
        a += int(0.15 * (b - a))
        tt, ww = t[a:b], w[a:b]
        ok = np.isfinite(tt) & np.isfinite(ww)
        tt, ww = tt[ok], ww[ok]
        if len(ww) < 20 or tt[-1] <= tt[0]:
            continue
        edges = np.linspace(0, len(ww), 11).astype(int)
        mt = [np.median(tt[i:j]) for i, j in zip(edges[:-1], edges[1:]) if j > i]
        mw = [np.median(ww[i:j]) for i, j in zip(edges[:-1], edges[1:]) if j > i]
        change = float(np.polyfit(mt, mw, 1)[0]) * float(tt[-1] - tt[0])
        level = float(np.median(ww))
        rel = abs(change) / abs(level)
        if rel > WOB_DRIFT_MAX:
            out.append(QCFlag("wob_drift", "warning",
                              f"step {k} ({tt[0]:.4g}-{tt[-1]:.4g} s): WOB drifts by {change:+.4g} "
                              f"kN, {100 * rel:.3g} % of its {level:.4g} kN level (limit "
                              f"{100 * WOB_DRIFT_MAX:g} %): not a held load", "wob_kN", rel))
    return out


def check_wob_clipping(w) -> list[QCFlag]:
    """A WOB channel saturated at the load cell's limit: `check_clipping` on the top
    side, one run at the maximum longer than `WOB_CLIP_MIN_FRACTION` of the record
    (at least 10 samples) is enough, since a held step that saturates is one flat run."""
    w = np.asarray(w, dtype=float)
    n = int(np.isfinite(w).sum())
    return check_clipping(w, "wob_kN", sides=("max",), min_runs=1,
                          min_length=max(10.0, WOB_CLIP_MIN_FRACTION * n))


def check_rated_rpm(rpm, rated_rpm) -> list[QCFlag]:
    """Measured rotary speed against the metadata's ``rated_rpm``.

    The median over the rotating samples (rpm above 5 % of the rated speed) is
    compared with ``rated_rpm``; a relative difference above `RATED_RPM_TOL` is a
    warning (the normalised ROP, ROP x rated / measured, rests on ``rated_rpm``).
    The virtual lab's rpm sags by at most 20 % at the top WOB (``rpm_sag``), inside the
    limit.
    """
    if rated_rpm is None or isinstance(rated_rpm, (bool, str)):
        return []
    rated = float(rated_rpm)
    x = np.asarray(rpm, dtype=float)
    if not rated > 0:
        return []
    turning = x[np.isfinite(x) & (x > 0.05 * rated)]
    if len(turning) < 10:
        return []
    med = float(np.median(turning))
    rel = med / rated - 1.0
    if abs(rel) <= RATED_RPM_TOL:
        return []
    return [QCFlag("rpm_vs_rated", "warning",
                   f"measured rotary speed {med:.4g} rpm (median of {len(turning)} rotating "
                   f"samples) vs rated_rpm {rated:.4g} rpm ({100 * rel:+.3g} %, limit "
                   f"{100 * RATED_RPM_TOL:g} %): wrong rated_rpm or another gear; the "
                   f"normalised ROP uses rated_rpm", "rpm", med)]


def check_drilloff(record) -> list[QCFlag]:
    """Time base, missing values, WOB drift within steps, negative WOB, clipping of the
    vibration and WOB channels, measured against rated rpm.

    A depth-indexed log (no ``time_s``: an MWD field log) gets the checks that do
    not need a clock."""
    df = record.data
    # rig loggers sample by event as well as by clock: irregular steps are information
    out = check_table_time(df, severity_jitter="info") + check_missing(df)
    if "vibration_mm" in df:
        out += check_clipping(df["vibration_mm"].to_numpy(float), "vibration_mm")
    for c in ("depth_mm", "wob_kN", "torque_Nm"):
        if c in df:
            out += check_spikes(df[c].to_numpy(float), c)
    if "wob_kN" in df:
        out += check_wob_clipping(df["wob_kN"].to_numpy(float))
    if "rpm" in df:
        out += check_rated_rpm(df["rpm"].to_numpy(float), record.meta.get("rated_rpm"))
    if "wob_kN" in df and "time_s" in df:
        out += check_wob_drift(df["time_s"].to_numpy(float), df["wob_kN"].to_numpy(float))
    if "wob_kN" in df and np.isfinite(df["wob_kN"]).any():
        w = df["wob_kN"].to_numpy(float)
        # noise around zero before contact is normal; an offset of a few % of the load
        # is not
        limit = -NEGATIVE_WOB_FRACTION * float(np.nanpercentile(np.abs(w), 99))
        k = int((w < limit).sum())
        # an offset moves many samples; a few negative spikes are reported as spikes
        if k and np.nanpercentile(w, 1) < limit:
            out.append(QCFlag("negative_wob", "warning",
                              f"{k} weight-on-bit value(s) below {limit:.4g} kN (min "
                              f"{np.nanmin(w):.4g} kN, i.e. under -{100 * NEGATIVE_WOB_FRACTION:g}"
                              f" % of the load): load-cell offset?", "wob_kN",
                              float(np.nanmin(w))))
    return out


def check_sieve(record) -> list[QCFlag]:
    """Mass balance against the dry mass (ASTM D6913), negative masses, sieve order;
    for a percent-passing record (``passing_pct``) the shape of the curve."""
    df, meta = record.data, record.meta
    out = check_missing(df)
    if "passing_pct" in df.columns:
        out += check_passing(df, meta)
        derived = "retained_g" in (record.provenance or {}).get("derived_columns", ())
        if derived or "retained_g" not in df.columns:
            return out  # derived masses balance by construction; their sign is the curve's
    m = df["retained_g"].to_numpy(dtype=float)
    neg = m < 0
    if neg.any():
        out.append(QCFlag("sieve_negative_mass", "error",
                          f"{int(neg.sum())} negative retained mass(es), min {m[neg].min():.4g} g",
                          "retained_g", float(m[neg].min())))
    a = df["aperture_um"].to_numpy(dtype=float)
    if len(a) > 1 and not np.all(np.diff(a[np.isfinite(a)]) < 0):
        out.append(QCFlag("sieve_order", "warning",
                          "apertures are not strictly decreasing from top sieve to pan",
                          "aperture_um"))
    dry = meta.get("dry_mass_g")
    total = float(np.nansum(m))
    if dry is None:
        out.append(QCFlag("sieve_no_dry_mass", "info",
                          "no dry_mass_g: the D6913 mass balance cannot be checked"))
        return out
    dry = float(dry)
    if dry <= 0:
        out.append(QCFlag("sieve_mass_loss", "error", f"dry_mass_g = {dry:g} g is not positive",
                          None, dry))
        return out
    diff_pct = 100.0 * (dry - total) / dry
    if diff_pct > SIEVE_MASS_TOL_PCT:
        out.append(QCFlag("sieve_mass_loss", "error",
                          f"retained masses sum to {total:.4g} g of {dry:.4g} g dry mass: "
                          f"{diff_pct:.3g} % lost, beyond the ASTM D6913 tolerance of "
                          f"{SIEVE_MASS_TOL_PCT:g} %", "retained_g", diff_pct))
    elif -diff_pct > SIEVE_MASS_TOL_PCT:
        out.append(QCFlag("sieve_mass_gain", "error",
                          f"retained masses sum to {total:.4g} g, {-diff_pct:.3g} % more than "
                          f"the {dry:.4g} g dry mass (tolerance {SIEVE_MASS_TOL_PCT:g} %)",
                          "retained_g", -diff_pct))
    return out


def check_passing(df, meta) -> list[QCFlag]:
    """Percent passing within 0-100 % and non-increasing toward finer sieves."""
    out = []
    a = df["aperture_um"].to_numpy(dtype=float)
    p = df["passing_pct"].to_numpy(dtype=float)
    ok = np.isfinite(a) & np.isfinite(p)
    a, p = a[ok], p[ok]
    bad = (p < 0) | (p > 100.0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        out.append(QCFlag("passing_out_of_range", "error",
                          f"{int(bad.sum())} percent-passing value(s) outside 0-100 %, first "
                          f"{p[k]:g} % at {a[k]:g} um", "passing_pct", float(p[k])))
    order = np.argsort(-a, kind="stable")
    a, p = a[order], p[order]
    rise = np.flatnonzero(np.diff(p) > 0)
    if rise.size:
        k = int(rise[0])
        out.append(QCFlag("passing_not_monotonic", "warning",
                          f"percent passing rises toward finer sieves at {rise.size} place(s): "
                          f"from {p[k]:g} % at {a[k]:g} um to {p[k + 1]:g} % at {a[k + 1]:g} um "
                          "(a typing error or mixed-up sieve?); D-values take the first "
                          "crossing from the fine end", "passing_pct", float(p[k + 1] - p[k])))
    if meta.get("dry_mass_g") is None:
        out.append(QCFlag("sieve_passing_only", "info",
                          "percent passing without dry_mass_g: retained masses cannot be "
                          "derived and the D6913 mass balance cannot be checked"))
    return out


def check_ae(record) -> list[QCFlag]:
    """Zero channels, clipped traces (near +-5 V), sampling rate, missing samples."""
    st = record.data
    out = []
    zero_by_id, clip_by_id, total_by_id, nan_by_id = {}, {}, {}, {}
    rates = set()
    for tr in st:
        x = np.asarray(tr.data, dtype=float)
        tid = tr.id
        total_by_id[tid] = total_by_id.get(tid, 0) + 1
        rates.add(float(tr.stats.sampling_rate))
        if len(x) and np.all(x == 0):
            zero_by_id[tid] = zero_by_id.get(tid, 0) + 1
        if np.isnan(x).any():
            nan_by_id[tid] = nan_by_id.get(tid, 0) + 1
        if len(x) and np.nanmax(np.abs(x)) >= AE_CLIP_FRACTION * AE_RANGE_V:
            clip_by_id[tid] = clip_by_id.get(tid, 0) + 1
    for tid, k in sorted(zero_by_id.items()):
        sev = "error" if k == total_by_id[tid] else "warning"
        out.append(QCFlag("zero_channel", sev,
                          f"{k} of {total_by_id[tid]} trace(s) entirely zero: dead sensor, "
                          f"cable or preamplifier", tid, float(k)))
    for tid, k in sorted(clip_by_id.items()):
        out.append(QCFlag("clipping", "warning",
                          f"{k} of {total_by_id[tid]} trace(s) reach >= "
                          f"{AE_CLIP_FRACTION * AE_RANGE_V:g} V of the +-{AE_RANGE_V:g} V range: "
                          f"clipped hits underestimate amplitude and energy", tid, float(k)))
    for tid, k in sorted(nan_by_id.items()):
        out.append(QCFlag("nan_run", "warning", f"{k} trace(s) hold missing samples", tid,
                          float(k)))
    for fs in sorted(rates):
        if abs(fs / AE_EXPECTED_RATE_HZ - 1) > 1e-6:
            out.append(QCFlag("sampling_rate", "warning",
                              f"sampling rate {fs:g} Hz, expected {AE_EXPECTED_RATE_HZ:g} Hz",
                              None, fs))
    if len(rates) > 1:
        out.append(QCFlag("sampling_rate", "warning",
                          f"traces have different sampling rates: {sorted(rates)}", None,
                          float(len(rates))))
    return out
