"""Virtual-lab acoustic emission: triggered and continuous 4-sensor AE records.

A drilling run emits AE bursts at the bit face. Each burst is a decaying
sinusoid (50-300 kHz content: an impulsive first motion at 30 % of the peak
envelope, a linear rise to the peak, exponential decay) that reaches the
four P-wave sensors on the concrete cylinder after a travel time
``distance / wave speed`` and with a ``1/r`` geometric-spreading amplitude.
The rig adds long, low-frequency transients (0.5-8 kHz, milliseconds) seen
alike by all sensors, and the preamplifiers add white noise. The DAQ is the
lab's: 20 dB preamps, 10 MHz sampling, 16-bit over 10 V peak-to-peak, a
trigger of 0.05 V (after the preamp) on the channel nearest the bit, records
of 16,384 samples with 4,096 pre-trigger samples, a short re-arm time, and at
most 250 records per channel per run (later triggers are lost: the run's rate
is censored).

The source process (`draw_source_process`) is kept apart from the recorders,
so the same bursts can be written as triggered records (`record_triggered`,
what the lab's DAQ leaves) or as a continuous record (`record_continuous`),
and an analysis of both can be compared. A fraction of the bursts get a
stronger follower 0.25-1.2 ms later (overlapping hits). Amplitudes follow a
truncated Gutenberg-Richter law (b = 1.2 with M = dB_AE/20, 26 dB range).

Times are integers in nanoseconds, relative to the run start, wherever they
must stay exact: a 10 MHz sample is 100 ns, MiniSEED keeps microseconds only
and an absolute epoch in float seconds resolves about 0.24 us today. Each
trace carries ``stats.ae`` (an `obspy.core.util.AttribDict`) with
``hit_index`` (record number), ``record_start_ns`` (absolute, exact),
``run_time_ns`` (record start from the run start) and ``sample_offset``
(record start in run samples); the side-car ``record_start_ns`` list carries
the same absolute times, in stream order.

Signal-to-noise ratio, as used in the truth tables::

    snr_db = 20 log10(gain * peak_at_sensor_v / noise_rms_v)

with ``noise_rms_v`` the broadband RMS of the recorded (after-preamp) noise.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from obspy import Stream, Trace, UTCDateTime
from obspy.core.util import AttribDict

from ..errors import InputError
from ..records import AEHits

__all__ = ["EFFECTS", "SAMPLING_RATE_HZ", "RECORD_SAMPLES", "PRETRIGGER_SAMPLES", "GAIN_DB",
           "TRIGGER_V", "MAX_RECORDS_PER_CHANNEL", "FULL_SCALE_V", "CHANNELS", "SENSOR",
           "SENSOR_POSITIONS_MM", "WAVE_SPEED_M_S", "SourceProcess", "draw_source_process",
           "record_triggered", "record_continuous", "simulate_ae_run", "simulate_ae_continuous",
           "generate_ae_campaign", "burst_waveform", "burst_energy", "electrical_pulse",
           "trace_id"]

EFFECTS = {
    "ae_dead_channel": "AE sensor S4 delivers only zeros (broken cable) in every run",
    "ae_clipping": "bursts 30 times stronger: the largest saturate the 10 V peak-to-peak range",
    "ae_sensor_resonance": "bursts ring at the sensors' 1.14 MHz resonance instead of "
                           "50-300 kHz (the analysis band then misses the signal)",
}

SAMPLING_RATE_HZ = 10e6
SAMPLE_NS = 100                      # 1 / 10 MHz, exact in integer ns
RECORD_SAMPLES = 16384
PRETRIGGER_SAMPLES = 4096
REARM_SAMPLES = 1000                 # DAQ dead time after a record [samples]
# Variable-length records (Vallen style): the record ends this long after the last
# trigger-level sample of its channel, within [MIN_RECORD_SAMPLES, RECORD_SAMPLES].
HIT_TAIL_SAMPLES = 2000              # the 200 us HDT [samples]
MIN_RECORD_SAMPLES = PRETRIGGER_SAMPLES + 2048
GAIN_DB = 20.0
TRIGGER_V = 0.05                     # after the preamp
MAX_RECORDS_PER_CHANNEL = 250
FULL_SCALE_V = 5.0                   # 10 V peak-to-peak
ADC_BITS = 16
CHANNELS = ("S1", "S2", "S3", "S4")
TRIGGER_CHANNEL = "S1"               # the sensor nearest the bit
SENSOR = "P-wave 1.14 MHz"
SAMPLE_RADIUS_MM = 50.8              # 4 in OD concrete cylinder
# Sensors on the cylinder wall, one per quadrant, stepping down from the bit: S1 nearest.
SENSOR_POSITIONS_MM = {
    "S1": (SAMPLE_RADIUS_MM, 0.0, -25.0),
    "S2": (0.0, SAMPLE_RADIUS_MM, -55.0),
    "S3": (-SAMPLE_RADIUS_MM, 0.0, -85.0),
    "S4": (0.0, -SAMPLE_RADIUS_MM, -115.0),
}
WAVE_SPEED_M_S = 4000.0              # P wave in the concrete
REFERENCE_DISTANCE_MM = 25.0         # amplitudes are quoted at this source distance
BIT_RADIUS_MM = 17.5
DEFAULT_NOISE_RMS_V = 2e-3           # after the preamp, broadband
RUN_EPOCH = UTCDateTime(2014, 6, 2, 9, 0, 0)
ONSET_FRACTION = 0.3                 # impulsive first motion: 30 % of the peak envelope


def trace_id(channel: str) -> str:
    """SEED id of an AE sensor channel (``AE.S1..HHZ``)."""
    return f"AE.{channel}..HHZ"


def burst_waveform(t_s, amplitude_v, frequency_hz, rise_s, decay_s, phase_rad=0.0,
                   onset_fraction=ONSET_FRACTION):
    """A decaying sinusoidal AE burst.

    Parameters
    ----------
    t_s : array_like
        Time from the burst onset. [s]
    amplitude_v : float
        Envelope peak. [V]
    frequency_hz : float
        Carrier frequency. [Hz]
    rise_s : float
        Rise time (onset to envelope peak). [s]
    decay_s : float
        Exponential decay time constant. [s]
    phase_rad : float
        Carrier phase at the onset. [rad]
    onset_fraction : float
        Envelope at the onset, as a fraction of the peak: the impulsive P-wave first
        motion (0 gives a pure linear ramp from zero, whose onset no picker can time
        to within microseconds at low SNR). [-]

    Returns
    -------
    numpy.ndarray
        Burst voltage, zero before the onset. [V]

    Notes
    -----
    .. math:: v(t) = A\\,e(t)\\sin(2\\pi f t + \\varphi),\\quad
              e(t) = \\epsilon + (1-\\epsilon)t/t_r \\;(0\\le t<t_r),\\;
              e^{-(t-t_r)/\\tau} \\;(t\\ge t_r)

    Its energy is `burst_energy`, close to :math:`A^2 (t_r(1+\\epsilon+\\epsilon^2)/3 +
    \\tau/2)/2`.
    """
    t = np.asarray(t_s, dtype=float)
    eps = onset_fraction
    env = np.where(t < rise_s, eps + (1 - eps) * t / rise_s, np.exp(-(t - rise_s) / decay_s))
    env = np.where(t < 0, 0.0, env)
    return amplitude_v * env * np.sin(2 * np.pi * frequency_hz * t + phase_rad)


def _burst_length_s(rise_s, decay_s):
    return rise_s + 9.0 * decay_s        # envelope down to 1.2e-4 of its peak


@dataclass
class SourceProcess:
    """The AE sources of one run (times in integer ns from the run start).

    Bursts: ``time_ns`` (source origin time), ``amplitude_v`` (at the sensor
    for a source at `REFERENCE_DISTANCE_MM`), ``frequency_hz``, ``rise_s``,
    ``decay_s``, ``phase_rad``, ``xyz_mm`` (n, 3), ``follower`` (True for the
    overlapping second burst of a pair). Rig transients: ``rig_time_ns``,
    ``rig_amplitude_v`` (at the sensor), ``rig_frequency_hz``, ``rig_decay_s``.
    Electrical transients (`electrical_pulse`): ``elec_time_ns``, ``elec_amplitude_v``
    (after the preamp), ``elec_decay_s``; they reach every channel at the same sample.
    """

    duration_s: float
    time_ns: np.ndarray
    amplitude_v: np.ndarray
    frequency_hz: np.ndarray
    rise_s: np.ndarray
    decay_s: np.ndarray
    phase_rad: np.ndarray
    xyz_mm: np.ndarray
    follower: np.ndarray
    rig_time_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    rig_amplitude_v: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rig_frequency_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rig_decay_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    onset_fraction: float = ONSET_FRACTION
    elec_time_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    elec_amplitude_v: np.ndarray = field(default_factory=lambda: np.zeros(0))
    elec_decay_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_bursts(self) -> int:
        return int(len(self.time_ns))

    def travel_ns(self, wave_speed_m_s=WAVE_SPEED_M_S) -> np.ndarray:
        """Travel times to the sensors, (n_bursts, 4), float. [ns]"""
        return self.distances_mm() * 1e-3 / wave_speed_m_s * 1e9

    def distances_mm(self) -> np.ndarray:
        """Source-sensor distances, (n_bursts, 4). [mm]"""
        pos = np.array([SENSOR_POSITIONS_MM[c] for c in CHANNELS])
        return np.linalg.norm(self.xyz_mm[:, None, :] - pos[None, :, :], axis=2)

    def sensor_amplitudes_v(self) -> np.ndarray:
        """Envelope peak at each sensor, (n_bursts, 4), 1/r spreading. [V]"""
        r = self.distances_mm()
        return self.amplitude_v[:, None] * np.minimum(1.0, REFERENCE_DISTANCE_MM / r)


def draw_source_process(rng, duration_s, event_rate_per_s=20.0, b_value=1.2,
                        min_amplitude_db=72.0, amplitude_range_db=26.0,
                        frequency_range_hz=(80e3, 250e3), rise_range_s=(5e-6, 25e-6),
                        decay_range_s=(40e-6, 150e-6), overlap_fraction=0.1,
                        rig_rate_per_s=3.0, rig_amplitude_range_v=(0.005, 0.2),
                        depth_range_mm=(0.0, 15.0),
                        onset_fraction=ONSET_FRACTION, electrical_rate_per_s=0.0,
                        electrical_amplitude_range_v=(0.05, 2.0),
                        electrical_decay_range_s=(0.2e-6, 1.0e-6)) -> SourceProcess:
    """Draw the AE bursts and rig transients of one run.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream.
    duration_s : float
        Drilling window. [s]
    event_rate_per_s : float
        Mean rate of independent bursts (Poisson); followers come on top. [1/s]
    b_value : float
        Gutenberg-Richter b of the amplitudes, magnitude ``M = dB_AE / 20``. [-]
    min_amplitude_db, amplitude_range_db : float
        Amplitude range (truncated exponential in M) at the reference distance, re 1 uV
        at the sensor. [dB]
    frequency_range_hz : tuple of float
        Carrier frequencies, uniform. [Hz]
    rise_range_s, decay_range_s : tuple of float
        Rise times and decay constants, uniform. [s]
    overlap_fraction : float
        Fraction of bursts followed by a second, stronger burst 0.25-1.2 ms later, from
        the same place: overlapping hits. [-]
    rig_rate_per_s : float
        Rate of rig-noise transients. [1/s]
    rig_amplitude_range_v : tuple of float
        Rig transient amplitudes at the sensor, log-uniform. [V]
    depth_range_mm : tuple of float
        Bit depth drilled over the window (sources on the bit face). [mm]
    onset_fraction : float
        Envelope at each burst's onset as a fraction of its peak (`burst_waveform`). [-]
    electrical_rate_per_s : float
        Rate of electrical (rig) transients: pick-up spikes that reach all four channels
        at the same sample, broadband, no travel time (0: none). [1/s]
    electrical_amplitude_range_v : tuple of float
        Their peak after the preamp, log-uniform. [V]
    electrical_decay_range_s : tuple of float
        Their decay constants, uniform. [s]

    Returns
    -------
    SourceProcess
    """
    if duration_s <= 0 or not np.isfinite(duration_s):
        raise InputError(f"duration_s: expected a positive number of seconds, got {duration_s!r}")
    if event_rate_per_s < 0 or b_value <= 0:
        raise InputError(f"event_rate_per_s must be >= 0 and b_value > 0, got "
                         f"{event_rate_per_s!r}, {b_value!r}")
    dur_ns = int(round(duration_s * 1e9))
    n = int(rng.poisson(event_rate_per_s * duration_s))
    t = np.sort(rng.integers(0, dur_ns, n))
    # Truncated exponential magnitudes: P(M > m) ~ 10**(-b m) on [M0, M0 + range].
    beta = b_value * np.log(10)
    span = amplitude_range_db / 20.0
    u = rng.random(n)
    m = min_amplitude_db / 20.0 - np.log1p(-u * (1 - np.exp(-beta * span))) / beta
    amp = 1e-6 * 10.0 ** m
    n_f = int(rng.binomial(n, overlap_fraction)) if n else 0
    lead = np.sort(rng.choice(n, n_f, replace=False)) if n_f else np.zeros(0, int)
    t_f = t[lead] + rng.integers(250_000, 1_200_000, n_f)
    amp_f = amp[lead] * rng.uniform(1.2, 2.0, n_f)
    depth = np.interp(t, [0, dur_ns], depth_range_mm)
    rad = BIT_RADIUS_MM * np.sqrt(rng.random(n))
    az = rng.uniform(0, 2 * np.pi, n)
    xyz = np.column_stack([rad * np.cos(az), rad * np.sin(az), -depth])

    def u_(lo_hi, k):
        return rng.uniform(lo_hi[0], lo_hi[1], k)

    ntot = n + n_f
    times = np.concatenate([t, t_f]).astype(np.int64)
    order = np.argsort(times, kind="stable")
    rig_n = int(rng.poisson(rig_rate_per_s * duration_s))
    lo, hi = np.log(rig_amplitude_range_v[0]), np.log(rig_amplitude_range_v[1])
    # drawn from their own stream so that switching them on leaves the bursts unchanged
    erng = np.random.default_rng(rng.integers(2 ** 63)) if electrical_rate_per_s else None
    el_n = int(erng.poisson(electrical_rate_per_s * duration_s)) if erng else 0
    el_lo, el_hi = np.log(electrical_amplitude_range_v[0]), np.log(electrical_amplitude_range_v[1])
    return SourceProcess(
        duration_s=float(duration_s),
        time_ns=times[order],
        amplitude_v=np.concatenate([amp, amp_f])[order],
        frequency_hz=u_(frequency_range_hz, ntot)[order],
        rise_s=u_(rise_range_s, ntot)[order],
        decay_s=u_(decay_range_s, ntot)[order],
        phase_rad=u_((0, 2 * np.pi), ntot)[order],
        xyz_mm=np.concatenate([xyz, xyz[lead]])[order],
        follower=np.concatenate([np.zeros(n, bool), np.ones(n_f, bool)])[order],
        rig_time_ns=np.sort(rng.integers(0, dur_ns, rig_n)).astype(np.int64),
        rig_amplitude_v=np.exp(rng.uniform(lo, hi, rig_n)),
        rig_frequency_hz=rng.uniform(500.0, 8000.0, rig_n),
        rig_decay_s=rng.uniform(1e-3, 5e-3, rig_n),
        onset_fraction=float(onset_fraction),
        # on the 100 ns sample clock: the spike starts at the same sample on every channel
        elec_time_ns=(np.sort(erng.integers(0, dur_ns // SAMPLE_NS, el_n)) * SAMPLE_NS
                      if el_n else np.zeros(0, np.int64)).astype(np.int64),
        elec_amplitude_v=np.exp(erng.uniform(el_lo, el_hi, el_n)) if el_n else np.zeros(0),
        elec_decay_s=(erng.uniform(*electrical_decay_range_s, el_n) if el_n
                      else np.zeros(0)),
    )


def electrical_pulse(t_s, amplitude_v, decay_s):
    """An electrical pick-up spike: ``A exp(-t/tau)`` for ``t >= 0`` (broadband).

    Its spectrum, :math:`A\\tau / \\sqrt{1 + (2\\pi f \\tau)^2}`, is flat up to
    :math:`1/(2\\pi\\tau)` (160-800 kHz for tau = 0.2-1 us): unlike an AE burst's
    narrow carrier. It is added after the preamp, to every channel at the same sample.

    Parameters
    ----------
    t_s : array_like
        Time from the spike. [s]
    amplitude_v : float
        Peak after the preamp. [V]
    decay_s : float
        Decay constant. [s]

    Returns
    -------
    numpy.ndarray
        Samples (0 before the spike). [V]
    """
    t = np.asarray(t_s, dtype=float)
    return np.where(t >= 0, amplitude_v * np.exp(-np.maximum(t, 0) / decay_s), 0.0)


def _arrivals(src: SourceProcess, wave_speed_m_s):
    """Arrival times (float ns from the run start) and peaks at each sensor, (n, 4)."""
    return src.time_ns[:, None] + src.travel_ns(wave_speed_m_s), src.sensor_amplitudes_v()


def _render(out, start_ns, src, arr_ns, amp, ch, gain, resonance, rig=True):
    """Add every burst and rig transient overlapping ``out`` (one channel) in place."""
    n = out.shape[0]
    end_ns = start_ns + n * SAMPLE_NS
    blen_ns = _burst_length_s(src.rise_s, src.decay_s) * 1e9
    a = arr_ns[:, ch]
    sel = np.flatnonzero((a < end_ns) & (a + blen_ns > start_ns))
    for k in sel:
        i0 = max(0, int(np.ceil((a[k] - start_ns) / SAMPLE_NS)))
        i1 = min(n, int(np.floor((a[k] + blen_ns[k] - start_ns) / SAMPLE_NS)) + 1)
        t = (start_ns + np.arange(i0, i1) * SAMPLE_NS - a[k]) * 1e-9
        f = 1.14e6 if resonance else src.frequency_hz[k]
        out[i0:i1] += gain * burst_waveform(t, amp[k, ch], f, src.rise_s[k], src.decay_s[k],
                                            src.phase_rad[k], src.onset_fraction)
    if not rig:
        return
    for k in np.flatnonzero((src.elec_time_ns < end_ns) &
                            (src.elec_time_ns + 30 * src.elec_decay_s * 1e9 > start_ns)):
        i0 = max(0, int(np.ceil((src.elec_time_ns[k] - start_ns) / SAMPLE_NS)))
        i1 = min(n, int((src.elec_time_ns[k] + 30 * src.elec_decay_s[k] * 1e9 - start_ns)
                        // SAMPLE_NS) + 1)
        t = (start_ns + np.arange(i0, i1) * SAMPLE_NS - src.elec_time_ns[k]) * 1e-9
        out[i0:i1] += electrical_pulse(t, src.elec_amplitude_v[k], src.elec_decay_s[k])
    rlen_ns = 10.0 * src.rig_decay_s * 1e9
    for k in np.flatnonzero((src.rig_time_ns < end_ns) & (src.rig_time_ns + rlen_ns > start_ns)):
        i0 = max(0, int(np.ceil((src.rig_time_ns[k] - start_ns) / SAMPLE_NS)))
        i1 = min(n, int((src.rig_time_ns[k] + rlen_ns[k] - start_ns) // SAMPLE_NS) + 1)
        t = (start_ns + np.arange(i0, i1) * SAMPLE_NS - src.rig_time_ns[k]) * 1e-9
        # A slow (0.3 ms) rise keeps the rig transient below the analysis band.
        env = (1 - np.exp(-t / 3e-4)) * np.exp(-t / src.rig_decay_s[k])
        out[i0:i1] += gain * src.rig_amplitude_v[k] * env * np.sin(
            2 * np.pi * src.rig_frequency_hz[k] * t)


ADC_STEP_V = 2 * FULL_SCALE_V / 2 ** ADC_BITS  # the DAQ's LSB (exact in binary) [V]


def _digitise(x):
    # ``+ 0.0`` turns the -0.0 of small negative inputs into the ADC's plain 0 count, so
    # that the samples are exactly ``count x ADC_STEP_V`` and `labdata.io.write_ae` can
    # store them as integer counts without losing a bit.
    v = np.clip(np.round(x / ADC_STEP_V) * ADC_STEP_V, -FULL_SCALE_V, FULL_SCALE_V) + 0.0
    return v.astype(np.float32)


def burst_energy(amplitude_v, frequency_hz, rise_s, decay_s, phase_rad=0.0,
                 onset_fraction=ONSET_FRACTION):
    """Exact energy of `burst_waveform` (continuous time, vectorised).

    Parameters
    ----------
    amplitude_v, frequency_hz, rise_s, decay_s, phase_rad, onset_fraction : array_like
        As in `burst_waveform`. [V], [Hz], [s], [s], [rad], [-]

    Returns
    -------
    numpy.ndarray
        :math:`\\int_0^\\infty v^2\\,dt`. [V^2 s]

    Notes
    -----
    With :math:`\\sin^2 x = (1-\\cos 2x)/2`, :math:`\\alpha = 4\\pi f`,
    :math:`\\theta = 2\\varphi` and the rise envelope :math:`c_0 + c_1 t`
    (:math:`c_0 = \\epsilon`, :math:`c_1 = (1-\\epsilon)/t_r`): rise part
    :math:`t_r(1+\\epsilon+\\epsilon^2)/6 - \\mathrm{Re}[e^{i\\theta}(c_0^2 I_0 + 2c_0c_1 I_1 +
    c_1^2 I_2)]/2` with :math:`I_k = \\int_0^{t_r} t^k e^{i\\alpha t}dt`; decay part
    :math:`\\tau/4 - \\mathrm{Re}[e^{i(\\theta+\\alpha t_r)}/(2/\\tau - i\\alpha)]/2`.
    """
    A, f, tr, tau, ph, eps = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                                  (amplitude_v, frequency_hz, rise_s, decay_s,
                                                   phase_rad, onset_fraction)))
    al = 4 * np.pi * f
    a = 1j * al
    e = np.exp(a * tr)
    i0 = (e - 1) / a
    i1 = e * (tr / a - 1 / a ** 2) + 1 / a ** 2
    i2 = e * (tr ** 2 / a - 2 * tr / a ** 2 + 2 / a ** 3) - 2 / a ** 3
    c0, c1 = eps, (1 - eps) / tr
    rise = tr * (1 + eps + eps ** 2) / 6 - np.real(
        np.exp(1j * 2 * ph) * (c0 ** 2 * i0 + 2 * c0 * c1 * i1 + c1 ** 2 * i2)) / 2
    decay = tau / 4 - np.real(np.exp(1j * (2 * ph + al * tr)) / (2 / tau - 1j * al)) / 2
    return A ** 2 * (rise + decay)


def _burst_truth(src, arr_ns, amp, gain, noise_rms_v, resonance):
    """Per burst and sensor: noise-free energy and sampled peak at the sensor, SNR."""
    f = np.full(src.n_bursts, 1.14e6) if resonance else src.frequency_hz
    e1 = burst_energy(1.0, f, src.rise_s, src.decay_s, src.phase_rad, src.onset_fraction)
    energy = e1[:, None] * amp ** 2
    peak = np.zeros_like(amp)
    for k in range(src.n_bursts):
        # The sampled peak lies within a carrier period or so of the envelope peak.
        half = 1.5 / f[k]
        for i in range(len(CHANNELS)):
            frac = (np.ceil(arr_ns[k, i] / SAMPLE_NS) * SAMPLE_NS - arr_ns[k, i]) * 1e-9
            j0 = max(0, int((src.rise_s[k] - half - frac) * SAMPLING_RATE_HZ))
            t = frac + np.arange(j0, j0 + int(2 * half * SAMPLING_RATE_HZ) + 2) * 1e-7
            w = burst_waveform(t, 1.0, f[k], src.rise_s[k], src.decay_s[k], src.phase_rad[k],
                               src.onset_fraction)
            peak[k, i] = float(np.max(np.abs(w))) * amp[k, i]
    with np.errstate(divide="ignore"):
        snr = 20 * np.log10(gain * peak / noise_rms_v)
    return energy, peak, snr


def _first_crossing_ns(t_s, w, level):
    hit = np.flatnonzero(np.abs(w) >= level)
    return None if hit.size == 0 else t_s[hit[0]] * 1e9


def _trigger_times(src, arr_ns, amp, ch, gain, trigger_v, resonance):
    """First time each source crosses the trigger on channel ``ch`` (noise-free), ns."""
    times = []
    for k in np.flatnonzero(gain * amp[:, ch] >= trigger_v):
        f = 1.14e6 if resonance else src.frequency_hz[k]
        t = np.arange(int((src.rise_s[k] + 3.0 / f) * SAMPLING_RATE_HZ)) * 1e-7
        w = gain * burst_waveform(t, amp[k, ch], f, src.rise_s[k], src.decay_s[k],
                                  src.phase_rad[k], src.onset_fraction)
        c = _first_crossing_ns(t, w, trigger_v)
        if c is not None:
            times.append(arr_ns[k, ch] + c)
    for k in np.flatnonzero(gain * src.rig_amplitude_v >= trigger_v):
        # 1 us steps: the time of a rig trigger only decides which records exist.
        t = np.arange(0.0, 1e-3 + 2.0 / src.rig_frequency_hz[k], 1e-6)
        env = (1 - np.exp(-t / 3e-4)) * np.exp(-t / src.rig_decay_s[k])
        w = gain * src.rig_amplitude_v[k] * env * np.sin(2 * np.pi * src.rig_frequency_hz[k] * t)
        c = _first_crossing_ns(t, w, trigger_v)
        if c is not None:
            times.append(src.rig_time_ns[k] + c)
    times += [float(t) for t in src.elec_time_ns[src.elec_amplitude_v >= trigger_v]]
    return np.sort(np.asarray(times, dtype=float))


def _daq_records(trig_ns, duration_ns, cap):
    """Record start times (int ns, on the 100 ns sample clock) the DAQ keeps."""
    starts, ready = [], -np.inf
    for t in trig_ns:
        if t < ready or t > duration_ns:
            continue
        s = int(np.ceil(t / SAMPLE_NS)) * SAMPLE_NS - PRETRIGGER_SAMPLES * SAMPLE_NS
        starts.append(s)
        ready = s + (RECORD_SAMPLES + REARM_SAMPLES) * SAMPLE_NS
        if len(starts) >= cap:
            break
    return starts


def _sensor_locations():
    return {c: list(SENSOR_POSITIONS_MM[c]) for c in CHANNELS}


def _bit_face_region(src):
    """The box the sources lie in: the bit face over the drilled depth. [mm]"""
    z0 = float(np.floor(src.xyz_mm[:, 2].min())) if src.n_bursts else 0.0
    return [[-BIT_RADIUS_MM, BIT_RADIUS_MM], [-BIT_RADIUS_MM, BIT_RADIUS_MM], [min(z0, 0.0), 0.0]]


def record_triggered(src: SourceProcess, rng, *, run="run", noise_rms_v=DEFAULT_NOISE_RMS_V,
                     gain_db=GAIN_DB, trigger_v=TRIGGER_V, trigger="nearest",
                     max_records=MAX_RECORDS_PER_CHANNEL, wave_speed_m_s=WAVE_SPEED_M_S,
                     run_start=RUN_EPOCH, effects=frozenset(), variable_length=False):
    """Write a source process as the lab DAQ's triggered records.

    Parameters
    ----------
    src : SourceProcess
        The run's sources.
    rng : numpy.random.Generator
        Random stream (noise).
    run : str
        Run id (``meta["run"]``).
    noise_rms_v : float
        Broadband noise RMS after the preamp. [V]
    gain_db : float
        Preamplifier gain. [dB]
    trigger_v : float
        Trigger level after the preamp. [V]
    trigger : {"nearest", "each"}
        ``"nearest"``: a crossing on S1 (nearest the bit) records all four channels (the
        lab's set-up); ``"each"``: every channel triggers on its own.
    max_records : int
        Records kept per channel (the DAQ's cap). [-]
    wave_speed_m_s : float
        P-wave speed. [m/s]
    run_start : obspy.UTCDateTime
        Absolute time of the run start (ns resolution is kept).
    effects : frozenset of str
        Names from `EFFECTS`.
    variable_length : bool
        Records as Vallen-style systems store them: each record ends `HIT_TAIL_SAMPLES`
        after the last sample where the noise-free signal of its channel reaches the
        trigger level (at least `MIN_RECORD_SAMPLES`, at most `RECORD_SAMPLES`), so the
        lengths differ from record to record and channel to channel.

    Returns
    -------
    (AEHits, dict)
        The record (obspy Stream, one trace per channel per record, stream ordered by
        record start, then channel) and the ground truth (JSON-able; see `_truth`).
    """
    if trigger not in ("nearest", "each"):
        raise InputError(f"trigger: expected 'nearest' or 'each', got {trigger!r}")
    resonance = "ae_sensor_resonance" in effects
    gain = 10 ** (gain_db / 20)
    arr_ns, amp = _arrivals(src, wave_speed_m_s)
    if "ae_clipping" in effects:
        amp = amp * 30.0
    dur_ns = int(round(src.duration_s * 1e9))
    run_start_ns = int(run_start.ns)
    if trigger == "nearest":
        trig = _trigger_times(src, arr_ns, amp, CHANNELS.index(TRIGGER_CHANNEL), gain,
                              trigger_v, resonance)
        starts = {c: _daq_records(trig, dur_ns, max_records) for c in CHANNELS}
    else:
        starts = {c: _daq_records(_trigger_times(src, arr_ns, amp, i, gain, trigger_v,
                                                 resonance), dur_ns, max_records)
                  for i, c in enumerate(CHANNELS)}
    plan = sorted((s, i) for i, c in enumerate(CHANNELS) for s in starts[c])
    traces, rec_ns, hit_of = [], [], {}
    lengths = {c: [] for c in CHANNELS}
    # float32 noise is drawn twice as fast and the records are stored as float32 anyway.
    noise = rng.standard_normal((len(plan), RECORD_SAMPLES), dtype=np.float32)
    for j, (s, ch) in enumerate(plan):
        x = noise[j].astype(np.float64) * noise_rms_v
        if variable_length:
            clean = np.zeros(RECORD_SAMPLES)
            _render(clean, s, src, arr_ns, amp, ch, gain, resonance, rig=False)
            loud = np.flatnonzero(np.abs(clean) >= trigger_v)
            last = int(loud[-1]) if loud.size else PRETRIGGER_SAMPLES
            m = int(np.clip(last + HIT_TAIL_SAMPLES, MIN_RECORD_SAMPLES, RECORD_SAMPLES))
            x = x[:m]
        lengths[CHANNELS[ch]].append(int(x.size))
        _render(x, s, src, arr_ns, amp, ch, gain, resonance)
        if "ae_dead_channel" in effects and CHANNELS[ch] == "S4":
            x[:] = 0.0
        k = hit_of.setdefault(s, len(hit_of)) if trigger == "nearest" else len(traces)
        tr = Trace(_digitise(x))
        tr.stats.network, tr.stats.station, tr.stats.channel = "AE", CHANNELS[ch], "HHZ"
        tr.stats.sampling_rate = SAMPLING_RATE_HZ
        tr.stats.starttime = UTCDateTime(ns=run_start_ns + s)
        tr.stats.ae = AttribDict(hit_index=int(k), record_start_ns=int(run_start_ns + s),
                                 run_time_ns=int(s), sample_offset=int(s // SAMPLE_NS))
        traces.append(tr)
        rec_ns.append(int(run_start_ns + s))
    meta = {"run": str(run), "gain_db": float(gain_db), "trigger_v": float(trigger_v),
            "sensor": SENSOR, "pretrigger_samples": PRETRIGGER_SAMPLES,
            "record_start_ns": rec_ns, "run_start_ns": run_start_ns,
            "drilling_window_s": [0.0, float(src.duration_s)],
            "max_records_per_channel": int(max_records), "trigger_mode": trigger,
            "adc_step_v": ADC_STEP_V, "sensor_locations_mm": _sensor_locations(),
            "wave_speed_m_s": float(wave_speed_m_s),
            "source_region_mm": _bit_face_region(src)}
    rec = AEHits(Stream(traces), meta=meta, source=f"<virtual lab {run}>",
                 provenance={"format": "virtuallab"})
    truth = _truth(src, arr_ns, amp, gain, noise_rms_v, resonance, starts, max_records,
                   trigger_v, wave_speed_m_s, lengths)
    return rec, truth


def _truth(src, arr_ns, amp, gain, noise_rms_v, resonance, starts, max_records, trigger_v,
           wave_speed_m_s, lengths=None):
    """Ground truth: sources, per-sensor arrivals inside the records, run summary."""
    energy, peak, snr = _burst_truth(src, arr_ns, amp, gain, noise_rms_v, resonance)
    blen_ns = _burst_length_s(src.rise_s, src.decay_s) * 1e9
    rows = {k: [] for k in ("burst", "channel", "record_start_ns", "arrival_ns", "peak_v",
                            "energy_v2s", "snr_db", "complete", "follower")}
    triggered = np.zeros(src.n_bursts, bool)
    for i, c in enumerate(CHANNELS):
        for j, s in enumerate(starts[c]):
            rec_len = (lengths[c][j] if lengths else RECORD_SAMPLES) * SAMPLE_NS
            inside = np.flatnonzero((arr_ns[:, i] >= s) & (arr_ns[:, i] < s + rec_len))
            for k in inside:
                rows["burst"].append(int(k))
                rows["channel"].append(trace_id(c))
                rows["record_start_ns"].append(int(s))
                rows["arrival_ns"].append(float(arr_ns[k, i]))
                rows["peak_v"].append(float(peak[k, i]))
                rows["energy_v2s"].append(float(energy[k, i]))
                rows["snr_db"].append(float(snr[k, i]))
                rows["complete"].append(bool(arr_ns[k, i] + blen_ns[k] <= s + rec_len))
                rows["follower"].append(bool(src.follower[k]))
                if c == TRIGGER_CHANNEL and gain * peak[k, i] >= trigger_v:
                    triggered[k] = True
    n_rec = {c: len(v) for c, v in starts.items()}
    capped = any(v >= max_records for v in n_rec.values())
    trig_e = energy[triggered, CHANNELS.index(TRIGGER_CHANNEL)]
    return {
        "duration_s": src.duration_s,
        "n_bursts": src.n_bursts,
        "n_records_per_channel": n_rec,
        "capped": bool(capped),
        "wave_speed_m_s": float(wave_speed_m_s),
        "noise_rms_v": float(noise_rms_v),
        "source_event_rate_per_s": float(np.sum(~src.follower) / src.duration_s),
        "triggering_bursts": int(triggered.sum()),
        "mean_energy_v2s": float(trig_e.mean()) if trig_e.size else None,
        "median_energy_v2s": float(np.median(trig_e)) if trig_e.size else None,
        "bursts": {
            "time_ns": src.time_ns.tolist(),
            "amplitude_v": src.amplitude_v.tolist(),
            "frequency_hz": src.frequency_hz.tolist(),
            "rise_s": src.rise_s.tolist(),
            "decay_s": src.decay_s.tolist(),
            "x_mm": src.xyz_mm[:, 0].tolist(), "y_mm": src.xyz_mm[:, 1].tolist(),
            "z_mm": src.xyz_mm[:, 2].tolist(),
            "follower": src.follower.tolist(),
            "energy_v2s": energy.tolist(),
            "peak_v": peak.tolist(),
        },
        "rig_time_ns": src.rig_time_ns.tolist(),
        "rig_amplitude_v": src.rig_amplitude_v.tolist(),
        "electrical_time_ns": src.elec_time_ns.tolist(),
        "electrical_amplitude_v": src.elec_amplitude_v.tolist(),
        "arrivals": rows,
    }


def record_continuous(src: SourceProcess, rng, *, start_s=0.0, duration_s=None, run="run",
                      noise_rms_v=DEFAULT_NOISE_RMS_V, gain_db=GAIN_DB,
                      wave_speed_m_s=WAVE_SPEED_M_S, run_start=RUN_EPOCH,
                      effects=frozenset()):
    """Write a stretch of a source process as one continuous trace per channel.

    Parameters
    ----------
    src : SourceProcess
        The run's sources.
    rng : numpy.random.Generator
        Random stream (noise).
    start_s : float
        Start of the stretch from the run start (rounded to the 100 ns sample clock). [s]
    duration_s : float, optional
        Length of the stretch (default: to the end of the run). Keep it short: 0.1 s is
        a million samples per channel. [s]
    run, noise_rms_v, gain_db, wave_speed_m_s, run_start, effects
        As in `record_triggered`. [V], [dB], [m/s]

    Returns
    -------
    (AEHits, dict)
        Four traces (one per sensor) and the ground truth in the same layout as
        `record_triggered` (one "record" per channel).
    """
    resonance = "ae_sensor_resonance" in effects
    gain = 10 ** (gain_db / 20)
    if duration_s is None:
        duration_s = src.duration_s - start_s
    s = int(round(start_s * 1e9 / SAMPLE_NS)) * SAMPLE_NS
    n = int(round(duration_s * SAMPLING_RATE_HZ))
    if n <= 0:
        raise InputError(f"duration_s: expected a positive stretch, got {duration_s!r}")
    arr_ns, amp = _arrivals(src, wave_speed_m_s)
    run_start_ns = int(run_start.ns)
    traces = []
    for ch, c in enumerate(CHANNELS):
        x = rng.normal(0.0, noise_rms_v, n)
        _render(x, s, src, arr_ns, amp, ch, gain, resonance)
        tr = Trace(_digitise(x))
        tr.stats.network, tr.stats.station, tr.stats.channel = "AE", c, "HHZ"
        tr.stats.sampling_rate = SAMPLING_RATE_HZ
        tr.stats.starttime = UTCDateTime(ns=run_start_ns + s)
        tr.stats.ae = AttribDict(hit_index=0, record_start_ns=run_start_ns + s, run_time_ns=s,
                                 sample_offset=s // SAMPLE_NS)
        traces.append(tr)
    meta = {"run": str(run), "gain_db": float(gain_db), "trigger_v": None, "sensor": SENSOR,
            "pretrigger_samples": None, "record_start_ns": [run_start_ns + s] * 4,
            "run_start_ns": run_start_ns, "drilling_window_s": [s * 1e-9, s * 1e-9 + n * 1e-7],
            "continuous": True, "adc_step_v": ADC_STEP_V}
    rec = AEHits(Stream(traces), meta=meta, source=f"<virtual lab {run} continuous>",
                 provenance={"format": "virtuallab"})
    truth = _truth(src, arr_ns, amp, gain, noise_rms_v, resonance,
                   {c: [s] for c in CHANNELS}, np.inf, np.inf, wave_speed_m_s)
    # One long "record": completeness is relative to its end.
    return rec, truth


def simulate_ae_run(rng, duration_s=5.0, *, run="run", event_rate_per_s=20.0, b_value=1.2,
                    noise_rms_v=DEFAULT_NOISE_RMS_V, trigger="nearest",
                    max_records=MAX_RECORDS_PER_CHANNEL, effects=frozenset(),
                    variable_length=False, **source_kw):
    """Draw a run's sources and record them as the lab's triggered records.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream.
    duration_s : float
        Drilling window. [s]
    run : str
        Run id.
    event_rate_per_s : float
        Mean rate of independent bursts. [1/s]
    b_value : float
        Amplitude b-value (``M = dB_AE / 20``). [-]
    noise_rms_v : float
        Broadband noise RMS after the preamp. [V]
    trigger : {"nearest", "each"}
        DAQ trigger mode (see `record_triggered`).
    max_records : int
        DAQ cap of records per channel. [-]
    effects : frozenset of str
        Names from `EFFECTS`.
    variable_length : bool
        Vallen-style records whose length follows the hit (see `record_triggered`).
    **source_kw
        Passed to `draw_source_process` (``electrical_rate_per_s`` switches on the
        electrical transients).

    Returns
    -------
    (AEHits, dict)
        As `record_triggered`.
    """
    src = draw_source_process(rng, duration_s, event_rate_per_s=event_rate_per_s,
                              b_value=b_value, **source_kw)
    return record_triggered(src, rng, run=run, noise_rms_v=noise_rms_v, trigger=trigger,
                            max_records=max_records, effects=effects,
                            variable_length=variable_length)


def simulate_ae_continuous(rng, duration_s=0.05, *, run="run", event_rate_per_s=200.0,
                           noise_rms_v=DEFAULT_NOISE_RMS_V, effects=frozenset(), **source_kw):
    """Draw sources and return both recordings of them: triggered and continuous.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream.
    duration_s : float
        Length of the run (the continuous record spans all of it). [s]
    run : str
        Run id.
    event_rate_per_s : float
        Mean rate of independent bursts. [1/s]
    noise_rms_v : float
        Broadband noise RMS after the preamp. [V]
    effects : frozenset of str
        Names from `EFFECTS`.
    **source_kw
        Passed to `draw_source_process`.

    Returns
    -------
    dict
        ``source`` (`SourceProcess`), ``triggered`` and ``continuous`` ((AEHits, truth)
        pairs of the same sources, independent noise).
    """
    src = draw_source_process(rng, duration_s, event_rate_per_s=event_rate_per_s, **source_kw)
    trig = record_triggered(src, rng, run=run, noise_rms_v=noise_rms_v, effects=effects)
    cont = record_continuous(src, rng, run=run, noise_rms_v=noise_rms_v, effects=effects)
    return {"source": src, "triggered": trig, "continuous": cont}


# Per-compliance source factors: rigid strings transmit fewer but stronger emissions (the
# thesis's finding: highest average energy, lowest event rate, at equal WOB).
_COMPLIANCE_RATE = {"rigid": 0.3, "medium": 1.0, "strong": 1.6}
_COMPLIANCE_DB = {"rigid": 8.0, "medium": 1.5, "strong": 0.0}


def _run_model(run: dict) -> dict:
    """AE source parameters of one planned run (documented in `generate_ae_campaign`)."""
    wob = float(run.get("wob_kN", run.get("wob_kn", 3.0)))
    rop = float(run.get("rop_m_per_h", 2.0))
    comp = str(run.get("compliance", "medium"))
    wob_ref, rop_ref = 3.5, 2.0
    db_shift = (20.0 * np.log10(max(wob, 1e-3) / wob_ref) + 8.0 * np.log10(max(rop, 1e-3) /
                rop_ref) + _COMPLIANCE_DB.get(comp, 1.5))
    rate = 16.0 * (max(rop, 1e-3) / rop_ref) ** 0.5 * _COMPLIANCE_RATE.get(comp, 1.0)
    duration = float(np.clip(0.015 / max(rop, 1e-6) * 3600.0, 2.0, 30.0))
    return {"wob_kN": wob, "rop_m_per_h": rop, "compliance": comp,
            "amplitude_shift_db": float(db_shift), "event_rate_per_s": float(rate),
            "duration_s": duration}


def generate_ae_campaign(runs, rng, effects=frozenset()):
    """AE records of the planned drilling runs.

    Parameters
    ----------
    runs : list of dict
        The run plan (`labdata.virtuallab.drilloff.plan_lab_runs`): ``run``, ``compliance``,
        ``wob_kN``, ``rop_m_per_h`` (truth) ...
    rng : numpy.random.Generator
        Random stream.
    effects : frozenset of str
        Names from `EFFECTS`.

    Returns
    -------
    list of (AEHits, dict)
        One triggered record per run and its ground truth: the run model
        (``amplitude_shift_db``, ``event_rate_per_s``, ``duration_s``), the truth of
        `record_triggered` without the bulky per-arrival table (sources and run summary).

    Notes
    -----
    Source amplitudes shift by
    :math:`20\\log_{10}(W/3.5\\,\\mathrm{kN}) + 8\\log_{10}(R/2\\,\\mathrm{m/h}) + c` dB
    (``c`` = 8, 1.5, 0 dB for rigid, medium, strong) and the burst rate is
    :math:`16\\,(R/2)^{0.5} k` per second (``k`` = 0.3, 1, 1.6): energy rises with WOB
    and ROP, and rigid has the highest energy and the lowest rate. The drilling window
    is the time to drill 15 mm at the run's ROP (2-30 s).
    """
    out = []
    for i, run in enumerate(runs):
        model = _run_model(run)
        src = draw_source_process(rng, model["duration_s"],
                                  event_rate_per_s=model["event_rate_per_s"],
                                  min_amplitude_db=72.0 + model["amplitude_shift_db"])
        start = RUN_EPOCH + 3600.0 * i
        rec, truth = record_triggered(src, rng, run=str(run.get("run", f"run-{i:02d}")),
                                      run_start=start, effects=frozenset(effects))
        if "compliance" in run:
            rec.meta["compliance"] = run["compliance"]
        if "wob_kN" in run:
            rec.meta["wob_kn"] = float(run["wob_kN"])
        truth = {k: v for k, v in truth.items() if k != "arrivals"}
        truth["model"] = model
        out.append((rec, truth))
    return out
