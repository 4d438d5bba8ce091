"""acoustic: AE hits, events, event rates and energies with obspy.

Analyses AE records (obspy Streams of triggered or continuous records, as
`labdata.io.read_ae` returns them) and never opens files. The main entry point
is `analyse_run` (one run -> `AERunResult`: hit table, event table, summary,
QC flags); the steps are usable on their own:

- `acoustic.stack` -- Stream -> 2-D array with exact run-relative ns times, input checks;
- `acoustic.conditioning` -- detrend, zero-phase band-pass (obspy's, vectorised), gain,
  noise floor, band check;
- `acoustic.hits` -- threshold hits (ASTM E1316 HDT/PDT/HLT), obspy STA/LTA triggers;
- `acoustic.picking` -- Maeda's AIC onset picker;
- `acoustic.features` -- amplitude, dB_AE, duration, rise time, counts, energy, MARSE,
  RA, average and peak frequency, signal strength;
- `acoustic.events` -- coincidence across sensors, event rates (censoring);
- `acoustic.bvalue` -- Aki-Utsu b-value (M = dB_AE / 20);
- `acoustic.drilling` -- join to drill-off runs, statsmodels regressions;
- `acoustic.figures` -- waveform with picks, spectrogram, energy vs ROP.
"""
from .analysis import AEConfig, AERunResult, analyse_run, summary_table  # noqa: F401
from .bvalue import aki_utsu_bvalue  # noqa: F401
from .drilling import fit_ae_vs_drilling, join_drilloff  # noqa: F401

__all__ = ["AEConfig", "AERunResult", "analyse_run", "summary_table", "aki_utsu_bvalue",
           "fit_ae_vs_drilling", "join_drilloff"]
