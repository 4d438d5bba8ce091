"""Bad input gets a clear InputError naming the record, the channel and the problem."""
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from damper.analysis import analyze_arrays, analyze_record, analyze_records
from damper.conditioning import condition
from labdata.errors import InputError
from labdata.records import ActuatorRecord
from labdata.virtuallab.actuator import (IDEAL_RIG, LinearElement, Rig, generate_actuator_campaign,
                                         simulate_actuator_test)


def _rec(n_cycles=20, f=7.0, rig=Rig(), seed=0):
    return simulate_actuator_test(LinearElement(5.0, 20.0), f, 1.0, 5.0, rig=rig,
                                  n_cycles=n_cycles, rng=np.random.default_rng(seed), name="r1")


def test_too_few_cycles():
    """Fewer whole steady cycles than --min-cycles is refused, naming the counts; between the
    default 2 and the reliable 5 the record is analysed with a QC warning (strict refuses)."""
    rec, _ = _rec(n_cycles=5)
    with pytest.raises(InputError, match=r"r1: only \d whole steady-state cycles .*\(need at "
                                         r"least 5; record holds 7\.0 cycles: \d edge"):
        analyze_record(rec, min_cycles=5)
    a = analyze_record(rec)
    assert 2 <= a.conditioned.n_cycles < 5
    d = a.diagnostics["cycle_count"]
    assert d.flagged and f"only {a.conditioned.n_cycles} whole steady cycles" in d.verdict
    with pytest.raises(InputError, match=r"r1: only \d whole steady cycles: .* \(strict mode\)"):
        analyze_record(rec, strict=True)
    rec, _ = _rec(n_cycles=3, rig=replace(Rig(), startup_cycles=0.0))
    with pytest.raises(InputError, match=r"r1: the record holds 3\.\d drive cycles; at least 5"):
        analyze_record(rec, min_cycles=5)
    rec, _ = _rec(n_cycles=2, rig=replace(Rig(), startup_cycles=0.0))
    with pytest.raises(InputError, match=r"r1: the record holds 2\.\d drive cycles; at least 2"):
        analyze_record(rec)


def test_clipped_force():
    out = generate_actuator_campaign(np.random.default_rng(1), effects={"actuator_clipping"},
                                     size="small")
    rec = out[0][0]
    with pytest.raises(InputError, match=r"channel 'force_kN' is clipped at its upper rail "
                                         r".* samples"):
        analyze_record(rec)


def test_quantised_unclipped_force_is_not_called_clipped():
    # a noise-free 12-bit record repeats its extreme codes every cycle without being clipped
    rig = replace(IDEAL_RIG, adc_bits=12)
    rec, truth = simulate_actuator_test(LinearElement(5.0, 20.0), 4.5, 1.0, 5.0, rig=rig,
                                        rng=np.random.default_rng(0))
    a = analyze_record(rec)
    assert a.stiffness_kN_mm == pytest.approx(5.0, rel=0.01)


def test_displacement_without_motion():
    t = np.arange(8000) / 2000.0
    with pytest.raises(InputError, match=r"rec: displacement_mm shows no motion \(constant 1.5 mm"):
        condition(t, np.full_like(t, 1.5), np.sin(t), name="rec")
    with pytest.raises(InputError, match=r"rec: force_kN is constant \(2 kN\): the load cell "
                                         r"shows no response"):
        condition(t, np.sin(40 * t), np.full_like(t, 2.0), name="rec")
    noise = np.random.default_rng(0).normal(0, 0.01, t.size)
    with pytest.raises(InputError, match=r"rec: displacement_mm shows no drive motion: the "
                                         r"strongest sinusoid"):
        condition(t, noise, np.sin(t), name="rec")


def test_frequency_disagrees_with_metadata():
    """A metadata frequency 30 % off is a QC verdict with the numbers (the data's frequency is
    used); strict mode refuses it."""
    rec, _ = _rec()
    rec.meta["frequency_hz"] = 10.0
    with pytest.raises(InputError, match=r"r1: the displacement oscillates at "
                                         r"(6\.99\d*|7(\.0+)?) Hz but the metadata "
                                         r"frequency_hz is 10 Hz \(-30\.00 % apart"):
        analyze_record(rec, strict=True)
    a = analyze_record(rec)
    assert a.conditioned.frequency_hz == pytest.approx(7.0, rel=1e-4)
    d = a.diagnostics["frequency_metadata"]
    assert d.flagged and d.value == pytest.approx(-30.0, abs=0.05)
    assert "10 Hz (-30.00 % apart" in d.verdict
    # within the 2 % tolerance: not flagged, and the data's frequency is used
    rec.meta["frequency_hz"] = 7.1
    a = analyze_record(rec)
    assert a.conditioned.frequency_hz == pytest.approx(7.0, rel=1e-4)
    assert not a.diagnostics["frequency_metadata"].flagged


def test_structural_errors():
    t = np.arange(1000) / 2000.0
    with pytest.raises(InputError, match=r"channels differ in length \(time_s 1000, "
                                         r"displacement_mm 999"):
        condition(t, t[:-1], t)
    bad_t = t.copy()
    bad_t[500] = bad_t[499]
    with pytest.raises(InputError, match=r"time_s is not increasing at sample 500"):
        condition(bad_t, np.sin(40 * t), np.sin(40 * t))
    with pytest.raises(InputError, match=r"only 10 valid samples"):
        condition(t[:10], t[:10], t[:10])
    with pytest.raises(InputError, match=r"metadata frequency_hz='seven' is not a number"):
        analyze_arrays(t, np.sin(40 * t), t, meta={"frequency_hz": "seven"}, name="x")
    rec = ActuatorRecord(data=pd.DataFrame({"time_s": t, "force_kN": t}), source="a.csv")
    with pytest.raises(InputError, match=r"a.csv: actuator record lacks column\(s\) "
                                         r"displacement_mm"):
        analyze_record(rec)


def test_analyze_records_keeps_failures_with_reasons():
    good, _ = _rec(seed=1)
    bad, _ = _rec(n_cycles=3, seed=2)
    analyses, failures = analyze_records([good, bad])
    assert len(analyses) == 1
    assert failures[0][0] == "r1" or failures[0][0].startswith("<virtuallab")
    assert "whole steady-state cycles" in failures[0][1] or "drive cycles" in failures[0][1]
