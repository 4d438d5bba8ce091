"""Hit detection: the kernel against the sample-by-sample reference, and hand-made cases."""
import numpy as np
import pytest

from acoustic.hits import seconds_to_samples, sta_lta, sta_lta_triggers, threshold_hits
from acoustic.picking import aic_curve, aic_pick
from .acoustic_reference import aic_py, threshold_hits_py
from labdata.errors import InputError

FS = 10e6


def _bursty(rng, n=3000, k=4):
    x = rng.normal(0, 1.0, n)
    for _ in range(k):
        i = rng.integers(100, n - 300)
        L = int(rng.integers(50, 250))
        x[i:i + L] += 8 * np.exp(-np.arange(L) / 60) * np.sin(0.5 * np.arange(L))
    return x


@pytest.mark.parametrize("split", [False, True])
def test_kernel_matches_reference(rng, split):
    for trial in range(6):
        x = _bursty(rng)
        hdt, pdt, hlt = (int(v) for v in rng.integers(5, 60, 3))
        thr = float(rng.uniform(2.5, 4.0))
        nsta, nlta = (5, 50) if split else (0, 0)
        ref = threshold_hits_py(x, thr, 60, 2900, hdt, pdt, hlt, nsta, nlta)
        got = threshold_hits(x[None, :], thr, FS, hdt_s=hdt / FS, pdt_s=pdt / FS,
                             hlt_s=hlt / FS, search=(60, 2900), split=split,
                             split_sta_s=nsta / FS or 5e-7, split_lta_s=nlta / FS or 5e-6)
        rows = [tuple(int(v) for v in r) for r in
                got[["start", "end", "peak", "counts", "split", "truncated"]].to_numpy()]
        assert rows == ref


def test_hand_made_hit_timing():
    # A constant 1 V, 100 kHz tone from sample 1000 to 2999 (20 cycles); threshold 0.5 V.
    x = np.zeros(6000)
    n = np.arange(2000)
    x[1000:3000] = np.sin(2 * np.pi * 100e3 * n / FS)
    h = threshold_hits(x[None, :], 0.5, FS, hdt_s=50e-6, pdt_s=10e-6, hlt_s=0.0, split=False)
    assert len(h) == 1
    r = h.iloc[0]
    # first |x| >= 0.5: sin(2 pi n / 100) >= 0.5 from n = 100/12 -> 9
    assert r.start == 1000 + 9
    # last crossing: the final negative lobe, |sin| >= 0.5 ends at n = 1991 (100 - 9)
    assert r.end == 1000 + 1991
    assert r.counts == 20            # one positive-going crossing per cycle
    assert abs(x[r.peak]) == pytest.approx(1.0)
    assert r.peak - r.start < 100    # PDT 10 us: the first crest is never beaten


def test_hdt_splits_and_hlt_blinds():
    x = np.zeros(5000)
    for s in (1000, 1600, 1700):     # three 20-sample bursts
        x[s:s + 20] = np.sin(np.arange(20) * 1.3) * 2
    common = dict(pdt_s=1e-6, split=False)
    # HDT 5 us (50 samples): the 1600 burst closes at its last crossing + 50 samples
    h = threshold_hits(x[None, :], 1.0, FS, hdt_s=5e-6, hlt_s=0.0, **common)
    assert h.start.tolist() == [1001, 1601, 1701]
    # HLT 10 us (100 samples): blind until ~1619 + 50 + 100 = 1769, so 1701 is lost
    h = threshold_hits(x[None, :], 1.0, FS, hdt_s=5e-6, hlt_s=10e-6, **common)
    assert h.start.tolist() == [1001, 1601]
    # HDT 10 us (100 samples) > the 81-sample gap: 1600 and 1700 make one hit
    h = threshold_hits(x[None, :], 1.0, FS, hdt_s=10e-6, hlt_s=0.0, **common)
    assert h.start.tolist() == [1001, 1601] and h.end.iloc[1] >= 1700


def test_seconds_to_samples_rounds_what_int_truncates():
    # 2.1 us at 10 MHz is 20.999999999999996 in floating point.
    assert int(2.1e-6 * FS) == 20
    assert seconds_to_samples(2.1e-6, FS) == 21
    with pytest.raises(InputError, match="hdt_s"):
        seconds_to_samples(1e-9, FS, "hdt_s")


def test_sta_lta_refuses_records_shorter_than_the_lta():
    x = np.random.default_rng(0).normal(size=(2, 2000))
    with pytest.raises(InputError, match="shorter than the LTA window"):
        sta_lta(x, FS, 20e-6, 300e-6)
    with pytest.raises(InputError, match="classic' or 'recursive"):
        sta_lta(np.zeros((1, 5000)), FS, 20e-6, 300e-6, method="fancy")


@pytest.mark.parametrize("method", ["classic", "recursive"])
def test_sta_lta_triggers_find_the_onset(rng, method):
    x = rng.normal(0, 1e-4, (1, 16384))
    n = np.arange(3000)
    x[0, 8000:11000] += 2e-3 * np.exp(-n / 800) * np.sin(2 * np.pi * 150e3 * n / FS)
    tr = sta_lta_triggers(x, FS, sta_s=20e-6, lta_s=300e-6, on=4, off=1.5, method=method)
    assert len(tr) == 1
    assert 8000 <= tr.start.iloc[0] <= 8000 + 200       # within one STA window


def test_aic_matches_the_explicit_variances(rng):
    x = np.concatenate([rng.normal(0, 1, 300), rng.normal(0, 5, 200)])
    a, b = aic_curve(x), aic_py(x)
    fin = np.isfinite(b)
    np.testing.assert_allclose(a[fin], b[fin], rtol=1e-9)
    assert abs(aic_pick(x, 0, len(x)) - 300) <= 3
    assert aic_pick(x, 10, 12) == 10              # too short a window: no pick
