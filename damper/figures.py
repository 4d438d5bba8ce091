"""Figures for reports: hysteresis loop, response surface and surface residuals.

Each function returns a `matplotlib.figure.Figure` built without pyplot (no global state, no
display needed); save it with ``fig.savefig(path)``.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["hysteresis_figure", "surface_figure", "residual_figure"]


def hysteresis_figure(analysis, max_cycles=5) -> Figure:
    """Force-displacement loops of a record with the harmonic fit's ellipse.

    Parameters
    ----------
    analysis : damper.analysis.RecordAnalysis
        Analysed record.
    max_cycles : int
        Kept cycles drawn (the last ones). [-]
    """
    cond = analysis.conditioned
    fig = Figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot()
    for a, b in cond.cycles[-max_cycles:]:
        ax.plot(cond.displacement_mm[a:b + 1], cond.force_kN[a:b + 1], lw=0.8, color="0.4")
    h = analysis.estimates.get("harmonic")
    if h is not None:
        th = np.linspace(0, 2 * np.pi, 361)
        x = cond.amplitude_mm * np.cos(th)
        v = -cond.amplitude_mm * cond.omega * np.sin(th)
        f = h.stiffness_kN_mm * x + 1e-3 * h.damping_Ns_mm * v
        ax.plot(x, f, color="C1", lw=1.5,
                label=f"harmonic fit: K' = {h.stiffness_kN_mm:.4g} kN/mm, "
                      f"C = {h.damping_Ns_mm:.4g} N s/mm")
        ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel("displacement (mean removed) [mm]")
    ax.set_ylabel("force (mean removed) [kN]")
    ax.set_title(f"{analysis.name}: {cond.frequency_hz:.3g} Hz, {cond.amplitude_mm:.3g} mm")
    ax.grid(True, lw=0.3)
    return fig


def surface_figure(surface, data=None, amplitude_mm=(0.5, 2.0), frequency_hz=(4.5, 19.0),
                   n=41) -> Figure:
    """Contour map of a fitted (`SurfaceFit`) or reference (`ReferenceSurface`) surface.

    Parameters
    ----------
    surface : SurfaceFit or ReferenceSurface
        Surface to draw.
    data : pandas.DataFrame, optional
        Test points to overlay (``amplitude_mm``, ``frequency_hz``).
    amplitude_mm, frequency_hz : tuple of float
        Ranges drawn. [mm], [Hz]
    n : int
        Grid points per axis. [-]
    """
    import pandas as pd
    xs = np.linspace(*amplitude_mm, n)
    ys = np.linspace(*frequency_hz, n)
    gx, gy = np.meshgrid(xs, ys)
    if hasattr(surface, "evaluate"):
        z = surface.evaluate(gx, gy)
        title, target = surface.name, surface.target
    else:
        frame = pd.DataFrame({"amplitude_mm": gx.ravel(), "frequency_hz": gy.ravel()})
        z = surface.predict(frame)["predicted"].to_numpy().reshape(gx.shape)
        title, target = f"fit: {surface.formula}", surface.target
        if data is None:
            data = surface.data
    fig = Figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot()
    cs = ax.contourf(gx, gy, z, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label=target)
    if data is not None and {"amplitude_mm", "frequency_hz"} <= set(data.columns):
        ax.plot(data["amplitude_mm"], data["frequency_hz"], "k.", ms=4, label="tests")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("amplitude x [mm]")
    ax.set_ylabel("frequency y [Hz]")
    ax.set_title(title, fontsize=9)
    return fig


def residual_figure(fit) -> Figure:
    """Residuals and leave-one-out residuals of a `SurfaceFit` against fitted values."""
    r = fit.residuals
    fig = Figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot()
    ax.axhline(0, color="0.5", lw=0.8)
    ax.plot(r["fitted"], r["residual"], "o", ms=4, label="residual")
    ax.plot(r["fitted"], r["loo_residual"], "x", ms=5, label="leave-one-out residual")
    ax.set_xlabel(f"fitted {fit.target}")
    ax.set_ylabel(f"residual {fit.target}")
    ax.set_title(f"R^2 {fit.r_squared:.3f}, LOO RMSE {fit.loo_rmse:.3g}", fontsize=9)
    ax.legend(fontsize=8)
    return fig
