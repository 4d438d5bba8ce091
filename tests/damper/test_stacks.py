"""Stacks (series/parallel with propagated uncertainty, field tool) and the Almen-Laszlo
Belleville model, against hand calculations, Monte Carlo and a published table value."""
import numpy as np
import pytest

from damper.analysis import results_table
from damper.belleville import (THESIS_WASHER, BellevilleStack, BellevilleWasher,
                               almen_laszlo_force, almen_laszlo_k1, almen_laszlo_stiffness)
from damper.stacks import (combine_parallel, combine_series, per_ring_from_stacks,
                           predict_field_tool)
from labdata.errors import InputError
from labdata.virtuallab.actuator import WASHER, _almen_laszlo_force_N


def test_series_and_parallel_values():
    s = combine_series([45.0] * 30)
    assert s.value == pytest.approx(1.5)  # DOMAIN.md: 30 rings -> 1.5 kN/mm
    assert combine_series([2.0, 2.0]).value == pytest.approx(1.0)
    assert combine_series([1.0, 3.0]).value == pytest.approx(0.75)
    assert combine_parallel([2.0, 3.5]).value == pytest.approx(5.5)


def test_series_uncertainty_matches_monte_carlo(rng):
    k = np.array([40.0, 45.0, 50.0])
    se = np.array([2.0, 1.5, 3.0])
    c = combine_series(k, se)
    draws = rng.normal(k, se, size=(200_000, 3))
    mc = 1 / np.sum(1 / draws, axis=1)
    assert c.value == pytest.approx(mc.mean(), rel=2e-3)
    assert c.se == pytest.approx(mc.std(), rel=0.03)
    # fully correlated errors add linearly: 30 x (k +- se) in series -> (k +- se)/30
    cc = combine_series([45.0] * 30, [0.9] * 30, correlated=True)
    assert cc.se == pytest.approx(0.9 / 30)
    p = combine_parallel([1.0, 2.0], [0.3, 0.4])
    assert p.se == pytest.approx(0.5)
    lo, hi = p.ci
    assert (hi - lo) / 2 == pytest.approx(1.959964 * 0.5, rel=1e-5)


def test_combination_errors():
    with pytest.raises(InputError, match="zero stiffness"):
        combine_series([1.0, 0.0])
    with pytest.raises(InputError, match="standard errors non-negative"):
        combine_parallel([1.0], [-1.0])
    with pytest.raises(InputError, match="arrangement: expected 'series' or 'parallel'"):
        per_ring_from_stacks([1, 2], [1.0, 0.5], arrangement="mixed")
    with pytest.raises(InputError, match="at least two tests"):
        per_ring_from_stacks([1], [1.0])


def test_per_ring_and_field_tool_from_the_analysed_matrix(linear_matrix):
    tab = results_table([a for _, _, a in linear_matrix])
    springs = tab[tab["element"] == "spring"]
    out = predict_field_tool(springs, tab[tab["element"] == "rubber"])
    k_ring = out["spring_ring_stiffness_kN_mm"]
    assert k_ring["value"] == pytest.approx(45.0, rel=0.003)  # the vlab ring is 45 kN/mm
    tool = out["tool_stiffness_kN_mm"]
    assert tool["value"] == pytest.approx(1.5, rel=0.003)
    assert tool["ci_low"] < tool["value"] < tool["ci_high"]
    assert out["rubber_arrangement"] == "parallel"
    assert out["tool_damping_Ns_mm"]["value"] > 0
    ring = per_ring_from_stacks([1, 2, 4], [45.0, 22.5, 11.25])
    assert ring.value == pytest.approx(45.0) and ring.se == pytest.approx(0.0, abs=1e-9)
    par = per_ring_from_stacks([1, 2, 4], [2.0, 4.0, 8.0], arrangement="parallel")
    assert par.value == pytest.approx(2.0)


def test_almen_laszlo_hand_calculation_for_the_thesis_washer():
    # DOMAIN.md washer: De 38.1, Di 19.177, t 1.143, h0 1.2192 mm; E 206 GPa, nu 0.3
    de, di, t, h0 = 38.1, 19.177, 1.143, 1.2192
    delta = de / di
    k1 = ((delta - 1) / delta) ** 2 / ((delta + 1) / (delta - 1) - 2 / np.log(delta)) / np.pi
    assert almen_laszlo_k1(de, di) == pytest.approx(k1)
    assert k1 == pytest.approx(0.6916, abs=1e-4)
    # flat load F_c = 4E/(1-nu^2) t^3 h0 / (K1 De^2)
    fc = 4 * 206e3 / 0.91 * t**3 * h0 / (k1 * de**2)
    assert fc == pytest.approx(1642.0, rel=1e-3)  # N
    assert THESIS_WASHER.flat_load_kN == pytest.approx(fc / 1e3, rel=1e-6)
    # stiffness: at s = 0 scale*((h0/t)^2 + 1), at flat scale*(1 - (h0/t)^2 / 2)
    scale = 4 * 206e3 / 0.91 * t**3 / (k1 * de**2)
    r = h0 / t
    assert THESIS_WASHER.stiffness_kN_mm(0.0) * 1e3 == pytest.approx(scale * (r * r + 1))
    assert THESIS_WASHER.stiffness_kN_mm(h0) * 1e3 == pytest.approx(scale * (1 - r * r / 2))


def test_almen_laszlo_against_din_2093_table():
    """DIN 2093 group 2, series A, 40 x 20.4 x 2.25, h0 0.9 mm: F(0.75 h0) = 6.5 kN."""
    w = BellevilleWasher(40.0, 20.4, 2.25, 0.9)
    assert w.force_kN(0.75 * 0.9) == pytest.approx(6.5, rel=0.01)


def test_stiffness_is_the_derivative_and_vanishes_at_flat_for_root2():
    s = np.linspace(0.05, 1.1, 9)
    geo = (38.1, 19.177, 1.143, 1.2192)
    h = 1e-6
    fd = (almen_laszlo_force(s + h, *geo) - almen_laszlo_force(s - h, *geo)) / (2 * h)
    np.testing.assert_allclose(almen_laszlo_stiffness(s, *geo), fd, rtol=1e-6)
    t = 1.0
    w = BellevilleWasher(40.0, 20.0, t, np.sqrt(2) * t)
    assert w.stiffness_kN_mm(np.sqrt(2) * t) == pytest.approx(0.0, abs=1e-9)


def test_vlab_and_damper_almen_laszlo_agree():
    """Two independent implementations (generator and analysis)."""
    s = np.linspace(0, WASHER["cone_height_mm"], 7)
    np.testing.assert_allclose(_almen_laszlo_force_N(s) * 1e-3, THESIS_WASHER.force_kN(s),
                               rtol=1e-12)


def test_stacks_series_parallel_and_closure():
    st = BellevilleStack(THESIS_WASHER, n_series=30, n_parallel=16)
    assert st.flat_load_kN == pytest.approx(16 * THESIS_WASHER.flat_load_kN)
    assert st.travel_to_flat_mm == pytest.approx(30 * 1.2192)
    # the stack's K at zero load: 16/30 of one washer's
    assert st.stiffness_kN_mm(0.0) == pytest.approx(16 / 30 * THESIS_WASHER.stiffness_kN_mm(0))
    f = 10.0
    s_w = THESIS_WASHER.deflection_at_mm(f / 16)
    assert THESIS_WASHER.force_kN(s_w) == pytest.approx(f / 16, rel=1e-10)
    assert st.closure(f) == pytest.approx(s_w / 1.2192)
    assert st.stiffness_at_load_kN_mm(f) == pytest.approx(
        16 / 30 * THESIS_WASHER.stiffness_kN_mm(s_w))
    curve = st.curve(11)
    assert list(curve.columns) == ["deflection_mm", "force_kN", "stiffness_kN_mm"]
    assert curve["force_kN"].is_monotonic_increasing  # h0/t = 1.07 < sqrt(2)
    with pytest.raises(InputError, match=r"outside 0..1.642 kN \(flat load\)"):
        THESIS_WASHER.deflection_at_mm(2.0)
    with pytest.raises(InputError, match="n_series and n_parallel must be >= 1"):
        BellevilleStack(THESIS_WASHER, 0, 1)
