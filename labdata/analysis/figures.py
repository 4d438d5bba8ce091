"""Figures of the drill-off and cuttings analyses (matplotlib `Figure` objects).

Each function builds a new figure with `matplotlib.figure.Figure` (no pyplot
state, so it is safe in scripts, servers and tests) and returns it; the
caller saves it (``fig.savefig(path)``) or embeds it in a report.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .cuttings import PSD, PSDFit
from .drilloff import DrillOffResult
from .vibration import vibration_spectrum

__all__ = ["depth_time_figure", "drilloff_curve_figure", "mse_figure", "spectra_figure",
           "vibration_figure", "psd_figure"]


def depth_time_figure(log, result: DrillOffResult):
    """Depth and WOB vs time with the detected steps and their fit windows.

    Parameters
    ----------
    log : DrillOffLog or pandas.DataFrame
        The analysed log (``time_s, depth_mm, wob_kN``).
    result : DrillOffResult
        From `labdata.analysis.drilloff.analyse_drilloff`.
    """
    df = getattr(log, "data", log)
    fig = Figure(figsize=(8, 5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(df["time_s"], df["depth_mm"], lw=0.8, color="0.3", label="depth")
    ax2.plot(df["time_s"], df["wob_kN"], lw=0.6, color="0.3")
    for _, r in result.steps.iterrows():
        for ax in (ax1, ax2):
            ax.axvspan(r["fit_start_s"], r["fit_end_s"], color="C0", alpha=0.15)
        sel = (df["time_s"] >= r["fit_start_s"]) & (df["time_s"] <= r["fit_end_s"])
        t = df["time_s"][sel].to_numpy()
        fit = result.fits[int(r["step"]) - 1]
        z = fit.results.params[0] + fit.rop_mm_s * (t - t.mean())
        ax1.plot(t, z, color="C1", lw=1.5)
        ax2.hlines(r["wob_kN"], r["fit_start_s"], r["fit_end_s"], color="C1", lw=1.5)
        ax1.annotate(f"{r['rop_m_per_h']:.3g} m/h", (t.mean(), z.mean()), fontsize=8,
                     xytext=(0, 8), textcoords="offset points", ha="center")
    ax1.set_ylabel("depth [mm]")
    ax2.set_ylabel("WOB [kN]")
    ax2.set_xlabel("time [s]")
    ax1.set_title(result.source, fontsize=9)
    return fig


def _by_setting(table):
    for comp, g in table.groupby("compliance", sort=True):
        yield comp, g.sort_values("wob_kN")


def drilloff_curve_figure(curves, normalised=True, founder=None):
    """ROP vs WOB per compliance setting, with the ROP intervals.

    Parameters
    ----------
    curves : pandas.DataFrame
        From `labdata.analysis.drilloff.drilloff_curves`.
    normalised : bool
        Plot ROP normalised to the rated rpm (the thesis's method).
    founder : dict of str to FounderResult, optional
        Founder points per setting, drawn as vertical lines.
    """
    pre = "rop_norm" if normalised else "rop"
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    for i, (comp, g) in enumerate(_by_setting(curves)):
        y = g[f"{pre}_m_per_h"].to_numpy()
        err = np.vstack([y - g[f"{pre}_ci_low_m_per_h"], g[f"{pre}_ci_high_m_per_h"] - y])
        ax.errorbar(g["wob_kN"], y, yerr=err, marker="o", capsize=3, label=comp, color=f"C{i}")
        if founder and comp in founder and founder[comp].detected:
            ax.axvline(founder[comp].founder_kN, color=f"C{i}", ls="--", lw=0.8)
    ax.set_xlabel("WOB [kN]")
    ax.set_ylabel(("normalised " if normalised else "") + "ROP [m/h]")
    ax.legend(title="compliance")
    return fig


def mse_figure(curves):
    """MSE vs WOB per compliance setting (the torque basis in the legend)."""
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    for i, (comp, g) in enumerate(_by_setting(curves)):
        y = g["mse_MPa"].to_numpy()
        err = np.vstack([y - g["mse_ci_low_MPa"], g["mse_ci_high_MPa"] - y])
        basis = ", ".join(sorted(set(g["mse_torque"])))
        ax.errorbar(g["wob_kN"], y, yerr=np.clip(err, 0, None), marker="s", capsize=3,
                    label=f"{comp} ({basis})", color=f"C{i}")
    ax.set_xlabel("WOB [kN]")
    ax.set_ylabel("MSE (Teale) [MPa]")
    ax.legend(fontsize=8)
    return fig


def spectra_figure(log, result: DrillOffResult, fmax_Hz=20.0):
    """Welch spectrum of the vibration channel for each step of a log."""
    df = getattr(log, "data", log)
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    for i, (_, r) in enumerate(result.steps.iterrows()):
        sel = (df["time_s"] >= r["fit_start_s"]) & (df["time_s"] <= r["fit_end_s"])
        f, p = vibration_spectrum(df["time_s"][sel], df["vibration_mm"][sel])
        keep = f <= fmax_Hz
        ax.semilogy(f[keep], p[keep], color=f"C{i}",
                    label=f"step {int(r['step'])}: {r['wob_kN']:.3g} kN, "
                          f"{r['vib_freq_Hz']:.2f} Hz")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD [mm$^2$/Hz]")
    ax.legend(fontsize=8)
    return fig


def vibration_figure(curves):
    """Dominant vibration amplitude vs WOB per setting (the working window)."""
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    for i, (comp, g) in enumerate(_by_setting(curves.dropna(subset=["vib_amplitude_mm"]))):
        ax.plot(g["wob_kN"], g["vib_amplitude_mm"], "o-", color=f"C{i}", label=comp)
    ax.set_xlabel("WOB [kN]")
    ax.set_ylabel("vibration amplitude [mm]")
    ax.legend(title="compliance")
    return fig


def psd_figure(psds, fits=None):
    """Percent passing vs size (log axis) of several samples, with fitted laws.

    Parameters
    ----------
    psds : sequence of PSD
        Gradations.
    fits : sequence of PSDFit or None, optional
        One fit per sample (or None) drawn as a line.

    Notes
    -----
    The fitted laws are drawn over the sizes of the samples (a decade around them);
    a percent-passing record's pan has no size and is not drawn.
    """
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    fits = list(fits) if fits is not None else [None] * len(psds)
    sizes = np.concatenate([np.asarray((p.table if isinstance(p, PSD) else p)["size_um"],
                                       dtype=float) for p in psds]) if len(psds) else []
    sizes = np.asarray(sizes)[np.isfinite(sizes) & (np.asarray(sizes) > 0)]
    lo, hi = (sizes.min(), sizes.max()) if sizes.size else (10.0, 4000.0)
    for i, (psd, fit) in enumerate(zip(psds, fits)):
        t = psd.table if isinstance(psd, PSD) else psd
        name = psd.name if isinstance(psd, PSD) else f"sample {i + 1}"
        ax.semilogx(t["size_um"], t["passing_pct"], "o", color=f"C{i % 10}", label=name)
        if isinstance(fit, PSDFit):
            x = np.logspace(np.log10(lo) - 0.3, np.log10(hi) + 0.3, 200)
            ax.semilogx(x, 100 * fit.cdf(x), "-", color=f"C{i % 10}", lw=0.8)
    ax.set_xlabel("size [µm]")
    ax.set_ylabel("passing [%]")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7)
    return fig
