"""Response surfaces: the thesis coefficients, a fit to virtual-lab data generated from them,
PRESS against brute-force leave-one-out refits, and user formulas."""
import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf

from damper.analysis import analyze_record, results_table
from damper.surfaces import THESIS_C_SURFACE, THESIS_K_SURFACE, fit_surface, poly8_formula
from labdata.errors import InputError
from labdata.virtuallab.actuator import generate_actuator_campaign


def test_thesis_k_at_1mm_7hz_by_hand():
    # a x^2y^2 + b x^2y + c xy^2 + d x^2 + e x + f y^2 + g y + h at x = 1, y = 7
    terms = [0.432447315029147 * 49, -9.22104802687009 * 7, -0.187426797489446 * 49,
             45.7521217849876, 10.5745028936596, -1.59593156133203 * 49,
             43.8756755654609 * 7, -224.766174602997]
    by_hand = 21.18991843642820 - 64.54733618809063 - 9.18391307698285 + 45.7521217849876 \
        + 10.5745028936596 - 78.20064650526947 + 307.1297289582263 - 224.766174602997
    assert sum(terms) == pytest.approx(by_hand, abs=1e-9)
    assert THESIS_K_SURFACE.evaluate(1.0, 7.0) == pytest.approx(by_hand, abs=1e-9)
    assert by_hand == pytest.approx(7.9, abs=0.05)  # "about 7.9 kN/mm"


def test_thesis_c_by_hand_and_domain_grid():
    c = THESIS_C_SURFACE.coefficients
    x, y = 2.0, 19.0
    by_hand = (c["a"] * 4 * 361 + c["b"] * 4 * 19 + c["c"] * 2 * 361 + c["d"] * 4 + c["e"] * 2
               + c["f"] * 361 + c["g"] * 19 + c["h"])
    assert THESIS_C_SURFACE.evaluate(x, y) == pytest.approx(by_hand)
    assert by_hand == pytest.approx(27.72, abs=0.01)
    grid = THESIS_K_SURFACE.grid()
    assert grid.shape == (5, 4)
    # the published K surface is negative at 4.5 Hz and 0.5 mm (documented weakness)
    assert grid.loc[4.5].iloc[0] == pytest.approx(-53.0, abs=0.1)


@pytest.fixture(scope="module")
def thesis_surface_table():
    """Spring tests (3 and 6 rings, 40 points) whose K and C follow the thesis surfaces."""
    out = generate_actuator_campaign(np.random.default_rng(11), effects={"thesis_surface"})
    keep = [(r, t) for r, t in out if r.meta["element"] == "spring" and r.meta["rings"] in (3, 6)]
    tab = results_table([analyze_record(r, diagnostics=False) for r, _ in keep])
    tab["true_K"] = [t["stiffness_kN_mm"] for _, t in keep]
    return tab


@pytest.mark.parametrize("target,ref", [("K", THESIS_K_SURFACE), ("C", THESIS_C_SURFACE)])
def test_fit_recovers_thesis_surface_within_intervals(thesis_surface_table, target, ref):
    fit = fit_surface(thesis_surface_table, target=target)
    assert fit.poly8 and len(fit.data) == 40
    cmp = fit.compare(ref)
    # joint F test of all eight coefficients = thesis values, and each within 3.5 SE (the
    # 99.95 % two-sided t point for 32 df); the eight estimates are strongly correlated
    assert fit.wald_test(ref).pvalue > 1e-3
    assert (cmp["z"].abs() < 3.5).all(), cmp
    assert fit.r_squared > 0.99
    table = fit.coefficients
    assert list(table["letter"]) == list("habcdefg")
    assert (table["ci_low"] < table["estimate"]).all()
    assert (table["estimate"] < table["ci_high"]).all()


def test_recovered_k_per_record(thesis_surface_table):
    tab = thesis_surface_table
    np.testing.assert_allclose(tab["stiffness_kN_mm"], tab["true_K"], rtol=0.01)


def test_press_equals_brute_force_leave_one_out(thesis_surface_table):
    fit = fit_surface(thesis_surface_table, target="C")
    data = fit.data
    errs = []
    for i in range(len(data)):
        train = data.drop(index=i)
        res = smf.ols(poly8_formula("damping_Ns_mm"), data=train).fit()
        errs.append(data.loc[i, "damping_Ns_mm"] - float(res.predict(data.loc[[i]]).iloc[0]))
    assert fit.press == pytest.approx(np.sum(np.square(errs)), rel=1e-8)
    assert fit.loo_rmse == pytest.approx(np.sqrt(np.mean(np.square(errs))), rel=1e-8)
    assert fit.loo_rmse > fit.rmse
    assert "leave-one-out RMSE" in fit.summary()


def test_user_formula_over_metadata():
    rng = np.random.default_rng(0)
    n = 30
    df = pd.DataFrame({"amplitude_mm": rng.uniform(0.5, 2, n),
                       "frequency_hz": rng.uniform(4, 19, n),
                       "temperature_c": rng.uniform(15, 45, n)})
    df["stiffness_kN_mm"] = 8 - 0.05 * df["temperature_c"] + 0.3 * df["amplitude_mm"] + \
        rng.normal(0, 0.01, n)
    fit = fit_surface(df, target="K", formula="x + temperature_c")
    est = fit.coefficients.set_index("term")["estimate"]
    assert est["temperature_c"] == pytest.approx(-0.05, abs=0.002)
    assert est["x"] == pytest.approx(0.3, abs=0.02)
    pred = fit.predict(pd.DataFrame({"amplitude_mm": [1.0], "temperature_c": [20.0]}))
    assert pred["predicted"].iloc[0] == pytest.approx(8 - 1 + 0.3, abs=0.02)
    assert pred["pi_low"].iloc[0] < pred["ci_low"].iloc[0]
    with pytest.raises(InputError, match="only an 8-term polynomial fit"):
        fit.compare(THESIS_K_SURFACE)


def test_surface_errors():
    df = pd.DataFrame({"amplitude_mm": [1.0, 2.0], "frequency_hz": [7.0, 14.0],
                       "stiffness_kN_mm": [1.0, 2.0]})
    with pytest.raises(InputError, match="target column 'damping_Ns_mm' not in the table"):
        fit_surface(df, target="C")
    with pytest.raises(InputError, match=r"2 usable rows for 8 terms"):
        fit_surface(df, target="K")
    with pytest.raises(InputError, match=r"formula 'stiffness_kN_mm ~ nosuch \+ x' cannot be "
                                         r"evaluated on the table: .*'nosuch' is not defined$"):
        fit_surface(df, target="K", formula="nosuch + x")


def test_weighted_fit_with_unit_weights_equals_ols(thesis_surface_table):
    tab = thesis_surface_table.assign(w=1.0)
    a = fit_surface(tab, target="K")
    b = fit_surface(tab, target="K", weights="w")
    np.testing.assert_allclose(b.results.params.values, a.results.params.values, rtol=1e-10)
