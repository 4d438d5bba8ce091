"""The damper on measured MR-damper tests (../shared/real/actuator; see its README).

References (independent of this code): the README's first-harmonic values of three UTFSM tests
(computed independently: 10 mm 1 Hz 0 A K' 1.38 N/mm, C_eq 3.35 N s/mm; 10 mm 1 Hz 1 A 17.6,
26.9; 2 mm 5 Hz 0 A 14.4, 4.1), the thesis Bouc-Wen model's 5-7 % NRMSE of the peak force,
the frequencies and Dahl parameters in the UTFPR ``Ensaios.ods`` sheet (correlations
0.975-0.994 reported by the source). Files are read in place (tests/damper/real_actuator.py).
"""
import numpy as np
import pytest

from damper.analysis import analyze_record
from damper.models import _Data, dahl_state, fit_force_law
from tests.conftest import REAL_DATA, needs_real
from tests.damper.real_actuator import ensaios_table, utfpr_record, utfsm_record

pytestmark = needs_real
UTFSM = REAL_DATA / "actuator" / "mr_damper_utfsm"
UTFPR = REAL_DATA / "actuator" / "mr_damper_utfpr"


@pytest.fixture(scope="module")
def utfsm():
    """All 30 UTFSM tests analysed (name -> analysis)."""
    return {p.stem: analyze_record(utfsm_record(p)) for p in sorted(UTFSM.glob("*.txt"))}


@pytest.mark.parametrize("name,k_n_mm,c_ns_mm", [("10mm1Hz0A", 1.38, 3.35),
                                                 ("10mm1Hz1A", 17.6, 26.9),
                                                 ("2mm5Hz0A", 14.4, 4.1)])
def test_utfsm_first_harmonic_matches_readme(utfsm, name, k_n_mm, c_ns_mm):
    """Harmonic K' and C = K''/w, and the energy-equivalent C_eq, within 5 % of the README."""
    a = utfsm[name]
    h, e = a.estimates["harmonic"], a.estimates["energy"]
    assert h.stiffness_kN_mm * 1e3 == pytest.approx(k_n_mm, rel=0.05)
    assert h.damping_Ns_mm == pytest.approx(c_ns_mm, rel=0.05)
    assert e.damping_Ns_mm == pytest.approx(c_ns_mm, rel=0.05)


def test_all_utfsm_analysed_frequency_from_data(utfsm):
    """All 30 tests are analysed (0.1-5 Hz, no refusal); the drive frequency, 1.6-2 % above the
    nominal one (README), is measured and reported as a QC verdict with the number."""
    assert len(utfsm) == 30
    for name, a in utfsm.items():
        rel = a.conditioned.frequency_hz / a.meta["frequency_hz"] - 1
        assert 0.014 <= rel <= 0.022, (name, rel)
        d = a.diagnostics["frequency_metadata"]
        assert d.value == pytest.approx(100 * rel)
        assert a.conditioned.n_cycles >= 2
    # the README's measured steady amplitudes: 1.62, 4.55, 9.71, 24.4 mm
    for stem, amp in (("2mm5Hz0A", 1.62), ("5mm3Hz0A", 4.55), ("10mm1Hz0A", 9.71),
                      ("25mm0x5Hz0A", 24.4)):
        assert utfsm[stem].conditioned.amplitude_mm == pytest.approx(amp, rel=0.01)


def test_utfsm_yield_force_at_1A(utfsm):
    """The 1 A tests are flagged for yield/friction with the yield force and an interval that
    excludes 0; the yield force grows with the coil current at each amplitude/frequency."""
    for name, a in utfsm.items():
        if not name.endswith("Hz1A"):
            continue
        d = a.diagnostics["yield_friction"]
        assert d.flagged, name
        lo, hi = d.details["yield_force_ci_low_kN"], d.details["yield_force_ci_high_kN"]
        assert 0 < lo <= d.details["yield_force_kN"] <= hi, name
        assert "yield/friction force" in d.verdict
        assert a.nonlinear
    for test in ("10mm1Hz", "5mm3Hz", "2mm5Hz", "25mm0x5Hz"):
        fy = [utfsm[f"{test}{c}A"].diagnostics["yield_friction"].details["yield_force_kN"]
              for c in ("0", "0x5", "1")]
        assert fy[0] < fy[1] < fy[2], (test, fy)


@pytest.mark.parametrize("name", ["10mm1Hz1A", "2mm5Hz1A"])
def test_utfsm_bouc_wen_fit_quality(name):
    """The fitted Bouc-Wen law reproduces the measured force within the thesis model's 7 % NRMSE
    of the peak; the auto choice is at least as good as the linear law by a wide margin."""
    rec = utfsm_record(UTFSM / f"{name}.txt")
    a = analyze_record(rec, model="auto")
    bw = a.model_fit.fits["boucwen"]
    assert bw.nrmse <= 0.07, bw.summary()
    assert a.model_fit.best.nrmse <= 0.07
    assert a.model_fit.fits["linear"].nrmse > 2 * a.model_fit.best.nrmse
    assert all(lo <= v <= hi for k, v in bw.params.items() for lo, hi in [bw.ci[k]])


def _listed_utfpr():
    tab = ensaios_table(UTFPR)
    # sheet 1's plain "EnsaioN" columns belong to other tests than the ensaioN.mat files (their
    # frequencies disagree by 10-50 %); its Exp1-3 and sheets 3-5 name the files
    keep = tab["exists"] & ~((tab["sheet"] == "Planilha1") & tab["name"].str.startswith("Ensaio"))
    return tab[keep]


def test_utfpr_listed_tests_analysed_without_metadata():
    """Every sinusoidal test Ensaios.ods lists is analysed with no frequency, amplitude or
    preload in its metadata: each is estimated from the data (QC note) and the frequency agrees
    with the sheet's hand-read value within 2.5 %."""
    tab = _listed_utfpr()
    assert len(tab) >= 60
    for _, row in tab.iterrows():
        a = analyze_record(utfpr_record(row["path"]))
        note = a.diagnostics["metadata_estimated"]
        assert note.value == 3 and "frequency_hz" in note.verdict
        # the sheet gives Ensaio10.2.2 the frequency of Ensaio10.2 (0.847458 Hz, a copy); its
        # upward zero crossings after the rest are 0.674 Hz apart, in line with the .2.2
        # series (0.46-0.67 Hz): checked against that count instead
        ref = 0.674 if row["name"] == "Ensaio10.2.2" else row["frequency_hz"]
        assert a.conditioned.frequency_hz == pytest.approx(ref, rel=0.025), row["name"]
        assert a.conditioned.dropped_cycles["ramp_up"] + a.conditioned.dropped_cycles["edge"] \
            >= 1   # the 1.8 s at rest before the drive is not a steady cycle


@pytest.mark.parametrize("name", ["ensaio1.1", "ensaio.A.2", "ensaio.B.6", "ensaio5.2.2"])
def test_utfpr_dahl_fit_correlation(name):
    """The fitted Dahl law reaches the source's reported correlation (>= 0.975) and is at
    least as good as the sheet's own Dahl parameters re-simulated on the same data."""
    tab = _listed_utfpr().set_index("name")
    row = tab.loc[name[0].upper() + name[1:]]
    rec = utfpr_record(UTFPR / f"{name}.mat")
    a = analyze_record(rec)
    d = rec.data
    sel = fit_force_law(d.time_s, d.displacement_mm, d.force_kN, a.conditioned, model="dahl")
    fit = sel.fits["dahl"]
    assert fit.correlation >= 0.975, fit.summary()
    data = _Data(d.time_s, d.displacement_mm, d.force_kN, a.conditioned)
    src = data.window(row["kx_Ns_mm"] * data.v + row["kw_N"] * dahl_state(data.v, data.dt,
                                                                           row["rho_1_mm"]))
    r_src = np.corrcoef(src - src.mean(), data.f_w - data.f_w.mean())[0, 1]
    assert r_src > 0.9  # the sheet's parameters describe this file (a check of the loader)
    assert fit.correlation >= r_src - 1e-3
