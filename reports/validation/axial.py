"""Time-domain axial bit-rock model: a Detournay cutting/friction law driving the tool.

The reduced-order model of `reports.validation.rom` is static (a founder law
and a frequency-response tool factor). This module simulates what it only
summarises: the bit's axial motion under a constant weight on bit, with the
regenerative depth of cut of a drag bit, on a rigid tool or on the pVARD tool
(the same mechanical definitions as `dem.cutting.tool`). Bit bounce, the mean
depth of cut and the mean ROP are then results of the dynamics, not inputs.

Cutting and friction law (Detournay & Defourny 1992), per cutter of width w
at depth of cut d:

    F_s^c = eps w d,   F_n^c = zeta eps w d                     (cutting)
    F_n^f = sigma w l, F_s^f = mu F_n^f                         (wear-flat contact)

(eps intrinsic specific energy [Pa], zeta ratio of normal to tangential
cutting force [-], l wear-flat length [m], sigma contact stress [Pa], mu
friction coefficient [-]).

Axial dynamics (Richard, Germay & Detournay 2007, axial part, constant rotary
speed Omega; u the bit's depth, down positive)
----------------------------------------------------------------------------
n_c cutters share the load; n_t of them pass every radius per revolution
(cutters per track), so the cutter now at an angle follows the one that
passed ``t_n = 2 pi / (n_t Omega)`` earlier. The rock surface left there is
the deepest any cutter reached: ``S(t) = max(u(t), S(t - t_n))``, and the
depth of cut is the regenerative

    d(t) = u(t) - S(t - t_n)       (= u(t) - u(t - t_n) while the bit stays on bottom)

With d <= 0 the bit is off bottom and the rock force is zero. The rock force
on the bit is

    F(t) = n_c zeta eps w <d> + n_c sigma w l g(u'),

g the contact switch of Richard et al.: 1 when the bit moves down, 0 when it
moves up, set-valued in [0, 1] at rest (the wear flats hold the bit still
while the remaining load is below their bearing capacity). Tools:

    rigid:  (M + m) u'' = W - F
    pVARD:  M u_M'' = W - K (u_M - u) - C (u_M' - u'),
            m u''   = K (u_M - u) + C (u_M' - u') - F

(M drill-string mass, default W/g as in `dem.cutting.tool`; m the bit's mass
below the spring, default ``n_c x 0.5 kg``); optionally a drill-string damper
``-c_s (u_M' - V_0)`` on M (`AxialTool.string_damping_N_s_m`, default 0). The steady state of a sharp bit
is ``d = W / (n_c zeta eps w)`` and with wear flats
``d = (W - n_c sigma w l) / (n_c zeta eps w)``; ROP = n_t d N (N in rpm,
`dem.cutting.outputs.rop_m_per_h`: ``d n_t N 60`` m/h).

Linear stability (rigid tool, sharp bit)
----------------------------------------
About the steady drift a perturbation v obeys ``M_t v'' = -k (v(t) - v(t - tau))``
with ``k = n_c zeta eps w`` and ``tau = t_n``; with ``s = lambda tau`` and the
dimensionless ``psi = k tau^2 / M_t`` the characteristic equation is

    s^2 + psi (1 - exp(-s)) = 0.

s = 0 is the drift itself (d depends on differences of u only). No root is real
and positive (both terms are positive there). A root crosses the imaginary axis,
``s = i w``, only where ``sin w = 0`` and ``w^2 = psi (1 - cos w)``: with
``cos w = 1`` only w = 0, so ``cos w = -1`` and ``w = (2j+1) pi``, i.e.

    psi_j = (2j + 1)^2 pi^2 / 2.

For small psi the non-zero roots lie near s = -psi and
``s = 2 pi i j - ln(4 pi^2 j^2 / psi)`` (left half-plane), so the steady cut is
stable for ``psi < pi^2 / 2`` and the regenerative loop self-excites above it:
``k t_n^2 / (M + m) = pi^2 / 2`` is the threshold. At the lab's numbers
(k ~ 3e6 N/m, M ~ 220 kg, t_n = 0.1 s) psi ~ 1e2: the model bounces, as drag
bits in the lab do; the wear-flat contact (set-valued, not a stiffness) and
the pVARD spring then shape the limit cycle.

Above the threshold the amplitude grows until the bit leaves the rock; the
wear-flat contact is then the only dissipation in the model (the cutting
force is rate-independent and, fed by the rotation, can do net positive
work on the axial motion). With a sharp or slightly worn bit no bounded
drilling state may exist: the bit climbs away in ever larger bounces. The
summary flags that as ``runaway`` rather than report its (meaningless, even
negative) mean ROP as a prediction.

When the bit bounces the motion is chaotic and its mean ROP converges slowly
with the window: at the lab's numbers (sharp bit fitted on the DEM's rigid
cuts, 2.16 kN, 300 rpm, 20 % string damping) the pVARD/rigid ROP ratio from
three starts was 0.62-1.05 over 40 revolutions, 0.98-1.02 over 160 and
0.977-0.986 over 640; hence the default of 160.

The rotary speed is held constant (no torsional degree of freedom), so the
delay t_n is constant here; it becomes state-dependent only when the
angular velocity varies (Richard et al. 2007), which this axial model leaves out.

Numerics: semi-implicit (symplectic) Euler with a fixed step that divides
t_n (a history buffer of S, linearly interpolated where the lag is
fractional), the contact switch solved exactly per step (Moreau's time
stepping), compiled with numba. The impulse balance is exact in the scheme:
over any window the mean rock force is ``W - Delta p / T``.

Rock heterogeneity: eps at the depth u is ``eps (1 + a xi(u))`` (clipped at 0),
xi a seeded standard-normal field, piecewise linear in depth on a grid of
`heterogeneity_length_m` (layering).

References
----------
Detournay, E., Defourny, P. (1992). A phenomenological model for the drilling
action of drag bits. Int. J. Rock Mech. Min. Sci. 29(1), 13-23.
https://doi.org/10.1016/0148-9062(92)91041-3

Richard, T., Germay, C., Detournay, E. (2007). A simplified model to explore
the root cause of stick-slip vibrations in drilling systems with drag bits.
J. Sound Vib. 305(3), 432-456. https://doi.org/10.1016/j.jsv.2007.04.015

Nandakumar, K., Wiercigroch, M. (2013). Stability analysis of a state dependent
delayed, coupled two DOF model of drill-string vibration. J. Sound Vib. 332(10),
2575-2592. https://doi.org/10.1016/j.jsv.2012.12.020

Moreau, J.J. (1988). Unilateral contact and dry friction in finite freedom
dynamics. In Nonsmooth Mechanics and Applications, CISM 302, 1-82.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
import pandas as pd
import statsmodels.api as sm

from labdata.errors import InputError
from labdata.units import G0 as G_M_S2   # default drill-string mass W / g, as dem.cutting.tool

from .rom import _col as _num   # one numeric-column reader with the ROM's messages

__all__ = ["DetournayLaw", "DetournayFit", "AxialTool", "AxialRun", "fit_from_dem_cuts",
           "simulate_axial", "stability_number", "PSI_CRITICAL", "R2_WARN", "G_M_S2"]

PSI_CRITICAL = math.pi ** 2 / 2  # first crossing of s^2 + psi (1 - e^-s) = 0 (module Notes)
R2_WARN = 0.95                   # below: the proportional law does not explain the cuts


def _finite(name, v, lo=0.0, strict=False):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name}={v!r}: must be a number") from None
    if not math.isfinite(v) or v < lo or (strict and v == lo):
        raise InputError(f"{name}={v!r}: must be a finite number {'>' if strict else '>='} {lo}")
    return v


@dataclass(frozen=True)
class DetournayLaw:
    """Per-cutter cutting and wear-flat friction forces (Detournay & Defourny 1992).

    Parameters
    ----------
    eps_Pa : float
        Intrinsic specific energy eps. [Pa]
    zeta : float
        Ratio of normal to tangential cutting force. [-]
    width_m : float
        Cutter width w (the DEM's out-of-plane thickness). [m]
    wear_length_m : float
        Wear-flat length l; 0 for a sharp cutter. [m]
    contact_stress_Pa : float
        Contact stress sigma under the wear flat. [Pa]
    mu : float
        Friction coefficient on the wear flat. [-]

    Notes
    -----
    F_s^c = eps w d, F_n^c = zeta eps w d; F_n^f = sigma w l, F_s^f = mu F_n^f.
    """

    eps_Pa: float
    zeta: float
    width_m: float
    wear_length_m: float = 0.0
    contact_stress_Pa: float = 0.0
    mu: float = 0.0

    def __post_init__(self):
        _finite("DetournayLaw.eps_Pa", self.eps_Pa, strict=True)
        _finite("DetournayLaw.zeta", self.zeta, strict=True)
        _finite("DetournayLaw.width_m", self.width_m, strict=True)
        _finite("DetournayLaw.wear_length_m", self.wear_length_m)
        _finite("DetournayLaw.contact_stress_Pa", self.contact_stress_Pa)
        _finite("DetournayLaw.mu", self.mu)

    @property
    def cutting_stiffness_N_m(self) -> float:
        """Normal cutting force per unit depth of one cutter, zeta eps w. [N/m]"""
        return self.zeta * self.eps_Pa * self.width_m

    @property
    def flat_normal_N(self) -> float:
        """Wear-flat normal force of one cutter in contact, sigma w l. [N]"""
        return self.contact_stress_Pa * self.width_m * self.wear_length_m

    def cutting_forces_N(self, depth_m):
        """(F_s^c, F_n^c) of one cutter; zero where the depth is <= 0. [N]

        Parameters
        ----------
        depth_m : array_like
            Depth of cut. [m]
        """
        d = np.maximum(np.asarray(depth_m, dtype=float), 0.0)
        fs = self.eps_Pa * self.width_m * d
        return fs, self.zeta * fs

    def friction_forces_N(self):
        """(F_s^f, F_n^f) of one cutter's wear flat in contact. [N]"""
        fn = self.flat_normal_N
        return self.mu * fn, fn

    def steady_depth_m(self, wob_N, cutters):
        """Steady depth of cut per cutter, ``<W - n_c sigma w l> / (n_c zeta eps w)``. [m]

        Parameters
        ----------
        wob_N : float
            Weight on bit. [N]
        cutters : int
            Cutters sharing the WOB. [-]
        """
        return max(wob_N - cutters * self.flat_normal_N, 0.0) / (
            cutters * self.cutting_stiffness_N_m)


@dataclass(frozen=True)
class DetournayFit:
    """Least-squares fit of eps and zeta on fixed-depth DEM cuts (`fit_from_dem_cuts`)."""

    eps_Pa: float
    zeta: float
    eps_se_Pa: float
    zeta_se: float
    r2_fs: float
    r2_fn: float
    r2_uncentered_fs: float
    intercept_fs_N_per_m: float
    intercept_p: float
    n: int
    width_m: float
    depth_column: str
    warnings: tuple = ()

    def law(self, width_m=None, **kw) -> DetournayLaw:
        """The fitted law for a cutter of `width_m` (default the cuts' width). [m]"""
        w = self.width_m if width_m is None else width_m
        if not (isinstance(w, (int, float)) and math.isfinite(w)):
            raise InputError("DetournayFit.law: the cuts have several widths; give width_m")
        return DetournayLaw(self.eps_Pa, self.zeta, w, **kw)

    def summary(self) -> dict:
        """Unit-suffixed dict for JSON reports."""
        return {"eps_Pa": self.eps_Pa, "eps_se_Pa": self.eps_se_Pa, "zeta": self.zeta,
                "zeta_se": self.zeta_se, "r2_fs": self.r2_fs, "r2_fn": self.r2_fn,
                "r2_uncentered_fs": self.r2_uncentered_fs,
                "intercept_fs_N_per_m": self.intercept_fs_N_per_m,
                "intercept_p": self.intercept_p, "n": self.n, "width_m": self.width_m,
                "depth_column": self.depth_column, "warnings": list(self.warnings)}


def fit_from_dem_cuts(table, depth_col=None):
    """Fit eps and zeta of the cutting law on DEM cuts by OLS through the origin.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per cut. Depth: ``depth_m`` (a fixed-depth cut's imposed
        depth), else ``doc_mean_m`` (a `dem.cutting.outputs.summarize` row). [m]
        Forces per unit width ``fs_N_per_m, fn_N_per_m`` [N/m], or the
        summary's ``fs_mean_N, fn_mean_N`` [N] with ``width_m`` [m].
    depth_col : str, optional
        Depth column to use instead. [m]

    Returns
    -------
    DetournayFit
        eps = slope of F_s/w on d, zeta = (slope of F_n/w on d) / eps, their
        standard errors (delta method with the residuals' cross-covariance),
        centred R^2 of each regression, and `warnings` (lack of fit).

    Raises
    ------
    InputError
        A missing or non-numeric column, a non-positive depth or width, fewer
        than 3 rows, or no positive tangential force.

    Notes
    -----
    The law has no intercept (F = 0 at d = 0), so the fit is through the origin;
    statsmodels then reports an uncentred R^2, which is near 1 for any positive
    forces over a narrow depth range. The lack-of-fit measure used is the
    centred R^2 = 1 - RSS / sum (y - mean y)^2 of the through-origin fit (the
    share of the force's variation with depth the law explains; it can be
    negative), with a warning when it is below `R2_WARN`, and the p-value of an
    intercept in F_s/w = a + eps d (a brittle material whose force does not grow
    with d shows a large, significant a).
    """
    where = "fit_from_dem_cuts"
    if not isinstance(table, pd.DataFrame):
        raise InputError(f"{where}: expected a pandas DataFrame, got {type(table).__name__}")
    if depth_col is None:
        depth_col = next((c for c in ("depth_m", "doc_mean_m") if c in table.columns),
                         "depth_m")
    d = _num(table, depth_col, where)
    if "fs_N_per_m" in table.columns or "fn_N_per_m" in table.columns:
        fs, fn = _num(table, "fs_N_per_m", where), _num(table, "fn_N_per_m", where)
        widths = _num(table, "width_m", where) if "width_m" in table.columns else None
    else:
        widths = _num(table, "width_m", where)
        if np.any(widths <= 0):
            raise InputError(f"{where}: column 'width_m' must be > 0; row "
                             f"{int(np.flatnonzero(widths <= 0)[0])} is "
                             f"{widths[widths <= 0][0]!r}")
        fs = _num(table, "fs_mean_N", where) / widths
        fn = _num(table, "fn_mean_N", where) / widths
    if len(d) < 3:
        raise InputError(f"{where}: {len(d)} rows; need at least 3 cuts")
    if np.any(d <= 0):
        raise InputError(f"{where}: column {depth_col!r} must be > 0 (a cut); row "
                         f"{int(np.flatnonzero(d <= 0)[0])} is {d[d <= 0][0]!r}")
    if not np.any(fs > 0):
        raise InputError(f"{where}: no positive tangential force in the table")
    X = d[:, None]
    rs = sm.OLS(fs, X).fit()
    rn = sm.OLS(fn, X).fit()
    eps, bn = float(rs.params[0]), float(rn.params[0])
    zeta = bn / eps
    sxx = float(d @ d)
    dof = max(len(d) - 1, 1)
    cov_sn = float(rs.resid @ rn.resid) / dof / sxx
    var_s, var_n = float(rs.bse[0]) ** 2, float(rn.bse[0]) ** 2
    var_z = zeta ** 2 * (var_n / bn ** 2 + var_s / eps ** 2 - 2 * cov_sn / (bn * eps)) \
        if bn != 0 else math.inf

    def centred(y, res):
        tss = float(np.sum((y - y.mean()) ** 2))
        return 1.0 - float(res.ssr) / tss if tss > 0 else math.nan

    r2s, r2n = centred(fs, rs), centred(fn, rn)
    ri = sm.OLS(fs, sm.add_constant(d, has_constant="add")).fit()
    a, pa = float(ri.params[0]), float(ri.pvalues[0]) if len(d) > 2 else math.nan
    scale = 64.0 * np.finfo(float).eps * float(np.abs(fs).max())
    if float(ri.ssr) <= len(d) * scale ** 2:
        # the cuts lie on one line to round-off: the t test divides round-off by
        # round-off, so the intercept counts as significant only beyond its own
        # round-off, the forces' amplified by the extrapolation to d = 0,
        # sqrt(n (X'X)^-1_00) (statsmodels' normalized_cov_params is (X'X)^-1)
        amp = math.sqrt(len(d) * float(ri.normalized_cov_params[0, 0]))
        pa = 0.0 if abs(a) > scale * amp else 1.0
    warns = []
    for lab, r2 in (("F_s", r2s), ("F_n", r2n)):
        if not (r2 >= R2_WARN):
            warns.append(
                f"lack of fit: {lab} proportional to depth explains R^2 = {r2:.3f} < {R2_WARN} "
                f"of the force's variation with depth over {len(d)} cuts "
                f"(depth {d.min():.3g}-{d.max():.3g} m)")
    if np.isfinite(pa) and pa < 0.05 and a > 0:
        b = float(ri.params[1])
        warns.append(
            f"F_s/w = a + b d has a significant intercept a = {a:.4g} N/m (p = {pa:.2g}; "
            f"{100 * a / max(float(np.mean(fs)), 1e-300):.0f} % of the mean force; slope "
            f"b = {b:.4g} Pa against eps = {eps:.4g} Pa through the origin): the tangential "
            "force hardly grows with the depth of cut (brittle chipping), so eps is a secant "
            "value at these depths, not a material constant")
    w_unique = (float(widths[0]) if widths is not None and np.allclose(widths, widths[0])
                else math.nan)
    return DetournayFit(eps_Pa=eps, zeta=zeta, eps_se_Pa=float(rs.bse[0]),
                        zeta_se=float(math.sqrt(max(var_z, 0.0))), r2_fs=r2s, r2_fn=r2n,
                        r2_uncentered_fs=float(rs.rsquared), intercept_fs_N_per_m=a,
                        intercept_p=pa, n=len(d), width_m=w_unique,
                        depth_column=depth_col, warnings=tuple(warns))


@dataclass(frozen=True)
class AxialTool:
    """Axial tool above the bit: rigid, or pVARD (mass M on spring K and damper C).

    Parameters
    ----------
    kind : str
        ``"rigid"`` or ``"pvard"``.
    stiffness_N_m : float
        Spring rate K (pVARD). [N/m]
    damping_N_s_m : float
        Damper coefficient C (pVARD). [N s/m]
    mass_kg : float, optional
        Drill-string mass M; default W / g. [kg]
    bit_mass_kg : float, optional
        Mass below the spring (the bit); default 0.5 kg per cutter, as
        `dem.cutting.tool`'s cutter mass. [kg]
    string_damping_N_s_m : float
        Viscous damping c_s of the drill-string mass against a frame fed at the
        static law's steady rate V_0 = d_steady / t_n (the top-drive feed of
        Nandakumar & Wiercigroch 2013, Liu et al. 2014); 0 (default): none, the
        mechanical models of `dem.cutting.tool`. [N s/m]

    Notes
    -----
    The damper adds ``-c_s (u_M' - V_0)`` to the drill-string mass; over a
    window the mean rock force is then ``W - c_s (V - V_0) - Delta p / T``
    (V the mean axial velocity).
    """

    kind: str = "rigid"
    stiffness_N_m: float = math.nan
    damping_N_s_m: float = 0.0
    mass_kg: float | None = None
    bit_mass_kg: float | None = None
    string_damping_N_s_m: float = 0.0

    def __post_init__(self):
        if self.kind not in ("rigid", "pvard"):
            raise InputError(f"AxialTool.kind={self.kind!r}: expected 'rigid' or 'pvard'")
        if self.kind == "pvard":
            _finite("AxialTool.stiffness_N_m", self.stiffness_N_m, strict=True)
            _finite("AxialTool.damping_N_s_m", self.damping_N_s_m)
        _finite("AxialTool.string_damping_N_s_m", self.string_damping_N_s_m)
        for n in ("mass_kg", "bit_mass_kg"):
            if getattr(self, n) is not None:
                _finite(f"AxialTool.{n}", getattr(self, n), strict=True)

    @classmethod
    def from_dem(cls, tool):
        """The same tool as a `dem.cutting.tool.RigidTool` / `PvardTool` (linear spring)."""
        kind = getattr(tool, "kind", None)
        if kind == "rigid":
            return cls("rigid", mass_kg=tool.mass_kg, bit_mass_kg=tool.cutter_mass_kg)
        if kind == "pvard" and hasattr(tool.spring, "stiffness_N_m"):
            return cls("pvard", tool.spring.stiffness_N_m, tool.damping_N_s_m, tool.mass_kg,
                       tool.cutter_mass_kg)
        raise InputError(f"AxialTool.from_dem: expected a RigidTool or a PvardTool with a "
                         f"LinearSpring, got {type(tool).__name__}")

    def masses_kg(self, wob_N, cutters):
        """(M, m) for a WOB and a cutter count. [kg]"""
        M = wob_N / G_M_S2 if self.mass_kg is None else self.mass_kg
        if not M > 0:
            raise InputError("AxialTool: mass_kg must be given when wob_N = 0")
        m = 0.5 * cutters if self.bit_mass_kg is None else self.bit_mass_kg
        return float(M), float(m)


def stability_number(law, tool, wob_N, rpm, cutters, cutters_per_track=None):
    """psi = n_c zeta eps w t_n^2 / (M + m) of the rigid regenerative model. [-]

    The steady cut of a sharp bit on a rigid tool is linearly stable for
    psi < `PSI_CRITICAL` = pi^2/2 (module Notes).
    """
    nt = cutters if cutters_per_track is None else cutters_per_track
    M, m = tool.masses_kg(wob_N, cutters)
    tn = 60.0 / (rpm * nt)
    return cutters * law.cutting_stiffness_N_m * tn ** 2 / (M + m)


@numba.njit(cache=True)
def _integrate(n_steps, h, lag, W, M, m, K, C, pvard, kc, ff, xi, xi_dl, a_het,
               cs, vfeed, s_init, u0, v0, uM0, vM0, every):
    n_hist = s_init.size
    S = np.empty(n_hist + n_steps)
    S[:n_hist] = s_init
    n_rec = n_steps // every
    out = np.empty((n_rec, 7))
    imp_sum = 0.0
    uc, vc, uM, vM = u0, v0, uM0, vM0
    mt = m if pvard else M + m
    ilag = int(math.floor(lag))
    frac = lag - ilag
    nxi = xi.size
    for i in range(n_steps):
        j = n_hist + i - ilag
        # surface left by the previous cutter, linear in the fractional lag
        s_prev = (1.0 - frac) * S[j] + frac * S[j - 1] if frac > 0.0 else S[j]
        d = uc - s_prev
        fc = 0.0
        if d > 0.0:
            g = 1.0
            if a_het != 0.0:
                x = uc / xi_dl
                k0 = int(math.floor(x))
                k0 = min(max(k0, 0), nxi - 2)
                t = min(max(x - k0, 0.0), 1.0)
                g = max(1.0 + a_het * ((1.0 - t) * xi[k0] + t * xi[k0 + 1]), 0.0)
            fc = kc * g * d
        if pvard:
            fs = K * (uM - uc) + C * (vM - vc)
            vM += h * (W - fs - cs * (vM - vfeed)) / M
            vfree = vc + h * (fs - fc) / m
        else:
            vfree = vc + h * (W - fc - cs * (vc - vfeed)) / mt
        # wear-flat contact, Moreau step: full bearing force while moving down, any
        # force up to it holding the bit at rest, none when it lifts
        f_f = 0.0
        if d > 0.0 and ff > 0.0:
            imp = h * ff / mt
            if vfree > imp:
                vc = vfree - imp
                f_f = ff
            elif vfree >= 0.0:
                f_f = vfree * mt / h
                vc = 0.0
            else:
                vc = vfree
        else:
            vc = vfree
        S[n_hist + i] = max(uc, s_prev)
        if i % every == 0 and i // every < n_rec:
            r = i // every
            out[r, 0] = i * h
            out[r, 1] = uc
            out[r, 2] = uM if pvard else uc
            out[r, 3] = d
            out[r, 4] = fc + f_f
            out[r, 5] = vc
            out[r, 6] = imp_sum
        imp_sum += h * (fc + f_f)
        uc += h * vc
        if pvard:
            uM += h * vM
        else:
            uM = uc
            vM = vc
    return out, uc, vc, uM, vM


@dataclass
class AxialRun:
    """Result of `simulate_axial`: the time series and its settled summary."""

    series: pd.DataFrame
    summary: dict
    info: dict = field(default_factory=dict)


def simulate_axial(law, tool, wob_N, rpm, cutters, cutters_per_track=None, duration_s=None,
                   revolutions=160.0, settle_fraction=0.5, dt_s=None, initial_doc_m=0.0,
                   heterogeneity=0.0, heterogeneity_length_m=5e-4, seed=0, max_rows=20000,
                   standoff_m=0.0, runaway_lift_m=0.05):
    """Simulate the bit's axial motion under a constant WOB at a constant rpm.

    Parameters
    ----------
    law : DetournayLaw
        Cutting and wear-flat law per cutter.
    tool : AxialTool
        Rigid or pVARD tool (`AxialTool.from_dem` converts a DEM tool).
    wob_N : float
        Weight on bit (the whole bit). [N]
    rpm : float
        Rotary speed. [rev/min]
    cutters : int
        Cutters sharing the WOB, n_c. [-]
    cutters_per_track : int, optional
        Cutters passing each radius per revolution, n_t; default `cutters`. [-]
    duration_s : float, optional
        Simulated time; default `revolutions` revolutions. [s]
    revolutions : float
        Simulated revolutions when `duration_s` is not given. In a bouncing
        (chaotic) regime the mean ROP over 40 revolutions still depends on the
        start by up to +-30 %; over 160 by about +-2 % (module Notes). [-]
    settle_fraction : float
        Leading fraction of the run left out of the summary (transient). [-]
    dt_s : float, optional
        Time step; default resolves the fastest tool/rock frequency (0.05/omega)
        and divides t_n. [s]
    initial_doc_m : float
        Depth of cut the history starts from (a steady drift at that depth);
        0 (default): the bit starts at rest on a flat bottom (spud-in), a
        perturbation any unstable cut grows from. The steady
        `DetournayLaw.steady_depth_m` starts on the equilibrium itself, where
        only round-off can trigger an instability. [m]
    heterogeneity : float
        Amplitude a of the rock's strength scatter, eps (1 + a xi(u)). [-]
    heterogeneity_length_m : float
        Depth grid of the field xi. [m]
    seed : int
        Seed of xi. [-]
    max_rows : int
        Most rows kept in the series (decimated). [-]
    standoff_m : float
        Height of the bit above the rock surface at the start (0: on bottom,
        cutting). With a standoff the bit falls freely until it meets the rock. [m]
    runaway_lift_m : float
        Lift above the rock beyond which the settled run is flagged ``runaway``
        (the regenerative loop pumping energy faster than the wear flats take it
        out: no bounded drilling state; module Notes). [m]

    Returns
    -------
    AxialRun
        ``series``: ``time_s, u_m, mass_u_m, doc_m, lift_m, force_N, velocity_m_s, impulse_N_s``
        (cumulative rock impulse), ``spring_deflection_m`` (compression; 0 rigid);
        ``summary``: ``rop_m_per_h`` (mean axial velocity),
        ``rop_first_half_m_per_h`` / ``rop_second_half_m_per_h`` (the same over
        each half of the window: their difference shows whether the mean has
        converged), ``doc_mean_m``,
        ``doc_steady_m`` (the static law's), ``force_mean_N`` (impulse over whole
        delay periods), ``force_sd_N``, ``vibration_amplitude_m`` (half the
        peak-to-peak of u about its mean drift), ``velocity_sd_m_s``,
        ``off_bottom_fraction``, ``max_lift_m`` (highest the bit rose above the
        rock), ``runaway`` (no bounded drilling state: mean velocity <= 0 or a
        lift above `runaway_lift_m`), ``stability_number``, and the inputs.

    Raises
    ------
    InputError
        Non-positive or non-finite inputs.
    """
    if not isinstance(law, DetournayLaw):
        raise InputError(f"simulate_axial: law must be a DetournayLaw, got {type(law).__name__}")
    if not isinstance(tool, AxialTool):
        tool = AxialTool.from_dem(tool)
    W = _finite("simulate_axial: wob_N", wob_N, strict=True)
    rpm = _finite("simulate_axial: rpm", rpm, strict=True)
    if int(cutters) != cutters or cutters < 1:
        raise InputError(f"simulate_axial: cutters={cutters!r} must be an integer >= 1")
    nc = int(cutters)
    nt = nc if cutters_per_track is None else cutters_per_track
    if int(nt) != nt or nt < 1:
        raise InputError(f"simulate_axial: cutters_per_track={cutters_per_track!r} must be "
                         "an integer >= 1")
    nt = int(nt)
    a_het = _finite("simulate_axial: heterogeneity", heterogeneity)
    if not 0.0 <= settle_fraction < 1.0:
        raise InputError(f"simulate_axial: settle_fraction={settle_fraction!r} must be in [0, 1)")
    M, m = tool.masses_kg(W, nc)
    pvard = tool.kind == "pvard"
    K = float(tool.stiffness_N_m) if pvard else 0.0
    C = float(tool.damping_N_s_m) if pvard else 0.0
    kc = nc * law.cutting_stiffness_N_m
    ff = nc * law.flat_normal_N
    tn = 60.0 / (rpm * nt)
    kmax = kc * (1.0 + 4.0 * a_het)
    om = math.sqrt((kmax + K) / m) if pvard else math.sqrt(kmax / (M + m))
    if pvard:
        om = max(om, math.sqrt(K * (M + m) / (M * m)))
        if C > 0:
            om = max(om, 0.5 * C * (M + m) / (M * m))
    if dt_s is None:
        n_lag = max(64, int(math.ceil(tn * om / 0.05)))
        h = tn / n_lag
    else:
        h = _finite("simulate_axial: dt_s", dt_s, strict=True)
        if not h < tn:
            raise InputError(f"simulate_axial: dt_s={dt_s!r} must be below the cutter delay "
                             f"t_n = {tn:.4g} s")
    lag = tn / h
    T = duration_s if duration_s is not None else revolutions * 60.0 / rpm
    T = _finite("simulate_axial: duration_s", T, strict=True)
    n_steps = int(round(T / h))
    if n_steps < 2 * lag:
        raise InputError(f"simulate_axial: duration_s={T!r} is shorter than two cutter "
                         f"passes (t_n = {tn:.4g} s)")
    d0 = law.steady_depth_m(W, nc) if initial_doc_m is None else _finite(
        "simulate_axial: initial_doc_m", initial_doc_m)
    v0 = d0 / tn
    n_hist = int(math.floor(lag)) + 2
    s_init = v0 * h * (np.arange(n_hist) - n_hist)   # the drift u = v0 t before t = 0
    s_init += _finite("simulate_axial: standoff_m", standoff_m)
    xi_dl = _finite("simulate_axial: heterogeneity_length_m", heterogeneity_length_m,
                    strict=True)
    # the field must cover the whole depth drilled: size it on the larger of the
    # start's and the static law's drift rates (a spud-in start has v0 = 0)
    v_ref = max(v0, law.steady_depth_m(W, nc) / tn)
    n_xi = 2 + int(math.ceil((v_ref * T * 4 + 10 * max(d0, v_ref * tn) + 1e-3) / xi_dl))
    if a_het > 0 and n_xi > 2_000_000:
        raise InputError(f"simulate_axial: heterogeneity_length_m={xi_dl!r} needs {n_xi} "
                         "field points (> 2e6); use a longer length or a shorter run")
    xi = np.random.default_rng(seed).standard_normal(n_xi) if a_het > 0 else np.zeros(2)
    uM0 = (W / K) if pvard else 0.0  # static spring compression
    every = max(1, int(math.ceil(n_steps / max_rows)))
    cs = float(tool.string_damping_N_s_m)
    out, u_end, *_ = _integrate(n_steps, h, lag, W, M, m, K, C, pvard, kc, ff, xi, xi_dl,
                                a_het, cs, law.steady_depth_m(W, nc) / tn,
                                s_init, 0.0, v0, uM0, v0, every)
    if a_het > 0 and u_end >= (xi.size - 1) * xi_dl:
        raise InputError(f"simulate_axial: the bit drilled {u_end:.3g} m, beyond the "
                         f"heterogeneity field ({(xi.size - 1) * xi_dl:.3g} m)")
    ser = pd.DataFrame(out, columns=["time_s", "u_m", "mass_u_m", "doc_m", "force_N",
                                     "velocity_m_s", "impulse_N_s"])
    ser["lift_m"] = np.maximum(-ser["doc_m"].to_numpy(), 0.0)   # height above the rock
    ser["doc_m"] = np.maximum(ser["doc_m"].to_numpy(), 0.0)
    ser["spring_deflection_m"] = ser["mass_u_m"] - ser["u_m"]   # compression (pVARD)
    ser["mass_u_m"] -= uM0
    summ = _summary(ser, W, tn, settle_fraction)
    summ["runaway"] = bool(not summ["velocity_mean_m_s"] > 0
                           or summ["max_lift_m"] > _finite("simulate_axial: runaway_lift_m",
                                                           runaway_lift_m, strict=True))
    summ.update({"doc_steady_m": law.steady_depth_m(W, nc),
                 "stability_number": nc * law.cutting_stiffness_N_m * tn ** 2 / (M + m),
                 "tool": tool.kind, "wob_N": W, "rpm": rpm, "cutters": nc,
                 "cutters_per_track": nt, "stiffness_N_m": K if pvard else math.inf,
                 "damping_N_s_m": C, "mass_kg": M, "bit_mass_kg": m, "dt_s": h,
                 "duration_s": n_steps * h, "heterogeneity": a_het, "seed": int(seed)})
    info = {"model": "reports.validation.axial.simulate_axial",
            "law": {k: getattr(law, k) for k in ("eps_Pa", "zeta", "width_m", "wear_length_m",
                                                  "contact_stress_Pa", "mu")},
            "delay_s": tn, "steps": n_steps, "record_every": every}
    return AxialRun(series=ser, summary=summ, info=info)


def _summary(ser, W, tn, settle_fraction):
    t = ser["time_s"].to_numpy()
    dt_rec = t[1] - t[0] if len(t) > 1 else tn
    i0 = int(settle_fraction * len(t))
    # whole delay periods from the end of the settled window
    n_per = max(1, int((t[-1] - t[i0]) / tn))
    i0 = max(0, len(t) - 1 - int(round(n_per * tn / dt_rec)))
    s = ser.iloc[i0:]
    u = s["u_m"].to_numpy()
    ts = s["time_s"].to_numpy()
    span = ts[-1] - ts[0]
    v_mean = (u[-1] - u[0]) / span if span > 0 else math.nan
    f = s["force_N"].to_numpy()
    # the scheme's exact rock impulse over the window / T
    imp = s["impulse_N_s"].to_numpy()
    f_mean = float((imp[-1] - imp[0]) / span) if span > 0 else math.nan
    mid = len(u) // 2
    halves = [(u[mid] - u[0]) / (ts[mid] - ts[0]), (u[-1] - u[mid]) / (ts[-1] - ts[mid])] \
        if 0 < mid < len(u) - 1 else [math.nan, math.nan]
    drift = u - (u[0] + v_mean * (ts - ts[0]))
    doc = s["doc_m"].to_numpy()
    return {"rop_m_per_h": v_mean * 3600.0, "velocity_mean_m_s": v_mean,
            "rop_first_half_m_per_h": 3600.0 * halves[0],
            "rop_second_half_m_per_h": 3600.0 * halves[1],
            "doc_mean_m": float(doc.mean()), "doc_sd_m": float(doc.std()),
            "force_mean_N": f_mean, "force_error_fraction": (f_mean - W) / W,
            "force_sd_N": float(f.std()),
            "vibration_amplitude_m": 0.5 * float(np.ptp(drift)),
            "velocity_sd_m_s": float(s["velocity_m_s"].std()),
            "off_bottom_fraction": float(np.mean(doc <= 0.0)),
            "max_lift_m": float(s["lift_m"].max()),
            "summary_window_s": float(span)}
