"""Force laws on the UTFSM MR-damper tests (../shared/real/actuator/mr_damper_utfsm) and the
thesis's own modified Bouc-Wen model re-simulated on them.

Independent references: the thesis's 12 fitted parameters (``boucwen_parameters.mat``, read
with scipy.io.loadmat) and its model form and error measure (``MR_BoucWen.m``: Spencer et
al.'s modified Bouc-Wen model, ``RMSE / max F`` over the record; its figure of that error
against the current spans 0-18 %), the README's 5-7 % claim for that model, and the source's
preprocessing (``sincronize.m``: x and F smoothed by the same causal moving average of
``round(1 / (10 Ts f))`` samples, f the nominal frequency), which the fitted smoothing must
recover. Exact solutions check the two kernels (moving average, Spencer model).
"""
import numpy as np
import pytest
import scipy.io
from scipy.integrate import trapezoid  # np.trapezoid needs numpy >= 2.0

from damper.analysis import analyze_record
from damper.models import _Data, fit_force_law, moving_average, spencer_force, thesis_parameters
from labdata.errors import InputError
from tests.conftest import REAL_DATA, needs_real
from tests.damper.real_actuator import utfsm_record

UTFSM = REAL_DATA / "actuator" / "mr_damper_utfsm"
NAMES = [f"{t}{c}A" for t in ("2mm5Hz", "5mm3Hz", "10mm1Hz", "25mm0x1Hz", "25mm0x25Hz",
                              "25mm0x5Hz") for c in ("0", "0x25", "0x5", "0x75", "1")]
# the one test whose force drifts across its steady cycles (see test_bouc_wen_drifting_test)
DRIFTING = "25mm0x1Hz0A"


def _nominal(name):
    amp, rest = name.split("mm")
    freq, cur = rest.split("Hz")
    return float(freq.replace("x", ".")), float(cur[:-1].replace("x", "."))


# ------------------------------------------------------------------------------ kernels
def test_moving_average_matches_trapezoid_weights_and_integral():
    """An even integer width is the [1/2, 1, ..., 1, 1/2]/w convolution; a fractional width
    the mean of the linear interpolant (numerical integral on a 1000-times finer grid)."""
    rng = np.random.default_rng(7)
    a = np.cumsum(rng.normal(size=400))
    w = 10
    k = np.ones(w + 1)
    k[0] = k[-1] = 0.5
    ref = np.convolve(a, k / w, mode="same")
    got = moving_average(a, float(w))
    assert np.allclose(got[w:-w], ref[w:-w], rtol=0, atol=1e-12)
    width, j = 7.3, 200
    s = np.linspace(j - width / 2, j + width / 2, 73001)
    ref = trapezoid(np.interp(s, np.arange(len(a)), a), s) / width
    assert moving_average(a, width)[j] == pytest.approx(ref, abs=1e-8)
    assert np.array_equal(moving_average(a, 0.0), a)


def test_spencer_force_exact_viscous_limit_and_errors():
    """With alpha = k0 = 0 the model is exactly ``c0 c1 / (c0 + c1) v + k1 (x - x0)``."""
    t = np.arange(0, 2, 1e-3)
    x, v = 5 * np.sin(2 * np.pi * t), 10 * np.pi * np.cos(2 * np.pi * t)
    f = spencer_force(x, v, 1e-3, 0.0, 1.2, 0.3, 0.0, 2.0, 3.0, 7.0)
    assert np.allclose(f, 2.1 * v + 1.2 * (x - 0.3), rtol=0, atol=1e-9)
    with pytest.raises(InputError, match="n = 2"):
        spencer_force(x, v, 1e-3, 0, 1, 0, 1, 1, 1, 1, n=1)
    with pytest.raises(InputError, match="12 numbers"):
        thesis_parameters(np.ones(7), 0.5)


# ------------------------------------------------------------------- on the real tests
@pytest.fixture(scope="module")
def thesis_errors():
    """The thesis model re-simulated on every test: name -> (NRMSE over the record by the
    thesis's ``RMSE / max F``, NRMSE over the steady cycles by bitrock's definition)."""
    par = scipy.io.loadmat(UTFSM / "boucwen_parameters.mat")["parametros"].ravel()
    out = {}
    for name in NAMES:
        t, x, v, f = np.loadtxt(UTFSM / f"{name}.txt").T
        q = thesis_parameters(par, _nominal(name)[1])
        sim = spencer_force(x, v, t[1] - t[0], **q)
        rec = utfsm_record(UTFSM / f"{name}.txt")
        a = analyze_record(rec)
        d = _Data(rec.data.time_s, rec.data.displacement_mm, rec.data.force_kN, a.conditioned)
        fw, sw = 1e3 * d.f_w, d.window(sim)
        out[name] = (np.sqrt(np.mean((f - sim) ** 2)) / f.max(),
                     np.sqrt(np.mean((fw - sw) ** 2)) / np.max(np.abs(fw - fw.mean())))
    return out


@needs_real
def test_thesis_model_resimulated(thesis_errors):
    """The thesis's generalised model (one 12-parameter law for all currents and drives)
    re-simulated: 5-7 % where the README says, on the 1 A tests at 5 and 10 mm; over all 30
    tests its error spans 5-18 % (the range of the thesis's own error figure, axis 0-18 %),
    so the README's "5-7 %" holds for a subset only (see the report of this change)."""
    whole = np.array([thesis_errors[n][0] for n in NAMES])
    steady = np.array([thesis_errors[n][1] for n in NAMES])
    assert np.all((whole >= 0.05) & (whole <= 0.18)), dict(zip(NAMES, whole.round(4)))
    assert np.all((steady >= 0.05) & (steady <= 0.18))
    for name in ("10mm1Hz1A", "5mm3Hz1A"):
        assert 0.05 <= thesis_errors[name][1] <= 0.07, (name, thesis_errors[name])


def _fit(name):
    rec = utfsm_record(UTFSM / f"{name}.txt")
    a = analyze_record(rec)
    d = rec.data
    return a, fit_force_law(d.time_s, d.displacement_mm, d.force_kN, a.conditioned,
                            model="boucwen").fits["boucwen"]


def _check_fit(name, thesis_errors):
    a, fit = _fit(name)
    # the thesis model's 5-7 %, on every test; and better than the thesis model itself
    assert fit.nrmse <= 0.07, fit.summary()
    assert fit.nrmse < thesis_errors[name][1]
    assert all(lo <= v <= hi for k, v in fit.params.items() for lo, hi in [fit.ci[k]])
    _check_smoothing(name, a, fit)


def _check_smoothing(name, a, fit):
    """The fitted smoothing is the source's moving average (``round(1 / (10 Ts f))`` samples
    of Ts, nominal f; a causal window whose centred equivalent has the same width): within
    15 %; within 50 % on the 5 Hz tests, where that window is 4 samples of 40 a cycle (the
    fit finds 0.12-0.15 of a period: the sampled corners smear further)."""
    f_nom = _nominal(name)[0]
    ts = 1.0 / (a.conditioned.sample_rate_hz * a.conditioned.decimation)
    window = round(1 / (10 * ts * f_nom)) * ts
    rel = 0.5 if f_nom == 5 else 0.15
    assert fit.params["smoothing_s"] == pytest.approx(window, rel=rel), fit.summary()
    lo, hi = fit.ci["smoothing_s"]
    assert 0 < lo <= fit.params["smoothing_s"] <= hi


@needs_real
@pytest.mark.parametrize("name", [n for n in NAMES if n != DRIFTING])
def test_bouc_wen_meets_thesis_quality(name, thesis_errors):
    """The fitted Bouc-Wen law (A = 1, n = 2, seen through the record's smoothing) is within
    the thesis model's 7 % NRMSE of the peak force, and better than the thesis model, on
    29 of the 30 tests (0.8-5.6 % when written)."""
    _check_fit(name, thesis_errors)


@needs_real
def test_bouc_wen_drifting_test(thesis_errors):
    """25 mm 0.1 Hz 0 A is the one test a time-invariant law cannot bring under 7 %: over its
    7 steady cycles (the other 0.1 Hz tests keep 2) the force drifts, its negative peak by
    more than 10 % from the first to the last cycle. The fit is still twice as good as the
    thesis model there, under 8 %, and recovers the source's smoothing."""
    a, fit = _fit(DRIFTING)
    c = a.conditioned
    low = np.array([c.force_kN[s:e].min() for s, e in c.cycles])
    assert c.n_cycles >= 5 and abs(low[-1] / low[0] - 1) > 0.10
    assert 0.07 < fit.nrmse <= 0.08, fit.summary()
    assert fit.nrmse < 0.5 * thesis_errors[DRIFTING][1]
    _check_smoothing(DRIFTING, a, fit)


def test_bouc_wen_state2_matches_ode_solver():
    """The closed-form n = 2 Bouc-Wen step equals scipy's ODE solution of
    ``z' = v - beta |v| |z| z - gamma v z^2`` (rtol 1e-10) on a two-tone drive, for a
    hardening, a softening and a nearly rectangular shape."""
    from scipy.integrate import solve_ivp

    from damper.models import bouc_wen_state2
    t = np.linspace(0, 2, 4001)

    def xv(s):
        return (2 * np.sin(2 * np.pi * s) + 0.3 * np.sin(6 * np.pi * s),
                4 * np.pi * np.cos(2 * np.pi * s) + 1.8 * np.pi * np.cos(6 * np.pi * s))

    x = xv(t)[0]
    for beta, gamma in ((3.0, 1.0), (0.5, 2.0), (300.0, -297.0)):
        def rhs(s, z):
            v = xv(s)[1]
            return v - beta * abs(v) * abs(z) * z - gamma * v * z * z
        ref = solve_ivp(rhs, (0, 2), [0.0], t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853")
        got = bouc_wen_state2(x, beta, gamma)
        # x linear between samples vs the smooth drive: O(dt^2) apart; both saturate alike
        assert np.max(np.abs(got - ref.y[0])) < 2e-3 * np.max(np.abs(ref.y[0])), (beta, gamma)


@pytest.mark.parametrize("periods", [0.0, 0.1])
def test_bouc_wen_fit_recovers_known_law_and_smoothing(periods):
    """A record made by a known n = 2 Bouc-Wen law (10 mm, 1 Hz, 1 kHz), smoothed by a known
    centred moving average of 0 or 0.1 period: the fit recovers the smoothing (to 0.001
    period) and every parameter (0.5 %; exact data, noise-free), NRMSE < 0.1 %."""
    from damper.conditioning import condition
    from damper.models import bouc_wen_state2
    fs, f0 = 1000.0, 1.0
    t = np.arange(0, 8, 1 / fs)
    x = 10 * np.sin(2 * np.pi * f0 * t)
    v = 20 * np.pi * np.cos(2 * np.pi * f0 * t)
    beta, gamma = 0.05, 0.02            # 1/mm^2: z_max = (beta + gamma)^-1/2 = 3.78 mm
    alpha, c, k = 0.1, 2e-3, 5e-3       # kN/mm, kN s/mm, kN/mm
    force = 0.01 + k * x + c * v + alpha * bouc_wen_state2(x, beta, gamma)
    force = moving_average(force, periods * fs / f0)
    cond = condition(t, x, force, frequency_hz=f0)
    fit = fit_force_law(t, x, force, cond, model="boucwen").fits["boucwen"]
    p = fit.params
    assert p["smoothing_s"] * f0 == pytest.approx(periods, abs=0.001), fit.summary()
    truth = {"beta_1_mm2": beta, "gamma_1_mm2": gamma, "alpha_kN_mm": alpha, "c_Ns_mm": c * 1e3,
             "K_kN_mm": k, "F0_kN": 0.01}
    for name, value in truth.items():
        assert p[name] == pytest.approx(value, rel=0.005), (name, fit.summary())
    assert fit.nrmse < 0.001
