"""Per-run quantities of a cutting run: DOC, removed area, MRR, MSE, ROP, vibration.

Plain functions on arrays (each one relation), and `summarize`, which applies
them to a `CutResult` and returns a one-row dict (unit-suffixed keys) plus the
tidy time series.

Notes
-----
Removed area from the cutter path (the thesis's Excel integration, here on the
sampled path): ``A = sum Y_k dX_k`` with Y the depth of the tip below the
initial surface (clipped at 0) and dX the horizontal step. With Z the
out-of-plane width (the state's thickness), the thesis's specific energy is

    MSE = sum F_x dX / (Z sum Y dX)

and the energy form is the cutter's work on the rock over the removed volume,
``W_cutter / (Z A)``; the two differ by the vertical work and the
integration. MRR = Z A / t_cut.

ROP from the depth of cut: each revolution, every cutter on a track deepens
the hole by its DOC, so ``ROP = n_track DOC N``. The mapping used:
lab bit 2 cutters, both on the same track (``n_track = 2``), each carrying
half the WOB; field bit 28 cutters on a single-set layout (each radius cut by
one cutter, ``n_track = 1``), each carrying WOB/28 (`CUTTER_LAYOUTS`).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from ..errors import DemError

__all__ = ["CUTTER_LAYOUTS", "removed_area_m2", "mse_thesis_Pa", "mse_energy_Pa",
           "rop_m_per_h", "vibration", "dominant_frequency_hz", "crack_events",
           "fragment_sizes", "force_balance", "summarize"]

#: bit layouts: cutters sharing the WOB and cutters per track (see module Notes)
CUTTER_LAYOUTS = {"lab": {"n_cutters": 2, "cutters_per_track": 2},
                  "field": {"n_cutters": 28, "cutters_per_track": 1}}


def _xy(x, y, name):
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 1:
        raise DemError(f"{name}: arrays must be 1-D of equal length, got {x.shape}, {y.shape}")
    if x.size and not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise DemError(f"{name}: arrays contain non-finite values")
    return x, y


def removed_area_m2(tip_x_m, depth_m):
    """Area cut by the tip path, ``sum Y dX`` (trapezoidal, Y clipped at 0).

    Parameters
    ----------
    tip_x_m : array_like
        Tip abscissa at each sample. [m]
    depth_m : array_like
        Depth of the tip below the initial surface at each sample. [m]

    Returns
    -------
    float
        [m^2]
    """
    x, d = _xy(tip_x_m, depth_m, "removed_area_m2")
    d = np.clip(d, 0.0, None)
    return float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(x)))


def mse_thesis_Pa(tip_x_m, fx_N, depth_m, width_m):
    """Thesis specific energy ``sum F_x dX / (Z sum Y dX)``.

    Parameters
    ----------
    tip_x_m : array_like
        Tip abscissa. [m]
    fx_N : array_like
        Horizontal cutting force. [N]
    depth_m : array_like
        Depth of cut. [m]
    width_m : float
        Out-of-plane width Z. [m]

    Returns
    -------
    float
        [Pa] (NaN if nothing was removed)
    """
    x, f = _xy(tip_x_m, fx_N, "mse_thesis_Pa")
    work = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))
    a = removed_area_m2(x, depth_m)
    return work / (float(width_m) * a) if a > 0 else math.nan


def mse_energy_Pa(work_J, volume_m3):
    """Specific energy from the cutter's work, ``W / V``. [Pa]

    Parameters
    ----------
    work_J : float
        Work of the cutter on the rock. [J]
    volume_m3 : float
        Removed volume. [m^3]
    """
    return float(work_J) / float(volume_m3) if volume_m3 > 0 else math.nan


def rop_m_per_h(doc_m, rpm, cutters_per_track):
    """ROP from the depth of cut per cutter pass, ``n_track DOC N``.

    Parameters
    ----------
    doc_m : float
        Depth of cut per cutter. [m]
    rpm : float
        Rotary speed. [rev/min]
    cutters_per_track : int
        Cutters passing the same radius per revolution. [-]

    Returns
    -------
    float
        [m/h]
    """
    if not (rpm >= 0 and cutters_per_track >= 1):
        raise DemError(f"rop_m_per_h: rpm={rpm!r} must be >= 0, cutters_per_track="
                       f"{cutters_per_track!r} >= 1")
    return float(doc_m) * cutters_per_track * rpm * 60.0


def dominant_frequency_hz(time_s, y_m):
    """Frequency of the largest peak of the periodogram of the detrended signal. [Hz]

    Parameters
    ----------
    time_s : array_like
        Uniform sample times. [s]
    y_m : array_like
        Signal, e.g. the cutter's vertical position. [m]
    """
    t, y = _xy(time_s, y_m, "dominant_frequency_hz")
    if t.size < 8:
        return math.nan
    dt = np.diff(t)
    if np.ptp(dt) > 1e-3 * dt.mean():
        raise DemError("dominant_frequency_hz: time_s must be uniformly sampled")
    f, pxx = signal.periodogram(signal.detrend(y), fs=1.0 / dt.mean())
    return float(f[1:][np.argmax(pxx[1:])])


def vibration(time_s, y_m):
    """Amplitude (half peak-to-peak and RMS, detrended) and dominant frequency.

    Returns
    -------
    dict
        ``amplitude_m, rms_m, frequency_hz``.
    """
    t, y = _xy(time_s, y_m, "vibration")
    if t.size < 8:
        return {"amplitude_m": math.nan, "rms_m": math.nan, "frequency_hz": math.nan}
    yd = signal.detrend(y)
    return {"amplitude_m": 0.5 * float(np.ptp(yd)), "rms_m": float(np.sqrt(np.mean(yd ** 2))),
            "frequency_hz": dominant_frequency_hz(t, y)}


def crack_events(breaks, cut_length_m):
    """Bond-break events per unit cut length: count, rate, energy.

    Parameters
    ----------
    breaks : pandas.DataFrame
        ``dem.Simulation.bond_breaks`` rows (``energy_J``, ``mode``).
    cut_length_m : float
        Horizontal length cut. [m]
    """
    n = len(breaks)
    e = float(breaks["energy_J"].sum()) if n else 0.0
    L = float(cut_length_m)
    return {"crack_events": n, "crack_events_per_m": n / L if L > 0 else math.nan,
            "crack_energy_J": e, "crack_energy_J_per_m": e / L if L > 0 else math.nan,
            "tension_fraction": float(np.mean(breaks["mode"] == "tension")) if n else math.nan}


def fragment_sizes(fragments, min_particles=2):
    """Equivalent diameters of deleted bonded clusters of at least `min_particles`. [m]"""
    f = fragments[fragments["n_particles"] >= min_particles]
    return f["equivalent_diameter_m"].to_numpy()


def force_balance(series, wob_N, skip_fraction=0.2, whole_periods=True):
    """Mean vertical rock force over a steady window against the static load W.

    The window is the engaged part of a tool run after the first `skip_fraction`
    of it (the entry transient), shortened from its start to a whole number of
    periods of the dominant frequency of the cutter's vertical motion.

    Parameters
    ----------
    series : pandas.DataFrame
        `CutResult.series` of a tool run (``time_s, fy_N, engaged,
        rock_impulse_N_s, tool_momentum_N_s``).
    wob_N : float
        Static load W on the cutter. [N]
    skip_fraction : float
        Fraction of the engaged samples skipped as the entry transient. [-]
    whole_periods : bool
        Trim the window to whole periods of the vertical vibration. [-]

    Returns
    -------
    dict
        ``window_s, periods, frequency_hz, mean_rock_force_N`` (impulse / T: the
        force the tool felt), ``mean_rock_force_samples_N`` (mean of the samples),
        ``momentum_change_N_s`` (Delta p, up positive), ``force_error_fraction``
        ((mean F - W) / W), ``momentum_term_fraction`` (Delta p / (W T)) and
        ``balance_residual_fraction`` ((J - W T - Delta p) / (W T): 0 to round-off).

    Notes
    -----
    Newton's law for the whole tool (drill-string mass and cutter), with W down
    and the rock force F up: ``J = int F dt = W T + Delta p``, so
    ``mean F = W + Delta p / T`` exactly; mean F = W holds once the tool's
    momentum returns to its value over the window (steady cut, whole periods).
    """
    need = [c for c in ("time_s", "fy_N", "engaged", "rock_impulse_N_s", "tool_momentum_N_s")
            if c not in series.columns]
    if need:
        raise DemError(f"force_balance: the series lacks {need} (not a tool run?)")
    e = series[series["engaged"].astype(bool)]
    if len(e) < 8:
        raise DemError(f"force_balance: {len(e)} engaged samples; need at least 8")
    e = e.iloc[int(skip_fraction * len(e)):]
    t = e["time_s"].to_numpy()
    freq, periods = math.nan, math.nan
    if whole_periods:
        freq = dominant_frequency_hz(t, e["tool_cutter_y_m"].to_numpy()
                                     if "tool_cutter_y_m" in e else e["fy_N"].to_numpy())
        span = t[-1] - t[0]
        periods = math.floor(span * freq) if freq > 0 else 0
        if periods >= 1:
            t0 = t[-1] - periods / freq
            e = e[e["time_s"] >= t0 - 0.5 * (t[1] - t[0])]
            t = e["time_s"].to_numpy()
    T = float(t[-1] - t[0])
    W = float(wob_N)
    J = float(e["rock_impulse_N_s"].iloc[-1] - e["rock_impulse_N_s"].iloc[0])
    dp = float(e["tool_momentum_N_s"].iloc[-1] - e["tool_momentum_N_s"].iloc[0])
    f = J / T
    return {"window_s": T, "periods": periods, "frequency_hz": freq,
            "mean_rock_force_N": f, "mean_rock_force_samples_N": float(e["fy_N"].mean()),
            "momentum_change_N_s": dp, "force_error_fraction": (f - W) / W if W else math.nan,
            "momentum_term_fraction": dp / (W * T) if W else math.nan,
            "balance_residual_fraction": (J - W * T - dp) / (W * T) if W else math.nan}


def summarize(result, rpm=None, layout="lab", porosity=0.0, skip_fraction=0.2):
    """One row of per-run numbers from a `CutResult`.

    Averages and the DOC use the samples after the first `skip_fraction` of the
    cut (the entry transient); the removed area and MSE integrate the whole path.

    Parameters
    ----------
    result : CutResult
        The run.
    rpm : float, optional
        Rotary speed for the ROP. [rev/min]
    layout : str
        ``"lab"`` or ``"field"`` (`CUTTER_LAYOUTS`). [-]
    porosity : float
        Specimen porosity, to turn the deleted solid area into rock area. [-]
    skip_fraction : float
        Fraction of the samples treated as entry transient. [-]

    Returns
    -------
    dict
    """
    if layout not in CUTTER_LAYOUTS:
        raise DemError(f"summarize: layout={layout!r} must be one of {sorted(CUTTER_LAYOUTS)}")
    s = result.series
    if len(s) < 2:
        raise DemError(f"summarize: the run has {len(s)} samples; need at least 2")
    Z = result.info["thickness_m"]
    k0 = int(skip_fraction * len(s))
    ss = s.iloc[k0:]
    x, d = s["tip_x_m"].to_numpy(), s["doc_m"].to_numpy()
    # only the part of the path over the specimen removes rock
    inside = (x >= result.info["x_left_m"]) & (x <= result.info["x_right_m"])
    area = removed_area_m2(x[inside], d[inside]) if inside.sum() > 1 else 0.0
    cut_len = float(np.ptp(x[inside])) if inside.sum() > 1 else 0.0
    t_cut = cut_len / result.info["speed_m_s"]
    mse_t = (mse_thesis_Pa(x[inside], s["fx_N"].to_numpy()[inside], d[inside], Z)
             if inside.sum() > 1 else math.nan)
    work = float(s["cutter_work_J"].iloc[-1])
    deleted_area = float(s["deleted_area_m2"].iloc[-1]) / (1.0 - porosity)
    fs, fn = float(ss["fx_N"].mean()), float(ss["fy_N"].mean())
    doc = float(ss["doc_m"].max()) if result.info["tool"] else float(result.info["depth_m"])
    doc_mean = float(ss["doc_m"].mean())
    row = {"tool": result.info["tool"] or "fixed_depth", "wob_N": result.info["wob_N"],
           "pressure_Pa": result.info["pressure_Pa"], "speed_m_s": result.info["speed_m_s"],
           "width_m": Z, "cut_length_m": cut_len, "doc_max_m": doc, "doc_mean_m": doc_mean,
           "fs_mean_N": fs, "fn_mean_N": fn, "fn_over_fs": fn / fs if fs else math.nan,
           "specific_energy_Pa": fs / (Z * doc_mean) if doc_mean > 0 else math.nan,
           "removed_area_path_m2": area, "removed_area_deleted_m2": deleted_area,
           "mrr_m3_s": Z * area / t_cut if t_cut > 0 else math.nan,
           "mrr_m2_s": area / t_cut if t_cut > 0 else math.nan,
           "mse_thesis_Pa": mse_t, "mse_energy_Pa": mse_energy_Pa(work, Z * area),
           "cutter_work_J": work}
    n_track = CUTTER_LAYOUTS[layout]["cutters_per_track"]
    row["rop_m_per_h"] = rop_m_per_h(doc_mean, rpm, n_track) if rpm is not None else math.nan
    vib = vibration(ss["time_s"].to_numpy(), ss["tip_y_m"].to_numpy())
    row.update({f"vibration_{k}": v for k, v in vib.items()})
    row.update(crack_events(result.breaks, cut_len))
    if result.info["tool"] and result.info["wob_N"] and "tool_momentum_N_s" in s:
        try:
            fb = force_balance(s, result.info["wob_N"], skip_fraction)
        except DemError:
            fb = {}
        row["fy_window_mean_N"] = fb.get("mean_rock_force_N", math.nan)
        row["fy_window_s"] = fb.get("window_s", math.nan)
        row["fy_error_fraction"] = fb.get("force_error_fraction", math.nan)
        row["fy_momentum_term_fraction"] = fb.get("momentum_term_fraction", math.nan)
    sizes = fragment_sizes(result.fragments)
    row["fragments"] = int(sizes.size)
    row["fragment_d50_m"] = float(np.median(sizes)) if sizes.size else math.nan
    return row
