"""labdata: loaders, units, quality control and the virtual lab.

The foundation of bitrock: reads the lab's exports (actuator records,
drill-off logs, sieve results, AE hits) into typed records with canonical,
unit-suffixed columns, flags their quality and generates virtual campaigns
with known ground truth.
"""
from .errors import BitrockError, FormatError, InputError, QCError, UnitError  # noqa: F401

__version__ = "0.1.0"
