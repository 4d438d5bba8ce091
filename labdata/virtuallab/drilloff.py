"""Virtual-lab drill-off runs: the thesis's lab campaign and field-style multi-step logs.

The run plan (`plan_lab_runs`) is the thesis's lab matrix: three compliance
settings (rigid, medium, strong) times five weights on bit from 220.20 to
515.65 kg (suspended mass, read as kilogram-force), one run per pair, a 35 mm
two-cutter PDC bit at a rated 300 rpm in concrete of UCS 40-46 MPa, about
15 mm drilled per run. DOMAIN.md gives only the two end masses and "five
steps"; the three intermediate masses here are evenly spaced (294.06, 367.93,
441.79 kg) -- an assumption, not the thesis's numbers.
`plan_field_runs` gives field-style drill-off logs (several WOB steps in one
file, 152 mm bit, 80 rpm, 40-140 kN, torque measured at surface).

Bit-rock model (the ground truth)
---------------------------------
A Detournay-type law with a cutting regime above a threshold and a founder
point: the depth of cut per revolution is

    d = k (W - W_t)                                for W_t < W <= W_f
    d = k (W_f - W_t) + r k (W - W_f)              for W > W_f   (r = 0.25)

with k = kappa / (UCS a) [mm/rev per kN], a the bit radius [mm], UCS [MPa],
W_t the threshold and W_f the founder WOB [kN]. Axial compliance multiplies
d by a gain g = 1 + b0 + b1 x, x = (W - W_lo)/(W_hi - W_lo) the position in
the plan's WOB range: rigid (0, 0), medium (-0.04, 0.18) and strong
(0, 0.40), so strong gives the highest ROP at high WOB and rigid and medium
cross at x = 0.22 (between the first two steps), as in the thesis.
The rotary speed sags with WOB, N = N_rated (1 - s W/W_hi) with s = 0.05,
and ROP = d N (60/1000) [m/h]. Torque on bit is friction plus cutting,
T = (2/3) mu a W + eps a^2 d / 2 (Detournay & Defourny 1992; mu = 0.3,
eps = UCS) [N m with a in m, W in N, d in m].
The axial vibration (laser, 20 mm range, centred at 10 mm) is a sinusoid
near 4.5 Hz whose amplitude peaks inside a WOB window,
A = A_c exp(-((x - 0.45)/0.45)^2), A_c = 0.03/0.25/0.50 mm for
rigid/medium/strong, with a 15 % second harmonic.

Instrument artefacts (always present): white noise on every channel, rare
load-cell spikes, a WOB that drifts linearly within a step (hoist friction),
a second-order WOB transient and a first-order ROP lag at every step change,
LVDT quantisation (0.005 mm lab, 3 mm field encoder), a fraction of the
vibration seen by the LVDT, and short dropouts (empty fields) in the
optional channels. Effects (`EFFECTS`) add physics with a named strength.

References
----------
Detournay, E., Defourny, P. (1992). A phenomenological model for the drilling
action of drag bits. Int. J. Rock Mech. Min. Sci. 29(1), 13-23.
https://doi.org/10.1016/0148-9062(92)91041-3
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.signal import lfilter

from ..records import DrillOffLog
from ..units import G0

__all__ = ["EFFECTS", "EFFECT_STRENGTHS", "LAB_WOB_KG", "COMPLIANCE_GAIN", "plan_lab_runs",
           "plan_field_runs", "depth_of_cut_mm", "compliance_gain", "bit_torque_Nm",
           "vibration_amplitude_mm", "generate_drilloff_campaign", "simulate_drilloff_log"]

EFFECTS = {
    "rpm_sag": "rotary speed sags strongly with WOB (20 % at the top WOB instead of 5 %)",
    "bit_wear": "ROP falls with cumulative depth drilled: factor 1/(1 + L/L_w), "
                "L_w = 0.5 m lab, 100 m field",
    "bhp_holddown": "chip hold-down by 200 psi bottom-hole pressure: ROP factor "
                    "1/(1 + p/p_h), p_h = 400 psi (bhp_psi channel logged)",
    "spring_closure": "pVARD springs close at high WOB: the compliance benefit (g - 1) "
                      "and the vibration fall linearly to 0 from x = 0.5 to x = 1",
    "bit_bounce": "compliant bit leaves the rock at low WOB (x < 0.3): vibration doubled and "
                  "clipped at the rock face, dynamic WOB, ROP factor 0.85",
    "poor_cleaning": "cuttings reground under the bit: ROP factor 1/(1 + ROP/ROP_c), "
                     "ROP_c = 40 m/h lab, 60 m/h field",
    "wob_drift": "strong WOB drift within each step (+-6 % instead of +-1.5 %)",
    "noise_spikes": "frequent load-cell and LVDT spikes (1 % of samples instead of 0.1 %)",
}

# Strength parameters of the effects (documented in EFFECTS).
EFFECT_STRENGTHS = {
    "rpm_sag": {"sag_fraction": 0.20},
    "bit_wear": {"wear_length_m_lab": 0.5, "wear_length_m_field": 100.0},
    "bhp_holddown": {"bhp_psi": 200.0, "holddown_psi": 400.0},
    "spring_closure": {"x_open": 0.5, "x_closed": 1.0},
    "bit_bounce": {"x_below": 0.3, "rop_factor": 0.85, "vibration_factor": 2.0},
    "poor_cleaning": {"rop_c_m_per_h_lab": 40.0, "rop_c_m_per_h_field": 60.0},
    "wob_drift": {"drift_fraction": 0.06},
    "noise_spikes": {"spike_rate": 0.01},
}

# Five suspended masses [kg]; the ends are the thesis's, the middle three evenly spaced.
LAB_WOB_KG = tuple(float(v) for v in np.round(np.linspace(220.20, 515.65, 5), 2))
COMPLIANCE_GAIN = {"rigid": (0.0, 0.0), "medium": (-0.04, 0.18), "strong": (0.0, 0.40)}
_VIB_AMPLITUDE_MM = {"rigid": 0.03, "medium": 0.25, "strong": 0.50}
_VIB_FREQ_HZ = {"rigid": 4.8, "medium": 4.5, "strong": 4.3}
_BASE_SAG = 0.05
_FOUNDER_SLOPE_RATIO = 0.25
_MU_BIT = 0.3


def depth_of_cut_mm(wob_kN, ucs_mpa, bit_radius_mm, kappa, threshold_kN, founder_kN):
    """Depth of cut per revolution of the rigid bit (threshold + founder law).

    Parameters
    ----------
    wob_kN : float or array_like
        Weight on bit. [kN]
    ucs_mpa : float
        Rock unconfined compressive strength. [MPa]
    bit_radius_mm : float
        Bit radius a. [mm]
    kappa : float
        Drillability constant; k = kappa/(UCS a). [mm/rev * MPa * mm / kN]
    threshold_kN, founder_kN : float
        Threshold WOB W_t and founder WOB W_f. [kN]

    Returns
    -------
    numpy.ndarray
        Depth of cut per revolution. [mm]

    Notes
    -----
    d = k (W - W_t) below the founder point, d = k (W_f - W_t) + r k (W - W_f)
    above it, r = 0.25; d = 0 below the threshold.
    """
    w = np.asarray(wob_kN, dtype=float)
    k = kappa / (ucs_mpa * bit_radius_mm)
    lin = k * np.clip(w - threshold_kN, 0.0, None)
    above = k * (founder_kN - threshold_kN) + _FOUNDER_SLOPE_RATIO * k * (w - founder_kN)
    return np.where(w > founder_kN, above, lin)


def compliance_gain(compliance, x):
    """Multiplier of the depth of cut for a compliance setting.

    Parameters
    ----------
    compliance : str
        ``rigid``, ``medium`` or ``strong`` (any other label: 1).
    x : float or array_like
        Position of the WOB in the plan's WOB range, 0 at the lowest step. [-]

    Returns
    -------
    numpy.ndarray
        g = 1 + b0 + b1 x. [-]
    """
    b0, b1 = COMPLIANCE_GAIN.get(str(compliance), (0.0, 0.0))
    return 1.0 + b0 + b1 * np.asarray(x, dtype=float)


def bit_torque_Nm(wob_kN, doc_mm, ucs_mpa, bit_radius_mm, mu=_MU_BIT):
    """Torque on bit from friction and cutting (Detournay & Defourny).

    Parameters
    ----------
    wob_kN : float or array_like
        Weight on bit. [kN]
    doc_mm : float or array_like
        Depth of cut per revolution. [mm]
    ucs_mpa : float
        Intrinsic specific energy, taken equal to the UCS. [MPa]
    bit_radius_mm : float
        Bit radius. [mm]
    mu : float
        Bit-rock friction coefficient. [-]

    Returns
    -------
    numpy.ndarray
        Torque. [N m]

    Notes
    -----
    T = (2/3) mu a W + eps a^2 d / 2 with a [m], W [N], eps [Pa], d [m].
    """
    a = bit_radius_mm * 1e-3
    w = np.asarray(wob_kN, dtype=float) * 1e3
    return (2.0 / 3.0) * mu * a * w + ucs_mpa * 1e6 * a * a * np.asarray(doc_mm) * 1e-3 / 2.0


def vibration_amplitude_mm(compliance, x):
    """Axial vibration amplitude of the working window (fundamental). [mm]

    Parameters
    ----------
    compliance : str
        Compliance setting.
    x : float or array_like
        Position of the WOB in the plan's WOB range. [-]
    """
    a_c = _VIB_AMPLITUDE_MM.get(str(compliance), 0.1)
    return a_c * np.exp(-((np.asarray(x, dtype=float) - 0.45) / 0.45) ** 2)


def _lab_run(i, compliance, wob_kg, ucs):
    return {
        "run": f"run-{i:02d}", "order": i, "setting": "lab", "compliance": compliance,
        "wob_kg": wob_kg, "wob_kN": round(wob_kg * G0 / 1e3, 6),
        "wob_steps_kN": [round(wob_kg * G0 / 1e3, 6)],
        "bit_diameter_mm": 35.0, "cutters": 2, "rated_rpm": 300.0, "ucs_mpa": ucs,
        "kappa": 78.0, "threshold_kN": 1.2, "founder_kN": 4.3,
        "wob_lo_kN": LAB_WOB_KG[0] * G0 / 1e3, "wob_hi_kN": LAB_WOB_KG[-1] * G0 / 1e3,
        "drill_mm": 15.0, "sample_rate_hz": 100.0, "off_bottom_s": 2.0,
        "flow_gpm": 0.68, "bhp_psi": 0.0, "torque_location": "bit",
    }


def plan_lab_runs(size="thesis") -> list[dict]:
    """The lab campaign: one run per compliance setting and WOB, with model truth.

    Parameters
    ----------
    size : {"thesis", "small"}
        ``thesis``: 3 settings x 5 WOBs = 15 runs; ``small``: 3 runs
        (rigid at the lowest WOB, medium in the middle, strong at the top).

    Returns
    -------
    list of dict
        Per run: ``run, order, compliance, wob_kg, wob_kN, rpm, rated_rpm,
        rop_m_per_h, rop_norm_m_per_h, doc_mm, torque_Nm, ucs_mpa,
        bit_diameter_mm, cutters, vib_freq_hz, vib_amplitude_mm`` (truth
        without effects) and the model constants.
    """
    if size not in ("thesis", "small"):
        from ..errors import InputError
        raise InputError(f"size: expected 'thesis' or 'small', got {size!r}")
    pairs = [(c, w) for c in ("rigid", "medium", "strong") for w in LAB_WOB_KG]
    if size == "small":
        pairs = [("rigid", LAB_WOB_KG[0]), ("medium", LAB_WOB_KG[2]), ("strong", LAB_WOB_KG[4])]
    runs = []
    for i, (c, w) in enumerate(pairs, start=1):
        # concrete batches vary: UCS cycles over 40-46 MPa (deterministic, a plan is not random)
        ucs = 40.0 + 6.0 * ((i * 7) % 13) / 12.0
        run = _lab_run(i, c, w, round(ucs, 2))
        run.update(_steady_truth(run, run["wob_kN"], frozenset()))
        runs.append(run)
    return runs


def plan_field_runs(size="thesis") -> list[dict]:
    """Field-style drill-off logs: several constant-WOB steps per file.

    Parameters
    ----------
    size : {"thesis", "small"}
        ``thesis``: 3 wells (as the 2014 quarry test) x 3 pVARD settings... here
        one log per well with five steps 40-140 kN; ``small``: one log.

    Returns
    -------
    list of dict
        Run dicts with ``wob_steps_kN`` (several steps), a 152 mm bit at 80 rpm,
        UCS 50-60 MPa, torque measured at surface (string friction included).
    """
    n = 3 if size == "thesis" else 1
    runs = []
    for i in range(n):
        steps = [40.0, 65.0, 90.0, 115.0, 140.0]
        run = {
            "run": f"well-{i + 1}", "order": i + 1, "setting": "field",
            "compliance": ("pvard-soft", "pvard-medium", "pvard-stiff")[i % 3],
            "wob_steps_kN": steps, "wob_kN": steps[0], "wob_kg": steps[0] * 1e3 / G0,
            "bit_diameter_mm": 152.0, "cutters": 28, "rated_rpm": 80.0,
            "ucs_mpa": 50.0 + 5.0 * i, "kappa": 78.0, "threshold_kN": 20.0,
            "founder_kN": 110.0, "wob_lo_kN": 40.0, "wob_hi_kN": 140.0,
            "step_length_m": 1.0 + 0.5 * i, "sample_rate_hz": 1.0, "off_bottom_s": 60.0,
            "flow_gpm": 250.0, "bhp_psi": 200.0, "torque_location": "surface",
            "string_torque_Nm": 400.0 + 100.0 * i,
        }
        runs.append(run)
    return runs


def _x(run, wob_kN):
    span = run["wob_hi_kN"] - run["wob_lo_kN"]
    return (np.asarray(wob_kN, dtype=float) - run["wob_lo_kN"]) / span


def _gain(run, wob_kN, effects):
    x = _x(run, wob_kN)
    label = run["compliance"]
    if label.startswith("pvard-"):  # field settings map onto the lab's three
        label = {"pvard-soft": "strong", "pvard-medium": "medium", "pvard-stiff": "rigid"}[label]
    g = compliance_gain(label, x)
    if "spring_closure" in effects:
        s = EFFECT_STRENGTHS["spring_closure"]
        c = np.clip((s["x_closed"] - x) / (s["x_closed"] - s["x_open"]), 0.0, 1.0)
        g = 1.0 + (g - 1.0) * c
    return g, label


def _steady_truth(run, wob_kN, effects, cum_depth_m=0.0):
    """Model values at a constant WOB (no transient, no noise)."""
    g, label = _gain(run, wob_kN, effects)
    a = run["bit_diameter_mm"] / 2.0
    doc = depth_of_cut_mm(wob_kN, run["ucs_mpa"], a, run["kappa"], run["threshold_kN"],
                          run["founder_kN"]) * g
    sag = EFFECT_STRENGTHS["rpm_sag"]["sag_fraction"] if "rpm_sag" in effects else _BASE_SAG
    rpm = run["rated_rpm"] * (1.0 - sag * np.asarray(wob_kN) / run["wob_hi_kN"])
    factor = np.ones_like(np.asarray(doc, dtype=float))
    x = _x(run, wob_kN)
    if "bit_wear" in effects:
        key = "wear_length_m_" + ("field" if run["setting"] == "field" else "lab")
        factor = factor / (1.0 + cum_depth_m / EFFECT_STRENGTHS["bit_wear"][key])
    if "bhp_holddown" in effects:
        s = EFFECT_STRENGTHS["bhp_holddown"]
        factor = factor / (1.0 + s["bhp_psi"] / s["holddown_psi"])
    bounce = "bit_bounce" in effects and label != "rigid" and float(np.max(x)) < \
        EFFECT_STRENGTHS["bit_bounce"]["x_below"]
    if bounce:
        factor = factor * EFFECT_STRENGTHS["bit_bounce"]["rop_factor"]
    doc = doc * factor
    if "poor_cleaning" in effects:
        key = "rop_c_m_per_h_" + ("field" if run["setting"] == "field" else "lab")
        rop_c = EFFECT_STRENGTHS["poor_cleaning"][key]
        rop0 = doc * rpm * 60e-3
        doc = doc / (1.0 + rop0 / rop_c)
    rop = doc * rpm * 60e-3
    amp = vibration_amplitude_mm(label, x)
    if "spring_closure" in effects:
        s = EFFECT_STRENGTHS["spring_closure"]
        amp = amp * np.clip((s["x_closed"] - x) / (s["x_closed"] - s["x_open"]), 0.0, 1.0)
    if bounce:
        amp = amp * EFFECT_STRENGTHS["bit_bounce"]["vibration_factor"]
    torque = bit_torque_Nm(wob_kN, doc, run["ucs_mpa"], a)
    return {
        "rpm": float(rpm), "doc_mm": float(doc), "rop_m_per_h": float(rop),
        "rop_norm_m_per_h": float(rop * run["rated_rpm"] / rpm), "torque_Nm": float(torque),
        "compliance_gain": float(g), "vib_freq_hz": _VIB_FREQ_HZ.get(label, 4.5),
        "vib_amplitude_mm": float(amp), "bounce": bool(bounce),
    }


def _drift_profile(n, frac, rng):
    sign = rng.choice([-1.0, 1.0])
    return sign * frac * np.linspace(-1.0, 1.0, n) * rng.uniform(0.5, 1.0)


def simulate_drilloff_log(run, rng, effects=frozenset(), cum_depth_m=0.0):
    """Simulate one drill-off log (one or several WOB steps) with its truth.

    Parameters
    ----------
    run : dict
        A run from `plan_lab_runs` or `plan_field_runs`.
    rng : numpy.random.Generator
        Random stream.
    effects : frozenset of str
        Names from `EFFECTS`.
    cum_depth_m : float
        Depth the bit has drilled before this log (bit wear). [m]

    Returns
    -------
    (DrillOffLog, dict)
        The record (canonical columns) and its ground truth (``steps``: one dict
        per loaded step with ``t_start_s, t_end_s, wob_kN, rop_m_per_h`` ...).
    """
    effects = frozenset(effects)
    fs = float(run["sample_rate_hz"])
    dt = 1.0 / fs
    field = run["setting"] == "field"
    a = run["bit_diameter_mm"] / 2.0
    steps = list(run["wob_steps_kN"])
    # Step durations from the steady ROP: a lab run drills drill_mm; a field step a fixed length.
    tau_w = 10.0 if field else 0.25  # load transient time constant [s]
    tau_r = 8.0 if field else 0.15   # ROP lag behind the load [s]
    truths, durations = [], []
    cum = cum_depth_m
    for w in steps:
        tr = _steady_truth(run, w, effects, cum)
        length_mm = run["step_length_m"] * 1e3 if field else run["drill_mm"]
        # the load transient and the ROP lag cost about (tau_w + tau_r) of drilling
        durations.append(length_mm / (tr["rop_m_per_h"] / 3.6) + tau_w + tau_r)
        cum += length_mm * 1e-3
        truths.append(tr)
    t0 = float(run["off_bottom_s"])
    edges = np.concatenate([[0.0, t0], t0 + np.cumsum(durations)])
    n = int(np.floor(edges[-1] * fs)) + 1
    t = np.arange(n) * dt
    idx = np.searchsorted(edges, t, side="right") - 1  # 0 = off bottom, k = step k
    idx = np.clip(idx, 0, len(steps))
    drift_frac = EFFECT_STRENGTHS["wob_drift"]["drift_fraction"] if "wob_drift" in effects \
        else 0.015

    wob_nom = np.zeros(n)
    for k, w in enumerate(steps, start=1):
        sel = idx == k
        wob_nom[sel] = w * (1.0 + _drift_profile(int(sel.sum()), drift_frac, rng))
    # second-order transient at each load change (off bottom -> step 1 included)
    wob_true = wob_nom.copy()
    prev = 0.0
    for k, w in enumerate(steps, start=1):
        sel = idx == k
        ts = t[sel] - edges[k]
        level0 = wob_nom[sel][0]
        wob_true[sel] = wob_nom[sel] + (prev - level0) * np.exp(-ts / tau_w) * \
            np.cos(2.0 * np.pi * ts / (4.0 * tau_w))
        prev = wob_nom[sel][-1]

    # instantaneous model ROP at the true WOB, then a first-order lag
    rop_inst = np.zeros(n)
    rpm_true = np.full(n, float(run["rated_rpm"]))
    amp = np.zeros(n)
    freq = np.full(n, 4.5)
    for k, w in enumerate(steps, start=1):
        sel = idx == k
        g, label = _gain(run, wob_true[sel], effects)
        doc_rigid = depth_of_cut_mm(np.clip(wob_true[sel], 0, None), run["ucs_mpa"], a,
                                    run["kappa"], run["threshold_kN"], run["founder_kN"])
        tr = truths[k - 1]
        # effect factors are constant within a step: scale the rigid law to the step's truth
        scale = tr["doc_mm"] / max(float(depth_of_cut_mm(w, run["ucs_mpa"], a, run["kappa"],
                                                         run["threshold_kN"],
                                                         run["founder_kN"]) *
                                         _gain(run, w, effects)[0]), 1e-12)
        doc_k = doc_rigid * g * scale
        sag = EFFECT_STRENGTHS["rpm_sag"]["sag_fraction"] if "rpm_sag" in effects else _BASE_SAG
        rpm_true[sel] = run["rated_rpm"] * (1.0 - sag * wob_true[sel] / run["wob_hi_kN"])
        rop_inst[sel] = doc_k * rpm_true[sel] / 60.0  # mm/s
        amp[sel] = tr["vib_amplitude_mm"]
        freq[sel] = tr["vib_freq_hz"]
    alpha = dt / (tau_r + dt)
    rop_lag = lfilter([alpha], [1.0, alpha - 1.0], rop_inst)  # first-order lag
    depth_true = np.concatenate([[0.0], np.cumsum(0.5 * (rop_lag[1:] + rop_lag[:-1]) * dt)])
    depth_true += 100.0 if not field else 35_000.0  # depth of the hole at the start

    # ground truth per step: mean true rate over the central 70 % of the step
    step_truth = []
    for k, w in enumerate(steps, start=1):
        ta, tb = edges[k], edges[k + 1]
        lo, hi = ta + 0.15 * (tb - ta), tb - 0.15 * (tb - ta)
        da, db = np.interp([lo, hi], t, depth_true)
        sel = (t >= lo) & (t <= hi)
        tr = dict(truths[k - 1])
        tr.update({
            "step": k, "t_start_s": float(ta), "t_end_s": float(tb),
            "wob_nominal_kN": float(w), "wob_kN": float(np.mean(wob_true[sel])),
            "rop_steady_m_per_h": tr["rop_m_per_h"],
            "rop_m_per_h": float((db - da) / (hi - lo) * 3.6),
            "rpm": float(np.mean(rpm_true[sel])),
        })
        tr["rop_norm_m_per_h"] = tr["rop_m_per_h"] * run["rated_rpm"] / tr["rpm"]
        tr["doc_mm"] = tr["rop_m_per_h"] / 0.06 / tr["rpm"]
        # noise-free depth along the step, so that the true mean rate over any
        # window an analysis chooses can be computed (interpolate; 101 points)
        tp = np.linspace(ta, tb, 101)
        tr["profile_time_s"] = [round(float(v), 6) for v in tp]
        tr["profile_depth_mm"] = [round(float(v), 7) for v in np.interp(tp, t, depth_true)]
        step_truth.append(tr)

    # --- measured channels ---
    phase = rng.uniform(0, 2 * np.pi)
    omega_t = np.cumsum(2.0 * np.pi * freq * dt) + phase
    vib = amp * np.sin(omega_t) + 0.15 * amp * np.sin(2 * omega_t + 0.7)
    bounce_sel = np.zeros(n, bool)
    if "bit_bounce" in effects:
        for k in range(1, len(steps) + 1):
            if step_truth[k - 1]["bounce"]:
                bounce_sel |= idx == k
        # the bit cannot go below the rock face: clip the downward half-waves
        vib = np.where(bounce_sel, np.maximum(vib, -0.3 * amp), vib)
    vibration = 10.0 + vib + rng.normal(0, 0.01, n)
    vibration = np.clip(vibration, 0.0, 20.0)

    wob_meas = wob_true * (1 + rng.normal(0, 0.004, n)) + \
        rng.normal(0, 0.01 if not field else 0.5, n)
    if "bit_bounce" in effects:
        stiff = 2.0 if not field else 5.0  # dynamic load per mm of vibration [kN/mm]
        # the mean contact force still equals the static WOB: the dynamic part has zero mean
        dyn = np.zeros(n)
        for k in range(1, len(steps) + 1):
            sel = bounce_sel & (idx == k)
            if sel.any():
                dyn[sel] = stiff * (vib[sel] - vib[sel].mean())
        wob_meas = wob_meas + dyn
    spike_rate = EFFECT_STRENGTHS["noise_spikes"]["spike_rate"] if "noise_spikes" in effects \
        else 0.001
    nsp = rng.binomial(n, spike_rate)
    where = rng.integers(0, n, nsp)
    wob_meas[where] += rng.choice([-1, 1], nsp) * rng.uniform(0.1, 0.5, nsp) * max(steps)

    depth_meas = depth_true + 0.1 * vib + rng.normal(0, 0.004 if not field else 1.0, n)
    if "noise_spikes" in effects:
        nsd = rng.binomial(n, spike_rate / 2)
        w2 = rng.integers(0, n, nsd)
        depth_meas[w2] += rng.choice([-1, 1], nsd) * rng.uniform(0.2, 1.0, nsd) * \
            (1.0 if not field else 50.0)
    q = 0.005 if not field else 3.0
    depth_meas = np.round(depth_meas / q) * q

    rpm_meas = rpm_true * (1 + rng.normal(0, 0.01, n))
    rpm_meas[idx == 0] = run["rated_rpm"] * (1 + rng.normal(0, 0.01, int((idx == 0).sum())))
    torque_bit = np.zeros(n)
    for k, w in enumerate(steps, start=1):
        sel = idx == k
        torque_bit[sel] = bit_torque_Nm(wob_true[sel], rop_lag[sel] * 60.0 / rpm_true[sel],
                                        run["ucs_mpa"], a)
    torque_true = torque_bit + (run.get("string_torque_Nm", 0.0) if field else 0.0)
    torque_meas = torque_true + rng.normal(0, 0.03, n) * np.maximum(torque_true, 1.0)
    bhp_level = EFFECT_STRENGTHS["bhp_holddown"]["bhp_psi"] if "bhp_holddown" in effects \
        else run["bhp_psi"]
    data = {
        "time_s": np.round(t, 6), "depth_mm": depth_meas, "wob_kN": wob_meas, "rpm": rpm_meas,
        "torque_Nm": torque_meas,
    }
    if not field:
        data["vibration_mm"] = vibration
    data["bhp_psi"] = bhp_level + rng.normal(0, 0.5 if bhp_level else 0.05, n)
    data["flow_gpm"] = run["flow_gpm"] * (1 + rng.normal(0, 0.02, n))
    df = pd.DataFrame(data)
    # dropouts: empty fields in the optional channels (a logger hiccup)
    for col in ("rpm", "torque_Nm", "flow_gpm"):
        if rng.random() < 0.5:
            start = int(rng.integers(0, max(n - 10, 1)))
            length = int(rng.integers(2, max(3, int(0.01 * n))))
            df.loc[start:start + length, col] = np.nan
    meta = {
        "run": run["run"], "bit_diameter_mm": run["bit_diameter_mm"],
        "cutters": run["cutters"], "compliance": run["compliance"],
        "rated_rpm": run["rated_rpm"], "ucs_mpa": run["ucs_mpa"],
        "torque_location": run["torque_location"], "sample_rate_hz": fs,
    }
    rec = DrillOffLog(data=df, meta=meta, source=f"<virtuallab {run['run']}>",
                      provenance={"format": "virtuallab"})
    truth = {
        "run": run["run"], "compliance": run["compliance"], "setting": run["setting"],
        "effects": sorted(effects), "rated_rpm": run["rated_rpm"],
        "bit_diameter_mm": run["bit_diameter_mm"], "ucs_mpa": run["ucs_mpa"],
        "threshold_kN": run["threshold_kN"], "founder_kN": run["founder_kN"],
        "kappa": run["kappa"], "cum_depth_before_m": cum_depth_m,
        "torque_location": run["torque_location"],
        "string_torque_Nm": float(run.get("string_torque_Nm", 0.0)) if field else 0.0,
        "steps": [_jsonable(s) for s in step_truth],
    }
    if len(steps) == 1:  # the lab's one-step runs: the step's truth at top level too
        for key in ("wob_kN", "rop_m_per_h", "rop_norm_m_per_h", "rpm", "doc_mm", "torque_Nm",
                    "vib_freq_hz", "vib_amplitude_mm"):
            truth[key] = step_truth[0][key]
        truth["wob_kg"] = truth["wob_kN"] * 1e3 / G0
    return rec, truth


def _jsonable(d):
    return {k: (float(v) if isinstance(v, (np.floating, float)) and not isinstance(v, bool)
                else v) for k, v in d.items()}


def generate_drilloff_campaign(runs, rng, effects=frozenset()):
    """Simulate every run of a plan, in run order (bit wear accumulates).

    Parameters
    ----------
    runs : list of dict
        From `plan_lab_runs` or `plan_field_runs`.
    rng : numpy.random.Generator
        Random stream (one draw sequence for the whole campaign).
    effects : frozenset of str
        Names from `EFFECTS`; unknown names raise `InputError`.

    Returns
    -------
    list of (DrillOffLog, dict)
        One record and its ground truth per run.
    """
    unknown = sorted(set(effects) - set(EFFECTS))
    if unknown:
        from ..errors import InputError
        raise InputError(f"unknown drill-off effect(s) {unknown}; valid: {sorted(EFFECTS)}")
    out = []
    cum = {"lab": 0.0, "field": 0.0}
    for run in runs:  # in the order given: bit wear accumulates along it
        rec, truth = simulate_drilloff_log(run, rng, effects, cum[run["setting"]])
        for s in truth["steps"]:
            cum[run["setting"]] += (s["rop_m_per_h"] / 3600.0) * (s["t_end_s"] - s["t_start_s"])
        out.append((rec, truth))
    return out
