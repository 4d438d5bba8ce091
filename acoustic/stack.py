"""AE records as one 2-D array: the data model the fast kernels work on.

A run of triggered AE holds hundreds of records of equal length (16,384
samples at 10 MHz). `TraceStack` keeps them as one ``(n_records, n_samples)``
float64 array beside per-record channel ids and exact start times, so that
filters, detectors and features run over all records at once instead of one
obspy `Trace` at a time. Triggered systems such as Vallen's store each hit with
a length set by its duration: `stack_records` groups a run's records by length
into `RecordGroups` (one `TraceStack` per length, exactly the run's samples, no
padding); `stack_stream` builds one stack of equal-length records. Both take an
obspy `Stream` (or an `labdata.records.AEHits`) and are where bad input is refused:

- empty traces, mixed or disagreeing sampling rates (and, in `stack_stream`,
  mixed record lengths) -> `labdata.errors.InputError` naming the trace;
- a channel that is all zeros (or constant) -> QC flag ``dead_channel``
  (severity error); its records are kept but never yield hits.

Exact times. MiniSEED keeps microseconds only, and float seconds near
today's epoch resolve about 0.24 us, so record start times are integer
nanoseconds from the run start. The source, in order of preference:
``trace.stats.ae.record_start_ns`` (set by the virtual lab and by
`labdata.io.read_ae` from the side-car), the side-car list
``meta["record_start_ns"]`` (stream order), then ``stats.starttime``
(flagged: microsecond precision only).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labdata.errors import InputError
from labdata.records import QCFlag

from .kernels import row_checks

__all__ = ["TraceStack", "RecordGroups", "stack_stream", "stack_records", "utc_iso",
           "NOMINAL_SAMPLING_RATE_HZ"]

NOMINAL_SAMPLING_RATE_HZ = 10e6
# A rate read back through a float32 delta (SAC) differs by ~1e-8; more than this is a
# different rate, not rounding.
RATE_RTOL = 1e-6


@dataclass
class TraceStack:
    """Equal-length AE records of one run as a 2-D array.

    Attributes
    ----------
    data : numpy.ndarray
        ``(n_records, n_samples)`` samples. [V]
    ids : numpy.ndarray of str
        SEED id of each record's channel (``AE.S1..HHZ``).
    start_ns : numpy.ndarray of int64
        First-sample time of each record from the run start. [ns]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    run_start_ns : int
        Absolute run start (ns since 1970) the ``start_ns`` refer to. [ns]
    hit_index : numpy.ndarray of int
        DAQ record number of each trace (the same for the four channels of one trigger).
    qc : list of QCFlag
        Findings on the input.
    time_source : str
        Where the start times came from (``stats.ae``, ``side-car``, ``starttime``).
    """

    data: np.ndarray
    ids: np.ndarray
    start_ns: np.ndarray
    sampling_rate_hz: float
    run_start_ns: int = 0
    hit_index: np.ndarray | None = None
    qc: list = field(default_factory=list)
    time_source: str = "stats.ae"

    @property
    def n_records(self) -> int:
        return int(self.data.shape[0])

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[1])

    @property
    def sample_ns(self) -> float:
        """Sample interval. [ns]"""
        return 1e9 / self.sampling_rate_hz

    @property
    def channels(self) -> list[str]:
        return sorted(set(self.ids.tolist()))

    def with_data(self, data) -> "TraceStack":
        """A copy holding ``data`` (same shape) instead of this stack's samples."""
        if data.shape != self.data.shape:
            raise ValueError("with_data: shape differs")
        return TraceStack(data, self.ids, self.start_ns, self.sampling_rate_hz,
                          self.run_start_ns, self.hit_index, list(self.qc), self.time_source)


def utc_iso(ns):
    """Absolute times as ISO 8601 UTC strings with nanoseconds.

    Parameters
    ----------
    ns : int or array_like of int
        Nanoseconds since 1970-01-01T00:00:00Z (UTC, no leap seconds, as obspy and
        numpy count). [ns]

    Returns
    -------
    str or numpy.ndarray of str
        ``2014-06-02T09:00:00.123456789Z``: exact to the nanosecond (integer arithmetic
        of `numpy.datetime64`, no float seconds).
    """
    a = np.asarray(ns, dtype=np.int64).astype("datetime64[ns]")
    out = np.char.add(np.datetime_as_string(a, unit="ns"), "Z")
    return str(out) if out.ndim == 0 else out


def _record_times(traces, meta):
    """Absolute first-sample times [ns] and where they came from."""
    ae = [getattr(tr.stats, "ae", None) for tr in traces]
    if all(a is not None and "record_start_ns" in a for a in ae):
        return np.array([int(a["record_start_ns"]) for a in ae], dtype=np.int64), "stats.ae"
    side = (meta or {}).get("record_start_ns")
    if side is not None and not np.isscalar(side):
        side = list(side)
        if len(side) != len(traces):
            raise InputError(
                f"record_start_ns: the side-car lists {len(side)} record start times but the "
                f"stream holds {len(traces)} traces")
        return np.array([int(v) for v in side], dtype=np.int64), "side-car"
    return np.array([tr.stats.starttime.ns for tr in traces], dtype=np.int64), "starttime"


def _unwrap(stream, meta, source):
    if hasattr(stream, "data") and hasattr(stream, "meta") and not hasattr(stream, "traces"):
        meta = stream.meta if meta is None else meta
        source = getattr(stream, "source", source)
        stream = stream.data
    return stream, dict(meta or {}), source


@dataclass
class RecordGroups:
    """The records of one run, of any lengths, as equal-length `TraceStack` groups.

    Triggered AE systems (Vallen, Mistras) store each hit with a length set by its
    duration. The records are grouped by length; each group is one 2-D array of exactly
    its records' samples, so memory is the run's samples (no padding to the longest
    record). Per-record arrays are in stream order; ``groups[g][0]`` maps a group's
    rows to those positions.

    Attributes
    ----------
    groups : list of (numpy.ndarray, TraceStack)
        Stream positions of the group's rows and the group's stack (by length).
    ids : numpy.ndarray of str
        Channel of each record.
    start_ns : numpy.ndarray of int64
        First-sample time of each record from the run start. [ns]
    npts : numpy.ndarray of int64
        Samples of each record. [samples]
    hit_index : numpy.ndarray of int
        DAQ record number of each record.
    sampling_rate_hz : float
        Sampling rate. [Hz]
    run_start_ns : int
        Absolute run start, ns since 1970 (UTC). [ns]
    qc : list of QCFlag
        Findings on the input (``dead_channel``, ``time_precision``).
    time_source : str
        Where the start times came from.
    constant : numpy.ndarray of bool
        Records that are constant (dead).
    """

    groups: list
    ids: np.ndarray
    start_ns: np.ndarray
    npts: np.ndarray
    hit_index: np.ndarray
    sampling_rate_hz: float
    run_start_ns: int
    qc: list
    time_source: str
    constant: np.ndarray

    @property
    def n_records(self) -> int:
        return int(self.ids.size)

    @property
    def n_samples_total(self) -> int:
        """Samples of all records together. [samples]"""
        return int(self.npts.sum())

    @property
    def sample_ns(self) -> float:
        """Sample interval. [ns]"""
        return 1e9 / self.sampling_rate_hz

    @property
    def end_ns(self) -> np.ndarray:
        """End of each record (after its last sample) from the run start. [ns]"""
        return self.start_ns + np.rint(self.npts * self.sample_ns).astype(np.int64)

    @property
    def channels(self) -> list[str]:
        return sorted(set(self.ids.tolist()))

    @property
    def variable_length(self) -> bool:
        return len(self.groups) > 1


def stack_records(stream, meta=None, *, sampling_rate_hz=None,
                  source="<stream>") -> RecordGroups:
    """Validate a run's records and group them by length (see `RecordGroups`).

    Parameters
    ----------
    stream : obspy.Stream or labdata.records.AEHits
        Triggered records (one trace per channel per hit, any lengths) or continuous
        traces, in volts.
    meta : dict, optional
        Side-car metadata (``record_start_ns``, ``run_start_ns``, ``sampling_rate_hz``);
        taken from the record when ``stream`` is an `AEHits`.
    sampling_rate_hz : float, optional
        Expected sampling rate; default ``meta["sampling_rate_hz"]`` if given, else the
        traces' own (which must agree). [Hz]
    source : str
        Name used in error messages (file path).

    Returns
    -------
    RecordGroups

    Raises
    ------
    InputError
        No traces, an empty trace, mixed sampling rates or one that disagrees with the
        metadata, NaN samples, or side-car times that do not match the stream.
    """
    stream, meta, source = _unwrap(stream, meta, source)
    traces = list(stream)
    if not traces:
        raise InputError(f"{source}: the AE stream holds no traces")
    for i, tr in enumerate(traces):
        if tr.stats.npts == 0:
            raise InputError(f"{source}: trace {i} ({tr.id}) is empty (0 samples)")
    rates = np.array([float(tr.stats.sampling_rate) for tr in traces])
    expected = sampling_rate_hz or meta.get("sampling_rate_hz")
    ref = float(expected) if expected else rates[0]
    bad = np.flatnonzero(np.abs(rates - ref) > RATE_RTOL * ref)
    if bad.size:
        i = int(bad[0])
        what = "the metadata's" if expected else "trace 0's"
        raise InputError(
            f"{source}: trace {i} ({traces[i].id}) has sampling rate {rates[i]:.9g} Hz, "
            f"{what} is {ref:.9g} Hz; refusing to mix or guess rates")
    npts = np.array([tr.stats.npts for tr in traces], dtype=np.int64)
    ids = np.array([tr.id for tr in traces])
    abs_ns, time_source = _record_times(traces, meta)
    run_start = int(meta.get("run_start_ns") or abs_ns.min())
    hit_index = np.array([int(getattr(tr.stats, "ae", {}).get("hit_index", i))
                          if hasattr(tr.stats, "ae") else i for i, tr in enumerate(traces)])
    constant = np.zeros(len(traces), bool)
    groups = []
    for m in np.unique(npts):
        rows = np.flatnonzero(npts == m)
        data = np.vstack([traces[r].data for r in rows]).astype(np.float64, copy=False)
        finite, const = row_checks(np.ascontiguousarray(data))
        if not finite.all():
            i = int(rows[np.flatnonzero(~finite)[0]])
            raise InputError(f"{source}: trace {i} ({traces[i].id}) holds NaN or infinite "
                             "samples")
        constant[rows] = const
        groups.append((rows, TraceStack(data, ids[rows], abs_ns[rows] - run_start, ref,
                                        run_start, hit_index[rows], [], time_source)))
    qc = []
    if time_source == "starttime":
        qc.append(QCFlag("time_precision", "info",
                         "record start times taken from stats.starttime (MiniSEED keeps "
                         "microseconds only); arrival times are good to 1 us at best"))
    for ch in sorted(set(ids.tolist())):
        sel = ids == ch
        if np.all(constant[sel]):
            first = float(traces[int(np.flatnonzero(sel)[0])].data[0])
            qc.append(QCFlag("dead_channel", "error",
                             f"channel {ch} is constant ({first:g} V) in all "
                             f"{int(sel.sum())} records: sensor or cable dead; no hits taken "
                             "from it", channel=ch, value=first))
    return RecordGroups(groups, ids, abs_ns - run_start, npts, hit_index, ref, run_start, qc,
                        time_source, constant)


def stack_stream(stream, meta=None, *, sampling_rate_hz=None, source="<stream>") -> TraceStack:
    """Build one `TraceStack` from records of equal length.

    The parameters and checks are those of `stack_records`; records of different lengths
    are refused here (`stack_records` groups them, as `acoustic.analysis.analyse_run`
    does).

    Returns
    -------
    TraceStack

    Raises
    ------
    InputError
        As `stack_records`, and records of different lengths.
    """
    g = stack_records(stream, meta, sampling_rate_hz=sampling_rate_hz, source=source)
    if g.variable_length:
        raise InputError(f"{source}: traces of different lengths "
                         f"{sorted(set(g.npts.tolist()))[:6]} samples; one 2-D stack needs "
                         "equal lengths (stack_records groups variable-length records)")
    st = g.groups[0][1]
    st.qc = list(g.qc)
    return st
