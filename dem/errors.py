"""The one exception of the ``dem`` package.

``dem`` imports no sibling package, so it cannot use ``labdata.errors``; the
``bitrock`` CLI treats `DemError` like any other user error (one line, exit 2).
"""
from __future__ import annotations

__all__ = ["DemError"]


class DemError(ValueError):
    """Bad input to the DEM engine (argument named in the message), or a run
    that became numerically unstable (step, particle and time step named)."""
