"""The measured MR-damper corpora (../shared/real/actuator) load through the shipped
profiles (examples/real/profiles), read in place, with the facts their READMEs give.

References (independent of the loaders): numpy's own text parser and scipy.io.loadmat on
the same files; the file names (parsed here by plain string handling); the corpus
README (sampling rates, measured amplitudes, the drive frequency 1.6-2 % above nominal,
ensaio1.1 at 0.839 Hz and about 25 mm peak to peak, the coil voltage per series from
Ensaios.ods); the files' own sample interval ``Ts`` (UTFPR).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from labdata.io import load
from labdata.io.profile import load_profile
from labdata.qc import measured_frequency
from tests.conftest import REAL_DATA, needs_real

PROFILES = Path(__file__).resolve().parents[2] / "examples" / "real" / "profiles"
UTFSM = REAL_DATA / "actuator" / "mr_damper_utfsm"
UTFPR = REAL_DATA / "actuator" / "mr_damper_utfpr"

pytestmark = needs_real

# README: measured steady amplitudes per commanded amplitude [mm]
STEADY_MM = {2.0: 1.62, 5.0: 4.55, 10.0: 9.71, 25.0: 24.4}


def _name_conditions(name):
    """Amplitude [mm], frequency [Hz], current [A] from a UTFSM file name, by hand."""
    amp, rest = name[:-len("A.txt")].split("mm")
    freq, cur = rest.split("Hz")
    return tuple(float(s.replace("x", ".")) for s in (amp, freq, cur))


@pytest.fixture(scope="module")
def utfsm():
    files = sorted(UTFSM.glob("*mm*Hz*A.txt"))
    prof = load_profile(PROFILES / "utfsm.toml")
    return {f.name: load(f, profile=prof) for f in files}


def test_all_30_utfsm_tests_load_with_the_conditions_of_their_names(utfsm):
    assert len(utfsm) == 30
    conds = {_name_conditions(n) for n in utfsm}
    # README: 2 mm @ 5 Hz, 5 mm @ 3 Hz, 10 mm @ 1 Hz, 25 mm @ 0.1/0.25/0.5 Hz x 5 currents
    assert conds == {(a, f, i) for a, f in [(2, 5), (5, 3), (10, 1), (25, 0.1), (25, 0.25),
                                             (25, 0.5)]
                     for i in (0, 0.25, 0.5, 0.75, 1)}
    for name, rec in utfsm.items():
        amp, freq, cur = _name_conditions(name)
        assert rec.kind == "actuator"
        assert (rec.meta["amplitude_mm"], rec.meta["frequency_hz"], rec.meta["current_a"]) \
            == (amp, freq, cur), name
        assert "preload_kn" not in rec.meta  # the mean was removed: unknown, not invented
        assert any(q.code == "metadata_missing" and "preload_kn" in q.message for q in rec.qc)


def test_utfsm_rows_units_and_sampling_rates(utfsm):
    for name, rec in utfsm.items():
        ref = np.loadtxt(UTFSM / name)  # independent parse of the same file
        assert ref.shape == (len(rec.data), 4), name
        np.testing.assert_array_equal(rec.data["time_s"], ref[:, 0])
        np.testing.assert_array_equal(rec.data["displacement_mm"], ref[:, 1])
        np.testing.assert_array_equal(rec.data["velocity_mm_s"], ref[:, 2])
        np.testing.assert_allclose(rec.data["force_kN"], ref[:, 3] / 1000.0, rtol=1e-15)
        _, freq, _ = _name_conditions(name)
        # README: 1 kHz for the 1 Hz and 3 Hz tests, 200 Hz for the others
        expected = 1000.0 if freq in (1.0, 3.0) else 200.0
        assert rec.meta["sample_rate_hz"] == pytest.approx(expected, rel=1e-6), name
        assert rec.provenance["derived"]["sample_rate_hz"].startswith("1 / median")


def test_utfsm_ranges_against_the_readme(utfsm):
    by_series = {}
    for name, rec in utfsm.items():
        amp, freq, cur = _name_conditions(name)
        x = rec.data["displacement_mm"].to_numpy()
        # the peak displacement is the measured steady amplitude of the README (one value
        # per commanded amplitude; the 25 mm runs peak between 24.4 and 25.6 mm: 6 %)
        assert np.percentile(np.abs(x), 99) == pytest.approx(STEADY_MM[amp], rel=0.06), name
        # README: the real drive frequency is 1.6-2 % above the nominal one (spectral peak
        # of 2.25 s at 5 Hz: resolution ~0.1 %, so 1.5-2.1 %)
        f = measured_frequency(x, rec.meta["sample_rate_hz"])
        assert 1.015 <= f / freq <= 1.021, (name, f)
        by_series.setdefault((amp, freq), []).append((cur, np.abs(rec.data["force_kN"]).max()))
    # the MR effect: the peak force grows with the coil current in every series
    for key, pairs in by_series.items():
        forces = [F for _, F in sorted(pairs)]
        assert np.all(np.diff(forces) > 0), (key, pairs)


# ----------------------------------------------------------------------------- UTFPR

# README (from Ensaios.ods): coil voltage per series [V]; other series: not given
VOLTS = [(r"ensaio\.A\.\d+\.mat", 3.212), (r"ensaio\.B\.\d+\.mat", 1.98),
         (r"ensaio\d+\.2\.2\.mat", 0.8712), (r"ensaio\d+\.1\.mat", 0.0)]


@pytest.fixture(scope="module")
def utfpr():
    prof = load_profile(PROFILES / "utfpr.toml")
    return {f.name: load(f, profile=prof) for f in sorted(UTFPR.glob("*.mat"))}


def test_every_utfpr_mat_file_loads_with_rows_units_and_rate(utfpr):
    import scipy.io
    assert len(utfpr) == 82
    rates = {}
    for name, rec in utfpr.items():
        ref = scipy.io.loadmat(UTFPR / name, squeeze_me=True)
        assert len(rec.data) == len(ref["Tout"]), name
        np.testing.assert_array_equal(rec.data["time_s"], ref["Tout"])
        np.testing.assert_array_equal(rec.data["displacement_mm"], ref["dist"])
        np.testing.assert_array_equal(rec.data["velocity_mm_s"], ref["x_F"][:, 1])
        np.testing.assert_allclose(rec.data["force_kN"], ref["forc"] / 1000.0, rtol=1e-15)
        # the file's own sample interval Ts agrees with the rate derived from Tout
        assert rec.meta["sample_rate_hz"] == pytest.approx(1.0 / ref["Ts"], rel=1e-8), name
        rates[name] = round(rec.meta["sample_rate_hz"], 2)
        # the stored f = 1.5 is a placeholder: no frequency is invented
        assert "frequency_hz" not in rec.meta, name
        assert any(q.code == "metadata_missing" and "frequency_hz" in q.message
                   for q in rec.qc), name
    # README: 100 Hz for most series, 50 Hz for plain ensaioN and exp*. Measured exceptions
    # (Ts in the files): ensaio1.mat is 100 Hz, ensaio15.mat 66.67 Hz (Ts = 0.015 s).
    plain = {n for n in utfpr if re.fullmatch(r"(ensaio\d+|exp\d+)\.mat", n)}
    assert len(plain) == 19
    for name, fs in rates.items():
        if name == "ensaio15.mat":
            assert fs == 66.67
        elif name in plain and name != "ensaio1.mat":
            assert fs == 50.0, name
        else:
            assert fs == 100.0, name


def test_utfpr_coil_voltage_from_the_file_name(utfpr):
    counts = {}
    for name, rec in utfpr.items():
        volts = next((v for rx, v in VOLTS if re.fullmatch(rx, name)), None)
        assert rec.meta.get("coil_voltage_v") == volts, name
        counts[volts] = counts.get(volts, 0) + 1
        assert rec.provenance["profile"]["path"].endswith("utfpr.toml")
    assert counts == {3.212: 10, 1.98: 8, 0.8712: 10, 0.0: 10, None: 44}
    vali_a = [r for n, r in utfpr.items() if n.startswith("ensaio.vali.A.")]
    assert len(vali_a) == 3 and all(r.meta["current_a"] == 0.495 for r in vali_a)


def test_utfpr_ensaio_1_1_against_the_readme(utfpr):
    rec = utfpr["ensaio1.1.mat"]
    d = rec.data
    moving = d["time_s"].to_numpy() > 2.0  # README: about 1.8 s at rest first
    x = d["displacement_mm"].to_numpy()[moving]
    # README: 0.839 Hz (the sheet says 0.840 Hz); about 25 mm peak to peak (24.75 mm)
    assert measured_frequency(x, rec.meta["sample_rate_hz"]) == pytest.approx(0.839, abs=0.004)
    assert np.ptp(x) == pytest.approx(25.0, rel=0.03)
    # README: sinusoids 0.46-2.4 Hz, 5-39 mm peak to peak, over every file (5 % margin)
    for name, r in utfpr.items():
        xx = r.data["displacement_mm"].to_numpy()[r.data["time_s"].to_numpy() > 2.0]
        f = measured_frequency(xx, r.meta["sample_rate_hz"])
        assert 0.46 * 0.95 <= f <= 2.4 * 1.05, (name, f)
        assert 5 * 0.95 <= np.ptp(xx) <= 39 * 1.05, (name, np.ptp(xx))
