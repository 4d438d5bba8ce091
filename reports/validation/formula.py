"""Formula models: any table, a target column and a statsmodels formula.

`FormulaModel` wraps ``statsmodels.formula.api.ols`` so that the loop can treat a
response surface (the thesis's 8-term K or C polynomial, `damper.surfaces`) or
any fitted relation like the bit-rock ROM: fit, predict, residuals, nested
extension by one more term. An effect added to a formula model is a term of
the formula (for example a preload term in a damper surface), or a group effect
of a categorical column (``group:<col>``: sum-to-zero offsets, one per level but
the last, coded from the rows the model is fitted on; a level absent there
predicts no offset, so a held-out batch is never predicted from its own rows).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from labdata.errors import InputError

__all__ = ["FormulaModel", "FormulaFit", "POLY8_RHS", "named_formula"]

POLY8_RHS = ("I(x**2 * y**2) + I(x**2 * y) + I(x * y**2) + I(x**2) + x + I(y**2) + y")


def named_formula(name, target):
    """Right-hand side of a named model (``poly8``: the thesis 8-term surface)."""
    if name == "poly8":
        try:  # prefer the damper package's definition when it exists
            from damper.surfaces import poly8_formula
            return poly8_formula(target).split("~", 1)[1].strip()
        except ImportError:  # pragma: no cover - damper is part of the suite
            return POLY8_RHS
    raise InputError(f"model {name!r}: unknown named formula model; known: poly8")


def _with_xy(table):
    t = table.copy()
    if "amplitude_mm" in t.columns and "x" not in t.columns:
        t["x"] = t["amplitude_mm"]
    if "frequency_hz" in t.columns and "y" not in t.columns:
        t["y"] = t["frequency_hz"]
    return t


@dataclass(frozen=True)
class FormulaModel:
    """A target column explained by a statsmodels formula right-hand side.

    Parameters
    ----------
    target : str
        Column to explain (units as in the table).
    rhs : str
        Right-hand side of the formula (``"x + y"``, ``POLY8_RHS``).
    terms : tuple of str
        Terms added by the loop (kept separately to report them).
    log : bool
        Fit log(target) (multiplicative effects); predictions are back-transformed.
    """

    target: str
    rhs: str
    terms: tuple = ()
    log: bool = False
    groups: tuple = ()

    name = "formula"

    @property
    def transform(self):
        return "log" if self.log else "identity"

    @property
    def formula(self) -> str:
        lhs = f"np.log({self.target})" if self.log else self.target
        return f"{lhs} ~ " + " + ".join([self.rhs, *self.terms])

    def with_effect(self, term):
        """A copy with one more formula term (``generic:<col>`` adds the column,
        ``group:<col>`` a group effect of a categorical column)."""
        if term.startswith("group:"):
            return replace(self, groups=self.groups + (term.split(":", 1)[1],))
        if term.startswith("generic:"):
            term = term.split(":", 1)[1]
        return replace(self, terms=self.terms + (term,))

    def used_columns(self) -> set:
        import patsy
        cols = {self.target}
        try:
            desc = patsy.ModelDesc.from_formula(self.formula)
        except Exception:  # noqa: BLE001 - reported when fitting
            return cols
        for side in (desc.lhs_termlist, desc.rhs_termlist):
            for term in side:
                for f in term.factors:
                    cols.update(_names_in(f.name()))
        if {"x", "y"} & cols:
            cols.update({"amplitude_mm", "frequency_hz"})
        return cols | set(self.groups)

    def describe(self) -> list[str]:
        return [self.formula] + [f"group offsets by {g} (sum to zero)" for g in self.groups]

    def _design(self, table, return_type):
        """``(data, y, X)``: the table with x, y added and infinities as missing, and
        patsy's response and design for the formula (an InputError if it cannot be
        evaluated)."""
        import patsy
        data = _with_xy(table).replace([np.inf, -np.inf], np.nan)
        try:
            y, x = patsy.dmatrices(self.formula, data, return_type=return_type,
                                   NA_action="raise")
        except Exception as exc:  # patsy raises several types
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise InputError(f"formula {self.formula!r} cannot be evaluated on the table: "
                             f"{first}") from None
        return data, y, x

    def cv_predict(self, table, folds, start=None):
        """Held-out predictions over ``folds``: the design matrix is built once and
        each fold is an ordinary least-squares solve (the same numbers as refitting
        the formula, for the stateless terms of a response surface)."""
        if self.groups:  # the group coding follows each fold's training rows
            from .crossval import cv_predict as refit_predict
            return refit_predict(_Refit(self), table, folds)
        _, yv, xm = self._design(table, "matrix")
        yv = np.asarray(yv, float).ravel()
        xm = np.asarray(xm, float)
        pred = np.full(len(yv), np.nan)
        allrows = np.arange(len(yv))
        for test in folds:
            train = np.setdiff1d(allrows, test)
            beta = np.linalg.lstsq(xm[train], yv[train], rcond=None)[0]
            pred[test] = xm[test] @ beta
        return np.exp(pred) if self.log else pred

    def fit(self, table) -> "FormulaFit":
        """OLS fit of the formula on the table.

        Raises
        ------
        InputError
            Missing target, a formula patsy cannot evaluate, or too few rows.
        """
        import statsmodels.formula.api as smf
        if self.target not in table.columns:
            raise InputError(f"target column {self.target!r} not in the table (columns: "
                             f"{', '.join(map(str, table.columns))})")
        data, y, design = self._design(table, "dataframe")
        if len(y) <= design.shape[1]:
            raise InputError(f"formula {self.formula!r}: {len(y)} rows for "
                             f"{design.shape[1]} terms; need more rows than terms")
        if self.groups:
            return _fit_with_groups(self, data, y, design)
        res = smf.ols(self.formula, data=data).fit()
        _warn_if_rank_deficient(res, self.formula)
        return FormulaFit(model=self, results=res, n=int(res.nobs))


@dataclass(frozen=True)
class _Refit:
    """A formula model seen by `reports.validation.crossval.cv_predict` without its own
    ``cv_predict`` (fold by fold refits)."""

    model: FormulaModel

    def fit(self, table):
        return self.model.fit(table)


def _group_columns(table, groups, levels):
    """Sum-to-zero columns of the group effects for ``levels`` (per group: the levels
    of the fitted rows); a level not among them gets a row of zeros."""
    from .rom import group_labels
    cols, names = [], []
    for g in groups:
        lab = group_labels(table[g])
        lv = levels[g]
        for j, level in enumerate(lv[:-1]):
            cols.append((lab == level).astype(float) - (lab == lv[-1]).astype(float))
            names.append(f"group[{g}={level}]")
    return (np.column_stack(cols) if cols else np.zeros((len(table), 0))), names


def _fit_with_groups(model, data, y, design):
    import statsmodels.api as sm

    from .rom import group_labels, group_levels
    for g in model.groups:
        if g not in data.columns:
            raise InputError(f"group effect: the table has no {g!r} column")
    levels = {g: group_levels(group_labels(data[g])) for g in model.groups}
    gx, gnames = _group_columns(data, model.groups, levels)
    x = np.column_stack([np.asarray(design, float), gx])
    names = list(design.columns) + gnames
    if len(y) <= x.shape[1]:
        raise InputError(f"formula {model.formula!r} with group effects: {len(y)} rows for "
                         f"{x.shape[1]} terms; need more rows than terms")
    import pandas as pd
    res = sm.OLS(np.asarray(y, float).ravel(), pd.DataFrame(x, columns=names)).fit()
    _warn_if_rank_deficient(res, model.formula)
    return FormulaFit(model=model, results=res, n=int(res.nobs),
                      design_info=design.design_info, levels=levels)


def _warn_if_rank_deficient(res, formula):
    """Warn (a `UserWarning` the loop translates) when an OLS design is rank-deficient:
    statsmodels warns of it itself only from 0.15 on, so the check is made here."""
    k = int(res.model.exog.shape[1])
    rank = int(getattr(res.model, "rank", k))
    if rank < k:
        import warnings
        warnings.warn(f"formula {formula!r}: the design matrix is rank-deficient (rank {rank} "
                      f"of {k} columns)", UserWarning, stacklevel=3)


def _names_in(expr):
    import re
    return set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", expr)) - {"I", "np", "log", "exp", "C"}


@dataclass
class FormulaFit:
    """A fitted formula model (statsmodels results in ``results``)."""

    model: FormulaModel
    results: object
    n: int
    design_info: object = None
    levels: dict = None

    @property
    def n_free(self) -> int:
        return int(self.results.df_model) + 1

    @property
    def resid(self) -> np.ndarray:
        return np.asarray(self.results.resid, dtype=float)

    @property
    def rss(self) -> float:
        return float(self.results.ssr)

    @property
    def params(self) -> dict:
        return {k: float(v) for k, v in self.results.params.items()}

    def predict(self, table) -> np.ndarray:
        """Predicted target for the rows of ``table`` (target units)."""
        if self.model.groups:
            import patsy
            data = _with_xy(table)
            (x,) = patsy.build_design_matrices([self.design_info], data, NA_action="raise")
            gx, _ = _group_columns(data, self.model.groups, self.levels)
            p = np.column_stack([np.asarray(x, float), gx]) @ \
                np.asarray(self.results.params, float)
            return np.exp(p) if self.model.log else p
        p = np.asarray(self.results.predict(_with_xy(table)), dtype=float)
        return np.exp(p) if self.model.log else p

    def interval(self, name, confidence=0.95):
        """(estimate, low, high) of one coefficient."""
        ci = self.results.conf_int(alpha=1 - confidence)
        key = name if name in ci.index else _match(name, ci.index)
        return (float(self.results.params[key]), float(ci.loc[key, 0]), float(ci.loc[key, 1]))


def _match(term, index):
    for k in index:
        if k.replace(" ", "") == term.replace(" ", ""):
            return k
    raise InputError(f"term {term!r} not among the fitted coefficients {list(index)}")

