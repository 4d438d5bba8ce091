"""Noise rejection: electrical (rig) transients told from AE by physics and spectrum.

An electrical transient (a switching spike, a ground loop, a VFD pulse) reaches every
channel through the cables at the same instant. A mechanical wave cannot: it travels
from its source at the wave speed ``v``, so the arrivals of one source at sensors
``x_i`` spread by

.. math:: S(\\mathbf{s}) = \\max_i |\\mathbf{s}-\\mathbf{x}_i|/v
          - \\min_i |\\mathbf{s}-\\mathbf{x}_i|/v

and over the region the sources can lie in (the bit face, the specimen) the spread is
at least :math:`S_\\min = \\min_{\\mathbf{s}} S(\\mathbf{s})` (`min_arrival_spread_s`, a grid
search refined with `scipy.optimize.minimize`). An event whose hits cover every live
channel within less than :math:`S_\\min` -- never less than `DEFAULT_SPREAD_SAMPLES`
samples, the picks' own resolution, which is also the rule when no geometry is given
-- is marked ``noise`` (reason ``simultaneous``).

Second test, the spectrum: AE bursts ring at the source/sensor's carrier (narrow
band), a spike's spectrum is flat. A hit whose measurement-band spectral flatness
(`acoustic.features.hit_features`, Wiener entropy) reaches `DEFAULT_FLATNESS` while its
peak is at least `FLATNESS_MIN_SNR` times the noise (a weak hit's window is mostly
white noise, flat whatever its source) is marked ``noise`` (reason ``broadband``).

Noise hits and events stay in the tables, with ``noise`` and ``noise_reason``; the
event rate, energies and the b-value of `acoustic.analysis.analyse_run` leave them out
and the summary counts them.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import scipy.optimize

from labdata.errors import InputError

__all__ = ["sensor_positions_m", "min_arrival_spread_s", "mark_noise", "DEFAULT_SPREAD_SAMPLES",
           "DEFAULT_FLATNESS", "FLATNESS_MIN_SNR"]

DEFAULT_SPREAD_SAMPLES = 3      # picks of one spike agree within a sample or two
DEFAULT_FLATNESS = 0.25         # bursts < 0.05, spikes 0.43-0.6 (virtual lab); white noise 0.56
FLATNESS_MIN_SNR = 30.0         # peak / noise RMS for the spectrum to be the hit's own


def sensor_positions_m(meta, channels):
    """Sensor coordinates from the side-car, per channel id.

    Parameters
    ----------
    meta : dict
        ``sensor_locations_mm``: ``{station or trace id: [x, y, z]}`` (mm; 2 values for
        a plane).
    channels : list of str
        Trace ids (``NET.STA.LOC.CHA``).

    Returns
    -------
    dict
        ``{trace id: numpy array of 3 coordinates [m]}`` for the channels found.

    Raises
    ------
    InputError
        A location that is not 2 or 3 finite numbers.
    """
    locs = (meta or {}).get("sensor_locations_mm") or {}
    if not isinstance(locs, dict):
        raise InputError("sensor_locations_mm: expected {station: [x, y, z] mm}, got "
                         f"{type(locs).__name__}")
    out = {}
    for cid in channels:
        sta = str(cid).split(".")[1] if str(cid).count(".") == 3 else str(cid)
        v = locs.get(cid, locs.get(sta))
        if v is None:
            continue
        try:
            a = np.asarray(v, dtype=float).ravel()
        except (TypeError, ValueError):
            a = np.zeros(0)
        if a.size not in (2, 3) or not np.all(np.isfinite(a)):
            raise InputError(f"sensor_locations_mm[{sta!r}]: expected 2 or 3 finite numbers "
                             f"[mm], got {v!r}")
        out[cid] = np.concatenate([a, np.zeros(3 - a.size)]) * 1e-3
    return out


def _spread(s, pos, v):
    d = np.linalg.norm(pos[None, :, :] - np.atleast_2d(s)[:, None, :], axis=2) / v
    return d.max(axis=1) - d.min(axis=1)


def min_arrival_spread_s(positions_m, wave_speed_m_s, region_m=None, n_grid=21) -> float:
    """Smallest arrival spread a mechanical source in ``region_m`` can give.

    Parameters
    ----------
    positions_m : array_like
        ``(n_sensors, 3)`` sensor coordinates. [m]
    wave_speed_m_s : float
        Wave speed (P). [m/s]
    region_m : array_like, optional
        ``(3, 2)`` box ``[[x0, x1], [y0, y1], [z0, z1]]`` the sources lie in; default
        the sensors' bounding box. [m]
    n_grid : int
        Grid points per axis before the local refinement. [-]

    Returns
    -------
    float
        :math:`\\min_s (\\max_i t_i - \\min_i t_i)` over the box. [s]
    """
    pos = np.asarray(positions_m, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 2:
        raise InputError(f"sensor positions: expected (n >= 2, 3) coordinates, got shape "
                         f"{pos.shape}")
    if not (np.isfinite(wave_speed_m_s) and wave_speed_m_s > 0):
        raise InputError(f"wave_speed_m_s: expected a positive speed, got {wave_speed_m_s!r}")
    box = np.column_stack([pos.min(0), pos.max(0)]) if region_m is None else \
        np.asarray(region_m, dtype=float).reshape(3, 2)
    axes = [np.linspace(a, b, n_grid if b > a else 1) for a, b in box]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    sp = np.concatenate([_spread(c, pos, wave_speed_m_s) for c in np.array_split(g, 1 + len(g)
                                                                                // 20000)])
    x0 = g[int(np.argmin(sp))]
    res = scipy.optimize.minimize(lambda s: float(_spread(s, pos, wave_speed_m_s)[0]), x0,
                                  method="Powell", bounds=[tuple(b) for b in box])
    return float(min(res.fun, sp.min()))


def mark_noise(hits: pd.DataFrame, events: pd.DataFrame, live_channels, min_spread_s,
               flatness=DEFAULT_FLATNESS, noise_rms_v=None, min_snr=FLATNESS_MIN_SNR):
    """Mark noise hits and events in place (columns ``noise``, ``noise_reason``).

    Parameters
    ----------
    hits : pandas.DataFrame
        Hit table with ``event``, ``arrival_ns``, ``spectral_flatness``, ``amplitude_V``,
        ``channel``.
    events : pandas.DataFrame
        Event table (``event``, ``n_channels``).
    live_channels : int
        Channels that are not dead; a transient covers them all (at least 2). [-]
    min_spread_s : float
        Arrival spread below which an all-channel event is not mechanical. [s]
    flatness : float
        Spectral flatness from which a strong hit is broadband noise. [-]
    noise_rms_v : dict, optional
        Measurement-band noise RMS per channel, for the strength condition. [V]
    min_snr : float
        Peak / noise RMS a hit needs for the flatness test. [-]

    Returns
    -------
    dict
        Counts: ``noise_hits``, ``noise_events``, ``noise_hits_simultaneous``,
        ``noise_hits_broadband``.
    """
    n = len(hits)
    reason = np.full(n, "", dtype=object)
    ev_reason = {}
    if n and len(events):
        ev = hits["event"].to_numpy()
        t = hits["arrival_ns"].to_numpy()
        g = pd.DataFrame({"event": ev, "t": t})[ev >= 0].groupby("event")["t"]
        spread_ns = (g.max() - g.min())
        nch = events.set_index("event")["n_channels"]
        need = max(2, int(live_channels))
        lim_ns = min_spread_s * 1e9
        for e, sp in spread_ns.items():
            if nch.get(e, 0) >= need and sp < lim_ns:
                ev_reason[e] = (f"simultaneous: {int(nch[e])} channels within {sp / 1e3:.2f} us "
                                f"(a mechanical wave needs >= {min_spread_s * 1e6:.2f} us)")
        hit_ev = np.isin(ev, list(ev_reason))
        reason[hit_ev] = [ev_reason[e] for e in ev[hit_ev]]
    if n:
        sig = np.array([(noise_rms_v or {}).get(c, 0.0) for c in hits["channel"]])
        strong = hits["amplitude_V"].to_numpy() >= min_snr * sig
        fl = hits["spectral_flatness"].to_numpy()
        broad = (reason == "") & strong & (fl >= flatness)
        reason[broad] = [f"broadband: spectral flatness {f:.2f} >= {flatness:.2f}"
                         for f in fl[broad]]
        # an event most of whose hits are broadband is noise as a whole
        if len(events):
            ev = hits["event"].to_numpy()
            for e in np.unique(ev[broad & (ev >= 0)]):
                sel = ev == e
                if e not in ev_reason and broad[sel].mean() > 0.5:
                    ev_reason[e] = "broadband: most of its hits have a flat spectrum"
                    reason[sel & (reason == "")] = ev_reason[e]
    hits["noise"] = reason != ""
    hits["noise_reason"] = reason.astype(str)
    events["noise"] = events["event"].isin(list(ev_reason)) if len(events) else \
        pd.Series([], dtype=bool)
    events["noise_reason"] = [ev_reason.get(e, "") for e in events["event"]] \
        if len(events) else pd.Series([], dtype=str)
    r = hits["noise_reason"]
    return {"noise_hits": int(hits["noise"].sum()), "noise_events": int(events["noise"].sum())
            if len(events) else 0,
            "noise_hits_simultaneous": int(r.str.startswith("simultaneous").sum()),
            "noise_hits_broadband": int(r.str.startswith("broadband").sum())}
