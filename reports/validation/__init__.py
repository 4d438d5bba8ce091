"""Validation loop: model vs measured, residual, trace to a missing effect, add it, repeat.

- `reports.validation.rom` -- reduced-order bit-rock model (Detournay type) with effects
  as physics, a tool factor per setting or driven by the tool's measured K and C;
- `reports.validation.dem_surrogate` -- DEM sweep table -> surrogate depth-of-cut law with
  the seed scatter as uncertainty, mapped onto drill-off steps;
- `reports.validation.dem_model` -- the surrogate as a loop model (``--model dem``);
- `reports.validation.formula` -- any table with a statsmodels formula (damper surfaces);
- `reports.validation.candidates` -- the library of candidate effects;
- `reports.validation.residuals` -- structure tests on residuals (statsmodels);
- `reports.validation.crossval` -- grouped folds, held-out errors, bootstrap intervals;
- `reports.validation.loop` -- the iteration (`close_loop`, `loop_drilloff`, `loop_surface`);
- `reports.validation.tables` -- drill-off campaign -> step table;
- `reports.validation.study` -- virtual-lab campaigns and the detection study;
- `reports.validation.figures` -- residuals before/after, error bars.
"""
from .candidates import (Candidate, candidate_library, damper_candidates,  # noqa: F401
                         drilling_candidates)
from .formula import FormulaModel  # noqa: F401
from .dem_surrogate import (DemSurrogate, dem_step_predictions, fit_dem_surrogate,  # noqa: F401
                            read_dem_sweep)
from .loop import LoopResult, close_loop, loop_dem, loop_drilloff, loop_surface  # noqa: F401
from .residuals import residual_structure  # noqa: F401
from .rom import BitRockROM  # noqa: F401

__all__ = ["BitRockROM", "FormulaModel", "Candidate", "candidate_library", "drilling_candidates",
           "damper_candidates", "close_loop", "loop_drilloff", "loop_dem", "loop_surface",
           "LoopResult", "residual_structure", "DemSurrogate", "fit_dem_surrogate",
           "read_dem_sweep", "dem_step_predictions"]
