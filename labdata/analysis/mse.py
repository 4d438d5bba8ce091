"""Mechanical specific energy (Teale) and the Pessier-Fear torque estimate.

Each relation exists twice: in SI units and in the oilfield units the thesis
prints (lb, ft-lb, in, ft/h, psi), so that a field sheet can be checked by
hand. Both forms are the same equation; the tests check that they agree.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["bit_area_m2", "teale_mse", "teale_mse_field", "pessier_fear_torque",
           "pessier_fear_torque_field", "bit_friction_coefficient"]


def _positive(name, value):
    v = np.asarray(value, dtype=float)
    if np.any(~np.isfinite(v)) or np.any(v <= 0):
        raise InputError(f"{name}: must be positive and finite, got {value!r}")
    return v


def bit_area_m2(bit_diameter_m):
    """Bit face area A_b = pi D^2 / 4.

    Parameters
    ----------
    bit_diameter_m : float or array_like
        Bit diameter. [m]

    Returns
    -------
    float or numpy.ndarray
        Area. [m^2]
    """
    d = _positive("bit_diameter_m", bit_diameter_m)
    return np.pi * d * d / 4.0


def teale_mse(wob_N, torque_Nm, rpm, rop_m_per_h, bit_diameter_m):
    """Teale's mechanical specific energy in SI units.

    Parameters
    ----------
    wob_N : float or array_like
        Weight on bit. [N]
    torque_Nm : float or array_like
        Torque on bit (say which one: bit, or surface including string friction). [N m]
    rpm : float or array_like
        Rotary speed. [rev/min]
    rop_m_per_h : float or array_like
        Rate of penetration. [m/h]
    bit_diameter_m : float
        Bit diameter. [m]

    Returns
    -------
    float or numpy.ndarray
        MSE. [Pa]

    Notes
    -----
    MSE = W/A_b + 2 pi N T / (A_b ROP), with N in rev/s and ROP in m/s:
    the thrust term plus the rotary work per unit volume of rock removed.

    References
    ----------
    Teale, R. (1965). The concept of specific energy in rock drilling.
    Int. J. Rock Mech. Min. Sci. 2(1), 57-73. https://doi.org/10.1016/0148-9062(65)90022-7
    """
    area = bit_area_m2(bit_diameter_m)
    rop = _positive("rop_m_per_h", rop_m_per_h) / 3600.0
    n_rev_s = np.asarray(rpm, dtype=float) / 60.0
    return np.asarray(wob_N, dtype=float) / area + \
        2.0 * np.pi * n_rev_s * np.asarray(torque_Nm, dtype=float) / (area * rop)


def teale_mse_field(wob_lb, torque_ftlb, rpm, rop_ft_per_h, bit_diameter_in):
    """Teale's MSE in oilfield units, as the thesis prints it.

    Parameters
    ----------
    wob_lb : float or array_like
        Weight on bit. [lbf]
    torque_ftlb : float or array_like
        Torque. [ft lbf]
    rpm : float or array_like
        Rotary speed. [rev/min]
    rop_ft_per_h : float or array_like
        Rate of penetration. [ft/h]
    bit_diameter_in : float
        Bit diameter. [in]

    Returns
    -------
    float or numpy.ndarray
        MSE. [psi]

    Notes
    -----
    MSE = W/A_b + 120 pi N T / (A_b ROP) with A_b in in^2: the factor 120 pi
    is 2 pi x 60 min/h, and the ft of the torque cancels the ft of the ROP.
    """
    d = _positive("bit_diameter_in", bit_diameter_in)
    area = np.pi * d * d / 4.0
    rop = _positive("rop_ft_per_h", rop_ft_per_h)
    return np.asarray(wob_lb, dtype=float) / area + \
        120.0 * np.pi * np.asarray(rpm, dtype=float) * np.asarray(torque_ftlb, dtype=float) \
        / (area * rop)


def pessier_fear_torque(wob_N, bit_diameter_m, mu):
    """Torque on bit estimated from WOB with a bit-specific friction coefficient.

    Parameters
    ----------
    wob_N : float or array_like
        Weight on bit. [N]
    bit_diameter_m : float
        Bit diameter. [m]
    mu : float
        Bit-specific sliding friction coefficient. [-]

    Returns
    -------
    float or numpy.ndarray
        Torque. [N m]

    Notes
    -----
    T = mu D W / 3 (uniform contact stress on a flat bit face); in the
    oilfield form of Pessier & Fear, T [ft lbf] = mu D [in] W [lbf] / 36.

    References
    ----------
    Pessier, R.C., Fear, M.J. (1992). Quantifying common drilling problems with
    mechanical specific energy and a bit-specific coefficient of sliding friction.
    SPE 24584. https://doi.org/10.2118/24584-MS
    """
    mu = float(_positive("mu", mu))
    return mu * float(_positive("bit_diameter_m", bit_diameter_m)) * \
        np.asarray(wob_N, dtype=float) / 3.0


def pessier_fear_torque_field(wob_lb, bit_diameter_in, mu):
    """Pessier-Fear torque in oilfield units, T = mu D W / 36.

    Parameters
    ----------
    wob_lb : float or array_like
        Weight on bit. [lbf]
    bit_diameter_in : float
        Bit diameter. [in]
    mu : float
        Bit-specific sliding friction coefficient. [-]

    Returns
    -------
    float or numpy.ndarray
        Torque. [ft lbf]
    """
    mu = float(_positive("mu", mu))
    return mu * float(_positive("bit_diameter_in", bit_diameter_in)) * \
        np.asarray(wob_lb, dtype=float) / 36.0


def bit_friction_coefficient(torque_Nm, wob_N, bit_diameter_m):
    """Pessier-Fear coefficient from measured torque, mu = 3 T / (D W).

    Parameters
    ----------
    torque_Nm : float or array_like
        Torque on bit. [N m]
    wob_N : float or array_like
        Weight on bit. [N]
    bit_diameter_m : float
        Bit diameter. [m]

    Returns
    -------
    float or numpy.ndarray
        mu. [-]
    """
    return 3.0 * np.asarray(torque_Nm, dtype=float) / (
        float(_positive("bit_diameter_m", bit_diameter_m)) * _positive("wob_N", wob_N))
