"""One writer per record kind, choosing the format by the output suffix.

``units`` maps a quantity to the unit to write it in (``{"wob": "kg", "depth": "mm"}``),
so a file can look like a real lab export; the readers convert back.
"""
from __future__ import annotations

from pathlib import PurePath

from ..errors import InputError
from .excel import write_sieve_xlsx
from .las import write_las
from .lvm import write_lvm
from .miniseed import write_ae
from .tdms import write_tdms
from .textformat import write_text

__all__ = ["write_actuator", "write_drilloff", "write_sieve", "write_ae"]


def _sfx(path, allowed, what):
    s = PurePath(str(path)).suffix.lower()
    if s not in allowed:
        raise InputError(f"{what}: cannot write {str(path)!r}: suffix {s or '(none)'!r} not in "
                         f"{', '.join(allowed)}")
    return s


def _kind(record, kind, what):
    if getattr(record, "kind", None) != kind:
        raise InputError(f"{what}: expected a {kind} record, got {type(record).__name__}")


def write_actuator(record, path, units=None):
    """Write an `ActuatorRecord` as text (.csv/.txt), LVM (.lvm) or TDMS (.tdms)."""
    _kind(record, "actuator", "write_actuator")
    s = _sfx(path, (".csv", ".txt", ".lvm", ".tdms"), "write_actuator")
    if s == ".lvm":
        return write_lvm(record, path, units)
    if s == ".tdms":
        return write_tdms(record, path, units)
    return write_text(record, path, units)


def write_drilloff(record, path, units=None):
    """Write a `DrillOffLog` as text (.csv/.txt) or LAS 2.0 (.las)."""
    _kind(record, "drilloff", "write_drilloff")
    s = _sfx(path, (".csv", ".txt", ".las"), "write_drilloff")
    if s == ".las":
        return write_las(record, path, units)
    return write_text(record, path, units)


def write_sieve(record, path, units=None):
    """Write a `SieveResult` as text (.csv/.txt) or an Excel workbook (.xlsx)."""
    _kind(record, "sieve", "write_sieve")
    s = _sfx(path, (".csv", ".txt", ".xlsx"), "write_sieve")
    if s == ".xlsx":
        return write_sieve_xlsx(record, path, units)
    return write_text(record, path, units)


