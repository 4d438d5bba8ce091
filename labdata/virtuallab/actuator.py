"""Virtual actuator tests: springs and rubbers under a sinusoidal displacement drive.

A test is an *element* (a force law of displacement and velocity, possibly with
memory) driven by ``x(t) = X sin(2 pi f t)`` after a start-up ramp, seen through
a *rig* (load-cell and displacement-sensor noise at a given SNR, offsets,
drift, DAQ quantisation, channel skew, fixture inertia, amplitude shortfall,
clipping, dropouts, sample-time jitter). `simulate_actuator_test` makes one
record and its ground truth; `generate_actuator_campaign` runs the thesis test
matrix (springs 1-6 rings, 0.5-2 mm; rubbers 1-23 rings up to 12 mm;
4.5/7/14/17/19 Hz; preloads 1.5-19 kN).

Sign convention (the one `damper` assumes): displacement ``x`` positive in
compression of the specimen; the load cell reads the force it transmits to the
fixture mass ``m`` that sits between it and the specimen, so
``F_measured = preload + F_specimen(x, xdot) + m * xddot``.

Ground truth of every element is its first-harmonic describing function at the
record's true (measured) amplitude and drive frequency: ``K' = Re(F1/X1)``,
``K'' = Im(F1/X1)``, ``C = K''/omega`` -- exactly ``K`` and ``C`` for a linear
element, and the value every linear estimator converges to otherwise.

References
----------
Almen, J. O. and Laszlo, A. (1936). The uniform-section disk spring.
Trans. ASME 58, 305-314.
DIN EN 16983 (2017). Disc springs - Calculation (formerly DIN 2092).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy import signal
from scipy.interpolate import make_interp_spline

from ..errors import InputError
from ..records import ActuatorRecord

__all__ = ["EFFECTS", "LinearElement", "CubicSpring", "FrictionElement", "BellevilleStack",
           "ZenerRubber", "Rig", "simulate_actuator_test", "generate_actuator_campaign",
           "plan_actuator_tests", "thesis_surface_value", "describing_function",
           "THESIS_K_COEFFICIENTS", "THESIS_C_COEFFICIENTS", "SPRING_RING_STIFFNESS_KN_MM",
           "SPRING_RING_DAMPING_NS_MM", "FREQUENCIES_HZ", "IDEAL_RIG", "WASHER"]

EFFECTS: dict[str, str] = {
    "spring_amplitude_stiffening": "springs get a cubic hardening term k3 x^3: their "
                                   "equivalent stiffness is 1 % above K at 0.5 mm, 4 % at 1 mm "
                                   "and 16 % at 2 mm amplitude",
    "belleville_almen_laszlo": "springs follow the Almen-Laszlo load-deflection curve of the "
                               "DOMAIN.md washer (16 in parallel per ring) around the preload, "
                               "softening with deflection and going flat",
    "rubber_coulomb_friction": "rubbers add Coulomb friction of 8 % of their elastic force "
                               "amplitude (friction-like damping)",
    "rubber_amplitude_softening": "rubber stiffness falls with amplitude (Payne effect): "
                                  "K = K0 (1 + 0.4) / (1 + 0.4 X_ring / 1 mm), X_ring the "
                                  "amplitude per ring",
    "preload_stiffening": "stiffness of every element rises 1.5 % per kN of preload above 1.5 kN",
    "temperature_softening": "the room temperature of each test (15-45 C, recorded as "
                             "temperature_c) softens the element 0.6 % per C above 20 C",
    "thesis_surface": "spring K and C follow the thesis 8-term surfaces K(x, y), C(x, y) at the "
                      "measured amplitude x and drive frequency y (ring count ignored)",
    "actuator_channel_skew": "the DAQ samples force 0.5 ms after displacement; the skew is "
                             "recorded as channel_skew_s",
    "actuator_unrecorded_skew": "the DAQ samples force 0.5 ms after displacement; the metadata "
                                "do not say so",
    "actuator_fixture_mass": "a 4 kg fixture sits between load cell and specimen; recorded as "
                             "fixture_mass_kg",
    "actuator_clipping": "the force channel saturates at 85 % of the dynamic force amplitude",
    "actuator_dropouts": "the DAQ loses three blocks of 20-60 samples (gaps in time_s)",
    "actuator_time_jitter": "sample instants jitter by 10 % of the sample interval (time_s "
                            "holds the true instants)",
}

# Thesis response surfaces (DOMAIN.md section 2): K [kN/mm], C [N s/mm] vs x [mm], y [Hz];
# order a..h of a x^2y^2 + b x^2y + c xy^2 + d x^2 + e x + f y^2 + g y + h.
THESIS_K_COEFFICIENTS = (0.432447315029147, -9.22104802687009, -0.187426797489446,
                         45.7521217849876, 10.5745028936596, -1.59593156133203,
                         43.8756755654609, -224.766174602997)
THESIS_C_COEFFICIENTS = (0.0193532580888564, -1.45253457142365, 0.150070291132485,
                         40.4507306869378, -90.0960850988198, -0.703365538232218,
                         14.6353075356960, -3.95108387653934)

FREQUENCIES_HZ = (4.5, 7.0, 14.0, 17.0, 19.0)
# Per-ring spring values: 30 rings in series give the field tool's 1.5 kN/mm (DOMAIN.md);
# the damping keeps a loss factor of about 0.07 at 7 Hz, as the thesis surfaces imply.
SPRING_RING_STIFFNESS_KN_MM = 45.0
SPRING_RING_DAMPING_NS_MM = 70.0
# Rubber ring (Buna-N 40A, 13.5 mm): standard linear solid, loss factor ~0.15 at 7 Hz.
RUBBER_RING = {"k_inf_kN_mm": 5.73, "k1_kN_mm": 3.27, "tau_s": 0.0068}

# DOMAIN.md washer: ID 0.755 in, OD 1.5 in, t 0.045 in, overall height 0.093 in; steel.
_IN_MM = 25.4
WASHER = {"outer_diameter_mm": 1.5 * _IN_MM, "inner_diameter_mm": 0.755 * _IN_MM,
          "thickness_mm": 0.045 * _IN_MM, "cone_height_mm": (0.093 - 0.045) * _IN_MM,
          "youngs_modulus_mpa": 206e3, "poisson_ratio": 0.3}


def thesis_surface_value(coefficients, amplitude_mm, frequency_hz):
    """Evaluate the thesis 8-term polynomial.

    Parameters
    ----------
    coefficients : sequence of 8 float
        a..h of ``a x^2y^2 + b x^2y + c xy^2 + d x^2 + e x + f y^2 + g y + h``. [-]
    amplitude_mm : float or array
        Displacement amplitude x. [mm]
    frequency_hz : float or array
        Drive frequency y. [Hz]
    """
    a, b, c, d, e, f, g, h = coefficients
    x = np.asarray(amplitude_mm, float)
    y = np.asarray(frequency_hz, float)
    return a * x**2 * y**2 + b * x**2 * y + c * x * y**2 + d * x**2 + e * x + f * y**2 + g * y + h


# --------------------------------------------------------------------------- elements
@dataclass(frozen=True)
class LinearElement:
    """Kelvin-Voigt element ``F = K x + C xdot``.

    Parameters
    ----------
    stiffness_kN_mm : float
        Stiffness K. [kN/mm]
    damping_Ns_mm : float
        Viscous damping C. [N s/mm]
    """

    stiffness_kN_mm: float
    damping_Ns_mm: float
    memoryless = True

    def force_kN(self, x_mm, v_mm_s):
        return self.stiffness_kN_mm * x_mm + 1e-3 * self.damping_Ns_mm * v_mm_s


@dataclass(frozen=True)
class CubicSpring:
    """Hardening spring ``F = K x + k3 x^3 + C xdot``.

    Parameters
    ----------
    stiffness_kN_mm : float
        Linear stiffness K. [kN/mm]
    damping_Ns_mm : float
        Viscous damping C. [N s/mm]
    cubic_kN_mm3 : float
        Cubic coefficient k3 (equivalent stiffness K + 3/4 k3 X^2). [kN/mm^3]
    """

    stiffness_kN_mm: float
    damping_Ns_mm: float
    cubic_kN_mm3: float
    memoryless = True

    def force_kN(self, x_mm, v_mm_s):
        return (self.stiffness_kN_mm * x_mm + self.cubic_kN_mm3 * x_mm**3
                + 1e-3 * self.damping_Ns_mm * v_mm_s)


@dataclass(frozen=True)
class FrictionElement:
    """Spring, viscous damper and Coulomb friction ``F = K x + C xdot + Fc sgn(xdot)``.

    The sign is smoothed as ``tanh(xdot / v_eps)`` so that the force stays band-limited
    enough for the DAQ rate (stick-slip at the reversal points is not modelled).

    Parameters
    ----------
    stiffness_kN_mm : float
        Stiffness K. [kN/mm]
    damping_Ns_mm : float
        Viscous damping C. [N s/mm]
    coulomb_kN : float
        Friction force Fc. [kN]
    smoothing_mm_s : float
        Velocity scale v_eps of the smoothed sign. [mm/s]
    """

    stiffness_kN_mm: float
    damping_Ns_mm: float
    coulomb_kN: float
    smoothing_mm_s: float = 1.0
    memoryless = True

    def force_kN(self, x_mm, v_mm_s):
        return (self.stiffness_kN_mm * x_mm + 1e-3 * self.damping_Ns_mm * v_mm_s
                + self.coulomb_kN * np.tanh(v_mm_s / self.smoothing_mm_s))


def _almen_laszlo_force_N(s_mm, w=WASHER):
    """Almen-Laszlo force of one washer at deflection s (no flats, K4 = 1) [N]."""
    de, di = w["outer_diameter_mm"], w["inner_diameter_mm"]
    t, h0 = w["thickness_mm"], w["cone_height_mm"]
    delta = de / di
    k1 = ((delta - 1) / delta) ** 2 / ((delta + 1) / (delta - 1) - 2 / np.log(delta)) / np.pi
    scale = 4 * w["youngs_modulus_mpa"] / (1 - w["poisson_ratio"] ** 2) * t**4 / (k1 * de**2)
    u = np.asarray(s_mm, float) / t
    return scale * u * ((h0 / t - u) * (h0 / t - u / 2) + 1)


@dataclass(frozen=True)
class BellevilleStack:
    """Belleville washer stack: ``n_series`` rings of ``n_parallel`` nested washers.

    The force follows Almen-Laszlo around the deflection that carries the preload; a
    flattened washer stiffens to a solid-contact stiffness, an unloaded one lifts off
    (zero force).

    Parameters
    ----------
    n_series : int
        Rings in series. [-]
    n_parallel : int
        Washers nested in parallel per ring. [-]
    preload_kn : float
        Static force at the operating point. [kN]
    damping_Ns_mm : float
        Viscous damping of the stack. [N s/mm]
    contact_stiffness_kN_mm : float
        Stiffness per washer once flat. [kN/mm]
    """

    n_series: int
    n_parallel: int
    preload_kn: float
    damping_Ns_mm: float = 10.0
    contact_stiffness_kN_mm: float = 60.0
    memoryless = True

    def _washer_force_kN(self, s_mm):
        h0 = WASHER["cone_height_mm"]
        s = np.asarray(s_mm, float)
        f_flat = _almen_laszlo_force_N(h0) * 1e-3
        out = np.where(s <= h0, _almen_laszlo_force_N(np.clip(s, 0, h0)) * 1e-3,
                       f_flat + self.contact_stiffness_kN_mm * (s - h0))
        return np.where(s <= 0, 0.0, out)

    @property
    def operating_deflection_mm(self) -> float:
        """Washer deflection that carries the preload. [mm]"""
        from scipy.optimize import brentq
        target = self.preload_kn / self.n_parallel
        h0 = WASHER["cone_height_mm"]
        f_flat = float(self._washer_force_kN(h0))
        if target >= f_flat:
            return h0 + (target - f_flat) / self.contact_stiffness_kN_mm
        return brentq(lambda s: float(self._washer_force_kN(s)) - target, 0.0, h0, xtol=1e-12)

    def force_kN(self, x_mm, v_mm_s):
        s = self.operating_deflection_mm + np.asarray(x_mm, float) / self.n_series
        return (self.n_parallel * self._washer_force_kN(s) - self.preload_kn
                + 1e-3 * self.damping_Ns_mm * v_mm_s)


@dataclass(frozen=True)
class ZenerRubber:
    """Rubber stack as a standard linear solid (Zener), optionally with Coulomb friction.

    One ring is a spring ``k_inf`` in parallel with a Maxwell arm (spring ``k1``, relaxation
    time ``tau``); ``rings`` rings act in series, so stiffnesses divide by the ring count.
    At the drive frequency ``K* = (k_inf + k1 i w tau / (1 + i w tau)) / rings``.

    Parameters
    ----------
    rings : int
        Rings in series. [-]
    k_inf_kN_mm : float
        Equilibrium stiffness of one ring. [kN/mm]
    k1_kN_mm : float
        Maxwell-arm stiffness of one ring. [kN/mm]
    tau_s : float
        Relaxation time. [s]
    scale : float
        Factor on both stiffnesses (amplitude, preload, temperature effects). [-]
    coulomb_kN : float
        Coulomb friction force. [kN]
    """

    rings: int
    k_inf_kN_mm: float = RUBBER_RING["k_inf_kN_mm"]
    k1_kN_mm: float = RUBBER_RING["k1_kN_mm"]
    tau_s: float = RUBBER_RING["tau_s"]
    scale: float = 1.0
    coulomb_kN: float = 0.0
    smoothing_mm_s: float = 1.0
    memoryless = False

    def complex_stiffness(self, omega):
        """``K*`` of the viscoelastic part at angular frequency ``omega`` [rad/s] -> [kN/mm]."""
        iwt = 1j * omega * self.tau_s
        return self.scale * (self.k_inf_kN_mm + self.k1_kN_mm * iwt / (1 + iwt)) / self.rings

    def force_uniform_kN(self, dt_s, x_mm, v_mm_s):
        """Force on a uniform grid starting at rest (Maxwell arm by the bilinear transform)."""
        k_inf = self.scale * self.k_inf_kN_mm / self.rings
        k1 = self.scale * self.k1_kN_mm / self.rings
        # Maxwell arm: F_m(s) = k1 s tau / (1 + s tau) X(s)
        b, a = signal.bilinear([k1 * self.tau_s, 0.0], [self.tau_s, 1.0], fs=1.0 / dt_s)
        f = k_inf * x_mm + signal.lfilter(b, a, x_mm)
        if self.coulomb_kN:
            f = f + self.coulomb_kN * np.tanh(v_mm_s / self.smoothing_mm_s)
        return f

    def steady_force_kN(self, theta, amplitude_mm, omega):
        ks = self.complex_stiffness(omega)
        # x = X sin(theta) -> F = Re(K*) X sin + Im(K*) X cos
        f = amplitude_mm * (ks.real * np.sin(theta) + ks.imag * np.cos(theta))
        if self.coulomb_kN:
            f = f + self.coulomb_kN * np.tanh(amplitude_mm * omega * np.cos(theta)
                                              / self.smoothing_mm_s)
        return f


def describing_function(element, amplitude_mm, frequency_hz, points=2048):
    """First-harmonic stiffness and damping of ``element`` under ``x = X sin(w t)``.

    Parameters
    ----------
    element : element object
        One of this module's elements.
    amplitude_mm : float
        Displacement amplitude X. [mm]
    frequency_hz : float
        Drive frequency. [Hz]
    points : int
        Samples of the one cycle evaluated. [-]

    Returns
    -------
    dict
        ``stiffness_kN_mm`` (K'), ``damping_Ns_mm`` (K''/w), ``loss_factor`` (K''/K'),
        ``mean_force_kN`` (shift of the mean force) and ``thd_pct`` (force harmonics 2-10
        relative to the fundamental).

    Notes
    -----
    ``K' = (1/(pi X)) int F sin(theta) dtheta``, ``K'' = (1/(pi X)) int F cos(theta) dtheta``.
    """
    omega = 2 * np.pi * frequency_hz
    theta = 2 * np.pi * np.arange(points) / points
    if hasattr(element, "steady_force_kN"):
        f = element.steady_force_kN(theta, amplitude_mm, omega)
    else:
        x = amplitude_mm * np.sin(theta)
        v = amplitude_mm * omega * np.cos(theta)
        f = element.force_kN(x, v)
    spec = np.fft.rfft(f) / points * 2
    k_storage = -spec[1].imag / amplitude_mm   # sin component
    k_loss = spec[1].real / amplitude_mm       # cos component
    harmonics = np.abs(spec[2:11])
    return {"stiffness_kN_mm": float(k_storage), "damping_Ns_mm": float(k_loss / omega * 1e3),
            "loss_factor": float(k_loss / k_storage) if k_storage else float("nan"),
            "mean_force_kN": float(spec[0].real / 2),
            "thd_pct": float(100 * np.sqrt(np.sum(harmonics**2)) / abs(spec[1]))}


# --------------------------------------------------------------------------- rig
@dataclass(frozen=True)
class Rig:
    """What the test rig and DAQ do to the signals.

    Parameters
    ----------
    force_snr_db, displacement_snr_db : float
        Signal-to-noise ratio of each channel: dynamic-signal power over white-noise
        power. [dB]
    force_offset_kN, displacement_offset_mm : float
        Scale of the random sensor offsets (uniform in +-scale). [kN], [mm]
    force_drift_kN, displacement_drift_mm : float
        Scale of the random smooth drift over the record (linear + quadratic). [kN], [mm]
    adc_bits : int or None
        DAQ resolution over the full range; None = no quantisation. [-]
    displacement_range_mm : float
        +- full scale of the displacement channel. [mm]
    force_range_kN : float or None
        +- full scale of the force channel; None = auto-ranged to 1.25x the peak force
        (at least 10 kN). [kN]
    startup_cycles : float
        Raised-cosine amplitude ramp at the start. [cycles]
    rampdown_cycles : float
        Raised-cosine amplitude ramp back to rest at the end (a tapered drive). [cycles]
    rest_s : float
        Time at rest (zero displacement, sensors recording) before the drive starts. [s]
    amplitude_shortfall : float
        Mean fraction by which the true amplitude falls short of the commanded one
        (drawn uniformly in [0, 2x]). [-]
    channel_skew_s : float
        Force sampled this long after displacement. [s]
    record_skew : bool
        Whether ``channel_skew_s`` is written to the metadata. [-]
    fixture_mass_kg : float
        Mass between load cell and specimen. [kg]
    clip_fraction : float or None
        Force saturates at preload + this fraction of the dynamic amplitude. [-]
    dropout_blocks : int
        Blocks of lost samples. [-]
    jitter_fraction : float
        Sample-instant jitter (standard deviation) as a fraction of the interval. [-]
    """

    force_snr_db: float = 30.0
    displacement_snr_db: float = 30.0
    force_offset_kN: float = 0.3
    displacement_offset_mm: float = 0.05
    force_drift_kN: float = 0.1
    displacement_drift_mm: float = 0.02
    adc_bits: int | None = 14
    displacement_range_mm: float = 25.0
    force_range_kN: float | None = None
    startup_cycles: float = 2.0
    rampdown_cycles: float = 0.0
    rest_s: float = 0.0
    amplitude_shortfall: float = 0.03
    channel_skew_s: float = 0.0
    record_skew: bool = True
    fixture_mass_kg: float = 0.0
    clip_fraction: float | None = None
    dropout_blocks: int = 0
    jitter_fraction: float = 0.0


IDEAL_RIG = Rig(force_snr_db=np.inf, displacement_snr_db=np.inf, force_offset_kN=0.0,
                displacement_offset_mm=0.0, force_drift_kN=0.0, displacement_drift_mm=0.0,
                adc_bits=None, amplitude_shortfall=0.0)


def _quantise(v, full_scale, bits):
    lsb = 2.0 * full_scale / 2**bits
    return np.clip(np.round(v / lsb) * lsb, -full_scale, full_scale - lsb)


def _noise_sigma(rms, snr_db):
    return 0.0 if not np.isfinite(snr_db) else rms / 10 ** (snr_db / 20)


def simulate_actuator_test(element, frequency_hz, amplitude_mm, preload_kn, *,
                           sample_rate_hz=2000.0, n_cycles=None, rig=Rig(), rng=None,
                           element_kind="spring", rings=1, name=None, extra_meta=None):
    """Simulate one actuator test.

    Parameters
    ----------
    element : element object
        `LinearElement`, `CubicSpring`, `FrictionElement`, `BellevilleStack` or `ZenerRubber`.
    frequency_hz : float
        Drive frequency. [Hz]
    amplitude_mm : float
        Commanded displacement amplitude (the true one falls short by the rig's shortfall). [mm]
    preload_kn : float
        Static mean force. [kN]
    sample_rate_hz : float
        DAQ rate. [Hz]
    n_cycles : int, optional
        Drive cycles after the start-up ramp; default ``max(16, round(4 s * f))``. [-]
    rig : Rig
        Rig and DAQ artefacts.
    rng : numpy.random.Generator
        Random source (required).
    element_kind : str
        ``"spring"`` or ``"rubber"`` (metadata ``element``). [-]
    rings : int
        Ring count (metadata ``rings``). [-]
    name : str, optional
        Record name (metadata ``record``).
    extra_meta : dict, optional
        Further metadata keys (e.g. ``temperature_c``).

    Returns
    -------
    record : ActuatorRecord
        ``time_s, displacement_mm, force_kN`` and canonical metadata.
    truth : dict
        JSON-able ground truth: ``stiffness_kN_mm``, ``damping_Ns_mm``, ``loss_factor``,
        ``amplitude_mm`` (true), ``commanded_amplitude_mm``, ``frequency_hz``, ``preload_kn``,
        ``channel_skew_s``, ``fixture_mass_kg``, ``thd_pct``, ``element_model`` ...
    """
    if rng is None:
        raise InputError("simulate_actuator_test: rng (a numpy.random.Generator) is required")
    if not frequency_hz > 0 or not amplitude_mm > 0 or not sample_rate_hz > 4 * frequency_hz:
        raise InputError(f"simulate_actuator_test: need frequency_hz > 0, amplitude_mm > 0 and "
                         f"sample_rate_hz > 4 frequency_hz; got {frequency_hz}, {amplitude_mm}, "
                         f"{sample_rate_hz}")
    f0, fs = float(frequency_hz), float(sample_rate_hz)
    omega = 2 * np.pi * f0
    if n_cycles is None:
        n_cycles = max(16, int(round(4.0 * f0)))
    shortfall = rig.amplitude_shortfall * rng.uniform(0.0, 2.0)
    amp = float(amplitude_mm) * (1.0 - shortfall)
    t_ramp = rig.startup_cycles / f0
    t_rest = float(rig.rest_s)
    t_down = rig.rampdown_cycles / f0
    t_steady_end = t_ramp + n_cycles / f0  # (drive time, from the end of the rest)
    duration = t_rest + t_steady_end + t_down
    n = int(np.floor(duration * fs)) + 1
    t_nom = np.arange(n) / fs
    if rig.jitter_fraction:
        t_x = t_nom + rng.normal(0.0, rig.jitter_fraction / fs, n)
        t_x[0] = 0.0
        t_x = np.maximum.accumulate(t_x)
    else:
        t_x = t_nom
    t_f = t_x + rig.channel_skew_s
    phase0 = 0.0

    def _ramp(r, length):
        # raised cosine 0 -> 1 over r in [0, 1], with its first two time derivatives
        inside = (r > 0) & (r < 1)
        env = 0.5 * (1 - np.cos(np.pi * np.clip(r, 0.0, 1.0)))
        d1 = np.where(inside, 0.5 * np.pi / length * np.sin(np.pi * r), 0.0)
        d2 = np.where(inside, 0.5 * (np.pi / length) ** 2 * np.cos(np.pi * r), 0.0)
        return env, d1, d2

    def kinematics(t):
        # x = X env(t) sin(w t), env: rest (0), raised-cosine ramp up, steady (1), raised-cosine
        # ramp down (a tapered drive); smooth start from rest
        t = t - t_rest
        env, denv, d2env = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
        if t_ramp > 0:
            env, denv, d2env = _ramp(t / t_ramp, t_ramp)
        else:
            env = np.where(t >= 0, 1.0, 0.0)
        if t_down > 0:
            e2, d1, d2 = _ramp((t - t_steady_end) / t_down, t_down)
            env, denv, d2env = env * (1 - e2), denv * (1 - e2) - env * d1, d2env * (1 - e2) \
                - 2 * denv * d1 - env * d2
        s, c = np.sin(omega * t + phase0), np.cos(omega * t + phase0)
        x = amp * env * s
        v = amp * (denv * s + env * omega * c)
        a = amp * (d2env * s + 2 * denv * omega * c - env * omega**2 * s)
        return x, v, a

    x_true, _, _ = kinematics(t_x)
    xf, vf, af = kinematics(t_f)
    if element.memoryless:
        f_el = element.force_kN(xf, vf)
    else:
        # elements with memory run on a fine uniform grid from rest, then are read at t_f
        over = 4
        t_fine = np.arange(int(np.ceil((t_f.max() + 1.0 / fs) * fs * over)) + 2) / (fs * over)
        xg, vg, _ = kinematics(t_fine)
        fg = element.force_uniform_kN(1.0 / (fs * over), xg, vg)
        f_el = make_interp_spline(t_fine, fg, k=3)(t_f)
    force = preload_kn + f_el + 1e-6 * rig.fixture_mass_kg * af  # kg * mm/s^2 = 1e-6 kN

    steady = (t_x >= t_rest + t_ramp) & (t_x <= t_rest + t_steady_end)
    f_dyn_rms = float(np.std(force[steady]))
    x_rms = amp / np.sqrt(2)
    tr = t_x / max(duration, 1e-12)
    disp = (x_true + rig.displacement_offset_mm * rng.uniform(-1, 1)
            + rig.displacement_drift_mm * (rng.uniform(-1, 1) * tr + rng.uniform(-0.5, 0.5) * tr**2)
            + rng.normal(0.0, 1.0, n) * _noise_sigma(x_rms, rig.displacement_snr_db))
    force = (force + rig.force_offset_kN * rng.uniform(-1, 1)
             + rig.force_drift_kN * (rng.uniform(-1, 1) * tr + rng.uniform(-0.5, 0.5) * tr**2)
             + rng.normal(0.0, 1.0, n) * _noise_sigma(f_dyn_rms, rig.force_snr_db))
    if rig.clip_fraction is not None:
        dyn_amp = np.sqrt(2) * f_dyn_rms
        force = np.minimum(force, preload_kn + rig.clip_fraction * dyn_amp)
    if rig.adc_bits:
        f_range = rig.force_range_kN or max(10.0, 1.25 * float(np.max(np.abs(force))))
        disp = _quantise(disp, rig.displacement_range_mm, rig.adc_bits)
        force = _quantise(force, f_range, rig.adc_bits)
    keep = np.ones(n, bool)
    for _ in range(rig.dropout_blocks):
        length = int(rng.integers(20, 61))
        start = int(rng.integers(int(0.2 * n), max(int(0.2 * n) + 1, n - length - 1)))
        keep[start:start + length] = False
    data = pd.DataFrame({"time_s": t_x[keep], "displacement_mm": disp[keep],
                         "force_kN": force[keep]})
    if name is None:
        name = f"{element_kind}-{rings}r-{f0:g}hz-{amplitude_mm:g}mm-{preload_kn:g}kn"
    meta = {"record": name, "element": element_kind, "rings": int(rings),
            "frequency_hz": f0, "amplitude_mm": float(amplitude_mm),
            "preload_kn": float(preload_kn), "sample_rate_hz": fs,
            "fixture_mass_kg": float(rig.fixture_mass_kg)}
    if rig.record_skew:
        meta["channel_skew_s"] = float(rig.channel_skew_s)
    meta.update(extra_meta or {})
    rec = ActuatorRecord(data=data, meta=meta, source=f"<virtuallab:{name}>",
                         provenance={"format": "virtuallab", "generator": __name__})
    df = describing_function(element, amp, f0)
    truth = {"record": name, "element": element_kind, "rings": int(rings),
             "element_model": type(element).__name__,
             "stiffness_kN_mm": df["stiffness_kN_mm"], "damping_Ns_mm": df["damping_Ns_mm"],
             "loss_factor": df["loss_factor"], "thd_pct": df["thd_pct"],
             "amplitude_mm": amp, "commanded_amplitude_mm": float(amplitude_mm),
             "amplitude_shortfall": float(shortfall), "frequency_hz": f0,
             "preload_kn": float(preload_kn), "channel_skew_s": float(rig.channel_skew_s),
             "fixture_mass_kg": float(rig.fixture_mass_kg), "startup_s": float(t_ramp),
             "rest_s": t_rest, "rampdown_s": float(t_down), "steady_cycles": int(n_cycles),
             "samples_dropped": int(n - keep.sum()), "sample_rate_hz": fs,
             "force_snr_db": float(rig.force_snr_db), "displacement_snr_db":
             float(rig.displacement_snr_db)}
    if isinstance(element, (LinearElement, CubicSpring, FrictionElement)):
        truth["linear_stiffness_kN_mm"] = float(element.stiffness_kN_mm)
        truth["viscous_damping_Ns_mm"] = float(element.damping_Ns_mm)
    if isinstance(element, CubicSpring):
        truth["cubic_kN_mm3"] = float(element.cubic_kN_mm3)
    if getattr(element, "coulomb_kN", 0.0):
        truth["coulomb_kN"] = float(element.coulomb_kN)
    truth["nonlinear"] = bool(df["thd_pct"] > 0.5)
    truth.update({k: v for k, v in (extra_meta or {}).items() if isinstance(v, (int, float, str))})
    return rec, truth


# --------------------------------------------------------------------------- campaign
_SPRING_AMPLITUDES_MM = (0.5, 1.0, 1.5, 2.0)
_RUBBER_RINGS = (1, 6, 12, 23)
_RUBBER_AMPLITUDES_MM = {1: (0.5, 1.0, 2.0, 3.0), 6: (1.0, 2.0, 4.0, 6.0),
                         12: (1.5, 3.0, 6.0, 9.0), 23: (3.0, 6.0, 9.0, 12.0)}
_PRELOADS_KN = (1.5, 5.0, 10.0, 19.0)


def plan_actuator_tests(size="thesis") -> list[dict]:
    """The test matrix: one dict per test (``element, rings, frequency_hz, amplitude_mm,
    preload_kn``).

    ``"thesis"``: springs 1-6 rings x 0.5/1/1.5/2 mm x 5 frequencies (120 tests) and rubbers
    1/6/12/23 rings x 4 amplitudes up to 12 mm x 5 frequencies (80 tests); preloads
    1.5/5/10/19 kN rotate through each stack's tests so every stack sees every preload.
    ``"small"``: 2 spring and 2 rubber configurations at 2 frequencies (8 tests).
    """
    if size not in ("thesis", "small"):
        raise InputError(f"size: expected 'thesis' or 'small', got {size!r}")
    plan = []
    if size == "small":
        for f in (7.0, 19.0):
            plan.append(dict(element="spring", rings=6, frequency_hz=f, amplitude_mm=1.0,
                             preload_kn=5.0))
            plan.append(dict(element="spring", rings=3, frequency_hz=f, amplitude_mm=2.0,
                             preload_kn=10.0))
            plan.append(dict(element="rubber", rings=12, frequency_hz=f, amplitude_mm=6.0,
                             preload_kn=5.0))
            plan.append(dict(element="rubber", rings=6, frequency_hz=f, amplitude_mm=2.0,
                             preload_kn=1.5))
        return plan
    for rings in range(1, 7):
        for ia, a in enumerate(_SPRING_AMPLITUDES_MM):
            for jf, f in enumerate(FREQUENCIES_HZ):
                plan.append(dict(element="spring", rings=rings, frequency_hz=f, amplitude_mm=a,
                                 preload_kn=_PRELOADS_KN[(ia + jf) % 4]))
    for rings in _RUBBER_RINGS:
        for ia, a in enumerate(_RUBBER_AMPLITUDES_MM[rings]):
            for jf, f in enumerate(FREQUENCIES_HZ):
                plan.append(dict(element="rubber", rings=rings, frequency_hz=f, amplitude_mm=a,
                                 preload_kn=_PRELOADS_KN[(ia + 2 * jf) % 4]))
    return plan


_SKEW_S = 5e-4
_FIXTURE_KG = 4.0


def _rig_for(effects, base):
    rig = base
    if "actuator_channel_skew" in effects:
        rig = replace(rig, channel_skew_s=_SKEW_S, record_skew=True)
    if "actuator_unrecorded_skew" in effects:
        rig = replace(rig, channel_skew_s=_SKEW_S, record_skew=False)
    if "actuator_fixture_mass" in effects:
        rig = replace(rig, fixture_mass_kg=_FIXTURE_KG)
    if "actuator_clipping" in effects:
        rig = replace(rig, clip_fraction=0.85)
    if "actuator_dropouts" in effects:
        rig = replace(rig, dropout_blocks=3)
    if "actuator_time_jitter" in effects:
        rig = replace(rig, jitter_fraction=0.1)
    return rig


def _element_for(test, effects, temperature_c):
    kind, rings = test["element"], int(test["rings"])
    preload, f = test["preload_kn"], test["frequency_hz"]
    factor = 1.0
    if "preload_stiffening" in effects:
        factor *= 1.0 + 0.015 * (preload - 1.5)
    if temperature_c is not None:
        factor *= 1.0 - 0.006 * (temperature_c - 20.0)
    if kind == "spring":
        k = SPRING_RING_STIFFNESS_KN_MM / rings * factor
        c = SPRING_RING_DAMPING_NS_MM / rings * factor
        if "thesis_surface" in effects:
            # evaluated at the true amplitude; the caller passes it in test["true_amplitude_mm"]
            x = test["true_amplitude_mm"]
            k = float(thesis_surface_value(THESIS_K_COEFFICIENTS, x, f)) * factor
            c = float(thesis_surface_value(THESIS_C_COEFFICIENTS, x, f)) * factor
        if "belleville_almen_laszlo" in effects:
            return BellevilleStack(n_series=rings, n_parallel=16, preload_kn=preload,
                                   damping_Ns_mm=c)
        if "spring_amplitude_stiffening" in effects:
            # 3/4 k3 X^2 = 0.04 K at 1 mm: +1 % at 0.5 mm, +16 % at 2 mm
            return CubicSpring(k, c, cubic_kN_mm3=0.04 * k / 0.75)
        return LinearElement(k, c)
    scale = factor
    if "rubber_amplitude_softening" in effects:
        scale *= 1.4 / (1.0 + 0.4 * test["true_amplitude_mm"] / rings)
    el = ZenerRubber(rings=rings, scale=scale)
    if "rubber_coulomb_friction" in effects:
        k_abs = abs(el.complex_stiffness(2 * np.pi * f))
        el = replace(el, coulomb_kN=0.08 * k_abs * test["true_amplitude_mm"],
                     smoothing_mm_s=0.01 * 2 * np.pi * f * test["true_amplitude_mm"])
    return el


def generate_actuator_campaign(rng, effects=frozenset(), size="thesis", *, rig=None,
                               sample_rate_hz=2000.0, n_cycles=None):
    """Actuator tests over the thesis test matrix, with ground truth.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random source; each test gets its own spawned child stream.
    effects : iterable of str
        Names from `EFFECTS` to switch on.
    size : str
        ``"thesis"`` (200 tests) or ``"small"`` (8 tests).
    rig : Rig, optional
        Base rig (default `Rig()`: 30 dB SNR, offsets, drift, 14-bit DAQ, 2-cycle ramp,
        ~3 % amplitude shortfall); rig effects are applied on top.
    sample_rate_hz : float
        DAQ rate. [Hz]
    n_cycles : int, optional
        Steady cycles per test (default as in `simulate_actuator_test`). [-]

    Returns
    -------
    list of (ActuatorRecord, dict)
    """
    effects = frozenset(effects or ())
    unknown = sorted(effects - set(EFFECTS))
    if unknown:
        raise InputError(f"unknown actuator effect(s) {unknown}; valid: {sorted(EFFECTS)}")
    plan = plan_actuator_tests(size)
    base = _rig_for(effects, rig or Rig())
    children = rng.spawn(len(plan))
    out = []
    for i, (test, child) in enumerate(zip(plan, children)):
        # the shortfall draw happens inside simulate_actuator_test; amplitude-dependent
        # elements need the true amplitude first, so draw it from a copy of the stream
        probe = np.random.default_rng(child.bit_generator.seed_seq.spawn(1)[0])
        temperature = (float(np.round(probe.uniform(15.0, 45.0), 1))
                       if "temperature_softening" in effects else None)
        shortfall_state = child.bit_generator.state
        shortfall = base.amplitude_shortfall * child.uniform(0.0, 2.0)
        child.bit_generator.state = shortfall_state
        test = dict(test, true_amplitude_mm=test["amplitude_mm"] * (1.0 - shortfall))
        element = _element_for(test, effects, temperature)
        extra = {"temperature_c": temperature} if temperature is not None else {}
        name = (f"{i:03d}-{test['element']}-{test['rings']}r-{test['frequency_hz']:g}hz-"
                f"{test['amplitude_mm']:g}mm-{test['preload_kn']:g}kn")
        rec, truth = simulate_actuator_test(
            element, test["frequency_hz"], test["amplitude_mm"], test["preload_kn"],
            sample_rate_hz=sample_rate_hz, n_cycles=n_cycles, rig=base, rng=child,
            element_kind=test["element"], rings=test["rings"], name=name, extra_meta=extra)
        truth["effects"] = sorted(effects)
        out.append((rec, truth))
    return out
