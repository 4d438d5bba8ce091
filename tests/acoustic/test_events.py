"""Events, event rates and b-values."""
import numpy as np
import pandas as pd
import pytest
from obspy import UTCDateTime

from acoustic.bvalue import aki_utsu_bvalue, amplitude_distribution, magnitude_from_db
from acoustic.events import associate, event_rate, sliding_event_rate
from labdata.errors import InputError


def _hits(rows):
    df = pd.DataFrame(rows, columns=["channel", "arrival_ns", "amplitude_dB"])
    df["amplitude_V"] = 1e-6 * 10 ** (df["amplitude_dB"] / 20)
    df["energy_V2s"] = df["amplitude_V"] ** 2
    df["clipped"] = False
    return df


def test_first_arrival_and_time_differences_are_exact_ns():
    h = _hits([("S2", 1_000_000, 80), ("S1", 1_008_300, 75), ("S3", 1_021_700, 70),
               ("S4", 1_040_100, 65), ("S1", 5_000_000, 70), ("S3", 5_000_900, 68)])
    ev = associate(h, 60e-6, min_channels=2)
    assert len(ev) == 2
    e0 = ev.iloc[0]
    assert e0.first_channel == "S2" and e0.n_channels == 4
    assert e0["dt_S1_s"] == pytest.approx(8.3e-6, abs=1e-15)
    assert e0["dt_S4_s"] == pytest.approx(40.1e-6, abs=1e-15)
    assert e0.energy_V2s == pytest.approx(h.energy_V2s[0])          # first-arrival hit
    assert e0.amplitude_dB == 80
    assert np.isnan(ev.iloc[1]["dt_S2_s"])
    assert h["event"].tolist() == [0, 0, 0, 0, 1, 1]


def test_retrigger_is_neither_member_nor_first_arrival():
    # S2 arrives first, S2 re-triggers 30 us later (coda after the lockout), S1 at 8 us.
    # A coincidence scan that re-opened the window at the re-trigger would report a second
    # event "first seen" on S2; here the re-trigger is marked and dropped.
    h = _hits([("S2", 0, 80), ("S1", 8_000, 76), ("S2", 30_000, 60), ("S3", 45_000, 70),
               ("S4", 95_000, 62)])
    ev = associate(h, 60e-6, min_channels=2)
    assert len(ev) == 1
    assert ev.first_channel.iloc[0] == "S2" and ev.n_channels.iloc[0] == 3
    assert h["retrigger"].tolist() == [False, False, True, False, False]
    assert h["event"].tolist() == [0, 0, -1, 0, -1]       # S4 beyond the window, alone


def test_absolute_epochs_quantise_but_run_relative_ns_do_not():
    # Float seconds near 2026 resolve 2**-22 s = 0.24 us: time differences of 0.1 us vanish.
    t0 = UTCDateTime(2026, 12, 13, 12, 0, 0).timestamp
    assert np.spacing(t0) == pytest.approx(2.38e-7, rel=0.01)
    assert (t0 + 1e-7) - t0 in (0.0, np.spacing(t0))
    h = _hits([("S1", 0, 70), ("S2", 100, 70)])           # 0.1 us apart, run-relative ns
    ev = associate(h, 60e-6)
    assert ev["dt_S2_s"].iloc[0] == pytest.approx(1e-7, abs=1e-18)


def test_min_channels_and_errors():
    h = _hits([("S1", 0, 70), ("S1", 1_000_000, 70)])
    assert len(associate(h, 60e-6, min_channels=2)) == 0
    assert len(associate(h.copy(), 60e-6, min_channels=1)) == 2
    with pytest.raises(InputError, match="window_s"):
        associate(h, 0.0)
    with pytest.raises(InputError, match="min_channels"):
        associate(h, 1e-5, min_channels=0)


def test_event_rate_and_censoring():
    ev = pd.DataFrame({"first_arrival_s": np.linspace(0.05, 3.95, 40)})
    r = event_rate(ev, (0.0, 4.0))
    assert r["rate_per_s"] == 10.0 and not r["censored"]
    # the DAQ stopped recording at 2 s (cap): 20 events seen in [0, 2), 20 over [0, 4)
    cut = ev[ev.first_arrival_s < 2.0]
    r = event_rate(cut, (0.0, 4.0), capped=True, last_record_end_s=2.0)
    assert r["censored"] and r["rate_per_s"] == 5.0 and r["live_rate_per_s"] == 10.0
    with pytest.raises(InputError, match="drilling window"):
        event_rate(ev, (3.0, 1.0))


def test_sliding_event_rate_counts():
    ev = pd.DataFrame({"first_arrival_s": [0.1, 0.2, 0.6, 1.1, 1.9]})
    s = sliding_event_rate(ev, (0.0, 2.0), width_s=1.0, step_s=0.5)
    assert s.t_start_s.tolist() == [0.0, 0.5, 1.0]
    assert s.events.tolist() == [3, 2, 2]
    assert s.rate_per_s.tolist() == [3.0, 2.0, 2.0]
    with pytest.raises(InputError, match="sliding window"):
        sliding_event_rate(ev, (0, 2), width_s=0)


def test_aki_utsu_hand_computed():
    m = np.array([3.0, 3.1, 3.5, 2.5])          # 2.5 is below mc and ignored
    r = aki_utsu_bvalue(m, 3.0)
    mean = (3.0 + 3.1 + 3.5) / 3
    assert r.n == 3
    assert r.b == pytest.approx(np.log10(np.e) / (mean - 3.0))
    var = np.sum((m[:3] - mean) ** 2) / (3 * 2)
    assert r.b_error == pytest.approx(2.30 * r.b ** 2 * np.sqrt(var))
    assert r.b_error_aki == pytest.approx(r.b / np.sqrt(3))
    # bin correction: magnitudes read to 0.1 -> mc - 0.05
    assert aki_utsu_bvalue(m, 3.0, 0.1).b == pytest.approx(np.log10(np.e) / (mean - 2.95))
    with pytest.raises(InputError, match="need at least 2"):
        aki_utsu_bvalue([3.0], 3.0)
    with pytest.raises(InputError, match="all magnitudes equal"):
        aki_utsu_bvalue([3.0, 3.0], 3.0)


def test_aki_utsu_recovers_b_of_gutenberg_richter_amplitudes(rng):
    # dB amplitudes with log10 N(>=A) = a - b A/20, b = 1.3, above 45 dB
    b = 1.3
    m = 45 / 20 + rng.exponential(1 / (b * np.log(10)), 3000)
    db = 20 * m
    r = aki_utsu_bvalue(magnitude_from_db(db), 45 / 20)
    assert abs(r.b - b) < 3 * r.b_error
    assert r.b_error == pytest.approx(b / np.sqrt(3000), rel=0.1)
    edges, cum = amplitude_distribution(db, 1.0)
    assert cum[0] == 3000 and np.all(np.diff(cum) <= 0)


def _two_channel_retrigger(rng):
    # S1: burst at 1000 us and its re-trigger at 1035 us; S3 (far sensor) at 1040 us.
    fs = 1e7
    x = rng.normal(0, 1e-4, (2, 20000))
    for row, i0, n in ((0, 10000, 100), (0, 10350, 100), (1, 10400, 200)):
        x[row, i0:i0 + n] += 1e-2 * np.sin(2 * np.pi * 150e3 * np.arange(n) / fs)
    return x, ["AE.S1..HHZ", "AE.S3..HHZ"], fs


def test_obspy_coincidence_retrigger_pitfall_and_its_fix(rng):
    from acoustic.events import coincidence_events
    x, ids, fs = _two_channel_retrigger(rng)
    kw = dict(sta_s=2e-6, lta_s=500e-6, on=4, off=1.5)
    bad = coincidence_events(x, ids, [0, 0], fs, off_extension_s=0.0, **kw)
    good = coincidence_events(x, ids, [0, 0], fs, off_extension_s=60e-6, **kw)
    # without an off-extension covering the 40 us travel time, S1's first trigger ends
    # before S3 triggers; the re-trigger 35 us later is reported as the first arrival
    assert len(bad) == 1 and bad.first_arrival_ns.iloc[0] > 1_030_000
    assert len(good) == 1 and 1_000_000 <= good.first_arrival_ns.iloc[0] < 1_002_000


def test_obspy_coincidence_quantises_absolute_epochs(rng):
    from acoustic.events import coincidence_events
    x, ids, fs = _two_channel_retrigger(rng)
    kw = dict(sta_s=2e-6, lta_s=500e-6, on=4, off=1.5, off_extension_s=60e-6)
    rel = coincidence_events(x, ids, [0, 0], fs, **kw)
    epoch = UTCDateTime(2026, 12, 13, 12, 0, 0).ns + 123_456_700   # on the 100 ns grid
    ab = coincidence_events(x, ids, [0, 0], fs, epoch_ns=epoch, **kw)
    assert rel.first_arrival_ns.iloc[0] % 100 == 0                 # a sample time, exact
    err = ab.first_arrival_ns.iloc[0] - rel.first_arrival_ns.iloc[0]
    assert err != 0 and abs(err) <= 120                            # float seconds: 0.24 us


def test_obspy_coincidence_agrees_with_the_hit_table_on_a_continuous_run():
    from acoustic.analysis import analyse_run
    from acoustic.conditioning import condition_stack
    from acoustic.events import coincidence_events
    from acoustic.stack import stack_stream
    from labdata.virtuallab import ae
    d = ae.simulate_ae_continuous(np.random.default_rng(31), 0.1, event_rate_per_s=300)
    rec = d["continuous"][0]
    ours = analyse_run(rec).events
    st = stack_stream(rec)
    det = condition_stack(st, 20.0)
    obs = coincidence_events(det.data, st.ids, st.start_ns, st.sampling_rate_hz)
    assert abs(len(obs) - len(ours)) <= 0.1 * len(ours)
    t = ours.first_arrival_ns.to_numpy()
    near = [np.min(np.abs(t - v)) for v in obs.first_arrival_ns]
    # STA/LTA triggers a few us after the AIC onset; the same events
    assert np.mean(np.array(near) <= 20_000) >= 0.9
