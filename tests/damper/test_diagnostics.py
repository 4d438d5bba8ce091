"""Nonlinearity diagnostics flag what the virtual lab put in, and nothing on linear data."""
import numpy as np
import pandas as pd
import pytest

from damper.analysis import analyze_record, results_table
from damper.diagnostics import THRESHOLDS, dependence_tests
from labdata.errors import InputError
from labdata.virtuallab.actuator import (CubicSpring, LinearElement, ZenerRubber,
                                         generate_actuator_campaign, simulate_actuator_test)


def test_linear_matrix_not_flagged(linear_matrix):
    flagged = [a.name for _, _, a in linear_matrix if a.nonlinear]
    # none of 200 linear records is called nonlinear (allowance: 2 %)
    assert len(flagged) <= 4, flagged
    for _, _, a in linear_matrix:
        for d in a.diagnostics.values():
            assert d.verdict and np.isfinite(d.value) or d.name == "amplitude_shortfall"


def test_friction_flagged_and_coulomb_force_recovered():
    out = generate_actuator_campaign(np.random.default_rng(7),
                                     effects={"rubber_coulomb_friction"}, size="small")
    rubbers = [(r, t) for r, t in out if r.meta["element"] == "rubber"]
    for rec, truth in rubbers:
        a = analyze_record(rec)
        d = a.diagnostics
        assert d["coulomb_friction"].flagged, d["coulomb_friction"].verdict
        assert "friction-like damping" in d["coulomb_friction"].verdict
        assert d["restoring_force"].flagged and "Coulomb" in d["restoring_force"].verdict
        assert d["force_distortion"].flagged
        assert a.nonlinear
        # the filtered sign(xdot) regressor recovers Fc (tanh smoothing: a few % low)
        assert d["coulomb_friction"].details["coulomb_kN"] == pytest.approx(truth["coulomb_kN"],
                                                                            rel=0.08)
    # springs of the same campaign stay linear
    for rec, truth in out:
        if rec.meta["element"] == "spring":
            assert not analyze_record(rec).nonlinear


def test_amplitude_stiffening_flagged_and_estimators_disagree():
    rec, truth = simulate_actuator_test(CubicSpring(5.0, 10.0, 0.04 * 5.0 / 0.75), 7.0, 2.0, 5.0,
                                        rng=np.random.default_rng(8))
    a = analyze_record(rec)
    d = a.diagnostics
    assert d["restoring_force"].flagged and "x^3" in d["restoring_force"].verdict
    assert d["force_distortion"].flagged
    ag = d["agreement"]
    assert ag.flagged and ag.verdict.startswith("estimators disagree: energy K")
    # the energy secant sees the turning-point stiffness K + k3 X^2, the harmonic fit the
    # first-harmonic K + 3/4 k3 X^2
    k3, x = 0.04 * 5.0 / 0.75, a.conditioned.amplitude_mm
    assert a.estimates["harmonic"].stiffness_kN_mm == pytest.approx(5 + 0.75 * k3 * x**2,
                                                                    rel=0.003)
    assert a.estimates["energy"].stiffness_kN_mm > a.estimates["harmonic"].stiffness_kN_mm * 1.02


def test_linear_record_verdicts_say_linear():
    rec, _ = simulate_actuator_test(LinearElement(5.0, 10.0), 7.0, 1.0, 5.0,
                                    rng=np.random.default_rng(9))
    d = analyze_record(rec).diagnostics
    assert "ellipse within the noise" in d["force_distortion"].verdict
    assert d["restoring_force"].verdict.startswith("linear restoring force")
    assert d["coulomb_friction"].verdict.startswith("no friction-like damping")
    assert d["agreement"].verdict.startswith("estimators agree")


def _stack_table(element_fn, amplitudes=(0.5, 1.0, 1.5, 2.0), freqs=(7.0, 17.0), preload=5.0,
                 seed=0, extra=None):
    rng = np.random.default_rng(seed)
    recs = []
    for a in amplitudes:
        for f in freqs:
            el = element_fn(a, f)
            rec, _ = simulate_actuator_test(el, f, a, preload, rng=rng, element_kind="spring",
                                            rings=6, extra_meta=extra(a, f) if extra else None)
            recs.append(analyze_record(rec, diagnostics=False))
    return results_table(recs)


def test_dependence_tests_flag_amplitude_stiffening_only_when_present():
    lin = _stack_table(lambda a, f: LinearElement(7.5, 11.7))
    res = dependence_tests(lin)
    assert not res["amplitude_mm"].flagged and not res["frequency_hz"].flagged
    assert "not tested" in res["preload_kn"].verdict
    hard = _stack_table(lambda a, f: CubicSpring(7.5, 11.7, 0.04 * 7.5 / 0.75))
    res = dependence_tests(hard)
    assert res["amplitude_mm"].flagged
    # 3/4 k3 X^2 over 0.5..2 mm (measured amplitudes ~3 % short): about +15 %
    assert 10 < res["amplitude_mm"].value < 20
    assert "depends on amplitude_mm" in res["amplitude_mm"].verdict
    assert not res["frequency_hz"].flagged


def test_dependence_on_temperature_and_frequency():
    temps = {}

    def el(a, f):
        temps[(a, f)] = 15 + 30 * ((a * 7 + f) % 1.0)
        return LinearElement(7.5 * (1 - 0.006 * (temps[(a, f)] - 20)), 11.7)

    tab = _stack_table(el, amplitudes=(0.5, 0.8, 1.1, 1.4, 1.7, 2.0),
                       extra=lambda a, f: {"temperature_c": temps[(a, f)]})
    res = dependence_tests(tab, variables=("amplitude_mm", "frequency_hz", "temperature_c"))
    assert res["temperature_c"].flagged
    assert res["temperature_c"].details["slope_per_unit"] == pytest.approx(-0.006, rel=0.1)
    assert not res["amplitude_mm"].flagged
    rub = _stack_table(lambda a, f: ZenerRubber(rings=6), freqs=(4.5, 19.0))
    res = dependence_tests(rub, target="stiffness_kN_mm")
    assert res["frequency_hz"].flagged  # a standard linear solid stiffens with frequency


def test_dependence_tests_bad_columns():
    with pytest.raises(InputError, match=r"dependence_tests: table lacks columns \['rings'\]"):
        dependence_tests(pd.DataFrame({"stiffness_kN_mm": [1.0], "amplitude_mm": [1.0],
                                       "preload_kn": [1.0], "frequency_hz": [1.0],
                                       "element": ["s"]}))


def test_thresholds_are_documented_numbers():
    assert THRESHOLDS["agreement_k_pct"] == 1.0 and THRESHOLDS["agreement_c_pct"] == 5.0
