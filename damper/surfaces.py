"""Response surfaces of K and C over the test metadata (statsmodels formula API).

The thesis fitted ``K or C = a x^2y^2 + b x^2y + c xy^2 + d x^2 + e x + f y^2 + g y + h``
(x amplitude [mm], y frequency [Hz]) without uncertainty, goodness of fit or validation.
`fit_surface` fits the same 8-term polynomial (or any formula over the results table) with
statsmodels OLS and reports the coefficient table with 95 % intervals, R^2, adjusted R^2,
residuals and the leave-one-out (PRESS) prediction error, which exposes over-fitting of eight
terms on a few dozen points. `THESIS_K_SURFACE` and `THESIS_C_SURFACE` are the thesis's
published coefficients as reference surfaces to compare a fit with.

Note: the thesis K surface is negative over much of its own domain at 4.5 Hz (-53 kN/mm at
0.5 mm) and its C surface is negative near 7 Hz and 1-1.5 mm; `ReferenceSurface.grid` shows it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from labdata.errors import InputError

__all__ = ["ReferenceSurface", "SurfaceFit", "fit_surface", "poly8_formula", "THESIS_K_SURFACE",
           "THESIS_C_SURFACE", "POLY8_TERMS", "TARGETS"]

# letter -> (formula term in x, y; statsmodels parameter name)
POLY8_TERMS = {"a": "I(x**2 * y**2)", "b": "I(x**2 * y)", "c": "I(x * y**2)", "d": "I(x**2)",
               "e": "x", "f": "I(y**2)", "g": "y", "h": "Intercept"}
TARGETS = {"K": "stiffness_kN_mm", "C": "damping_Ns_mm"}


def poly8_formula(target="stiffness_kN_mm"):
    """The thesis 8-term polynomial as a statsmodels formula over columns ``x``, ``y``."""
    terms = [t for t in POLY8_TERMS.values() if t != "Intercept"]
    return f"{target} ~ " + " + ".join(terms)


@dataclass(frozen=True)
class ReferenceSurface:
    """A published 8-term surface.

    Attributes
    ----------
    name : str
    target : str
        Column it predicts (``stiffness_kN_mm`` or ``damping_Ns_mm``).
    coefficients : dict
        ``a`` .. ``h``.
    domain : dict
        ``amplitude_mm`` and ``frequency_hz`` ranges it was fitted over.
    source : str
    """

    name: str
    target: str
    coefficients: dict
    domain: dict
    source: str

    def evaluate(self, amplitude_mm, frequency_hz):
        """Surface value at amplitude x [mm] and frequency y [Hz] -> [target unit]."""
        x = np.asarray(amplitude_mm, float)
        y = np.asarray(frequency_hz, float)
        c = self.coefficients
        return (c["a"] * x**2 * y**2 + c["b"] * x**2 * y + c["c"] * x * y**2 + c["d"] * x**2
                + c["e"] * x + c["f"] * y**2 + c["g"] * y + c["h"])

    def grid(self, n_amplitude=4, n_frequency=None):
        """Values over the fitted domain (rows: frequency, columns: amplitude)."""
        xs = np.linspace(*self.domain["amplitude_mm"], n_amplitude)
        ys = np.array(self.domain["frequency_hz_levels"]) if n_frequency is None else \
            np.linspace(*self.domain["frequency_hz"], n_frequency)
        vals = self.evaluate(xs[None, :], ys[:, None])
        return pd.DataFrame(vals, index=pd.Index(ys, name="frequency_hz"),
                            columns=pd.Index(xs, name="amplitude_mm"))


_DOMAIN = {"amplitude_mm": (0.5, 2.0), "frequency_hz": (4.5, 19.0),
           "frequency_hz_levels": (4.5, 7.0, 14.0, 17.0, 19.0)}
_SOURCE = "thesis response surface (DOMAIN.md section 2); d is the x^2 coefficient"
THESIS_K_SURFACE = ReferenceSurface(
    "thesis K", "stiffness_kN_mm",
    dict(zip("abcdefgh", (0.432447315029147, -9.22104802687009, -0.187426797489446,
                          45.7521217849876, 10.5745028936596, -1.59593156133203,
                          43.8756755654609, -224.766174602997))), _DOMAIN, _SOURCE)
THESIS_C_SURFACE = ReferenceSurface(
    "thesis C", "damping_Ns_mm",
    dict(zip("abcdefgh", (0.0193532580888564, -1.45253457142365, 0.150070291132485,
                          40.4507306869378, -90.0960850988198, -0.703365538232218,
                          14.6353075356960, -3.95108387653934))), _DOMAIN, _SOURCE)


@dataclass
class SurfaceFit:
    """A fitted response surface.

    Attributes
    ----------
    formula : str
        statsmodels formula fitted.
    target : str
        Response column.
    results : statsmodels RegressionResults
        The fit (``summary()`` renders the full table).
    data : pandas.DataFrame
        The rows used.
    poly8 : bool
        Whether the formula is the thesis polynomial (coefficients get letters a-h).
    """

    formula: str
    target: str
    results: object
    data: pd.DataFrame
    poly8: bool = False
    _press: float = field(default=None, repr=False)

    @property
    def coefficients(self) -> pd.DataFrame:
        """Coefficient table: term, letter (poly8), estimate, se, 95 % CI, p-value."""
        res = self.results
        ci = res.conf_int(alpha=0.05)
        df = pd.DataFrame({"term": res.params.index, "estimate": res.params.values,
                           "se": res.bse.values, "ci_low": ci[0].values, "ci_high": ci[1].values,
                           "p_value": res.pvalues.values})
        if self.poly8:
            df.insert(1, "letter", [self._letters[t] for t in df["term"]])
        return df

    @property
    def _letters(self) -> dict:
        # the formula engine keeps the term order after the intercept: h, a, b, ..., g
        return dict(zip(self.results.params.index, "habcdefg"))

    @property
    def r_squared(self) -> float:
        return float(self.results.rsquared)

    @property
    def adj_r_squared(self) -> float:
        return float(self.results.rsquared_adj)

    @property
    def residuals(self) -> pd.DataFrame:
        """Observed, fitted, residual and leave-one-out (PRESS) residual per row."""
        res = self.results
        h = res.get_influence().hat_matrix_diag
        out = self.data.copy()
        out["fitted"] = res.fittedvalues.values
        out["residual"] = res.resid.values
        out["loo_residual"] = res.resid.values / (1 - h)
        out["leverage"] = h
        return out

    @property
    def press(self) -> float:
        """Predicted residual sum of squares ``sum (e_i / (1 - h_ii))^2``. [target unit^2]"""
        if self._press is None:
            self._press = float(np.sum(self.residuals["loo_residual"] ** 2))
        return self._press

    @property
    def rmse(self) -> float:
        """In-sample residual RMS. [target unit]"""
        return float(np.sqrt(np.mean(self.results.resid**2)))

    @property
    def loo_rmse(self) -> float:
        """Leave-one-out prediction RMS error ``sqrt(PRESS / n)``. [target unit]"""
        return float(np.sqrt(self.press / len(self.data)))

    @property
    def predicted_r_squared(self) -> float:
        """``1 - PRESS / SS_tot``: the cross-validated R^2."""
        y = self.data[self.target]
        return float(1 - self.press / np.sum((y - y.mean()) ** 2))

    def predict(self, frame, confidence=0.95) -> pd.DataFrame:
        """Predictions with confidence and prediction intervals for new rows."""
        pred = self.results.get_prediction(_with_xy(pd.DataFrame(frame)))
        sf = pred.summary_frame(alpha=1 - confidence)
        return sf.rename(columns={"mean": "predicted", "mean_ci_lower": "ci_low",
                                  "mean_ci_upper": "ci_high", "obs_ci_lower": "pi_low",
                                  "obs_ci_upper": "pi_high"})

    def compare(self, reference: ReferenceSurface) -> pd.DataFrame:
        """Fitted vs reference coefficients (poly8 fits only): does each interval hold the
        reference value?"""
        if not self.poly8:
            raise InputError("compare: only an 8-term polynomial fit has a-h coefficients")
        tab = self.coefficients.set_index("letter")
        rows = []
        for k in "abcdefgh":
            r = tab.loc[k]
            ref = reference.coefficients[k]
            rows.append({"letter": k, "term": r["term"], "estimate": r["estimate"],
                         "ci_low": r["ci_low"], "ci_high": r["ci_high"], "reference": ref,
                         "within_ci": bool(r["ci_low"] <= ref <= r["ci_high"]),
                         "z": (r["estimate"] - ref) / r["se"]})
        return pd.DataFrame(rows)

    def wald_test(self, reference: ReferenceSurface):
        """Joint F test that all eight coefficients equal the reference (statsmodels)."""
        if not self.poly8:
            raise InputError("wald_test: only an 8-term polynomial fit has a-h coefficients")
        names = list(self.results.params.index)
        r = np.eye(len(names))
        q = np.array([reference.coefficients[self._letters[n]] for n in names])
        return self.results.f_test((r, q))

    def summary(self) -> str:
        lines = [f"{self.target}: {self.formula}",
                 f"n = {len(self.data)}, R^2 = {self.r_squared:.4f}, adjusted R^2 = "
                 f"{self.adj_r_squared:.4f}, RMSE = {self.rmse:.4g}, leave-one-out RMSE = "
                 f"{self.loo_rmse:.4g}, predicted R^2 = {self.predicted_r_squared:.4f}",
                 self.coefficients.to_string(index=False)]
        if self.loo_rmse > 2 * self.rmse:
            lines.append("leave-one-out error is more than twice the in-sample error: the "
                         "surface over-fits these points")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"formula": self.formula, "target": self.target, "n": int(len(self.data)),
                "r_squared": self.r_squared, "adj_r_squared": self.adj_r_squared,
                "rmse": self.rmse, "loo_rmse": self.loo_rmse, "press": self.press,
                "predicted_r_squared": self.predicted_r_squared,
                "coefficients": self.coefficients.to_dict(orient="records")}


def _with_xy(df):
    df = df.copy()
    if "amplitude_mm" in df and "x" not in df:
        df["x"] = df["amplitude_mm"]
    if "frequency_hz" in df and "y" not in df:
        df["y"] = df["frequency_hz"]
    return df


def fit_surface(table: pd.DataFrame, target="K", formula=None, weights=None) -> SurfaceFit:
    """Fit a response surface to a results table.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per test (e.g. `damper.analysis.results_table`), with ``amplitude_mm``
        (measured) and ``frequency_hz``, and the target column. ``x`` and ``y`` are added as
        aliases of amplitude and frequency.
    target : str
        ``"K"``, ``"C"`` or a column name.
    formula : str, optional
        statsmodels formula; default the thesis 8-term polynomial. A formula without ``~``
        is taken as the right-hand side (``"x + y + temperature_c"``).
    weights : str or array, optional
        WLS weights (column name or array), e.g. ``1/se^2`` of the record estimates.

    Returns
    -------
    SurfaceFit

    Raises
    ------
    InputError
        Missing columns, too few rows for the terms, or a formula statsmodels rejects.
    """
    import statsmodels.formula.api as smf
    col = TARGETS.get(target, target)
    if col not in table.columns:
        raise InputError(f"fit_surface: target column {col!r} not in the table (columns: "
                         f"{', '.join(map(str, table.columns))})")
    data = _with_xy(table)
    poly8 = formula is None
    if formula is None:
        formula = poly8_formula(col)
    elif "~" not in formula:
        formula = f"{col} ~ {formula}"
    data = data.replace([np.inf, -np.inf], np.nan)
    try:
        model = smf.ols(formula, data=data, missing="drop")
    except Exception as exc:  # the formula engine raises several types for a bad formula
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"fit_surface: formula {formula!r} cannot be evaluated on the table: "
                         f"{first}") from None
    used = data.loc[model.data.row_labels]
    n_terms = model.exog.shape[1]
    if len(used) <= n_terms:
        raise InputError(f"fit_surface: {len(used)} usable rows for {n_terms} terms of "
                         f"{formula!r}; need more rows than terms")
    if weights is None:
        res = model.fit()
    else:
        w = used[weights] if isinstance(weights, str) else \
            pd.Series(np.asarray(weights, float), index=data.index).loc[used.index]
        res = smf.wls(formula, data=used, weights=np.asarray(w, float)).fit()
    return SurfaceFit(formula, col, res, used.reset_index(drop=True), poly8)
