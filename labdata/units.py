"""Units: parsing the unit suffix of a column or metadata key and converting values.

A column name is ``<quantity>_<unit>`` (``force_kN``, ``rop_m_per_h``,
``velocity_mm_s``); a metadata key is the same in lower case (``preload_kn``).
Every unit has a dimension and a factor (and, for temperatures, an offset) to
the SI unit of that dimension. Converting between two units of the same
dimension is ``si = value * factor + offset``.

Other spellings -- US and field names, LAS and vendor spellings, slash forms
(``kips``, ``kft_lb``, ``gal_per_min``, ``L/min``, ``m/h``, SLB's ``KMN`` for kN.m) --
are `ALIASES` of the units of the table, so every factor is defined once; a few
spellings mean different units for different quantities (`ALIASES_BY_DIMENSION`:
``N_m`` is N.m for a torque and N/m for a stiffness, LAS ``F`` on a depth is feet).

Weight on bit logged as a mass (``wob_kg``, ``wob_lb``, ``wob_klb``) is a force:
for quantities of dimension ``force`` the mass units are read as kilogram-force
(9.80665 N), pound-force and kilo-pound-force.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import UnitError

__all__ = [
    "Unit", "UNITS", "ALIASES", "ALIASES_BY_DIMENSION", "G0", "get_unit", "resolve_unit", "convert", "factor",
    "split_name", "units_of",
]

G0 = 9.80665  # standard gravity [m/s^2]; 1 kgf = 9.80665 N
_LBF = 4.4482216152605  # N
_IN = 0.0254  # m
_FT = 0.3048  # m
_PSI = 6894.757293168  # Pa
_USGAL = 3.785411784e-3  # m^3


@dataclass(frozen=True)
class Unit:
    """One unit. ``si = value * factor + offset`` in the SI unit of ``dimension``."""

    symbol: str
    dimension: str
    factor: float
    offset: float = 0.0
    name: str = ""


def _u(symbol, dimension, factor, name="", offset=0.0):
    return Unit(symbol, dimension, float(factor), float(offset), name or symbol)


_ALL = [
    # length [m]
    _u("m", "length", 1.0, "metre"), _u("mm", "length", 1e-3, "millimetre"),
    _u("cm", "length", 1e-2, "centimetre"), _u("um", "length", 1e-6, "micrometre"),
    _u("µm", "length", 1e-6, "micrometre"), _u("nm", "length", 1e-9, "nanometre"),
    _u("km", "length", 1e3, "kilometre"), _u("in", "length", _IN, "inch"),
    _u("ft", "length", _FT, "foot"),
    # time [s]
    _u("s", "time", 1.0, "second"), _u("ms", "time", 1e-3, "millisecond"),
    _u("us", "time", 1e-6, "microsecond"), _u("ns", "time", 1e-9, "nanosecond"),
    _u("min", "time", 60.0, "minute"), _u("h", "time", 3600.0, "hour"),
    # mass [kg]
    _u("kg", "mass", 1.0, "kilogram"), _u("g", "mass", 1e-3, "gram"),
    _u("mg", "mass", 1e-6, "milligram"), _u("t", "mass", 1e3, "tonne"),
    _u("lb", "mass", 0.45359237, "pound"), _u("klb", "mass", 453.59237, "kilo-pound"),
    # force [N]
    _u("N", "force", 1.0, "newton"), _u("kN", "force", 1e3, "kilonewton"),
    _u("MN", "force", 1e6, "meganewton"), _u("lbf", "force", _LBF, "pound-force"),
    _u("klbf", "force", 1e3 * _LBF, "kilo-pound-force"),
    _u("kip", "force", 1e3 * _LBF, "kip (1000 pound-force)"),
    _u("kgf", "force", G0, "kilogram-force"), _u("kkgf", "force", 1e3 * G0, "tonne-force"),
    _u("tf", "force", 1e3 * G0, "tonne-force"),
    # pressure / stress [Pa]
    _u("Pa", "pressure", 1.0, "pascal"), _u("kPa", "pressure", 1e3, "kilopascal"),
    _u("MPa", "pressure", 1e6, "megapascal"), _u("GPa", "pressure", 1e9, "gigapascal"),
    _u("bar", "pressure", 1e5, "bar"), _u("psi", "pressure", _PSI, "pound per square inch"),
    _u("ksi", "pressure", 1e3 * _PSI, "kilo-psi"),
    _u("kgf_cm2", "pressure", G0 * 1e4, "kilogram-force per square centimetre"),
    # velocity [m/s]
    _u("m_s", "velocity", 1.0, "metre per second"),
    _u("mm_s", "velocity", 1e-3, "millimetre per second"),
    _u("um_s", "velocity", 1e-6, "micrometre per second"),
    _u("in_s", "velocity", _IN, "inch per second"),
    _u("m_per_h", "velocity", 1 / 3600.0, "metre per hour"),
    _u("m_h", "velocity", 1 / 3600.0, "metre per hour"),
    _u("mm_per_min", "velocity", 1e-3 / 60.0, "millimetre per minute"),
    _u("mm_min", "velocity", 1e-3 / 60.0, "millimetre per minute"),
    _u("ft_per_h", "velocity", _FT / 3600.0, "foot per hour"),
    _u("ft_h", "velocity", _FT / 3600.0, "foot per hour"),
    _u("fph", "velocity", _FT / 3600.0, "foot per hour"),
    _u("mph", "velocity", 1 / 3600.0, "metre per hour"),
    # rotational speed [rad/s]
    _u("rad_s", "rotational_speed", 1.0, "radian per second"),
    _u("rpm", "rotational_speed", 2 * np.pi / 60.0, "revolution per minute"),
    _u("rps", "rotational_speed", 2 * np.pi, "revolution per second"),
    # torque [N m]
    _u("Nm", "torque", 1.0, "newton metre"), _u("kNm", "torque", 1e3, "kilonewton metre"),
    _u("ftlb", "torque", _LBF * _FT, "foot-pound"), _u("ftlbf", "torque", _LBF * _FT, "foot-pound"),
    _u("lbft", "torque", _LBF * _FT, "foot-pound"), _u("inlb", "torque", _LBF * _IN, "inch-pound"),
    _u("inlbf", "torque", _LBF * _IN, "inch-pound"), _u("lbin", "torque", _LBF * _IN, "inch-pound"),
    _u("kftlb", "torque", 1e3 * _LBF * _FT, "kilo-foot-pound"),
    # volume flow [m^3/s]
    _u("m3_s", "flow_rate", 1.0, "cubic metre per second"),
    _u("gpm", "flow_rate", _USGAL / 60.0, "US gallon per minute"),
    _u("bbl_min", "flow_rate", 42 * _USGAL / 60.0, "US oil barrel per minute"),
    _u("m3_h", "flow_rate", 1 / 3600.0, "cubic metre per hour"),
    _u("lpm", "flow_rate", 1e-3 / 60.0, "litre per minute"),
    _u("l_min", "flow_rate", 1e-3 / 60.0, "litre per minute"),
    # frequency [Hz]
    _u("spm", "frequency", 1 / 60.0, "stroke per minute"),
    _u("Hz", "frequency", 1.0, "hertz"), _u("kHz", "frequency", 1e3, "kilohertz"),
    _u("MHz", "frequency", 1e6, "megahertz"),
    # electric potential [V]
    _u("V", "voltage", 1.0, "volt"), _u("mV", "voltage", 1e-3, "millivolt"),
    _u("uV", "voltage", 1e-6, "microvolt"),
    # stiffness [N/m], damping [N s/m]
    _u("N_m", "stiffness", 1.0, "newton per metre"),
    _u("kN_m", "stiffness", 1e3, "kilonewton per metre"),
    _u("kN_mm", "stiffness", 1e6, "kilonewton per millimetre"),
    _u("N_mm", "stiffness", 1e3, "newton per millimetre"),
    _u("lbf_in", "stiffness", _LBF / _IN, "pound-force per inch"),
    _u("Ns_m", "damping", 1.0, "newton second per metre"),
    _u("Ns_mm", "damping", 1e3, "newton second per millimetre"),
    _u("kNs_m", "damping", 1e3, "kilonewton second per metre"),
    # energy [J], power [W]
    _u("J", "energy", 1.0, "joule"), _u("kJ", "energy", 1e3, "kilojoule"),
    _u("mJ", "energy", 1e-3, "millijoule"),
    _u("W", "power", 1.0, "watt"), _u("kW", "power", 1e3, "kilowatt"),
    # density [kg/m^3]
    _u("kg_m3", "density", 1.0, "kilogram per cubic metre"),
    _u("g_cm3", "density", 1e3, "gram per cubic centimetre"),
    # specific gravity as the drilling trade writes it: g/cm^3 (water = 1)
    _u("sg", "density", 1e3, "specific gravity (g/cm^3)"),
    _u("ppg", "density", 0.45359237 / _USGAL, "pound per US gallon"),
    # acceleration [m/s^2]; "gn" is the standard acceleration of gravity (a shock in g)
    _u("m_s2", "acceleration", 1.0, "metre per second squared"),
    _u("gn", "acceleration", G0, "standard gravity (g)"),
    # gamma ray [API unit]; a dimensionless index or level (LAS unit '----')
    _u("gAPI", "gamma_ray", 1.0, "API gamma-ray unit"),
    _u("idx", "index", 1.0, "dimensionless index or level"),
    # temperature [K]
    _u("K", "temperature", 1.0, "kelvin"),
    _u("C", "temperature", 1.0, "degree Celsius", offset=273.15),
    _u("degC", "temperature", 1.0, "degree Celsius", offset=273.15),
    _u("F", "temperature", 5.0 / 9.0, "degree Fahrenheit", offset=273.15 - 32.0 * 5.0 / 9.0),
    _u("degF", "temperature", 5.0 / 9.0, "degree Fahrenheit",
       offset=273.15 - 32.0 * 5.0 / 9.0),
    # dimensionless
    _u("pct", "fraction", 0.01, "percent"), _u("percent", "fraction", 0.01, "percent"),
    _u("frac", "fraction", 1.0, "fraction"),
    _u("dB", "level", 1.0, "decibel"),
    _u("deg", "angle", np.pi / 180.0, "degree"), _u("rad", "angle", 1.0, "radian"),
]

UNITS: dict[str, Unit] = {u.symbol: u for u in _ALL}

# Other spellings of the units above (matched in lower case): US and field names, LAS
# and vendor spellings, slash and dot forms. A spelling is only ever an alias of a unit
# of the table, never a unit of its own, so every factor lives in ``_ALL``.
ALIASES: dict[str, str] = {
    # force
    "kips": "kip", "klbs": "klbf", "1000 lbf": "klbf", "1000 kgf": "kkgf", "tonf": "tf",
    # torque
    "ft_lb": "ftlb", "ft_lbf": "ftlb", "lbf_ft": "ftlb", "lb_ft": "ftlb", "ft.lbf": "ftlb",
    "ft-lbf": "ftlb", "ft.lb": "ftlb", "ft-lb": "ftlb", "lbf.ft": "ftlb", "lbf-ft": "ftlb",
    "in_lb": "inlb", "in_lbf": "inlb", "in.lbf": "inlb", "in-lbf": "inlb",
    "kft_lb": "kftlb", "kft_lbf": "kftlb", "kft.lbf": "kftlb", "kft.lb": "kftlb",
    "kft-lbf": "kftlb", "kft-lb": "kftlb", "kftlbf": "kftlb",
    "n.m": "Nm", "n-m": "Nm", "kn.m": "kNm", "kn-m": "kNm", "kmn": "kNm",  # KMN: SLB's kN.m
    # velocity (ROP)
    "m/h": "m_per_h", "m/hr": "m_per_h", "m_hr": "m_per_h", "m_per_hr": "m_per_h",
    "ft/h": "ft_per_h", "ft/hr": "ft_per_h", "ft_hr": "ft_per_h", "ft_per_hr": "ft_per_h",
    "mm/min": "mm_per_min", "mm/s": "mm_s", "m/s": "m_s", "in/s": "in_s",
    # flow rate
    "gal_per_min": "gpm", "gal_min": "gpm", "gal/min": "gpm", "galus/min": "gpm",
    "usgpm": "gpm", "l_per_min": "lpm", "l/min": "lpm", "m3/s": "m3_s", "m3/h": "m3_h",
    "bbl/min": "bbl_min", "bpm": "bbl_min",
    # rotational speed
    "rev/min": "rpm", "r/min": "rpm", "c/min": "rpm", "rad/s": "rad_s",
    # time, length
    "sec": "s", "hr": "h", "feet": "ft", "inch": "in", "meter": "m", "metre": "m",
    # temperature
    "deg c": "degC", "degc": "degC", "deg f": "degF", "degf": "degF", "°c": "degC",
    "°f": "degF",
    # density
    "g/c3": "g_cm3", "g/cm3": "g_cm3", "g/cc": "g_cm3", "kg/m3": "kg_m3", "lbm/gal": "ppg",
    "lb/gal": "ppg",
    # pressure
    "kgf/cm2": "kgf_cm2",
}
# Spellings that mean different units for different quantities: for a torque ``N_m`` is
# N*m (elsewhere N/m, a stiffness), for a length ``F`` is feet (LAS), for an acceleration
# ``g`` is gravities (elsewhere grams), and '----' marks a dimensionless index.
ALIASES_BY_DIMENSION: dict[tuple[str, str], str] = {
    ("torque", "n_m"): "Nm", ("torque", "kn_m"): "kNm", ("length", "f"): "ft",
    ("acceleration", "g"): "gn", ("index", "----"): "idx", ("index", "-"): "idx",
    ("index", "unitless"): "idx", ("index", "none"): "idx",
    ("frequency", "----"): "spm",
}

# A mass unit on a force quantity (wob_kg) is read as the matching force unit.
_MASS_AS_FORCE = {"kg": "kgf", "lb": "lbf", "klb": "klbf", "t": "tf", "g": None, "mg": None}

# Longest symbols first so that "mm_s" wins over "s" when splitting names.
_BY_LENGTH = sorted(UNITS, key=len, reverse=True)


def units_of(dimension: str) -> list[str]:
    """Symbols of every known unit of ``dimension``."""
    return [s for s, u in UNITS.items() if u.dimension == dimension]


def get_unit(symbol: str) -> Unit:
    """The unit with exactly this symbol; `UnitError` if unknown."""
    try:
        return UNITS[symbol]
    except KeyError:
        raise UnitError(f"unknown unit {symbol!r}") from None


def resolve_unit(symbol: str, dimension: str | None = None, where: str = "") -> Unit:
    """Find the unit meant by ``symbol`` for a quantity of ``dimension``.

    Exact symbols win; otherwise a case-insensitive match among the units of
    that dimension is accepted when it is unique (metadata keys are lower
    case: ``preload_kn`` is kN). A mass unit on a force quantity is read as
    the matching force unit (``wob_kg`` is kgf).

    Raises
    ------
    UnitError
        If the symbol is unknown or of another dimension; the message names
        ``where`` and lists the units allowed.
    """
    prefix = f"{where}: " if where else ""
    u = UNITS.get(symbol)
    if u is not None and (dimension is None or u.dimension == dimension):
        return u
    a = _alias(symbol, dimension)
    if a is not None:
        return a
    if u is not None and dimension is not None and u.dimension != dimension:
        if dimension == "force" and u.dimension == "mass" and _MASS_AS_FORCE.get(symbol):
            return UNITS[_MASS_AS_FORCE[symbol]]
        u = None if _ci_match(symbol, dimension) else u
        if u is not None:
            raise UnitError(
                f"{prefix}unit {symbol!r} is a {u.dimension} unit, expected {dimension} "
                f"(one of {', '.join(units_of(dimension))})")
    if u is None:
        u = _ci_match(symbol, dimension)
    if u is None:
        allowed = f" (one of {', '.join(units_of(dimension))})" if dimension else ""
        raise UnitError(f"{prefix}unknown unit {symbol!r}{allowed}")
    return u


def _alias(symbol: str, dimension: str | None) -> Unit | None:
    """The unit an alias spelling stands for (`ALIASES`, `ALIASES_BY_DIMENSION`)."""
    low = symbol.strip().lower()
    if dimension is not None and (dimension, low) in ALIASES_BY_DIMENSION:
        return UNITS[ALIASES_BY_DIMENSION[(dimension, low)]]
    target = ALIASES.get(low)
    if target is None:
        return None
    u = UNITS[target]
    if dimension is None or u.dimension == dimension:
        return u
    if dimension == "force" and _MASS_AS_FORCE.get(target):
        return UNITS[_MASS_AS_FORCE[target]]
    return None


def _ci_match(symbol: str, dimension: str | None) -> Unit | None:
    low = symbol.lower()
    cands = [u for s, u in UNITS.items() if s.lower() == low
             and (dimension is None or u.dimension == dimension)]
    if dimension == "force":
        cands += [UNITS[f] for m, f in _MASS_AS_FORCE.items() if f and m.lower() == low]
    uniq = {u.symbol: u for u in cands}
    return next(iter(uniq.values())) if len(uniq) == 1 else None


def factor(from_unit: str, to_unit: str, dimension: str | None = None) -> float:
    """Multiplicative factor from one unit to another (no offset units)."""
    a = resolve_unit(from_unit, dimension)
    b = resolve_unit(to_unit, dimension or a.dimension)
    if a.dimension != b.dimension:
        raise UnitError(f"cannot convert {a.dimension} {from_unit!r} to {b.dimension} {to_unit!r}")
    if a.offset or b.offset:
        raise UnitError(f"{from_unit!r} -> {to_unit!r} has an offset; use convert()")
    return _ratio(a, b)


def _ratio(a: Unit, b: Unit) -> float:
    # Unit factors are exact to well under 15 digits; rounding the ratio removes the
    # binary noise of the division (mm -> um is 1000, not 1000.0000000000001).
    return float(f"{a.factor / b.factor:.15g}")


def convert(values, from_unit: str, to_unit: str, dimension: str | None = None):
    """Convert ``values`` from ``from_unit`` to ``to_unit`` (same dimension).

    Parameters
    ----------
    values : float or array-like
        Values in ``from_unit``. [from_unit]
    from_unit, to_unit : str
        Unit symbols as in column names (``kN``, ``mm_s``, ``psi``).
    dimension : str, optional
        Expected dimension; lets ``kg`` mean kgf for forces.

    Returns
    -------
    float or numpy.ndarray
        Values in ``to_unit``. [to_unit]
    """
    a = resolve_unit(from_unit, dimension)
    b = resolve_unit(to_unit, dimension or a.dimension)
    if a.dimension != b.dimension:
        raise UnitError(f"cannot convert {a.dimension} {from_unit!r} to {b.dimension} {to_unit!r}")
    v = np.asarray(values, dtype=float) if not np.isscalar(values) else float(values)
    if a is b:
        return v
    if not a.offset and not b.offset:
        return v * _ratio(a, b)
    return ((v * a.factor + a.offset) - b.offset) / b.factor


def split_name(name: str, known_quantities=None) -> tuple[str, str | None]:
    """Split ``force_kN`` into ``("force", "kN")``.

    The unit is the longest known unit symbol that ends the name after an
    underscore (case-insensitive fallback). A name that is itself a unit
    symbol (``rpm``) is the quantity of that name with that unit. A name with
    no unit suffix returns ``(name, None)``.
    """
    if name in UNITS and (known_quantities is None or name in known_quantities):
        return name, name
    for sym in _BY_LENGTH:
        suf = "_" + sym
        if name.endswith(suf) and len(name) > len(suf):
            return name[: -len(suf)], sym
    low = name.lower()
    for sym in _BY_LENGTH:
        suf = "_" + sym.lower()
        if low.endswith(suf) and len(name) > len(suf):
            return name[: -len(suf)], name[-len(sym):]
    return name, None
