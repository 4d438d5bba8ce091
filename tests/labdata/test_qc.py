"""QC checks on synthetic records with known defects (and clean controls)."""
import numpy as np
import pandas as pd
import pytest
from obspy import Stream, Trace

from labdata import qc
from labdata.records import ActuatorRecord, AEHits, DrillOffLog, SieveResult

FS = 2000.0


def _act(f=7.0, amp=1.5, n=8000, q=5e-4, meta=None, x=None, t=None, force=None):
    t = np.arange(n) / FS if t is None else t
    if x is None:
        x = np.round(amp * np.sin(2 * np.pi * f * t) / q) * q  # DAQ quantisation
    if force is None:
        force = np.round((15 + 2 * np.sin(2 * np.pi * f * t + 0.3)) / 1e-3) * 1e-3
    m = {"frequency_hz": f, "amplitude_mm": amp, "sample_rate_hz": FS}
    m.update(meta or {})
    return ActuatorRecord(pd.DataFrame({"time_s": t, "displacement_mm": x, "force_kN": force}), m)


def codes(rec):
    return {f.code for f in qc.check(rec)}


@pytest.mark.parametrize("f", [4.5, 7.0, 14.0, 19.0])
def test_clean_quantised_sine_has_no_flags(f):
    assert qc.check(_act(f=f)) == []


def test_clipping_detected_with_fraction():
    rec = _act()
    x = np.clip(rec.data["displacement_mm"].to_numpy(), -1.3, 1.3)
    rec = _act(x=x)
    flags = [f for f in qc.check(rec) if f.code == "clipping"]
    assert {f.channel for f in flags} == {"displacement_mm"}
    # exact fraction of a sine above 1.3/1.5 on one side: acos(1.3/1.5) / pi
    expect = np.arccos(1.3 / 1.5) / np.pi
    assert flags[0].value == pytest.approx(expect, rel=0.05)


def test_time_not_monotonic_duplicated_and_gap():
    t = np.arange(8000) / FS
    t[100] = t[99]            # duplicate
    t[200], t[201] = t[201], t[200]  # swap -> one backwards step
    keep = np.ones(8000, bool)
    keep[5000:5010] = False   # dropout of 10 samples
    rec = _act(t=t)
    rec.data = rec.data[keep].reset_index(drop=True)
    flags = {f.code: f for f in qc.check(rec)}
    assert flags["time_duplicated"].value == 1
    assert flags["time_not_monotonic"].value == 1
    # 10 removed samples + the stamp t[100] overwritten by the duplicate
    assert flags["dropout"].value == pytest.approx(11)


def test_rate_jitter(rng):
    t = np.arange(8000) / FS + rng.normal(0, 0.05 / FS, 8000)   # std(dt) ~ 7 % of dt
    flags = {f.code: f for f in qc.check(_act(t=np.sort(t)))}
    assert flags["rate_jitter"].value == pytest.approx(0.05 * np.sqrt(2), rel=0.15)
    t2 = np.arange(8000) / FS + rng.normal(0, 0.001 / FS, 8000)
    assert "rate_jitter" not in codes(_act(t=t2))


def test_nan_run_and_zero_dropout():
    rec = _act()
    x = rec.data["displacement_mm"].to_numpy().copy()
    x[300:312] = np.nan
    f = rec.data["force_kN"].to_numpy().copy()
    f[1000:1020] = 0.0
    rec = _act(x=x, force=f)
    flags = {(fl.code, fl.channel): fl for fl in qc.check(rec)}
    assert flags[("nan_run", "displacement_mm")].value == 12
    assert "longest run 12" in flags[("nan_run", "displacement_mm")].message
    assert flags[("dropout", "force_kN")].value == 20


def test_drift_relative_to_amplitude():
    t = np.arange(8000) / FS
    f = 15 + 2 * np.sin(2 * np.pi * 7 * t) + 0.05 * t     # 0.2 kN over 4 s: 10 % of 2 kN
    flags = {fl.code: fl for fl in qc.check(_act(force=f))}
    assert flags["drift"].channel == "force_kN"
    assert flags["drift"].value == pytest.approx(0.2 / 2.0, rel=0.05)
    f2 = 15 + 2 * np.sin(2 * np.pi * 7 * t) + 0.01 * t    # 2 %: below the 5 % limit
    assert "drift" not in codes(_act(force=f2))


def test_commanded_vs_measured_motion():
    t = np.arange(8000) / FS
    rec = _act(x=1.2 * np.sin(2 * np.pi * 7.5 * t), meta={"frequency_hz": 7.0,
                                                           "amplitude_mm": 1.5})
    flags = {fl.code: fl for fl in qc.check(rec)}
    assert flags["frequency_mismatch"].value == pytest.approx(7.5, rel=1e-3)
    assert flags["amplitude_shortfall"].value == pytest.approx(1.2, rel=1e-3)
    over = _act(x=1.8 * np.sin(2 * np.pi * 7 * t))
    assert codes(over) == {"amplitude_overshoot"}


def test_measured_frequency_reference():
    t = np.arange(4000) / 1000.0
    assert qc.measured_frequency(np.sin(2 * np.pi * 17.3 * t), 1000.0) == pytest.approx(17.3,
                                                                                        rel=1e-3)


def test_short_record_motion_not_checked():
    assert codes(_act(n=200)) == {"motion_not_checked"}


def _sieve(total_factor, dry=50.0):
    m = np.array([5.0, 10.0, 15.0, 10.0, 10.0]) * total_factor
    return SieveResult(pd.DataFrame({"aperture_um": [2000.0, 850, 420, 75, 0],
                                     "retained_g": m}), {"dry_mass_g": dry})


def test_sieve_mass_loss_threshold():
    assert qc.check(_sieve(0.981)) == []          # 1.9 % lost: within 2 %
    flags = qc.check(_sieve(0.979))               # 2.1 % lost
    assert [f.code for f in flags] == ["sieve_mass_loss"]
    assert flags[0].value == pytest.approx(2.1, rel=1e-9)
    assert flags[0].severity == "error"
    assert [f.code for f in qc.check(_sieve(1.03))] == ["sieve_mass_gain"]


def test_sieve_negative_and_order_and_no_dry_mass():
    rec = SieveResult(pd.DataFrame({"aperture_um": [850.0, 2000, 0],
                                    "retained_g": [1.0, -0.5, 2.0]}), {})
    assert {f.code for f in qc.check(rec)} == {"sieve_negative_mass", "sieve_order",
                                               "sieve_no_dry_mass"}


def test_drilloff_clean_and_negative_wob():
    t = np.arange(100) * 0.5
    df = pd.DataFrame({"time_s": t, "depth_mm": 0.1 * t, "wob_kN": np.full(100, 2.0)})
    assert qc.check(DrillOffLog(df, {})) == []
    df.loc[3, "wob_kN"] = -0.09     # -4.5 % of 2 kN: noise-sized, no flag
    assert qc.check(DrillOffLog(df, {})) == []
    df.loc[0:9, "wob_kN"] = -0.2    # -10 % over 10 % of the log: an offset
    flags = qc.check(DrillOffLog(df, {}))
    assert [f.code for f in flags] == ["negative_wob"] and flags[0].value == -0.2
    assert "10 weight-on-bit value(s)" in flags[0].message


def _ae(rng, fs=10e6):
    trs = [Trace(rng.normal(0, 0.01, 256), header={"station": f"S{c}", "network": "AE",
                                                   "channel": "HHZ", "sampling_rate": fs})
           for c in (1, 2, 3, 4)]
    return AEHits(Stream(trs), {})


def test_ae_clean_zero_clipped_rate(rng):
    assert qc.check(_ae(rng)) == []
    rec = _ae(rng)
    rec.data[0].data[:] = 0
    rec.data[1].data[50] = -4.95
    flags = {(f.code, f.channel): f for f in qc.check(rec)}
    assert flags[("zero_channel", "AE.S1..HHZ")].severity == "error"
    assert ("clipping", "AE.S2..HHZ") in flags
    slow = {f.code: f for f in qc.check(_ae(rng, fs=5e6))}
    assert slow["sampling_rate"].value == 5e6


def _steps(drift, rng):
    """Two held steps (1 kN, 3 kN) with a linear drift of ``drift`` x level over each step,
    a contact overshoot and load-cell spikes."""
    t = np.arange(2000) * 0.05
    w = np.zeros_like(t)
    for a, b, level in ((200, 1000, 1.0), (1000, 1900, 3.0)):
        ramp = (t[a:b] - t[a]) / (t[b - 1] - t[a])
        w[a:b] = level * (1 + drift * ramp)
        w[a:a + 10] += 0.3 * level
    w += rng.normal(0, 0.01, t.size)
    w[rng.choice(t.size, 4, replace=False)] += 2.0  # 0.2 %: below the spike limit
    return pd.DataFrame({"time_s": t, "depth_mm": 0.01 * t, "wob_kN": w})


def test_wob_steps_found(rng):
    steps = qc.wob_steps(_steps(0.0, rng)["wob_kN"].to_numpy())
    assert len(steps) == 2
    assert abs(steps[0][0] - 200) <= 25 and abs(steps[1][1] - 1900) <= 25


def test_wob_drift_within_steps(rng):
    assert qc.check(DrillOffLog(_steps(0.015, rng), {})) == []
    flags = qc.check(DrillOffLog(_steps(0.10, rng), {}))
    assert [f.code for f in flags] == ["wob_drift", "wob_drift"]
    # drift over the analysed 85 % of the step, relative to the median (mid-step) level
    expect = 0.10 * 0.85 / (1 + 0.10 * (0.15 + 0.85 / 2))
    for f in flags:
        assert f.value == pytest.approx(expect, rel=0.1)


def test_spikes(rng):
    t = np.arange(5000) * 0.01
    w = 2 + rng.normal(0, 0.01, t.size)
    df = pd.DataFrame({"time_s": t, "depth_mm": 0.01 * t, "wob_kN": w.copy()})
    df.loc[rng.choice(5000, 5, replace=False), "wob_kN"] += 1.0   # 0.1 %: tolerated
    assert qc.check(DrillOffLog(df, {})) == []
    idx = rng.choice(5000, 50, replace=False)                     # 1 %
    df.loc[idx, "wob_kN"] -= 1.5
    flags = qc.check(DrillOffLog(df, {}))
    assert [f.code for f in flags] == ["spikes"]  # negative spikes are not an offset
    assert flags[0].value == pytest.approx(55 / 5000, rel=0.05)


def test_require_ok():
    from labdata.errors import QCError
    good = _sieve(1.0)
    good.qc.extend(qc.check(good))
    assert qc.require_ok(good) is good
    bad = _sieve(0.9)
    bad.source = "s.csv"
    bad.qc.extend(qc.check(bad))
    with pytest.raises(QCError, match=r"s\.csv: 1 QC flag\(s\) of severity >= error: "
                                      r"sieve_mass_loss \(retained_g\): .* 10 % lost"):
        qc.require_ok(bad)
    with pytest.raises(ValueError, match=r"severity 'fatal' not in"):
        qc.require_ok(good, "fatal")


# ---------------------------------------------------------------------------
# Drill-off: measured vs rated rpm, and a saturated WOB channel, on virtual-lab logs
# ---------------------------------------------------------------------------
def _vlab_logs(seeds, effects=frozenset()):
    from labdata.virtuallab import drilloff as vd
    for seed in seeds:
        for run in vd.plan_lab_runs("small") + vd.plan_field_runs("small"):
            rec, _ = vd.simulate_drilloff_log(run, np.random.default_rng(seed), effects)
            yield seed, run, rec


@pytest.mark.parametrize("effects", [frozenset(), frozenset({"rpm_sag"})])
def test_rpm_and_wob_clipping_silent_on_clean_virtual_logs(effects):
    """Six seeds of the lab and field plans (the 20 % rpm sag included): no false alarm."""
    for seed, run, rec in _vlab_logs(range(6), effects):
        flags = [f for f in qc.check(rec) if f.code == "rpm_vs_rated" or
                 (f.code == "clipping" and f.channel == "wob_kN")]
        assert flags == [], (seed, run["run"], flags)


def test_rpm_far_from_rated_is_flagged_with_the_numbers():
    """A log rated 300 rpm that runs at 590: the flag gives the median and the ratio."""
    (_, run, rec), = list(_vlab_logs([1]))[:1]
    data = rec.data.copy()
    data["rpm"] = data["rpm"] * 590.0 / 300.0
    flag, = [f for f in qc.check(DrillOffLog(data, rec.meta)) if f.code == "rpm_vs_rated"]
    rotating = data["rpm"][data["rpm"] > 0.05 * 300]
    med = float(np.median(rotating.dropna()))
    assert flag.severity == "warning" and flag.channel == "rpm"
    assert flag.value == pytest.approx(med, rel=1e-12)
    assert f"{med:.4g} rpm" in flag.message and "rated_rpm 300 rpm" in flag.message
    assert f"{100 * (med / 300 - 1):+.3g} %" in flag.message
    # a correct rated speed clears it; a missing one is no finding
    meta = dict(rec.meta, rated_rpm=590.0)
    assert "rpm_vs_rated" not in codes(DrillOffLog(data, meta))
    assert "rpm_vs_rated" not in codes(DrillOffLog(data, {k: v for k, v in rec.meta.items()
                                                          if k != "rated_rpm"}))


@pytest.mark.parametrize("plan, fraction", [("lab", 0.9), ("field", 0.9), ("field", 0.7)])
def test_wob_saturated_over_whole_steps_is_clipping(plan, fraction):
    """A load cell that saturates: the virtual log's WOB cut flat at a limit below the
    top step (field 0.7: the top two steps) gets a clipping flag on wob_kN (the
    actuator's flat-top logic)."""
    logs = [(r, rec) for _, r, rec in _vlab_logs([2]) if r["setting"] == plan]
    run, rec = logs[0]
    data = rec.data.copy()
    limit = fraction * max(run["wob_steps_kN"])
    data["wob_kN"] = np.minimum(data["wob_kN"], limit)
    flags = [f for f in qc.check(DrillOffLog(data, rec.meta))
             if f.code == "clipping" and f.channel == "wob_kN"]
    assert len(flags) == 1 and f"max value {limit:.6g}" in flags[0].message
    at_limit = float((data["wob_kN"] == limit).mean())
    assert flags[0].value == pytest.approx(at_limit, abs=0.02)
    # the same log uncut: silent
    assert not [f for f in qc.check(rec) if f.code == "clipping" and f.channel == "wob_kN"]


def test_wob_clipping_ignores_a_flat_synthetic_channel():
    t = np.arange(200) * 0.5
    w = np.full(200, 2.0)
    w[3] = -0.09
    assert qc.check_wob_clipping(w) == []
    w[100:] = np.minimum(np.linspace(2.0, 4.0, 100), 3.0)  # a ramp that hits 3 kN
    assert len(qc.check_wob_clipping(w)) == 1


def test_depth_indexed_log_gets_the_checks_without_a_clock():
    z = 1e6 + 152.4 * np.arange(300)
    rng = np.random.default_rng(4)
    df = pd.DataFrame({"depth_mm": z, "wob_kN": 50 + rng.normal(0, 1, 300),
                       "rpm": 150 + rng.normal(0, 1, 300)})
    flags = qc.check(DrillOffLog(df, {"rated_rpm": 300.0}))
    assert [f.code for f in flags] == ["rpm_vs_rated"]
