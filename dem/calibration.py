"""Numerical rock-mechanics lab tests on bonded specimens, and their calibration.

Lab tests (each returns a :class:`LabTestResult` with the curve as a DataFrame):

- :func:`ucs_test` -- unconfined compression between two frictionless rigid
  platens moving together at a constant, slow strain rate; Young's modulus and
  Poisson's ratio at half the peak stress, peak = UCS.
- :func:`brazilian_test` -- a disk carved from a specimen, compressed across a
  diameter; tensile strength ``sigma_t = 2 F / (pi D t)``.
- :func:`biaxial_test` -- confining stress held on two side walls by a servo
  while the platens load; :func:`strength_envelope` fits the Mohr-Coulomb line
  ``sigma_1 = UCS + q sigma_3`` through several peaks (statsmodels OLS).
- :func:`quasi_static_check` -- the same UCS test at half the rate: a quasi-static
  test changes by no more than a few per cent.

Calibration (:func:`calibrate`) tunes two micro-parameters to two macro targets
by the scaling laws of the bonded-particle model (Potyondy & Cundall 2004,
§3.1-3.2): at fixed stiffness ratios, geometry and strength ratios, the modulus
``E`` is proportional to the contact-and-bond modulus (``E_c = Ē_c`` scaled
together) and the strength is proportional to the bond strengths (``σ̄c``, ``τ̄c``
and their s.d. scaled together), each nearly independent of the other knob.
Each iteration multiplies the moduli by ``(E_target/E)^(1/b_E)`` and the
strengths by ``(UCS_target/UCS)^(1/b_U)``, with exponents ``b = 1`` (the scaling
laws) refined by secants once two iterations exist; a few UCS runs suffice.

References
----------
Potyondy, D.O. and Cundall, P.A. (2004). A bonded-particle model for rock.
Int. J. Rock Mech. Min. Sci. 41, 1329-1364. https://doi.org/10.1016/j.ijrmms.2004.09.011
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .bonds import add_bonds
from .engine import Simulation
from .errors import DemError
from .genesis import Specimen
from .jit import get_threads, set_threads
from .materials import Material
from .params import DampingParams
from .state import State
from .walls import Walls

__all__ = ["LabTestResult", "build_state", "ucs_test", "brazilian_test", "biaxial_test",
           "quasi_static_check", "strength_envelope", "modulus_at_half_peak",
           "scaling_update", "secant_exponents", "calibrate", "CalibrationResult",
           "seed_table"]


@dataclass
class LabTestResult:
    """Outcome of one numerical lab test.

    Attributes
    ----------
    test : str
        ``"ucs"``, ``"brazilian"`` or ``"biaxial"``.
    curve : pandas.DataFrame
        ``time_s, axial_strain, lateral_strain, axial_stress_MPa, lateral_stress_MPa,
        platen_force_N, bonds_broken`` (strains compression-positive axial,
        extension-positive lateral).
    peak_stress_Pa : float
        Peak axial stress (UCS, or peak ``sigma_1`` in a biaxial test; for a
        Brazilian test the tensile strength). [Pa]
    youngs_modulus_Pa : float
        Tangent modulus at half the peak (NaN for a Brazilian test). [Pa]
    secant_modulus_Pa : float
        Secant modulus at half the peak. [Pa]
    poisson_ratio : float
        ``-d(lateral strain)/d(axial strain)`` at half the peak (NaN if not measured). [-]
    confining_stress_Pa : float
        Confining stress (0 for UCS and Brazilian). [Pa]
    n_bonds, n_bonds_broken : int
        Bonds installed, and broken by the end of the test. [-]
    breaks : pandas.DataFrame
        Every bond break (`dem.engine.Simulation.bond_breaks`: time, place, mode
        tension/shear, released energy), for comparison with AE.
    info : dict
        Strain rate, steps, time step, particle count, seed, wall time.
    """

    test: str
    curve: pd.DataFrame
    peak_stress_Pa: float
    youngs_modulus_Pa: float = float("nan")
    secant_modulus_Pa: float = float("nan")
    poisson_ratio: float = float("nan")
    confining_stress_Pa: float = 0.0
    n_bonds: int = 0
    n_bonds_broken: int = 0
    breaks: pd.DataFrame | None = None
    info: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Scalar results with unit-suffixed keys (JSON-able)."""
        out = {"test": self.test, "peak_stress_MPa": self.peak_stress_Pa / 1e6,
               "youngs_modulus_GPa": self.youngs_modulus_Pa / 1e9,
               "secant_modulus_GPa": self.secant_modulus_Pa / 1e9,
               "poisson_ratio": self.poisson_ratio,
               "confining_stress_MPa": self.confining_stress_Pa / 1e6,
               "n_bonds": self.n_bonds, "n_bonds_broken": self.n_bonds_broken}
        out.update({k: v for k, v in self.info.items() if np.isscalar(v)})
        return out


# --------------------------------------------------------------------------- set-up
def _threaded(fn):
    """Run a lab test with `threads` Numba threads (default 1), restored afterwards.

    One thread by default: on a shared machine the parallel kernels slowed a
    1345-particle UCS test twentyfold when the cores were oversubscribed.
    """
    @functools.wraps(fn)
    def wrapper(*args, threads=1, **kwargs):
        before = get_threads()
        set_threads(threads)
        try:
            return fn(*args, **kwargs)
        finally:
            set_threads(before)
    wrapper.__doc__ = (fn.__doc__ or "") + (
        "\n    All lab tests also take ``threads`` (Numba threads, default 1).\n")
    return wrapper


def build_state(specimen: Specimen, material: Material) -> State:
    """Engine state of a specimen: particles, and bonds with this material's law.

    Bond strengths with a non-zero s.d. are drawn per bond from
    ``default_rng([specimen.seed, 1])``, so a specimen and material give one state.
    """
    if not isinstance(specimen, Specimen):
        raise DemError(f"specimen must be a dem.genesis.Specimen, got {type(specimen).__name__}")
    if not isinstance(material, Material):
        raise DemError(f"material must be a dem.materials.Material, got {type(material).__name__}")
    p = specimen.positions_m
    st = State.from_arrays(p[:, 0], p[:, 1], specimen.radii_m,
                           thickness_m=specimen.thickness_m,
                           density_kg_m3=material.density_kg_m3)
    b = material.bond
    random = b.tensile_strength_sd_Pa > 0 or b.cohesion_sd_Pa > 0
    rng = np.random.default_rng([int(specimen.seed), 1]) if random else None
    add_bonds(st, specimen.bonds, b, rng=rng)
    return st


def _extent(st):
    x, y, r = st.x_m, st.y_m, st.r_m
    return (float(np.min(x - r)), float(np.max(x + r)), float(np.min(y - r)),
            float(np.max(y + r)))


def _side_groups(st, band_m):
    """Particles on the left/right surface in the middle 60 % of the height (away
    from the platens, whose frictionless contact still perturbs the ends)."""
    x0, x1, y0, y1 = _extent(st)
    x, y, r = st.x_m, st.y_m, st.r_m
    mid = (y > y0 + 0.2 * (y1 - y0)) & (y < y1 - 0.2 * (y1 - y0))
    left = np.flatnonzero(mid & (x - r < x0 + band_m))
    right = np.flatnonzero(mid & (x + r > x1 - band_m))
    return left, right


def _check_rate(strain_rate_per_s):
    v = float(strain_rate_per_s)
    if not (math.isfinite(v) and 0 < v <= 50):
        raise DemError(f"strain_rate_per_s={strain_rate_per_s!r}: must be in (0, 50] 1/s "
                       "(a quasi-static test is below about 1 1/s)")
    return v


def modulus_at_half_peak(strain, stress_Pa, lateral_strain=None, window=(0.3, 0.7)):
    """Tangent and secant modulus (and Poisson's ratio) around half the peak.

    Parameters
    ----------
    strain : array_like
        Axial strain, compression positive. [-]
    stress_Pa : array_like
        Axial stress. [Pa]
    lateral_strain : array_like, optional
        Lateral strain, extension positive. [-]
    window : (float, float)
        Pre-peak stress window, as fractions of the peak, of the tangent fit. [-]

    Returns
    -------
    tangent_Pa, secant_Pa, poisson : float
        Slope of the least-squares line of stress on strain in the window; the
        secant ``sigma_50 / eps_50`` at the first point above half the peak; the
        slope of lateral on axial strain in the same window. [Pa], [Pa], [-]
    """
    e = np.asarray(strain, dtype=float)
    s = np.asarray(stress_Pa, dtype=float)
    if e.shape != s.shape or e.size < 4:
        raise DemError(f"modulus_at_half_peak: need >= 4 matching points, got "
                       f"{e.size} strains and {s.size} stresses")
    k = int(np.argmax(s))
    peak = s[k]
    if not peak > 0:
        raise DemError("modulus_at_half_peak: the stress never rises above zero")
    sel = np.flatnonzero((s[:k + 1] >= window[0] * peak) & (s[:k + 1] <= window[1] * peak))
    if sel.size < 3:
        raise DemError(f"modulus_at_half_peak: only {sel.size} points between "
                       f"{window[0]} and {window[1]} of the peak; record more often")
    tangent = float(np.polyfit(e[sel], s[sel], 1)[0])
    j = int(np.argmax(s[:k + 1] >= 0.5 * peak))
    secant = float(s[j] / e[j]) if e[j] > 0 else float("nan")
    nu = float("nan")
    if lateral_strain is not None:
        lat = np.asarray(lateral_strain, dtype=float)
        nu = float(np.polyfit(e[sel], lat[sel], 1)[0])
    return tangent, secant, nu


def _platen_walls(x0, x1, y0, y1, margin, friction=0.0):
    walls = Walls()
    top = walls.add(x0 - margin, y1, x1 + margin, y1, friction=friction, name="top")
    bottom = walls.add(x0 - margin, y0, x1 + margin, y0, friction=friction, name="bottom")
    return walls, top, bottom


def _records_frame(rec):
    return pd.DataFrame(rec, columns=["time_s", "axial_strain", "lateral_strain",
                                      "axial_stress_MPa", "lateral_stress_MPa",
                                      "platen_force_N", "bonds_broken"])


def _load(sim, top, bottom, rate, h0, stress_fn, lateral_fn, stop_fraction, max_strain,
          every, servo=None, sub=1, min_broken=1):
    """Move the platens together at ``rate * h0`` in total until the stress has
    dropped to ``stop_fraction`` of its peak (or ``max_strain``).

    ``stress_fn(sim, platen_force_N) -> (axial, lateral)`` stresses [Pa]; ``servo(sim)``
    (the biaxial side walls) runs every `every` steps and a curve point is taken every
    `sub` of those.
    """
    v = 0.5 * rate * h0
    sim.walls.set_velocity(top, 0.0, -v)
    sim.walls.set_velocity(bottom, 0.0, v)
    seg = sim.walls.segments_m
    gap0 = seg[top, 1] - seg[bottom, 1]
    rec = []
    state = {"peak": 0.0, "k": 0}
    t0 = sim.time_s

    def cb(s):
        if servo is not None:
            servo(s)
        state["k"] += 1
        if state["k"] % sub:
            return False
        seg = s.walls.segments_m
        f = s.walls.force_N
        gap = seg[top, 1] - seg[bottom, 1]
        eps = (gap0 - gap) / gap0
        force = 0.5 * (f[top, 1] - f[bottom, 1])
        sig, lat = stress_fn(s, force)
        rec.append((s.time_s - t0, eps, lateral_fn(s), sig / 1e6, lat / 1e6, force,
                    s.n_bonds_broken))
        state["peak"] = max(state["peak"], sig)
        if eps > max_strain:
            return True
        # a drop counts as failure only once bonds break (seating noise does not)
        return s.n_bonds_broken >= min_broken and sig < stop_fraction * state["peak"]

    n_max = int(math.ceil(max_strain / rate / sim.dt_s)) + every * sub
    steps = sim.run(n_max, callback=cb, every=every)
    return _records_frame(rec), steps


@_threaded
def ucs_test(specimen: Specimen, material: Material, strain_rate_per_s=0.5,
             local_damping=None, stop_fraction=0.7, max_strain=0.02, n_records=400,
             relax_steps=2000):
    """Unconfined compression test between frictionless platens.

    Parameters
    ----------
    specimen : Specimen
        A rectangular bonded specimen (its vessel walls are removed).
    material : Material
        Micro-parameters.
    strain_rate_per_s : float
        Axial strain rate: each platen moves at ``rate * H / 2``. [1/s]
    local_damping : float, optional
        Local damping; default the material's (P&C: 0.7 for quasi-static tests). [-]
    stop_fraction : float
        Stop once the stress has fallen to this fraction of the peak. [-]
    max_strain : float
        Stop at this axial strain at the latest. [-]
    n_records : int
        Curve points aimed at up to the expected peak strain ``UCS/E ~ sigma_c/E_c``. [-]
    relax_steps : int
        Steps with the platens at rest before loading (the specimen, out of its
        vessel, expands against its bonds). [-]

    Returns
    -------
    LabTestResult

    Notes
    -----
    Axial strain from the platen gap, ``eps_a = (g_0 - g)/g_0``; axial stress
    ``sigma_a = (F_top - F_bottom) / (2 W t)`` with the initial width ``W``;
    lateral strain from the mean ``x`` of the particles on either side in the middle
    60 % of the height, ``eps_l = (w - w_0)/w_0``. ``E`` is the tangent between 30
    and 70 % of the peak, ``nu = d eps_l / d eps_a`` there (P&C measure both at
    half the peak).
    """
    t_start = time.perf_counter()
    rate = _check_rate(strain_rate_per_s)
    st = build_state(specimen, material)
    x0, x1, y0, y1 = _extent(st)
    width, height = x1 - x0, y1 - y0
    walls, top, bottom = _platen_walls(x0, x1, y0, y1, 0.5 * width)
    alpha = material.local_damping if local_damping is None else float(local_damping)
    sim = Simulation(st, contact=material.contact, walls=walls,
                     damping=DampingParams(alpha))
    sim.run(int(relax_steps))
    left, right = _side_groups(st, 1.5 * specimen.radii_m.max())
    if left.size < 3 or right.size < 3:
        raise DemError("ucs_test: specimen too small to measure lateral strain "
                       f"({left.size} left, {right.size} right surface particles)")
    w0 = float(st.x_m[right].mean() - st.x_m[left].mean())
    t = specimen.thickness_m

    expected_peak = material.bond.tensile_strength_Pa / material.contact.modulus_Pa
    every = max(int(expected_peak / rate / sim.dt_s / n_records), 1)
    curve, steps = _load(
        sim, top, bottom, rate, height, stress_fn=lambda s, f: (f / (width * t), 0.0),
        lateral_fn=lambda s: float(s.state.x_m[right].mean() - s.state.x_m[left].mean())
        / w0 - 1.0,
        stop_fraction=stop_fraction, max_strain=max_strain, every=every)
    return _finish("ucs", curve, sim, specimen, rate, steps, t_start, 0.0, every)


def _finish(test, curve, sim, specimen, rate, steps, t_start, confining, every):
    stress = curve["axial_stress_MPa"].to_numpy() * 1e6
    k = int(np.argmax(stress))
    peak = float(stress[k])
    if k == len(stress) - 1:
        raise DemError(f"{test} test: no peak before the strain limit "
                       f"({curve['axial_strain'].iloc[-1]:.4g}); raise max_strain")
    E = Es = nu = float("nan")
    if test != "brazilian":
        lat = curve["lateral_strain"].to_numpy()
        dev = stress - confining
        base = curve["axial_strain"].to_numpy()
        E, Es, nu = modulus_at_half_peak(base, dev, lat)
    info = {"strain_rate_per_s": rate, "steps": int(steps), "time_step_s": sim.dt_s,
            "n_particles": specimen.n_particles, "seed": specimen.seed,
            "record_every_steps": int(every), "wall_time_s": time.perf_counter() - t_start,
            "strain_at_peak": float(curve["axial_strain"].iloc[k])}
    return LabTestResult(test=test, curve=curve, peak_stress_Pa=peak, youngs_modulus_Pa=E,
                         secant_modulus_Pa=Es, poisson_ratio=nu,
                         confining_stress_Pa=confining, n_bonds=len(sim.state.bonds),
                         n_bonds_broken=sim.n_bonds_broken, breaks=sim.bond_breaks(),
                         info=info)


@_threaded
def brazilian_test(specimen: Specimen, material: Material, diameter_m=None,
                   strain_rate_per_s=0.5, local_damping=None, stop_fraction=0.7,
                   max_strain=0.02, n_records=300, relax_steps=2000, platen_friction=0.5,
                   min_broken_fraction=0.02):
    """Brazilian (diametral compression) test of a disk carved from `specimen`.

    Parameters
    ----------
    specimen : Specimen
        A rectangular specimen; the disk is carved at its centre (``carve_disk``).
    material : Material
        Micro-parameters.
    diameter_m : float, optional
        Disk diameter; default the specimen width less one largest particle diameter. [m]
    local_damping, stop_fraction, max_strain, n_records, relax_steps
        As in :func:`ucs_test`.
    strain_rate_per_s : float
        Platen closing rate over the diameter. [1/s]
    platen_friction : float
        Platen friction: a disk held at two points between frictionless platens
        rolls instead of loading. [-]
    min_broken_fraction : float
        The test stops after the peak only once this fraction of the bonds has
        broken: crushing under a platen drops the force before the disk splits. [-]

    Returns
    -------
    LabTestResult
        ``peak_stress_Pa`` is the tensile strength ``sigma_t = 2 F / (pi D t)``;
        the curve's ``axial_stress_MPa`` column holds ``2 F / (pi D t)``.
    """
    t_start = time.perf_counter()
    rate = _check_rate(strain_rate_per_s)
    if diameter_m is None:
        diameter_m = min(specimen.width_m, specimen.height_m) - 2 * specimen.radii_m.max()
    disk = specimen.carve_disk(diameter_m)
    st = build_state(disk, material)
    x0, x1, y0, y1 = _extent(st)
    d = y1 - y0
    walls, top, bottom = _platen_walls(x0, x1, y0, y1, 0.5 * (x1 - x0), platen_friction)
    alpha = material.local_damping if local_damping is None else float(local_damping)
    sim = Simulation(st, contact=material.contact, walls=walls, damping=DampingParams(alpha))
    sim.run(int(relax_steps))
    t = specimen.thickness_m
    expected = 2 * material.bond.tensile_strength_Pa / material.contact.modulus_Pa
    every = max(int(expected / rate / sim.dt_s / n_records), 1)
    curve, steps = _load(sim, top, bottom, rate, d,
                         stress_fn=lambda s, f: (f / (0.5 * math.pi * d * t), 0.0),
                         lateral_fn=lambda s: float("nan"), stop_fraction=stop_fraction,
                         max_strain=max_strain, every=every,
                         min_broken=max(1, int(min_broken_fraction * len(st.bonds))))
    res = _finish("brazilian", curve, sim, disk, rate, steps, t_start, 0.0, every)
    res.info["diameter_m"] = float(d)
    return res


@_threaded
def biaxial_test(specimen: Specimen, material: Material, confining_stress_Pa,
                 strain_rate_per_s=0.5, local_damping=None, stop_fraction=0.85,
                 max_strain=0.03, n_records=400, servo_every=10, servo_gain=1.0,
                 confine_tolerance=0.02, max_confine_steps=40000):
    """Biaxial test: side walls servo-held at the confining stress, platens loading.

    Parameters
    ----------
    specimen, material, strain_rate_per_s, local_damping, stop_fraction, max_strain, n_records
        As in :func:`ucs_test`.
    confining_stress_Pa : float
        Confining stress ``sigma_3`` on the side walls. [Pa]
    max_confine_steps : int
        Largest number of steps of the isotropic confinement stage. [-]
    servo_every : int
        Steps between servo updates of the side-wall velocities. [-]
    servo_gain : float
        Fraction of the force error removed per update (PFC's servo alpha). [-]
    confine_tolerance : float
        Relative error on all four walls accepted to start loading. [-]

    Returns
    -------
    LabTestResult
        ``peak_stress_Pa`` is the peak ``sigma_1``; E and nu are measured on the
        deviator ``sigma_1 - sigma_3``; ``lateral_stress_MPa`` is the side-wall stress.

    Notes
    -----
    Servo (PFC): wall velocity ``v = G (sigma - sigma_req)`` with
    ``G = alpha L t / (N_c k_n n dt)``, ``N_c ~ L/(2 r_mean)`` wall contacts of
    stiffness ``k_n`` and ``n`` steps between updates.
    """
    t_start = time.perf_counter()
    rate = _check_rate(strain_rate_per_s)
    p = float(confining_stress_Pa)
    if not (math.isfinite(p) and p >= 0):
        raise DemError(f"biaxial_test: confining_stress_Pa={confining_stress_Pa!r} must be >= 0")
    st = build_state(specimen, material)
    x0, x1, y0, y1 = _extent(st)
    width, height = x1 - x0, y1 - y0
    walls = Walls()
    top = walls.add(x0 - 0.5 * width, y1, x1 + 0.5 * width, y1, name="top")
    bottom = walls.add(x0 - 0.5 * width, y0, x1 + 0.5 * width, y0, name="bottom")
    left = walls.add(x0, y0 - 0.5 * height, x0, y1 + 0.5 * height, name="left")
    right = walls.add(x1, y0 - 0.5 * height, x1, y1 + 0.5 * height, name="right")
    alpha = material.local_damping if local_damping is None else float(local_damping)
    sim = Simulation(st, contact=material.contact, walls=walls, damping=DampingParams(alpha))
    t = specimen.thickness_m
    kn = material.contact.kn_N_m(t)
    r_mean = float(specimen.radii_m.mean())
    dt = sim.dt_s

    def gaps(s):
        seg = s.walls.segments_m
        return seg[top, 1] - seg[bottom, 1], seg[right, 0] - seg[left, 0]

    def gain(length):
        n_c = max(length / (2 * r_mean), 1.0)
        return servo_gain * length * t / (n_c * kn * servo_every * dt)

    def stresses(s):
        f = s.walls.force_N
        h, w = gaps(s)
        return 0.5 * (f[top, 1] - f[bottom, 1]) / (w * t), 0.5 * (f[right, 0] - f[left, 0]) / (h * t)

    def servo_sides(s):
        h, w = gaps(s)
        _, sx = stresses(s)
        v = gain(h) * (sx - p)
        s.walls.set_velocity(left, -v, 0.0)
        s.walls.set_velocity(right, v, 0.0)

    def servo_all(s):
        servo_sides(s)
        h, w = gaps(s)
        sy, _ = stresses(s)
        v = gain(w) * (sy - p)
        s.walls.set_velocity(top, 0.0, v)
        s.walls.set_velocity(bottom, 0.0, -v)
        sx = stresses(s)[1]
        ok = abs(sy - p) <= confine_tolerance * max(p, 1e5) and \
            abs(sx - p) <= confine_tolerance * max(p, 1e5)
        done["n"] = done["n"] + 1 if ok else 0
        return done["n"] >= 5

    done = {"n": 0}
    if p > 0:
        sim.run(int(max_confine_steps), callback=servo_all, every=servo_every)
        if done["n"] < 5:
            sy, sx = stresses(sim)
            raise DemError(f"biaxial_test: confinement {p:.3g} Pa not reached in "
                           f"{max_confine_steps} steps (platens {sy:.3g}, sides {sx:.3g} Pa)")
    else:
        sim.run(2000)
    h0, w0 = gaps(sim)
    expected_peak = (material.bond.tensile_strength_Pa + 3 * p) / material.contact.modulus_Pa
    sub = max(int(expected_peak / rate / dt / n_records / servo_every), 1)
    curve, steps = _load(sim, top, bottom, rate, h0, lambda s, f: stresses(s),
                         lambda s: gaps(s)[1] / w0 - 1.0, stop_fraction, max_strain,
                         servo_every, servo=servo_sides, sub=sub)
    return _finish("biaxial", curve, sim, specimen, rate, steps, t_start, p,
                   servo_every * sub)


def quasi_static_check(specimen: Specimen, material: Material, strain_rate_per_s=0.5,
                       **kwargs):
    """UCS at `strain_rate_per_s` and at half of it; relative changes of UCS and E.

    Returns
    -------
    dict
        ``ucs_change`` and ``modulus_change`` (``(X_half - X)/X``), and both results.
    """
    fast = ucs_test(specimen, material, strain_rate_per_s, **kwargs)
    slow = ucs_test(specimen, material, 0.5 * strain_rate_per_s, **kwargs)
    return {"ucs_change": slow.peak_stress_Pa / fast.peak_stress_Pa - 1.0,
            "modulus_change": slow.youngs_modulus_Pa / fast.youngs_modulus_Pa - 1.0,
            "fast": fast, "slow": slow}


def strength_envelope(results):
    """Mohr-Coulomb envelope through the peaks of UCS/biaxial tests.

    Parameters
    ----------
    results : sequence of LabTestResult
        At least two tests at different confining stresses.

    Returns
    -------
    dict
        ``cohesion_Pa``, ``friction_angle_deg``, ``ucs_intercept_Pa``, ``slope_q``
        and ``ols`` (the statsmodels results object of ``sigma_1 ~ sigma_3``).

    Notes
    -----
    ``sigma_1 = C_0 + q sigma_3``, ``sin(phi) = (q - 1)/(q + 1)``,
    ``c = C_0 (1 - sin(phi)) / (2 cos(phi))``.
    """
    import statsmodels.api as sm

    s3 = np.array([r.confining_stress_Pa for r in results], dtype=float)
    s1 = np.array([r.peak_stress_Pa for r in results], dtype=float)
    if s3.size < 2 or np.unique(s3).size < 2:
        raise DemError(f"strength_envelope: need tests at >= 2 confining stresses, got "
                       f"{sorted(set(s3.tolist()))}")
    ols = sm.OLS(s1, sm.add_constant(s3)).fit()
    c0, q = float(ols.params[0]), float(ols.params[1])
    if not q > 1:
        raise DemError(f"strength_envelope: slope q={q:.3g} <= 1 (peak does not grow with "
                       "confinement): no friction angle")
    sphi = (q - 1) / (q + 1)
    phi = math.asin(sphi)
    return {"cohesion_Pa": c0 * (1 - sphi) / (2 * math.cos(phi)),
            "friction_angle_deg": math.degrees(phi), "ucs_intercept_Pa": c0, "slope_q": q,
            "ols": ols}


# --------------------------------------------------------------------------- calibration
def scaling_update(params, measured, targets, exponents):
    """One step of the scaling-law calibration, in log space.

    Parameters
    ----------
    params : array_like
        Current knobs (e.g. modulus, strength). [any unit]
    measured, targets : array_like
        Measured and target macro values, same order. [any unit]
    exponents : array_like
        ``b`` in ``macro ~ knob^b`` (1 for the bonded-particle scaling laws). [-]

    Returns
    -------
    numpy.ndarray
        New knobs ``p (target/measured)^(1/b)``. [same unit as params]
    """
    p = np.asarray(params, dtype=float)
    m = np.asarray(measured, dtype=float)
    tg = np.asarray(targets, dtype=float)
    b = np.asarray(exponents, dtype=float)
    if np.any(~np.isfinite(m)) or np.any(m <= 0):
        raise DemError(f"scaling_update: measured values must be > 0, got {m.tolist()}")
    if np.any(b <= 0):
        raise DemError(f"scaling_update: exponents must be > 0, got {b.tolist()}")
    return p * (tg / m) ** (1.0 / b)


def secant_exponents(history_params, history_measured, lo=0.5, hi=1.5):
    """Exponents ``b = d ln(macro) / d ln(knob)`` from the last two iterations, clipped
    to ``[lo, hi]``; 1 where the knob did not change. [-]"""
    p = np.log(np.asarray(history_params, dtype=float))
    m = np.log(np.asarray(history_measured, dtype=float))
    if p.shape[0] < 2:
        return np.ones(p.shape[1])
    dp = p[-1] - p[-2]
    dm = m[-1] - m[-2]
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(np.abs(dp) > 1e-3, dm / dp, 1.0)
    return np.clip(np.nan_to_num(b, nan=1.0), lo, hi)


def seed_table(results):
    """One row per UCS result: ``seed, n_particles, ucs_MPa, youngs_modulus_GPa,
    poisson_ratio, bonds_broken, wall_time_s``."""
    return pd.DataFrame([{"seed": r.info["seed"], "n_particles": r.info["n_particles"],
                          "ucs_MPa": r.peak_stress_Pa / 1e6,
                          "youngs_modulus_GPa": r.youngs_modulus_Pa / 1e9,
                          "poisson_ratio": r.poisson_ratio,
                          "bonds_broken": r.n_bonds_broken,
                          "wall_time_s": r.info["wall_time_s"]} for r in results])


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes
    ----------
    material : Material
        The calibrated material, with ``targets`` and ``achieved`` (mean over the
        calibration specimens) filled in.
    history : pandas.DataFrame
        One row per iteration: ``iteration, modulus_GPa, strength_MPa, ucs_MPa,
        youngs_modulus_GPa, poisson_ratio, ucs_error, modulus_error``.
    converged : bool
        Both macro values within `tolerance` of their targets.
    """

    material: Material
    history: pd.DataFrame
    converged: bool
    results: list = field(default_factory=list)


def calibrate(material: Material, specimens, targets=None, tolerance=0.03, max_iter=5,
              test=ucs_test, **test_kwargs) -> CalibrationResult:
    """Calibrate the contact/bond modulus and the bond strengths to UCS and E targets.

    Parameters
    ----------
    material : Material
        Starting micro-parameters (stiffness ratios, friction, strength ratios and
        the s.d./mean ratio are kept).
    specimens : sequence of Specimen
        Specimens whose mean UCS and E are matched (their scatter is what
        :func:`seed_table` reports afterwards).
    targets : dict, optional
        ``{"ucs_Pa": ..., "youngs_modulus_Pa": ...}``; default ``material.targets``.
    tolerance : float
        Relative error on both targets accepted. [-]
    max_iter : int
        Largest number of test rounds (each runs `test` once per specimen). [-]
    test : callable
        ``test(specimen, material, **test_kwargs) -> LabTestResult``; replaceable
        (the unit tests pass a fast analytic stand-in).

    Returns
    -------
    CalibrationResult
    """
    targets = dict(material.targets if targets is None else targets)
    for key in ("ucs_Pa", "youngs_modulus_Pa"):
        if not (key in targets and targets[key] > 0):
            raise DemError(f"calibrate: targets need a positive {key!r}, got {targets}")
    specimens = list(specimens)
    if not specimens:
        raise DemError("calibrate: no specimens given")
    tg = np.array([targets["youngs_modulus_Pa"], targets["ucs_Pa"]])
    base = material
    knobs = [np.array([1.0, 1.0])]
    meas = []
    rows = []
    results = []
    converged = False
    m = material
    for it in range(int(max_iter)):
        res = [test(s, m, **test_kwargs) for s in specimens]
        results = res
        E = float(np.mean([r.youngs_modulus_Pa for r in res]))
        U = float(np.mean([r.peak_stress_Pa for r in res]))
        nu = float(np.mean([r.poisson_ratio for r in res]))
        meas.append(np.array([E, U]))
        err = np.array([E, U]) / tg - 1.0
        rows.append({"iteration": it, "modulus_GPa": m.contact.modulus_Pa / 1e9,
                     "strength_MPa": m.bond.tensile_strength_Pa / 1e6, "ucs_MPa": U / 1e6,
                     "youngs_modulus_GPa": E / 1e9, "poisson_ratio": nu,
                     "modulus_error": err[0], "ucs_error": err[1]})
        if np.all(np.abs(err) <= tolerance):
            converged = True
            break
        if it == max_iter - 1:
            break
        b = secant_exponents(knobs, meas)
        new = scaling_update(knobs[-1], meas[-1], tg, b)
        knobs.append(new)
        m = base.scaled(modulus_factor=new[0], strength_factor=new[1])
    per_seed = seed_table(results)
    achieved = {"ucs_Pa_mean": float(per_seed["ucs_MPa"].mean() * 1e6),
                "youngs_modulus_Pa_mean": float(per_seed["youngs_modulus_GPa"].mean() * 1e9),
                "poisson_ratio_mean": float(per_seed["poisson_ratio"].mean()),
                "seeds": per_seed["seed"].tolist()}
    m = m.replace(targets=targets, achieved=achieved,
                  provenance={**base.provenance, "calibrated_from": base.name,
                              "method": "scaling-law iterations (E ~ E_c, UCS ~ sigma_c)",
                              "iterations": len(rows), "converged": converged,
                              "tolerance": tolerance})
    return CalibrationResult(material=m, history=pd.DataFrame(rows), converged=converged,
                             results=results)
