"""Tie to the drilling runs (statsmodels) and the ``bitrock acoustic`` command."""
import json

import numpy as np
import pandas as pd
import pytest

from acoustic.analysis import analyse_run, summary_table
from acoustic.drilling import fit_ae_vs_drilling, join_drilloff
from labdata.errors import InputError
from labdata.virtuallab import ae


def _tables(rng, noise=0.0):
    runs = [f"run-{i:02d}" for i in range(1, 13)]
    comp = np.repeat(["rigid", "medium", "strong"], 4)
    wob = np.tile([2.0, 3.0, 4.0, 5.0], 3)
    rop = wob * np.repeat([1.0, 1.3, 1.6], 4) + rng.normal(0, 0.3, 12)
    energy = 1e-9 * (1 + 2.0 * wob + 0.5 * rop) + noise * rng.normal(0, 1e-10, 12)
    rate = np.repeat([3.0, 8.0, 11.0], 4) + 1.5 * wob
    ae_s = pd.DataFrame({"run": runs, "mean_energy_V2s": energy, "event_rate_per_s": rate,
                         "event_rate_censored": [False] * 11 + [True]})
    # drill-off step summaries: two WOB steps per run (averaged by the join)
    steps = pd.DataFrame({"run": np.repeat(runs, 2), "compliance": np.repeat(comp, 2),
                          "wob_kN": np.repeat(wob, 2) + np.tile([-0.1, 0.1], 12),
                          "rop_m_per_h": np.repeat(rop, 2)})
    return ae_s, steps, wob, rop


def test_join_averages_steps_and_fit_recovers_known_coefficients(rng):
    ae_s, steps, wob, rop = _tables(rng)
    j = join_drilloff(ae_s, steps)
    assert len(j) == 12
    np.testing.assert_allclose(j.sort_values("run").wob_kN, wob)
    fit = fit_ae_vs_drilling(j)
    # exact data: OLS returns the generating coefficients (independent check: numpy lstsq)
    X = np.column_stack([np.ones(12), j.wob_kN, j.rop_m_per_h])
    beta = np.linalg.lstsq(X, j.mean_energy_V2s, rcond=None)[0]
    np.testing.assert_allclose(fit.energy.params[["Intercept", "wob_kN", "rop_m_per_h"]],
                               beta, rtol=1e-8)
    np.testing.assert_allclose(beta, [1e-9, 2e-9, 0.5e-9], rtol=1e-6)
    # the capped run is out of the rate fit; the compliance effects are the generating ones
    assert fit.excluded_censored == ["run-12"]
    assert fit.rate.nobs == 11
    assert fit.rate.params["C(compliance)[T.rigid]"] == pytest.approx(3.0 - 8.0)
    assert fit.rate.params["wob_kN"] == pytest.approx(1.5)
    d = fit.to_dict()
    assert d["energy"]["nobs"] == 12 and "summary" not in d
    assert "OLS Regression Results" in str(fit.energy.summary())


def test_join_errors(rng):
    ae_s, steps, _, _ = _tables(rng)
    with pytest.raises(InputError, match="no 'run' column"):
        join_drilloff(ae_s.drop(columns="run"), steps)
    other = steps.assign(run="x-" + steps.run)
    with pytest.raises(InputError, match="no run in common"):
        join_drilloff(ae_s, other)
    bad = steps.copy()
    bad.loc[1, "compliance"] = "strong"
    with pytest.raises(InputError, match="column 'compliance' differs"):
        join_drilloff(ae_s, bad)
    with pytest.raises(InputError, match="need more runs"):
        fit_ae_vs_drilling(join_drilloff(ae_s.head(3), steps))


def test_figures_draw(rng):
    import matplotlib
    matplotlib.use("Agg")
    from acoustic.figures import plot_energy_vs_rop, plot_spectrogram, plot_waveform_with_picks
    rec, _ = ae.simulate_ae_run(np.random.default_rng(3), 0.3, event_rate_per_s=60)
    res = analyse_run(rec)
    tr = rec.data[0]
    hits = res.hits[res.hits.row == 0]
    fig = plot_waveform_with_picks(tr, hits, threshold_v=0.01)
    assert len(fig.axes[0].lines) >= 1 + 2 * len(hits)
    assert plot_spectrogram(tr).axes[0].get_ylabel() == "frequency [kHz]"
    ae_s, steps, _, _ = _tables(rng)
    fig = plot_energy_vs_rop(join_drilloff(ae_s, steps))
    assert len(fig.axes[0].lines) == 3


@pytest.fixture(scope="module")
def mseed(tmp_path_factory):
    from labdata.io import write_ae
    rec, _ = ae.simulate_ae_run(np.random.default_rng(21), 0.5, event_rate_per_s=40,
                                run="run-21")
    path = tmp_path_factory.mktemp("ae") / "21_run-21.mseed"
    write_ae(rec, path)
    return path, rec


def test_cli_json(mseed, capsys):
    from reports.cli import main
    path, rec = mseed
    assert main(["acoustic", str(path), "--json", "--hits"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["acoustic_version"] == 1
    (run,) = out["runs"]
    ref = analyse_run(rec)
    assert run["run"] == "run-21"
    assert run["summary"]["events"] == ref.summary["events"]
    assert run["summary"]["hits"] == len(run["hits"]) == len(ref.hits)
    assert run["summary"]["mean_energy_V2s"] == pytest.approx(ref.summary["mean_energy_V2s"])
    assert {"energy_V2s", "arrival_ns", "amplitude_dB"} <= set(run["hits"][0])


def test_cli_text_and_errors(mseed, tmp_path, capsys):
    from reports.cli import main
    path, _ = mseed
    assert main(["acoustic", str(path)]) == 0
    text = capsys.readouterr().out
    assert "run-21" in text and "rate_1/s" in text
    assert main(["acoustic", str(tmp_path / "missing.mseed")]) == 2
    assert "missing.mseed" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["acoustic", str(empty)]) == 2
    assert "no AE record in this folder" in capsys.readouterr().err


@pytest.mark.slow
def test_thesis_campaign_reproduces_the_thesis_trends():
    """The thesis analysis end to end on the virtual campaign (15 runs): energy rises with
    WOB and ROP; rigid has the highest mean energy and the lowest event rate."""
    from labdata.virtuallab.drilloff import plan_lab_runs
    runs = plan_lab_runs("thesis")
    out = ae.generate_ae_campaign(runs, np.random.default_rng(0))
    table = summary_table([analyse_run(rec) for rec, _ in out])
    j = join_drilloff(table, pd.DataFrame(runs)[["run", "compliance", "wob_kN",
                                                 "rop_m_per_h"]])
    f_w = fit_ae_vs_drilling(j, energy_formula="np.log(mean_energy_V2s) ~ wob_kN").energy
    assert f_w.params["wob_kN"] > 0 and f_w.pvalues["wob_kN"] < 0.05
    f = fit_ae_vs_drilling(j, energy_formula="np.log(mean_energy_V2s) ~ np.log(wob_kN) + "
                                             "np.log(rop_m_per_h) + C(compliance)").energy
    # ROP grows with WOB in the run plan: the joint effect is fixed, not each one apart
    assert f.f_test("np.log(wob_kN) = 0, np.log(rop_m_per_h) = 0").pvalue < 0.01
    assert f.params["np.log(wob_kN)"] + f.params["np.log(rop_m_per_h)"] > 0
    f_r = fit_ae_vs_drilling(j, energy_formula="np.log(mean_energy_V2s) ~ "
                                               "np.log(rop_m_per_h) + C(compliance)").energy
    assert f_r.params["np.log(rop_m_per_h)"] > 0 and f_r.pvalues["np.log(rop_m_per_h)"] < 0.05
    # at equal WOB: rigid strongest, and sparsest (live rate: capped runs are censored)
    e = fit_ae_vs_drilling(j, energy_formula="np.log(mean_energy_V2s) ~ "
                              "C(compliance, Treatment('rigid')) + wob_kN").energy
    for c in ("medium", "strong"):
        assert e.params[f"C(compliance, Treatment('rigid'))[T.{c}]"] < 0
    r = fit_ae_vs_drilling(j, rate_formula="event_rate_live_per_s ~ "
                              "C(compliance, Treatment('rigid')) + wob_kN",
                           drop_censored=False).rate
    for c in ("medium", "strong"):
        assert r.params[f"C(compliance, Treatment('rigid'))[T.{c}]"] > 0


def test_join_by_time_counts_events_in_absolute_windows():
    import numpy as np
    import pandas as pd
    import pytest

    from acoustic.drilling import join_by_time
    from labdata.errors import InputError
    t0 = 1_401_699_600 * 10 ** 9
    ev = pd.DataFrame({"first_arrival_abs_ns": t0 + np.array([0, 5, 999_999_999, 10 ** 9,
                                                              2 * 10 ** 9 + 1]),
                       "energy_V2s": [1.0, 3.0, 5.0, 7.0, 9.0],
                       "noise": [False, False, False, False, True],
                       "clipped": [False, False, True, False, False]})
    steps = pd.DataFrame({"step": [0, 1, 2], "t_start_s": [0.0, 1.0, 2.0],
                          "t_end_s": [1.0, 2.0, 2.5]})
    out = join_by_time(ev, steps, steps_origin_ns=t0)
    # [0, 1 s): 0, 5 ns, 999,999,999 ns; [1, 2 s): 1 s; [2, 2.5 s): one noise event only
    assert out["ae_events"].tolist() == [3, 1, 0]
    assert out["ae_event_rate_per_s"].tolist() == [3.0, 1.0, 0.0]
    assert out["ae_mean_energy_V2s"].iloc[0] == 2.0          # the clipped one left out
    assert np.isnan(out["ae_mean_energy_V2s"].iloc[2])
    assert join_by_time(ev, steps, t0, exclude_noise=False)["ae_events"].tolist() == [3, 1, 1]
    with pytest.raises(InputError, match="steps_origin_ns"):
        join_by_time(ev, steps)
    with pytest.raises(InputError, match="first_arrival_abs_ns"):
        join_by_time(ev.drop(columns="first_arrival_abs_ns"), steps, t0)
