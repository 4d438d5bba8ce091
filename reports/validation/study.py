"""Virtual-lab campaigns for the loop's own tests and its detection study.

The drill-off virtual lab (`labdata.virtuallab.drilloff`) is nearly noise-free
from run to run (the step ROP it measures scatters by about 0.02 %), while real
lab campaigns scatter by a few percent because every concrete cylinder differs.
`virtual_step_table` therefore draws each run's true UCS around the nominal
value (lognormal, ``ucs_scatter`` = 2 % by default) and writes the nominal
value into the record's metadata: the model sees the UCS the lab would know,
the rock drills with its own. Everything else is the virtual lab's.

`detection_study` runs the loop over many seeded campaigns per injected effect
and counts how often the right effect is named, how much the held-out RMSE
falls, and how often an effect-free campaign yields a false detection; for
local effects (`AFFECTED_STEPS`: bit bounce, spring closure) it also gives the
held-out error on the steps the effect changes. `dem_null_study` runs the DEM
model's loop on effect-free campaigns with and without the surrogate's
parameter covariance in its GLS.

Why rpm sag and regrinding are confused on the thesis matrix (diagnosed on
development seeds): the virtual rig's speed sags as an exact function of WOB,
N = N_r (1 - s W/W_hi), and the matrix has one rotary-speed set-point, so the
measured rpm carries nothing the WOB does not; both effects then lower the ROP
as smooth functions of WOB (their signatures have a cosine of 0.99 on the 15
steps), and with bit wear fitted as well the true model fits worse than
wear + regrinding in about 15 % of campaigns, in-sample as well as held out.
Regrinding scales with the ROP level and rpm sag with the relative speed, so a
design that drills each WOB level at several set-points separates them
(``rpm_setpoints``).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from labdata.errors import InputError
from labdata.virtuallab.drilloff import (EFFECT_STRENGTHS, generate_drilloff_campaign,
                                         plan_lab_runs)
from labdata.virtuallab.drilloff import _steady_truth as _virtual_truth

from .loop import loop_drilloff, nested_holdout_error
from .rom import is_rigid
from .tables import campaign_step_table

__all__ = ["synthetic_depth_log", "fast_step_table", "fast_calibration_table", "categorical_study", "confounded_table",
           "confounded_study", "virtual_step_table", "calibration_table", "detection_study", "summarise_study",
           "dem_null_study", "affected_steps", "AFFECTED_STEPS", "STUDY_EFFECTS",
           "CALIBRATION_SEEDS"]

STUDY_EFFECTS = ("rpm_sag", "bit_wear", "bhp_holddown", "spring_closure", "bit_bounce",
                 "poor_cleaning")
CALIBRATION_SEEDS = (910_001, 910_002, 910_003)


def virtual_step_table(seed, effects=(), ucs_scatter=0.02, windows="wob", rpm_setpoints=None):
    """One virtual-lab thesis campaign (15 runs), analysed into a step table.

    Parameters
    ----------
    seed : int
        Seed of the campaign (UCS draws and the virtual lab's noise).
    effects : iterable of str
        Virtual-lab effects switched on.
    ucs_scatter : float
        Lognormal sigma of each run's true UCS around the nominal. [-]
    windows : {"wob", "detect"}
        Step windows (see `campaign_step_table`).
    rpm_setpoints : sequence of float, optional
        A design variant (not the thesis's): the rated rotary speed of each run
        cycles through these set-points, shifted by one per compliance setting, so
        that each WOB level is drilled at every set-point when there are as many
        settings as set-points (thesis: 3 settings x 5 WOB levels). [rpm]
    """
    rng = np.random.default_rng(seed)
    runs = plan_lab_runs("thesis")
    if rpm_setpoints is not None:
        sp = [float(v) for v in rpm_setpoints]
        if not sp or not all(np.isfinite(v) and v > 0 for v in sp):
            raise InputError(f"rpm_setpoints: expected positive rotary speeds, got "
                             f"{list(rpm_setpoints)!r}")
        blocks = list(dict.fromkeys(r["compliance"] for r in runs))
        level = {}
        for r in runs:
            b = blocks.index(r["compliance"])
            j = level[b] = level.get(b, -1) + 1
            r["rated_rpm"] = sp[(j + b) % len(sp)]
    nominal = {r["run"]: r["ucs_mpa"] for r in runs}
    for r in runs:
        r["ucs_mpa"] = float(r["ucs_mpa"] * np.exp(rng.normal(0.0, ucs_scatter)))
    camp = generate_drilloff_campaign(runs, rng, frozenset(effects))
    recs = []
    for rec, _truth in camp:
        rec.meta["ucs_mpa"] = nominal[rec.meta["run"]]
        recs.append(rec)
    return campaign_step_table(recs, windows=windows)


def calibration_table(seeds=CALIBRATION_SEEDS, ucs_scatter=0.02):
    """The baseline campaigns (no effect) the ROM is calibrated on, stacked."""
    parts = []
    for s in seeds:
        t = virtual_step_table(s, (), ucs_scatter)
        t["run"] = [f"cal{s}-{r}" for r in t["run"]]
        parts.append(t)
    return pd.concat(parts, ignore_index=True)


def _wob_position(table):
    """x = (W - W_lo)/(W_hi - W_lo) over the campaign's WOB range (the virtual lab's
    position in the plan's WOB range). [-]"""
    w = table["wob_kN"].to_numpy(float)
    return (w - w.min()) / max(w.max() - w.min(), 1e-12)


def _compliant(table):
    return ~np.array([is_rigid(v) for v in table["compliance"]])


# the steps an effect of the virtual lab changes (labdata.virtuallab.drilloff): local effects
# only; the others touch every step
AFFECTED_STEPS = {
    "bit_bounce": lambda t: _compliant(t) & (
        _wob_position(t) < EFFECT_STRENGTHS["bit_bounce"]["x_below"]),
    "spring_closure": lambda t: _compliant(t) & (
        _wob_position(t) > EFFECT_STRENGTHS["spring_closure"]["x_open"]),
}


def affected_steps(table, effects):
    """Mask of the steps the injected local effects change, or None when an effect of
    ``effects`` has no rule in `AFFECTED_STEPS` (it touches every step)."""
    if not effects or any(e not in AFFECTED_STEPS for e in effects):
        return None
    mask = np.zeros(len(table), bool)
    for e in effects:
        mask |= AFFECTED_STEPS[e](table)
    return mask


def detection_study(seeds, conditions, calibration, nested_folds=0, table_kwargs=None,
                    **loop_kwargs) -> pd.DataFrame:
    """Run the loop on one campaign per (condition, seed).

    Parameters
    ----------
    seeds : iterable of int
        Campaign seeds (use a range the loop was not developed on).
    conditions : list of tuple of str
        Injected effect sets; ``()`` for effect-free.
    calibration : pandas.DataFrame
        Calibration table for the ROM.
    nested_folds : int
        When > 1, also the honest held-out RMSE of the whole procedure: the
        loop (effect selection included) re-run inside each of that many outer
        folds of runs, each outer fold predicted by the model chosen without it
        (`nested_holdout_error`).
    table_kwargs : dict, optional
        Passed to `virtual_step_table` (e.g. ``rpm_setpoints``).

    Returns
    -------
    pandas.DataFrame
        One row per campaign: ``effects, seed, found, named, correct,
        correct_or_alternative, ambiguous, hit, false_positive, rmse_before,
        rmse_after, rmse_ratio, elapsed_s`` and, with ``nested_folds``,
        ``nested_rmse_before, nested_rmse_after, nested_ratio,
        nested_fold_correct`` (share of outer folds whose selection is the
        injected set); for local effects (`AFFECTED_STEPS`) also
        ``n_affected, rmse_affected_before, rmse_affected_after, affected_ratio``,
        the same held-out errors on the steps the effect changes only.
    """
    import time
    rows = []
    for cond in conditions:
        for s in seeds:
            tab = virtual_step_table(s, cond, **(table_kwargs or {}))
            res = loop_drilloff(tab, calibration=calibration, **loop_kwargs)
            found = res.found
            its = [it for it in res.iterations if it.effect is not None]
            sets = [{it.effect, *it.alternatives} for it in its]
            row = {"effects": "+".join(cond) or "none", "seed": int(s),
                   "found": "+".join(found) or "none",
                   "named": " + ".join(it.named for it in its) or "none",
                   "correct": set(found) == set(cond),
                   # every injected effect among the named (A or B), every named set holding
                   # an injected one
                   "correct_or_alternative": (all(any(e in z for z in sets) for e in cond)
                                              and all(z & set(cond) for z in sets)),
                   "ambiguous": any(it.alternatives for it in its),
                   "hit": set(cond) <= set(found) if cond else not found,
                   "false_positive": bool(set(found) - set(cond)),
                   "rmse_before": res.error_initial.rmse,
                   "rmse_after": res.error_final.rmse,
                   "rmse_ratio": res.error_final.rmse / res.error_initial.rmse,
                   "elapsed_s": res.elapsed_s}
            hit = affected_steps(tab, cond)
            if hit is not None and hit.any():
                e0 = res.y[hit] - res.cv_pred_initial[hit]
                e1 = res.y[hit] - res.cv_pred_final[hit]
                row.update(n_affected=int(hit.sum()),
                           rmse_affected_before=float(np.sqrt(np.mean(e0 ** 2))),
                           rmse_affected_after=float(np.sqrt(np.mean(e1 ** 2))))
                row["affected_ratio"] = row["rmse_affected_after"] / row["rmse_affected_before"]
            if nested_folds and nested_folds > 1:
                t0 = time.perf_counter()
                kw = dict(loop_kwargs, diagnostics=False)
                nh = nested_holdout_error(
                    lambda tr: loop_drilloff(tr, calibration=calibration, **kw), tab,
                    tab["run"].to_numpy(), n_folds=nested_folds, seed=int(s))
                row.update(nested_rmse_before=nh["rmse_initial"],
                           nested_rmse_after=nh["rmse_final"],
                           nested_ratio=nh["rmse_final"] / nh["rmse_initial"],
                           nested_fold_correct=float(np.mean([set(f) == set(cond)
                                                              for f in nh["found"]])),
                           nested_elapsed_s=time.perf_counter() - t0)
            rows.append(row)
    return pd.DataFrame(rows)


def summarise_study(rows: pd.DataFrame, confidence=0.95) -> pd.DataFrame:
    """Rates per condition with Clopper-Pearson intervals.

    Returns
    -------
    pandas.DataFrame
        Per condition: ``n, named_rate (+ci), hit_rate, false_positive_rate (+ci),
        halved_rate, median_rmse_ratio, mean_elapsed_s``, ``named_or_alt_rate,
        ambiguous_rate``, for local effects (`AFFECTED_STEPS`) ``affected_halved_rate,
        median_affected_ratio, n_affected_steps`` and, for nested rows, ``nested_halved_rate,
        median_nested_ratio, nested_fold_correct``; ``named_rate`` counts
        campaigns whose found set equals the injected set (for ``none``: nothing
        found), ``hit_rate`` those where every injected effect is among the found,
        ``false_positive_rate`` those with an effect found that was not injected.
    """
    from statsmodels.stats.proportion import proportion_confint
    out = []
    for cond, g in rows.groupby("effects", sort=False):
        n = len(g)
        k = int(g["correct"].sum())
        fp = int(g["false_positive"].sum())
        lo, hi = proportion_confint(k, n, alpha=1 - confidence, method="beta")
        flo, fhi = proportion_confint(fp, n, alpha=1 - confidence, method="beta")
        out.append({"effects": cond, "n": n, "named_rate": k / n, "named_ci_low": lo,
                    "named_ci_high": hi, "hit_rate": float(g["hit"].mean()),
                    "false_positive_rate": fp / n, "fp_ci_low": flo,
                    "fp_ci_high": fhi, "halved_rate": float((g["rmse_ratio"] <= 0.5).mean()),
                    "median_rmse_ratio": float(g["rmse_ratio"].median()),
                    "mean_elapsed_s": float(g["elapsed_s"].mean())})
        if "correct_or_alternative" in g:
            out[-1].update(named_or_alt_rate=float(g["correct_or_alternative"].mean()),
                           ambiguous_rate=float(g["ambiguous"].mean()))
        if "affected_ratio" in g and g["affected_ratio"].notna().any():
            a = g["affected_ratio"].dropna()
            out[-1].update(affected_halved_rate=float((a <= 0.5).mean()),
                           median_affected_ratio=float(a.median()),
                           n_affected_steps=float(g["n_affected"].median()))
        if "nested_ratio" in g:
            out[-1].update(nested_halved_rate=float((g["nested_ratio"] <= 0.5).mean()),
                           median_nested_ratio=float(g["nested_ratio"].median()),
                           nested_fold_correct=float(g["nested_fold_correct"].mean()),
                           mean_nested_elapsed_s=float(g["nested_elapsed_s"].mean()))
    return pd.DataFrame(out)


def dem_null_study(seeds, sweep, source="dem", calibrate=(), noise_sd=0.02, design_seed=20_000,
                   **loop_kwargs) -> pd.DataFrame:
    """Effect-free campaigns against the DEM model (`loop_dem`), each run twice: with and
    without the surrogate's parameter covariance in the GLS.

    Parameters
    ----------
    seeds : iterable of int
        Campaign seeds.
    sweep : DemSurrogate, pandas.DataFrame or path
        The DEM sweep (`reports.validation.dem_model.as_surrogate`).
    source : {"dem", "virtual"}
        ``dem``: the measured ROP of every step is the DEM surrogate itself with its
        constants drawn from N(theta_hat, Sigma) (another DEM as likely as the fitted
        one: the model is right up to its own parameter uncertainty) times a lognormal
        scatter ``noise_sd``, on the steps of one effect-free virtual campaign
        (``design_seed``); ``virtual``: the virtual lab's effect-free campaign of each
        seed (the DEM is then also wrong in shape; use ``calibrate``).
    calibrate : tuple of str
        DEM-to-bit constants fitted first (`loop_dem`).
    noise_sd : float
        Log-scale scatter of the ``dem`` source's measured ROP. [-]

    Returns
    -------
    pandas.DataFrame
        One row per (seed, uncertainty): ``seed, uncertainty, found, false_positive,
        rmse_before, rmse_after, noise_sd_est`` (the GLS's s on ln ROP, NaN without).
    """
    import dataclasses

    from .dem_model import DemRopModel, as_surrogate
    from .loop import loop_dem
    sur = as_surrogate(sweep)
    design = virtual_step_table(design_seed) if source == "dem" else None
    if source not in ("dem", "virtual"):
        raise InputError(f"source: expected 'dem' or 'virtual', got {source!r}")
    rows = []
    for s in seeds:
        if source == "dem":
            rng = np.random.default_rng(s)
            star = dataclasses.replace(sur, params=dict(zip(sur.names, rng.multivariate_normal(
                [sur.params[n] for n in sur.names], sur.cov))))
            m = DemRopModel(surrogate=star)
            tab = design.copy()
            tab["rop_m_per_h"] = m.predict_arrays(m._data(tab), {}) * np.exp(
                rng.normal(0.0, noise_sd, len(tab)))
        else:
            tab = virtual_step_table(s)
        for unc in (False, True):
            res = loop_dem(tab, sur, calibrate=calibrate, surrogate_uncertainty=unc,
                           **loop_kwargs)
            nv = getattr(res.initial_model, "noise_var", None)
            rows.append({"seed": int(s), "uncertainty": unc,
                         "found": "+".join(res.found) or "none",
                         "false_positive": bool(res.found),
                         "rmse_before": res.error_initial.rmse,
                         "rmse_after": res.error_final.rmse,
                         "noise_sd_est": float(np.sqrt(nv)) if unc and nv else np.nan})
    return pd.DataFrame(rows)


FAST_CALIBRATION_SEEDS = (920_001, 920_002, 920_003)
_BATCHES = ("A", "B", "C")


def fast_step_table(seed, effects=(), replicates=2, batch_offset=None, decoys=False,
                    ucs_scatter=0.02, rop_noise=0.003):
    """A cheap virtual-lab campaign at step level (milliseconds instead of seconds).

    The steps are the virtual lab's ground truth (`labdata.virtuallab.drilloff`'s
    steady-state law, with its effects) for the thesis matrix repeated ``replicates``
    times (3 settings x 5 WOB x replicates runs, one step each, in a seeded random
    order), with each run's true UCS drawn around the nominal (lognormal
    ``ucs_scatter``; the table carries the nominal, as `virtual_step_table`) and a
    step-analysis scatter on the measured ROP (lognormal ``rop_noise``, about the
    scatter `labdata.analysis` leaves on the virtual lab's 15 mm runs) and on rpm
    (0.3 %). No time series is simulated, so the analysis itself is not exercised:
    `virtual_step_table` is the full instrument.

    Parameters
    ----------
    seed : int
        Seed of everything random here.
    effects : iterable of str
        Virtual-lab effects.
    replicates : int
        Runs per (setting, WOB) cell.
    batch_offset : (float, float), optional
        A hidden categorical effect: each run's rock comes from batch A, B or C (as
        balanced as the run count allows, assigned at random); batch B's ROP is
        ``1 + s1`` and C's ``1 - s2`` times A's with s1, s2 drawn uniformly in this
        range. [-]
    decoys : bool
        Add categorical keys with no effect: ``rock_batch`` (A/B/C at random, a batch
        label that does nothing), ``operator`` (2 levels), ``test_day`` (the runs in
        blocks of 6 in drilling order) and ``bit_serial`` (one per run: an identifier).

    Returns
    -------
    pandas.DataFrame
        The step table (``run, run_order, compliance, wob_kN, wob_sd_kN, rop_m_per_h,
        rop_se_m_per_h, rpm, rated_rpm, bit_diameter_mm, ucs_mpa, cutters, cum_depth_m,
        bhp_psi, flow_gpm``, ``batch`` when given, the decoys) and in ``attrs["truth"]``
        the batch factors.
    """
    rng = np.random.default_rng(seed)
    effects = frozenset(effects)
    plan = plan_lab_runs("thesis") * int(replicates)
    order = rng.permutation(len(plan))
    runs = [dict(plan[i]) for i in order]
    n = len(runs)
    batch = np.array([_BATCHES[i % 3] for i in range(n)], dtype=object)[rng.permutation(n)]
    factor = {"A": 1.0, "B": 1.0, "C": 1.0}
    if batch_offset is not None:
        lo, hi = batch_offset
        factor = {"A": 1.0, "B": 1.0 + rng.uniform(lo, hi), "C": 1.0 - rng.uniform(lo, hi)}
    bhp = EFFECT_STRENGTHS["bhp_holddown"]["bhp_psi"] if "bhp_holddown" in effects else 0.0
    rows, cum = [], 0.0
    for i, run in enumerate(runs):
        true = dict(run, ucs_mpa=run["ucs_mpa"] * float(np.exp(rng.normal(0.0, ucs_scatter))))
        t = _virtual_truth(true, run["wob_kN"], effects, cum)
        rop = t["rop_m_per_h"] * factor[batch[i]] * float(np.exp(rng.normal(0.0, rop_noise)))
        rows.append({"run": f"run-{i + 1:02d}", "run_order": i + 1, "step": 1,
                     "compliance": run["compliance"], "wob_kN": run["wob_kN"],
                     "wob_sd_kN": 0.007 * run["wob_kN"] * (2.5 if t["bounce"] else 1.0),
                     "rop_m_per_h": rop, "rop_se_m_per_h": rop_noise * rop,
                     "rpm": t["rpm"] * float(np.exp(rng.normal(0.0, 0.003))),
                     "rated_rpm": run["rated_rpm"], "bit_diameter_mm": run["bit_diameter_mm"],
                     "ucs_mpa": run["ucs_mpa"], "cutters": run["cutters"],
                     "cum_depth_m": cum, "bhp_psi": bhp + rng.normal(0.0, 0.5),
                     "flow_gpm": run["flow_gpm"] + rng.normal(0.0, 0.003)})
        cum += run["drill_mm"] * 1e-3
    tab = pd.DataFrame(rows)
    if batch_offset is not None:
        tab["batch"] = batch
    if decoys:
        tab["rock_batch"] = np.array(_BATCHES, dtype=object)[rng.integers(0, 3, n)]
        tab["operator"] = np.array(["op-1", "op-2"], dtype=object)[rng.integers(0, 2, n)]
        tab["test_day"] = [f"day-{1 + i // 6}" for i in range(n)]
        tab["bit_serial"] = [f"SN{seed % 1000:03d}-{i:02d}" for i in range(n)]
    tab.attrs["truth"] = {"batch_factor": factor}
    return tab


def fast_calibration_table(seeds=FAST_CALIBRATION_SEEDS):
    """Baseline campaigns of `fast_step_table` (no effect), stacked: the ROM's
    calibration for the fast studies."""
    parts = []
    for s in seeds:
        t = fast_step_table(s)
        t["run"] = [f"cal{s}-{r}" for r in t["run"]]
        parts.append(t)
    return pd.concat(parts, ignore_index=True)


def categorical_study(seeds, calibration, batch_offset=(0.08, 0.15), decoys=False, **loop_kw):
    """The loop over fast campaigns with (or without) a hidden batch effect.

    Returns
    -------
    pandas.DataFrame
        Per campaign: ``seed, found, named, batch_named, any_effect, rmse_before,
        rmse_after`` (held-out, m/h).
    """
    loop_kw.setdefault("diagnostics", False)
    loop_kw.setdefault("n_boot", 50)
    rows = []
    for s in seeds:
        tab = fast_step_table(s, batch_offset=batch_offset, decoys=decoys)
        res = loop_drilloff(tab, calibration=calibration, **loop_kw)
        named = [it.named for it in res.iterations if it.effect is not None]
        rows.append({"seed": int(s), "found": "+".join(res.found) or "none",
                     "named": " | ".join(named) or "none",
                     "batch_named": any("batch" in n.split(" or ") for n in named),
                     "any_effect": bool(res.found), "rmse_before": res.error_initial.rmse,
                     "rmse_after": res.error_final.rmse})
    return pd.DataFrame(rows)


def confounded_table(seed, design="bit_change", size=0.12):
    """A fast campaign whose effect sits on variables collinear by construction.

    ``bit_change``: the first half of the runs (drilling order) with the 2013 bit
    (back rake 20 deg, 0.5 in cutters), the second half in 2015 with a new bit (25 deg,
    0.625 in); the new bit drills ``size`` faster (ROP x (1 - size/2) and x (1 + size/2)). ``year``, ``back_rake_deg`` and
    ``cutter_diameter_in`` make the same partition of the rows.
    ``two_sensors``: a room temperature logged twice (``room_temperature_c``, and
    ``logger_temperature_c`` = it + 0.3 C noise: r about 0.997); ROP x exp(-``size``/8 per
    C) about the campaign mean of the first.
    """
    tab = fast_step_table(seed)
    rng = np.random.default_rng(seed + 1)
    n = len(tab)
    if design == "bit_change":
        new = tab["run_order"].to_numpy() > n // 2
        tab["year"] = np.where(new, 2015, 2013)
        tab["back_rake_deg"] = np.where(new, 25.0, 20.0)
        tab["cutter_diameter_in"] = np.where(new, 0.625, 0.5)
        # relative to the calibration bit the old bit drills size/2 slower, the new one
        # size/2 faster (a generic factor carries no level: see test_loop_drilloff)
        f = np.where(new, 1.0 + size / 2, 1.0 - size / 2)
        tab["rop_m_per_h"] *= f
        tab["rop_se_m_per_h"] *= f
        tab.attrs["collinear"] = ("year", "back_rake_deg", "cutter_diameter_in")
    elif design == "two_sensors":
        t = np.round(rng.uniform(15.0, 30.0, n), 1)
        tab["room_temperature_c"] = t
        tab["logger_temperature_c"] = np.round(t + rng.normal(0.0, 0.3, n), 1)
        tab["rop_m_per_h"] *= np.exp(-size / 8.0 * (t - t.mean()))
        tab.attrs["collinear"] = ("room_temperature_c", "logger_temperature_c")
    else:
        raise InputError(f"design: expected 'bit_change' or 'two_sensors', got {design!r}")
    return tab


def confounded_study(seeds, calibration, design="bit_change", **loop_kw):
    """How often the loop names every variable of a collinear set together.

    Returns
    -------
    pandas.DataFrame
        Per campaign: ``seed, named, all_named`` (every collinear variable in the first
        iteration's ``named``), ``sentence`` (the confounding note).
    """
    loop_kw.setdefault("diagnostics", False)
    loop_kw.setdefault("n_boot", 50)
    loop_kw.setdefault("n_folds", 10)
    rows = []
    for s in seeds:
        tab = confounded_table(s, design)
        res = loop_drilloff(tab, calibration=calibration, **loop_kw)
        it = res.iterations[0]
        names = (it.named or "").split(" or ")
        rows.append({"seed": int(s), "named": it.named or "none",
                     "all_named": all(c in names for c in tab.attrs["collinear"]),
                     "sentence": it.confounding or ""})
    return pd.DataFrame(rows)


def _ar1(rng, n, corr_rows, sd=1.0):
    """A stationary AR(1) series with correlation length ``corr_rows`` rows."""
    phi = float(np.exp(-1.0 / max(corr_rows, 1e-9)))
    e = rng.normal(0.0, sd * np.sqrt(1.0 - phi ** 2), n)
    x = np.empty(n)
    x[0] = rng.normal(0.0, sd)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


def synthetic_depth_log(seed, hidden=3.0, top_m=1000.0, length_m=600.0, step_m=0.1524,
                        n_negative_wob=50, n_rop_sentinel=30):
    """A depth-indexed field log with a known hidden dependence of ROP on ECD.

    Depth rows every ``step_m`` (as Volve F-14); WOB set-points of 40-140 kN and rpm
    set-points of 100-180 changed every 10-30 m; ROP from the virtual lab's cutting
    law (`labdata.virtuallab.drilloff.depth_of_cut_mm`: 216 mm bit, kappa 78,
    threshold 20 kN, founder 110 kN, UCS 60 MPa) x rpm, times exp(-``hidden`` (ECD -
    1.30)) (chip hold-down by the circulating density; ECD wanders 1.22-1.38 g/cm3 with
    a 40 m correlation length, independent of depth) and a 5 % lognormal noise
    correlated over 3 m. Other curves carry no effect: flow (L/min), standpipe pressure
    (bar, from the flow), stick-slip (rpm), a shock level, gamma ray (with gaps),
    torque (kN m). Defects: ``n_negative_wob`` rows with a negative WOB and
    ``n_rop_sentinel`` ROP values of -999.25.

    Returns
    -------
    pandas.DataFrame
        ``depth_m, rop_m_per_h, wob_kN, rpm, torque_kNm, flow_L_min, spp_bar, ecd_g_cm3,
        stick_slip_rpm, shock_level, gamma_ray``.
    """
    from labdata.virtuallab.drilloff import depth_of_cut_mm
    rng = np.random.default_rng(seed)
    depth = top_m + np.arange(int(length_m / step_m)) * step_m
    n = len(depth)

    def setpoints(lo, hi):
        out, i = np.empty(n), 0
        while i < n:
            k = int(rng.uniform(10.0, 30.0) / step_m)
            out[i:i + k] = rng.uniform(lo, hi)
            i += k
        return out
    wob = setpoints(40.0, 140.0) * np.exp(rng.normal(0.0, 0.03, n))
    rpm = setpoints(100.0, 180.0) + rng.normal(0.0, 2.0, n)
    ecd = 1.30 + _ar1(rng, n, 40.0 / step_m, 0.04)
    doc = depth_of_cut_mm(wob, 60.0, 108.0, 78.0, 20.0, 110.0)
    rop = 0.06 * doc * rpm * np.exp(-hidden * (ecd - 1.30)) * \
        np.exp(_ar1(rng, n, 3.0 / step_m, 0.05))
    flow = setpoints(2500.0, 4000.0) + rng.normal(0.0, 20.0, n)
    log = pd.DataFrame({
        "depth_m": depth, "rop_m_per_h": rop, "wob_kN": wob, "rpm": rpm,
        "torque_kNm": 0.3 * wob * 0.216 / 3 + 0.02 * doc * 60.0,
        "flow_L_min": flow, "spp_bar": 160.0 * (flow / 3500.0) ** 1.8 + rng.normal(0, 2, n),
        "ecd_g_cm3": ecd, "stick_slip_rpm": np.abs(_ar1(rng, n, 20.0 / step_m, 30.0)),
        "shock_level": rng.integers(0, 3, n).astype(float),
        "gamma_ray": 60.0 + 40.0 * np.abs(_ar1(rng, n, 15.0 / step_m, 1.0))})
    gaps = rng.random(n) < 0.2
    log.loc[gaps, "gamma_ray"] = np.nan
    log.loc[rng.choice(n, n_negative_wob, replace=False), "wob_kN"] = -rng.uniform(1, 20,
                                                                                  n_negative_wob)
    log.loc[rng.choice(n, n_rop_sentinel, replace=False), "rop_m_per_h"] = -999.25
    return log
