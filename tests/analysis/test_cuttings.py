"""Sieve analysis: a hand-computed worked example, fits recovering virtual-lab laws, bad input."""
import math

import numpy as np
import pandas as pd
import pytest

from labdata.analysis.cuttings import (characteristic_sizes, compare_psd, fit_all, fit_psd,
                                       gradation_coefficients, percent_passing,
                                       rosin_rammler_cdf, sieve_table)
from labdata.errors import InputError
from labdata.records import SieveResult
from labdata.virtuallab import cuttings as vc
from labdata.virtuallab import drilloff as vd

APERTURES = [2000, 850, 630, 590, 420, 300, 160, 75, 37, 0]
# A worked example: 100 g retained in total, 101 g before sieving.
RETAINED = [0, 4, 4, 4, 8, 10, 20, 20, 15, 15]


def _example(retained=RETAINED, dry=101.0, apertures=APERTURES):
    return SieveResult(pd.DataFrame({"aperture_um": apertures, "retained_g": retained}),
                       {"sample": "worked", "dry_mass_g": dry}, "worked.csv")


def test_worked_example_percent_passing():
    psd = percent_passing(_example())
    # finer than each aperture, by hand: 100, 96, 92, 88, 80, 70, 50, 30, 15, 0 (of 100 g)
    expected = [100, 96, 92, 88, 80, 70, 50, 30, 15, 0]
    assert psd.table["passing_pct"].tolist() == pytest.approx(expected)
    assert psd.table["size_um"].iloc[-1] == 10.0  # the pan is assigned 10 um
    assert psd.total_g == 100.0
    assert psd.mass_loss_pct == pytest.approx(100 * (101 - 100) / 101)
    dry = percent_passing(_example(), basis="dry")
    assert dry.table["passing_pct"].iloc[1] == pytest.approx(96 / 101 * 100)


def test_worked_example_d_values_cu_cc():
    d = characteristic_sizes(percent_passing(_example()))
    # D10 between the pan (10 um, 0 %) and 37 um (15 %): log-linear, fraction 10/15
    d10 = 10 ** (math.log10(10) + (10 / 15) * (math.log10(37) - math.log10(10)))
    assert d10 == pytest.approx(23.92, abs=0.01)
    assert d["d10_um"] == pytest.approx(d10, rel=1e-12)
    assert d["d30_um"] == pytest.approx(75.0)         # a sieve point exactly
    assert d["d50_um"] == pytest.approx(160.0)
    d60 = math.sqrt(160 * 300)                         # half-way between 50 % and 70 %
    assert d["d60_um"] == pytest.approx(d60, rel=1e-12)
    assert d["d90_um"] == pytest.approx(math.sqrt(590 * 630), rel=1e-12)  # between 88 and 92 %
    cu, cc = gradation_coefficients(d["d10_um"], d["d30_um"], d["d60_um"])
    assert cu == pytest.approx(d60 / d10)
    assert cc == pytest.approx(75.0 ** 2 / (d10 * d60))
    # 219.089 / 23.922 and 5625 / (23.922 * 219.089)
    assert cu == pytest.approx(9.1584, abs=1e-3) and cc == pytest.approx(1.0733, abs=1e-4)


def test_d_beyond_the_stack_is_nan():
    psd = percent_passing(_example([20, 4, 4, 4, 8, 10, 20, 10, 5, 15], dry=100.0))
    d = characteristic_sizes(psd)
    assert math.isnan(d["d90_um"])  # 80 % passes 2000 um: D90 is not measured


def test_fit_recovers_virtual_lab_parameters():
    runs = vd.plan_lab_runs("thesis")
    hits, n = 0, 0
    for seed in (1, 2):
        for rec, truth in vc.generate_sieve_campaign(runs, np.random.default_rng(seed)):
            fit = fit_psd(percent_passing(rec), "rosin-rammler")
            for name, true in (("x0_um", truth["x0_um"]), ("n", truth["n"])):
                lo, hi = fit.ci[name]
                hits += lo <= true <= hi
                n += 1
                assert fit.params[name] == pytest.approx(true, rel=0.1)
            assert fit.r2 > 0.999
    assert n == 60 and hits >= 54  # 95 % intervals; P(< 54 of 60 | 95 %) < 4 %


def test_best_model_named_and_poor_cleaning_fits_worse():
    runs = vd.plan_lab_runs("small")
    base = vc.generate_sieve_campaign(runs, np.random.default_rng(3))
    poor = vc.generate_sieve_campaign(runs, np.random.default_rng(3), {"poor_cleaning"})
    for (rb, _), (rp, tp) in zip(base, poor):
        fits_b, best_b = fit_all(percent_passing(rb))
        fits_p, _ = fit_all(percent_passing(rp))
        assert best_b == "rosin-rammler"  # the generating law wins on AIC
        assert min(f.aic for f in fits_b.values()) == fits_b[best_b].aic
        if tp["reground_mass_fraction"] > 0.05:  # enough coarse mass to regrind
            assert fits_p["rosin-rammler"].rmse_pct > 2 * fits_b["rosin-rammler"].rmse_pct
    assert poor[-1][1]["reground_mass_fraction"] > 0.05


def test_fit_of_an_exact_rosin_rammler_sample():
    """Masses from the exact law: the fit returns x0 and n (a noise-free reference)."""
    edges = np.array([2000, 850, 630, 590, 420, 300, 160, 75, 37], float)
    f = rosin_rammler_cdf(edges, 250.0, 1.1)
    frac = np.concatenate([[1.0], f]) - np.concatenate([f, [0.0]])
    rec = _example(list(40.0 * frac), dry=40.0)
    fit = fit_psd(percent_passing(rec), "rosin-rammler")
    assert fit.params["x0_um"] == pytest.approx(250.0, rel=1e-4)
    assert fit.params["n"] == pytest.approx(1.1, rel=1e-4)
    assert fit.rmse_pct < 1e-3


def test_compare_psd():
    runs = vd.plan_lab_runs("thesis")
    a = vc.generate_sieve_campaign(runs, np.random.default_rng(1))
    b = vc.generate_sieve_campaign(runs, np.random.default_rng(2))
    lo_wob, hi_wob = percent_passing(a[0][0]), percent_passing(a[4][0])
    res = compare_psd(lo_wob, hi_wob)
    assert res["different"] and res["d50_b_um"] > res["d50_a_um"]
    # the same run sieved twice (two virtual splits): mostly not different at 5 %
    same = [compare_psd(percent_passing(x[0]), percent_passing(y[0]))["p_value"]
            for x, y in zip(a, b)]
    assert np.mean(np.array(same) > 0.05) >= 0.8
    with pytest.raises(InputError, match="different stacks"):
        compare_psd(lo_wob, percent_passing(_example(RETAINED[:-2] + [15], apertures=[
            2000, 850, 630, 590, 420, 300, 160, 37, 0])))


def test_sieve_table_columns():
    out = vc.generate_sieve_campaign(vd.plan_lab_runs("small"), np.random.default_rng(0))
    t = sieve_table([percent_passing(r) for r, _ in out])
    assert len(t) == 3
    for col in ("d10_um", "d50_um", "cu", "cc", "best_model", "rr_x0_um", "rr_x0_ci_low_um",
                "rr_n_ci_high", "ggs_k_um", "ln_sigma", "rr_rmse_pct", "ln_aic",
                "mass_loss_pct"):
        assert col in t.columns
    assert t["d50_um"].is_monotonic_increasing  # rigid low WOB < medium < strong high WOB


def test_masses_exceeding_dry_mass():
    with pytest.raises(InputError, match=r"worked.csv: sieve masses sum to 100 g, more than the "
                                         r"dry mass 95 g \(by 5 g"):
        percent_passing(_example(dry=95.0))


def test_missing_pan():
    rec = _example(RETAINED[:-1], apertures=APERTURES[:-1])
    with pytest.raises(InputError, match=r"worked.csv: no pan \(a row with aperture_um = 0"):
        percent_passing(rec)


def test_other_bad_sieve_input():
    with pytest.raises(InputError, match=r"row 3 \(aperture 630 um\): negative retained mass"):
        percent_passing(_example([0, 4, -4, 4, 8, 10, 20, 20, 15, 15]))
    with pytest.raises(InputError, match="aperture 630 um appears 2 times"):
        percent_passing(_example(apertures=[2000, 850, 630, 630, 420, 300, 160, 75, 37, 0]))
    with pytest.raises(InputError, match=r"row 2 \(aperture 850 um\): missing value"):
        percent_passing(_example([0, np.nan, 4, 4, 8, 10, 20, 20, 15, 15]))
    with pytest.raises(InputError, match="model: expected one of"):
        fit_psd(percent_passing(_example()), "weibull")


def test_mass_loss_warning():
    psd = percent_passing(_example(dry=110.0))
    assert psd.warnings and "mass loss 9.09 %" in psd.warnings[0]


def test_d50_grows_with_wob_per_setting():
    from labdata.analysis.cuttings import d50_trend
    out = vc.generate_sieve_campaign(vd.plan_lab_runs("thesis"), np.random.default_rng(5))
    trend = d50_trend(sieve_table([percent_passing(r) for r, _ in out])).set_index("compliance")
    assert (trend["slope_ci_low_um_per_kN"] > 0).all() and (trend["p_value"] < 0.01).all()
    assert trend.loc["strong", "slope_um_per_kN"] > trend.loc["rigid", "slope_um_per_kN"]


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 50.0, allow_nan=False), min_size=10, max_size=10).filter(
    lambda m: sum(m) > 0.1))
def test_gradation_invariants(masses):
    """Any masses: passing falls with aperture, D-values are ordered, Cu >= 1."""
    psd = percent_passing(_example(masses, dry=sum(masses) + 0.5))
    p = psd.table["passing_pct"].to_numpy()
    assert np.all(np.diff(p) <= 1e-9) and p[-1] == 0.0 and p[0] <= 100.0 + 1e-9
    d = characteristic_sizes(psd)
    vals = [d[k] for k in ("d10_um", "d30_um", "d50_um", "d60_um", "d90_um")]
    finite = [v for v in vals if np.isfinite(v)]
    assert finite == sorted(finite)
    assert all(10.0 <= v <= 2000.0 for v in finite)
    if np.isfinite(d["d10_um"]) and np.isfinite(d["d60_um"]):
        assert d["d60_um"] / d["d10_um"] >= 1.0


# --- percent-passing records, linear interpolation, the lab's own values ---------------

def _passing(p=(100, 96, 92, 88, 80, 70, 50, 30, 15), dry=None, lab=None):
    meta = {"sample": "lab-sheet", **({} if dry is None else {"dry_mass_g": dry}), **(lab or {})}
    df = pd.DataFrame({"aperture_um": APERTURES, "passing_pct": list(p) + [0.0]})
    return SieveResult(df, meta, "sheet.xlsx", {"layout_values": "passing"})


def test_linear_interpolation_by_hand():
    psd = percent_passing(_passing())
    assert psd.basis == "passing" and not psd.pan_in_curve
    lin = characteristic_sizes(psd, interpolation="linear")
    # D60 half-way between 160 um (50 %) and 300 um (70 %); D10 below the finest sieve
    # (15 % at 37 um) is not measured: a lab sheet assigns the pan no size
    assert lin["d60_um"] == pytest.approx(230.0, rel=1e-14)
    assert lin["d30_um"] == pytest.approx(75.0, rel=1e-14)
    assert math.isnan(lin["d10_um"])
    assert characteristic_sizes(psd)["d60_um"] == pytest.approx(math.sqrt(160 * 300))
    with pytest.raises(InputError, match="interpolation: expected one of"):
        characteristic_sizes(psd, interpolation="spline")


def test_passing_psd_table_and_masses():
    psd = percent_passing(_passing(dry=200.0))
    t = psd.table
    assert t["retained_pct"].tolist() == pytest.approx([0, 4, 4, 4, 8, 10, 20, 20, 15, 15])
    assert t["retained_g"].tolist() == pytest.approx([0, 8, 8, 8, 16, 20, 40, 40, 30, 30])
    assert math.isnan(t["size_um"].iloc[-1]) and math.isnan(psd.mass_loss_pct)
    nodry = percent_passing(_passing())
    assert nodry.table["retained_g"].isna().all()
    # fits use the percentages as pseudo-counts: same law as the masses give
    a, b = fit_psd(psd), fit_psd(nodry)
    assert a.params["x0_um"] == pytest.approx(b.params["x0_um"], rel=1e-6)
    assert a.ci["x0_um"][0] == pytest.approx(b.ci["x0_um"][0], rel=1e-4)
    with pytest.raises(InputError, match="percent passing outside 0-100"):
        percent_passing(_passing(p=(101, 96, 92, 88, 80, 70, 50, 30, 15)))


def test_lab_comparison_agrees_and_disagrees():
    from labdata.analysis.cuttings import lab_comparison, printed, sieve_summary_lines
    assert printed(0.5625, 3) == "0.563" and printed(2.0, 3) == "2.000"
    rec = _passing(lab={"lab_d60_mm": 0.230, "lab_d30_mm": 0.076})
    rec.provenance["lab_values"] = {"lab_d60_mm": {"cell": "C21", "decimals": 3},
                                    "lab_d30_mm": {"cell": "C20", "decimals": 3}}
    psds = [percent_passing(rec)]
    table = sieve_table(psds)
    assert table["interpolation"].iloc[0] == "linear"
    lab = lab_comparison(table, psds)
    got = dict(zip(lab["quantity"], lab["agree"]))
    assert got == {"d60_mm": True, "d30_mm": False}  # 0.075 computed vs 0.076 typed
    lines = sieve_summary_lines(table, lab)
    assert any("1 of 2 lab values agree (printed to 3 decimals" in ln for ln in lines)
    assert lab_comparison(sieve_table([percent_passing(_example())]),
                          [percent_passing(_example())]).empty
