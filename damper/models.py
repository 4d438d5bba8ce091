"""Force laws fitted to the measured force: linear, Bingham, Dahl, Bouc-Wen, or chosen by the data.

An MR damper, a friction damper or a yielding element is far from the ellipse of a linear
spring-dashpot; its first-harmonic K' and C_eq (`damper.estimators`) are equivalents at one
amplitude and frequency. These laws describe the loop itself. Each is identified with
`scipy.optimize.least_squares` on the measured force over the steady cycles (the force law's
state, where it has one, is integrated from the start of the record so that it is settled):

``linear``   ``F = F0 + K x + c v``
``bingham``  ``F = F0 + K x + c v + Fy tanh(v / v0)`` (Coulomb + viscous, smoothed sign)
``dahl``     ``F = F0 + K x + c v + Fd w``, ``w' = rho (v - |v| w)`` (Dahl friction; the form
             the UTFPR source uses, ``F = Kx v + Kw w``, with a spring and offset added)
``boucwen``  ``F = F0 + K x + c v + alpha z``,
             ``z' = v - beta |v| |z| z - gamma v z^2`` (A = 1, n = 2: with alpha free, A
             only rescales z; integrated exactly along the displacement path, `bouc_wen_state2`)

Measured records are often smoothed before they are stored (the UTFSM tests: x and F by the
same moving average of a tenth of the period), which rounds the force's switching at velocity
reversal into a corner no switching law has. Each nonlinear law is therefore compared with the
force through a centred moving average of fitted width (``smoothing_s``; 0: none, at most 0.3
of a period) applied to its regressors: the law is the physical element, the smoothing the
record's. On the UTFSM tests the fitted width is the source's window (``sincronize.m``) within
15 % (50 % on the 40-samples-a-cycle 5 Hz tests). For the linear law a moving average of the
sinusoidal regressors only rescales them (absorbed in K and c), so it has none.
Where a record is not known to be smoothed (the UTFPR tests fit 0.03-0.16 of a period), the
width stands for whatever else rounds the switching (rig compliance, elements the law lacks):
read it there as a fit parameter, not as a property of the data.

The laws are linear in ``F0, K, c`` and the hysteretic amplitude, so those are solved by
linear least squares inside the search over the few shape parameters (variable projection);
a final `least_squares` over all parameters gives the Jacobian for the intervals.

The UTFSM thesis's own current-dependent modified Bouc-Wen (Spencer) model is available for
re-simulation as `spencer_force` with `thesis_parameters` (its 12 numbers -> one current).

Fit quality: ``nrmse`` = RMS(F - F_model) / peak |F - mean F| over the steady cycles (the
"NRMSE of the peak force" of the UTFSM thesis) and the correlation of model and measured
force after the mean is removed (the UTFPR source's measure). Parameter intervals are
cluster-robust by cycle (the residuals of one cycle are strongly correlated) with
``cycles - 1`` degrees of freedom, like the estimators' intervals.

``auto`` fits all four and keeps the simplest law whose NRMSE is within 10 % (relative) plus
0.2 percentage points of the best: a more flexible law has to earn its parameters.

Units: x [mm], v [mm/s], F [kN]; parameters carry their unit in their name.

References
----------
Dahl, P. R. (1968). A solid friction model. Aerospace Corp. TOR-0158(3107-18)-1.
Wen, Y.-K. (1976). Method for random vibration of hysteretic systems. J. Eng. Mech. Div.
102(2), 249-263.
Spencer, B. F., Dyke, S. J., Sain, M. K. and Carlson, J. D. (1997). Phenomenological model for
magnetorheological dampers. J. Eng. Mech. 123(3), 230-238.
Maurel, D. (2022). vRTHS of an MR damper, UTFSM thesis; code and data in
DanielMaurelE/vRTHS_AMBC_MRdamper (``Cap7_ModeloMR``).
Golub, G. and Pereyra, V. (2003). Separable nonlinear least squares: the variable projection
method and its applications. Inverse Problems 19(2), R1-R26.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy import optimize, stats

from labdata.errors import InputError

__all__ = ["ForceLawFit", "ModelSelection", "fit_force_law", "MODELS", "dahl_state",
           "bouc_wen_state2", "moving_average", "spencer_force", "thesis_parameters"]

MODELS = ("linear", "bingham", "dahl", "boucwen")
_ORDER = {m: i for i, m in enumerate(MODELS)}
CONFIDENCE = 0.95
AUTO_REL, AUTO_ABS = 0.10, 0.002  # auto: within 10 % relative + 0.2 %-points of the best NRMSE


@njit(cache=True, nogil=True)
def dahl_state(v, dt, rho):
    """Dahl state ``w' = rho (v - |v| w)``, exact for v constant over each step.

    Parameters
    ----------
    v : ndarray
        Velocity on a uniform grid. [mm/s]
    dt : float
        Sample interval. [s]
    rho : float
        Dahl shape parameter. [1/mm]

    Returns
    -------
    ndarray
        ``w`` (between -1 and 1), starting at 0. [-]
    """
    w = np.empty_like(v)
    s = 0.0
    for i in range(len(v)):
        w[i] = s
        vi = v[i]
        if vi != 0.0:
            target = 1.0 if vi > 0 else -1.0
            s = target + (s - target) * np.exp(-rho * abs(vi) * dt)
    return w


@njit(cache=True, nogil=True)
def _riccati_up(z, dx, beta, gamma):
    """``dz/dx = 1 - c z^2`` over ``dx > 0``, ``c = beta + gamma`` for ``z >= 0`` and
    ``gamma - beta`` for ``z < 0`` (the n = 2 Bouc-Wen law on a rising path), exactly."""
    if z < 0.0:
        c = gamma - beta
        if c > 0.0:
            r = np.sqrt(c)
            to_zero = -np.arctanh(max(r * z, -1.0 + 1e-15)) / r
        elif c < 0.0:
            r = np.sqrt(-c)
            to_zero = -np.arctan(r * z) / r
        else:
            to_zero = -z
        if dx < to_zero:
            if c > 0.0:
                t = np.tanh(r * dx)
                return (z + t / r) / (1.0 + r * z * t)
            if c < 0.0:
                t = np.tan(r * dx)
                return (z + t / r) / (1.0 - r * z * t)
            return z + dx
        z, dx = 0.0, dx - to_zero
    c = beta + gamma
    if c > 0.0:
        r = np.sqrt(c)
        t = np.tanh(r * dx)
        return (z + t / r) / (1.0 + r * z * t)
    if c < 0.0:  # no saturation (excluded by the fit's bounds): grows without limit
        r = np.sqrt(-c)
        arg = r * dx + np.arctan(r * z)
        return np.tan(min(arg, 1.5707963)) / r
    return z + dx


@njit(cache=True, nogil=True)
def bouc_wen_state2(x, beta, gamma):
    """Bouc-Wen state for n = 2, A = 1 along the displacement path, exactly:
    ``dz/dx = 1 - (beta sgn(dx z) + gamma) z^2`` (the law is rate-independent), a
    closed-form (tanh / tan) step between samples with x linear between them, no sub-steps
    however sharp the switching.

    Parameters
    ----------
    x : ndarray
        Displacement. [mm]
    beta, gamma : float
        Shape parameters (``beta >= 0``). [1/mm^2]

    Returns
    -------
    ndarray
        ``z`` starting at 0. [mm]
    """
    z = np.empty_like(x)
    s = 0.0
    for i in range(len(x)):
        z[i] = s
        if i == len(x) - 1:
            break
        dx = x[i + 1] - x[i]
        if dx > 0.0:
            s = _riccati_up(s, dx, beta, gamma)
        elif dx < 0.0:
            s = -_riccati_up(-s, -dx, beta, gamma)
    return z


@njit(cache=True, nogil=True)
def moving_average(a, width):
    """Centred moving average of width ``width`` samples (any real width >= 0) of the linear
    interpolant of ``a``: the mean of ``a(s)`` over ``[k - width/2, k + width/2]``, the ends
    held at the first and last value. ``width`` 0 returns a copy; an even integer width gives
    the weights ``[1/2, 1, ..., 1, 1/2] / width``. Continuous in ``width`` (it is fitted).

    Parameters
    ----------
    a : ndarray
        Signal on a uniform grid. [any]
    width : float
        Window length. [samples]

    Returns
    -------
    ndarray
        The smoothed signal. [as ``a``]
    """
    n = len(a)
    out = a.copy()
    if width <= 1e-9 or n < 2:
        return out
    cum = np.empty(n)  # integral of the interpolant from sample 0 to sample j
    cum[0] = 0.0
    for j in range(1, n):
        cum[j] = cum[j - 1] + 0.5 * (a[j - 1] + a[j])
    h = 0.5 * width
    for k in range(n):
        acc = 0.0
        for sgn in (1.0, -1.0):
            s = k + sgn * h
            if s <= 0.0:
                val = a[0] * s
            elif s >= n - 1:
                val = cum[n - 1] + a[n - 1] * (s - (n - 1))
            else:
                j = int(s)
                f = s - j
                val = cum[j] + a[j] * f + 0.5 * (a[j + 1] - a[j]) * f * f
            acc += sgn * val
        out[k] = acc / width
    return out


@njit(cache=True, nogil=True)
def _spencer_rhs(x, v, y, z, k0, alpha, beta, gamma, c0, c1, a_bw):
    yd = (alpha * z + c0 * v + k0 * (x - y)) / (c0 + c1)
    u = v - yd
    zd = -gamma * abs(u) * z * abs(z) - beta * u * z * z + a_bw * u
    return yd, zd


@njit(cache=True, nogil=True)
def _spencer_force(x, v, dt, k0, k1, x0, alpha, beta, gamma, c0, c1, a_bw, sub):
    n = len(x)
    f = np.empty(n)
    y, z = x[0], 0.0
    h = dt / sub
    for i in range(n):
        yd, _ = _spencer_rhs(x[i], v[i], y, z, k0, alpha, beta, gamma, c0, c1, a_bw)
        f[i] = c1 * yd + k1 * (x[i] - x0)
        if i == n - 1:
            break
        dx, dv = x[i + 1] - x[i], v[i + 1] - v[i]
        for k in range(sub):
            fa, fm, fb = k / sub, (k + 0.5) / sub, (k + 1.0) / sub
            xa, va = x[i] + dx * fa, v[i] + dv * fa
            xm, vm = x[i] + dx * fm, v[i] + dv * fm
            xb, vb = x[i] + dx * fb, v[i] + dv * fb
            y1, z1 = _spencer_rhs(xa, va, y, z, k0, alpha, beta, gamma, c0, c1, a_bw)
            y2, z2 = _spencer_rhs(xm, vm, y + 0.5 * h * y1, z + 0.5 * h * z1, k0, alpha, beta,
                                  gamma, c0, c1, a_bw)
            y3, z3 = _spencer_rhs(xm, vm, y + 0.5 * h * y2, z + 0.5 * h * z2, k0, alpha, beta,
                                  gamma, c0, c1, a_bw)
            y4, z4 = _spencer_rhs(xb, vb, y + h * y3, z + h * z3, k0, alpha, beta, gamma, c0,
                                  c1, a_bw)
            y += h / 6.0 * (y1 + 2 * y2 + 2 * y3 + y4)
            z += h / 6.0 * (z1 + 2 * z2 + 2 * z3 + z4)
    return f


def thesis_parameters(parametros, current_a):
    """The UTFSM thesis's current-dependent parameters of the modified Bouc-Wen (Spencer) model
    (``Cap7_ModeloMR/BoucWen Ajuste 2/MR_BoucWen.m`` of DanielMaurelE/vRTHS_AMBC_MRdamper):
    ``k0 = p1, k1 = p2, x0 = p3, alpha = p4 i^2 + p5 i + p6, gamma = p7 exp(p8 i),
    c0 = p9 i + p10, c1 = p11 i + p12``.

    Parameters
    ----------
    parametros : array of 12 floats
        The thesis's ``parametros`` (``boucwen_parameters.mat``; units N, mm, s).
    current_a : float
        Coil current. [A]

    Returns
    -------
    dict
        ``k0_N_mm, k1_N_mm, x0_mm, alpha_N_mm, gamma_1_mm2, c0_Ns_mm, c1_Ns_mm``.
    """
    p = np.asarray(parametros, float).ravel()
    if p.size != 12:
        raise InputError(f"thesis parameters: 12 numbers expected, got {p.size}")
    i = float(current_a)
    return {"k0_N_mm": p[0], "k1_N_mm": p[1], "x0_mm": p[2],
            "alpha_N_mm": p[3] * i * i + p[4] * i + p[5], "gamma_1_mm2": p[6] * np.exp(p[7] * i),
            "c0_Ns_mm": p[8] * i + p[9], "c1_Ns_mm": p[10] * i + p[11]}


def spencer_force(displacement_mm, velocity_mm_s, dt_s, k0_N_mm, k1_N_mm, x0_mm, alpha_N_mm,
                  gamma_1_mm2, c0_Ns_mm, c1_Ns_mm, beta_1_mm2=None, a_bw=300.0, n=2,
                  substep_s=5e-5):
    """Force of the modified Bouc-Wen model of Spencer et al. (1997), n = 2:
    ``F = c1 y' + k1 (x - x0)``, ``y' = (alpha z + c0 x' + k0 (x - y)) / (c0 + c1)``,
    ``z' = -gamma |x' - y'| z |z| - beta (x' - y') z^2 + A (x' - y')`` (``beta = gamma`` unless
    given, ``A = 300``: the UTFSM thesis's form), integrated by RK4 with x and x' linear
    between samples, from ``y = x(0)``, ``z = 0``.

    Parameters
    ----------
    displacement_mm, velocity_mm_s : ndarray
        Drive on a uniform grid. [mm], [mm/s]
    dt_s : float
        Sample interval. [s]
    k0_N_mm, k1_N_mm : float
        Stiffnesses. [N/mm]
    x0_mm : float
        Accumulator offset. [mm]
    alpha_N_mm : float
        Hysteretic gain. [N/mm]
    gamma_1_mm2, beta_1_mm2 : float
        Shape parameters. [1/mm^2]
    c0_Ns_mm, c1_Ns_mm : float
        Dashpots. [N s/mm]
    a_bw : float
        Bouc-Wen ``A``. [-]
    n : int
        Exponent; only 2 is implemented.
    substep_s : float
        Longest RK4 step. [s]

    Returns
    -------
    ndarray
        Force. [N]
    """
    if n != 2:
        raise InputError(f"spencer_force: only n = 2 is implemented (got {n})")
    x = np.ascontiguousarray(displacement_mm, float)
    v = np.ascontiguousarray(velocity_mm_s, float)
    if x.shape != v.shape or x.ndim != 1:
        raise InputError("spencer_force: displacement and velocity must be 1-D arrays of one "
                         f"length (got {x.shape} and {v.shape})")
    beta = gamma_1_mm2 if beta_1_mm2 is None else beta_1_mm2
    sub = max(1, int(np.ceil(dt_s / substep_s)))
    return _spencer_force(x, v, float(dt_s), k0_N_mm, k1_N_mm, x0_mm, alpha_N_mm, beta,
                          gamma_1_mm2, c0_Ns_mm, c1_Ns_mm, float(a_bw), sub)


@dataclass
class ForceLawFit:
    """One force law fitted to one record.

    Attributes
    ----------
    model : str
        ``linear``, ``bingham``, ``dahl`` or ``boucwen``.
    params : dict of str to float
        Parameter values (unit in each name).
    ci : dict of str to tuple
        95 % cluster-robust (by cycle) intervals, ``cycles - 1`` degrees of freedom.
    nrmse : float
        RMS residual over the peak dynamic force, steady cycles. [-]
    correlation : float
        Pearson correlation of model and measured force (means removed). [-]
    cycles : int
        Steady cycles the residual was taken over. [-]
    success : bool
        Whether the optimiser reported convergence.
    message : str
        Optimiser message.
    """

    model: str
    params: dict
    ci: dict
    nrmse: float
    correlation: float
    cycles: int
    success: bool = True
    message: str = ""
    model_force_kN: np.ndarray = field(default=None, repr=False)

    @property
    def n_params(self) -> int:
        return len(self.params)

    def to_dict(self) -> dict:
        out = {"model": self.model, "nrmse": self.nrmse, "correlation": self.correlation,
               "cycles": self.cycles, "success": self.success, "message": self.message}
        for k, v in self.params.items():
            out[k] = v
            out[f"{k}_ci_low"], out[f"{k}_ci_high"] = self.ci[k]
        return out

    def summary(self) -> str:
        parts = [f"{k} = {v:.5g} [{self.ci[k][0]:.4g}, {self.ci[k][1]:.4g}]"
                 for k, v in self.params.items()]
        return (f"{self.model}: NRMSE {100 * self.nrmse:.2f} % of the peak force, correlation "
                f"{self.correlation:.4f}; " + ", ".join(parts))


@dataclass
class ModelSelection:
    """The force laws fitted to one record and the one chosen.

    Attributes
    ----------
    fits : dict of str to ForceLawFit
    chosen : str
        The requested law, or under ``auto`` the simplest one within the margin of the best.
    reason : str
        Why it was chosen.
    """

    fits: dict
    chosen: str
    reason: str

    @property
    def best(self) -> ForceLawFit:
        return self.fits[self.chosen]

    def to_dict(self) -> dict:
        return {"chosen": self.chosen, "reason": self.reason,
                "fits": {m: f.to_dict() for m, f in self.fits.items()}}


# ----------------------------------------------------------------------------- data
class _Data:
    """Uniform-grid x, v, F of one record and the steady window of the residual."""

    def __init__(self, time_s, displacement_mm, force_kN, cond):
        t = np.asarray(time_s, float)
        f = np.asarray(force_kN, float)
        ok = np.isfinite(t) & np.isfinite(np.asarray(displacement_mm, float)) & np.isfinite(f)
        t, f = t[ok], f[ok]
        if cond.full_rate is not None and len(cond.full_rate[0]) == len(t):
            # the conditioning's filtered, drift-free displacement and velocity at the input
            # rate, on its uniform grid of these very samples, with the measured force
            self.dt = 1.0 / (cond.sample_rate_hz * cond.decimation)
            grid = t[0] + self.dt * np.arange(len(t))
            self.x, self.v = cond.full_rate
            self.f = f
        else:
            # resampled or gap-bridged records: the conditioned signals themselves (force
            # low-passed at 5 f0 like the others)
            grid = cond.time_s
            self.dt = 1.0 / cond.sample_rate_hz
            self.x, self.v = cond.displacement_mm, cond.velocity_mm_s
            self.f = cond.force_kN + cond.mean_force_kN
        self.t = grid
        # steady window on this grid, cycle by cycle
        tc = cond.time_s
        dt = self.dt
        starts = np.searchsorted(grid, tc[cond.cycles[:, 0]] - 0.5 * dt)
        stops = np.searchsorted(grid, tc[np.minimum(cond.cycles[:, 1], len(tc) - 1)] - 0.5 * dt)
        self.stop = int(stops[-1])
        labels = np.full(len(grid), -1)
        for i, (a, b) in enumerate(zip(starts, stops)):
            labels[a:b] = i
        self.sel = labels[:self.stop] >= 0
        self.labels = labels[:self.stop][self.sel]
        self.n_cycles = int(cond.n_cycles)
        self.f0 = float(cond.frequency_hz)
        self.spc = 1.0 / (self.dt * self.f0)  # samples per drive cycle on this grid
        fw = self.f[:self.stop][self.sel]
        self.f_w = fw
        self.peak = float(np.max(np.abs(fw - fw.mean())))
        self.vmax = float(np.max(np.abs(self.v[:self.stop][self.sel])))
        self.xmax = float(np.max(np.abs(self.x[:self.stop][self.sel])))
        if self.peak <= 0 or self.vmax <= 0:
            raise InputError(f"{cond.name}: no dynamic force or velocity in the steady cycles; "
                             "no force law can be fitted")

    def window(self, a):
        return a[:self.stop][self.sel]


def _columns(model, d, shape):
    """Full-length regressors ``[1, x, v, state]`` of a law at these shape parameters. For a
    nonlinear law each is passed through the record's smoothing, the law's last shape
    parameter: a centred moving average over that fraction of the drive period (0: none)."""
    cols = [np.ones(len(d.x)), d.x, d.v]
    extra = _extra(model, d, shape)
    if extra is None:
        return np.column_stack(cols)
    width = max(float(shape[-1]), 0.0) * d.spc
    cols = cols[:1] + [moving_average(c, width) for c in cols[1:] + [extra]]
    return np.column_stack(cols)


def _basis(d, cols):
    """The regressors over the steady window."""
    return cols[:d.stop][d.sel]


def _inner(d, cols):
    a = _basis(d, cols)
    coef, *_ = np.linalg.lstsq(a, d.f_w, rcond=None)
    return coef, d.f_w - a @ coef


# --------------------------------------------------------------------- the four laws
# Each law: names, a state function of the shape parameters (None: none), the shape
# parameters' initial values and bounds (in a log or plain scale), and how the final
# parameter vector maps to the model force.
def _extra(model, d, shape):
    if model == "linear":
        return None
    if model == "bingham":
        return np.tanh(d.v / (np.exp(shape[0]) * d.vmax))
    if model == "dahl":
        return dahl_state(d.v, d.dt, np.exp(shape[0]) / d.xmax)
    if model == "boucwen":
        beta = np.exp(shape[0]) / d.xmax**2
        return bouc_wen_state2(d.x, beta, shape[1] * beta)
    raise InputError(f"--model: unknown force law {model!r}; one of {', '.join(MODELS)}, auto")


# shape parameters in scaled, dimensionless form (log v0 / vmax, log rho xmax,
# log beta xmax^2 and gamma / beta, and the smoothing as a fraction of the drive period):
# the same starting points suit any amplitude and velocity. The starts span sharp to smooth
# switching, with and without smoothing; each is scored and the best two are refined.
_SMOOTH0, _SMOOTH_MAX = (0.0, 0.1), 0.3
_SHAPE0 = {"linear": [], "bingham": [np.log(0.05), 0.0], "dahl": [np.log(5.0), 0.0],
           "boucwen": [np.log(30.0), 1.0, 0.0]}
_SHAPE_BOUNDS = {"linear": ([], []),
                 "bingham": ([np.log(1e-4), 0.0], [np.log(2.0), _SMOOTH_MAX]),
                 "dahl": ([np.log(0.05), 0.0], [np.log(1e4), _SMOOTH_MAX]),
                 "boucwen": ([np.log(0.01), -0.99, 0.0], [np.log(1e8), 20.0, _SMOOTH_MAX])}
_STARTS = {"bingham": [[np.log(a), w] for a in (0.003, 0.01, 0.03, 0.1, 0.3) for w in _SMOOTH0],
           "dahl": [[np.log(a), w] for a in (0.5, 2.0, 8.0, 30.0, 120.0) for w in _SMOOTH0],
           "boucwen": [[np.log(a), b, w] for a in (1.0, 10.0, 100.0, 1000.0, 1e4, 1e6)
                       for b in (0.0, 1.0) for w in _SMOOTH0]}
_LINEAR_NAMES = ["F0_kN", "K_kN_mm", "c_Ns_mm"]
_EXTRA_NAME = {"bingham": "Fy_kN", "dahl": "Fd_kN", "boucwen": "alpha_kN_mm"}


def _shape_names(model, d):
    return {"linear": [], "bingham": ["v0_mm_s", "smoothing_s"],
            "dahl": ["rho_1_mm", "smoothing_s"],
            "boucwen": ["beta_1_mm2", "gamma_1_mm2", "smoothing_s"]}[model]


def _shape_physical(model, d, shape):
    if model == "linear":
        return []
    smooth = [float(shape[-1] / d.f0)]
    if model == "bingham":
        return [float(np.exp(shape[0]) * d.vmax)] + smooth
    if model == "dahl":
        return [float(np.exp(shape[0]) / d.xmax)] + smooth
    beta = float(np.exp(shape[0]) / d.xmax**2)
    return [beta, float(shape[1] * beta)] + smooth


def _model_force(model, d, lin, shape):
    return _columns(model, d, shape) @ lin


def _fit_one(model, d) -> ForceLawFit:
    # variable projection: the linear coefficients solved inside the shape search
    def resid(shape):
        _, r = _inner(d, _columns(model, d, shape))
        return r / d.peak

    message, success = "linear least squares", True
    shape = np.asarray(_SHAPE0[model], float)
    if len(shape):
        lo, hi = _SHAPE_BOUNDS[model]
        best = None
        scored = sorted(_STARTS[model], key=lambda s0: float(np.sum(resid(np.asarray(s0))**2)))
        for s0 in scored[:2]:
            try:
                sol = optimize.least_squares(resid, s0, bounds=(lo, hi), method="trf",
                                             x_scale=1.0, diff_step=1e-4, max_nfev=200)
            except (ValueError, FloatingPointError) as exc:  # pragma: no cover - guarded
                message = str(exc)
                continue
            if best is None or sol.cost < best.cost:
                best = sol
        shape = best.x
        success, message = bool(best.success), str(best.message)
    cols = _columns(model, d, shape)
    lin, _ = _inner(d, cols)
    full = np.concatenate([lin, shape])
    names = _LINEAR_NAMES + ([_EXTRA_NAME[model]] if model != "linear" else [])
    f_model = cols @ lin
    r = d.f_w - d.window(f_model)
    nrmse = float(np.sqrt(np.mean(r * r)) / d.peak)
    fm = d.window(f_model)
    corr = float(np.corrcoef(fm - fm.mean(), d.f_w - d.f_w.mean())[0, 1])
    # cluster-robust (by cycle) covariance of all parameters from the Jacobian of the
    # residual in the fitted parametrisation (numerical for the shape parameters)
    n_lin = len(lin)

    def full_resid(p):
        return d.f_w - d.window(_model_force(model, d, p[:n_lin], p[n_lin:]))

    jac = np.empty((len(r), len(full)))
    jac[:, :n_lin] = -_basis(d, cols)
    for j in range(n_lin, len(full)):
        h = 1e-5 * max(1.0, abs(full[j]))
        p1, p2 = full.copy(), full.copy()
        p1[j] += h
        p2[j] -= h
        jac[:, j] = (full_resid(p1) - full_resid(p2)) / (2 * h)
    cov = _cluster_cov(jac, r, d.labels, d.n_cycles)
    g = d.n_cycles
    tq = float(stats.t.ppf(0.5 + CONFIDENCE / 2, max(g - 1, 1)))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    params, ci = {}, {}
    scale = {"c_Ns_mm": 1e3}  # kN s/mm -> N s/mm
    for j, nm in enumerate(names):
        k = scale.get(nm, 1.0)
        params[nm] = float(full[j] * k)
        ci[nm] = (float((full[j] - tq * se[j]) * k), float((full[j] + tq * se[j]) * k))
    # shape parameters in physical units; intervals mapped through the monotone transform
    phys = _shape_physical(model, d, shape)
    for j, nm in enumerate(_shape_names(model, d)):
        q = n_lin + j
        lo_s, hi_s = shape.copy(), shape.copy()
        lo_s[j] -= tq * se[q]
        hi_s[j] += tq * se[q]
        a, b = _shape_physical(model, d, lo_s)[j], _shape_physical(model, d, hi_s)[j]
        params[nm] = phys[j]
        ci[nm] = (float(min(a, b)), float(max(a, b)))
    return ForceLawFit(model, params, ci, nrmse, corr, g, success, message, f_model)


def _cluster_cov(jac, resid, labels, n_groups):
    """Sandwich ``(J'J)^-1 (sum_g s_g s_g') (J'J)^-1 G/(G-1)``, ``s_g = J_g' r_g``."""
    bread = np.linalg.pinv(jac.T @ jac)
    scores = np.zeros((n_groups, jac.shape[1]))
    np.add.at(scores, labels, jac * resid[:, None])
    meat = scores.T @ scores
    g = max(n_groups, 2)
    return bread @ meat @ bread * g / (g - 1)


def fit_force_law(time_s, displacement_mm, force_kN, cond, model="auto") -> ModelSelection:
    """Fit one force law (or all four under ``auto``) to a conditioned record's measured force.

    Parameters
    ----------
    time_s, displacement_mm, force_kN : array
        The record's raw channels (as given to `damper.conditioning.condition`). [s], [mm], [kN]
    cond : damper.conditioning.Conditioned
        Its conditioning (steady cycles, filtered drift-free displacement and velocity).
    model : str
        ``linear``, ``bingham``, ``dahl``, ``boucwen`` or ``auto``.

    Returns
    -------
    ModelSelection

    Raises
    ------
    InputError
        Unknown model; no dynamic force in the steady cycles.
    """
    if model not in MODELS and model != "auto":
        raise InputError(f"--model: unknown force law {model!r}; one of "
                         f"{', '.join(MODELS)}, auto")
    d = _Data(time_s, displacement_mm, force_kN, cond)
    wanted = MODELS if model == "auto" else (model,)
    fits = {m: _fit_one(m, d) for m in wanted}
    if model != "auto":
        return ModelSelection(fits, model, "requested")
    best = min(fits.values(), key=lambda f: f.nrmse)
    limit = best.nrmse * (1 + AUTO_REL) + AUTO_ABS
    chosen = min((f for f in fits.values() if f.nrmse <= limit), key=lambda f: _ORDER[f.model])
    reason = (f"simplest law within {100 * AUTO_REL:g} % + {100 * AUTO_ABS:g} points of the best "
              f"NRMSE ({best.model}, {100 * best.nrmse:.2f} %): {chosen.model} "
              f"{100 * chosen.nrmse:.2f} %; others: "
              + ", ".join(f"{m} {100 * f.nrmse:.2f} %" for m, f in fits.items()
                          if m != chosen.model))
    return ModelSelection(fits, chosen.model, reason)
