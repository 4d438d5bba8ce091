"""AE hits: waveform files read by obspy (MiniSEED written), with a JSON side-car.

One file per run; one trace per channel per triggered hit, ``stats.starttime`` the
record's first sample, 10 MHz, volts after the preamplifier. The side-car
``<file>.json`` (``run.mseed.json``; ``run.json`` is accepted too) holds ``gain_db``,
``trigger_v``, ``sensor``, optionally ``pretrigger_samples`` and ``record_start_ns``
(one integer per trace, ns since 1970: MiniSEED keeps only microseconds), optionally
``record_ids`` (the trace id of each ``record_start_ns`` entry), ``record_hit_index``
(the hit number of each trace), ``run_start_ns`` and any extra keys (``run`` ...).
With ``record_start_ns`` the traces come back in the side-car's order with its exact
start times, and each trace gets ``stats.ae`` (``record_start_ns``, ``hit_index``,
``run_time_ns``, ``sample_offset``) as the virtual lab's traces have. The side-car is
parsed with `json.loads` and validated; it is never evaluated.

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

__all__ = ["read_ae", "write_ae", "detect_waveform_format", "sidecar_path", "REFUSED_FORMATS",
           "SIDECAR_TYPES"]

REFUSED_FORMATS = frozenset({"PICKLE"})
MSEED_RECORD_QUANTUM = 128  # smallest MiniSEED record length [bytes]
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
}


def sidecar_path(path) -> Path | None:
    """The side-car of ``path`` that exists (``<path>.json``, then ``<stem>.json``)."""
    p = Path(path)
    for cand in (p.with_name(p.name + ".json"), p.with_suffix(".json")):
        if cand != p and cand.is_file():
            return cand
    return None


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
            is_format = buffered_load_entry_point(ep.dist.name,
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
    prov = {"sha256": sha256_hex(raw), "format": fmt.lower(), "loader": LOADER_VERSION,
            "bytes": len(raw), "traces": len(st), "original_columns": sorted({t.id for t in st}),
            "sidecar": str(car) if car else None, "sidecar_sha256": car_sha}
    rec = RECORD_TYPES["ae"](data=st, meta=meta, source=str(p), provenance=prov)
    if qc:
        from ..qc import check
        rec.qc.extend(check(rec))
    return rec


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


def write_ae(record, path, format: str = "MSEED"):
    """Write AE hits as MiniSEED plus the side-car ``<path>.json``.

    The side-car always gets ``record_start_ns`` (taken from the metadata when it
    has one entry per trace, else from the traces) and ``record_ids``: MiniSEED keeps
    start times to the microsecond and obspy returns its traces grouped by id, so
    these two lists restore the exact times and the record's trace order.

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
    st = st.copy()
    for tr in st:
        if tr.data.dtype.kind == "f" and tr.data.dtype != np.float32 \
                and tr.data.dtype != np.float64:
            tr.data = tr.data.astype(np.float64)
    kw = {}
    if format.upper() == "MSEED":
        kw["reclen"] = _record_length(st)
    st.write(str(path), format=format.upper(), **kw)
    meta = dict(record.meta)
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
