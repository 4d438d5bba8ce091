"""Step detection: PELT against a brute-force optimum; virtual-lab steps found."""
import numpy as np
import pytest

from labdata.analysis.steps import _linear_cost_tables, _rss, detect_steps, noise_sigma, \
    pelt_linear
from labdata.errors import InputError
from labdata.virtuallab import drilloff as vd


def _brute_force_partition(x, y, beta, min_size):
    """O(n^2) optimal partitioning with explicit line fits: the obvious reference."""
    n = len(y)

    def rss(s, t):
        xs, ys = x[s:t], y[s:t]
        coef = np.polyfit(xs, ys, 1)
        return float(np.sum((ys - np.polyval(coef, xs)) ** 2))

    f = [-beta] + [np.inf] * n
    last = [0] * (n + 1)
    for t in range(min_size, n + 1):
        for s in [0] + list(range(min_size, t - min_size + 1)):
            v = f[s] + rss(s, t) + beta
            if v < f[t]:
                f[t], last[t] = v, s
    ends, t = [], n
    while t > 0:
        ends.append(t)
        t = last[t]
    return ends[::-1], f[n]


def test_pelt_matches_brute_force(rng):
    x = np.arange(80, dtype=float)
    y = np.where(x < 30, 1.0, np.where(x < 55, 4.0 + 0.02 * x, 2.0)) + rng.normal(0, 0.2, 80)
    beta = 10 * 0.04 * np.log(80)
    ends = pelt_linear(x, y, beta, min_size=4)
    ref, _ = _brute_force_partition((x - x.mean()) / x.std(), y - y.mean(), beta, 4)
    assert ends == ref
    assert ends == [30, 55, 80]


def test_rss_table_matches_polyfit(rng):
    x = rng.normal(size=50)
    y = 2 * x + rng.normal(size=50)
    tables = _linear_cost_tables(x, y)
    coef = np.polyfit(x[5:40], y[5:40], 1)
    assert _rss(tables, 5, 40) == pytest.approx(np.sum((y[5:40] - np.polyval(coef, x[5:40])) ** 2))


def test_noise_sigma_of_white_noise(rng):
    x = rng.normal(0, 0.3, 20000) + np.linspace(0, 50, 20000)  # a drift does not inflate it
    assert noise_sigma(x) == pytest.approx(0.3, rel=0.03)


def _check(rec, truth):
    st = detect_steps(rec.data["time_s"], rec.data["wob_kN"])
    assert len(st) == len(truth["steps"]), truth["run"]
    for (_, row), s in zip(st.iterrows(), truth["steps"]):
        dur = s["t_end_s"] - s["t_start_s"]
        # boundaries within 5 % of the step (the transient after a load change) ...
        assert abs(row["t_start_s"] - s["t_start_s"]) < 0.05 * dur
        assert abs(row["t_end_s"] - s["t_end_s"]) < 0.05 * dur
        # ... and the fit window inside the true step
        assert s["t_start_s"] < row["fit_start_s"] < row["fit_end_s"] < s["t_end_s"]
        # the block-median level (a skewed bouncing load moves it a little)
        assert row["wob_level_kN"] == pytest.approx(s["wob_kN"], rel=0.08)


@pytest.mark.parametrize("effects", [(), ("wob_drift", "noise_spikes"),
                                     ("bit_bounce", "spring_closure", "rpm_sag")])
def test_steps_of_virtual_lab_logs(effects):
    runs = vd.plan_lab_runs("thesis") + vd.plan_field_runs("thesis")
    out = vd.generate_drilloff_campaign(runs, np.random.default_rng(11), frozenset(effects))
    for rec, truth in out:
        _check(rec, truth)


def test_drift_and_spikes_still_give_five_steps():
    """A field log with a strongly drifting WOB and frequent spikes."""
    (rec, truth), = vd.generate_drilloff_campaign(
        vd.plan_field_runs("small"), np.random.default_rng(4),
        frozenset({"wob_drift", "noise_spikes"}))
    w = rec.data["wob_kN"]
    assert (w.diff().abs() > 10).sum() > 20  # the spikes are really there
    _check(rec, truth)


def test_detect_steps_errors():
    t = np.arange(10.0)
    with pytest.raises(InputError, match="10 valid samples, at least 20"):
        detect_steps(t, np.ones(10))
    with pytest.raises(InputError, match="differ in length"):
        detect_steps(np.arange(30.0), np.ones(29))
    with pytest.raises(InputError, match="never went on bottom|no step above"):
        detect_steps(np.arange(100.0), np.r_[np.zeros(50), 1e-3 * np.ones(50)],
                     min_wob_kN=1.0)
    with pytest.raises(InputError, match="trim_fraction"):
        detect_steps(np.arange(100.0), np.ones(100), trim_fraction=0.6)
