"""Column names and metadata keys: recognising ``<quantity>_<unit>`` and converting to canonical.

A name is recognised when it starts with a quantity of `labdata.nomenclature.QUANTITIES`
(longest match first, case-insensitive) followed by ``_`` and a unit of that quantity's
dimension (``force_lbf``, ``depth_in``, ``wob_kg`` = kgf). Recognised columns are
converted to the canonical unit and renamed (``force_lbf`` -> ``force_kN``); this holds
for extra quantities too (``temperature_F`` -> ``temperature_C``).

The record kind's own quantities (``force`` for an actuator record, ``wob`` for a
drill-off log ...) are strict: a name that starts with one of them but whose suffix is
not a unit of the right dimension (``force_lbs``, ``wob_mm``, bare ``depth``) is refused,
because guessing its unit would give a silently wrong number. Any other name
(``strain_gauge``, ``note``, ``load_cell_temp_C``) is an extra column, kept as read.
A metadata key is an extra key too when its value is text and its suffix is not a unit
(``preload_note: preload is the band tension``, `parse_meta_key`).
"""
from __future__ import annotations

import re

from ..errors import UnitError
from ..nomenclature import ACTUATOR_META, DRILLOFF_META, QUANTITIES, SIEVE_META, Quantity
from ..units import Unit, get_unit, resolve_unit, units_of

__all__ = ["CHANNEL_ALIASES", "channel_quantity", "KIND_QUANTITIES", "KIND_META", "parse_name",
           "parse_meta_key", "canonical_meta_key",
           "output_column", "output_meta_key", "check_units_map"]

# The quantities that make up each kind's canonical columns: strict names.
KIND_QUANTITIES = {
    "actuator": ("time", "displacement", "force", "velocity"),
    "drilloff": ("time", "depth", "wob", "rpm", "torque", "vibration", "bhp", "flow", "rop",
                 "spp"),
    "sieve": ("aperture", "retained"),
    "ae": (),
}
KIND_META = {"actuator": ACTUATOR_META, "drilloff": DRILLOFF_META, "sieve": SIEVE_META,
             "ae": {}}

_BY_LENGTH = sorted(QUANTITIES, key=len, reverse=True)

# Plain DAQ channel names (LabVIEW, NI) -> quantity, used when the unit comes separately
# (LVM Y_Unit_Label, TDMS unit_string).
CHANNEL_ALIASES = {
    "load": "force", "load_cell": "force", "loadcell": "force", "force": "force",
    "position": "displacement", "stroke": "displacement", "lvdt": "displacement",
    "disp": "displacement", "displacement": "displacement", "time": "time",
    "vel": "velocity", "velocity": "velocity", "speed": "velocity",
}


def channel_quantity(name: str) -> str:
    """Quantity name of a plain channel name (``"Load Cell"`` -> ``"force"``); other
    names are lower-cased with non-word runs as ``_``."""
    base = re.sub(r"\W+", "_", name.strip().lower()).strip("_")
    return CHANNEL_ALIASES.get(base, base)


def parse_name(name: str, strict=(), where: str = "") -> tuple[Quantity | None, Unit | None]:
    """Quantity and unit named by ``name``, or ``(None, None)`` for an extra name.

    Parameters
    ----------
    name : str
        Column name or metadata key (``force_lbf``, ``preload_kn``, ``rpm``).
    strict : collection of str
        Quantity names whose columns must carry a valid unit.
    where : str
        Context for error messages (file and column).

    Raises
    ------
    UnitError
        For a strict quantity with a missing, unknown or wrong-dimension unit.
    """
    low = name.lower()
    for qn in _BY_LENGTH:
        q = QUANTITIES[qn]
        if low == qn:
            if q.name == q.unit:  # "rpm" is its own unit
                return q, get_unit(q.unit)
            if qn in strict:
                raise UnitError(f"{where}: {name!r} has no unit suffix; write e.g. "
                                f"{q.column!r} (units of {q.dimension}: "
                                f"{', '.join(units_of(q.dimension))})")
            return None, None
        if low.startswith(qn + "_"):
            rest = name[len(qn) + 1:]
            try:
                return q, resolve_unit(rest, q.dimension)
            except UnitError as exc:
                if qn in strict:
                    raise UnitError(f"{where}: {exc}") from None
                # a longer extra name such as "mass_flow_x": keep looking, else extra
                continue
    return None, None


_LEADING_NUMBER = re.compile(r"\s*[+-]?(?:\d|\.\d|nan\b|inf)", re.IGNORECASE)


def parse_meta_key(key: str, value, strict=(), where: str = ""):
    """`parse_name` for a metadata key, given its value.

    A key whose value is text and whose suffix is not a unit (``preload_note: preload
    is the band tension``) is an extra key: ``(None, None)``, kept as text. A number,
    or text that starts with one (``preload_lbs: 12``, ``preload_lbs: 12 lb``), under
    a strict quantity's key with a bad unit is still refused: its unit is unknown.

    Raises
    ------
    UnitError
        As `parse_name`, for a value that is not plain text.
    """
    try:
        return parse_name(key, strict, where=where)
    except UnitError:
        if isinstance(value, str) and value.strip() and not _LEADING_NUMBER.match(value):
            return None, None
        raise


def canonical_meta_key(q: Quantity, kind: str) -> str:
    """Metadata key of quantity ``q`` for ``kind`` (``preload`` -> ``preload_kn``)."""
    for key, qn in KIND_META.get(kind, {}).items():
        if qn == q.name:
            return key
    if q.name == q.unit:
        return q.name
    return f"{q.name}_{q.unit.lower()}"


def check_units_map(units) -> dict[str, tuple[str, Unit]]:
    """Validate a writer's ``units`` map (quantity -> unit symbol as it is to be written).

    Returns quantity -> ``(symbol as given, Unit)``; ``{"wob": "kg"}`` writes ``wob_kg``
    (read back as kilogram-force).
    """
    from ..errors import InputError
    out = {}
    for qn, sym in (units or {}).items():
        if qn not in QUANTITIES:
            raise InputError(f"units: unknown quantity {qn!r} (known: {', '.join(QUANTITIES)})")
        try:
            out[qn] = (str(sym), resolve_unit(str(sym), QUANTITIES[qn].dimension,
                                              where=f"units[{qn!r}]"))
        except UnitError as exc:
            raise InputError(str(exc)) from None
    return out


def output_column(col: str, units) -> tuple[str, Unit | None, Unit | None]:
    """Name a canonical column takes in a file written with ``units``.

    Returns ``(name, from_unit, to_unit)``; units are None when nothing changes.
    """
    q, u = parse_name(col)
    if q is None or q.name not in units:
        return col, None, None
    text, to = units[q.name]
    if to.symbol == u.symbol and col == f"{q.name}_{text}":
        return col, None, None
    return f"{q.name}_{text}", u, to


def output_meta_key(key: str, units) -> tuple[str, Unit | None, Unit | None]:
    """Like `output_column` for a metadata key (lower case on output)."""
    q, u = parse_name(key)
    if q is None or q.name not in units or q.name == q.unit and q.name == key:
        return key, None, None
    text, to = units[q.name]
    new = f"{q.name}_{text.lower()}"
    if new == key:
        return key, None, None
    return new, u, to
