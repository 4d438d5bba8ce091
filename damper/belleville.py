"""Belleville (disc) springs: the Almen-Laszlo load-deflection relation and stacks.

The pVARD tool's springs are high-carbon steel disc springs of DOMAIN.md section 2: ID 0.755 in,
OD 1.5 in, thickness 0.045 in, overall (free) height 0.093 in, so the free cone height is
``h0 = 0.093 - 0.045 = 0.048 in`` (1.219 mm) and ``h0/t = 1.07``: a washer whose stiffness
falls with deflection to a minimum at flat (it stays positive because ``h0/t < sqrt(2)``).
Steel: E = 206 GPa, nu = 0.3 (the values EN 16983 / DIN 2092 prescribe for spring steel).

For that geometry one washer goes flat at about 1.65 kN and its stiffness falls from 2.9 kN/mm
unloaded to 0.58 kN/mm at flat: the thesis's preloads of up to 19 kN and ring stiffness
~45 kN/mm (30 rings -> 1.5 kN/mm) imply that a tested "ring" is a set of washers nested in
parallel (about 16), or that the washers differ from the stated geometry -- compare a
measured ring stiffness with `BellevilleWasher.stiffness_kN_mm` before trusting either.

References
----------
Almen, J. O. and Laszlo, A. (1936). The uniform-section disk spring. Trans. ASME 58, 305-314.
EN 16983:2016 / DIN 2092:2006. Disc springs -- Calculation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labdata.errors import InputError

__all__ = ["BellevilleWasher", "BellevilleStack", "THESIS_WASHER", "almen_laszlo_force",
           "almen_laszlo_stiffness", "almen_laszlo_k1"]

_IN = 25.4  # mm


def almen_laszlo_k1(outer_diameter_mm, inner_diameter_mm):
    """Almen-Laszlo shape factor ``K1``.

    Parameters
    ----------
    outer_diameter_mm, inner_diameter_mm : float
        Washer diameters De, Di. [mm]

    Notes
    -----
    ``K1 = (1/pi) ((delta - 1)/delta)^2 / ((delta + 1)/(delta - 1) - 2/ln(delta))``,
    ``delta = De/Di``.
    """
    d = outer_diameter_mm / inner_diameter_mm
    if not d > 1:
        raise InputError(f"outer diameter {outer_diameter_mm} mm must exceed inner diameter "
                         f"{inner_diameter_mm} mm")
    return ((d - 1) / d) ** 2 / ((d + 1) / (d - 1) - 2 / np.log(d)) / np.pi


def almen_laszlo_force(deflection_mm, outer_diameter_mm, inner_diameter_mm, thickness_mm,
                       cone_height_mm, youngs_modulus_mpa=206e3, poisson_ratio=0.3):
    """Force of one disc spring at a deflection (Almen-Laszlo, no contact flats).

    Parameters
    ----------
    deflection_mm : float or array
        Deflection s from the free state. [mm]
    outer_diameter_mm, inner_diameter_mm : float
        De, Di. [mm]
    thickness_mm : float
        t. [mm]
    cone_height_mm : float
        Free cone height h0 = overall height - t. [mm]
    youngs_modulus_mpa : float
        E. [MPa]
    poisson_ratio : float
        nu. [-]

    Returns
    -------
    float or ndarray
        Force. [N]

    Notes
    -----
    ``F = 4E/(1 - nu^2) t^4 / (K1 De^2) (s/t) [(h0/t - s/t)(h0/t - s/(2t)) + 1]``;
    at flat (``s = h0``) this is ``F_c = 4E/(1 - nu^2) t^3 h0 / (K1 De^2)``.
    """
    k1 = almen_laszlo_k1(outer_diameter_mm, inner_diameter_mm)
    t, h = thickness_mm, cone_height_mm
    scale = 4 * youngs_modulus_mpa / (1 - poisson_ratio**2) * t**4 / (k1 * outer_diameter_mm**2)
    u = np.asarray(deflection_mm, float) / t
    return scale * u * ((h / t - u) * (h / t - u / 2) + 1)


def almen_laszlo_stiffness(deflection_mm, outer_diameter_mm, inner_diameter_mm, thickness_mm,
                           cone_height_mm, youngs_modulus_mpa=206e3, poisson_ratio=0.3):
    """Tangent stiffness dF/ds of one disc spring (Almen-Laszlo).

    Parameters
    ----------
    deflection_mm : float or array
        Deflection s. [mm]
    outer_diameter_mm, inner_diameter_mm, thickness_mm, cone_height_mm : float
        Geometry as in `almen_laszlo_force`. [mm]
    youngs_modulus_mpa : float
        E. [MPa]
    poisson_ratio : float
        nu. [-]

    Returns
    -------
    float or ndarray
        Stiffness. [N/mm]

    Notes
    -----
    ``dF/ds = 4E/(1 - nu^2) t^3 / (K1 De^2) [(h0/t)^2 - 3 (h0/t)(s/t) + 3/2 (s/t)^2 + 1]``;
    its minimum, at ``s = h0``, is ``... [1 - (h0/t)^2 / 2]``: zero when ``h0/t = sqrt(2)``.
    """
    k1 = almen_laszlo_k1(outer_diameter_mm, inner_diameter_mm)
    t, h = thickness_mm, cone_height_mm
    scale = 4 * youngs_modulus_mpa / (1 - poisson_ratio**2) * t**3 / (k1 * outer_diameter_mm**2)
    u = np.asarray(deflection_mm, float) / t
    r = h / t
    return scale * (r * r - 3 * r * u + 1.5 * u * u + 1)


@dataclass(frozen=True)
class BellevilleWasher:
    """One disc spring.

    Parameters
    ----------
    outer_diameter_mm, inner_diameter_mm, thickness_mm, cone_height_mm : float
        Geometry (cone height = free overall height - thickness). [mm]
    youngs_modulus_mpa : float
        E. [MPa]
    poisson_ratio : float
        nu. [-]
    """

    outer_diameter_mm: float
    inner_diameter_mm: float
    thickness_mm: float
    cone_height_mm: float
    youngs_modulus_mpa: float = 206e3
    poisson_ratio: float = 0.3

    def _geom(self):
        return (self.outer_diameter_mm, self.inner_diameter_mm, self.thickness_mm,
                self.cone_height_mm, self.youngs_modulus_mpa, self.poisson_ratio)

    def force_kN(self, deflection_mm):
        """Force at deflection ``deflection_mm`` [mm] -> [kN] (valid up to flat)."""
        return almen_laszlo_force(deflection_mm, *self._geom()) * 1e-3

    def stiffness_kN_mm(self, deflection_mm):
        """Tangent stiffness at ``deflection_mm`` [mm] -> [kN/mm]."""
        return almen_laszlo_stiffness(deflection_mm, *self._geom()) * 1e-3

    @property
    def flat_load_kN(self) -> float:
        """Force that presses the washer flat. [kN]"""
        return float(self.force_kN(self.cone_height_mm))

    def deflection_at_mm(self, force_kN):
        """Deflection carrying ``force_kN`` [kN] -> [mm] (raises past the flat load)."""
        f = np.atleast_1d(np.asarray(force_kN, float))
        if np.any(f > self.flat_load_kN * (1 + 1e-12)) or np.any(f < 0):
            raise InputError(f"force {force_kN} kN outside 0..{self.flat_load_kN:.4g} kN (flat "
                             "load) of the washer")
        # monotonic for h0/t < sqrt(2): invert on a fine grid, then polish by Newton steps
        s_grid = np.linspace(0.0, self.cone_height_mm, 4001)
        s = np.interp(f, self.force_kN(s_grid), s_grid)
        for _ in range(4):
            s = np.clip(s - (self.force_kN(s) - f) / np.maximum(self.stiffness_kN_mm(s), 1e-9),
                        0.0, self.cone_height_mm)
        return s if np.ndim(force_kN) else float(s[0])


_THESIS_GEOMETRY = dict(outer_diameter_mm=1.5 * _IN, inner_diameter_mm=0.755 * _IN,
                        thickness_mm=0.045 * _IN, cone_height_mm=(0.093 - 0.045) * _IN)
THESIS_WASHER = BellevilleWasher(**_THESIS_GEOMETRY)


@dataclass(frozen=True)
class BellevilleStack:
    """``n_series`` groups in series, each of ``n_parallel`` washers nested in parallel.

    Parameters
    ----------
    washer : BellevilleWasher
        The washer.
    n_series : int
        Groups in series (deflections add). [-]
    n_parallel : int
        Washers nested per group (forces add; friction between them ignored). [-]
    """

    washer: BellevilleWasher = THESIS_WASHER
    n_series: int = 1
    n_parallel: int = 1

    def __post_init__(self):
        if int(self.n_series) < 1 or int(self.n_parallel) < 1:
            raise InputError(f"n_series and n_parallel must be >= 1, got {self.n_series}, "
                             f"{self.n_parallel}")

    @property
    def flat_load_kN(self) -> float:
        """Load at which the stack goes flat (solid). [kN]"""
        return self.n_parallel * self.washer.flat_load_kN

    @property
    def travel_to_flat_mm(self) -> float:
        """Stack deflection from free to flat. [mm]"""
        return self.n_series * self.washer.cone_height_mm

    def force_kN(self, deflection_mm):
        """Stack force at stack deflection ``deflection_mm`` [mm] -> [kN]."""
        return self.n_parallel * self.washer.force_kN(np.asarray(deflection_mm) / self.n_series)

    def stiffness_kN_mm(self, deflection_mm):
        """Tangent stiffness at stack deflection ``deflection_mm`` [mm] -> [kN/mm]."""
        s = np.asarray(deflection_mm) / self.n_series
        return self.n_parallel / self.n_series * self.washer.stiffness_kN_mm(s)

    def stiffness_at_load_kN_mm(self, force_kN):
        """Tangent stiffness of the stack carrying ``force_kN`` [kN] -> [kN/mm]."""
        s = self.washer.deflection_at_mm(np.asarray(force_kN) / self.n_parallel)
        return self.n_parallel / self.n_series * self.washer.stiffness_kN_mm(s)

    def closure(self, force_kN):
        """Fraction of the travel to flat used at ``force_kN`` [kN] -> [-]."""
        s = self.washer.deflection_at_mm(np.asarray(force_kN) / self.n_parallel)
        return s / self.washer.cone_height_mm

    def curve(self, points=101):
        """Load-deflection table from free to flat (DataFrame with unit-suffixed columns)."""
        import pandas as pd
        s = np.linspace(0.0, self.travel_to_flat_mm, points)
        return pd.DataFrame({"deflection_mm": s, "force_kN": self.force_kN(s),
                             "stiffness_kN_mm": self.stiffness_kN_mm(s)})
