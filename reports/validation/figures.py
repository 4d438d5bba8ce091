"""Figures of the validation loop for the reports (matplotlib, no pyplot state kept).

- `plot_residuals_before_after`: held-out residuals of the initial and the final
  model against a variable (default the run order);
- `plot_error_bars`: held-out RMSE, MAE and max error of each iteration with
  their bootstrap intervals;
- `plot_measured_vs_predicted`: measured against held-out predicted values,
  initial and final model.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from labdata.errors import InputError

__all__ = ["plot_residuals_before_after", "plot_error_bars", "plot_measured_vs_predicted"]


def plot_residuals_before_after(result, table, variable=None) -> Figure:
    """Held-out residuals (target units) before and after the loop.

    Parameters
    ----------
    result : LoopResult
        From `reports.validation.loop.close_loop`.
    table : pandas.DataFrame
        The table the loop ran on (rows in the same order).
    variable : str, optional
        Column for the x axis; default ``run_order`` if present, else the row index.
    """
    if len(table) != len(result.y):
        raise InputError(f"plot_residuals_before_after: table has {len(table)} rows, the "
                         f"loop ran on {len(result.y)}")
    if variable is None:
        variable = "run_order" if "run_order" in table.columns else None
    if variable is not None and variable not in table.columns:
        raise InputError(f"variable {variable!r} not in the table")
    x = table[variable].to_numpy(float) if variable else np.arange(len(table))
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(x, result.y - result.cv_pred_initial, "o", mfc="none", label="initial model")
    ax.plot(x, result.y - result.cv_pred_final, "s", label="after: " +
            (", ".join(result.found) or "no effect added"))
    ax.set_xlabel(variable or "row")
    ax.set_ylabel(f"held-out residual ({result.target})")
    ax.legend(frameon=False)
    return fig


def plot_error_bars(result) -> Figure:
    """Held-out RMSE, MAE and max error per step of the loop, with bootstrap intervals."""
    steps = [("initial", result.error_initial)] + [
        (it.effect, it.error_after) for it in result.iterations if it.effect is not None]
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    xs = np.arange(len(steps))
    for j, (name, attr) in enumerate((("RMSE", "rmse"), ("MAE", "mae"), ("max", "max"))):
        v = np.array([getattr(e, attr) for _, e in steps])
        ci = np.array([getattr(e, attr + "_ci") for _, e in steps])
        ax.errorbar(xs + (j - 1) * 0.15, v, yerr=[v - ci[:, 0], ci[:, 1] - v], fmt="o",
                    capsize=3, label=name)
    ax.set_xticks(xs, [s for s, _ in steps], rotation=20)
    ax.set_ylabel(f"held-out error ({result.target})")
    ax.legend(frameon=False)
    return fig


def plot_measured_vs_predicted(result) -> Figure:
    """Measured vs held-out predicted, initial and final model, with the 1:1 line."""
    fig = Figure(figsize=(4.5, 4.5))
    ax = fig.add_subplot()
    lo = float(np.nanmin([result.y.min(), result.cv_pred_initial.min(),
                          result.cv_pred_final.min()]))
    hi = float(np.nanmax([result.y.max(), result.cv_pred_initial.max(),
                          result.cv_pred_final.max()]))
    ax.plot([lo, hi], [lo, hi], color="0.6", lw=0.8)
    ax.plot(result.cv_pred_initial, result.y, "o", mfc="none", label="initial")
    ax.plot(result.cv_pred_final, result.y, "s", label="final")
    ax.set_xlabel(f"held-out predicted {result.target}")
    ax.set_ylabel(f"measured {result.target}")
    ax.legend(frameon=False)
    return fig
