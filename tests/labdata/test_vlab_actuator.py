"""The actuator virtual-lab generator: test matrix, determinism, element models against
analytic describing functions, and each rig artefact against its definition."""
import json
import time
from dataclasses import replace

import numpy as np
import pytest

from labdata.errors import InputError
from labdata.nomenclature import ACTUATOR_META, ACTUATOR_REQUIRED
from labdata.virtuallab.actuator import (EFFECTS, IDEAL_RIG, THESIS_K_COEFFICIENTS,
                                         BellevilleStack, CubicSpring, FrictionElement,
                                         LinearElement, Rig, ZenerRubber, describing_function,
                                         generate_actuator_campaign, plan_actuator_tests,
                                         simulate_actuator_test, thesis_surface_value)


def test_effects_declared():
    assert {"spring_amplitude_stiffening", "rubber_coulomb_friction", "preload_stiffening",
            "temperature_softening", "thesis_surface"} <= set(EFFECTS)
    assert all(isinstance(v, str) and len(v) > 20 for v in EFFECTS.values())
    with pytest.raises(InputError, match=r"unknown actuator effect\(s\) \['nope'\]"):
        generate_actuator_campaign(np.random.default_rng(0), effects={"nope"}, size="small")
    with pytest.raises(InputError, match="size: expected 'thesis' or 'small'"):
        plan_actuator_tests("huge")


def test_thesis_matrix():
    plan = plan_actuator_tests("thesis")
    springs = [p for p in plan if p["element"] == "spring"]
    rubbers = [p for p in plan if p["element"] == "rubber"]
    assert len(springs) == 6 * 4 * 5 and len(rubbers) == 4 * 4 * 5
    assert {p["rings"] for p in springs} == set(range(1, 7))
    assert {p["amplitude_mm"] for p in springs} == {0.5, 1.0, 1.5, 2.0}
    assert {p["frequency_hz"] for p in plan} == {4.5, 7.0, 14.0, 17.0, 19.0}
    assert {p["rings"] for p in rubbers} == {1, 6, 12, 23}
    assert max(p["amplitude_mm"] for p in rubbers) == 12.0
    assert min(p["preload_kn"] for p in plan) == 1.5 and max(p["preload_kn"] for p in plan) == 19
    for r in range(1, 7):  # every spring stack sees every preload level
        assert {p["preload_kn"] for p in springs if p["rings"] == r} == {1.5, 5.0, 10.0, 19.0}


def test_campaign_is_deterministic_and_fast():
    t0 = time.perf_counter()
    a = generate_actuator_campaign(np.random.default_rng(3))
    elapsed = time.perf_counter() - t0
    assert len(a) == 200
    assert elapsed < 30  # "in seconds" (about 3 s on a quiet core)
    b = generate_actuator_campaign(np.random.default_rng(3), size="small")
    c = generate_actuator_campaign(np.random.default_rng(3), size="small")
    for (r1, t1), (r2, t2) in zip(b, c):
        assert r1.data.equals(r2.data) and t1 == t2
    d = generate_actuator_campaign(np.random.default_rng(4), size="small")
    assert not b[0][0].data.equals(d[0][0].data)


def test_record_schema_and_json_truth():
    rec, truth = generate_actuator_campaign(np.random.default_rng(0), size="small")[0]
    assert list(rec.data.columns) == list(ACTUATOR_REQUIRED)
    for key in ACTUATOR_META:
        assert key in rec.meta
    assert rec.name == rec.meta["record"]
    json.dumps(truth)  # JSON-able
    for key in ("stiffness_kN_mm", "damping_Ns_mm", "amplitude_mm", "frequency_hz",
                "preload_kn", "loss_factor"):
        assert isinstance(truth[key], float)


def test_describing_functions_match_analytic_values():
    f, x = 7.0, 1.5
    w = 2 * np.pi * f
    lin = describing_function(LinearElement(5.0, 20.0), x, f)
    assert lin["stiffness_kN_mm"] == pytest.approx(5.0, rel=1e-12)
    assert lin["damping_Ns_mm"] == pytest.approx(20.0, rel=1e-12)
    cub = describing_function(CubicSpring(5.0, 20.0, 0.4), x, f)
    assert cub["stiffness_kN_mm"] == pytest.approx(5.0 + 0.75 * 0.4 * x**2, rel=1e-12)
    # third harmonic of k3 x^3 = k3 X^3 / 4
    assert cub["thd_pct"] == pytest.approx(100 * 0.1 * x**3 / np.hypot(
        (5 + 0.3 * x**2) * x, w * 0.02 * x), rel=1e-6)
    fr = describing_function(FrictionElement(5.0, 0.0, 0.3, smoothing_mm_s=1e-3), x, f)
    assert fr["damping_Ns_mm"] == pytest.approx(4 * 0.3 / (np.pi * w * x) * 1e3, rel=1e-3)
    z = ZenerRubber(rings=6)
    zd = describing_function(z, x, f)
    ks = (z.k_inf_kN_mm + z.k1_kN_mm * 1j * w * z.tau_s / (1 + 1j * w * z.tau_s)) / 6
    assert zd["stiffness_kN_mm"] == pytest.approx(ks.real)
    assert zd["damping_Ns_mm"] == pytest.approx(ks.imag / w * 1e3)


def test_zener_time_domain_matches_its_complex_stiffness():
    z = ZenerRubber(rings=3)
    rec, truth = simulate_actuator_test(z, 14.0, 3.0, 5.0, rig=IDEAL_RIG,
                                        rng=np.random.default_rng(0), element_kind="rubber")
    t = rec.data.time_s.to_numpy()
    f = rec.data.force_kN.to_numpy() - 5.0
    w = 2 * np.pi * 14.0
    late = t > 1.0  # the Maxwell arm's start-up has decayed (tau = 6.8 ms)
    ks = z.complex_stiffness(w)
    expect = 3.0 * (ks.real * np.sin(w * t) + ks.imag * np.cos(w * t))
    np.testing.assert_allclose(f[late], expect[late], atol=1e-4 * np.abs(expect).max())


def test_noise_level_is_the_requested_snr():
    el = LinearElement(5.0, 20.0)
    clean, _ = simulate_actuator_test(el, 7.0, 1.0, 5.0, rig=IDEAL_RIG,
                                      rng=np.random.default_rng(0))
    rig = replace(IDEAL_RIG, force_snr_db=30.0, displacement_snr_db=20.0)
    noisy, _ = simulate_actuator_test(el, 7.0, 1.0, 5.0, rig=rig, rng=np.random.default_rng(0))
    steady = clean.data.time_s > 2 / 7.0
    for col, snr in (("force_kN", 30.0), ("displacement_mm", 20.0)):
        sig = clean.data[col][steady]
        noise = noisy.data[col][steady] - sig
        measured = 10 * np.log10(np.var(sig) / np.var(noise))
        assert measured == pytest.approx(snr, abs=0.3)


def test_quantisation_offsets_drift():
    rig = replace(IDEAL_RIG, adc_bits=12, displacement_range_mm=25.0, force_range_kN=50.0)
    rec, _ = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 1.0, 5.0, rig=rig,
                                    rng=np.random.default_rng(0))
    for col, fs in (("displacement_mm", 25.0), ("force_kN", 50.0)):
        codes = rec.data[col] / (2 * fs / 2**12)
        np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
    rig = replace(IDEAL_RIG, force_offset_kN=0.5, force_drift_kN=0.4)
    a, _ = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 1.0, 5.0, rig=rig,
                                  rng=np.random.default_rng(1))
    b, _ = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 1.0, 5.0, rig=IDEAL_RIG,
                                  rng=np.random.default_rng(1))
    d = (a.data.force_kN - b.data.force_kN).to_numpy()
    assert 0 < np.abs(d).max() <= 0.5 + 0.4 * 1.5 and np.ptp(d) > 0  # offset + smooth drift


def test_skew_and_fixture_mass_follow_their_definitions():
    k, c, tau, m, f, x = 5.0, 20.0, 5e-4, 4.0, 7.0, 1.0
    rig = replace(IDEAL_RIG, startup_cycles=0.0, channel_skew_s=tau, fixture_mass_kg=m)
    rec, truth = simulate_actuator_test(LinearElement(k, c), f, x, 2.0, rig=rig,
                                        rng=np.random.default_rng(0))
    t = rec.data.time_s.to_numpy()
    w = 2 * np.pi * f
    ts = t + tau  # force sampled tau later
    expect = (2.0 + k * x * np.sin(w * ts) + 1e-3 * c * x * w * np.cos(w * ts)
              - 1e-6 * m * x * w**2 * np.sin(w * ts))
    np.testing.assert_allclose(rec.data.force_kN, expect, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rec.data.displacement_mm, x * np.sin(w * t), atol=1e-12)
    assert rec.meta["channel_skew_s"] == tau and rec.meta["fixture_mass_kg"] == m
    rig2 = replace(rig, record_skew=False)
    rec2, _ = simulate_actuator_test(LinearElement(k, c), f, x, 2.0, rig=rig2,
                                     rng=np.random.default_rng(0))
    assert "channel_skew_s" not in rec2.meta


def test_shortfall_jitter_dropouts_clipping():
    rig = replace(Rig(), amplitude_shortfall=0.05, jitter_fraction=0.1, dropout_blocks=2,
                  clip_fraction=0.8)
    rec, truth = simulate_actuator_test(LinearElement(5.0, 20.0), 7.0, 2.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(2))
    assert rec.meta["amplitude_mm"] == 2.0 and truth["amplitude_mm"] < 2.0
    assert truth["amplitude_shortfall"] == pytest.approx(1 - truth["amplitude_mm"] / 2.0)
    dt = np.diff(rec.data.time_s)
    assert dt.max() > 10 / 2000.0  # a dropout gap
    assert np.std(dt[dt < 2 / 2000.0]) > 0.05 / 2000.0  # jitter
    f = rec.data.force_kN
    assert (f >= f.max() - 1e-2).mean() > 0.05  # the rail


def test_parameter_effects():
    out = {e: generate_actuator_campaign(np.random.default_rng(9), effects={e}, size="small")
           for e in ("temperature_softening", "thesis_surface", "preload_stiffening",
                     "spring_amplitude_stiffening", "belleville_almen_laszlo")}
    base = generate_actuator_campaign(np.random.default_rng(9), size="small")
    for (rec, truth), (_, t0) in zip(out["temperature_softening"], base):
        temp = rec.meta["temperature_c"]
        assert 15 <= temp <= 45 and truth["temperature_c"] == temp
        assert truth["stiffness_kN_mm"] == pytest.approx(t0["stiffness_kN_mm"] *
                                                         (1 - 0.006 * (temp - 20)), rel=1e-9)
    for rec, truth in out["thesis_surface"]:
        if rec.meta["element"] == "spring":
            assert truth["stiffness_kN_mm"] == pytest.approx(float(thesis_surface_value(
                THESIS_K_COEFFICIENTS, truth["amplitude_mm"], truth["frequency_hz"])))
    for (rec, truth), (_, t0) in zip(out["preload_stiffening"], base):
        assert truth["stiffness_kN_mm"] == pytest.approx(
            t0["stiffness_kN_mm"] * (1 + 0.015 * (rec.meta["preload_kn"] - 1.5)), rel=1e-6)
    for (rec, truth), (_, t0) in zip(out["spring_amplitude_stiffening"], base):
        if rec.meta["element"] == "spring":
            x = truth["amplitude_mm"]
            assert truth["stiffness_kN_mm"] == pytest.approx(t0["stiffness_kN_mm"] *
                                                             (1 + 0.04 * x**2), rel=1e-9)
            assert truth["nonlinear"]
    soft = generate_actuator_campaign(np.random.default_rng(9),
                                      effects={"rubber_amplitude_softening"}, size="small")
    for (rec, truth), (_, t0) in zip(soft, base):
        if rec.meta["element"] == "rubber":
            ratio = 1.4 / (1 + 0.4 * truth["amplitude_mm"] / rec.meta["rings"])
            assert truth["stiffness_kN_mm"] == pytest.approx(t0["stiffness_kN_mm"] * ratio)
    for rec, truth in out["belleville_almen_laszlo"]:
        if rec.meta["element"] == "spring":
            assert truth["element_model"] == "BellevilleStack" and truth["thd_pct"] > 1


def test_belleville_element_goes_flat_and_carries_the_preload():
    st = BellevilleStack(n_series=2, n_parallel=16, preload_kn=10.0)
    assert st.force_kN(0.0, 0.0) == pytest.approx(0.0, abs=1e-9)
    # stiffer past flat (solid contact), zero force when unloaded (lift-off)
    s_flat = (1.2192 - st.operating_deflection_mm) * 2
    k_before = (st.force_kN(s_flat - 0.01, 0) - st.force_kN(s_flat - 0.02, 0)) / 0.01
    k_after = (st.force_kN(s_flat + 0.02, 0) - st.force_kN(s_flat + 0.01, 0)) / 0.01
    assert k_after > 10 * k_before
    assert st.force_kN(-10.0, 0.0) == pytest.approx(-10.0)


def test_tapered_drive_with_rest_follows_its_envelope():
    """Rest (x = 0), raised-cosine ramp up, steady, raised-cosine ramp down back to 0; the
    element force follows the true kinematics (a linear element: F = K x + C v exactly)."""
    f, rest = 2.0, 0.6
    rig = replace(IDEAL_RIG, startup_cycles=2.0, rampdown_cycles=1.5, rest_s=rest)
    rec, truth = simulate_actuator_test(LinearElement(4.0, 50.0), f, 1.0, 0.0, rig=rig,
                                        n_cycles=3, sample_rate_hz=400.0,
                                        rng=np.random.default_rng(0))
    t, x = rec.data["time_s"].to_numpy(), rec.data["displacement_mm"].to_numpy()
    assert truth["rest_s"] == rest and truth["steady_cycles"] == 3
    assert truth["rampdown_s"] == pytest.approx(1.5 / f)
    assert t[-1] == pytest.approx(rest + (2.0 + 3 + 1.5) / f, abs=1 / 400)
    assert np.all(x[t < rest] == 0)
    steady = (t >= rest + 2.0 / f) & (t <= rest + 5.0 / f)
    np.testing.assert_allclose(x[steady], np.sin(2 * np.pi * f * (t[steady] - rest)), atol=1e-12)
    assert np.abs(x[t > t[-1] - 0.05 / f]).max() < 0.01  # back at rest at the end
    # force = K x + C v with v the derivative of the enveloped drive (central differences)
    fk = rec.data["force_kN"].to_numpy()
    v = np.gradient(x, t)
    inner = slice(2, -2)
    np.testing.assert_allclose(fk[inner], 4.0 * x[inner] + 0.05 * v[inner], atol=2e-3)
