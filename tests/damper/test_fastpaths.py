"""The fast paths of the per-record analysis give the numbers of the reference paths.

References: statsmodels OLS with cluster-robust covariance (`damper.ols` replaces it on every
record), ``scipy.signal.butter(..., output="sos")`` (cached by `damper.conditioning.lowpass_sos`)
and pandas tables built eagerly (the per-cycle tables are now built on first access).
"""
import numpy as np
import pandas as pd
import pytest
from scipy import signal
from statsmodels.regression.linear_model import RegressionResultsWrapper

from damper.analysis import analyze_record
from damper.conditioning import lowpass_sos, zero_phase_filter
from damper.estimators import estimate_all, joint_least_squares
from damper.ols import cluster_ols, statsmodels_cluster_ols
from labdata.virtuallab.actuator import LinearElement, simulate_actuator_test

RTOL = 1e-10


def _assert_same_fit(fast, ref):
    np.testing.assert_allclose(fast.params, ref.params, rtol=RTOL, atol=0)
    np.testing.assert_allclose(fast.bse, ref.bse, rtol=RTOL, atol=0)
    np.testing.assert_allclose(fast.cov_params_default, ref.cov_params(), rtol=RTOL,
                               atol=RTOL * np.abs(ref.cov_params()).max())
    np.testing.assert_allclose(fast.normalized_cov_params, ref.normalized_cov_params,
                               rtol=RTOL, atol=RTOL * np.abs(ref.normalized_cov_params).max())
    np.testing.assert_allclose(fast.tvalues, ref.tvalues, rtol=RTOL, atol=0)
    np.testing.assert_allclose(fast.pvalues, ref.pvalues, rtol=RTOL, atol=1e-300)
    np.testing.assert_allclose(fast.conf_int(0.05), ref.conf_int(0.05), rtol=RTOL, atol=0)
    np.testing.assert_allclose(fast.conf_int(0.1), ref.conf_int(0.1), rtol=RTOL, atol=0)
    assert fast.rsquared == pytest.approx(ref.rsquared, rel=RTOL)
    assert fast.mse_resid == pytest.approx(ref.mse_resid, rel=RTOL)
    assert fast.ssr == pytest.approx(ref.ssr, rel=RTOL)
    assert fast.df_resid == ref.df_resid
    assert fast.df_resid_inference == ref.df_resid_inference


@pytest.fixture(scope="module")
def record():
    rec, truth = simulate_actuator_test(LinearElement(7.5, 11.7), 14.0, 1.0, 5.0,
                                        rng=np.random.default_rng(11))
    return rec, truth


def test_cluster_ols_equals_statsmodels_on_clustered_data():
    # correlated errors within clusters, unequal cluster sizes, a nearly collinear pair
    rng = np.random.default_rng(5)
    sizes = rng.integers(20, 60, size=17)
    groups = np.repeat(np.arange(len(sizes)), sizes)
    n = len(groups)
    t = np.linspace(0, 1, n)
    x1 = np.sin(40 * t) + 0.1 * rng.standard_normal(n)
    x2 = x1 ** 3 + 0.05 * rng.standard_normal(n)
    design = np.column_stack([np.ones(n), x1, x2, np.cos(40 * t), np.sign(np.cos(40 * t))])
    y = design @ [3.0, 2.0, -0.5, 0.7, 0.05] + rng.standard_normal(len(sizes))[groups] \
        + 0.2 * rng.standard_normal(n)
    _assert_same_fit(cluster_ols(y, design, groups), statsmodels_cluster_ols(y, design, groups))


def test_joint_ls_fast_path_equals_statsmodels(record):
    rec, _ = record
    a = analyze_record(rec)
    est = a.estimates["joint_ls"]
    res = est.results  # the statsmodels object, built on demand
    assert isinstance(res, RegressionResultsWrapper) and res.cov_type == "cluster"
    ci = res.conf_int(alpha=0.05)
    assert est.stiffness_kN_mm == pytest.approx(res.params[1], rel=RTOL)
    assert est.damping_Ns_mm == pytest.approx(res.params[2] * 1e3, rel=RTOL)
    np.testing.assert_allclose(est.stiffness_ci_kN_mm, ci[1], rtol=RTOL)
    np.testing.assert_allclose(est.damping_ci_Ns_mm, ci[2] * 1e3, rtol=RTOL)
    assert est.extras["df"] == res.df_resid_inference == a.conditioned.n_cycles - 1
    assert est.extras["r_squared"] == pytest.approx(res.rsquared, rel=RTOL)
    assert est.extras["residual_rms_kN"] == pytest.approx(np.sqrt(res.mse_resid), rel=RTOL)
    # with extra terms (filtered nonlinear regressors) the coefficients and p-values agree too
    e2 = joint_least_squares(a.conditioned, extra_terms=("x3", "sign_v"))
    r2 = e2.results
    for j, term in enumerate(("x3", "sign_v"), start=3):
        assert e2.extras[f"{term}_coef"] == pytest.approx(r2.params[j], rel=RTOL)
        assert e2.extras[f"{term}_p_value"] == pytest.approx(r2.pvalues[j], rel=1e-8)


def test_restoring_force_fast_path_equals_statsmodels(record):
    rec, _ = record
    a = analyze_record(rec)
    terms = a.restoring_force_terms
    res = terms["results"]
    assert isinstance(res, RegressionResultsWrapper) and res.cov_type == "cluster"
    for j, term in enumerate(("x2", "x3", "sign_v"), start=3):
        assert terms[term]["coef_kN"] == pytest.approx(res.params[j], rel=RTOL)
        assert terms[term]["p_value"] == pytest.approx(res.pvalues[j], rel=1e-8)
    # every way of reading the table gives the statsmodels object, never a placeholder
    assert dict(terms.items())["results"] is res
    assert terms.get("results") is res
    assert any(v is res for v in terms.values())


def test_lowpass_sos_is_the_cached_scipy_design_and_writable():
    sos, band = lowpass_sos(14.0, 2000.0)
    np.testing.assert_array_equal(sos, signal.butter(4, 70.0, fs=2000.0, output="sos"))
    assert band == (0.0, 70.0)
    sos[0, 0] = 0.0  # the caller's copy: the cached design must not change
    np.testing.assert_array_equal(lowpass_sos(14.0, 2000.0)[0],
                                  signal.butter(4, 70.0, fs=2000.0, output="sos"))


def test_lazy_per_cycle_tables_equal_eager_ones(record):
    rec, _ = record
    a = analyze_record(rec, diagnostics=False)
    cond = a.conditioned
    for m, e in estimate_all(cond).items():
        table = e.per_cycle
        assert isinstance(table, pd.DataFrame) and len(table) == cond.n_cycles
        np.testing.assert_array_equal(table["cycle"], np.arange(cond.n_cycles))
        np.testing.assert_array_equal(table["t_start_s"], cond.time_s[cond.cycles[:, 0]])
        for col in table.columns:
            np.testing.assert_array_equal(e.cycle_values(col), table[col].to_numpy())
        assert e.per_cycle is table  # built once
    # the headline per-cycle K is the mean of the table's K
    h = a.estimates["harmonic"]
    assert h.stiffness_kN_mm == pytest.approx(h.per_cycle["stiffness_kN_mm"].mean(), rel=1e-12)
    # a table assigned by the user is kept as given
    h.per_cycle = pd.DataFrame({"stiffness_kN_mm": [1.0, 2.0]})
    np.testing.assert_array_equal(h.cycle_values("stiffness_kN_mm"), [1.0, 2.0])


@pytest.mark.parametrize("f0", [4.5, 7.0, 14.0, 17.0, 19.0, 1.3])
def test_zero_phase_filter_equals_scipy_sosfiltfilt(f0):
    rng = np.random.default_rng(int(f0 * 10))
    sos, _ = lowpass_sos(f0, 2000.0)
    pad = int(0.5 * 2000.0 / f0)
    for shape in ((20000,), (20000, 2), (20000, 3), (3000, 1)):
        data = rng.standard_normal(shape) + 5.0
        ref = signal.sosfiltfilt(sos, data, axis=0, padtype="odd", padlen=pad)
        out = zero_phase_filter(sos, data, 2000.0, f0)
        np.testing.assert_array_equal(out, ref)
        assert out.shape == ref.shape


def test_analysis_with_lazy_parts_pickles_and_keeps_its_numbers(record):
    import pickle
    rec, _ = record
    a = analyze_record(rec)
    b = pickle.loads(pickle.dumps(a))
    assert b.row() == a.row()
    pd.testing.assert_frame_equal(b.per_cycle(), a.per_cycle())
    assert b.estimates["joint_ls"].results.params[1] == pytest.approx(
        a.estimates["joint_ls"].stiffness_kN_mm, rel=RTOL)
    assert isinstance(b.restoring_force_terms["results"], RegressionResultsWrapper)
