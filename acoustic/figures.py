"""Figures: a record with its picks, its spectrogram, and energy against ROP.

Each function draws on a new (or given) matplotlib Axes and returns the
Figure; nothing is shown or saved here.
"""
from __future__ import annotations

import numpy as np

__all__ = ["plot_waveform_with_picks", "plot_spectrogram", "plot_energy_vs_rop"]


def _axes(ax, figsize=(8, 3.5)):
    import matplotlib.pyplot as plt
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
        return fig, ax
    return ax.figure, ax


def plot_waveform_with_picks(trace, hits=None, threshold_v=None, ax=None):
    """One AE record with its hits' onsets (AIC), first crossings and ends.

    Parameters
    ----------
    trace : obspy.Trace
        The record (conditioned or raw). [V]
    hits : pandas.DataFrame, optional
        Its hits from `acoustic.analysis.AERunResult.hits` (``start_sample``,
        ``end_sample``, ``onset_sample``: indices in the record).
    threshold_v : float, optional
        Threshold to draw (plus and minus). [V]
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    fs = float(trace.stats.sampling_rate)
    t_us = np.arange(trace.stats.npts) / fs * 1e6
    ax.plot(t_us, trace.data, lw=0.5, color="0.2")
    if threshold_v:
        for s in (1, -1):
            ax.axhline(s * threshold_v, color="tab:orange", lw=0.8, ls="--")
    if hits is not None and len(hits):
        for _, h in hits.iterrows():
            ax.axvline(h["start_sample"] / fs * 1e6, color="tab:blue", lw=0.8)
            ax.axvline(h["end_sample"] / fs * 1e6, color="tab:blue", lw=0.8, ls=":")
            if "onset_sample" in h:
                ax.axvline(h["onset_sample"] / fs * 1e6, color="tab:red", lw=1.0)
    ax.set_xlabel("time in record [us]")
    ax.set_ylabel("signal [V]")
    ax.set_title(f"{trace.id}  (blue: first/last crossing, red: AIC onset)")
    return fig


def plot_spectrogram(trace, ax=None, nperseg=512, fmax_hz=2e6):
    """Spectrogram of one record (check the band before trusting it).

    Parameters
    ----------
    trace : obspy.Trace
        The record. [V]
    ax : matplotlib.axes.Axes, optional
    nperseg : int
        Segment length. [samples]
    fmax_hz : float
        Highest frequency shown. [Hz]

    Returns
    -------
    matplotlib.figure.Figure
    """
    import scipy.signal
    fig, ax = _axes(ax)
    fs = float(trace.stats.sampling_rate)
    f, t, s = scipy.signal.spectrogram(np.asarray(trace.data, float), fs, nperseg=nperseg,
                                       noverlap=nperseg // 2)
    keep = f <= fmax_hz
    ax.pcolormesh(t * 1e6, f[keep] / 1e3, 10 * np.log10(s[keep] + 1e-30), shading="auto")
    ax.set_xlabel("time in record [us]")
    ax.set_ylabel("frequency [kHz]")
    ax.set_title(f"{trace.id} spectrogram [dB re 1 V^2/Hz]")
    return fig


def plot_energy_vs_rop(table, ax=None):
    """Mean event energy against ROP, one colour per compliance setting.

    Parameters
    ----------
    table : pandas.DataFrame
        Joined runs (`acoustic.drilling.join_drilloff`): ``rop_m_per_h``,
        ``mean_energy_V2s``, optionally ``compliance``.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax, (5, 4))
    groups = table.groupby("compliance") if "compliance" in table else [("all", table)]
    for name, g in groups:
        ax.plot(g["rop_m_per_h"], g["mean_energy_V2s"], "o", label=str(name))
    ax.set_xlabel("ROP [m/h]")
    ax.set_ylabel("mean event energy [V$^2$ s]")
    ax.set_yscale("log")
    ax.legend(title="compliance")
    return fig
