"""The compiled kernels and the restructured least squares equal their references.

References: ``scipy.signal.sosfiltfilt`` (bit for bit),
``numpy.bincount`` (bit for bit), ``numpy.linalg.solve`` and ``numpy.linalg.lstsq`` (to
rounding, tolerances stated), and, end to end, a straightforward reference pipeline: the
same analysis with every fast path replaced by the plain numpy/scipy/statsmodels call it
stands for (sosfiltfilt, lstsq, one bincount per sum, design matrices and BLAS products,
linalg.solve, statsmodels OLS), whose record rows must agree within 1e-9 relative.
"""
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from damper import conditioning, diagnostics, estimators, lsq, ols
from damper.analysis import analyze_record
from damper.conditioning import lowpass_sos, zero_phase_filter
from damper.numba_kernels import (chirp_normal_equations, drift_normal_equations, filtfilt_odd,
                                  group_score_sums, harmonic_normal_equations, label_sums,
                                  range_sums, solve_small)
from labdata.virtuallab.actuator import (CubicSpring, FrictionElement, LinearElement, Rig,
                                         simulate_actuator_test)


def test_filtfilt_kernel_equals_sosfiltfilt_bit_for_bit():
    rng = np.random.default_rng(4)
    for fs, cut in ((2000.0, 35.0), (2000.0, 95.0), (1000.0, 300.0)):
        sos = signal.butter(4, cut, fs=fs, output="sos")
        zi = signal.sosfilt_zi(sos)
        for m in range(1, 8):  # every grouping of channels (3s, pairs, singles)
            n = int(rng.integers(300, 4000))
            pad = int(rng.integers(1, 200))
            x = rng.standard_normal((n, m)) * rng.uniform(0.1, 50, m) + rng.normal(0, 20, m)
            ref = signal.sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=pad)
            assert np.array_equal(filtfilt_odd(sos, x, pad, zi), ref), m


@pytest.mark.parametrize("order", [2, 6])
def test_other_orders_take_scipy_path(order):
    sos = signal.butter(order, 70.0, fs=2000.0, output="sos")
    x = np.random.default_rng(order).standard_normal((3000, 2))
    assert np.array_equal(zero_phase_filter(sos, x, 2000.0, 14.0),
                          signal.sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=71))


def test_zero_phase_filter_one_and_two_dimensional_inputs():
    sos, _ = lowpass_sos(7.0, 2000.0)
    rng = np.random.default_rng(3)
    x = rng.standard_normal(5000)
    ref = signal.sosfiltfilt(sos, x, padtype="odd", padlen=142)
    out = zero_phase_filter(sos, x, 2000.0, 7.0)
    assert out.shape == x.shape and np.array_equal(out, ref)
    # a non-contiguous 2-D view filters like its copy
    block = rng.standard_normal((5000, 4))[:, ::2]
    assert np.array_equal(zero_phase_filter(sos, block, 2000.0, 7.0),
                          signal.sosfiltfilt(sos, block, axis=0, padtype="odd", padlen=142))


def test_label_and_range_sums_equal_bincount_bit_for_bit():
    rng = np.random.default_rng(8)
    n = 5000
    cols = rng.standard_normal((3, n)) * [[1.0], [1e3], [1e-3]]
    pairs = np.array([(0, -1), (1, -1), (0, 0), (0, 1), (2, 1), (-1, -1)], dtype=np.int64)

    sizes = rng.integers(20, 90, 80)
    sizes = sizes[np.cumsum(sizes) <= n]
    sorted_labels = np.repeat(np.arange(len(sizes)), sizes)
    m = len(sorted_labels)
    sub = np.ascontiguousarray(cols[:, :m])
    assert np.array_equal(label_sums(sorted_labels, sub, pairs, len(sizes) + 2),
                          _ref_sums(sorted_labels, sub, pairs, len(sizes) + 2))
    # labels that come back after another (runs of one group split up) and empty groups
    shuffled = rng.integers(0, 30, n)
    shuffled[100:400] = 7
    assert np.array_equal(label_sums(shuffled, cols, pairs, 33),
                          _ref_sums(shuffled, cols, pairs, 33))
    # ranges read in place equal the gathered, labelled samples
    starts = np.sort(rng.choice(np.arange(0, n - 100), 25, replace=False))
    bounds = np.column_stack([starts, starts + rng.integers(1, 100, 25)])
    idx = np.concatenate([np.arange(a, b) for a, b in bounds])
    labels = np.repeat(np.arange(len(bounds)), bounds[:, 1] - bounds[:, 0])
    gathered = np.ascontiguousarray(cols[:, idx])
    assert np.array_equal(range_sums(bounds, cols, pairs),
                          _ref_sums(labels, gathered, pairs, len(bounds)))


def _ref_sums(labels, cols, pairs, g):
    out = []
    for a, b in pairs:
        w = None if a < 0 else (cols[a] if b < 0 else cols[a] * cols[b])
        out.append(np.bincount(labels, w, minlength=g).astype(float))
    return np.column_stack(out)


def test_group_score_sums_equal_bincount_bit_for_bit():
    rng = np.random.default_rng(4)
    groups = np.sort(rng.integers(0, 40, 3000))
    design = rng.standard_normal((3000, 5))
    resid = rng.standard_normal(3000)
    sums, counts = group_score_sums(groups, design, resid, 42)
    for j in range(5):
        assert np.array_equal(sums[:, j], np.bincount(groups, design[:, j] * resid,
                                                      minlength=42))
    assert np.array_equal(counts, np.bincount(groups, minlength=42))


def test_solve_small_equals_linalg_solve():
    rng = np.random.default_rng(6)
    for k in (1, 2, 3, 5):
        a = rng.standard_normal((200, k, k)) + 2 * np.eye(k)
        # per-cycle normal matrices of [1, x, v]: columns of very different scale
        b = rng.standard_normal((200, k, 2)) * 1e3
        ref = np.linalg.solve(a, b)
        np.testing.assert_allclose(solve_small(a, b), ref, rtol=1e-11,
                                   atol=1e-11 * np.abs(ref).max())
    t = np.linspace(0, 1, 50)
    x, v = np.sin(40 * t), 300 * np.cos(40 * t)
    d = np.column_stack([np.ones(50), x, v])
    g = np.stack([d.T @ d] * 3)
    r = np.stack([d.T @ (2 + 7 * x + 0.01 * v)] * 3)[..., None]
    np.testing.assert_allclose(solve_small(g, r)[..., 0], [[2, 7, 0.01]] * 3, rtol=1e-10)
    singular = np.zeros((1, 3, 3))
    assert np.isnan(solve_small(singular, np.ones((1, 3, 1)))).all()


def test_lstsq_equals_numpy_lstsq_on_harmonic_designs():
    rng = np.random.default_rng(9)
    t = np.linspace(-5, 5, 9000)
    w = 2 * np.pi * 7.0
    u = t / 10
    c, s = np.cos(w * t), np.sin(w * t)
    design = np.column_stack([c, s, t * c, t * s, np.ones_like(t), u, u * u])
    y = design @ rng.normal(0, 3, 7) + 0.01 * rng.standard_normal(len(t))
    ref = np.linalg.lstsq(design, y, rcond=None)[0]
    np.testing.assert_allclose(lsq.lstsq(design, y), ref, rtol=1e-11, atol=1e-13)
    ys = np.column_stack([y, 5 * c + 1e-3 * t])
    ref2 = np.linalg.lstsq(design, ys, rcond=None)[0]
    np.testing.assert_allclose(lsq.lstsq(design, ys), ref2, rtol=1e-11, atol=1e-13)


def _chirp_reference(c, s, t, u, x):
    d = np.column_stack([c, s, t * c, t * s, np.ones_like(t), u, u * u])
    return d.T @ d, d.T @ x


def _drift_reference(u, c, s, ys):
    d = np.column_stack([np.ones_like(u), u, u * u, c, s])
    return d.T @ d, d.T @ ys.T


def _harmonic_reference(bounds, c, s, ys):
    idx = np.concatenate([np.arange(a, b) for a, b in bounds])
    labels = np.repeat(np.arange(len(bounds)), bounds[:, 1] - bounds[:, 0])
    g = len(bounds)

    def bc(w):
        return np.bincount(labels, w, minlength=g).astype(float)
    ci, si = c[idx], s[idx]
    gram = np.empty((g, 3, 3))
    gram[:, 0, 0] = bc(None)
    gram[:, 0, 1] = gram[:, 1, 0] = bc(ci)
    gram[:, 0, 2] = gram[:, 2, 0] = bc(si)
    gram[:, 1, 1] = bc(ci * ci)
    gram[:, 1, 2] = gram[:, 2, 1] = bc(ci * si)
    gram[:, 2, 2] = bc(si * si)
    rhs = np.stack([np.column_stack([bc(y[idx]), bc(y[idx] * ci), bc(y[idx] * si)])
                    for y in ys], axis=-1)
    return gram, rhs


def test_normal_equation_kernels_equal_their_references():
    rng = np.random.default_rng(12)
    n = 7000
    t = np.linspace(-3.5, 3.5, n)
    u = t / 7.0
    c, s = np.cos(2 * np.pi * 7 * t), np.sin(2 * np.pi * 7 * t)
    x = 1.2 * c + 0.01 * t * s + 0.3 + 0.02 * rng.standard_normal(n)
    for got, ref in zip(chirp_normal_equations(c, s, t, u, x), _chirp_reference(c, s, t, u, x)):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    ys = np.stack([x, 5 * x + 40.0, -3 * s])
    for got, ref in zip(drift_normal_equations(u, c, s, ys), _drift_reference(u, c, s, ys)):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    # per-cycle [1, cos, sin] systems: the bincount sums, bit for bit
    starts = np.arange(100, 6500, 143)
    bounds = np.column_stack([starts, starts + 143 - (starts % 2)])
    for got, ref in zip(harmonic_normal_equations(bounds, c, s, ys[:2]),
                        _harmonic_reference(bounds, c, s, ys[:2])):
        assert np.array_equal(got, ref)
    # and range_lstsq's [1, cos, sin] shortcut equals its general path (a ones column)
    fast = lsq.range_lstsq((1.0, c, s), (ys[0], ys[1]), bounds)
    general = lsq.range_lstsq((np.ones(n), c, s), (ys[0], ys[1]), bounds)
    assert all(np.array_equal(a, b) for a, b in zip(fast, general))


# ----------------------------------------------------------------- end to end
def _reference_batched(columns, y, labels, n_groups):
    several = not (isinstance(y, np.ndarray) and y.ndim == 1)
    ys = list(y) if several else [y]
    cols = [np.ones(len(labels)) if isinstance(c, float) else c for c in columns]
    out = [np.full((n_groups, len(cols)), np.nan) for _ in ys]
    for g in range(n_groups):
        sel = labels == g
        d = np.column_stack([c[sel] for c in cols])
        for o, yy in zip(out, ys):
            o[g] = np.linalg.lstsq(d, yy[sel], rcond=None)[0]
    return out if several else out[0]


def _reference_range(columns, y, bounds):
    idx = np.concatenate([np.arange(a, b) for a, b in bounds])
    labels = np.repeat(np.arange(len(bounds)), bounds[:, 1] - bounds[:, 0])
    cols = [c if isinstance(c, float) else c[idx] for c in columns]
    ys = [yy[idx] for yy in y] if not (isinstance(y, np.ndarray) and y.ndim == 1) else y[idx]
    return _reference_batched(cols, ys, labels, len(bounds))


def _reference_label_sums(labels, cols, pairs, n_groups):
    return _ref_sums(labels, cols, pairs, n_groups)


class _ReferenceOLS:
    """statsmodels' results with the attribute `damper.ols.ClusterOLS` adds."""

    def __init__(self, y, design, groups):
        self._r = ols.statsmodels_cluster_ols(y, design, groups)
        self.statsmodels = self._r

    def __getattr__(self, name):
        return getattr(self._r, name)


def _reference_filter(sos, data, sample_rate_hz, frequency_hz):
    pad = min(int(0.5 * sample_rate_hz / frequency_hz), data.shape[0] - 1)
    return signal.sosfiltfilt(sos, data, axis=0, padtype="odd", padlen=pad)


@pytest.fixture
def reference_paths(monkeypatch):
    """Every fast path of the per-record analysis replaced by its plain reference."""
    def use():
        ref_lstsq = lambda d, y: np.linalg.lstsq(d, y, rcond=None)[0]  # noqa: E731
        monkeypatch.setattr(conditioning, "zero_phase_filter", _reference_filter)
        monkeypatch.setattr(conditioning, "lstsq", ref_lstsq)
        monkeypatch.setattr(diagnostics, "lstsq", ref_lstsq)
        monkeypatch.setattr(conditioning, "batched_lstsq", _reference_batched)
        monkeypatch.setattr(estimators, "batched_lstsq", _reference_batched)
        monkeypatch.setattr(conditioning, "range_lstsq", _reference_range)
        monkeypatch.setattr(estimators, "label_sums", _reference_label_sums)
        monkeypatch.setattr(estimators, "solve_small",
                            lambda g, r: np.linalg.solve(g, r))
        monkeypatch.setattr(conditioning, "chirp_normal_equations", _chirp_reference)
        monkeypatch.setattr(conditioning, "drift_normal_equations", _drift_reference)
        monkeypatch.setattr(conditioning, "harmonic_normal_equations", _harmonic_reference)
        monkeypatch.setattr(conditioning, "solve_small", lambda g, r: np.linalg.solve(g, r))
        monkeypatch.setattr(estimators, "cluster_ols", _ReferenceOLS)
        monkeypatch.setattr(diagnostics, "cluster_ols", _ReferenceOLS)
    return use


def _records():
    rng = np.random.default_rng(2024)
    out = []
    # linear and nonlinear (flagged) elements; a clean grid, skew edges, jitter and a gap
    for element, f, rig in (
            (LinearElement(7.5, 11.7), 19.0, Rig()),
            (FrictionElement(7.5, 11.7, 0.4), 14.0, replace(Rig(), channel_skew_s=5e-4)),
            (CubicSpring(7.5, 11.7, 0.8), 4.5, replace(Rig(), jitter_fraction=0.1,
                                                       fixture_mass_kg=4.0,
                                                       dropout_blocks=1))):
        rec, _ = simulate_actuator_test(element, f, 1.0, 5.0, rig=rig, rng=rng, n_cycles=40)
        out.append(rec)
    return out


def test_fast_pipeline_equals_reference_pipeline(reference_paths):
    recs = _records()
    fast = [analyze_record(r) for r in recs]
    reference_paths()
    ref = [analyze_record(r) for r in recs]
    checked = 0
    for a, b in zip(fast, ref):
        ra, rb = a.row(), b.row()
        assert ra.keys() == rb.keys()
        np.testing.assert_array_equal(a.conditioned.cycles, b.conditioned.cycles)
        for key, va in ra.items():
            vb = rb[key]
            if isinstance(va, (bool, np.bool_, str)) or va is None:
                if not key.endswith("_verdict"):  # verdicts print the numbers (rounded)
                    assert va == vb, key
                continue
            if isinstance(va, (float, int, np.floating, np.integer)) and np.isfinite(va):
                # p-values of very significant terms sit far out in the t tail, where a
                # relative change e of t moves p by about t^2 e
                tol = 1e-7 if "p_value" in key else 1e-9
                assert vb == pytest.approx(va, rel=tol, abs=1e-12 * max(1.0, abs(va))), key
                checked += 1
    assert checked > 60


def test_grouped_least_squares_refuse_labels_and_ranges_outside_the_data():
    from damper.lsq import batched_lstsq, range_lstsq
    x = np.linspace(0.0, 1.0, 10)
    y = 2.0 * x + 1.0
    with pytest.raises(ValueError, match=r"labels must be in \[0, 2\), got \[-1, 1\]"):
        batched_lstsq([1.0, x], y, np.r_[np.zeros(5, int), np.ones(4, int), -1], 2)
    with pytest.raises(ValueError, match="0 <= start <= stop <= 10"):
        range_lstsq([1.0, x], y, np.array([[0, 5], [5, 11]]))
    # in range: each group's line is the exact one
    coef = batched_lstsq([1.0, x], y, np.r_[np.zeros(5, int), np.ones(5, int)], 2)
    np.testing.assert_allclose(coef, [[1.0, 2.0], [1.0, 2.0]], rtol=1e-12)
