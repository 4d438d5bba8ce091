"""The virtual lab's AE generator: DAQ behaviour, exact times, truth, campaign trends."""
import numpy as np
import pandas as pd
import pytest

from labdata.errors import InputError
from labdata.virtuallab import ae


@pytest.fixture(scope="module")
def run():
    return ae.simulate_ae_run(np.random.default_rng(11), 3.0, event_rate_per_s=30)


def test_records_follow_the_lab_daq(run):
    rec, truth = run
    st = rec.data
    assert len(st) % 4 == 0 and len(st) > 0
    assert {tr.stats.npts for tr in st} == {16384}
    assert {tr.stats.sampling_rate for tr in st} == {10e6}
    assert {tr.id for tr in st} == {f"AE.S{i}..HHZ" for i in range(1, 5)}
    assert rec.meta["gain_db"] == 20 and rec.meta["trigger_v"] == 0.05
    assert rec.meta["pretrigger_samples"] == 4096
    # Without rig noise (whose low-frequency swing adds to the bursts) the trigger channel
    # first crosses 0.05 V at the end of the pre-trigger samples; noise (2 mV) may tip the
    # crossing a few samples early, or an earlier weak burst in the pre-trigger window.
    quiet, _ = ae.simulate_ae_run(np.random.default_rng(12), 2.0, event_rate_per_s=30,
                                  rig_rate_per_s=0.0)
    firsts = np.array([int(np.flatnonzero(np.abs(tr.data) >= 0.05)[0])
                       for tr in quiet.data.select(station="S1")])
    # (the sampled burst may reach the level one sample after the continuous-time crossing)
    assert np.mean(np.abs(firsts - 4096) <= 3) >= 0.75
    assert np.all(firsts <= 4096 + 2)


def test_exact_record_times_in_stats_and_sidecar(run):
    rec, _ = run
    starts = rec.meta["record_start_ns"]
    assert len(starts) == len(rec.data)
    for tr, ns in zip(rec.data, starts):
        assert tr.stats.ae.record_start_ns == ns
        assert tr.stats.starttime.ns == ns
        # the DAQ clock: every record starts on the 100 ns sample grid from the run start
        assert (ns - rec.meta["run_start_ns"]) % 100 == 0
        assert tr.stats.ae.run_time_ns == ns - rec.meta["run_start_ns"]


def test_truth_energy_is_the_integral_of_the_noise_free_burst():
    # Independent check of the closed form on a 1 ns grid (rectangle rule).
    t = np.arange(0.0, 2e-3, 1e-9)
    for args in [(3e-3, 1.2e5, 8e-6, 6e-5, 0.4, 0.3), (1e-2, 2.4e5, 2e-5, 1.4e-4, 2.2, 0.0)]:
        w = ae.burst_waveform(t, *args[:5], onset_fraction=args[5])
        assert ae.burst_energy(*args[:5], onset_fraction=args[5]) == pytest.approx(
            np.sum(w * w) * 1e-9, rel=2e-5)


def test_travel_time_offsets_follow_geometry(run):
    _, truth = run
    a = pd.DataFrame(truth["arrivals"])
    b = truth["bursts"]
    k = int(a["burst"].iloc[0])
    src = np.array([b["x_mm"][k], b["y_mm"][k], b["z_mm"][k]])
    got = a[a["burst"] == k].set_index("channel")["arrival_ns"]
    for ch, pos in ae.SENSOR_POSITIONS_MM.items():
        r_m = np.linalg.norm(src - np.array(pos)) * 1e-3
        assert got[ae.trace_id(ch)] == pytest.approx(b["time_ns"][k] + r_m / 4000.0 * 1e9,
                                                     abs=1e-3)


def test_cap_limits_records_per_channel():
    rec, truth = ae.simulate_ae_run(np.random.default_rng(2), 2.0, event_rate_per_s=200,
                                    max_records=12)
    assert truth["capped"]
    assert all(n == 12 for n in truth["n_records_per_channel"].values())
    assert rec.meta["max_records_per_channel"] == 12


def test_seeded_and_deterministic():
    a, ta = ae.simulate_ae_run(np.random.default_rng(5), 0.5)
    b, tb = ae.simulate_ae_run(np.random.default_rng(5), 0.5)
    assert len(a.data) == len(b.data)
    for x, y in zip(a.data, b.data):
        np.testing.assert_array_equal(x.data, y.data)
    assert ta["bursts"]["time_ns"] == tb["bursts"]["time_ns"]


def test_triggered_and_continuous_share_the_sources():
    d = ae.simulate_ae_continuous(np.random.default_rng(4), 0.02, event_rate_per_s=300)
    cont, ct = d["continuous"]
    trig, tt = d["triggered"]
    assert len(cont.data) == 4 and cont.data[0].stats.npts == 200_000
    assert ct["bursts"]["time_ns"] == tt["bursts"]["time_ns"]


def test_bad_arguments_are_refused():
    with pytest.raises(InputError, match="duration_s"):
        ae.draw_source_process(np.random.default_rng(0), -1.0)
    src = ae.draw_source_process(np.random.default_rng(0), 0.01)
    with pytest.raises(InputError, match="trigger"):
        ae.record_triggered(src, np.random.default_rng(0), trigger="sometimes")


def test_effects_are_declared_and_change_the_data():
    assert set(ae.EFFECTS) == {"ae_dead_channel", "ae_clipping", "ae_sensor_resonance"}
    rec, _ = ae.simulate_ae_run(np.random.default_rng(1), 0.5,
                                effects=frozenset({"ae_dead_channel"}))
    assert all(np.all(tr.data == 0) for tr in rec.data.select(station="S4"))


def test_campaign_trends_energy_rises_rigid_strongest_and_sparsest():
    from labdata.virtuallab.drilloff import plan_lab_runs
    import statsmodels.formula.api as smf
    runs = plan_lab_runs("thesis")
    # The trends are properties of the source model: check them on the model's truth
    # (analysis of the records is tested in tests/acoustic).
    rows = []
    rng = np.random.default_rng(0)
    for run in runs:
        m = ae._run_model(run)
        src = ae.draw_source_process(rng, m["duration_s"],
                                     event_rate_per_s=m["event_rate_per_s"],
                                     min_amplitude_db=72.0 + m["amplitude_shift_db"])
        e = ae.burst_energy(src.amplitude_v, src.frequency_hz, src.rise_s, src.decay_s,
                            src.phase_rad)
        rows.append({"compliance": run["compliance"], "wob_kN": run["wob_kN"],
                     "rop_m_per_h": run["rop_m_per_h"], "energy": float(np.mean(e)),
                     "median_energy": float(np.median(e)), "shift": m["amplitude_shift_db"],
                     "rate": m["event_rate_per_s"]})
    df = pd.DataFrame(rows)
    fit = smf.ols("np.log(energy) ~ wob_kN", data=df).fit()
    assert fit.params["wob_kN"] > 0 and fit.pvalues["wob_kN"] < 0.01
    # at a given setting energy rises with WOB and ROP (collinear in the run plan: ROP grows
    # with WOB, so 15 runs fix their joint effect, not each one apart)
    fit = smf.ols("np.log(energy) ~ np.log(wob_kN) + np.log(rop_m_per_h) + C(compliance)",
                  data=df).fit()
    assert fit.f_test("np.log(wob_kN) = 0, np.log(rop_m_per_h) = 0").pvalue < 0.01
    assert fit.params["np.log(wob_kN)"] + fit.params["np.log(rop_m_per_h)"] > 0
    # At equal WOB the model gives rigid the strongest sources and the lowest rate ...
    by = df.groupby(["wob_kN", "compliance"])[["shift", "rate"]].first().unstack()
    assert (by["shift"]["rigid"] > by["shift"][["medium", "strong"]].max(axis=1)).all()
    assert (by["rate"]["rigid"] < by["rate"][["medium", "strong"]].min(axis=1)).all()
    # ... and the drawn bursts show it (medians: the mean of a heavy tail is noisy).
    med = df.groupby("compliance")["median_energy"].median()
    assert med["rigid"] > max(med["medium"], med["strong"])


def test_generate_ae_campaign_small():
    from labdata.virtuallab.drilloff import plan_lab_runs
    out = ae.generate_ae_campaign(plan_lab_runs("small"), np.random.default_rng(3))
    assert len(out) == 3
    for (rec, truth), run in zip(out, plan_lab_runs("small")):
        assert rec.meta["run"] == run["run"]
        assert truth["model"]["compliance"] == run["compliance"]
        assert "arrivals" not in truth
        import json
        json.dumps(truth)   # JSON-able


def test_electrical_transients_reach_every_channel_at_the_same_sample():
    import numpy as np
    from labdata.virtuallab import ae
    rec, truth = ae.simulate_ae_run(np.random.default_rng(7), 1.0, event_rate_per_s=0.0,
                                    rig_rate_per_s=0.0, noise_rms_v=1e-9,
                                    electrical_rate_per_s=20)
    et = truth["electrical_time_ns"]
    assert len(et) >= 10 and all(t % 100 == 0 for t in et)
    lo, hi = 0.05, 2.0
    assert all(lo <= a <= hi for a in truth["electrical_amplitude_v"])
    st = rec.data
    assert len(st) >= 4 * 5
    for k in range(0, len(st), 4):          # the four channels of one trigger: identical
        for j in range(1, 4):
            np.testing.assert_array_equal(st[k].data, st[k + j].data)
    # the spike's first sample: A exp(0) on the ADC grid
    x = st[0].data
    i = int(np.flatnonzero(np.abs(x) > 1e-3)[0])
    t0 = st[0].stats.ae.run_time_ns + i * 100
    assert t0 in et


def test_switching_the_transients_on_leaves_the_bursts_unchanged():
    import numpy as np
    from labdata.virtuallab import ae
    a = ae.draw_source_process(np.random.default_rng(3), 2.0)
    b = ae.draw_source_process(np.random.default_rng(3), 2.0, electrical_rate_per_s=30)
    np.testing.assert_array_equal(a.time_ns, b.time_ns)
    np.testing.assert_array_equal(a.amplitude_v, b.amplitude_v)
    assert a.elec_time_ns.size == 0 and b.elec_time_ns.size > 20


def test_variable_length_records_end_a_tail_after_the_last_trigger_level_sample():
    import numpy as np
    from labdata.virtuallab import ae
    rec, _ = ae.simulate_ae_run(np.random.default_rng(9), 1.0, event_rate_per_s=30,
                                rig_rate_per_s=0.0, noise_rms_v=1e-9, variable_length=True)
    n = np.array([tr.stats.npts for tr in rec.data])
    assert n.min() >= ae.MIN_RECORD_SAMPLES and n.max() <= ae.RECORD_SAMPLES
    assert len(set(n.tolist())) > 5
    for tr in rec.data:
        loud = np.flatnonzero(np.abs(tr.data) >= ae.TRIGGER_V)
        m = tr.stats.npts
        if loud.size and m < ae.RECORD_SAMPLES and m > ae.MIN_RECORD_SAMPLES:
            # +-1: the ADC rounding can move the boundary sample across the level
            assert abs(m - (loud[-1] + ae.HIT_TAIL_SAMPLES)) <= 1
