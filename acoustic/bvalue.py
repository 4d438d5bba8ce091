"""Amplitude distribution and its b-value (Gutenberg-Richter), Aki-Utsu maximum likelihood.

Magnitude convention (the usual one in AE work): ``M = A_dB / 20``, with
``A_dB`` the peak amplitude in dB_AE (re 1 uV at the sensor), so that
``log10 N(>= A) = a - b A_dB / 20`` (Colombo et al. 2003). A b-value here is
therefore 20 times the slope of the cumulative count per dB.

References
----------
Aki, K. (1965). Maximum likelihood estimate of b in the formula log N = a - bM and its
confidence limits. Bull. Earthq. Res. Inst. 43, 237-239.

Utsu, T. (1966). A statistical significance test of the difference in b-value between
two earthquake groups. J. Phys. Earth 14, 37-40. https://doi.org/10.4294/jpe1952.14.37

Shi, Y., Bolt, B. A. (1982). The standard error of the magnitude-frequency b value.
BSSA 72, 1677-1687. https://doi.org/10.1785/BSSA0720051677

Colombo, I. S., Main, I. G., Forde, M. C. (2003). Assessing damage of reinforced concrete
beam using "b-value" analysis of acoustic emission signals. J. Mater. Civ. Eng. 15,
280-286. https://doi.org/10.1061/(ASCE)0899-1561(2003)15:3(280)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labdata.errors import InputError

__all__ = ["BValueResult", "aki_utsu_bvalue", "amplitude_distribution", "magnitude_from_db"]


def magnitude_from_db(amplitude_db):
    """AE magnitude ``A_dB / 20``.

    Parameters
    ----------
    amplitude_db : array_like
        Peak amplitude, dB_AE re 1 uV. [dB]

    Returns
    -------
    numpy.ndarray
        Magnitude. [-]
    """
    return np.asarray(amplitude_db, dtype=float) / 20.0


@dataclass(frozen=True)
class BValueResult:
    """Aki-Utsu b-value.

    Attributes
    ----------
    b : float
        b-value. [-]
    b_error : float
        Standard error (Shi & Bolt 1982). [-]
    b_error_aki : float
        Aki's (1965) error ``b / sqrt(n)``. [-]
    n : int
        Magnitudes at or above the completeness magnitude. [-]
    mc : float
        Completeness magnitude used. [-]
    a : float
        ``log10 n + b mc`` (cumulative count at M = 0). [-]
    """

    b: float
    b_error: float
    b_error_aki: float
    n: int
    mc: float
    a: float

    def to_dict(self) -> dict:
        return {"b_value": self.b, "b_value_error": self.b_error,
                "b_value_error_aki": self.b_error_aki, "n": self.n, "mc": self.mc, "a": self.a}


def aki_utsu_bvalue(magnitudes, mc, bin_width=0.0) -> BValueResult:
    """Maximum-likelihood b-value of magnitudes at or above ``mc``.

    Parameters
    ----------
    magnitudes : array_like
        Magnitudes (``dB_AE / 20``). [-]
    mc : float
        Completeness magnitude (the detection threshold's, or above). [-]
    bin_width : float
        Magnitude bin of the data (0 for continuous values; 0.05 for amplitudes read to
        1 dB). [-]

    Returns
    -------
    BValueResult

    Raises
    ------
    InputError
        Fewer than two magnitudes at or above ``mc``, or all equal to it.

    Notes
    -----
    .. math:: b = \\frac{\\log_{10} e}{\\bar M - (M_c - \\Delta M/2)},\\qquad
              \\sigma_b = 2.30\\,b^2 \\sqrt{\\frac{\\sum (M_i - \\bar M)^2}{n(n-1)}}

    (Aki 1965 with Utsu's bin correction; error of Shi & Bolt 1982.)
    """
    m = np.asarray(magnitudes, dtype=float)
    m = m[np.isfinite(m)]
    m = m[m >= mc - 1e-12]
    n = int(m.size)
    if n < 2:
        raise InputError(f"b-value: {n} magnitude(s) at or above mc = {mc:.3g}; need at least 2")
    excess = m.mean() - (mc - bin_width / 2.0)
    if excess <= 0:
        raise InputError("b-value: all magnitudes equal the completeness magnitude")
    b = np.log10(np.e) / excess
    err = 2.30 * b * b * np.sqrt(np.sum((m - m.mean()) ** 2) / (n * (n - 1)))
    return BValueResult(float(b), float(err), float(b / np.sqrt(n)), n, float(mc),
                        float(np.log10(n) + b * mc))


def amplitude_distribution(amplitude_db, bin_db=1.0):
    """Cumulative amplitude distribution ``N(>= A)`` in dB bins.

    Parameters
    ----------
    amplitude_db : array_like
        Peak amplitudes. [dB]
    bin_db : float
        Bin width. [dB]

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Bin lower edges [dB] and cumulative counts.
    """
    a = np.asarray(amplitude_db, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return np.zeros(0), np.zeros(0, int)
    edges = np.arange(np.floor(a.min() / bin_db) * bin_db, a.max() + bin_db, bin_db)
    cum = np.array([(a >= e).sum() for e in edges])
    return edges, cum
