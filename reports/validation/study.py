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
falls, and how often an effect-free campaign yields a false detection.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from labdata.virtuallab.drilloff import generate_drilloff_campaign, plan_lab_runs

from .loop import loop_drilloff, nested_holdout_error
from .tables import campaign_step_table

__all__ = ["virtual_step_table", "calibration_table", "detection_study", "summarise_study",
           "STUDY_EFFECTS",
           "CALIBRATION_SEEDS"]

STUDY_EFFECTS = ("rpm_sag", "bit_wear", "bhp_holddown", "spring_closure", "bit_bounce",
                 "poor_cleaning")
CALIBRATION_SEEDS = (910_001, 910_002, 910_003)


def virtual_step_table(seed, effects=(), ucs_scatter=0.02, windows="wob"):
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
    """
    rng = np.random.default_rng(seed)
    runs = plan_lab_runs("thesis")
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


def detection_study(seeds, conditions, calibration, nested_folds=0, **loop_kwargs) -> pd.DataFrame:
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

    Returns
    -------
    pandas.DataFrame
        One row per campaign: ``effects, seed, found, named, correct,
        correct_or_alternative, ambiguous, hit, false_positive, rmse_before,
        rmse_after, rmse_ratio, elapsed_s`` and, with ``nested_folds``,
        ``nested_rmse_before, nested_rmse_after, nested_ratio,
        nested_fold_correct`` (share of outer folds whose selection is the
        injected set).
    """
    import time
    rows = []
    for cond in conditions:
        for s in seeds:
            tab = virtual_step_table(s, cond)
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
        ambiguous_rate`` and, for nested rows, ``nested_halved_rate,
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
        if "nested_ratio" in g:
            out[-1].update(nested_halved_rate=float((g["nested_ratio"] <= 0.5).mean()),
                           median_nested_ratio=float(g["nested_ratio"].median()),
                           nested_fold_correct=float(g["nested_fold_correct"].mean()),
                           mean_nested_elapsed_s=float(g["nested_elapsed_s"].mean()))
    return pd.DataFrame(out)
