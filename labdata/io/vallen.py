"""Vallen AE files (``.tradb`` waveforms, ``.pridb`` hits) through the `vallenae` package.

Vallen's AMSY/ASIP systems store a test as SQLite databases: the primary database
``<test>.pridb`` (hit features, status and parametric data, labels and a date-time
marker) and the transient database ``<test>.tradb`` (one waveform per hit and channel,
16-bit ADC values, raw or FLAC-compressed, each with its own length, pre-trigger and
sampling rate). `read_vallen` reads a pair into the same form as `read_ae` reads
MiniSEED: an `AEHits` record whose Stream holds one trace per transient record
(id ``VA.CH<nn>..HHZ``) and whose side-car metadata holds the exact times.

Exact times. ``tr_data.Time`` is an integer count of the file's ``TimeBase`` (10 MHz:
100 ns) at the trigger, the sample ``Pretrigger`` of the record; it is read as that
integer (never as float seconds) and each record's first sample is
``Time - Pretrigger / SampleRate``, in integer ns (``record_start_ns``; a rate that does
not divide 1e9 ns is rounded, flagged). The absolute clock is the pridb's date-time
marker (``SetType`` 5: ``YYYY-mm-dd HH:MM:SS`` at a file time), taken as UTC (the file
has no time zone: a QC note says so); without one the run starts at 1970-01-01 and a
QC warning says that only run-relative times are known.

Samples are the int16 ADC values times the record's ``TR_mV`` step: volts in float64,
exact (``adc_step_v`` in the metadata). Vallen files carry no preamp gain (the
``calibration_missing`` rule of `read_ae` applies) and no sensor positions.

`read_vallen_hits` returns the pridb's own hit features as a table (units in the
column names) to compare with bitrock's (`acoustic.compare.compare_hits`);
`write_vallen` writes an `AEHits` record (and optionally hit features) with vallenae's
own writers: the test fixtures and a way to hand virtual-lab runs to Vallen software.
"""
from __future__ import annotations

import calendar
import math
from datetime import datetime
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputError
from .assemble import sha256_hex
from .miniseed import ae_record

__all__ = ["read_vallen", "read_vallen_hits", "write_vallen", "VALLEN_SUFFIXES",
           "vallen_pair"]

VALLEN_SUFFIXES = (".tradb", ".pridb")
SQLITE_MAGIC = b"SQLite format 3\x00"


def vallen_pair(path):
    """``(tradb, pridb)`` paths for a Vallen file; a missing partner is None."""
    p = Path(path)
    stem = p.with_suffix("")
    tra, pri = stem.with_suffix(".tradb"), stem.with_suffix(".pridb")
    return (tra if tra.is_file() else None), (pri if pri.is_file() else None)


def _check_sqlite(p):
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    with open(p, "rb") as f:
        head = f.read(16)
    if head != SQLITE_MAGIC:
        raise FormatError(p, "not a Vallen database (no SQLite header)")


def _open(cls, p):
    try:
        return cls(str(p), mode="ro")
    except Exception as exc:  # vallenae raises sqlite3 / ValueError on foreign databases
        raise FormatError(p, f"not a readable Vallen {p.suffix} file: "
                          f"{type(exc).__name__}: {exc}") from None


def _ticks_to_ns(ticks, timebase, p):
    tb = int(timebase)
    if tb <= 0 or 10 ** 9 % tb:
        raise FormatError(p, f"TimeBase {timebase!r} Hz does not divide 1 s into whole ns")
    return np.asarray(ticks, dtype=np.int64) * (10 ** 9 // tb)


def _markers(pri, p):
    """Labels and the date-time marker of a pridb: (labels, run_start_ns or None)."""
    con = pri.connection()
    rows = con.execute("SELECT d.Time, d.SetType, m.Data FROM ae_data d JOIN ae_markers m "
                       "ON m.SetID = d.SetID WHERE d.SetType IN (4, 5, 6) "
                       "ORDER BY d.SetID").fetchall()
    tb = pri.globalinfo().get("TimeBase", int(1e7))
    labels, start = [], None
    for ticks, kind, data in rows:
        t_ns = int(_ticks_to_ns(ticks, tb, p))
        if kind == 5 and start is None:
            try:
                dt = datetime.strptime(str(data), "%Y-%m-%d %H:%M:%S")
            except ValueError:
                raise FormatError(p, f"date-time marker {data!r} is not YYYY-mm-dd HH:MM:SS",
                                  channel="ae_markers") from None
            start = calendar.timegm(dt.timetuple()) * 10 ** 9 - t_ns
        elif kind in (4, 6):
            labels.append({"time_s": t_ns * 1e-9, "time_ns": t_ns, "text": str(data),
                           "kind": "label" if kind == 4 else "section"})
    return labels, start


def read_vallen_hits(path):
    """The pridb's hits as a table (features as the acquisition system computed them).

    Parameters
    ----------
    path : str or path
        ``.pridb`` file (or its ``.tradb`` partner).

    Returns
    -------
    pandas.DataFrame
        ``set_id``, ``time_ns`` (file clock, integer), ``time_s``, ``channel``
        (``VA.CH<nn>..HHZ``), ``trai`` (transient record, -1 when none),
        ``amplitude_V``, ``amplitude_dB`` (re 1 uV), ``duration_s``, ``rise_time_s``,
        ``energy_V2s`` (eu x 1e-14), ``counts``, ``threshold_V``, ``rms_V``,
        ``signal_strength_Vs``, ``status``.
    """
    import pandas as pd
    from vallenae.io import PriDatabase
    _, pri_p = vallen_pair(path)
    if pri_p is None:
        raise FormatError(path, "no .pridb beside it: the acquisition's hit features are in "
                          "the primary database")
    _check_sqlite(pri_p)
    pri = _open(PriDatabase, pri_p)
    try:
        try:
            df = pri.read_hits(show_progress=False)
        except TypeError:  # vallenae < 0.14 has no show_progress (and shows no bar)
            df = pri.read_hits()
        tb = pri.globalinfo().get("TimeBase", int(1e7))
        ticks = dict(pri.connection().execute(
            "SELECT SetID, Time FROM ae_data WHERE SetType == 2").fetchall())
    finally:
        pri.close()
    idx = df.index.to_numpy()
    t_ns = _ticks_to_ns([ticks[int(i)] for i in idx], tb, pri_p) if len(df) else \
        np.zeros(0, np.int64)

    def col(name, scale=1.0):
        return df[name].to_numpy(dtype=float) * scale if name in df else np.full(len(df), np.nan)

    amp = col("amplitude")
    with np.errstate(divide="ignore"):
        amp_db = 20 * np.log10(amp / 1e-6)
    return pd.DataFrame({
        "set_id": idx.astype(np.int64), "time_ns": t_ns, "time_s": t_ns * 1e-9,
        "channel": [_trace_id(c) for c in df["channel"]] if len(df) else [],
        "trai": df["trai"].fillna(-1).astype(np.int64).to_numpy() if "trai" in df
        else np.full(len(df), -1),
        "amplitude_V": amp, "amplitude_dB": amp_db, "duration_s": col("duration"),
        "rise_time_s": col("rise_time"), "energy_V2s": col("energy", 1e-14),
        "counts": col("counts"), "threshold_V": col("threshold"), "rms_V": col("rms"),
        "signal_strength_Vs": col("signal_strength", 1e-9),
        "status": df["status"].astype(np.int64).to_numpy() if "status" in df
        else np.zeros(len(df), np.int64)})


def _trace_id(chan) -> str:
    return f"VA.CH{int(chan):02d}..HHZ"


def read_vallen(path, qc: bool = True):
    """Read a Vallen ``.tradb`` (with its ``.pridb`` when present) as an `AEHits` record.

    Parameters
    ----------
    path : str or path
        ``.tradb`` or ``.pridb`` (the partner of the same stem is found).
    qc : bool
        Run the AE QC checks.

    Returns
    -------
    AEHits
        Stream in volts, one trace per transient record, exact ``stats.ae`` times;
        ``meta``: ``run``, ``record_start_ns``, ``record_ids``, ``record_hit_index``
        (TRAI), ``run_start_ns``, ``pretrigger_samples`` (the smallest), ``trigger_v``
        (median record threshold), ``adc_step_v``, ``vallen_labels``,
        ``vallen_pridb``, ``time_zone_assumed``.

    Raises
    ------
    FormatError
        Not a Vallen database, no ``.tradb``, no records, an unusable TimeBase.
    """
    from obspy import Stream, Trace, UTCDateTime
    from obspy.core.util import AttribDict
    from vallenae.io import PriDatabase, TraDatabase

    from ..records import QCFlag
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file")
    tra_p, pri_p = vallen_pair(p)
    if tra_p is None:
        raise FormatError(p, "no .tradb beside it: the waveforms are in the transient "
                          "database (a .pridb alone holds hit features only; see "
                          "read_vallen_hits)")
    _check_sqlite(tra_p)
    tra = _open(TraDatabase, tra_p)
    try:
        tb = tra.globalinfo().get("TimeBase", int(1e7))
        con = tra.connection()
        steps = {int(i): float(mv) * 1e-3 for i, mv in
                 con.execute("SELECT ID, TR_mV FROM tr_params").fetchall()}
        rows = con.execute("SELECT TRAI, Time, Chan, ParamID, Pretrigger, SampleRate, "
                           "Samples, Thr FROM tr_data ORDER BY Time, Chan").fetchall()
        adc_uv = {int(i): float(u) for i, u in
                  con.execute('SELECT ID, "ADC_µV" FROM tr_params').fetchall()}
        if not rows:
            raise FormatError(tra_p, "no transient records")
        traces, starts, hits, thr = [], [], [], []
        rounded = False
        for trai, ticks, chan, pid, pre, fs, n, th in rows:
            if pid not in steps:
                raise FormatError(tra_p, f"record TRAI {trai}: parameter set {pid} is not in "
                                  "tr_params", channel="tr_params")
            counts, _ = tra.read_wave(int(trai), time_axis=False, raw=True)
            counts = np.asarray(counts)
            if counts.size != int(n):
                raise FormatError(tra_p, f"record TRAI {trai}: {counts.size} samples, the "
                                  f"table says {n}", channel=str(trai))
            t_ns = int(_ticks_to_ns(ticks, tb, tra_p))
            pre_ns = int(pre) * 1e9 / float(fs)
            rounded |= pre_ns != round(pre_ns)
            start = t_ns - int(round(pre_ns))
            tr = Trace(counts.astype(np.float64) * steps[pid])
            tr.stats.network, tr.stats.station, tr.stats.channel = "VA", f"CH{int(chan):02d}", \
                "HHZ"
            tr.stats.sampling_rate = float(fs)
            traces.append(tr)
            starts.append(start)
            hits.append(int(trai))
            if th is not None:
                thr.append(float(th) * adc_uv.get(pid, 1.0) * 1e-6)
        pre_min = int(min(r[4] for r in rows))
    finally:
        tra.close()
    labels, run0, pri_sha = [], None, None
    if pri_p is not None:
        _check_sqlite(pri_p)
        pri = _open(PriDatabase, pri_p)
        try:
            labels, run0 = _markers(pri, pri_p)
        finally:
            pri.close()
        pri_sha = sha256_hex(pri_p.read_bytes())
    run_start = int(run0) if run0 is not None else 0
    abs_ns = [run_start + s for s in starts]
    for tr, ns, k in zip(traces, abs_ns, hits):
        tr.stats.starttime = UTCDateTime(ns=ns)
        tr.stats.ae = AttribDict(record_start_ns=int(ns), hit_index=int(k),
                                 run_time_ns=int(ns - run_start),
                                 sample_offset=int(round((ns - run_start) *
                                                         tr.stats.sampling_rate / 1e9)))
    st = Stream(traces)
    meta = {"run": tra_p.stem, "record_start_ns": abs_ns, "record_ids": [t.id for t in st],
            "record_hit_index": hits, "run_start_ns": run_start,
            "pretrigger_samples": pre_min,
            "trigger_v": float(np.median(thr)) if thr else None,
            "adc_step_v": float(next(iter(steps.values()))) if len(set(steps.values())) == 1
            else None,
            "vallen_labels": labels, "vallen_pridb": str(pri_p) if pri_p else None,
            "time_zone_assumed": "UTC" if run0 is not None else None,
            "source_format": "Vallen tradb/pridb (vallenae)"}
    rec = ae_record(st, meta, tra_p, tra_p.read_bytes(), "vallen", pri_p, pri_sha, qc)
    if qc:
        if run0 is None:
            rec.qc.append(QCFlag("no_absolute_time", "warning",
                                 "no date-time marker in the pridb (or no pridb): times are "
                                 "relative to the file's start, shown from 1970-01-01"))
        else:
            rec.qc.append(QCFlag("time_zone", "info",
                                 "the pridb's date-time marker has no time zone; taken as UTC"))
        if rounded:
            rec.qc.append(QCFlag("time_precision", "info",
                                 "a record's pre-trigger is not a whole number of ns at its "
                                 "sampling rate: its start time is rounded to the ns"))
    return rec


def _tick_time(t_ns, timebase):
    """Float seconds that vallenae's writers turn into exactly ``t_ns`` in ticks.

    They store ``int(time * TimeBase)``, which truncates: ``t / 1e9`` may land a hair
    below a whole tick and lose it, so a quarter tick is added (far above float
    round-off at any run length, far below the next tick).
    """
    per = 10 ** 9 // int(timebase)
    if t_ns % per:
        raise InputError(f"write_vallen: {t_ns} ns is not on the {per} ns clock of the file")
    return (t_ns // per + 0.25) / int(timebase)


def _trai(h, trai_of_row):
    if "row" in h and h["row"] is not None and int(h["row"]) >= 0:
        return trai_of_row[int(h["row"])]
    k = int(h.get("trai", -1))
    return k if k >= 0 else None


def write_vallen(record, path, hits=None, *, datetime_utc=None, compression=False,
                 adc_step_v=None, labels=()):
    """Write an `AEHits` record as ``<stem>.tradb`` + ``<stem>.pridb`` (vallenae writers).

    Parameters
    ----------
    record : AEHits
        Traces in volts with ``stats.ae.record_start_ns`` (or ``starttime``) and the
        run start in ``meta["run_start_ns"]``; ``meta["pretrigger_samples"]`` is the
        trigger sample of every record.
    path : str or path
        Output stem or ``.tradb``/``.pridb`` path (both files are written; existing
        ones are refused). The transient records are numbered (TRAI 1, 2, ...) in the
        order of their trigger times, then channels.
    hits : pandas.DataFrame, optional
        Hit features to store in the pridb: ``channel`` (trace id), ``time_ns``
        (file clock), ``row`` (the hit's trace in ``record.data``; or ``trai``),
        ``amplitude_V``, ``duration_s``, ``energy_V2s``,
        ``rise_time_s``, ``counts``, ``threshold_V``, ``rms_V``.
    datetime_utc : str, optional
        ``YYYY-mm-dd HH:MM:SS`` of the file clock's zero (a date-time marker); default
        from ``meta["run_start_ns"]`` when it is a whole second.
    compression : bool
        FLAC-compress the waveforms (needs soundfile).
    adc_step_v : float, optional
        ADC step (default ``meta["adc_step_v"]``). [V]
    labels : sequence of (float, str)
        Labels ``(time_s, text)`` to write.

    Returns
    -------
    (Path, Path)
        The tradb and pridb written.

    Raises
    ------
    InputError
        Files exist, samples off the ADC grid or beyond int16, times not on the 100 ns
        clock.
    """
    from vallenae.io import HitRecord, MarkerRecord, PriDatabase, TraDatabase, TraRecord
    from vallenae.io.datatypes import SetType
    stem = Path(path).with_suffix("")
    tra_p, pri_p = stem.with_suffix(".tradb"), stem.with_suffix(".pridb")
    for q in (tra_p, pri_p):
        if q.exists():
            raise InputError(f"write_vallen: {q} exists; not overwritten")
    meta = dict(record.meta)
    step = float(adc_step_v or meta.get("adc_step_v") or 0)
    if not step > 0:
        raise InputError("write_vallen: the ADC step (adc_step_v) is needed to store int16")
    run0 = int(meta.get("run_start_ns") or 0)
    pre = int(meta.get("pretrigger_samples") or 0)
    st = record.data
    chans = sorted({tr.stats.station for tr in st})
    chan_no = {s: (int(s[2:]) if s.startswith("CH") and s[2:].isdigit() else i + 1)
               for i, s in enumerate(chans)}
    TraDatabase.create(str(tra_p))
    PriDatabase.create(str(pri_p))
    tb = int(1e7)
    with TraDatabase(str(tra_p), mode="rw", compression=compression) as tra:
        with tra.connection() as con:
            for s, c in chan_no.items():
                con.execute('INSERT INTO tr_params (ID, SetupID, Chan, "ADC_µV", TR_mV) '
                            "VALUES (?, 1, ?, ?, ?)", (c, c, step * 1e6, step * 1e3))
        recs = []
        for i, tr in enumerate(st):
            ae = getattr(tr.stats, "ae", None)
            ns = int(ae["record_start_ns"]) if ae is not None else int(tr.stats.starttime.ns)
            trig_ns = ns - run0 + round(pre * 1e9 / tr.stats.sampling_rate)
            if trig_ns % (10 ** 9 // tb):
                raise InputError(f"write_vallen: trace {i} trigger at {trig_ns} ns is not on "
                                 "the 100 ns clock of a tradb")
            c = np.rint(np.asarray(tr.data, dtype=np.float64) / step)
            if np.any(np.abs(c) > 32767) or not np.array_equal(c * step, np.asarray(
                    tr.data, dtype=np.float64)):
                raise InputError(f"write_vallen: trace {i} ({tr.id}) is not int16 ADC counts "
                                 f"of {step!r} V")
            recs.append((trig_ns, chan_no[tr.stats.station], c.astype(np.int16),
                         tr.stats.sampling_rate, i))
        trai = 0
        trai_of_row = {}
        for trig_ns, c, counts, fs, row in sorted(recs, key=lambda r: (r[0], r[1])):
            trai += 1
            trai_of_row[row] = trai
            tra.write(TraRecord(time=_tick_time(trig_ns, tb), channel=c, param_id=c, pretrigger=pre,
                                threshold=float(meta.get("trigger_v") or step), samplerate=int(
                                    fs), samples=counts.size,
                                # volts: vallenae's writer scales by TR_mV (it ignores raw)
                                data=counts.astype(np.float64) * step, trai=trai, status=0))
    dt = datetime_utc
    if dt is None and run0 and run0 % 10 ** 9 == 0:
        dt = datetime.utcfromtimestamp(run0 // 10 ** 9).strftime("%Y-%m-%d %H:%M:%S")
    with PriDatabase(str(pri_p), mode="rw") as pri:
        with pri.connection() as con:
            for s, c in chan_no.items():
                con.execute('INSERT INTO ae_params (ID, SetupID, Chan, "ADC_µV", ADC_TE, '
                            "ADC_SS) VALUES (?, 1, ?, ?, ?, ?)", (c, c, 1e-3, 1e-6, 1e-6))
        events = []
        if dt is not None:
            events.append((0, 0, MarkerRecord(time=0.0, set_type=SetType.DATETIME, data=dt)))
        for t, text in labels:
            t_ns = int(round(t * 1e9))
            events.append((t_ns, 1, MarkerRecord(time=_tick_time(t_ns, tb),
                                                 set_type=SetType.LABEL, data=str(text))))
        if hits is not None:
            for _, h in hits.iterrows():
                c = chan_no[str(h["channel"]).split(".")[1]]

                def opt(k, scale=1.0):
                    v = h.get(k)
                    return None if v is None or not math.isfinite(float(v)) else \
                        float(v) * scale
                events.append((int(h["time_ns"]), 2, HitRecord(
                    time=_tick_time(int(h["time_ns"]), tb), channel=c, param_id=c,
                    amplitude=float(h["amplitude_V"]), duration=float(h["duration_s"]),
                    energy=float(h["energy_V2s"]) * 1e14, rms=float(h.get("rms_V", 0.0)),
                    threshold=opt("threshold_V"), rise_time=opt("rise_time_s"),
                    counts=int(h["counts"]) if h.get("counts") is not None else None,
                    trai=_trai(h, trai_of_row), status=0)))
        for _, kind, ev in sorted(events, key=lambda e: (e[0], e[1])):
            if kind == 2:
                pri.write_hit(ev)
            else:
                pri.write_marker(ev)
    return tra_p, pri_p
