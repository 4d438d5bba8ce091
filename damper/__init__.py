"""damper: stiffness K and damping C of springs and rubbers from actuator tests.

Takes arrays or `labdata.records.ActuatorRecord` objects (never files) and returns result
objects with intervals and plain-language diagnostics:

- `damper.conditioning` -- uniform grid, drift removal, identical zero-phase filtering,
  velocity, skew and fixture-mass corrections, whole steady-state cycles;
- `damper.estimators` -- slope (thesis), energy ellipse, harmonic complex stiffness
  (ISO 4664-1 / ASTM D5992) and joint least squares (statsmodels), per cycle and per record;
- `damper.diagnostics` -- harmonic distortion, restoring-force surface, Coulomb friction,
  yield/friction force (rectangular loops), rig checks, estimator agreement, and dependence
  on amplitude/preload/frequency across records;
- `damper.analysis` -- the per-record pipeline (`analyze_record`, `analyze_arrays`,
  `results_table`) and the QC diagnostics (frequency vs metadata, cycle count, sampling,
  metadata estimated from the data);
- `damper.models` -- force laws fitted to the measured force (linear, Bingham, Dahl,
  Bouc-Wen, or ``auto``) with NRMSE, correlation and parameter intervals;
- `damper.stacks`, `damper.belleville` -- series/parallel stacks with uncertainty, the field
  tool, Almen-Laszlo disc springs;
- `damper.surfaces` -- the thesis 8-term response surface and any formula (statsmodels),
  `THESIS_K_SURFACE`, `THESIS_C_SURFACE`;
- `damper.figures` -- hysteresis loop, surface and residual figures;
- `damper.cli` -- ``bitrock damper analyze|surface``.
"""
from .analysis import RecordAnalysis, analyze_arrays, analyze_record, analyze_records, results_table
from .surfaces import THESIS_C_SURFACE, THESIS_K_SURFACE, fit_surface

__all__ = ["RecordAnalysis", "analyze_arrays", "analyze_record", "analyze_records",
           "results_table", "fit_surface", "THESIS_K_SURFACE", "THESIS_C_SURFACE"]
