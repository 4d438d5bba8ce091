"""Source location from picks against exact synthetic arrivals."""
from __future__ import annotations

import numpy as np
import pytest

from acoustic.location import locate, travel_times_s
from labdata.errors import InputError

V = 4000.0
# 8 sensors on a 0.3 m box around the source region
POS = {f"S{i}": np.array(p, float) for i, p in enumerate(
    [(0, 0, 0), (0.3, 0, 0), (0, 0.3, 0), (0, 0, 0.3), (0.3, 0.3, 0), (0.3, 0, 0.3),
     (0, 0.3, 0.3), (0.3, 0.3, 0.3)])}


def _picks(src, t0=1e-3, noise=0.0, rng=None):
    t = t0 + travel_times_s(src, list(POS.values()), V)
    if noise:
        t = t + rng.normal(0, noise, t.size)
    return dict(zip(POS, t))


def test_exact_picks_give_the_source_in_3d_2d_and_1d():
    src = np.array([0.11, 0.17, 0.23])
    loc = locate(_picks(src), POS, V, loss="linear")
    np.testing.assert_allclose(loc.xyz_m, src, atol=1e-7)
    assert loc.origin_s == pytest.approx(1e-3, abs=1e-10)
    assert loc.residual_rms_s < 1e-10 and not loc.outliers
    plane = np.array([0.11, 0.17, 0.0])
    loc = locate(_picks(plane), POS, V, free=(True, True, False))
    np.testing.assert_allclose(loc.xyz_m, plane, atol=1e-7)
    assert np.isnan(loc.uncertainty_m[2])
    line = np.array([0.21, 0.0, 0.0])
    loc = locate(_picks(line), POS, V, free=(True, False, False))
    assert loc.xyz_m[0] == pytest.approx(0.21, abs=1e-7)


def test_one_s_wave_pick_does_not_drag_the_robust_solution():
    src = np.array([0.11, 0.17, 0.23])
    p = _picks(src)
    p["S3"] += 50e-6                                  # an S wave taken for the P
    loc = locate(p, POS, V)
    assert np.linalg.norm(loc.xyz_m - src) < 1e-3
    assert loc.outliers == ["S3"]
    plain = locate(p, POS, V, loss="linear")
    assert np.linalg.norm(plain.xyz_m - src) > 3 * np.linalg.norm(loc.xyz_m - src)


def test_the_uncertainty_is_the_scatter_of_repeated_noisy_solutions():
    rng = np.random.default_rng(3)
    src = np.array([0.11, 0.17, 0.23])
    sols, ses = [], []
    for _ in range(120):
        loc = locate(_picks(src, noise=0.2e-6, rng=rng), POS, V, loss="linear", n_grid=9)
        sols.append(loc.xyz_m)
        ses.append(loc.uncertainty_m)
    spread = np.std(sols, axis=0)
    np.testing.assert_allclose(np.median(ses, axis=0), spread, rtol=0.3)


def test_bad_input_is_refused_with_the_reason():
    p = _picks(np.array([0.1, 0.1, 0.1]))
    with pytest.raises(InputError, match="need at least 5"):
        locate({k: p[k] for k in list(p)[:4]}, POS, V)
    with pytest.raises(InputError, match="no sensor coordinates for X9"):
        locate(p | {"X9": 1e-3}, POS, V)
    with pytest.raises(InputError, match="wave_speed_m_s"):
        locate(p, POS, -1.0)


def test_the_pipeline_locates_virtual_lab_events_against_the_true_sources():
    """Four sensors on the cylinder, the bit face as the search box (side-car)."""
    import pandas as pd

    from acoustic.analysis import analyse_run
    from labdata.virtuallab import ae
    rec, truth = ae.simulate_ae_run(np.random.default_rng(3), 3.0, event_rate_per_s=30)
    res = analyse_run(rec)
    e = res.events
    assert res.summary["located_events"] == int(np.isfinite(e.x_m).sum()) >= 20
    b, a = truth["bursts"], pd.DataFrame(truth["arrivals"])
    xyz = np.c_[b["x_mm"], b["y_mm"], b["z_mm"]] * 1e-3
    err = []
    for _, ev in e[np.isfinite(e.x_m)].iterrows():
        aa = a[a.channel == ev.first_channel]
        j = int(np.argmin(np.abs(aa.arrival_ns - ev.first_arrival_ns)))
        if abs(aa.arrival_ns.iloc[j] - ev.first_arrival_ns) < 20_000:
            err.append(np.linalg.norm([ev.x_m, ev.y_m, ev.z_m] - xyz[aa.burst.iloc[j]]))
    assert len(err) >= 20
    # picks within ~2 us at 4000 m/s: a few mm
    assert np.median(err) < 0.005 and np.percentile(err, 90) < 0.010
    # without a wave speed nothing is located
    meta = {k: v for k, v in rec.meta.items() if k != "wave_speed_m_s"}
    assert analyse_run(rec.data, meta).summary["located_events"] == 0


def test_locate_many_solves_every_row_and_leaves_short_rows_unlocated():
    from acoustic.location import locate_many
    p = np.array(list(POS.values()))
    rng = np.random.default_rng(1)
    src = rng.uniform(0.05, 0.25, (40, 3))
    t = 1e-3 + np.linalg.norm(src[:, None, :] - p[None], axis=2) / V
    t[5, 3:] = np.nan                                  # 3 picks: not located
    t[6, 5:] = np.nan                                  # 5 picks: located
    r = locate_many(t, p, V, n_grid=9)
    good = np.ones(40, bool)
    good[5] = False
    np.testing.assert_allclose(r["xyz_m"][good], src[good], atol=1e-7)
    np.testing.assert_allclose(r["origin_s"][good], 1e-3, atol=1e-11)
    assert np.isnan(r["xyz_m"][5]).all() and r["n_picks"][5] == 3
    # exact picks with redundancy: zero residual and a zero standard error
    assert np.nanmax(r["residual_rms_s"]) < 1e-12
    assert np.nanmax(r["uncertainty_m"][good]) < 1e-6


def test_sta_lta_ahead_against_a_hand_computation():
    from acoustic.picking import sta_lta_ahead
    y = np.array([1.0, 1.0, 1.0, 1.0, 3.0, 3.0, 3.0, 3.0])
    r = sta_lta_ahead(y, 2, 4)
    # at the step (sample 4): STA = mean(9, 9) = 9, LTA = mean(1, 1, 1, 1) = 1
    assert r[4] == pytest.approx(9.0)
    assert r[0] == 0.0                       # no samples before the first
    assert r[2] == pytest.approx(1.0)        # (1 + 1) / 2 over (1 + 1) / 2
    assert r[3] == pytest.approx((1 + 9) / 2 / 1.0)


def _onset_record(rng, src, pos, v, fs, origin, n=3000, amp=None):
    """Noise plus a decaying 1 MHz burst at each sensor's P arrival."""
    t = np.arange(n) / fs
    out = {}
    for c, q in pos.items():
        ta = origin + np.linalg.norm(np.asarray(q) - src) / v
        x = rng.normal(0, 1e-3, n)
        on = t >= ta
        a = 0.1 if amp is None else amp[c]
        x[on] += a * np.sin(2 * np.pi * 1e6 * (t[on] - ta)) * np.exp(-(t[on] - ta) / 20e-6)
        out[c] = x
    return out


def test_scan_locate_finds_a_synthetic_source_on_a_fault_line():
    """Sensors in two rows beside a 2 m fault, onsets at straight-ray P times: the scan's
    grid point is within one grid step (5 mm) of the true source, the origin within the
    travel time of a step (0.8 us) plus a sample."""
    from acoustic.location import scan_locate
    rng = np.random.default_rng(23)
    fs, v = 10e6, 6200.0
    pos = {f"S{i:02d}": (0.1 + 0.25 * i, 0.05 if i % 2 else -0.05, 0.07) for i in range(8)}
    src = np.array([1.234, 0.0, 0.0])
    y = _onset_record(rng, src, pos, v, fs, 100e-6)
    xyz, t0 = scan_locate(y, pos, v, fs, 1000, region_m=[[0, 2], [-0.05, 0.05], [0, 0]])
    assert abs(xyz[0] - src[0]) <= 0.005 + 1e-9
    assert abs(t0 - 100e-6) <= 0.005 / v + 0.1e-6


def test_pick_and_locate_rejects_an_unknown_first_location_method():
    import obspy
    from acoustic.location import pick_and_locate
    st = obspy.Stream([obspy.Trace(np.zeros(2000, dtype=np.float32),
                                   header={"station": f"S{i}", "sampling_rate": 1e7})
                       for i in range(4)])
    pos = {tr.id: (float(i), 0.0, 0.0) for i, tr in enumerate(st)}
    with pytest.raises(InputError, match="first: expected 'scan' or 'earliest'"):
        pick_and_locate(st, pos, 6200.0, origin_sample=1000, first="nearest")
