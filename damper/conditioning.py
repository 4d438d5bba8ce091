"""Signal conditioning of actuator tests: from raw channels to whole steady-state cycles.

`condition` takes plain arrays (time, displacement, force and optionally velocity) and
returns a `Conditioned` object: uniform time base, drift removed, both channels low-passed
by the *same* zero-phase filter, channel skew and fixture inertia corrected, velocity (and
acceleration) derived where needed, and the record cut into whole steady-state drive cycles
with the start-up transient dropped. Each step is recorded in ``steps`` only after it
succeeded.

Choices, and why:

- Drift is removed as a quadratic in time fitted *jointly* with the drive sinusoid, so the
  sinusoid does not leak into the trend.
- Both channels go through one zero-phase Butterworth low-pass (order 4, second-order
  sections, forward-backward: zero phase, squared magnitude) at ``min(5 f0, 0.45 fs)``; its
  gain at ``f0`` is 1 within 1e-5 and, being identical for force and displacement, cancels in
  every stiffness and damping ratio. Filtering one channel only would bias both K and C. The
  edge is a compromise: velocity derived from noisy displacement carries noise growing as
  ``f^3/2`` up to the edge, which biases regression-based C low by the noise-to-signal power
  ratio (0.6 % at 19 Hz with a 10 f0 edge and 30 dB SNR, 0.08 % with 5 f0); harmonics 2-4
  pass nearly unchanged and the diagnostics divide the known gain ``|H(k f0)|^2`` out.
- No high-pass: the thesis high-passed against drift, but a high-pass near the drive
  frequency rings for several cycles at each end of the record (and after the start-up
  ramp), which corrupts those cycles' K and C by up to percents. Drift is removed by the
  fitted trend instead, and every per-cycle estimator carries its own cycle mean.
- Velocity from displacement: central difference of the filtered displacement, which has no
  phase error at all (its response ``i sin(w dt)/dt`` is purely imaginary); its gain error
  ``sin(w dt)/(w dt) - 1`` (-6e-4 at 19 Hz and 2 kHz) is divided out at ``f0``.
- Whole cycles start at the displacement maxima of the fitted drive, where the velocity is zero,
  so a loop that is one sample short or long changes its area only to second order.
- Any drive frequency (no floor or ceiling in Hz; at least `MIN_SAMPLES_PER_CYCLE` samples a
  cycle): a spectral peak first, then a sine fit over the steady cycles (and, with fewer than
  five of them, under a free envelope over the ramps too), so that a tapered envelope, a
  smoothing filter or a mean offset does not bias it. A metadata frequency is only compared:
  a mismatch is a QC note with the number (``strict`` refuses it).
- Steady cycles come from the measured amplitude envelope (`steady_plateau`): rest, ramp-up
  and ramp-down cycles are excluded and counted; the drift is then re-fitted on the steady
  span, because a constant-amplitude sinusoid misfits the ramps and the misfit would leak into
  a whole-record trend.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy import signal
from scipy.fft import next_fast_len, rfft
from scipy.interpolate import make_interp_spline

from labdata.errors import InputError

from .lsq import batched_lstsq, lstsq, range_lstsq, solve_normal
from .numba_kernels import (chirp_normal_equations, drift_normal_equations, filtfilt_odd,
                            harmonic_normal_equations, solve_small)

__all__ = ["Conditioned", "condition", "estimate_frequency", "velocity_from_displacement",
           "acceleration_from_displacement", "lowpass_sos", "check_clipping",
           "correct_channel_skew", "cycle_samples", "zero_phase_filter", "sos_response",
           "steady_plateau", "MIN_CYCLES", "RELIABLE_CYCLES", "FREQUENCY_TOLERANCE",
           "MIN_SAMPLES_PER_CYCLE", "FEW_SAMPLES_PER_CYCLE"]

MIN_CYCLES = 2              # whole steady cycles the estimators need (intervals: n - 1 df)
RELIABLE_CYCLES = 5         # fewer steady cycles than this get a QC warning
FREQUENCY_TOLERANCE = 0.02  # relative data/metadata disagreement beyond which QC warns
MIN_SAMPLES_PER_CYCLE = 8   # below this the drive's harmonics cannot be resolved: refused
FEW_SAMPLES_PER_CYCLE = 20  # below this (after the low-pass) a QC note says so
_GAP_FACTOR = 1.5           # an interval this many times the median one is a gap
_JITTER_TOL = 1e-3          # relative spread of intervals that calls for resampling


@dataclass
class Conditioned:
    """Conditioned signals of one record (uniform grid; whole cycles in ``cycles``).

    Attributes
    ----------
    time_s, displacement_mm, force_kN, velocity_mm_s, acceleration_mm_s2 : ndarray
        Uniform, drift-free, low-passed signals (force corrected for skew and fixture mass).
    valid : ndarray of bool
        Samples not affected by gaps, NaNs or filter edges.
    frequency_hz : float
        Drive frequency estimated from the displacement. [Hz]
    sample_rate_hz : float
        Sample rate of the uniform grid. [Hz]
    phase_rad : float
        Phase of the drive: ``x ~ X cos(w (t - time_ref_s) - phase)``. [rad]
    time_ref_s : float
        Time origin of ``phase_rad``. [s]
    cycles : ndarray of int, shape (n, 2)
        ``[start, stop)`` sample indices of the whole steady-state cycles kept.
    cycle_amplitude_mm : ndarray
        Displacement amplitude of each kept cycle. [mm]
    amplitude_mm : float
        Measured displacement amplitude (median over kept cycles). [mm]
    mean_force_kN, mean_displacement_mm : float
        Static force (measured preload) and mean position. [kN], [mm]
    band_hz : tuple of float
        Pass band of the filter. [Hz]
    sos : ndarray
        The filter's second-order sections (applied forward and backward).
    filter_rate_hz : float
        Sample rate the filter ran at (before decimation). [Hz]
    decimation : int
        Decimation factor applied after filtering. [-]
    full_rate : tuple of ndarray
        Filtered displacement [mm] and velocity [mm/s] before decimation (sample ``j`` of the
        decimated grid is sample ``j * decimation`` here).
    dropped_cycles : dict
        Counts of cycles dropped, by reason (``ramp_up``: start-up / rest cycles before the
        steady plateau of the amplitude envelope, ``ramp_down``: tapering cycles after it,
        ``off_amplitude``: cycles inside the plateau off its amplitude, ``edge``, ``invalid``).
    steps : list of str
        Processing steps applied, in order.
    metadata_frequency_hz : float or None
        Drive frequency the metadata gave (only compared with the data). [Hz]
    qc : list of (str, str, str)
        ``(code, severity, message)`` quality notes (frequency mismatch, few cycles, few
        samples a cycle, metadata estimated from the data).
    """

    time_s: np.ndarray
    displacement_mm: np.ndarray
    force_kN: np.ndarray
    velocity_mm_s: np.ndarray
    acceleration_mm_s2: np.ndarray
    valid: np.ndarray
    frequency_hz: float
    sample_rate_hz: float
    phase_rad: float
    time_ref_s: float
    cycles: np.ndarray
    cycle_amplitude_mm: np.ndarray
    amplitude_mm: float
    mean_force_kN: float
    mean_displacement_mm: float
    band_hz: tuple
    sos: np.ndarray = None
    filter_rate_hz: float = None
    decimation: int = 1
    full_rate: tuple = None
    channel_skew_s: float = 0.0
    fixture_mass_kg: float = 0.0
    dropped_cycles: dict = field(default_factory=dict)
    steps: list = field(default_factory=list)
    name: str = "record"
    metadata_frequency_hz: float = None
    qc: list = field(default_factory=list)
    _trig: tuple = field(default=None, repr=False)
    # per-cycle [1, cos, sin] fits of displacement and force on the kept cycles, computed by
    # `condition` with exactly the harmonic estimator's regressors (None: not shared)
    _cycle_fit: tuple = field(default=None, repr=False)
    _cycle_index: tuple = field(default=None, repr=False)

    @property
    def omega(self) -> float:
        """Drive angular frequency. [rad/s]"""
        return 2 * np.pi * self.frequency_hz

    @property
    def n_cycles(self) -> int:
        return int(len(self.cycles))

    def filter_gain(self, frequency_hz):
        """Gain of the forward-backward filter (``|H|^2``) at ``frequency_hz`` [Hz]."""
        return np.abs(sos_response(self.sos, frequency_hz,
                                   self.filter_rate_hz or self.sample_rate_hz)) ** 2

    def filtered_regressors(self, funcs):
        """Nonlinear regressors ``g(x, xdot)`` band-limited exactly like the force.

        Each ``g`` is evaluated at the filter's full rate on the filtered displacement and
        velocity, passed through the same zero-phase low-pass and decimated like the
        channels, so that ``filt(F) = sum b_j filt(g_j)`` holds for ``F = sum b_j g_j``.

        Parameters
        ----------
        funcs : sequence of callables ``g(x_mm, v_mm_s) -> ndarray``

        Returns
        -------
        ndarray, shape (n_samples, len(funcs))
        """
        x, v = self.full_rate if self.full_rate is not None else (self.displacement_mm,
                                                                  self.velocity_mm_s)
        raw = np.column_stack([g(x, v) for g in funcs])
        out = zero_phase_filter(self.sos, raw, self.filter_rate_hz or self.sample_rate_hz,
                                self.frequency_hz)
        return out[::self.decimation]

    def cycle_fit(self):
        """Per-cycle ``[1, cos, sin]`` coefficients of displacement and force, when `condition`
        computed them with the estimators' regressors on these very arrays (else None)."""
        fit = self._cycle_fit
        if fit is None or fit[2] is not self.displacement_mm or fit[3] is not self.force_kN \
                or fit[4] is not self.cycles:
            return None
        return fit[0], fit[1]

    def cycle_index(self):
        """Sample indices of the kept cycles and the cycle label of each (read-only)."""
        # every estimator and diagnostic asks for it: built once per ``cycles`` array
        cached = self._cycle_index
        if cached is None or cached[0] is not self.cycles:
            idx, labels = cycle_samples(self.cycles)
            idx.setflags(write=False)
            labels.setflags(write=False)
            cached = self._cycle_index = (self.cycles, (idx, labels))
        return cached[1]

    @property
    def theta(self) -> np.ndarray:
        """Drive phase ``w (t - time_ref_s)`` of every sample. [rad]"""
        if self._trig is None:
            self._make_trig()
        return self._trig[0]

    @property
    def cos_theta(self) -> np.ndarray:
        if self._trig is None:
            self._make_trig()
        return self._trig[1]

    @property
    def sin_theta(self) -> np.ndarray:
        if self._trig is None:
            self._make_trig()
        return self._trig[2]

    def _make_trig(self):
        th = self.omega * (self.time_s - self.time_ref_s)
        self._trig = (th, np.cos(th), np.sin(th))


def cycle_samples(bounds):
    """Sample indices covered by ``[start, stop)`` rows of ``bounds`` and their row labels."""
    lengths = bounds[:, 1] - bounds[:, 0]
    labels = np.repeat(np.arange(len(lengths)), lengths)
    offsets = np.repeat(bounds[:, 0] - np.concatenate(([0], np.cumsum(lengths)[:-1])), lengths)
    return np.arange(int(lengths.sum())) + offsets, labels


# ------------------------------------------------------------------ elementary operations
def lowpass_sos(frequency_hz, sample_rate_hz, order=4):
    """The low-pass used for every channel.

    Parameters
    ----------
    frequency_hz : float
        Drive frequency f0. [Hz]
    sample_rate_hz : float
        Sample rate fs. [Hz]
    order : int
        Butterworth order. [-]

    Returns
    -------
    sos : ndarray
        Second-order sections.
    band : tuple of float
        ``(0, min(5 f0, 0.45 fs))``. [Hz]
    """
    hi = min(5.0 * frequency_hz, 0.45 * sample_rate_hz)
    return _butter_lowpass(int(order), float(hi), float(sample_rate_hz)).copy(), (0.0, hi)


@lru_cache(maxsize=256)
def _butter_lowpass(order, cutoff_hz, sample_rate_hz):
    """``scipy.signal.butter(order, cutoff_hz, fs=sample_rate_hz, output="sos")``, read-only and
    cached per design (a record's drive frequency and rate repeat across a campaign)."""
    sos = signal.butter(order, cutoff_hz, btype="lowpass", fs=sample_rate_hz, output="sos")
    sos.setflags(write=False)
    return sos


@lru_cache(maxsize=64)
def _hann(n):
    w = signal.windows.hann(n)
    w.setflags(write=False)
    return w


def sos_response(sos, frequency_hz, sample_rate_hz):
    """Complex response of second-order sections at the given frequencies
    (`scipy.signal.sosfreqz`).

    Parameters
    ----------
    sos : ndarray, shape (n, 6)
        Second-order sections.
    frequency_hz : float or array
        Frequencies. [Hz]
    sample_rate_hz : float
        Sample rate. [Hz]

    Returns
    -------
    ndarray of complex
    """
    f = np.atleast_1d(np.asarray(frequency_hz, float))
    return signal.sosfreqz(np.asarray(sos, float), worN=f, fs=sample_rate_hz)[1]


def zero_phase_filter(sos, data, sample_rate_hz, frequency_hz):
    """Forward-backward SOS filtering along axis 0, padded by half a drive cycle (odd
    extension: value and slope continuous at the ends)."""
    pad = min(int(0.5 * sample_rate_hz / frequency_hz), data.shape[0] - 1)
    sos = np.asarray(sos, float)
    data = np.asarray(data, float)
    if sos.shape != (2, 6) or data.ndim not in (1, 2) or pad < 1:
        return signal.sosfiltfilt(sos, data, axis=0, padtype="odd", padlen=pad)
    # scipy.signal.sosfiltfilt(sos, data, axis=0, padtype="odd", padlen=pad), the same
    # arithmetic in one compiled pass over all channels (see damper.numba_kernels), with the
    # filter's initial state cached per design (``sosfilt_zi`` solves a linear system on
    # every call)
    zi = _sosfilt_zi(sos.tobytes(), sos.shape[0])
    cols = np.ascontiguousarray(data if data.ndim == 2 else data[:, None])
    out = filtfilt_odd(np.ascontiguousarray(sos), cols, pad, zi)
    return out if data.ndim == 2 else out[:, 0]


@lru_cache(maxsize=256)
def _sosfilt_zi(sos_bytes, n_sections):
    """``scipy.signal.sosfilt_zi`` of the sections, read-only and cached per design."""
    zi = signal.sosfilt_zi(np.frombuffer(sos_bytes, float).reshape(n_sections, 6))
    zi.setflags(write=False)
    return zi


def velocity_from_displacement(x_mm, sample_rate_hz, frequency_hz):
    """Velocity by central differences, gain-corrected at the drive frequency.

    Parameters
    ----------
    x_mm : ndarray
        Displacement on a uniform grid (filtered). [mm]
    sample_rate_hz : float
        Sample rate. [Hz]
    frequency_hz : float
        Drive frequency at which the gain is made exact. [Hz]

    Returns
    -------
    ndarray
        Velocity. [mm/s]

    Notes
    -----
    ``v_i = (x_{i+1} - x_{i-1}) / (2 dt) * (w dt) / sin(w dt)``. The central difference has the
    response ``i sin(w dt) / dt``: zero phase error at every frequency; the factor makes its gain
    exact at ``w = 2 pi f0``. At the end samples one-sided differences are used (those samples
    lie outside the kept cycles).
    """
    dt = 1.0 / sample_rate_hz
    wdt = 2 * np.pi * frequency_hz * dt
    return np.gradient(x_mm, dt) * (wdt / np.sin(wdt))


def acceleration_from_displacement(x_mm, sample_rate_hz, frequency_hz):
    """Acceleration by the three-point second difference, gain-corrected at ``f0``.

    Parameters
    ----------
    x_mm : ndarray
        Displacement on a uniform grid (filtered). [mm]
    sample_rate_hz : float
        Sample rate. [Hz]
    frequency_hz : float
        Drive frequency. [Hz]

    Returns
    -------
    ndarray
        Acceleration. [mm/s^2]

    Notes
    -----
    ``a_i = (x_{i+1} - 2 x_i + x_{i-1}) / dt^2 * ((w dt / 2) / sin(w dt / 2))^2``; the stencil's
    response ``-(2 sin(w dt/2)/dt)^2`` is real (no phase error).
    """
    dt = 1.0 / sample_rate_hz
    half = np.pi * frequency_hz * dt
    a = np.empty_like(x_mm)
    a[1:-1] = (x_mm[2:] - 2 * x_mm[1:-1] + x_mm[:-2]) / dt**2
    a[0], a[-1] = a[1], a[-2]
    return a * (half / np.sin(half)) ** 2


def _harmonic_design(t, omega, poly=0):
    cols = [np.ones_like(t)] + [t**p for p in range(1, poly + 1)]
    cols += [np.cos(omega * t), np.sin(omega * t)]
    return np.column_stack(cols)


def estimate_frequency(time_s, x, f_min_hz=None):
    """Drive frequency of a (uniformly sampled) displacement record.

    Parameters
    ----------
    time_s : ndarray
        Uniform sample times. [s]
    x : ndarray
        Displacement. [mm]
    f_min_hz : float, optional
        Lowest frequency searched; default 1.5 cycles over the record (slower content is drift,
        not a drive: no fixed floor in Hz). [Hz]

    Returns
    -------
    frequency_hz : float
    amplitude_mm : float
        Amplitude of the spectral peak's sinusoid. [mm]
    residual_rms_mm : float
        RMS of everything else (noise, harmonics, drift beyond linear). [mm]

    Notes
    -----
    Peak of the Hann-windowed, twice zero-padded spectrum of the linearly detrended record,
    refined by parabolic interpolation of the log magnitude (error well below 1e-3 of a bin
    for a clean peak of constant amplitude). A tapered or transient envelope shifts this peak
    (by a fraction of a bin): `condition` re-estimates the frequency by a sine fit over the
    steady cycles only, which the envelope does not bias.
    """
    n = len(x)
    dt = (time_s[-1] - time_s[0]) / (n - 1)
    tc = time_s - time_s.mean()
    slope = float(np.dot(tc, x) / np.dot(tc, tc))  # tc is centred: closed-form line fit
    xd = x - x.mean() - slope * tc
    nfft = next_fast_len(2 * n)
    win = _hann(n)
    spec = np.abs(rfft(xd * win, nfft))
    freqs = np.arange(len(spec)) / (nfft * dt)
    if f_min_hz is None:
        f_min_hz = 1.5 / max(n * dt, 1e-300)
    spec[freqs < f_min_hz] = 0.0
    k = int(np.argmax(spec))
    shift = 0.0
    if 0 < k < len(spec) - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
        la, lb, lc = np.log(spec[k - 1]), np.log(spec[k]), np.log(spec[k + 1])
        denom = la - 2 * lb + lc
        shift = 0.5 * (la - lc) / denom if denom else 0.0
        peak = np.exp(lb - 0.25 * (la - lc) * shift)
    else:
        peak = spec[k]
    amp = float(2 * peak / win.sum())
    resid = float(np.sqrt(max(np.var(xd) - amp**2 / 2, 0.0)))
    return float((k + shift) / (nfft * dt)), amp, resid


def _driven_span(x):
    """Slice of ``x`` without its leading and trailing runs at one constant value (rest)."""
    n = len(x)
    moved = np.flatnonzero(x != x[0])
    i0 = max(int(moved[0]) - 1, 0) if len(moved) else 0
    moved = np.flatnonzero(x != x[-1])
    i1 = min(int(moved[-1]) + 2, n) if len(moved) else n
    return slice(i0, i1) if i1 - i0 >= 64 else slice(0, n)


def check_clipping(force_kN, name="record", channel="force_kN", min_fraction=0.002):
    """Raise `InputError` when a channel sits on a rail while the drive keeps going.

    A clipped channel spends many samples at exactly its extreme value while the fitted
    fundamental overshoots that value. Quantisation alone puts a few samples per cycle at the
    extreme but never lets the fundamental overshoot it by more than a few steps, so both
    conditions are required, and the samples at the rail must lie in more than one run (a
    rail cuts every cycle; one flat peak, e.g. a dwell at the first turn, is not clipping).

    Parameters
    ----------
    force_kN : ndarray
        Raw channel (uniformly sampled). [kN]
    name : str
        Record name for the message.
    channel : str
        Channel name for the message.
    min_fraction : float
        Fraction of samples at one rail that counts as clipping. [-]
    """
    f = np.asarray(force_kN, float)
    n = len(f)
    fmax, fmin = float(f.max()), float(f.min())
    span = fmax - fmin
    if span == 0:
        return
    need = max(5, min_fraction * n)
    # fast exit: a channel that is not clipped rarely repeats its extreme value; 1e-3 of the
    # span is far more than any quantisation step of a usable DAQ
    near = 1e-3 * span
    if (np.count_nonzero(f >= fmax - near) < need
            and np.count_nonzero(f <= fmin + near) < need):
        return
    d = np.abs(np.diff(np.unique(f)))
    step = float(d.min()) if len(d) else 0.0
    tol = max(1e-9 * span, 0.5 * step)
    tc = np.arange(n) - n / 2.0
    # the fundamental: strongest spectral line
    spec = np.abs(np.fft.rfft(f - f.mean()))
    k = int(np.argmax(spec[1:])) + 1
    w = 2 * np.pi * k / n
    design = np.column_stack([np.ones(n), tc, np.cos(w * tc), np.sin(w * tc)])
    coef = lstsq(design, f)
    fit = design @ coef
    amp = float(np.hypot(coef[2], coef[3]))
    for side, extreme, at_rail, overshoot in (
            ("upper", f.max(), f >= f.max() - tol, fit.max() - f.max()),
            ("lower", f.min(), f <= f.min() + tol, f.min() - fit.min())):
        count = int(at_rail.sum())
        # a rail cuts every cycle: samples at the extreme in one run only are one flat peak
        runs = int(np.count_nonzero(np.diff(at_rail.astype(np.int8)) == 1) + at_rail[0])
        if count >= need and runs >= 2 and overshoot > max(3 * step, 0.02 * amp):
            unit = channel.rsplit("_", 1)[-1] if "_" in channel else ""
            reach = extreme + (overshoot if side == "upper" else -overshoot)
            raise InputError(
                f"{name}: channel {channel!r} is clipped at its {side} rail {extreme:.6g} {unit} "
                f"({count} samples, {100 * count / n:.1f} % of the record, sit on it while the "
                f"drive sinusoid would reach {reach:.6g} {unit}); stiffness and damping from a "
                "clipped channel would be wrong")


def correct_channel_skew(time_s, force_kN, skew_s):
    """Force at the displacement instants, given force sampled ``skew_s`` later.

    Parameters
    ----------
    time_s : ndarray
        Displacement sample instants. [s]
    force_kN : ndarray
        Force, each sample taken at ``time_s + skew_s``. [kN]
    skew_s : float
        Channel skew. [s]

    Returns
    -------
    ndarray
        Force interpolated (cubic spline) at ``time_s``. [kN]
    """
    spline = make_interp_spline(time_s + skew_s, force_kN, k=3)
    return spline(time_s)


# ------------------------------------------------------------------ the pipeline
def _as_float(a, what, name):
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1:
        raise InputError(f"{name}: {what} must be one-dimensional, got shape {arr.shape}")
    return arr


def condition(time_s, displacement_mm, force_kN, *, frequency_hz=None, velocity_mm_s=None,
              channel_skew_s=0.0, fixture_mass_kg=0.0, min_cycles=MIN_CYCLES,
              frequency_tolerance=FREQUENCY_TOLERANCE, commanded_amplitude_mm=None,
              name="record", strict=False):
    """Condition one actuator test.

    Parameters
    ----------
    time_s : array
        Sample instants (jitter and gaps allowed). [s]
    displacement_mm : array
        Displacement, positive compressing the specimen. [mm]
    force_kN : array
        Load-cell force, same sign convention. [kN]
    frequency_hz : float, optional
        Drive frequency from the metadata; only compared with the one estimated from the data
        (a mismatch is a QC warning with the number; refused in ``strict`` mode). [Hz]
    velocity_mm_s : array, optional
        Measured velocity (filtered like the other channels); derived when absent. [mm/s]
    channel_skew_s : float
        Force sampled this long after displacement (metadata); corrected. [s]
    fixture_mass_kg : float
        Mass between load cell and specimen; its inertia ``m xddot`` is subtracted. [kg]
    min_cycles : int
        Fewest whole steady-state cycles accepted. [-]
    frequency_tolerance : float
        Relative disagreement of data and ``frequency_hz`` beyond which QC warns. [-]
    commanded_amplitude_mm : float, optional
        Only recorded (results are labelled by the measured amplitude). [mm]
    name : str
        Record name used in error messages.
    strict : bool
        Refuse (InputError) a frequency mismatch beyond ``frequency_tolerance`` and a record
        with fewer than `RELIABLE_CYCLES` steady cycles, instead of a QC warning.

    Returns
    -------
    Conditioned

    Raises
    ------
    InputError
        Unequal or too short channels, non-increasing time, no motion, clipped force, fewer
        than `MIN_SAMPLES_PER_CYCLE` samples a cycle, fewer than ``min_cycles`` steady cycles
        (in ``strict`` mode also a frequency mismatch or fewer than `RELIABLE_CYCLES`).

    Notes
    -----
    Fixture inertia: the load cell pushes the fixture mass ``m`` that pushes the specimen, so
    ``F_measured - F_specimen = m xddot`` and ``F_specimen = F_measured - m xddot``
    (``kg mm/s^2 = 1e-6 kN``). Uncorrected, the apparent stiffness is ``K - m w^2``.
    """
    t = _as_float(time_s, "time_s", name)
    x = _as_float(displacement_mm, "displacement_mm", name)
    f = _as_float(force_kN, "force_kN", name)
    v_in = None if velocity_mm_s is None else _as_float(velocity_mm_s, "velocity_mm_s", name)
    if not (len(t) == len(x) == len(f)) or (v_in is not None and len(v_in) != len(t)):
        raise InputError(f"{name}: channels differ in length (time_s {len(t)}, displacement_mm "
                         f"{len(x)}, force_kN {len(f)})")
    steps = []
    finite = np.isfinite(t) & np.isfinite(x) & np.isfinite(f)
    if v_in is not None:
        finite &= np.isfinite(v_in)
    n_nan = int((~finite).sum())
    if n_nan:
        t, x, f = t[finite], x[finite], f[finite]
        v_in = None if v_in is None else v_in[finite]
        steps.append(f"dropped {n_nan} samples with NaN (treated as a gap)")
    if len(t) < 64:
        raise InputError(f"{name}: only {len(t)} valid samples; an actuator test needs at "
                         f"least {min_cycles} whole cycles of many samples each")
    dt_all = np.diff(t)
    if np.any(dt_all <= 0):
        i = int(np.argmax(dt_all <= 0))
        raise InputError(f"{name}: time_s is not increasing at sample {i + 1} "
                         f"({t[i]:.6g} s then {t[i + 1]:.6g} s)")
    if np.ptp(x) == 0:
        raise InputError(f"{name}: displacement_mm shows no motion (constant {x[0]:.6g} mm); "
                         "stiffness and damping need a driven displacement")
    if np.ptp(f) == 0:
        raise InputError(f"{name}: force_kN is constant ({f[0]:.6g} kN): the load cell shows no "
                         "response to the drive (disconnected or saturated channel?)")
    dt = float(np.median(dt_all))
    fs = 1.0 / dt
    gap = dt_all > _GAP_FACTOR * dt
    if float(dt_all.max() - dt_all.min()) < 1e-6 * dt:
        jitter = 0.0  # the common case: a uniform clock
    else:
        jitter = float(np.std(dt_all[~gap]) / dt) if np.any(~gap) else 0.0

    # --- uniform grid (and skew correction in the same interpolation) ---------------------
    skew = float(channel_skew_s or 0.0)
    if gap.any() or jitter > _JITTER_TOL or skew:
        tu = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
        valid = np.ones(len(tu), bool)
        if gap.any():
            for i in np.flatnonzero(gap):
                valid[(tu > t[i]) & (tu < t[i + 1])] = False
            steps.append(f"{int(gap.sum())} time gaps ({int((~valid).sum())} samples) marked "
                         "invalid")
        xu = make_interp_spline(t, x, k=3)(tu)
        fu = make_interp_spline(t + skew, f, k=3)(tu)
        vu = None if v_in is None else make_interp_spline(t, v_in, k=3)(tu)
        if skew:
            valid &= (tu >= t[0] + max(skew, 0) + 2 * dt) & (tu <= t[-1] + min(skew, 0) - 2 * dt)
            steps.append(f"force re-sampled at the displacement instants (channel skew "
                         f"{skew * 1e3:.4g} ms corrected)")
        if jitter > _JITTER_TOL:
            steps.append(f"resampled to a uniform {fs:.6g} Hz grid (sample-interval jitter "
                         f"{100 * jitter:.2g} %)")
        t, x, f, v_in = tu, xu, fu, vu
    else:
        valid = np.ones(len(t), bool)
        t = t[0] + dt * np.arange(len(t))

    # --- drive frequency, motion and clipping checks --------------------------------------
    # (an all-True mask would only copy the arrays: the same values either way)
    whole = bool(valid.all())
    tv, xv, fv = (t, x, f) if whole else (t[valid], x[valid], f[valid])
    ok = np.flatnonzero(valid)
    if whole or ok[-1] - ok[0] + 1 == len(ok):
        f_est, x_amp, x_res = estimate_frequency(tv, xv)
    else:
        # gaps inside the record: the spectral estimate needs a uniform grid (dropping the
        # gap samples makes the phase jump at every gap and smears the peak until the drive
        # looks like noise), so each gap is bridged by a straight line between its valid
        # neighbours, which stays within the data however long the gap (a cubic bridge
        # over a long gap can swing far outside it)
        span_ok = slice(ok[0], ok[-1] + 1)
        tg = t[span_ok]
        f_est, x_amp, x_res = estimate_frequency(tg, np.interp(tg, t[valid], x[valid]))
    if x_amp < 1e-4 or x_amp < 3.0 * x_res:
        raise InputError(f"{name}: displacement_mm shows no drive motion: the strongest "
                         f"sinusoid ({f_est:.3g} Hz) has amplitude {x_amp:.3g} mm against "
                         f"{x_res:.3g} mm RMS of everything else")
    qc = []
    spc = fs / f_est
    if spc < MIN_SAMPLES_PER_CYCLE:
        raise InputError(f"{name}: only {spc:.3g} samples a drive cycle ({fs:.4g} Hz sampling, "
                         f"drive {f_est:.4g} Hz); at least {MIN_SAMPLES_PER_CYCLE} are needed to "
                         "resolve the loop (resample the test faster)")
    if spc < FEW_SAMPLES_PER_CYCLE:
        qc.append(("few_samples_per_cycle", "warning",
                   f"{spc:.3g} samples a drive cycle: the low-pass edge sits at "
                   f"{min(5.0, 0.45 * spc):.2g} f0, so harmonics above it are lost and the "
                   "distortion and friction diagnostics see only part of the loop"))
    steps.append(f"drive frequency {f_est:.6g} Hz estimated from the displacement (spectral "
                 "peak; re-fitted on the steady cycles below)")
    # a rest period (the actuator holding still before or after the drive) sits at one value
    # that may be the stroke's extreme: it is not a rail, so it is left out of the check
    moving = _driven_span(xv)
    share = 0.002 * len(xv) / max(moving.stop - moving.start, 1)  # the same sample count
    check_clipping(fv[moving], name=name, channel="force_kN", min_fraction=share)
    check_clipping(xv[moving], name=name, channel="displacement_mm", min_fraction=share)
    if moving.start > 0 or moving.stop < len(xv):
        steps.append(f"rest at the record's ends ({moving.start} samples before, "
                     f"{len(xv) - moving.stop} after the drive) left out of the clipping check")
    omega = 2 * np.pi * f_est
    cycles_total = (t[-1] - t[0]) * f_est
    if cycles_total < min_cycles + 2:
        raise InputError(f"{name}: the record holds {cycles_total:.1f} drive cycles; at least "
                         f"{min_cycles} whole steady-state cycles (plus one at each end for the "
                         "filter) are needed")

    # --- identical zero-phase low-pass on every channel ----------------------------------
    # (on the raw channels: offsets and drift pass the low-pass unchanged and are removed
    # after decimation, where the trend fit is cheap)
    sos, band = lowpass_sos(f_est, fs)
    chans = np.column_stack([x, f] + ([v_in] if v_in is not None else []))
    chans = zero_phase_filter(sos, chans, fs, f_est)
    steps.append(f"zero-phase Butterworth low-pass at {band[1]:.4g} Hz (order 4, "
                 "forward-backward) on all channels")
    if not valid.all():
        # a gap's interpolated samples smear over the filter's memory: ~one cycle each side
        reach = int(np.ceil(fs / f_est))
        bad = np.convolve((~valid).astype(float), np.ones(2 * reach + 1), mode="same") > 0
        valid = valid & ~bad
    x_full = chans[:, 0]
    acc_full = acceleration_from_displacement(x_full, fs, f_est)
    if v_in is not None:
        v_full = chans[:, 2]
        steps.append("measured velocity channel used (filtered like the others)")
    else:
        v_full = velocity_from_displacement(x_full, fs, f_est)
        steps.append("velocity from the filtered displacement (central difference, gain "
                     "corrected at the drive frequency)")

    # --- decimation: after the low-pass the band ends at 5 f0, so ~40 samples per cycle
    # carry all of it; velocity and acceleration were taken at the full rate first
    t_ref = float(t.mean() if valid.all() else t[valid].mean())
    tc_full = t - t_ref
    span = max(float(np.ptp(tc_full)), dt)
    fs_filter = fs
    q = max(1, int(fs // (40.0 * f_est)))
    t, tc, valid = t[::q], tc_full[::q], valid[::q]
    xf, ff, vf, acc = x_full[::q], chans[::q, 1], v_full[::q], acc_full[::q]
    if q > 1:
        fs = fs / q
        steps.append(f"decimated by {q} to {fs:.6g} Hz after the low-pass (no aliasing: the "
                     "filter passes nothing above 5 f0)")

    # --- drift: quadratic trend fitted jointly with the drive sinusoid --------------------
    u = tc / span
    uu = u * u
    uf = tc_full / span
    raw = (xf, ff, vf, acc)

    def detrend(use, omega_d, cos_d=None, sin_d=None, quadratic=True):
        """Remove the quadratic (or linear) trend fitted jointly with the drive sinusoid on
        ``use``."""
        xr, fr, vr, ar = raw
        if cos_d is None:
            cos_d, sin_d = np.cos(omega_d * tc), np.sin(omega_d * tc)
        sig = [xr, fr] + ([vr] if v_in is not None else [])
        if use is None:  # lstsq of sig on [1, u, u^2, cos, sin], normal equations in one pass
            coef = solve_normal(*drift_normal_equations(u, cos_d, sin_d, np.stack(sig)))
        elif isinstance(use, slice):  # the same over a contiguous valid span
            coef = solve_normal(*drift_normal_equations(
                u[use], cos_d[use], sin_d[use], np.stack([a[use] for a in sig])))
        elif not quadratic:
            design = np.column_stack([np.ones_like(u), u, cos_d, sin_d])
            coef = lstsq(design[use], np.column_stack(sig)[use])
            coef = np.insert(coef, 2, 0.0, axis=0)
        else:
            design = np.column_stack([np.ones_like(u), u, uu, cos_d, sin_d])
            coef = lstsq(design[use], np.column_stack(sig)[use])
        trend = coef[0] + u[:, None] * coef[1] + uu[:, None] * coef[2]
        x_d, f_d = xr - trend[:, 0], fr - trend[:, 1]
        cx = coef[:3, 0]
        if v_in is not None:
            v_d = vr - trend[:, 2]
        else:  # the derived velocity carries the trend's derivative
            v_d = vr - (cx[1] + 2 * cx[2] * u) / span
        a_d = ar - 2 * cx[2] / span**2
        if fixture_mass_kg:
            f_d = f_d - 1e-6 * fixture_mass_kg * a_d
        return x_d, f_d, v_d, a_d, coef, trend

    def full_rate(coef):
        """Filtered displacement and velocity at the input rate, the same trend removed."""
        cx = coef[:3, 0]
        return (x_full - (cx[0] + cx[1] * uf + cx[2] * uf * uf),
                v_full - (_trend_v_full(coef, uf, span) if v_in is not None
                          else (cx[1] + 2 * cx[2] * uf) / span))

    cos_d, sin_d = np.cos(omega * tc), np.sin(omega * tc)
    xf, ff, vf, acc, drift_coef, trend = detrend(None if valid.all() else valid, omega, cos_d,
                                                 sin_d)
    steps.append("mean and quadratic drift removed (fitted jointly with the drive sinusoid)")
    if fixture_mass_kg:
        steps.append(f"fixture inertia removed: F - m a with m = {fixture_mass_kg:g} kg")

    # --- whole cycles from displacement maximum to maximum -------------------------------
    # the drift fit's sinusoid columns are cos/sin(omega tc) at this omega: shared
    bounds, amps, dropped, phase = _select_cycles(xf, tc, omega, valid, fs, name, min_cycles,
                                                  trig=(cos_d, sin_d))
    # refine the frequency on the steady cycles only (a ramp or taper biases a whole-record
    # estimate), select the steady cycles again at the refined frequency, and repeat once
    for _ in range(2):
        if len(bounds) == 0:
            break
        before = bounds
        sl = slice(bounds[0, 0], bounds[-1, 1])
        omega = _refine_omega(tc[sl], xf[sl], valid[sl], omega)
        # drive phase at the refined omega, evaluated once for the cycle selection, the
        # static force and (when ``Conditioned.omega`` reproduces omega bit for bit) the
        # estimators
        th = omega * tc
        trig = (th, np.cos(th), np.sin(th))
        bounds, amps, dropped, phase = _select_cycles(xf, tc, omega, valid, fs, name,
                                                      min_cycles, span=sl, trig=trig[1:])
        if np.array_equal(bounds, before):
            break  # the same cycles: a second refinement would fit the same span
    # the ramps carry the drive's phase too: with few steady cycles, a sine fit under a free
    # piecewise-linear envelope over every driven cycle (ramps included, rest excluded) uses
    # all of the record's phase information (its envelope misfit on a raised-cosine ramp
    # moves the frequency by ~4e-6; with 5 or more steady cycles the steady fit, exactly
    # unbiased, is precise enough and kept)
    if dropped.get("ramp_up", 0) + dropped.get("ramp_down", 0) > 0 \
            and len(bounds) < RELIABLE_CYCLES:
        omega2 = _envelope_sine_omega(tc, xf, valid, omega, fs, bounds, amps)
        if omega2 is not None and omega2 != omega:
            omega = omega2
            th = omega * tc
            trig = (th, np.cos(th), np.sin(th))
            bounds, amps, dropped, phase = _select_cycles(xf, tc, omega, valid, fs, name,
                                                          min_cycles, span=sl, trig=trig[1:])
    if len(bounds) and (dropped.get("ramp_up", 0) + dropped.get("ramp_down", 0) > 0
                        or len(bounds) < RELIABLE_CYCLES):
        # a constant-amplitude sinusoid misfits the ramps and rest, and the misfit leaks into a
        # whole-record trend (unequally into force and displacement, biasing K by ~0.1-0.4 %):
        # the trend is fitted again on the steady span only (also with few cycles, where the
        # dropped edge cycles may be the ramps themselves)
        use = slice(int(bounds[0, 0]), int(bounds[-1, 1]))
        if not valid[use].all() or len(bounds) < RELIABLE_CYCLES:
            mask = np.zeros(len(valid), bool)
            mask[use] = valid[use]
            use = mask
        # (over fewer than 5 cycles a quadratic trend takes a share of the noise common to
        # all cycles, which the cycle-to-cycle scatter cannot see: a straight line then)
        xf, ff, vf, acc, drift_coef, trend = detrend(use, omega, trig[1], trig[2],
                                                     quadratic=len(bounds) >= RELIABLE_CYCLES)
        amps = _cycle_amplitudes(xf, tc, omega, bounds, trig=trig[1:])
        steps.append("drift re-fitted on the steady cycles only (ramps and rest excluded)")
    f_est = omega / (2 * np.pi)
    steps.append(f"drive frequency {f_est:.6g} Hz re-fitted on the steady cycles")
    if frequency_hz is not None and np.isfinite(frequency_hz) and frequency_hz > 0:
        rel = (f_est - frequency_hz) / frequency_hz
        if abs(rel) > frequency_tolerance:
            msg = (f"the displacement oscillates at {f_est:.6g} Hz but the metadata "
                   f"frequency_hz is {frequency_hz:.6g} Hz ({100 * rel:+.2f} % apart; tolerance "
                   f"{100 * frequency_tolerance:g} %)")
            if strict:
                raise InputError(f"{name}: {msg}; strict mode refuses the mismatch")
            qc.append(("frequency_mismatch", "warning", msg + "; the measured frequency is used"))
    if len(bounds) < min_cycles:
        raise InputError(f"{name}: only {len(bounds)} whole steady-state cycles after dropping "
                         f"the ramps, gaps and filter edges (need at least {min_cycles}; record "
                         f"holds {cycles_total:.1f} cycles: "
                         + ", ".join(f"{v} {k}" for k, v in dropped.items() if v) + ")")
    if len(bounds) < RELIABLE_CYCLES:
        msg = (f"only {len(bounds)} whole steady cycles: the 95 % intervals use "
               f"{len(bounds) - 1} degree(s) of freedom and are wide; at least "
               f"{RELIABLE_CYCLES} give a reliable result")
        if strict:
            raise InputError(f"{name}: {msg} (strict mode)")
        qc.append(("few_cycles", "warning", msg))
    # static force and position: trend plus residual mean over the kept whole cycles
    kept, labels = cycle_samples(bounds)
    kept.setflags(write=False)
    labels.setflags(write=False)
    trend_kept = trend[kept]
    # (per-cycle constant of a [1, cos, sin] fit: a plain sample mean over a cycle of
    # non-integer length carries a fraction of the sinusoid)
    cycle_fit = range_lstsq((1.0, trig[1], trig[2]), (xf, ff), bounds)
    const = [c[:, 0] for c in cycle_fit]
    shared = 2 * np.pi * f_est == omega  # Conditioned.omega recomputes it from f_est
    mean_x = float(trend_kept[:, 0].mean() + const[0].mean())
    mean_f = float(trend_kept[:, 1].mean() + const[1].mean())
    steps.append(f"{len(bounds)} whole steady-state cycles kept (dropped: "
                 + ", ".join(f"{v} {k}" for k, v in dropped.items() if v) + ")")
    return Conditioned(time_s=t, displacement_mm=xf, force_kN=ff, velocity_mm_s=vf,
                       acceleration_mm_s2=acc, valid=valid, frequency_hz=f_est,
                       sample_rate_hz=fs, phase_rad=phase, time_ref_s=t_ref,
                       cycles=bounds, cycle_amplitude_mm=amps, amplitude_mm=float(np.median(amps)),
                       mean_force_kN=mean_f, mean_displacement_mm=mean_x, band_hz=band, sos=sos,
                       filter_rate_hz=fs_filter, decimation=q, full_rate=full_rate(drift_coef),
                       channel_skew_s=skew, fixture_mass_kg=float(fixture_mass_kg or 0.0),
                       dropped_cycles=dropped, steps=steps, name=name,
                       metadata_frequency_hz=(float(frequency_hz) if frequency_hz is not None
                                              and np.isfinite(frequency_hz) else None), qc=qc,
                       _trig=trig if shared else None,
                       _cycle_fit=(*cycle_fit, xf, ff, bounds) if shared else None,
                       _cycle_index=(bounds, (kept, labels)))


def _trend_v_full(coef, u, span):
    """Quadratic trend of a measured velocity channel at the full rate. [mm/s]"""
    c = coef[:3, 2]
    return c[0] + c[1] * u + c[2] * u * u


def _envelope_sine_omega(tc, x, valid, omega, fs, bounds, amps, rel_span=0.004):
    """Drive frequency from a sine under a free envelope over the whole driven part.

    ``x ~ p(t) + sum_j e_j h_j(t) cos(w t - phi)``, ``h_j`` hat functions on nodes half a
    cycle apart (the envelope), ``p`` a quadratic; ``w`` and ``phi`` by
    `scipy.optimize.least_squares` (variable projection: the envelope and polynomial
    coefficients solved inside; one phase for the whole drive), searched within
    ``rel_span`` of the steady-window estimate. The driven part runs from a quarter cycle
    before the first sample above 30 % of the plateau amplitude to a quarter after the last.
    Returns None when it cannot improve on the steady fit.
    """
    from scipy.optimize import least_squares
    ref = float(np.median(amps)) if len(amps) else 0.0
    if ref <= 0:
        return None
    period = 2 * np.pi / omega
    big = np.flatnonzero(valid & (np.abs(x) > 0.3 * ref))
    if len(big) < 16:
        return None
    t0, t1 = tc[big[0]] - 0.25 * period, tc[big[-1]] + 0.25 * period
    use = valid & (tc >= t0) & (tc <= t1)
    t, y = tc[use], x[use]
    nodes = np.arange(t0, t1 + 0.5 * period, 0.5 * period)
    if len(nodes) < 3 or len(t) < 4 * len(nodes) + 3:
        return None
    # hat functions: np.interp of unit vectors, all at once
    pos = np.clip((t - nodes[0]) / (0.5 * period), 0, len(nodes) - 1)
    i = np.minimum(pos.astype(int), len(nodes) - 2)
    w = pos - i
    hats = np.zeros((len(t), len(nodes)))
    hats[np.arange(len(t)), i] = 1 - w
    hats[np.arange(len(t)), i + 1] = w
    u = (t - t.mean()) / max(float(np.ptp(t)), 1e-12)
    poly = np.column_stack([np.ones_like(u), u, u * u])

    def resid(p):
        design = np.hstack([poly, hats * np.cos(p[0] * t - p[1])[:, None]])
        coef, *_ = np.linalg.lstsq(design, y, rcond=None)
        return y - design @ coef

    # starting phase from a plain sine fit at the steady-window frequency
    c0, s0 = np.cos(omega * t), np.sin(omega * t)
    ab = np.linalg.lstsq(np.column_stack([c0, s0, np.ones_like(t)]), y, rcond=None)[0]
    p0 = np.array([omega, float(np.arctan2(ab[1], ab[0]))])
    lo = [omega * (1 - rel_span), p0[1] - np.pi]
    hi = [omega * (1 + rel_span), p0[1] + np.pi]
    res = least_squares(resid, p0, bounds=(lo, hi), x_scale=[omega * 1e-3, 0.01],
                        xtol=1e-12, ftol=1e-12)
    if not res.success or not np.isfinite(res.x[0]):
        return None
    return float(res.x[0])


def _refine_omega(t, x, valid, omega, iterations=2):
    if not valid.all():
        t, x = t[valid], x[valid]
    t = t - t.mean()
    u = t / max(float(np.ptp(t)), 1e-12)
    for _ in range(iterations):
        c, s = np.cos(omega * t), np.sin(omega * t)
        # lstsq of x on [c, s, t c, t s, 1, u, u^2], its normal equations summed in one pass
        coef = solve_normal(*chirp_normal_equations(c, s, t, u, x))
        a, b, cc, dd = coef[:4]
        omega += (cc * b - dd * a) / (a * a + b * b)
    return float(omega)


def _select_cycles(xf, tc, omega, valid, fs, name, min_cycles, span=None, trig=None):
    # the drive phase from the steady span only: the start-up ramp's envelope biases it
    # (``trig``: cos and sin of ``omega * tc`` on every sample, when the caller has them;
    # trig functions act element by element, so subsets of them are the same numbers)
    if trig is None:
        trig = (np.cos(omega * tc), np.sin(omega * tc))
    lo, hi = (0, len(tc)) if span is None else (span.start, span.stop)
    if bool(valid[lo:hi].all()):
        # a contiguous stretch: its [1, cos, sin] normal equations summed in place
        g, r = harmonic_normal_equations(np.array([[lo, hi]], dtype=np.int64), trig[0],
                                         trig[1], xf[None, :])
        a_c, b_s = solve_small(g, r)[0, 1:, 0]
    else:
        use = valid.copy()
        use[:lo] = False
        use[hi:] = False
        c, s = trig[0][use], trig[1][use]
        a_c, b_s = lstsq(np.column_stack([c, s, np.ones_like(c)]), xf[use])[:2]
    phase = float(np.arctan2(b_s, a_c))  # x ~ A cos(w tc - phase)
    k0 = int(np.ceil((omega * tc[0] - phase) / (2 * np.pi)))
    k1 = int(np.floor((omega * tc[-1] - phase) / (2 * np.pi)))
    starts = np.round(((phase + 2 * np.pi * np.arange(k0, k1 + 1)) / omega - tc[0]) * fs)
    starts = starts.astype(int)
    starts = starts[(starts >= 0) & (starts < len(tc))]
    bounds = np.column_stack([starts[:-1], starts[1:]])
    dropped = {"edge": 0, "invalid": 0, "ramp_up": 0, "ramp_down": 0, "off_amplitude": 0}
    edges = None
    if len(bounds) > 2:  # filter edges: never use the first and last cycle
        edges = bounds[[0, -1]]
        bounds = bounds[1:-1]
        dropped["edge"] = 2
    if len(bounds):
        cum = np.concatenate(([0], np.cumsum(~valid)))
        ok_valid = (cum[bounds[:, 1]] - cum[bounds[:, 0]]) == 0
    else:
        ok_valid = np.zeros(0, bool)
    dropped["invalid"] = int((~ok_valid).sum())
    bounds = bounds[ok_valid]
    if len(bounds) == 0:
        raise InputError(f"{name}: no whole cycle free of gaps and filter edges; at least "
                         f"{min_cycles} are needed")
    amps = _cycle_amplitudes(xf, tc, omega, bounds, trig=trig)
    keep, n_up, n_down, n_off = steady_plateau(amps)
    dropped["ramp_up"], dropped["ramp_down"], dropped["off_amplitude"] = n_up, n_down, n_off
    if edges is not None and keep.any():
        # an edge cycle off the plateau is a ramp (or rest) cycle: counted as such
        ref = float(np.median(amps[keep]))
        tol = max(0.002 * ref, 6 * 1.4826 * float(np.median(np.abs(amps[keep] - ref))))
        e_amp = _cycle_amplitudes(xf, tc, omega, edges, trig=trig)
        for j, key in ((0, "ramp_up"), (1, "ramp_down")):
            if abs(e_amp[j] - ref) > tol:
                dropped[key] += 1
                dropped["edge"] -= 1
    return bounds[keep], amps[keep], dropped, phase


def steady_plateau(amplitudes_mm, rel_tol=0.002):
    """The steady cycles of a drive from its measured amplitude envelope.

    Parameters
    ----------
    amplitudes_mm : array
        First-harmonic displacement amplitude of each whole cycle, in time order. [mm]
    rel_tol : float
        Smallest relative departure from the plateau amplitude that marks a cycle unsteady. [-]

    Returns
    -------
    keep : ndarray of bool
        Cycles on the plateau.
    ramp_up, ramp_down, off_amplitude : int
        Cycles before the plateau (rest, start-up ramp), after it (ramp-down of a tapered
        drive, a stop) and inside it but off its amplitude.

    Notes
    -----
    The plateau amplitude is the median of the cycles within 5 % of the largest one (a
    tapered drive's ramps lie below it whatever their share of the record); a cycle is off
    the plateau when it departs from that by more than ``max(rel_tol ref, 6 robust sigma)`` of
    the plateau's cycle-to-cycle scatter. The kept cycles run from the first to the last
    plateau cycle. A cycle that only starts into a ramp (its amplitude within ``rel_tol``)
    counts as steady: its first-harmonic K and C differ from the plateau's by less than that.
    """
    a = np.asarray(amplitudes_mm, float)
    if len(a) == 0:
        return np.zeros(0, bool), 0, 0, 0
    top = a[a >= 0.95 * a.max()]
    ref = float(np.median(top))
    spread = float(np.median(np.abs(top - ref)))
    tol = max(rel_tol * ref, 6 * 1.4826 * spread)
    on = np.abs(a - ref) <= tol
    if not on.any():
        return on, len(a), 0, 0
    first = int(np.argmax(on))
    last = len(on) - 1 - int(np.argmax(on[::-1]))
    keep = np.zeros(len(a), bool)
    keep[first:last + 1] = on[first:last + 1]
    return keep, first, len(a) - 1 - last, int((~on[first:last + 1]).sum())


def _cycle_amplitudes(x, tc, omega, bounds, trig=None):
    if trig is None:
        idx, labels = cycle_samples(bounds)
        c, s = np.cos(omega * tc[idx]), np.sin(omega * tc[idx])
        coef = batched_lstsq((1.0, c, s), x[idx], labels, len(bounds))
    else:  # the same sums, read in place
        coef = range_lstsq((1.0, trig[0], trig[1]), x, bounds)
    return np.hypot(coef[:, 1], coef[:, 2])
