"""Residual structure tests, folds, errors, bootstrap and p-value adjustment."""
import numpy as np
import pandas as pd
import pytest
from statsmodels.stats.multitest import multipletests

from labdata.errors import InputError
from reports.validation.crossval import bootstrap_errors, error_metrics, make_folds
from reports.validation.loop import adjust_pvalues
from reports.validation.residuals import residual_structure


def _table(n, rng):
    return pd.DataFrame({"v": rng.uniform(0, 1, n), "w": rng.uniform(0, 1, n),
                         "g": np.repeat(["a", "b", "c"], n // 3)})


def test_structure_finds_planted_trend_curvature_and_groups(rng):
    t = _table(300, rng)  # each marginal test sees the other planted terms as scatter
    r = 0.5 * t["v"] + 2.0 * (t["w"] - 0.5) ** 2 + np.where(t["g"] == "b", 0.4, 0.0) + \
        rng.normal(0, 0.05, 300)
    s = residual_structure(r, t).set_index(["test", "variable"])
    assert s.loc[("trend", "v"), "p_value"] < 1e-6
    assert s.loc[("curvature", "w"), "p_value"] < 1e-6
    assert s.loc[("anova", "g"), "p_value"] < 1e-6


def test_structure_quiet_on_white_noise_and_durbin_watson_by_hand(rng):
    t = _table(60, rng)
    r = rng.normal(0, 1, 60)
    s = residual_structure(r, t, fitted=rng.normal(0, 1, 60)).set_index(["test", "variable"])
    p = s["p_value"].dropna()
    assert p.min() > 0.01 / len(p)  # Bonferroni: no structure in pure noise
    dw = np.sum(np.diff(r) ** 2) / np.sum(r ** 2)
    assert s.loc[("durbin_watson", "run_order"), "statistic"] == pytest.approx(dw, rel=1e-12)


def test_structure_flags_heteroscedasticity_and_autocorrelation(rng):
    t = _table(300, rng)
    fitted = np.linspace(1, 10, 300)
    r = rng.normal(0, 1, 300) * fitted
    s = residual_structure(r, t, fitted=fitted).set_index(["test", "variable"])
    assert s.loc[("breusch_pagan", "fitted"), "p_value"] < 1e-3
    ar = np.cumsum(rng.normal(0, 1, 300))  # a random walk along the run order
    s2 = residual_structure(ar, t).set_index(["test", "variable"])
    assert s2.loc[("ljung_box", "run_order"), "p_value"] < 1e-6
    assert s2.loc[("durbin_watson", "run_order"), "statistic"] < 0.5


def test_structure_errors(rng):
    t = _table(9, rng)
    with pytest.raises(InputError, match="8 residuals for 9 table rows"):
        residual_structure(np.zeros(8), t)
    with pytest.raises(InputError, match="need at least 5"):
        residual_structure(np.zeros(3), t.iloc[:3])


def test_folds_hold_out_whole_groups():
    groups = np.repeat([f"r{i}" for i in range(40)], 3)
    folds = make_folds(groups)
    assert len(folds) == 10  # more than 30 groups: grouped 10-fold
    assert sorted(np.concatenate(folds)) == list(range(120))
    for f in folds:
        held = set(groups[f])
        rest = set(groups[np.setdiff1d(np.arange(120), f)])
        assert not held & rest
    assert len(make_folds(["a", "b", "c", "a"])) == 3  # leave-one-group-out
    with pytest.raises(InputError, match="at least 3 groups"):
        make_folds(["a", "a", "b"])


def test_error_metrics_by_hand_and_bootstrap_interval(rng):
    y = np.array([1.0, 2.0, 3.0, 4.0])
    p = np.array([1.5, 2.0, 2.0, 4.0])
    m = error_metrics(y, p)
    assert m["rmse"] == pytest.approx(np.sqrt((0.25 + 1.0) / 4))
    assert m["mae"] == pytest.approx(1.5 / 4)
    assert m["max"] == 1.0
    yy = rng.normal(0, 1, 200)
    e = bootstrap_errors(yy, np.zeros(200), np.arange(200), n_boot=2000, seed=1)
    assert e.rmse_ci[0] < e.rmse < e.rmse_ci[1]
    # the RMSE of N(0,1) residuals: its 95 % interval half-width is about 1.96/sqrt(2n)
    assert e.rmse_ci[1] - e.rmse_ci[0] == pytest.approx(2 * 1.96 / np.sqrt(400), rel=0.25)


@pytest.mark.parametrize("method", ["holm", "fdr_bh"])
def test_adjusted_pvalues_match_statsmodels(method, rng):
    p = np.concatenate([rng.uniform(0, 1, 12), [1e-5, 0.003, 0.02]])
    np.testing.assert_allclose(adjust_pvalues(p, method), multipletests(p, method=method)[1],
                               rtol=1e-12)
    with pytest.raises(InputError, match="correction"):
        adjust_pvalues(p, "bonferroni-ish")
