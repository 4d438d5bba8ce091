"""The per-run AE pipeline: records -> conditioned stack -> hits -> features -> events.

`analyse_run` takes a run's AE (an `labdata.records.AEHits` or an obspy Stream
with its side-car metadata) and returns an `AERunResult`: the hit table, the
event table, a JSON-ready summary and the QC flags raised on the way. The
settings live in one `AEConfig`; the result keeps it, with the record's
provenance, so a number can be traced to how it was made.

Pipeline (each step documented in its module):

1. `acoustic.stack.stack_records` -- validation, exact run-relative times; records of
   different lengths (Vallen-style triggered hits) are grouped by length and every later
   step runs group by group on exactly their samples;
2. `acoustic.conditioning` -- linear detrend, zero-phase Butterworth band-pass
   in two bands (detection: the thesis's 50-300 kHz; measurement: 20 kHz-1 MHz,
   wide enough not to bias amplitude and energy of 50-300 kHz bursts, narrow
   enough to reject the rig's < 10 kHz noise), preamp gain removed;
3. noise floor per record from its pre-trigger samples (whole record when
   continuous), then per channel the median over its records; the threshold is
   ``threshold_sigma`` times the channel's detection-band noise;
4. `acoustic.hits.threshold_hits` (HDT/PDT/HLT and overlap splitting);
5. `acoustic.features.hit_features` (AIC onset, amplitude, energy, ...);
6. `acoustic.events.associate` (coincidence over the four sensors), event
   rate, energies and the b-value (`acoustic.bvalue`).

QC flags raised here: ``dead_channel`` (from the stack), ``clipping``
(records at the ADC rail; their hits are flagged and left out of the energy
means), ``capped`` (a channel reached the DAQ's record cap: the event rate is a
lower bound, censored), ``band_mismatch`` (the records' energy above the low
corner lies mostly outside the analysis band), ``noisy_records``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd

from labdata.errors import InputError
from labdata.records import QCFlag

from .bvalue import aki_utsu_bvalue
from .conditioning import (band_energy_fraction, condition_stack, detrend_linear, edge_samples,
                           gain_factor, noise_floor)
from .events import associate, event_rate, sliding_event_rate
from .features import REFERENCE_V, hit_features
from .hits import threshold_hits
from .kernels import flat_top_rows
from .location import locate_many
from .noise import (DEFAULT_FLATNESS, DEFAULT_SPREAD_SAMPLES, mark_noise, min_arrival_spread_s,
                    sensor_positions_m)
from .stack import stack_records, utc_iso

__all__ = ["AEConfig", "AERunResult", "analyse_run", "clipped_records", "summary_table",
           "DEFAULT_MAX_RECORDS_PER_CHANNEL"]

DEFAULT_MAX_RECORDS_PER_CHANNEL = 250   # the lab DAQ's cap


@dataclass(frozen=True)
class AEConfig:
    """Settings of the AE pipeline (defaults: the lab's set-up).

    Attributes
    ----------
    band_hz : tuple of float
        Detection band. [Hz]
    measure_band_hz : tuple of float
        Band for amplitude, energy, MARSE, signal strength, peak frequency. [Hz]
    corners : int
        Butterworth corners of both filters. [-]
    threshold_sigma : float
        Threshold in multiples of the channel's detection-band noise RMS. [-]
    threshold_min_v : float
        Lowest threshold allowed, at the sensor. [V]
    hdt_s, pdt_s, hlt_s : float
        Hit definition, peak definition and hit lockout times. [s]
    split : bool
        Split hits at a new burst inside the coda.
    pick_window_s : float
        Noise before the first crossing given to the AIC picker. [s]
    pick_on : {"auto", "detect", "measure"}
        Band the AIC picker reads (see `acoustic.features.hit_features`).
    pick_switch_ratio : float
        Peak-to-noise ratio below which ``"auto"`` picks on the detection band. [-]
    noise_guard_s : float
        Pre-trigger samples left out of the noise floor just before the trigger. [s]
    coincidence_window_s : float
        Window after an event's first arrival that its other hits must fall in;
        at least the largest inter-sensor travel time. [s]
    min_channels : int
        Channels an event needs. [-]
    max_records_per_channel : int
        The DAQ's cap; reaching it flags the run ``capped``. [-]
    full_scale_v : float or None
        ADC rail after the preamp (the lab's 10 V peak-to-peak: 5 V); ``None`` detects
        clipping as a flat top at each record's own maximum. [V]
    magnitude_bin : float
        Magnitude bin of the b-value fit (dB_AE/20 units; 0 = unbinned). [-]
    sliding_window_s, sliding_step_s : float
        Sliding event-rate window and step. [s]
    noise_rejection : bool
        Mark electrical transients as noise (`acoustic.noise`) and leave them out of the
        rates, energies and b-value.
    noise_spread_s : float or None
        Arrival spread below which an all-channel event is noise; ``None``: derived
        from ``sensor_locations_mm``, the wave speed and ``source_region_mm`` of the
        side-car, else `acoustic.noise.DEFAULT_SPREAD_SAMPLES` samples. [s]
    noise_flatness : float
        Spectral flatness from which a strong hit is broadband noise. [-]
    wave_speed_m_s : float or None
        Wave speed for the spread (default: the side-car's ``wave_speed_m_s``). [m/s]
    """

    band_hz: tuple = (50e3, 300e3)
    measure_band_hz: tuple = (20e3, 1e6)
    corners: int = 4
    threshold_sigma: float = 6.0
    threshold_min_v: float = 0.0
    hdt_s: float = 200e-6
    pdt_s: float = 50e-6
    hlt_s: float = 300e-6
    split: bool = True
    pick_window_s: float = 100e-6
    pick_on: str = "auto"
    pick_switch_ratio: float = 12.0
    noise_guard_s: float = 50e-6
    coincidence_window_s: float = 60e-6
    min_channels: int = 2
    max_records_per_channel: int = DEFAULT_MAX_RECORDS_PER_CHANNEL
    full_scale_v: float | None = 5.0
    magnitude_bin: float = 0.0
    sliding_window_s: float = 1.0
    sliding_step_s: float = 0.5
    noise_rejection: bool = True
    noise_spread_s: float | None = None
    noise_flatness: float = DEFAULT_FLATNESS
    wave_speed_m_s: float | None = None

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass
class AERunResult:
    """Results of one run (see `analyse_run`).

    Attributes
    ----------
    run : str
        Run id.
    hits : pandas.DataFrame
        One row per hit: ``row`` (trace in the stream), ``channel``, ``record`` (DAQ
        record), ``start_sample``, ``end_sample``, ``peak_sample``, ``onset_sample``,
        ``window_start_sample``, ``window_end_sample`` (indices in the record), the
        features of `acoustic.features` (``arrival_ns`` ... ``peak_frequency_Hz``;
        ``arrival_ns``/``arrival_s`` from the run start, ``arrival_abs_ns`` [ns since 1970]
        and ``arrival_utc`` (ISO 8601, ns) absolute), ``record_samples``,
        ``threshold_V``, and the flags ``split``, ``truncated`` (runs into the end of the
        searched samples), ``onset_unknown`` (already above threshold where the search
        starts: the coda of an earlier burst; joins no event), ``clipped``, ``near_edge``,
        ``retrigger``, ``event`` (-1: none).
    events : pandas.DataFrame
        One row per event (coincident hits), with ``first_arrival_abs_ns`` and
        ``first_arrival_utc`` beside the run-relative times, ``noise`` and
        ``noise_reason``, and, when the side-car gives ``sensor_locations_mm`` and a wave
        speed is known, the location from the hits' picks (`LOCATION_COLUMNS`: ``x_m``,
        ``y_m``, ``z_m``, their standard errors, ``location_rms_s``; NaN when not
        located).
    summary : dict
        Per-run figures (JSON-ready; keys carry units).
    qc : list of QCFlag
        Findings.
    config : AEConfig
        The settings used.
    noise : pandas.DataFrame
        Noise floor and threshold per channel.
    sliding_rate : pandas.DataFrame
        Event rate in sliding windows.
    """

    run: str
    hits: pd.DataFrame
    events: pd.DataFrame
    summary: dict
    qc: list
    config: AEConfig
    noise: pd.DataFrame
    sliding_rate: pd.DataFrame = field(default_factory=pd.DataFrame)

    def to_dict(self, hits=False) -> dict:
        out = {"run": self.run, "summary": self.summary,
               "qc": [f.to_dict() for f in self.qc], "config": self.config.to_dict()}
        if hits:
            out["hits"] = self.hits
        return out


def clipped_records(raw, full_scale_v=None, run_length=3):
    """Records that reach the ADC rail.

    Parameters
    ----------
    raw : numpy.ndarray
        ``(n_records, n_samples)`` raw records. [V]
    full_scale_v : float, optional
        ADC rail (5 V for 10 V peak-to-peak). Without it a record counts as clipped when
        its largest magnitude repeats for ``run_length`` consecutive samples (a flat top).
        [V]
    run_length : int
        Consecutive samples at the rail that make a clip. [samples]

    Returns
    -------
    numpy.ndarray of bool
        Per record.
    """
    if full_scale_v is not None and np.isnan(full_scale_v):
        return np.zeros(np.shape(raw)[0], bool)      # no rail: nothing reaches it
    if run_length >= 1:
        # one pass per record, no |raw| copy of the whole run
        return flat_top_rows(np.ascontiguousarray(raw, dtype=np.float64),
                             np.nan if full_scale_v is None else float(full_scale_v),
                             int(run_length))
    a = np.abs(np.asarray(raw, dtype=float))
    # 1e-3 below the rail: an ADC code or two under full scale still counts
    top = a.max(axis=1) if full_scale_v is None else np.full(a.shape[0],
                                                             float(full_scale_v) * 0.999)
    out = np.zeros(a.shape[0], bool)
    # only records with run_length samples at their top can hold a flat top
    cand = np.flatnonzero((top > 0) & (np.sum(a >= top[:, None] * (1 - 1e-6), axis=1)
                                       >= run_length))
    for r in cand:
        at = np.concatenate([[0], (a[r] >= top[r] * (1 - 1e-6)).astype(np.int8), [0]])
        d = np.diff(at)
        out[r] = np.max(np.flatnonzero(d == -1) - np.flatnonzero(d == 1)) >= run_length
    return out


def _pretrigger(meta, fs, shortest, cfg, qc):
    """Noise window ``(i0, i1)`` of the pre-trigger samples (None: whole record), edge.

    Too few pre-trigger samples for a noise floor (after the filter edge and the guard)
    is not an error: the whole record's block median is used, with a QC warning.
    """
    pts = meta.get("pretrigger_samples")
    if pts is None and meta.get("pretrigger_s") is not None:
        pts = int(round(float(meta["pretrigger_s"]) * fs))
    edge = edge_samples(min(cfg.band_hz[0], cfg.measure_band_hz[0]), fs)
    if meta.get("continuous") or pts is None:
        return None, edge
    guard = int(round(cfg.noise_guard_s * fs))
    i1 = min(int(pts), int(shortest)) - guard
    if i1 - edge < 256:
        qc.append(QCFlag("short_pretrigger", "warning",
                         f"pretrigger_samples: {pts} pre-trigger samples leave {i1 - edge} for "
                         f"the noise floor after the {edge}-sample filter edge and the "
                         f"{guard}-sample guard (256 needed); the noise floor is the median "
                         "over 256-sample blocks of the whole record instead",
                         "pretrigger_samples", float(pts)))
        return None, edge
    return (edge, i1), edge


def _noise_spread(meta, recs, cfg, dead_ch):
    """Arrival spread below which an all-channel event is noise [s], and its basis."""
    floor = DEFAULT_SPREAD_SAMPLES / recs.sampling_rate_hz
    if cfg.noise_spread_s is not None:
        return float(cfg.noise_spread_s), "configured"
    live = [c for c in recs.channels if c not in dead_ch]
    pos = sensor_positions_m(meta, live)
    v = cfg.wave_speed_m_s or meta.get("wave_speed_m_s")
    if v and len(pos) == len(live) and len(live) >= 2:
        region = meta.get("source_region_mm")
        box = None if region is None else np.asarray(region, dtype=float) * 1e-3
        s_min = min_arrival_spread_s(np.array(list(pos.values())), float(v), box)
        where = "the source region" if region is not None else "the sensors' bounding box"
        if s_min > floor:
            return s_min, (f"smallest arrival spread of a source in {where} at "
                           f"{float(v):g} m/s")
        return floor, (f"{DEFAULT_SPREAD_SAMPLES} samples (the geometry allows "
                       f"{s_min * 1e6:.3g} us in {where})")
    return floor, f"{DEFAULT_SPREAD_SAMPLES} samples (no sensor geometry or wave speed)"


LOCATION_COLUMNS = ("x_m", "y_m", "z_m", "x_uncertainty_m", "y_uncertainty_m",
                    "z_uncertainty_m", "location_rms_s")


def _locate_events(hits, events, meta, recs, cfg, dead_ch):
    """Locate each signal event from its hits' picks (`acoustic.location.locate_many`).

    Needs ``sensor_locations_mm`` for the channels and a wave speed (config or side-car);
    the search box is ``source_region_mm`` (else the sensors' bounding box). Events with
    fewer than 4 picks (3D + origin) and noise events stay unlocated (NaN).
    """
    for c in LOCATION_COLUMNS:
        events[c] = np.nan
    v = cfg.wave_speed_m_s or meta.get("wave_speed_m_s")
    pos = sensor_positions_m(meta, recs.channels)
    if not (v and len(pos) >= 4 and len(events)):
        return
    region = meta.get("source_region_mm")
    box = None if region is None else np.asarray(region, dtype=float) * 1e-3
    chans = sorted(pos)
    col = {c: i for i, c in enumerate(chans)}
    ev_row = {e: i for i, e in enumerate(events["event"])}
    picks = np.full((len(events), len(chans)), np.nan)
    h = hits[(hits["event"] >= 0) & hits["channel"].isin(chans)]
    picks[[ev_row[e] for e in h["event"]], [col[c] for c in h["channel"]]] = \
        h["arrival_ns"].to_numpy() * 1e-9
    picks[events["noise"].to_numpy(bool)] = np.nan       # noise is not located
    r = locate_many(picks, np.array([pos[c] for c in chans]), float(v), box)
    events["x_m"], events["y_m"], events["z_m"] = r["xyz_m"].T
    (events["x_uncertainty_m"], events["y_uncertainty_m"],
     events["z_uncertainty_m"]) = r["uncertainty_m"].T
    events["location_rms_s"] = r["residual_rms_s"]


def _group_hits(groups, cond, thr, sig_m, dead, search_of, cfg, fs):
    """Threshold hits and their features, group by group; ``row`` = stream position."""
    parts = []
    for (rows, st), (det, mea) in zip(groups, cond):
        search = search_of(st.n_samples)
        skip = dead[rows]
        if search[1] - search[0] < 8:
            # too short to search past its filter edges: no hits (kept for the columns)
            search, skip = (0, st.n_samples), np.ones(len(rows), bool)
        safe_thr = np.where(np.isfinite(thr[rows]), thr[rows], 1.0)
        h = threshold_hits(det, safe_thr, fs, hdt_s=cfg.hdt_s, pdt_s=cfg.pdt_s,
                           hlt_s=cfg.hlt_s, search=search, split=cfg.split, dead=skip)
        h = hit_features(h, det, mea, fs, st.start_ns, sig_m[rows], hdt_s=cfg.hdt_s,
                         pdt_s=cfg.pdt_s, pick_window_s=cfg.pick_window_s, search=search,
                         pick_on=cfg.pick_on, switch_ratio=cfg.pick_switch_ratio,
                         flatness_band_hz=cfg.measure_band_hz)
        h["row"] = rows[h["row"].to_numpy().astype(np.int64)]
        parts.append(h)
    # column-wise numpy concatenation: pandas' concat of hundreds of frames is slower
    out = pd.DataFrame({c: np.concatenate([q[c].to_numpy() for q in parts])
                        for c in parts[0].columns}) if len(parts) > 1 else parts[0]
    return out.sort_values(["row", "start"], kind="stable").reset_index(drop=True)


def analyse_run(record, meta=None, config: AEConfig | None = None, *, gain_db=None,
                drilling_window_s=None) -> AERunResult:
    """Hits, events, event rate, energies and b-value of one run.

    Parameters
    ----------
    record : labdata.records.AEHits or obspy.Stream
        The run's AE: triggered records (one trace per channel per hit) or continuous
        traces, volts after the preamp.
    meta : dict, optional
        Side-car metadata when ``record`` is a bare Stream (``gain_db``,
        ``pretrigger_samples``, ``record_start_ns``, ``run``, ``continuous``, ...).
    config : AEConfig, optional
        Settings.
    gain_db : float, optional
        Preamp gain, overriding the metadata; when neither gives one the run is analysed
        at the recorded volts (0 dB) with a ``calibration_missing`` QC warning. [dB]
    drilling_window_s : tuple of float, optional
        Start and end of drilling from the run start, for the event rate; default
        ``meta["drilling_window_s"]`` or the span of the records. [s]

    Returns
    -------
    AERunResult

    Raises
    ------
    InputError
        Unusable input (see `acoustic.stack.stack_records`), a non-finite gain.
    """
    cfg = config or AEConfig()
    if meta is None:
        meta = dict(getattr(record, "meta", {}) or {})
    source = getattr(record, "source", "<stream>")
    run = str(meta.get("run") or getattr(record, "name", None) or "run")
    gain = meta.get("gain_db") if gain_db is None else gain_db
    gain_known = gain is not None
    if not gain_known:
        gain = 0.0
    gain_factor(gain)
    recs = stack_records(record, meta, source=source)
    qc: list[QCFlag] = list(recs.qc)
    if not gain_known:
        qc.append(QCFlag("calibration_missing", "warning",
                         "no preamp gain in the metadata or options: amplitudes (dB_AE), "
                         "energies and thresholds are at the recorded volts (0 dB); pass "
                         "gain_db (CLI --gain-db) to refer them to the sensor", "gain_db"))
    fs = recs.sampling_rate_hz
    noise_win, edge = _pretrigger(meta, fs, int(recs.npts.min()), cfg, qc)

    def search_of(m):
        return (edge, m - edge)

    n_rec = recs.n_records
    n_det, n_mea = np.zeros(n_rec), np.zeros(n_rec)
    clip = np.zeros(n_rec, bool)
    full_scale = meta.get("full_scale_v") or cfg.full_scale_v
    cond = []
    # The spectrum check needs no more than a few dozen records spread over the run.
    dead_ch = {f.channel for f in qc if f.code == "dead_channel"}
    dead = np.isin(recs.ids, list(dead_ch))
    live = np.flatnonzero(~dead)[::max(1, int(np.sum(~dead)) // 48)]
    frac = np.full(n_rec, np.nan)
    for rows, st in recs.groups:
        flat = st.with_data(detrend_linear(st.data))
        det = condition_stack(flat, gain, cfg.band_hz, cfg.corners, detrend=False).data
        mea = condition_stack(flat, gain, cfg.measure_band_hz, cfg.corners, detrend=False).data
        win = noise_win if noise_win is not None or st.n_samples >= 256 else (0, st.n_samples)
        n_det[rows] = noise_floor(det, win, block=min(256, st.n_samples))
        n_mea[rows] = noise_floor(mea, win, block=min(256, st.n_samples))
        clip[rows] = clipped_records(st.data, full_scale)
        pick = np.flatnonzero(np.isin(rows, live))
        if pick.size:
            frac[rows[pick]] = band_energy_fraction(flat.data[pick], fs, cfg.band_hz)
        cond.append((det, mea))
        del flat
    noise_rows = []
    thr = np.zeros(n_rec)
    sig_m = np.zeros(n_rec)
    for ch in recs.channels:
        sel = recs.ids == ch
        nd, nm = float(np.median(n_det[sel])), float(np.median(n_mea[sel]))
        t = max(cfg.threshold_sigma * nd, cfg.threshold_min_v)
        thr[sel] = t if t > 0 else np.inf
        sig_m[sel] = nm
        noisy = int(np.sum(n_det[sel] > 3 * nd))
        noise_rows.append({"channel": ch, "noise_rms_V": nd, "noise_rms_measure_V": nm,
                           "threshold_V": t, "threshold_dB": 20 * np.log10(t / REFERENCE_V)
                           if t > 0 else np.nan, "records": int(sel.sum()),
                           "noisy_records": noisy, "dead": ch in dead_ch})
        if noisy:
            qc.append(QCFlag("noisy_records", "info",
                             f"{noisy} of {int(sel.sum())} records on {ch} have a pre-trigger "
                             f"noise above 3x the channel's median ({nd:.3g} V): an earlier "
                             "burst's coda or interference; the channel median sets the "
                             "threshold", ch, noisy))
    thr[dead] = np.inf
    for ch in recs.channels:
        nclip = int(np.sum(clip & (recs.ids == ch)))
        if nclip:
            qc.append(QCFlag("clipping", "warning",
                             f"{nclip} records on {ch} reach the ADC rail; their hits' "
                             "amplitude and energy are lower bounds and are left out of the "
                             "energy means", ch, nclip))
    hits = _group_hits(recs.groups, cond, thr, sig_m, dead, search_of, cfg, fs)
    del cond
    rows_h = hits["row"].to_numpy().astype(np.int64)
    hits.insert(1, "channel", recs.ids[rows_h] if len(hits) else pd.Series([], dtype=str))
    hits.insert(2, "record", recs.hit_index[rows_h] if len(hits) else
                pd.Series([], dtype=np.int64))
    hits["threshold_V"] = thr[rows_h] if len(hits) else np.zeros(0)
    hits["clipped"] = clip[rows_h] if len(hits) else np.zeros(0, bool)
    hits["record_samples"] = recs.npts[rows_h] if len(hits) else np.zeros(0, np.int64)
    # first threshold crossing on the run clock (the trigger time AE systems report)
    hits["first_crossing_ns"] = (recs.start_ns[rows_h] + np.rint(
        hits["start"].to_numpy() * recs.sample_ns).astype(np.int64)) if len(hits) else \
        np.zeros(0, np.int64)
    # Sample indices say so in their names in the published table.
    hits = hits.rename(columns={c: f"{c}_sample" for c in ("start", "end", "peak")} |
                       {"window_start": "window_start_sample",
                        "window_end": "window_end_sample"})
    hits = hits.sort_values("arrival_ns", kind="stable").reset_index(drop=True)

    frac = frac[np.isfinite(frac)]
    if len(frac) and np.nanpercentile(frac, 90) < 0.5:
        qc.append(QCFlag("band_mismatch", "warning",
                         f"only {np.nanmedian(frac):.0%} (median) of the records' energy above "
                         f"{cfg.band_hz[0]:g} Hz lies in the analysis band "
                         f"{cfg.band_hz[0]:g}-{cfg.band_hz[1]:g} Hz: check the spectra before "
                         "trusting the band", value=float(np.nanmedian(frac))))

    # A hit that is already above threshold where the search starts is the coda of a burst
    # whose onset lies in the unsearched edge: it has no arrival time, so it joins no event.
    hdt_n = int(round(cfg.hdt_s * fs))
    st_s = hits["start_sample"].to_numpy() if len(hits) else np.zeros(0, int)
    hi_s = hits["record_samples"].to_numpy() - edge if len(hits) else np.zeros(0, int)
    hits["onset_unknown"] = st_s < edge + hdt_n
    # A hit this close to the searched part's ends may have partners outside it: its
    # event can lack channels or name the wrong first arrival (continuous: no edges).
    w_n = int(round(cfg.coincidence_window_s * fs))
    on = hits["onset_sample"].to_numpy() if len(hits) else np.zeros(0, int)
    hits["near_edge"] = ((on - edge < w_n) | (hi_s - on < w_n)) if len(hits) else \
        np.zeros(0, bool)
    abs_ns = hits["arrival_ns"].to_numpy().astype(np.int64) + recs.run_start_ns
    hits.insert(hits.columns.get_loc("arrival_s") + 1, "arrival_abs_ns", abs_ns)
    hits.insert(hits.columns.get_loc("arrival_abs_ns") + 1, "arrival_utc", utc_iso(abs_ns)
                if len(hits) else pd.Series([], dtype=str))
    known = hits[~hits["onset_unknown"]].copy()
    events = associate(known, cfg.coincidence_window_s, cfg.min_channels)
    ev_abs = events["first_arrival_ns"].to_numpy().astype(np.int64) + recs.run_start_ns
    events.insert(events.columns.get_loc("first_arrival_s") + 1, "first_arrival_abs_ns",
                  ev_abs)
    events.insert(events.columns.get_loc("first_arrival_abs_ns") + 1, "first_arrival_utc",
                  utc_iso(ev_abs) if len(events) else pd.Series([], dtype=str))
    hits["event"] = known["event"].reindex(hits.index).fillna(-1).astype(np.int64)
    hits["retrigger"] = known["retrigger"].reindex(hits.index).fillna(False).astype(bool)
    if len(events):
        edge_ev = hits.loc[hits["near_edge"] & (hits["event"] >= 0), "event"].unique()
        events["incomplete"] = events["event"].isin(edge_ev)
    else:
        events["incomplete"] = pd.Series([], dtype=bool)
    spread_s, spread_basis = _noise_spread(meta, recs, cfg, dead_ch)
    if cfg.noise_rejection:
        noise_counts = mark_noise(hits, events, len(recs.channels) - len(dead_ch), spread_s,
                                  cfg.noise_flatness, dict(zip(recs.ids, sig_m)))
    else:
        hits["noise"], hits["noise_reason"] = False, ""
        events["noise"], events["noise_reason"] = False, ""
        noise_counts = {"noise_hits": 0, "noise_events": 0, "noise_hits_simultaneous": 0,
                        "noise_hits_broadband": 0}
    _locate_events(hits, events, meta, recs, cfg, dead_ch)
    all_events = events
    events = events[~events["noise"]] if len(events) else events
    window = drilling_window_s or meta.get("drilling_window_s")
    if window is None:
        window = (float(recs.start_ns.min()) * 1e-9, float(recs.end_ns.max()) * 1e-9)
    window = (float(window[0]), float(window[1]))
    per_channel = pd.Series(recs.ids).value_counts()
    cap = int(meta.get("max_records_per_channel") or cfg.max_records_per_channel)
    capped_ch = sorted(ch for ch, c in per_channel.items() if c >= cap)
    if capped_ch and not meta.get("continuous"):
        qc.append(QCFlag("capped", "warning",
                         f"channels {', '.join(capped_ch)} reached the DAQ cap of {cap} records: "
                         "later triggers were lost, so the event rate is a lower bound "
                         "(censored)", value=cap))
    capped = bool(capped_ch) and not meta.get("continuous")
    rate = event_rate(events, window, capped=capped,
                      last_record_end_s=float(recs.end_ns.max()) * 1e-9)
    sliding = sliding_event_rate(events, window, cfg.sliding_window_s, cfg.sliding_step_s)
    ok_ev = events[~events["clipped"]] if len(events) else events
    e = ok_ev["energy_V2s"].to_numpy() if len(ok_ev) else np.zeros(0)
    mags = events["amplitude_dB"].to_numpy() / 20.0 if len(events) else np.zeros(0)
    # Complete above the detector's threshold and, for triggered records, above the DAQ
    # trigger (at the sensor): weaker events are only seen inside other events' records.
    mc_db = float(np.max([r["threshold_dB"] for r in noise_rows if np.isfinite(r["threshold_dB"])],
                         initial=-np.inf))
    trig = meta.get("trigger_v")
    if trig and not meta.get("continuous"):
        mc_db = max(mc_db, 20 * np.log10(float(trig) / gain_factor(gain) / REFERENCE_V))
    mc = mc_db / 20.0
    try:
        bv = aki_utsu_bvalue(mags, mc, cfg.magnitude_bin) if np.isfinite(mc) else None
    except InputError:
        bv = None
    origin = "the side-car run_start_ns" if meta.get("run_start_ns") else "the first record start"
    summary = {
        "run": run, "source": source,
        "records": int(recs.n_records),
        "record_samples_min": int(recs.npts.min()), "record_samples_max": int(recs.npts.max()),
        "variable_length": bool(recs.variable_length),
        "records_per_channel": {str(k): int(v) for k, v in per_channel.items()},
        "hits": int(len(hits)), "events": int(len(events)),
        "hits_signal": int((~hits["noise"]).sum()) if len(hits) else 0,
        **noise_counts, "noise_spread_s": spread_s, "noise_spread_basis": spread_basis,
        "located_events": int(np.isfinite(events["x_m"]).sum()) if len(events) else 0,
        "drilling_window_s": list(window),
        "event_rate_per_s": rate["rate_per_s"],
        "event_rate_censored": rate["censored"],
        "event_rate_live_per_s": rate["live_rate_per_s"],
        "capped": capped, "capped_channels": capped_ch,
        "mean_energy_V2s": float(np.mean(e)) if e.size else None,
        "median_energy_V2s": float(np.median(e)) if e.size else None,
        "energy_events": int(e.size),
        "b_value": bv.b if bv else None, "b_value_error": bv.b_error if bv else None,
        "b_value_n": bv.n if bv else 0, "b_value_mc_dB": (mc * 20.0 if np.isfinite(mc)
                                                         else None),
        "gain_db": float(gain) if gain_known else None, "gain_applied_db": float(gain),
        "time_source": recs.time_source,
        "time_origin_ns": int(recs.run_start_ns), "time_origin_utc": utc_iso(recs.run_start_ns),
        "time_origin": (f"arrival_ns/arrival_s of hits and events count from "
                        f"time_origin_utc ({origin}, record times from "
                        f"{recs.time_source}); arrival_abs_ns and arrival_utc are "
                        "absolute (ns since 1970, UTC)"),
        "qc_codes": sorted({f.code for f in qc}),
    }
    return AERunResult(run, hits, all_events, summary, qc, cfg, pd.DataFrame(noise_rows),
                       sliding)


def summary_table(results) -> pd.DataFrame:
    """One row per run from several `AERunResult` (the columns of ``summary``)."""
    rows = []
    for r in results:
        s = {k: v for k, v in r.summary.items() if not isinstance(v, (dict, list))}
        rows.append(s)
    return pd.DataFrame(rows)
