"""The loop on damper results tables: K against the thesis 8-term polynomial.

The default tests build the table from a documented model (one row per
actuator test, as `damper.analysis.results_table` gives it): spring stiffness

    K = 40 kN/mm (1 + 0.03 (x - 1) + 0.02 ln(y / 7 Hz)) F_T F_P (1 + e),  e ~ N(0, 0.3 %)

with x the amplitude [mm], y the frequency [Hz], and the effect factors of
`labdata.virtuallab.actuator.EFFECTS`: temperature softening
F_T = 1 - 0.006 (T - 20 C) (T recorded as ``temperature_c``) and preload
stiffening F_P = 1 + 0.015 (P - 1.5 kN). The 8-term polynomial in (x, y)
cannot represent either. The slow test runs the real chain (virtual actuator
records -> damper.analysis -> the loop).
"""
import numpy as np
import pandas as pd
import pytest

from labdata.errors import InputError
from reports.validation.loop import loop_surface


def _table(rng, temperature=False, preload=False, repeats=2):
    rows = []
    for _ in range(repeats):
        for x in (0.5, 1.0, 1.5, 2.0):
            for y in (4.5, 7.0, 14.0, 17.0, 19.0):
                t = float(np.round(rng.uniform(15, 45), 1))
                p = float(rng.choice([1.5, 5.0, 10.0, 19.0]))
                k = 40.0 * (1 + 0.03 * (x - 1) + 0.02 * np.log(y / 7.0))
                if temperature:
                    k *= 1 - 0.006 * (t - 20.0)
                if preload:
                    k *= 1 + 0.015 * (p - 1.5)
                k *= 1 + rng.normal(0, 0.003)
                rows.append({"amplitude_mm": x * (1 + rng.normal(0, 0.01)), "frequency_hz": y,
                             "preload_kn": p, "temperature_c": t, "rings": 1,
                             "stiffness_kN_mm": k, "stiffness_ci_low_kN_mm": 0.99 * k})
    return pd.DataFrame(rows)


def _mean_factor(tab):
    x = tab["amplitude_mm"].to_numpy()
    y = tab["frequency_hz"].to_numpy()
    return float(np.mean(1 + 0.03 * (x - 1) + 0.02 * np.log(y / 7.0)))


def test_loop_finds_temperature_missing_from_the_polynomial(rng):
    tab = _table(rng, temperature=True)
    res = loop_surface(tab, "stiffness_kN_mm")
    assert res.found == ["generic:temperature_c"]
    it = res.iterations[0]
    slope = {s["parameter"]: s for s in it.size}["temperature_c"]
    # dK/dT = -0.006 x 40 kN/mm x (mean surface factor); an additive term in a
    # multiplicative truth: within 2 %
    expected = -0.006 * 40.0 * _mean_factor(tab)
    assert slope["estimate"] == pytest.approx(expected, rel=0.02)
    assert slope["ci_low"] < slope["estimate"] < slope["ci_high"]
    assert it.error_after.rmse < 0.2 * it.error_before.rmse
    assert it.error_before.rmse_ci[0] > it.error_after.rmse_ci[1]  # intervals apart


def test_loop_names_preload_dependence(rng):
    tab = _table(rng, preload=True)
    res = loop_surface(tab, "stiffness_kN_mm")
    assert res.found == ["preload"]
    est = res.iterations[0].size[0]
    assert est["estimate"] == pytest.approx(0.015 * 40.0 * _mean_factor(tab), rel=0.02)


def test_surface_without_missing_variable_reports_nothing(rng):
    res = loop_surface(_table(rng), "stiffness_kN_mm")
    assert res.found == []
    assert res.error_final.rmse == res.error_initial.rmse


def test_surface_errors(rng):
    tab = _table(rng)
    with pytest.raises(InputError, match="target column 'stiffness' not in the table"):
        loop_surface(tab, "stiffness")
    with pytest.raises(InputError, match="cannot be evaluated"):
        loop_surface(tab, "stiffness_kN_mm", rhs="x + no_such_column")
    with pytest.raises(InputError, match="unknown \\['viscosity'\\]"):
        loop_surface(tab, "stiffness_kN_mm", candidates=["viscosity"])
    with pytest.raises(InputError, match="need more rows than terms"):
        loop_surface(tab.iloc[:6], "stiffness_kN_mm")


@pytest.mark.slow
def test_real_chain_virtual_actuator_records_temperature():
    from damper.analysis import analyze_records, results_table
    from labdata.virtuallab.actuator import generate_actuator_campaign
    camp = generate_actuator_campaign(np.random.default_rng(31_001),
                                      frozenset({"temperature_softening"}))
    an, _ = analyze_records([r for r, _ in camp if r.meta["element"] == "spring"])
    tab = results_table(an)
    # springs in series: per-ring stiffness removes the ring count the surface lacks
    tab["ring_stiffness_kN_mm"] = tab["stiffness_kN_mm"] * tab["rings"]
    res = loop_surface(tab, "ring_stiffness_kN_mm")
    assert res.found[0] == "generic:temperature_c"
    assert res.error_final.rmse < 0.2 * res.error_initial.rmse


def test_nested_holdout_error_reruns_the_selection_per_fold(rng):
    from reports.validation.loop import nested_holdout_error
    tab = _table(rng, temperature=True)
    out = nested_holdout_error(lambda t: loop_surface(t, "stiffness_kN_mm", n_boot=20), tab,
                               groups=np.arange(len(tab)), n_folds=4)
    # temperature first in every outer fold (a fold may add the log-frequency term too: the
    # truth has 0.02 ln(y/7), which the polynomial in y only approximates)
    assert [f[0] for f in out["found"]] == ["generic:temperature_c"] * 4
    assert out["rmse_final"] < 0.2 * out["rmse_initial"]
