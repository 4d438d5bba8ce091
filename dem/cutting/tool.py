"""Tool models that hold the cutter vertically in force-controlled cutting runs.

The cutter moves horizontally at a prescribed speed; vertically it is a body of
a tool model driven by the static load W (the cutter's share of the WOB) and
by the rock force. y is up; ``F_rock`` is the upward force of the rock on the
cutter; W pushes down.

`RigidTool`
    The cutter is fixed to the drill-string mass: one body of mass M + m,
    ``(M + m) y'' = F_rock - W``.
`PvardTool`
    The passive vibration-assisted tool: the drill-string mass M sits on a
    spring and damper above the cutter of mass m. With the compression
    ``delta = (y_c - y_c0) - (y_M - y_M0)``::

        M y_M'' = -W + F_s(delta) + C delta'
        m y_c'' = -F_s(delta) - C delta' + F_rock

    The spring law is pluggable: `LinearSpring` (K) or `CurveSpring`
    (any force-deflection curve, e.g. a Belleville stack, with a flat stop).

Notes
-----
With no rock force the relative coordinate of the pVARD tool obeys
``mu delta'' + C delta' + K delta = W m / (M + m)`` with the reduced mass
``mu = M m / (M + m)``, so its natural frequency and damping ratio are
``omega_n = sqrt(K / mu)`` and ``zeta = C / (2 sqrt(K mu))``
(`PvardTool.natural_frequency_rad_s`, `PvardTool.damping_ratio`); the centre
of mass falls at ``W / (M + m)``. In a static cut ``F_rock = W`` and
``delta = W / K``. The thesis emulated a rigid tool with
``C = 2e20 N s/m``; here rigid is its own mechanical model instead.

Coupling with the DEM: the environment calls ``advance(F_rock, dt)`` once per
chunk of DEM steps with the rock force of the last step; the tool integrates
its own ODE with symplectic-Euler sub-steps small enough for its spring and
damper, holding F_rock constant, and returns the cutter displacement, which
the environment imposes on the cutter walls as a velocity over the next
chunk. The rock force so lags by one chunk; chunks of a few DEM steps keep
that lag far below the tool's own periods.

Force balance: the only external forces on the tool are W and the rock force,
so over any window of length T the impulse of the rock force is
``J = W T + Delta p`` exactly, with p the tool's vertical momentum
(`momentum_N_s`, up positive): the mean rock force is ``W + Delta p / T``
and equals W only once the tool's momentum no longer changes over the window
(a steady cut, whole vibration periods). `dem.cutting.outputs.force_balance`
measures both. With the lab's suspended mass M = W / g the tool falls at
about g after release and its mass-spring periods (tens of ms) are longer than
a cut across the 25 mm specimen, so such runs are transients; a tool with a
small mass (an effective, not a suspended, drill-string mass) settles.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import DemError

__all__ = ["LinearSpring", "CurveSpring", "RigidTool", "PvardTool", "G_M_S2"]

#: standard gravity, for the default drill-string mass W / g [m/s^2]
G_M_S2 = 9.80665


def _pos(name, v, zero=False):
    v = float(v)
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero):
        raise DemError(f"{name}={v!r}: must be a finite number {'>= 0' if zero else '> 0'}")
    return v


class LinearSpring:
    """Linear spring ``F = K delta`` (compression positive, acts both ways).

    Parameters
    ----------
    stiffness_N_m : float
        Spring rate K. [N/m]
    """

    def __init__(self, stiffness_N_m):
        self.stiffness_N_m = _pos("LinearSpring.stiffness_N_m", stiffness_N_m)

    def __call__(self, deflection_m):
        return self.stiffness_N_m * np.asarray(deflection_m, dtype=float)

    @property
    def max_stiffness_N_m(self) -> float:
        """Largest tangent stiffness (for the sub-step size). [N/m]"""
        return self.stiffness_N_m


class CurveSpring:
    """A tabulated force-deflection curve, e.g. a Belleville stack, with a stop.

    Between the points the force is interpolated linearly; past the last point
    it continues with the last slope; past `stop_deflection_m` (the stack is
    flat) it rises with `stop_stiffness_N_m`. The spring carries no tension:
    for ``delta < 0`` the force is 0 (the stack lifts off).

    Parameters
    ----------
    deflection_m : array_like
        Deflections, starting at 0, strictly increasing. [m]
    force_N : array_like
        Force at each deflection, starting at 0. [N]
    stop_deflection_m : float, optional
        Deflection at which the stack is flat. [m]
    stop_stiffness_N_m : float, optional
        Stiffness once flat; default 100 x the curve's largest slope. [N/m]
    """

    def __init__(self, deflection_m, force_N, stop_deflection_m=None, stop_stiffness_N_m=None):
        d = np.asarray(deflection_m, dtype=float).ravel()
        f = np.asarray(force_N, dtype=float).ravel()
        if d.size != f.size or d.size < 2:
            raise DemError(f"CurveSpring: deflection_m and force_N need the same length >= 2, "
                           f"got {d.size} and {f.size}")
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(f))):
            raise DemError("CurveSpring: deflection_m and force_N must be finite")
        if d[0] != 0.0 or f[0] != 0.0:
            raise DemError(f"CurveSpring: the curve must start at (0, 0), got ({d[0]}, {f[0]})")
        if np.any(np.diff(d) <= 0):
            k = int(np.argmax(np.diff(d) <= 0)) + 1
            raise DemError(f"CurveSpring: deflection_m must increase strictly (index {k})")
        self.deflection_m, self.force_N = d, f
        slopes = np.diff(f) / np.diff(d)
        self._last_slope = float(slopes[-1])
        kmax = float(np.max(np.abs(slopes)))
        self.stop_deflection_m = (None if stop_deflection_m is None
                                  else _pos("CurveSpring.stop_deflection_m", stop_deflection_m))
        self.stop_stiffness_N_m = (100.0 * kmax if stop_stiffness_N_m is None
                                   else _pos("CurveSpring.stop_stiffness_N_m", stop_stiffness_N_m))
        self.max_stiffness_N_m = kmax if self.stop_deflection_m is None else max(
            kmax, self.stop_stiffness_N_m)

    def _curve(self, d):
        d = np.asarray(d, dtype=float)
        inside = np.interp(d, self.deflection_m, self.force_N)
        beyond = self.force_N[-1] + self._last_slope * (d - self.deflection_m[-1])
        f = np.where(d > self.deflection_m[-1], beyond, inside)
        return np.where(d < 0.0, 0.0, f)

    def __call__(self, deflection_m):
        d = np.asarray(deflection_m, dtype=float)
        f = self._curve(d)
        if self.stop_deflection_m is not None:
            s = self.stop_deflection_m
            f = np.where(d > s, self._curve(s) + self.stop_stiffness_N_m * (d - s), f)
        return f


class _Tool:
    """Common vertical-state bookkeeping of the tool models."""

    def _check_common(self, wob_N, cutter_mass_kg):
        self.wob_N = _pos(f"{type(self).__name__}.wob_N", wob_N, zero=True)
        self.cutter_mass_kg = _pos(f"{type(self).__name__}.cutter_mass_kg", cutter_mass_kg)

    @property
    def cutter_y_m(self) -> float:
        """Cutter displacement from the start (up positive). [m]"""
        return self.y_c

    @property
    def cutter_vy_m_s(self) -> float:
        """Cutter vertical velocity. [m/s]"""
        return self.v_c

    def advance(self, rock_force_N, dt_s):
        """Integrate the tool over `dt_s` with a constant rock force.

        Parameters
        ----------
        rock_force_N : float
            Upward force of the rock on the cutter. [N]
        dt_s : float
            Interval. [s]

        Returns
        -------
        float
            Cutter displacement over the interval (up positive). [m]
        """
        f = float(rock_force_N)
        if not math.isfinite(f):
            raise DemError(f"{type(self).__name__}.advance: rock_force_N={rock_force_N!r} "
                           "is not finite (the DEM diverged?)")
        dt = _pos(f"{type(self).__name__}.advance: dt_s", dt_s)
        n = max(1, int(math.ceil(dt / self.max_substep_s())))
        h = dt / n
        y0 = self.y_c
        for _ in range(n):
            self._substep(f, h)
        self.time_s += dt
        return self.y_c - y0


class RigidTool(_Tool):
    """Cutter fixed to the drill-string mass: ``(M + m) y'' = F_rock - W``.

    Parameters
    ----------
    wob_N : float
        Static load W on this cutter (its share of the WOB). [N]
    mass_kg : float, optional
        Drill-string mass M; default ``W / g`` (the lab's suspended mass). [kg]
    cutter_mass_kg : float
        Cutter mass m. [kg]
    """

    kind = "rigid"

    def __init__(self, wob_N, mass_kg=None, cutter_mass_kg=0.5):
        self._check_common(wob_N, cutter_mass_kg)
        self.mass_kg = (self.wob_N / G_M_S2 if mass_kg is None
                        else _pos("RigidTool.mass_kg", mass_kg))
        if self.mass_kg <= 0:
            raise DemError("RigidTool: mass_kg must be > 0 (give it when wob_N = 0)")
        self.y_c = self.v_c = self.time_s = 0.0

    def max_substep_s(self) -> float:
        return math.inf

    def _substep(self, f, h):
        self.v_c += h * (f - self.wob_N) / (self.mass_kg + self.cutter_mass_kg)
        self.y_c += h * self.v_c

    def state(self) -> dict:
        """Tool state, unit-suffixed keys."""
        return {"time_s": self.time_s, "cutter_y_m": self.y_c, "cutter_vy_m_s": self.v_c,
                "mass_y_m": self.y_c, "mass_vy_m_s": self.v_c, "deflection_m": 0.0,
                "spring_force_N": 0.0, "damper_force_N": 0.0,
                "momentum_N_s": self.momentum_N_s}

    @property
    def momentum_N_s(self) -> float:
        """Vertical momentum of the tool, ``(M + m) v`` (up positive). [N s]"""
        return (self.mass_kg + self.cutter_mass_kg) * self.v_c


class PvardTool(_Tool):
    """Drill-string mass M on a spring and damper above the cutter m.

    Parameters
    ----------
    wob_N : float
        Static load W on this cutter. [N]
    spring : LinearSpring or CurveSpring or float
        Spring law; a number is a linear stiffness K. [N/m]
    damping_N_s_m : float
        Damper coefficient C. [N s/m]
    mass_kg : float, optional
        Drill-string mass M; default ``W / g``. [kg]
    cutter_mass_kg : float
        Cutter mass m. [kg]
    initial_deflection_m : float, optional
        Spring compression at the start; default the static value in a cut,
        the ``delta`` with ``F_s(delta) = W`` (for a linear spring W / K). [m]
    """

    kind = "pvard"

    def __init__(self, wob_N, spring, damping_N_s_m, mass_kg=None, cutter_mass_kg=0.5,
                 initial_deflection_m=None):
        self._check_common(wob_N, cutter_mass_kg)
        if isinstance(spring, (int, float)):
            spring = LinearSpring(spring)
        if not callable(spring) or not hasattr(spring, "max_stiffness_N_m"):
            raise DemError("PvardTool: spring must be a LinearSpring, a CurveSpring or a "
                           f"stiffness in N/m, got {type(spring).__name__}")
        self.spring = spring
        self.damping_N_s_m = _pos("PvardTool.damping_N_s_m", damping_N_s_m, zero=True)
        self.mass_kg = (self.wob_N / G_M_S2 if mass_kg is None
                        else _pos("PvardTool.mass_kg", mass_kg))
        if self.mass_kg <= 0:
            raise DemError("PvardTool: mass_kg must be > 0 (give it when wob_N = 0)")
        if initial_deflection_m is None:
            initial_deflection_m = self._static_deflection(self.wob_N)
        self.delta0 = float(initial_deflection_m)
        self.y_c = self.v_c = self.time_s = 0.0
        self.y_M = -self.delta0
        self.v_M = 0.0

    def _static_deflection(self, force):
        lo, hi = 0.0, 1e-6
        while float(self.spring(hi)) < force:
            hi *= 2.0
            if hi > 1e3:
                raise DemError(f"PvardTool: the spring never carries W = {force} N")
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if float(self.spring(mid)) < force else (lo, mid)
        return 0.5 * (lo + hi)

    @property
    def reduced_mass_kg(self) -> float:
        """``mu = M m / (M + m)``. [kg]"""
        return self.mass_kg * self.cutter_mass_kg / (self.mass_kg + self.cutter_mass_kg)

    def natural_frequency_rad_s(self, stiffness_N_m=None) -> float:
        """Undamped natural frequency of the free tool, ``sqrt(K / mu)``. [rad/s]

        Parameters
        ----------
        stiffness_N_m : float, optional
            Tangent stiffness; default the spring's largest. [N/m]
        """
        k = self.spring.max_stiffness_N_m if stiffness_N_m is None else float(stiffness_N_m)
        return math.sqrt(k / self.reduced_mass_kg)

    def damping_ratio(self, stiffness_N_m=None) -> float:
        """Damping ratio of the free tool, ``C / (2 sqrt(K mu))``. [-]"""
        k = self.spring.max_stiffness_N_m if stiffness_N_m is None else float(stiffness_N_m)
        return self.damping_N_s_m / (2.0 * math.sqrt(k * self.reduced_mass_kg))

    def max_substep_s(self) -> float:
        mu = self.reduced_mass_kg
        w = math.sqrt(self.spring.max_stiffness_N_m / mu)
        lim = 0.01 / w
        if self.damping_N_s_m > 0:
            lim = min(lim, 0.1 * mu / self.damping_N_s_m)
        return lim

    @property
    def deflection_m(self) -> float:
        """Spring compression. [m]"""
        return self.y_c - self.y_M

    def _substep(self, f, h):
        d = self.y_c - self.y_M
        inner = float(self.spring(d)) + self.damping_N_s_m * (self.v_c - self.v_M)
        self.v_M += h * (inner - self.wob_N) / self.mass_kg
        self.v_c += h * (f - inner) / self.cutter_mass_kg
        self.y_M += h * self.v_M
        self.y_c += h * self.v_c

    def state(self) -> dict:
        """Tool state, unit-suffixed keys."""
        d = self.deflection_m
        return {"time_s": self.time_s, "cutter_y_m": self.y_c, "cutter_vy_m_s": self.v_c,
                "mass_y_m": self.y_M, "mass_vy_m_s": self.v_M, "deflection_m": d,
                "spring_force_N": float(self.spring(d)),
                "damper_force_N": self.damping_N_s_m * (self.v_c - self.v_M),
                "momentum_N_s": self.momentum_N_s}

    @property
    def momentum_N_s(self) -> float:
        """Vertical momentum of the tool, ``M v_M + m v_c`` (up positive). [N s]"""
        return self.mass_kg * self.v_M + self.cutter_mass_kg * self.v_c
