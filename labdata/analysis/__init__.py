"""Analysis of the lab's measured drill-off logs and sieve results.

- `labdata.analysis.steps` -- constant-WOB step detection (PELT change points);
- `labdata.analysis.drilloff` -- per-step ROP with intervals, normalised ROP, depth of
  cut, torque and MSE; drill-off curves and the founder point;
- `labdata.analysis.mse` -- Teale's MSE and the Pessier-Fear torque (SI and field units);
- `labdata.analysis.vibration` -- Welch spectra, dominant frequency and amplitude;
- `labdata.analysis.cuttings` -- percent passing (ASTM D6913), D-values, Cu, Cc,
  distribution fits and comparisons between samples;
- `labdata.analysis.figures` -- matplotlib figures for the reports.

These functions take records or arrays; they never open files (the CLI in
`labdata.analysis_cli` reads files with `labdata.io`).
"""
__all__ = ["DrillOffResult", "FounderResult", "RopFit", "analyse_drilloff", "drilloff_curves",
           "fit_rop", "founder_point", "pessier_fear_torque", "teale_mse", "teale_mse_field",
           "detect_steps", "dominant_vibration", "vibration_spectrum"]

from .drilloff import (DrillOffResult, FounderResult, RopFit, analyse_drilloff,  # noqa: F401
                       drilloff_curves, fit_rop, founder_point)
from .mse import pessier_fear_torque, teale_mse, teale_mse_field  # noqa: F401
from .steps import detect_steps  # noqa: F401
from .vibration import dominant_vibration, vibration_spectrum  # noqa: F401
