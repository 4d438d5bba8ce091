"""Source location from first-arrival picks: grid search, then iterative least squares.

Model: a source at :math:`\\mathbf{s}` (1D, 2D or 3D; the other coordinates held at
given values, e.g. a fault plane ``z = 0``) and origin time :math:`t_0`; the P wave
reaches sensor :math:`i` at :math:`t_i = t_0 + |\\mathbf{s} - \\mathbf{x}_i| / v`.

`locate` searches a grid over the region (default: the sensors' bounding box) for the
point whose residuals, with the best origin time for it (their median), are smallest,
then refines it with `scipy.optimize.least_squares` (a robust ``soft_l1`` loss by
default, so that one bad pick -- an S wave taken for the P -- does not drag the source).
Picks whose residual then exceeds ``outlier_s`` are reported as outliers and left out
of a final plain least-squares fit (when enough picks remain). The uncertainty is the
standard error from the Jacobian at the solution, :math:`\\sigma^2 (J^T J)^{-1}` with
:math:`\\sigma^2` the residual variance of the picks used (``n - p`` degrees of freedom).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from labdata.errors import InputError

__all__ = ["Location", "EventPicks", "locate", "locate_many", "pick_and_locate",
           "scan_locate", "travel_times_s"]


@dataclass
class Location:
    """A located source.

    Attributes
    ----------
    xyz_m : numpy.ndarray
        Source coordinates (fixed ones included). [m]
    origin_s : float
        Origin time on the picks' clock. [s]
    residual_rms_s : float
        RMS of the residuals of the picks used (outliers left out). [s]
    uncertainty_m : numpy.ndarray
        Standard error of each free coordinate (NaN for fixed ones). [m]
    origin_uncertainty_s : float
        Standard error of the origin time. [s]
    residuals_s : dict
        Pick minus model, per channel. [s]
    outliers : list of str
        Channels whose residual exceeds ``outlier_s``.
    n_picks : int
        Picks used. [-]
    """

    xyz_m: np.ndarray
    origin_s: float
    residual_rms_s: float
    uncertainty_m: np.ndarray
    origin_uncertainty_s: float
    residuals_s: dict
    outliers: list
    n_picks: int

    def to_dict(self) -> dict:
        return {"x_m": float(self.xyz_m[0]), "y_m": float(self.xyz_m[1]),
                "z_m": float(self.xyz_m[2]), "origin_s": self.origin_s,
                "residual_rms_s": self.residual_rms_s,
                "x_uncertainty_m": float(self.uncertainty_m[0]),
                "y_uncertainty_m": float(self.uncertainty_m[1]),
                "z_uncertainty_m": float(self.uncertainty_m[2]),
                "origin_uncertainty_s": self.origin_uncertainty_s,
                "n_picks": self.n_picks, "outliers": list(self.outliers)}


def travel_times_s(xyz_m, positions_m, wave_speed_m_s):
    """Straight-ray travel times from ``xyz_m`` to each sensor. [s]"""
    return np.linalg.norm(np.asarray(positions_m) - np.asarray(xyz_m)[None, :], axis=1) \
        / wave_speed_m_s


def locate(picks_s, positions_m, wave_speed_m_s, *, free=(True, True, True), fixed=None,
           region_m=None, n_grid=41, loss="soft_l1", scale_s=1e-6, outlier_s=5e-6,
           exact_ok=False):
    """Locate one source from its first-arrival picks.

    Parameters
    ----------
    picks_s : dict
        ``{channel: arrival time}`` on one clock (NaN or missing: not picked). [s]
    positions_m : dict
        ``{channel: (x, y, z)}`` sensor coordinates. [m]
    wave_speed_m_s : float
        P-wave speed. [m/s]
    free : tuple of bool
        Which of x, y, z are unknown (1D: ``(True, False, False)``; a fault plane:
        ``(True, True, False)``).
    fixed : array_like, optional
        Values of the coordinates that are not free (default 0). [m]
    region_m : array_like, optional
        ``(3, 2)`` box the source is searched and kept in (the least squares are bounded
        by it); default the sensors' bounding box (fixed axes ignored). [m]
    n_grid : int
        Grid points per free axis. [-]
    loss : str
        `scipy.optimize.least_squares` loss (``linear`` for plain least squares).
    scale_s : float
        Residual scale of the robust loss (``f_scale``). [s]
    outlier_s : float
        Residual beyond which a pick is listed as an outlier. [s]
    exact_ok : bool
        Accept as many picks as unknowns (no redundancy: no residual, no uncertainty,
        NaN), e.g. four sensors in 3D.

    Returns
    -------
    Location

    Raises
    ------
    InputError
        Fewer picks than unknowns + 1, a sensor without coordinates, a bad speed.
    """
    if not (np.isfinite(wave_speed_m_s) and wave_speed_m_s > 0):
        raise InputError(f"wave_speed_m_s: expected a positive speed, got {wave_speed_m_s!r}")
    ch = [c for c, t in picks_s.items() if t is not None and np.isfinite(t)]
    missing = [c for c in ch if c not in positions_m]
    if missing:
        raise InputError(f"locate: no sensor coordinates for {', '.join(missing[:4])}")
    free = np.asarray(free, bool)
    nfree = int(free.sum())
    if len(ch) < nfree + 1 + int(not exact_ok):
        raise InputError(f"locate: {len(ch)} picks for {nfree} coordinates and the origin "
                         f"time; need at least {nfree + 1 + int(not exact_ok)}")
    t = np.array([picks_s[c] for c in ch], dtype=float)
    pos = np.array([positions_m[c] for c in ch], dtype=float)
    base = np.zeros(3) if fixed is None else np.asarray(fixed, dtype=float).copy()
    box = np.column_stack([pos.min(0), pos.max(0)]) if region_m is None else \
        np.asarray(region_m, dtype=float).reshape(3, 2)
    v = float(wave_speed_m_s)

    def full(p):
        xyz = base.copy()
        xyz[free] = p
        return xyz

    # grid search: for each point the best origin is the median of t - d/v
    axes = [np.linspace(box[i, 0], box[i, 1], n_grid if box[i, 1] > box[i, 0] else 1)
            for i in np.flatnonzero(free)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, nfree)
    pts = np.repeat(base[None, :], len(g), axis=0)
    pts[:, free] = g
    d = np.linalg.norm(pts[:, None, :] - pos[None, :, :], axis=2) / v
    t0 = np.median(t[None, :] - d, axis=1)
    cost = np.median(np.abs(t[None, :] - d - t0[:, None]), axis=1)
    k = int(np.argmin(cost))
    x0 = np.concatenate([g[k], [t0[k]]])

    def resid_all(p):
        return (t - p[-1] - np.linalg.norm(pos - full(p[:-1])[None, :], axis=1) / v) / scale_s

    use = np.ones(len(t), bool)

    def resid(p):
        return resid_all(p)[use]

    def jac(p):
        # d r / d s = -(s - x_i) / (|s - x_i| v), d r / d t0 = -1 (over scale_s)
        diff = full(p[:-1])[None, :] - pos[use]
        dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-12)
        j = np.empty((int(use.sum()), nfree + 1))
        j[:, :-1] = -(diff[:, free] / (dist[:, None] * v))
        j[:, -1] = -1.0
        return j / scale_s

    lo = np.concatenate([box[free, 0], [-np.inf]])
    hi = np.concatenate([box[free, 1], [np.inf]])
    flat_ax = lo[:-1] == hi[:-1]
    hi[:-1][flat_ax] += 1e-12     # a degenerate axis of the box: held (bounds must differ)
    sol = scipy.optimize.least_squares(resid, np.clip(x0, lo, hi), jac=jac, loss=loss,
                                       f_scale=1.0, bounds=(lo, hi),
                                       x_scale=np.concatenate([np.full(nfree, 0.01), [1e-6]]))
    r = resid_all(sol.x) * scale_s
    inl = np.abs(r) <= outlier_s
    if not inl.all() and inl.sum() >= nfree + 2:
        # reject the outliers and refit the rest by plain least squares
        use = inl
        sol = scipy.optimize.least_squares(resid, sol.x, jac=jac, loss="linear",
                                           bounds=(lo, hi),
                                           x_scale=np.concatenate([np.full(nfree, 0.01),
                                                                   [1e-6]]))
        r = resid_all(sol.x) * scale_s
    dof = int(use.sum()) - (nfree + 1)
    sigma2 = float(np.sum(r[use] ** 2) / dof) if dof > 0 else float("nan")
    jac = sol.jac * scale_s
    try:
        cov = np.linalg.inv(jac.T @ jac) * sigma2
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:
        se = np.full(nfree + 1, np.nan)
    unc = np.full(3, np.nan)
    unc[free] = se[:-1]
    return Location(full(sol.x[:-1]), float(sol.x[-1]),
                    float(np.sqrt(np.mean(r[use] ** 2))),
                    unc, float(se[-1]), dict(zip(ch, r.tolist())),
                    [c for c, rr in zip(ch, r) if abs(rr) > outlier_s], len(ch))


def scan_locate(traces, positions_m, wave_speed_m_s, sampling_rate_hz, origin_sample, *,
                origin_window_s=(-20e-6, 20e-6), free=(True, True, False), fixed=None,
                region_m=None, grid_step_m=0.005, max_points=20000, sta_s=1e-6,
                lta_s=20e-6, threshold=4.0, cap=25.0, first_onset_s=50e-6):
    """First location by source scanning: stack each channel's onset function along the
    P move-out of every grid point and take the best (point, origin time).

    The onset function is the STA/LTA ratio (``sta_s`` ahead of a sample over ``lta_s``
    before it, `acoustic.picking.sta_lta_ahead`), kept only where it exceeds
    ``threshold`` and compressed to ``ln(ratio / threshold)`` (capped at ``cap``): a
    noisy channel or a late S wave adds little, and no single channel decides. Unlike
    the earliest threshold crossings, it does not need the first pick of each channel
    to be the P. The origin is searched in ``origin_window_s`` around ``origin_sample``
    (the record is cut with the event there), so that a later, larger event in the same
    record is not taken instead.

    Parameters
    ----------
    traces : dict
        ``{channel: filtered samples}``, one rate, one start. [V]
    positions_m : dict
        ``{channel: (x, y, z)}``. [m]
    wave_speed_m_s : float
        P-wave speed. [m/s]
    sampling_rate_hz : float
        Sampling rate. [Hz]
    origin_sample : int
        Nominal event origin in the record. [samples]
    origin_window_s : tuple of float
        Origin times searched, relative to ``origin_sample``. [s]
    free, fixed, region_m
        As in `locate`.
    grid_step_m : float
        Grid spacing (coarsened so that the grid has at most ``max_points``). [m]
    max_points : int
        Most grid points. [-]
    sta_s, lta_s : float
        STA/LTA windows. [s]
    threshold, cap : float
        Onset-function threshold and cap (ratios). [-]

    Returns
    -------
    tuple
        ``(xyz_m, origin_s)``: the best grid point [m] and origin time from the record's
        first sample [s].
    """
    from .picking import sta_lta_ahead
    ids = [c for c in traces if c in positions_m]
    if not ids:
        raise InputError("scan_locate: no trace with sensor coordinates")
    fs = float(sampling_rate_hz)
    pos = np.array([positions_m[c] for c in ids], dtype=float)
    free = np.asarray(free, bool)
    base = np.zeros(3) if fixed is None else np.asarray(fixed, dtype=float).copy()
    box = np.column_stack([pos.min(0), pos.max(0)]) if region_m is None else \
        np.asarray(region_m, dtype=float).reshape(3, 2)
    ext = np.where(free, box[:, 1] - box[:, 0], 0.0)
    step = float(grid_step_m)
    while np.prod(np.floor(ext[free] / step) + 1) > max_points:
        step *= 1.25
    axes = [np.linspace(box[i, 0], box[i, 1], int(np.floor(ext[i] / step)) + 1)
            if free[i] else np.array([base[i]]) for i in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    shift = np.rint(np.linalg.norm(g[:, None, :] - pos[None], axis=2)
                    / float(wave_speed_m_s) * fs).astype(int)          # (G, channels)
    n = min(len(traces[c]) for c in ids)
    t0 = np.arange(max(0, origin_sample + int(round(origin_window_s[0] * fs))),
                   max(1, origin_sample + int(round(origin_window_s[1] * fs)) + 1))
    stack = np.zeros((len(g), len(t0)))
    ns, nl = max(1, int(round(sta_s * fs))), max(2, int(round(lta_s * fs)))
    for k, c in enumerate(ids):
        r = sta_lta_ahead(np.asarray(traces[c][:n], dtype=float), ns, nl)
        cf = np.log(np.clip(r / threshold, 1.0, cap))
        if first_onset_s is not None:
            on = np.flatnonzero(cf[t0[0]:] > 0)
            if on.size:
                cf[t0[0] + on[0] + int(round(first_onset_s * fs)):] = 0.0
        cf = np.concatenate([cf, [0.0]])                 # index n: beyond the record
        idx = np.minimum(t0[None, :] + shift[:, k][:, None], n)
        stack += cf[idx]
    gi, ti = np.unravel_index(int(np.argmax(stack)), stack.shape)
    return g[gi], float(t0[ti] / fs)


@dataclass
class EventPicks:
    """Picks and location of one event record (see `pick_and_locate`).

    Attributes
    ----------
    picks : pandas.DataFrame
        One row per channel: ``channel``, ``first_pass_s`` (threshold + AIC),
        ``pick_s`` (AIC in the window the location predicts), ``predicted_s``,
        ``snr`` (RMS of 2 us after the pick over the noise), ``clear`` (snr >=
        ``min_snr``: used in the final location), ``model_s`` (the final location's P
        arrival), ``arrival_s`` (``pick_s`` where clear, else ``model_s``) and
        ``arrival_from`` (``pick`` or ``model``); times from the record's first sample.
    location : Location
        From the clear picks.
    first_location : Location
        From the earliest first-pass picks.
    """

    picks: object
    location: Location
    first_location: Location


def pick_and_locate(stream, positions_m, wave_speed_m_s, *, origin_sample=0,
                    highpass_hz=300e3, k=8.0, n_first=6, window_s=(-10e-6, 5e-6),
                    min_snr=3.0, iterations=2, free=(True, True, False), fixed=None,
                    region_m=None, first="scan", origin_window_s=(-20e-6, 20e-6)):
    """Pick the P arrivals of one multi-channel event record and locate it.

    1. Each trace is high-passed causally (`acoustic.picking.highpass_causal`); the
       noise RMS is the median-square of the samples before ``origin_sample``.
    2. First pass: the first ``k``-sigma crossing after ``origin_sample``, refined by AIC
       (column ``first_pass_s``). On far sensors the P is often buried and this is the S
       wave or noise. The first location (``first="scan"``, the default) is therefore
       found by source scanning (`scan_locate`: STA/LTA onsets stacked along the P
       move-out, origin within ``origin_window_s`` of ``origin_sample``);
       ``first="earliest"`` locates from the ``n_first`` earliest first-pass picks
       instead (robust grid + least squares), which fails on weak events where the
       second or third earliest crossing is already an S wave or noise (Okubo events
       30 and 37).
    3. Each channel is re-picked by AIC in ``window_s`` around the predicted P arrival;
       the clear picks (onset SNR >= ``min_snr``) relocate the source; repeated
       ``iterations`` times.
    4. ``arrival_s``: the clear pick, or where the onset is not clear the final
       location's model time (``arrival_from == "model"``) -- an AIC minimum in noise is
       not an onset. On the Okubo events (sensors within 0.5 m) 88 of 96 arrivals agree
       with the source's within 2 us; the AIC picks alone on 73 (67 of the 71 where the
       P stands >= 3 x noise at the source's time).

    Parameters
    ----------
    stream : obspy.Stream
        One event, one trace per sensor, common start and rate.
    positions_m : dict
        ``{trace id: (x, y, z)}``. [m]
    wave_speed_m_s : float
        P-wave speed. [m/s]
    origin_sample : int
        Samples before the event (pre-trigger): the noise window, and where the search
        starts. [samples]
    highpass_hz : float
        High-pass corner. [Hz]
    k : float
        First-pass threshold in noise RMS. [-]
    n_first : int
        Earliest first-pass picks used for the first location. [-]
    window_s : tuple of float
        Re-pick window around the predicted arrival. [s]
    min_snr : float
        Onset SNR of a clear pick. [-]
    iterations : int
        Re-pick / relocate rounds. [-]
    free, fixed, region_m
        As in `locate`.
    first : str
        ``"scan"`` or ``"earliest"``: how the first location is found (see 2.).
    origin_window_s : tuple of float
        Origin times the scan searches, relative to ``origin_sample``. [s]

    Returns
    -------
    EventPicks
    """
    import pandas as pd

    from .picking import aic_pick, highpass_causal, onset_snr, threshold_aic_pick
    if origin_sample < 256:
        raise InputError(f"origin_sample: {origin_sample} samples before the event leave too "
                         "few for the noise RMS (256 needed)")
    fs = float(stream[0].stats.sampling_rate)
    ids = [tr.id for tr in stream if tr.id in positions_m]
    y = {tr.id: highpass_causal(tr.data, fs, highpass_hz) for tr in stream
         if tr.id in positions_m}
    noise = {c: float(np.sqrt(np.median(y[c][:origin_sample] ** 2))) for c in ids}
    first_pick = {}
    for c in ids:
        p = threshold_aic_pick(y[c], noise[c], origin_sample, k)
        first_pick[c] = p / fs if p is not None else np.nan
    def scanned():
        xyz0, t00 = scan_locate(y, positions_m, wave_speed_m_s, fs, origin_sample,
                                origin_window_s=origin_window_s, free=free, fixed=fixed,
                                region_m=region_m)
        nan3 = np.full(3, np.nan)
        return Location(xyz0, t00, float("nan"), nan3, float("nan"), {}, [], 0)

    def earliest():
        early = sorted((c for c in ids if np.isfinite(first_pick[c])),
                       key=first_pick.get)[:n_first]
        return locate({c: first_pick[c] for c in early}, positions_m, wave_speed_m_s,
                      free=free, fixed=fixed, region_m=region_m)

    def repick(loc):
        pick, snr, pred = {}, {}, {}
        for _ in range(max(1, iterations)):
            for c in ids:
                tp = loc.origin_s + float(travel_times_s(loc.xyz_m, [positions_m[c]],
                                                         wave_speed_m_s)[0])
                pred[c] = tp
                i0 = int(round((tp + window_s[0]) * fs))
                i1 = int(round((tp + window_s[1]) * fs))
                if i0 < 1 or i1 > len(y[c]) or i1 - i0 < 8:
                    pick[c], snr[c] = np.nan, np.nan
                    continue
                j = aic_pick(y[c], i0, i1)
                pick[c], snr[c] = j / fs, onset_snr(y[c], j, noise[c], int(round(2e-6 * fs)))
            clear = {c: pick[c] for c in ids if np.isfinite(pick[c]) and snr[c] >= min_snr}
            if len(clear) >= int(np.sum(free)) + 2:
                loc = locate(clear, positions_m, wave_speed_m_s, free=free, fixed=fixed,
                             region_m=region_m)
        return loc, pick, snr, pred

    if first == "scan":
        loc0 = scanned()
    elif first == "earliest":
        loc0 = earliest()
    else:
        raise InputError(f"first: expected 'scan' or 'earliest', got {first!r}")
    loc, pick, snr, pred = repick(loc0)
    table = pd.DataFrame({"channel": ids, "first_pass_s": [first_pick[c] for c in ids],
                          "pick_s": [pick[c] for c in ids],
                          "predicted_s": [pred[c] for c in ids],
                          "snr": [snr[c] for c in ids], "noise_rms_V": [noise[c] for c in ids]})
    table["clear"] = table["snr"] >= min_snr
    # the final location's P arrival; where the onset is not clear (the P is buried in
    # noise) the arrival is this model time, flagged, not an AIC pick in the noise
    table["model_s"] = loc.origin_s + travel_times_s(
        loc.xyz_m, [positions_m[c] for c in ids], wave_speed_m_s)
    table["arrival_s"] = table["pick_s"].where(table["clear"], table["model_s"])
    table["arrival_from"] = np.where(table["clear"], "pick", "model")
    return EventPicks(table, loc, loc0)


def locate_many(picks_s, positions_m, wave_speed_m_s, region_m=None, n_grid=7,
                iterations=12):
    """Locate many events at once: vectorised grid start + projected Gauss-Newton.

    The run pipeline's version of `locate` (plain least squares, 3D, kept inside the
    box): every event of a run in a few array operations instead of one optimiser call
    each.

    Parameters
    ----------
    picks_s : numpy.ndarray
        ``(n_events, n_sensors)`` arrival times, NaN where a sensor has no pick. [s]
    positions_m : numpy.ndarray
        ``(n_sensors, 3)`` sensor coordinates. [m]
    wave_speed_m_s : float
        P-wave speed. [m/s]
    region_m : array_like, optional
        ``(3, 2)`` box the sources lie in; default the sensors' bounding box. [m]
    n_grid : int
        Grid points per axis of the start search. [-]
    iterations : int
        Gauss-Newton steps. [-]

    Returns
    -------
    dict of numpy.ndarray
        ``xyz_m`` (n, 3), ``origin_s``, ``residual_rms_s``, ``uncertainty_m`` (n, 3;
        NaN without redundancy), ``n_picks``; rows with fewer than 4 picks are NaN.
    """
    t = np.asarray(picks_s, dtype=float)
    pos = np.asarray(positions_m, dtype=float)
    v = float(wave_speed_m_s)
    n, m = t.shape
    w = np.isfinite(t)
    k = w.sum(axis=1)
    tt = np.where(w, t, 0.0)
    box = np.column_stack([pos.min(0), pos.max(0)]) if region_m is None else \
        np.asarray(region_m, dtype=float).reshape(3, 2)
    axes = [np.linspace(a, b, n_grid if b > a else 1) for a, b in box]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    dg = np.linalg.norm(g[:, None, :] - pos[None, :, :], axis=2) / v        # (G, m)
    xyz = np.full((n, 3), np.nan)
    t0 = np.full(n, np.nan)
    ok = k >= 4
    if ok.any():
        # best origin per grid point: mean of t - d/v over the picks; cost: residual SS
        tw, ww = tt[ok], w[ok].astype(float)
        kk = ww.sum(1)
        o = ((tw * ww).sum(1)[:, None] - ww @ dg.T) / kk[:, None]          # (n, G)
        res = (tw[:, None, :] - dg[None] - o[:, :, None]) * ww[:, None, :]
        best = np.argmin((res ** 2).sum(2), axis=1)
        s = g[best].copy()
        t_0 = o[np.arange(len(best)), best]
        for _ in range(iterations):
            diff = s[:, None, :] - pos[None]
            dist = np.maximum(np.linalg.norm(diff, axis=2), 1e-12)
            r = (tw - t_0[:, None] - dist / v) * ww
            jac = np.concatenate([diff / (dist[..., None] * v), np.ones(dist.shape)[..., None]],
                                 axis=2) * ww[..., None]
            jtj = np.einsum("nij,nik->njk", jac, jac) + np.eye(4) * 1e-30
            step = np.linalg.solve(jtj, np.einsum("nij,ni->nj", jac, r)[..., None])[..., 0]
            s = np.clip(s + step[:, :3], box[:, 0], box[:, 1])
            t_0 = t_0 + step[:, 3]
        xyz[ok], t0[ok] = s, t_0
    diff = np.where(ok[:, None, None], xyz[:, None, :] - pos[None], 1.0)
    dist = np.linalg.norm(diff, axis=2)
    r = np.where(w, t - t0[:, None] - dist / v, 0.0)
    dof = k - 4
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt((r ** 2).sum(1) / np.maximum(k, 1))
        sigma2 = np.where(dof > 0, (r ** 2).sum(1) / np.maximum(dof, 1), np.nan)
        jac = np.concatenate([diff / (dist[..., None] * v), np.ones(dist.shape)[..., None]],
                             axis=2) * w[..., None]
        cov = np.linalg.pinv(np.einsum("nij,nik->njk", jac, jac))
        unc = np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2)[:, :3], 0, None) *
                      sigma2[:, None])
    rms[~ok] = np.nan
    return {"xyz_m": xyz, "origin_s": t0, "residual_rms_s": rms, "uncertainty_m": unc,
            "n_picks": k}
