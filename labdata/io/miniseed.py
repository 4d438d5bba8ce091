"""AE hits: waveform files read by obspy (MiniSEED written), with a JSON side-car.

One file per run; one trace per channel per triggered hit, ``stats.starttime`` the
record's first sample, 10 MHz, volts after the preamplifier. The side-car
``<file>.json`` (``run.mseed.json``; ``run.json`` is accepted too) holds ``gain_db``,
``trigger_v``, ``sensor``, optionally ``pretrigger_samples`` and ``record_start_ns``
(one integer per trace, ns since 1970: MiniSEED keeps only microseconds), optionally
``record_ids`` (the trace id of each ``record_start_ns`` entry), ``record_hit_index``
(the hit number of each trace), ``run_start_ns``, ``adc_step_v`` and ``adc_float_dtype``
(see below) and any extra keys (``run`` ...).
With ``record_start_ns`` the traces come back in the side-car's order with its exact
start times, and each trace gets ``stats.ae`` (``record_start_ns``, ``hit_index``,
``run_time_ns``, ``sample_offset``) as the virtual lab's traces have. The side-car is
parsed with `json.loads` and validated; it is never evaluated.

Digitised records are stored as ADC counts: when every sample of every trace is an
integer multiple of one step ``q`` (the DAQ's LSB, taken from ``meta["adc_step_v"]`` or
detected from the samples), `write_ae` writes int32 counts, STEIM2-compressed (about a
quarter of float32), sets ``stats.calib = q`` and puts ``"adc_step_v": q`` [V] and the
traces' float dtype (``"adc_float_dtype"``) in the side-car. MiniSEED has no field for
``calib`` (readers return 1.0), and obspy never applies it, so `read_ae` scales the
integer traces itself: ``volts = counts x q`` in float64, cast to ``adc_float_dtype``
(float64 when absent), with ``stats.calib`` then 1.0. The writer keeps counts only
when that product reproduces every written sample bit for bit (a ``-0.0`` does not),
so the round trip is exact; other records are written as float as before. Traces that
are float in the file are never scaled. Each STEIM2 trace is one MiniSEED record (of
its own length): split records of traces that overlap in time, as pre-trigger samples
do, could not be joined back unambiguously.

Any waveform format obspy reads is accepted -- except PICKLE: unpickling a user file
can run arbitrary code, so a ``format="PICKLE"`` request and a file that obspy's
detection would take for a pickle are both refused. The format is detected here with
each obspy plugin's ``isFormat`` (PICKLE left out: obspy's pickle check itself
unpickles the file; a pickle is recognised here from its first bytes) and then passed
explicitly to `obspy.read`, so obspy's own autodetection never runs.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputError
from ..jsonio import to_jsonable
from .assemble import LOADER_VERSION, RECORD_TYPES, sha256_hex

__all__ = ["read_ae", "write_ae", "ae_record", "calibration_flags", "OPTIONAL_CALIBRATION", "adc_counts", "detect_adc_step", "detect_waveform_format",
           "sidecar_path", "REFUSED_FORMATS", "SIDECAR_TYPES"]

REFUSED_FORMATS = frozenset({"PICKLE"})
MSEED_RECORD_QUANTUM = 128  # smallest MiniSEED record length [bytes]
# STEIM2 stores first differences in at most 30 bits: counts within +-(2^28 - 1) keep
# every difference encodable.
MAX_ADC_COUNT = 2 ** 28 - 1
ADC_FLOAT_DTYPES = ("float32", "float64")
# libmseed's greedy STEIM2 packing takes ~1.2x the per-difference bound of
# `_steim2_bytes` (measured on virtual-lab records: 1.12-1.22).
_STEIM2_PACKING = 1.25
MAX_RECORD_LENGTH = 1 << 20  # longest MiniSEED record obspy writes [bytes]
# GSE2 stores calib with three significant digits ("%10.2e"): a side-car step within
# that precision agrees with it.
CALIB_REL_TOL = 5e-3
# side-car key -> (allowed Python types, description); bool is never a number here.
SIDECAR_TYPES = {
    "gain_db": ((int, float), "preamplifier gain [dB]"),
    "trigger_v": ((int, float), "trigger level [V]"),
    "sensor": ((str,), "sensor description"),
    "pretrigger_samples": ((int,), "samples before the trigger"),
    "record_start_ns": ((list,), "first-sample time of each trace [ns since 1970]"),
    "run": ((str, int), "run identifier"),
    "run_start_ns": ((int,), "start of the run [ns since 1970]"),
    "record_hit_index": ((list,), "hit number of each trace"),
    "adc_step_v": ((int, float), "ADC step of the integer-coded samples [V]"),
    "adc_float_dtype": ((str,), "float dtype of the samples in volts"),
}


def sidecar_path(path) -> Path | None:
    """The side-car of ``path`` that exists (``<path>.json``, then ``<stem>.json``)."""
    p = Path(path)
    for cand in (p.with_name(p.name + ".json"), p.with_suffix(".json")):
        if cand != p and cand.is_file():
            return cand
    return None


def _dist_name(ep) -> str:
    """The distribution that provides an obspy entry point: an importlib.metadata entry
    point's ``dist.name`` (obspy >= 1.4.1) or a pkg_resources one's ``project_name``
    (obspy 1.4.0, whose ``dist`` has no ``name``)."""
    dist = getattr(ep, "dist", None)
    for attr in ("name", "project_name"):
        try:
            value = getattr(dist, attr)
        except AttributeError:
            continue
        if isinstance(value, str) and value:
            return value
    return "obspy"


def detect_waveform_format(path) -> str:
    """Name of the obspy waveform format of ``path``; PICKLE is refused.

    Raises
    ------
    FormatError
        The file is a pickle, or no obspy plugin recognises it.
    """
    from obspy.core.util.base import ENTRY_POINTS, buffered_load_entry_point
    eps = ENTRY_POINTS["waveform"]
    if looks_like_pickle(path):
        raise FormatError(path, "refused: the file is a Python pickle (unpickling can run "
                          "arbitrary code); export the waveforms as MiniSEED")
    for name, ep in eps.items():
        if name in REFUSED_FORMATS:
            continue
        try:
            is_format = buffered_load_entry_point(_dist_name(ep),
                                                  f"obspy.plugin.waveform.{name}", "isFormat")
        except Exception:  # a plugin that fails to import cannot be the format
            continue
        if _safe(is_format, path):
            return name
    raise FormatError(path, "not a waveform format obspy reads (MiniSEED, SAC, SEG-Y, ...)")


def looks_like_pickle(path) -> bool:
    """True for a pickle, judged from its first bytes only.

    obspy's own PICKLE ``isFormat`` calls ``pickle.load`` to decide, i.e. it already
    runs the file; it must never be called on user input.
    """
    with open(path, "rb") as f:
        head = f.read(128)
    return (len(head) >= 2 and head[0] == 0x80 and 2 <= head[1] <= 5) \
        or b"obspy.core.stream" in head


def _safe(fn, path):
    try:
        return bool(fn(str(path)))
    except Exception:  # isFormat functions may raise on foreign bytes: "not this format"
        return False


def _validate_sidecar(obj, path, ntraces, joinable=False):
    if not isinstance(obj, dict):
        raise FormatError(path, f"side-car must be a JSON object, got {type(obj).__name__}")
    for key, (types, what) in SIDECAR_TYPES.items():
        if key not in obj or obj[key] is None:
            continue
        v = obj[key]
        if isinstance(v, bool) or not isinstance(v, types):
            raise FormatError(path, f"side-car {key!r} ({what}) must be "
                              f"{' or '.join(t.__name__ for t in types)}, got {v!r}",
                              channel=key)
        if isinstance(v, float) and not math.isfinite(v):
            raise FormatError(path, f"side-car {key!r} must be finite, got {v!r}", channel=key)
    if obj.get("trigger_v") is not None and obj["trigger_v"] <= 0:
        raise FormatError(path, f"side-car 'trigger_v' must be > 0 V, got {obj['trigger_v']}",
                          channel="trigger_v")
    step = obj.get("adc_step_v")
    if step is not None and not step > 0:
        raise FormatError(path, f"side-car 'adc_step_v' (ADC step) must be > 0 V, got {step!r}",
                          channel="adc_step_v")
    if obj.get("adc_float_dtype") is not None and obj["adc_float_dtype"] not in ADC_FLOAT_DTYPES:
        raise FormatError(path, f"side-car 'adc_float_dtype' must be one of {ADC_FLOAT_DTYPES}, "
                          f"got {obj['adc_float_dtype']!r}", channel="adc_float_dtype")
    if obj.get("pretrigger_samples") is not None and obj["pretrigger_samples"] < 0:
        raise FormatError(path, "side-car 'pretrigger_samples' must be >= 0",
                          channel="pretrigger_samples")
    ns = obj.get("record_start_ns")
    if ns is not None:
        if not all(isinstance(x, int) and not isinstance(x, bool) for x in ns):
            raise FormatError(path, "side-car 'record_start_ns' must be a list of integers [ns]",
                              channel="record_start_ns")
        if len(ns) != ntraces and not (joinable and len(ns) < ntraces):
            raise FormatError(path, f"side-car 'record_start_ns' has {len(ns)} entries, the "
                              f"waveform file has {ntraces} traces", channel="record_start_ns")
    hits = obj.get("record_hit_index")
    if hits is not None and (ns is None or len(hits) != len(ns) or not all(
            isinstance(x, int) and not isinstance(x, bool) for x in hits)):
        raise FormatError(path, "side-car 'record_hit_index' must be integers pairing with "
                          "'record_start_ns'", channel="record_hit_index")
    ids = obj.get("record_ids")
    if ids is not None:
        if not (isinstance(ids, list) and all(isinstance(x, str) for x in ids)):
            raise FormatError(path, "side-car 'record_ids' must be a list of trace ids",
                              channel="record_ids")
        if ns is None or len(ids) != len(ns):
            raise FormatError(path, "side-car 'record_ids' must pair with 'record_start_ns' "
                              "(same length)", channel="record_ids")


def _restore_order(st, ns, ids, car):
    """Traces in the side-car's order, with its exact start times.

    obspy returns MiniSEED traces grouped by id; each trace is matched to the unused
    side-car entry of the same id (any id when ``record_ids`` is absent) nearest in time.
    """
    import bisect

    from obspy import Stream, UTCDateTime
    by_id = {}
    for i, v in enumerate(ns):
        by_id.setdefault(ids[i] if ids is not None else None, []).append((int(v), i))
    for lst in by_id.values():
        lst.sort()
    used = set()
    slots = [None] * len(ns)
    for tr in st:
        lst = by_id.get(tr.id if ids is not None else None, [])
        t_ns = tr.stats.starttime.ns
        k = bisect.bisect_left(lst, (t_ns, -1))
        best = None
        for j in range(max(0, k - 2), min(len(lst), k + 3)):
            if lst[j][1] not in used and (best is None or abs(lst[j][0] - t_ns)
                                          < abs(lst[best][0] - t_ns)):
                best = j
        if best is None:
            raise FormatError(car, f"inconsistent metadata: no record_start_ns entry left for "
                              f"trace {tr.id} starting {tr.stats.starttime}", channel=tr.id)
        v, i = lst[best]
        if abs(v - t_ns) > 1_000_000:
            raise FormatError(car, f"inconsistent metadata: record_start_ns gives "
                              f"{UTCDateTime(ns=v)} for trace {tr.id}, the file says "
                              f"{tr.stats.starttime}", channel=tr.id)
        used.add(i)
        tr.stats.starttime = UTCDateTime(ns=v)
        slots[i] = tr
    return Stream(slots)


def _attach_ae_stats(st, meta):
    """``trace.stats.ae``: the exact per-record times, as the virtual lab sets them.

    ``record_start_ns`` (absolute), ``hit_index`` (from ``record_hit_index``, else the
    trace's position), and with ``run_start_ns`` also ``run_time_ns`` and
    ``sample_offset`` (record start in run samples).
    """
    from obspy.core.util import AttribDict
    hits = meta.get("record_hit_index")
    run0 = meta.get("run_start_ns")
    for i, (tr, ns) in enumerate(zip(st, meta["record_start_ns"])):
        ae = AttribDict(record_start_ns=int(ns), hit_index=int(hits[i]) if hits else i)
        if isinstance(run0, int) and not isinstance(run0, bool):
            ae.run_time_ns = int(ns) - run0
            ae.sample_offset = int(round(ae.run_time_ns * tr.stats.sampling_rate / 1e9))
        tr.stats.ae = ae


def _join_split_records(st, expected, car):
    """Glue back traces that a MiniSEED writer split into records.

    At 10 MHz a record holding ``n`` samples ends ``n x 100 ns`` after it starts, and the
    next record's start is stored rounded to the microsecond: readers see a time tear
    and start a new trace. Pieces of one id that continue the previous piece within
    1 us are joined; the result must have as many traces as the side-car lists.
    """
    from obspy import Stream
    groups = []  # [first trace, [data pieces], end_ns]
    for tr in sorted(st, key=lambda t: (t.id, t.stats.starttime.ns)):
        fs = tr.stats.sampling_rate
        start = tr.stats.starttime.ns
        g = groups[-1] if groups else None
        if g is not None and g[0].id == tr.id and g[0].stats.sampling_rate == fs \
                and abs(start - g[2]) <= 1000:
            g[1].append(tr.data)
            g[2] += round(tr.stats.npts * 1e9 / fs)
            continue
        groups.append([tr, [tr.data], start + round(tr.stats.npts * 1e9 / fs)])
    out = []
    for first, pieces, _ in groups:
        if len(pieces) > 1:
            first.data = np.concatenate(pieces)
        out.append(first)
    if len(out) != expected:
        raise FormatError(car, f"side-car 'record_start_ns' has {expected} entries, the "
                          f"waveform file has {len(st)} traces ({len(out)} after joining "
                          f"split records)", channel="record_start_ns")
    return Stream(out)


def _counts_to_volts(st, step, dtype, car):
    """Integer traces -> volts (``counts x step`` [V]), in place; float traces are kept.

    ``stats.calib`` may be unset (1.0: MiniSEED cannot store it) or must equal the
    side-car's step; the scaled traces get ``calib = 1.0``: their samples are volts.
    """
    for tr in st:
        calib = float(tr.stats.calib)
        if calib != 1.0 and not math.isclose(calib, step, rel_tol=CALIB_REL_TOL):
            raise FormatError(car, f"side-car 'adc_step_v' = {step!r} V disagrees with "
                              f"stats.calib = {calib!r} of trace {tr.id} in the waveform file",
                              channel="adc_step_v")
        if tr.data.dtype.kind in "iu":
            tr.data = (tr.data.astype(np.float64) * step).astype(dtype)
            tr.stats.calib = 1.0


# STEIM2 packs first differences of b bits (two's complement) k to a 32-bit word:
# b <= 4: 7, 5: 6, 6: 5, 8: 4, 10: 3, 15: 2, 30: 1; the words one difference of b
# bits takes at best, by b (a difference m >= 0, or -m - 1 < 0, has b = bit_length + 1):
_STEIM2_WORDS_BY_BITS = 1.0 / np.array([7] * 5 + [6, 5, 4, 4, 3, 3] + [2] * 5 + [1] * 48,
                                       dtype=float)


def _steim2_bytes(counts) -> float:
    """Predicted STEIM2 size of one trace's counts [bytes], data frames only.

    From the bit widths of the first differences; a frame is 64 bytes, one control
    word and 15 data words, the first frame also holding the first and last sample.
    """
    d = np.diff(counts.astype(np.int64))
    n_by_bits = np.bincount(np.frexp(np.where(d >= 0, d, ~d))[1] + 1, minlength=64)
    return (n_by_bits @ _STEIM2_WORDS_BY_BITS[:len(n_by_bits)] * _STEIM2_PACKING + 3) * 64 / 15


def adc_counts(st, step, sizes=None):
    """int32 counts ``c`` with ``(c x step).astype(dtype)`` == every trace, bit for bit.

    Parameters
    ----------
    st : obspy.Stream
        Traces with float samples. [V]
    step : float
        Candidate ADC step. [V]
    sizes : list, optional
        Filled with each trace's predicted STEIM2 size (`_steim2_bytes`). [bytes]

    Returns
    -------
    list of numpy.ndarray or None
        One int32 array per trace; None when any sample is off the grid (or ``-0.0``,
        non-finite, or beyond +-(2^28 - 1) counts), or when a trace is not float.
    """
    if not (isinstance(step, (int, float)) and not isinstance(step, bool)
            and math.isfinite(step) and step > 0):
        return None
    out = []
    for tr in st:
        d = tr.data
        if d.dtype not in (np.float32, np.float64) or not np.isfinite(d).all():
            return None
        c = np.rint(d.astype(np.float64) / step)
        if c.size and np.abs(c).max() > MAX_ADC_COUNT:
            return None
        c = c.astype(np.int32)
        # the reader's exact operation, compared bitwise so that a -0.0 is not lost
        back = (c.astype(np.float64) * step).astype(d.dtype)
        if not np.array_equal(back.view(f"u{d.itemsize}"), d.view(f"u{d.itemsize}")):
            return None
        out.append(c)
        if sizes is not None:
            sizes.append(_steim2_bytes(c))
    return out


def detect_adc_step(st):
    """The ADC step of ``st``'s samples and their counts, or ``(None, None)``.

    The candidates, from the first trace that is not all zeros, are its smallest
    non-zero magnitude and its smallest gap between distinct values (as is, and as the
    largest magnitude over its rounded count); the first that `adc_counts` accepts for
    every trace wins.

    Returns
    -------
    (float or None, list of numpy.ndarray or None)
        Step [V] and the int32 counts of each trace.
    """
    for tr in st:
        d = tr.data
        if d.dtype.kind != "f" or not np.isfinite(d).all():
            return None, None
        u = np.unique(d.astype(np.float64))
        if u.size < 2 and not (u.size == 1 and u[0] != 0):
            continue  # an all-zero trace fits every grid
        cands = []
        nz = np.abs(u[u != 0])
        if nz.size:
            cands.append(float(nz.min()))
        if u.size >= 2:
            # a difference of two products k*q is q only to rounding: snap it to the
            # largest magnitude, which is an exact product
            gap = float(np.diff(u).min())
            cands.append(gap)
            top = float(max(abs(u[0]), abs(u[-1])))
            if gap > 0 and top / gap <= MAX_ADC_COUNT:
                cands.append(top / round(top / gap))
        for q in cands:
            counts = adc_counts(st, q)
            if counts is not None:
                return q, counts
        return None, None
    return None, None


def read_ae(path, format: str | None = None, sidecar=None, qc: bool = True):
    """Read AE hits of one run as an `AEHits` record (obspy Stream + side-car metadata).

    Parameters
    ----------
    path : str or path
        Waveform file (MiniSEED or any obspy format but PICKLE).
    format : str, optional
        obspy format name; detected when omitted. ``"PICKLE"`` is refused.
    sidecar : str or path, optional
        Side-car JSON; by default ``<path>.json`` or ``<stem>.json`` when present.

    Raises
    ------
    FormatError
        Refused or unknown format, unreadable file, no traces, invalid side-car.
    """
    import obspy
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    raw = p.read_bytes()
    if not raw:
        raise FormatError(p, "empty file")
    if format is not None and format.upper() in REFUSED_FORMATS:
        raise FormatError(p, f"refused format {format!r}: unpickling a file can run arbitrary "
                          f"code; use MiniSEED")
    fmt = format.upper() if format else detect_waveform_format(p)
    if fmt == "MSEED" and len(raw) % MSEED_RECORD_QUANTUM:
        # records are 2^n >= 128 bytes long: a file of another size was cut short, and
        # readers would silently drop its partial last record
        raise FormatError(p, f"truncated MiniSEED file: {len(raw)} bytes is not a whole "
                          f"number of records (multiple of {MSEED_RECORD_QUANTUM} bytes)")
    try:
        st = obspy.read(str(p), format=fmt)
    except Exception as exc:  # obspy's readers raise many types on corrupt data
        raise FormatError(p, f"unreadable {fmt} file: {type(exc).__name__}: {exc}") from None
    if len(st) == 0:
        raise FormatError(p, "no traces")
    for tr in st:
        fs = float(tr.stats.sampling_rate)
        if not (math.isfinite(fs) and fs > 0):
            raise FormatError(p, f"sampling rate {fs} Hz as read by obspy's {fmt} reader: not "
                              f"a usable rate (SAC, for one, loses sub-microsecond sample "
                              f"spacings such as 10 MHz); export as MiniSEED", channel=tr.id)
    meta, car = {}, Path(sidecar) if sidecar else sidecar_path(p)
    car_sha = None
    if car is not None:
        text = Path(car).read_bytes()
        car_sha = sha256_hex(text)
        try:
            obj = json.loads(text.decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as exc:
            raise FormatError(car, f"side-car is not valid JSON: {exc}") from None
        _validate_sidecar(obj, car, len(st), joinable=fmt == "MSEED")
        meta = dict(obj)
    if meta.get("record_start_ns") and len(st) > len(meta["record_start_ns"]):
        st = _join_split_records(st, len(meta["record_start_ns"]), car)
    if meta.get("record_start_ns"):
        st = _restore_order(st, meta["record_start_ns"], meta.get("record_ids"), car)
        _attach_ae_stats(st, meta)
    if meta.get("adc_step_v") is not None:
        _counts_to_volts(st, float(meta["adc_step_v"]),
                         meta.get("adc_float_dtype") or "float64", car)
    return ae_record(st, meta, p, raw, fmt.lower(), car, car_sha, qc)


def ae_record(st, meta, path, raw, fmt, sidecar, sidecar_sha, qc=True):
    """An `AEHits` record with its provenance and the AE QC flags (any AE reader).

    Parameters
    ----------
    st : obspy.Stream
        Traces in volts.
    meta : dict
        Side-car metadata.
    path : Path
        The waveform file; ``raw`` its bytes (hashed).
    fmt : str
        Format name for the provenance.
    sidecar, sidecar_sha : str or None
        The metadata file and its sha256.
    qc : bool
        Run `labdata.qc.check` and `calibration_flags`.
    """
    prov = {"sha256": sha256_hex(raw), "format": fmt, "loader": LOADER_VERSION,
            "bytes": len(raw), "traces": len(st), "original_columns": sorted({t.id for t in st}),
            "sidecar": str(sidecar) if sidecar else None, "sidecar_sha256": sidecar_sha}
    rec = RECORD_TYPES["ae"](data=st, meta=meta, source=str(path), provenance=prov)
    if qc:
        from ..qc import check
        rec.qc.extend(check(rec))
        rec.qc.extend(calibration_flags(meta))
    return rec


# Optional calibration values of an AE run: missing, the run is analysed without them.
OPTIONAL_CALIBRATION = {
    "gain_db": ("warning", "no preamplifier gain in the metadata: amplitudes and energies are "
               "analysed at the recorded volts (0 dB assumed); set it with --gain-db"),
    "trigger_v": ("info", "no DAQ trigger level in the metadata: the b-value's completeness "
                 "magnitude comes from the detection threshold alone"),
}


def calibration_flags(meta) -> list:
    """QC warnings (``calibration_missing``) for each optional calibration value absent.

    Parameters
    ----------
    meta : dict
        Side-car metadata of an AE run.

    Returns
    -------
    list of QCFlag
        One ``calibration_missing`` flag (severity as `OPTIONAL_CALIBRATION` says) per
        key that is absent or null; the key is the flag's ``channel``.
    """
    from ..records import QCFlag
    return [QCFlag("calibration_missing", sev, msg, key)
            for key, (sev, msg) in OPTIONAL_CALIBRATION.items() if meta.get(key) is None]


def _record_length(st) -> int:
    """MiniSEED record length for ``st``: one record per trace when that wastes little.

    At 10 MHz the start of a follow-on record (after 1008 samples = 100.8 us) cannot be
    stored in microseconds and readers split the trace there; one record per trace
    avoids it. Record lengths are powers of two, so a trace of 2^k samples would need a
    record twice its size: then 4096-byte records are written and `read_ae` joins the
    pieces back using the side-car.
    """
    need = max(tr.data.nbytes for tr in st) + 64
    one = min(1 << 20, max(256, 1 << (need - 1).bit_length()))
    return one if one >= need and one <= 1.25 * need else 4096


def _writable(st, datas, calib=None):
    """New traces with ``datas`` and the header fields a waveform file keeps.

    A deep copy of the stream would copy every sample only to replace it; and a loaded
    trace's ``stats.mseed`` (encoding, record length of the file it came from) must not
    override what is written now, so only its quality flags are kept.
    """
    from obspy import Stream, Trace
    from obspy.core.util import AttribDict
    out = []
    for tr, d in zip(st, datas):
        s = tr.stats
        hdr = {k: s[k] for k in ("network", "station", "location", "channel", "starttime",
                                 "sampling_rate", "calib")}
        if calib is not None:
            hdr["calib"] = calib
        m = s.get("mseed")
        if m:
            hdr["mseed"] = AttribDict({k: m[k] for k in ("dataquality", "blkt1001") if k in m})
        out.append(Trace(data=d, header=hdr))
    return Stream(out)




def _write_steim2(st, sizes, path) -> bool:
    """Write int32 traces as STEIM2 MiniSEED, one record per trace; False if too long.

    ``sizes`` are the traces' predicted STEIM2 sizes [bytes] (from `adc_counts`).

    Records overlap in time (a record's pre-trigger samples may precede the end of
    the previous one on the same channel) and the continuation records of a split
    trace start at times MiniSEED rounds to the microsecond: pieces of overlapping
    traces could then not be told apart. One record per trace avoids splits; its
    length is the power of two above the trace's predicted size (a trace that does
    not fit after all is written again with a longer record). Traces of more than a
    1 MiB record return False: the caller writes them the split way.
    """
    import io

    from obspy import Stream
    lens = [max(256, 1 << math.ceil(math.log2(n + 64))) for n in sizes]
    if max(lens) > MAX_RECORD_LENGTH:
        return False
    chunks = []
    for reclen in sorted(set(lens)):
        sub = Stream([tr for tr, n in zip(st, lens) if n == reclen])
        buf = io.BytesIO()
        sub.write(buf, format="MSEED", encoding="STEIM2", reclen=reclen)
        if buf.tell() == reclen * len(sub):
            chunks.append(buf.getvalue())
            continue
        for tr in sub:  # a prediction fell short: double that trace's record until it fits
            n = reclen
            while True:
                one = io.BytesIO()
                Stream([tr]).write(one, format="MSEED", encoding="STEIM2", reclen=n)
                if one.tell() == n or n >= MAX_RECORD_LENGTH:
                    chunks.append(one.getvalue())
                    break
                n *= 2
    with open(path, "wb") as f:
        for c in chunks:
            f.write(c)
    return True


def write_ae(record, path, format: str = "MSEED"):
    """Write AE hits as MiniSEED plus the side-car ``<path>.json``.

    The side-car always gets ``record_start_ns`` (taken from the metadata when it
    has one entry per trace, else from the traces) and ``record_ids``: MiniSEED keeps
    start times to the microsecond and obspy returns its traces grouped by id, so
    these two lists restore the exact times and the record's trace order.

    Digitised records (every sample an integer multiple of one step: the ADC's LSB,
    ``record.meta["adc_step_v"]`` when given and exact, else detected) are written as
    STEIM2 int32 counts with ``"adc_step_v"`` and ``"adc_float_dtype"`` in the
    side-car, which `read_ae` turns back into the same floats bit for bit; any other
    record is written as float (float32 or float64, as its traces are).

    Parameters
    ----------
    record : AEHits
        Record whose ``data`` is an obspy Stream.
    path : str or path
        Output file (``.mseed``).
    """
    if format.upper() in REFUSED_FORMATS:
        raise InputError("write_ae: PICKLE is not written; use MSEED")
    st = record.data
    if not len(st):
        raise InputError("write_ae: the stream has no traces")
    meta = dict(record.meta)
    hint = meta.pop("adc_step_v", None)
    meta.pop("adc_float_dtype", None)
    if hint is not None and (isinstance(hint, bool) or not isinstance(hint, (int, float))
                             or not math.isfinite(hint) or hint <= 0):
        raise InputError(f"write_ae: meta['adc_step_v'] (ADC step) must be a finite step "
                         f"> 0 V, got {hint!r}")
    kw = {}
    fmt = format.upper()
    step, counts = None, None
    if fmt == "MSEED" and len({tr.data.dtype for tr in st}) == 1:
        sizes = []
        step, counts = hint, adc_counts(st, hint, sizes) if hint is not None else None
        if counts is None:
            step, counts = detect_adc_step(st)
            sizes = []
            if counts is not None:
                counts = adc_counts(st, step, sizes)
    if counts is not None:
        meta["adc_step_v"] = float(step)
        meta["adc_float_dtype"] = str(st[0].data.dtype)
        st = _writable(st, counts, calib=float(step))
        kw["encoding"] = "STEIM2"
    else:
        st = _writable(st, [tr.data.astype(np.float64) if tr.data.dtype.kind == "f"
                            and tr.data.dtype not in (np.float32, np.float64) else tr.data
                            for tr in st])
    if not (counts is not None and _write_steim2(st, sizes, path)):
        if fmt == "MSEED":
            kw["reclen"] = _record_length(st)
        st.write(str(path), format=fmt, **kw)
    ns = meta.get("record_start_ns")
    if not (isinstance(ns, list) and len(ns) == len(st)):
        meta["record_start_ns"] = [int(tr.stats.starttime.ns) for tr in record.data]
    meta["record_ids"] = [tr.id for tr in record.data]
    ae = [getattr(tr.stats, "ae", None) for tr in record.data]
    if "record_hit_index" not in meta and all(a is not None and "hit_index" in a for a in ae):
        meta["record_hit_index"] = [int(a["hit_index"]) for a in ae]
    with open(os.fspath(path) + ".json", "w", encoding="utf-8") as f:
        json.dump(to_jsonable(meta), f, indent=1, sort_keys=True)
    return path
