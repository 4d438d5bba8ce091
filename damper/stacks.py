"""Series and parallel combination of elements, with propagated uncertainty, and the field
tool's stiffness and damping predicted from ring tests.

Springs stacked face to face act in series (``1/K = sum 1/K_i``); the thesis combines its
damping rings in parallel (``C = sum C_i``), and that is the default here. Physically a
stack of rubber rings loaded through each other is in series too; `predict_field_tool` lets
the caller choose and says which was used.

Uncertainty is propagated to first order (delta method); `combine_series` and
`combine_parallel` take the standard errors of the parts and whether they are independent
(separate tests) or fully correlated (one measured value used for every ring).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from labdata.errors import InputError

__all__ = ["Combined", "combine_series", "combine_parallel", "per_ring_from_stacks",
           "predict_field_tool", "FIELD_SPRING_RINGS", "FIELD_RUBBER_RINGS"]

FIELD_SPRING_RINGS = 30  # DOMAIN.md section 2
FIELD_RUBBER_RINGS = 24


@dataclass(frozen=True)
class Combined:
    """A combined value with its standard error and 95 % interval (normal)."""

    value: float
    se: float
    how: str

    @property
    def ci(self) -> tuple:
        q = stats.norm.ppf(0.975)
        return (self.value - q * self.se, self.value + q * self.se)

    def to_dict(self) -> dict:
        lo, hi = self.ci
        return {"value": self.value, "se": self.se, "ci_low": lo, "ci_high": hi, "how": self.how}


def _arrays(values, se):
    v = np.atleast_1d(np.asarray(values, float))
    s = np.zeros_like(v) if se is None else np.broadcast_to(np.asarray(se, float), v.shape)
    if np.any(~np.isfinite(v)) or np.any(s < 0):
        raise InputError("values must be finite and standard errors non-negative")
    return v, s


def combine_series(values, se=None, correlated=False) -> Combined:
    """Elements in series: ``1/K = sum 1/K_i``.

    Parameters
    ----------
    values : sequence of float
        Stiffness (or damping) of each element. [kN/mm] (or [N s/mm])
    se : sequence of float or float, optional
        Standard errors. [same unit]
    correlated : bool
        True when the errors are one shared error (the same measured value repeated).

    Returns
    -------
    Combined

    Notes
    -----
    ``dK/dK_i = (K/K_i)^2``; independent: ``se_K^2 = sum (K/K_i)^4 se_i^2``; fully correlated:
    ``se_K = sum (K/K_i)^2 se_i``.
    """
    v, s = _arrays(values, se)
    if np.any(v == 0):
        raise InputError("combine_series: an element of zero stiffness makes the stack zero")
    k = 1.0 / np.sum(1.0 / v)
    g = (k / v) ** 2
    err = float(np.sum(g * s)) if correlated else float(np.sqrt(np.sum((g * s) ** 2)))
    kind = "correlated" if correlated else "independent"
    return Combined(float(k), err, f"series of {len(v)} ({kind} errors)")


def combine_parallel(values, se=None, correlated=False) -> Combined:
    """Elements in parallel: ``K = sum K_i`` (errors add in quadrature, or linearly if
    correlated)."""
    v, s = _arrays(values, se)
    err = float(np.sum(s)) if correlated else float(np.sqrt(np.sum(s**2)))
    kind = "correlated" if correlated else "independent"
    return Combined(float(np.sum(v)), err, f"parallel of {len(v)} ({kind} errors)")


def per_ring_from_stacks(rings, values, se=None, arrangement="series") -> Combined:
    """Per-ring value from tests of stacks of different ring counts.

    Parameters
    ----------
    rings : sequence of int
        Ring count of each test. [-]
    values : sequence of float
        Measured stack value of each test. [kN/mm] or [N s/mm]
    se : sequence of float, optional
        Standard errors of the tests (weights); the interval uses the scatter between tests.
    arrangement : str
        ``"series"`` (``1/K_stack = n/k``) or ``"parallel"`` (``C_stack = n c``).

    Returns
    -------
    Combined
        Per-ring value; its ``se`` comes from the between-test scatter (statsmodels WLS through
        the origin), which includes ring-to-ring and test-to-test variation.
    """
    import statsmodels.api as sm
    n = np.asarray(rings, float)
    y = np.asarray(values, float)
    if len(n) != len(y) or len(n) < 2:
        raise InputError("per_ring_from_stacks: need at least two tests with matching rings and "
                         "values")
    s = np.ones_like(y) if se is None else np.asarray(se, float)
    if arrangement == "series":
        # 1/K_stack = n * (1/k): regress 1/K on n through the origin
        yy, ss = 1.0 / y, s / y**2
    elif arrangement == "parallel":
        yy, ss = y, s
    else:
        raise InputError(f"arrangement: expected 'series' or 'parallel', got {arrangement!r}")
    w = 1.0 / np.maximum(ss, 1e-300) ** 2 if se is not None else None
    res = (sm.WLS(yy, n[:, None], weights=w) if w is not None else sm.OLS(yy, n[:, None])).fit()
    b, sb = float(res.params[0]), float(res.bse[0])
    if arrangement == "series":
        return Combined(1.0 / b, sb / b**2, f"per ring from {len(n)} stack tests (series, "
                        "between-test scatter)")
    return Combined(b, sb, f"per ring from {len(n)} stack tests (parallel, between-test scatter)")


def predict_field_tool(spring_table: pd.DataFrame, rubber_table: pd.DataFrame | None = None,
                       n_springs=FIELD_SPRING_RINGS, n_rubbers=FIELD_RUBBER_RINGS,
                       stiffness_column="stiffness_kN_mm", damping_column="damping_Ns_mm",
                       rubber_arrangement="parallel") -> dict:
    """Stiffness and damping of the field tool from ring tests.

    Parameters
    ----------
    spring_table, rubber_table : pandas.DataFrame
        One row per test with ``rings`` and the value columns (e.g. from
        `damper.analysis.results_table`, filtered to one element kind).
    n_springs, n_rubbers : int
        Rings in the field tool (30 springs, 24 rubbers per DOMAIN.md). [-]
    stiffness_column, damping_column : str
        Columns used. [kN/mm], [N s/mm]
    rubber_arrangement : str
        How rubber rings combine: ``"parallel"`` (the thesis) or ``"series"``.

    Returns
    -------
    dict
        ``spring_ring_stiffness_kN_mm``, ``tool_stiffness_kN_mm``, ``tool_damping_Ns_mm``
        (each a `Combined` as a dict) and the arrangement used.

    Notes
    -----
    Tool: ``K_tool = k_ring / n_springs`` (series); rubber damping ``C_tool = n c_ring``
    (parallel) or ``c_ring / n`` (series), with the per-ring value from
    `per_ring_from_stacks` (damping per ring inferred with the same arrangement). The ring value
    is one estimate used for every ring, so its error propagates fully correlated.
    """
    out = {"rubber_arrangement": rubber_arrangement}
    k_ring = per_ring_from_stacks(spring_table["rings"], spring_table[stiffness_column],
                                  arrangement="series")
    out["spring_ring_stiffness_kN_mm"] = k_ring.to_dict()
    out["tool_stiffness_kN_mm"] = Combined(k_ring.value / n_springs, k_ring.se / n_springs,
                                           f"{n_springs} rings in series").to_dict()
    if spring_table is not None and damping_column in spring_table:
        c_ring = per_ring_from_stacks(spring_table["rings"], spring_table[damping_column],
                                      arrangement="series")
        out["spring_damping_Ns_mm"] = Combined(c_ring.value / n_springs, c_ring.se / n_springs,
                                               f"{n_springs} rings in series").to_dict()
    if rubber_table is not None and len(rubber_table):
        c_ring = per_ring_from_stacks(rubber_table["rings"], rubber_table[damping_column],
                                      arrangement=rubber_arrangement)
        factor = n_rubbers if rubber_arrangement == "parallel" else 1.0 / n_rubbers
        out["rubber_ring_damping_Ns_mm"] = c_ring.to_dict()
        out["tool_damping_Ns_mm"] = Combined(c_ring.value * factor, c_ring.se * factor,
                                             f"{n_rubbers} rings in {rubber_arrangement}").to_dict()
        kr = per_ring_from_stacks(rubber_table["rings"], rubber_table[stiffness_column],
                                  arrangement="series")
        out["rubber_stack_stiffness_kN_mm"] = Combined(kr.value / n_rubbers, kr.se / n_rubbers,
                                                       f"{n_rubbers} rings in series").to_dict()
    return out
