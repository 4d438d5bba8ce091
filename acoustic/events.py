"""Events: hits of one source seen by several sensors, and event rates.

`associate` groups hits whose arrival times (integer ns from the run start)
fall within a coincidence window after the earliest unassigned hit, one hit
per channel. It is the hit-table equivalent of
`obspy.signal.trigger.coincidence_trigger`, with two differences that matter
at 10 MHz:

- times are run-relative integer nanoseconds, not `UTCDateTime` floats (an
  absolute epoch near today resolves only ~0.24 us);
- a later hit on a channel already in the event is a *re-trigger* of that
  channel (a reflection or the coda re-crossing after the lockout): it is
  marked and can neither join the event nor start a new one within the
  window. With ``coincidence_trigger`` the same is obtained only when the
  off-extension covers the largest inter-sensor travel time; otherwise a
  re-trigger can be reported as a new event's first arrival.

`coincidence_events` runs obspy's own `coincidence_trigger` on STA/LTA of
continuous records, on run-relative times, with an off-extension that covers
the travel time (both pitfalls are shown in the tests).

Event rate: events per second in the drilling window. When a channel reached
the DAQ's record cap, triggers after the last record were lost: the rate over
the window is a lower bound (``censored``) and the rate over the live part
(from the window start to the end of the last record) is given beside it.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from obspy import Stream, Trace, UTCDateTime
from obspy.signal.trigger import coincidence_trigger

from labdata.errors import InputError

__all__ = ["associate", "coincidence_events", "event_rate", "sliding_event_rate",
           "EVENT_COLUMNS"]

EVENT_COLUMNS = ("event", "first_channel", "first_arrival_ns", "first_arrival_s",
                 "n_channels", "channels", "amplitude_dB", "amplitude_V", "energy_V2s",
                 "energy_sum_V2s", "clipped")


def associate(hits: pd.DataFrame, window_s, min_channels=2):
    """Group hits into events by coincidence across channels.

    Parameters
    ----------
    hits : pandas.DataFrame
        Hit table with ``channel``, ``arrival_ns`` (run-relative), ``amplitude_V``,
        ``amplitude_dB``, ``energy_V2s`` and optionally ``clipped``. Gains ``event``
        (-1 for none) and ``retrigger`` columns (in place).
    window_s : float
        Coincidence window after the first arrival; at least the largest inter-sensor
        travel time (sensor spacing / wave speed). [s]
    min_channels : int
        Channels an event needs. [-]

    Returns
    -------
    pandas.DataFrame
        One row per event: `EVENT_COLUMNS` plus ``dt_<channel>_s`` (arrival minus the
        first arrival; NaN where the channel has no hit). ``energy_V2s`` and
        ``amplitude_V`` are those of the first-arrival hit (the sensor nearest the
        source); ``energy_sum_V2s`` sums all channels.
    """
    if window_s <= 0:
        raise InputError(f"window_s: the coincidence window must be positive, got {window_s!r}")
    if min_channels < 1:
        raise InputError(f"min_channels: expected >= 1, got {min_channels!r}")
    w_ns = int(round(window_s * 1e9))
    n = len(hits)
    ev = np.full(n, -1, dtype=np.int64)
    retrig = np.zeros(n, bool)
    channels = sorted(set(hits["channel"])) if n else []
    order = np.argsort(hits["arrival_ns"].to_numpy(), kind="stable") if n else np.zeros(0, int)
    t = hits["arrival_ns"].to_numpy()[order] if n else np.zeros(0, np.int64)
    ch = hits["channel"].to_numpy()[order] if n else np.zeros(0, str)
    used = np.zeros(n, bool)
    rows = []
    col = {c: hits[c].to_numpy() for c in ("amplitude_dB", "amplitude_V", "energy_V2s")}
    col["clipped"] = hits["clipped"].to_numpy() if "clipped" in hits else np.zeros(n, bool)
    k = 0
    for i in range(n):
        if used[i]:
            continue
        members = {ch[i]: i}
        j = i + 1
        while j < n and t[j] - t[i] <= w_ns:
            if not used[j]:
                if ch[j] in members:
                    retrig[order[j]] = True
                    used[j] = True
                else:
                    members[ch[j]] = j
            j += 1
        used[i] = True
        if len(members) < min_channels:
            continue
        idx = [order[m] for m in members.values()]
        for m in members.values():
            used[m] = True
        ev[idx] = k
        first = order[i]
        row = {"event": k, "first_channel": ch[i], "first_arrival_ns": int(t[i]),
               "first_arrival_s": t[i] * 1e-9, "n_channels": len(members),
               "channels": ",".join(sorted(members)),
               "amplitude_dB": float(col["amplitude_dB"][idx].max()),
               "amplitude_V": float(col["amplitude_V"][first]),
               "energy_V2s": float(col["energy_V2s"][first]),
               "energy_sum_V2s": float(col["energy_V2s"][idx].sum()),
               "clipped": bool(col["clipped"][idx].any())}
        for c in channels:
            row[f"dt_{c}_s"] = ((int(t[members[c]]) - int(t[i])) * 1e-9 if c in members
                                else np.nan)
        rows.append(row)
        k += 1
    if n:
        hits["event"] = ev
        hits["retrigger"] = retrig
    else:
        hits["event"] = pd.Series([], dtype=np.int64)
        hits["retrigger"] = pd.Series([], dtype=bool)
    cols = list(EVENT_COLUMNS) + [f"dt_{c}_s" for c in channels]
    return pd.DataFrame(rows, columns=cols)


def coincidence_events(data, ids, start_ns, sampling_rate_hz, *, sta_s=20e-6, lta_s=300e-6,
                       on=4.0, off=1.5, min_channels=2, off_extension_s=60e-6,
                       epoch_ns=0) -> pd.DataFrame:
    """Events of continuous records with obspy's `coincidence_trigger` on STA/LTA.

    Parameters
    ----------
    data : numpy.ndarray
        ``(n_channels, n_samples)`` conditioned continuous records. [V]
    ids : sequence of str
        Channel id of each row.
    start_ns : sequence of int
        First-sample time of each row from the run start. [ns]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    sta_s, lta_s : float
        STA/LTA windows (turned into sample counts by rounding). [s]
    on, off : float
        Trigger levels. [-]
    min_channels : int
        Coincidence sum needed (each channel weighs 1). [-]
    off_extension_s : float
        ``trigger_off_extension``: must cover the largest inter-sensor travel time, or a
        channel's re-trigger can open a new event as its "first arrival". [s]
    epoch_ns : int
        Absolute time the run-relative times are put on before obspy sees them. Keep 0:
        obspy turns trigger times into float seconds, which near today's epoch resolve
        only ~0.24 us (the parameter exists to show it; see the tests). [ns]

    Returns
    -------
    pandas.DataFrame
        ``first_arrival_ns`` (run-relative), ``first_channel``, ``channels``,
        ``n_channels``, ``duration_s``, one row per event.
    """
    from .hits import sta_lta
    cf = sta_lta(data, sampling_rate_hz, sta_s, lta_s, "classic")
    st = Stream()
    for row, tid, t0 in zip(cf, ids, start_ns):
        tr = Trace(row)
        net, sta_, loc, cha = (str(tid).split(".") + ["", "", ""])[:4]
        tr.stats.network, tr.stats.station, tr.stats.location, tr.stats.channel = \
            net, sta_, loc, cha
        tr.stats.sampling_rate = sampling_rate_hz
        tr.stats.starttime = UTCDateTime(ns=int(epoch_ns) + int(t0))
        st.append(tr)
    trig = coincidence_trigger(None, on, off, st, min_channels,
                               trigger_off_extension=off_extension_s)
    rows = []
    for ev in trig:
        rows.append({"first_arrival_ns": int(ev["time"].ns) - int(epoch_ns),
                     "first_channel": ev["trace_ids"][0],
                     "channels": ",".join(sorted(ev["trace_ids"])),
                     "n_channels": len(ev["trace_ids"]), "duration_s": float(ev["duration"])})
    return pd.DataFrame(rows, columns=["first_arrival_ns", "first_channel", "channels",
                                       "n_channels", "duration_s"])


def event_rate(events: pd.DataFrame, window_s, capped=False, last_record_end_s=None) -> dict:
    """Events per second in a drilling window.

    Parameters
    ----------
    events : pandas.DataFrame
        From `associate` (``first_arrival_s``).
    window_s : tuple of float
        Drilling window from the run start. [s]
    capped : bool
        A channel reached the DAQ's record cap.
    last_record_end_s : float, optional
        End of the last record (the DAQ was blind after it when capped). [s]

    Returns
    -------
    dict
        ``rate_per_s`` (events in the window / its length), ``events``, ``duration_s``,
        ``censored`` (True when capped: ``rate_per_s`` is a lower bound) and
        ``live_rate_per_s`` (over the window up to the last record's end when capped,
        else equal to ``rate_per_s``).
    """
    t0, t1 = float(window_s[0]), float(window_s[1])
    if not t1 > t0:
        raise InputError(f"drilling window: end {t1!r} s must be after start {t0!r} s")
    t = events["first_arrival_s"].to_numpy() if len(events) else np.zeros(0)
    n = int(np.sum((t >= t0) & (t < t1)))
    rate = n / (t1 - t0)
    live = rate
    if capped and last_record_end_s is not None and t0 < last_record_end_s < t1:
        live = int(np.sum((t >= t0) & (t < last_record_end_s))) / (last_record_end_s - t0)
    return {"rate_per_s": rate, "events": n, "duration_s": t1 - t0, "censored": bool(capped),
            "live_rate_per_s": live}


def sliding_event_rate(events: pd.DataFrame, window_s, width_s=1.0, step_s=0.5):
    """Event rate in sliding windows across the drilling window.

    Parameters
    ----------
    events : pandas.DataFrame
        From `associate`.
    window_s : tuple of float
        Drilling window. [s]
    width_s, step_s : float
        Sliding window width and step. [s]

    Returns
    -------
    pandas.DataFrame
        ``t_start_s, t_end_s, t_center_s, events, rate_per_s``.
    """
    if width_s <= 0 or step_s <= 0:
        raise InputError(f"sliding window: width_s and step_s must be positive, got "
                         f"{width_s!r}, {step_s!r}")
    t0, t1 = float(window_s[0]), float(window_s[1])
    t = np.sort(events["first_arrival_s"].to_numpy()) if len(events) else np.zeros(0)
    nwin = max(0, int(np.floor((t1 - t0 - width_s) / step_s + 1e-9)) + 1)
    starts = t0 + step_s * np.arange(nwin)
    ends = starts + width_s
    counts = np.searchsorted(t, ends, "left") - np.searchsorted(t, starts, "left")
    return pd.DataFrame({"t_start_s": starts, "t_end_s": ends, "t_center_s": starts + width_s / 2,
                         "events": counts, "rate_per_s": counts / width_s})
