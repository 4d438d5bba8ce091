"""bitrock's hit features against an acquisition system's own (Vallen pridb).

`compare_hits` pairs each hit of the acquisition's table (`labdata.io.vallen.
read_vallen_hits`) with bitrock's hit on the same channel and transient record whose
first threshold crossing is nearest in time (within ``max_dt_s``), and reports per
pair the differences of amplitude (dB), energy (ratio), rise time, duration and counts.
The two sides differ by design where their definitions do (band-pass, threshold, hit
definition time, noise subtraction, preamp gain): the table shows by how much, hit by
hit, so that a user can see which definition moves which feature.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["compare_hits", "COMPARE_COLUMNS"]

COMPARE_COLUMNS = ("channel", "record", "set_id", "time_ns", "dt_crossing_s",
                   "amplitude_dB", "amplitude_dB_acq", "d_amplitude_dB",
                   "energy_V2s", "energy_V2s_acq", "energy_ratio",
                   "rise_time_s", "rise_time_s_acq", "d_rise_time_s",
                   "duration_s", "duration_s_acq", "d_duration_s",
                   "counts", "counts_acq", "d_counts")


def compare_hits(hits: pd.DataFrame, acq: pd.DataFrame, sampling_rate_hz, max_dt_s=200e-6):
    """Pair bitrock's hits with the acquisition system's and difference their features.

    Parameters
    ----------
    hits : pandas.DataFrame
        `acoustic.analysis.AERunResult.hits` (``channel``, ``record``,
        ``first_crossing_ns`` on the run clock, features).
    acq : pandas.DataFrame
        The acquisition's hits (`labdata.io.vallen.read_vallen_hits`: ``channel``,
        ``trai``, ``time_ns`` on the same clock, features).
    sampling_rate_hz : float
        Sampling rate (for the report). [Hz]
    max_dt_s : float
        Largest first-crossing difference of a pair. [s]

    Returns
    -------
    (pandas.DataFrame, dict)
        One row per pair (`COMPARE_COLUMNS`; ``*_acq`` the acquisition's values,
        ``d_*`` ours minus theirs, ``energy_ratio`` ours / theirs) and a summary:
        ``pairs``, ``unmatched_acquisition``, ``unmatched_bitrock``, and the median and
        95th-percentile absolute difference of each feature.
    """
    rows = []
    used = set()
    max_dt_ns = max_dt_s * 1e9
    by_key = {k: g for k, g in hits.groupby(["channel", "record"])} if len(hits) else {}
    for _, a in acq.iterrows():
        g = by_key.get((a["channel"], int(a["trai"])))
        if g is None:
            continue
        d = (g["first_crossing_ns"] - a["time_ns"]).abs()
        d = d[~d.index.isin(used)]
        if not len(d) or d.min() > max_dt_ns:
            continue
        i = d.idxmin()
        used.add(i)
        h = hits.loc[i]
        rows.append({
            "channel": a["channel"], "record": int(a["trai"]), "set_id": int(a["set_id"]),
            "time_ns": int(a["time_ns"]),
            "dt_crossing_s": (int(h["first_crossing_ns"]) - int(a["time_ns"])) * 1e-9,
            "amplitude_dB": h["amplitude_dB"], "amplitude_dB_acq": a["amplitude_dB"],
            "d_amplitude_dB": h["amplitude_dB"] - a["amplitude_dB"],
            "energy_V2s": h["energy_V2s"], "energy_V2s_acq": a["energy_V2s"],
            "energy_ratio": h["energy_V2s"] / a["energy_V2s"] if a["energy_V2s"] else np.nan,
            "rise_time_s": h["rise_time_s"], "rise_time_s_acq": a["rise_time_s"],
            "d_rise_time_s": h["rise_time_s"] - a["rise_time_s"],
            "duration_s": h["duration_s"], "duration_s_acq": a["duration_s"],
            "d_duration_s": h["duration_s"] - a["duration_s"],
            "counts": h["counts"], "counts_acq": a["counts"],
            "d_counts": h["counts"] - a["counts"]})
    out = pd.DataFrame(rows, columns=list(COMPARE_COLUMNS))
    summary = {"pairs": int(len(out)), "unmatched_acquisition": int(len(acq) - len(out)),
               "unmatched_bitrock": int(len(hits) - len(out)),
               "sampling_rate_hz": float(sampling_rate_hz)}
    for c in ("d_amplitude_dB", "d_rise_time_s", "d_duration_s", "d_counts"):
        v = np.abs(out[c].to_numpy(dtype=float))
        summary[f"median_abs_{c}"] = float(np.nanmedian(v)) if v.size else None
        summary[f"p95_abs_{c}"] = float(np.nanpercentile(v, 95)) if v.size else None
    r = out["energy_ratio"].to_numpy(dtype=float)
    summary["median_energy_ratio"] = float(np.nanmedian(r)) if r.size else None
    return out, summary
