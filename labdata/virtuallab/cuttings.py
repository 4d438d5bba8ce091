"""Virtual-lab sieve results: the cuttings of each drill-off run, sieved (ASTM D6913).

Model (the ground truth)
------------------------
The mass distribution of a run's cuttings is Rosin-Rammler,

    F(x) = 1 - exp(-(x / x0)^n)          (mass fraction finer than x)

with a characteristic size that grows with the depth of cut per revolution,
x0 = 700 d^0.75 um (d [mm/rev] from `labdata.virtuallab.drilloff`; so a
stronger compliance, which cuts deeper at high WOB, gives bigger cuttings
there) and a uniformity n = 0.95 + 0.15 x (x the WOB position in the plan's
range). The dry mass is the rock removed, rho pi D^2/4 L (rho = 2.3 g/cm^3,
L = 15 mm), times a recovery of 0.92-0.99.

The sample is sieved on the stack of DOMAIN.md (2000, 850, 630, 590, 420,
300, 160, 75, 37 um and the pan): the mass on each sieve is a multinomial
draw of 4000 equal parcels (the sampling error of a real split), a spillage
loss of 0.3-1.5 % is taken proportionally from every fraction (unbiased) and
every mass is read on a 0.01 g balance.

Effects
-------
``poor_cleaning``: a fraction 0.35 of the mass coarser than 590 um is
reground to a log-normal fine mode (median 60 um, sigma 0.6): a bimodal
distribution that the Rosin-Rammler law fits worse.
``dust_loss``: 8 % of the mass finer than 75 um is lost (a biased loss).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from ..errors import InputError
from ..nomenclature import ASTM_D6913_SIEVES_UM
from ..records import SieveResult
from ..units import G0
from . import drilloff as _drilloff

__all__ = ["EFFECTS", "EFFECT_STRENGTHS", "rosin_rammler_x0_um", "generate_sieve_campaign",
           "simulate_sieve_result", "bin_fractions"]

EFFECTS = {
    "poor_cleaning": "cuttings reground under the bit: 35 % of the mass coarser than 590 um "
                     "becomes a fine log-normal mode (median 60 um)",
    "dust_loss": "8 % of the fines (< 75 um) lost while sieving (a biased mass loss)",
}
EFFECT_STRENGTHS = {"poor_cleaning": {"reground_fraction": 0.35, "fine_median_um": 60.0,
                                      "fine_sigma": 0.6, "coarse_above_um": 590.0},
                    "dust_loss": {"fines_lost": 0.08, "below_um": 75.0}}
N_PARCELS = 4000
ROCK_DENSITY_G_CM3 = 2.3


def rosin_rammler_x0_um(doc_mm):
    """Characteristic cuttings size from the depth of cut, x0 = 700 d^0.75.

    Parameters
    ----------
    doc_mm : float
        Depth of cut per revolution. [mm]

    Returns
    -------
    float
        Rosin-Rammler size x0 (63.2 % passing). [um]
    """
    return 700.0 * float(doc_mm) ** 0.75


def bin_fractions(cdf, sieves_um=ASTM_D6913_SIEVES_UM):
    """Mass fraction retained on each sieve (coarsest first) and in the pan.

    Parameters
    ----------
    cdf : callable
        Mass fraction finer than x, x in um.
    sieves_um : sequence of float
        Apertures, coarsest first. [um]

    Returns
    -------
    numpy.ndarray
        Fractions, length ``len(sieves_um) + 1`` (the pan last), summing to 1.
    """
    a = np.asarray(sieves_um, dtype=float)
    f = np.array([cdf(v) for v in a])
    upper = np.concatenate([[1.0], f])
    lower = np.concatenate([f, [0.0]])
    return np.clip(upper - lower, 0.0, None)


def simulate_sieve_result(run, rng, effects=frozenset()):
    """Sieve the cuttings of one run.

    Parameters
    ----------
    run : dict
        A run of `labdata.virtuallab.drilloff.plan_lab_runs` (``doc_mm``,
        ``wob_kN``, ``compliance``, ``bit_diameter_mm``, ``drill_mm``).
    rng : numpy.random.Generator
        Random stream.
    effects : frozenset of str
        Names from `EFFECTS`.

    Returns
    -------
    (SieveResult, dict)
        The record (``aperture_um, retained_g``; the pan is aperture 0) and the
        truth: ``x0_um, n`` (Rosin-Rammler), ``d50_um``, ``dry_mass_g``,
        ``loss_fraction``, the true fractions.
    """
    doc = run.get("doc_mm")
    if doc is None:
        doc = _drilloff._steady_truth(run, run["wob_kN"], frozenset())["doc_mm"]
    x = float(_drilloff._x(run, run["wob_kN"]))
    x0 = rosin_rammler_x0_um(doc)
    n = 0.95 + 0.15 * x
    rr = lambda v: 1.0 - np.exp(-(v / x0) ** n)  # noqa: E731
    p = bin_fractions(rr)
    truth_extra = {}
    if "poor_cleaning" in effects:
        s = EFFECT_STRENGTHS["poor_cleaning"]
        fine = stats.lognorm(s=s["fine_sigma"], scale=s["fine_median_um"]).cdf
        a = np.asarray(ASTM_D6913_SIEVES_UM, dtype=float)
        # bin i holds the mass retained on sieve a[i] (coarser than a[i]); the pan is last
        coarse = np.concatenate([a >= s["coarse_above_um"], [False]])
        moved = p[coarse].sum() * s["reground_fraction"]
        p = np.where(coarse, p * (1 - s["reground_fraction"]), p) + moved * bin_fractions(fine)
        truth_extra["reground_mass_fraction"] = float(moved)
    length_mm = float(run.get("drill_mm", 15.0))
    vol_cm3 = np.pi * (run["bit_diameter_mm"] / 10.0) ** 2 / 4.0 * length_mm / 10.0
    dry = ROCK_DENSITY_G_CM3 * vol_cm3 * rng.uniform(0.92, 0.99)
    counts = rng.multinomial(N_PARCELS, p / p.sum())
    mass = counts / N_PARCELS * dry
    loss = rng.uniform(0.003, 0.015)
    mass = mass * (1.0 - loss)
    if "dust_loss" in effects:
        s = EFFECT_STRENGTHS["dust_loss"]
        a = np.asarray(ASTM_D6913_SIEVES_UM + (0,), dtype=float)
        mass = np.where(a < s["below_um"], mass * (1 - s["fines_lost"]), mass)
    mass = np.round(mass, 2)
    dry = round(float(dry), 2)
    df = pd.DataFrame({"aperture_um": np.array(ASTM_D6913_SIEVES_UM + (0,), dtype=float),
                       "retained_g": mass})
    meta = {"sample": run["run"], "run": run["run"], "wob_kn": float(run["wob_kN"]),
            "compliance": run["compliance"], "dry_mass_g": dry}
    rec = SieveResult(data=df, meta=meta, source=f"<virtuallab {run['run']}>",
                      provenance={"format": "virtuallab"})
    truth = {"run": run["run"], "sample": run["run"], "compliance": run["compliance"],
             "wob_kN": float(run["wob_kN"]), "wob_kg": float(run["wob_kN"]) * 1e3 / G0,
             "doc_mm": float(doc), "model": "rosin-rammler", "x0_um": float(x0), "n": float(n),
             "d50_um": float(x0 * np.log(2.0) ** (1.0 / n)), "dry_mass_g": dry,
             "loss_fraction": float(loss), "n_parcels": N_PARCELS,
             "true_fractions": [float(v) for v in p / p.sum()], "effects": sorted(effects)}
    truth.update(truth_extra)
    return rec, truth


def generate_sieve_campaign(runs, rng, effects=frozenset()):
    """Sieve results of every run of a plan.

    Parameters
    ----------
    runs : list of dict
        From `labdata.virtuallab.drilloff.plan_lab_runs`.
    rng : numpy.random.Generator
        Random stream.
    effects : frozenset of str
        Names from `EFFECTS`.

    Returns
    -------
    list of (SieveResult, dict)
    """
    unknown = sorted(set(effects) - set(EFFECTS))
    if unknown:
        raise InputError(f"unknown sieve effect(s) {unknown}; valid: {sorted(EFFECTS)}")
    return [simulate_sieve_result(r, rng, frozenset(effects)) for r in runs
            if r.get("setting", "lab") == "lab"]
