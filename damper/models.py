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
             ``z' = v - beta |v| |z|^(n-1) z - gamma v |z|^n`` (A = 1, n = 2 by default)

The laws are linear in ``F0, K, c`` and the hysteretic amplitude, so those are solved by
linear least squares inside the search over the few shape parameters (variable projection);
a final `least_squares` over all parameters gives the Jacobian for the intervals.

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
           "bouc_wen_state"]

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
def bouc_wen_state(v, dt, beta, gamma, n):
    """Bouc-Wen state ``z' = v - beta |v| |z|^(n-1) z - gamma v |z|^n`` (A = 1), RK4 with as
    many sub-steps as keep each one well inside the state's relaxation.

    Parameters
    ----------
    v : ndarray
        Velocity on a uniform grid (linear between samples). [mm/s]
    dt : float
        Sample interval. [s]
    beta, gamma : float
        Shape parameters. [1/mm^n]
    n : float
        Exponent. [-]

    Returns
    -------
    ndarray
        ``z`` starting at 0. [mm]
    """
    z = np.empty_like(v)
    s = 0.0
    zmax = 1.0
    if beta + gamma > 0:
        zmax = (1.0 / (beta + gamma)) ** (1.0 / n)
    rate = (abs(beta) + abs(gamma)) * zmax ** (n - 1.0)
    for i in range(len(v)):
        z[i] = s
        if i == len(v) - 1:
            break
        v0, v1 = v[i], v[i + 1]
        m = int(np.ceil(max(abs(v0), abs(v1)) * dt * rate / 0.25)) + 1
        if m > 200:
            m = 200
        h = dt / m
        for k in range(m):
            va = v0 + (v1 - v0) * (k / m)
            vm = v0 + (v1 - v0) * ((k + 0.5) / m)
            vb = v0 + (v1 - v0) * ((k + 1.0) / m)
            k1 = va - beta * abs(va) * abs(s) ** (n - 1.0) * s - gamma * va * abs(s) ** n
            s2 = s + 0.5 * h * k1
            k2 = vm - beta * abs(vm) * abs(s2) ** (n - 1.0) * s2 - gamma * vm * abs(s2) ** n
            s3 = s + 0.5 * h * k2
            k3 = vm - beta * abs(vm) * abs(s3) ** (n - 1.0) * s3 - gamma * vm * abs(s3) ** n
            s4 = s + h * k3
            k4 = vb - beta * abs(vb) * abs(s4) ** (n - 1.0) * s4 - gamma * vb * abs(s4) ** n
            s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            if not np.isfinite(s):
                s = 0.0
    return z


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


def _basis(d, extra):
    """Columns [1, x, v, extra] over the steady window."""
    cols = [np.ones(len(d.f_w)), d.window(d.x), d.window(d.v)]
    if extra is not None:
        cols.append(d.window(extra))
    return np.column_stack(cols)


def _inner(d, extra):
    a = _basis(d, extra)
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
        return bouc_wen_state(d.v, d.dt, beta, shape[1] * beta, 2.0)
    raise InputError(f"--model: unknown force law {model!r}; one of {', '.join(MODELS)}, auto")


# shape parameters in scaled, dimensionless form (log v0 / vmax, log rho xmax,
# log beta xmax^2 and gamma / beta): the same starting points suit any amplitude and velocity.
# The starts span sharp to smooth switching; each is scored and the best two are refined.
_SHAPE0 = {"linear": [], "bingham": [np.log(0.05)], "dahl": [np.log(5.0)],
           "boucwen": [np.log(30.0), 1.0]}
_SHAPE_BOUNDS = {"linear": ([], []), "bingham": ([np.log(1e-4)], [np.log(2.0)]),
                 "dahl": ([np.log(0.05)], [np.log(1e4)]),
                 "boucwen": ([np.log(0.01), -0.95], [np.log(1e6), 20.0])}
_STARTS = {"bingham": [[np.log(a)] for a in (0.003, 0.01, 0.03, 0.1, 0.3)],
           "dahl": [[np.log(a)] for a in (0.5, 2.0, 8.0, 30.0, 120.0)],
           "boucwen": [[np.log(a), b] for a in (1.0, 10.0, 100.0, 1000.0, 1e4)
                       for b in (0.0, 1.0)]}
_LINEAR_NAMES = ["F0_kN", "K_kN_mm", "c_Ns_mm"]
_EXTRA_NAME = {"bingham": "Fy_kN", "dahl": "Fd_kN", "boucwen": "alpha_kN_mm"}


def _shape_names(model, d):
    return {"linear": [], "bingham": ["v0_mm_s"], "dahl": ["rho_1_mm"],
            "boucwen": ["beta_1_mm2", "gamma_1_mm2"]}[model]


def _shape_physical(model, d, shape):
    if model == "bingham":
        return [float(np.exp(shape[0]) * d.vmax)]
    if model == "dahl":
        return [float(np.exp(shape[0]) / d.xmax)]
    if model == "boucwen":
        beta = float(np.exp(shape[0]) / d.xmax**2)
        return [beta, float(shape[1] * beta)]
    return []


def _model_force(model, d, lin, shape):
    extra = _extra(model, d, shape)
    f = lin[0] + lin[1] * d.x + lin[2] * d.v
    if extra is not None:
        f = f + lin[3] * extra
    return f


def _fit_one(model, d) -> ForceLawFit:
    # variable projection: the linear coefficients solved inside the shape search
    def resid(shape):
        _, r = _inner(d, _extra(model, d, shape))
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
    lin, _ = _inner(d, _extra(model, d, shape))
    full = np.concatenate([lin, shape])
    names = _LINEAR_NAMES + ([_EXTRA_NAME[model]] if model != "linear" else [])
    f_model = _model_force(model, d, lin, shape)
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
    jac[:, :n_lin] = -_basis(d, _extra(model, d, shape))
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
