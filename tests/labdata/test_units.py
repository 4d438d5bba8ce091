"""labdata.units against hand-computed conversion factors and its error messages."""
import numpy as np
import pytest

from labdata.errors import UnitError
from labdata.nomenclature import ALL_COLUMNS, QUANTITIES, canonical_column
from labdata.units import UNITS, convert, factor, resolve_unit, split_name


@pytest.mark.parametrize("value, src, dst, expected", [
    (1000.0, "lbf", "kN", 4.4482216152605),        # 1 lbf = 4.4482216152605 N (exact by definition)
    (1.0, "kkgf", "kN", 9.80665),                  # 1 tonne-force = 9.80665 kN
    (294.32, "kg", "kN", 294.32 * 9.80665e-3),     # suspended WOB mass read as kgf
    (100.0, "psi", "kPa", 689.4757293168),         # 1 psi = 6.894757293168 kPa
    (36.0, "ft_per_h", "m_per_h", 10.9728),        # 36 ft = 10.9728 m
    (1.0, "in", "mm", 25.4),
    (2.0, "mm", "um", 2000.0),
    (300.0, "rpm", "rad_s", 10.0 * np.pi),
    (1.0, "ftlb", "Nm", 1.3558179483314004),
    (0.68, "gpm", "lpm", 0.68 * 3.785411784),
    (68.0, "F", "C", 20.0),
    (20.0, "C", "K", 293.15),
])
def test_convert_matches_hand_values(value, src, dst, expected):
    assert convert(value, src, dst, dimension=UNITS[dst].dimension) == pytest.approx(expected, rel=1e-12)


def test_convert_arrays_and_round_trip():
    x = np.linspace(-5, 5, 11)
    back = convert(convert(x, "klbf", "N"), "N", "klbf")
    np.testing.assert_allclose(back, x, rtol=1e-14)


@pytest.mark.parametrize("name, expected", [
    ("force_kN", ("force", "kN")), ("rop_m_per_h", ("rop", "m_per_h")),
    ("velocity_mm_s", ("velocity", "mm_s")), ("rpm", ("rpm", "rpm")),
    ("wob_kg", ("wob", "kg")), ("preload_kn", ("preload", "kn")),
    ("dry_mass_g", ("dry_mass", "g")), ("operator_note", ("operator_note", None)),
])
def test_split_name(name, expected):
    assert split_name(name) == expected


@pytest.mark.parametrize("spelling, dimension, symbol", [
    # metadata keys are lower case: resolved by dimension
    ("kn", "force", "kN"), ("mpa", "pressure", "MPa"), ("hz", "frequency", "Hz"),
    # the same spelling means other units for other quantities: "nm" is nanometre for a
    # length and newton metre for a torque; N_m is N/m for a stiffness and N*m for a
    # torque; G is gravities for a shock, g grams for a mass; F is feet for a depth (LAS)
    # and Fahrenheit for a temperature
    ("nm", "length", "nm"), ("nm", "torque", "Nm"), ("N_m", "stiffness", "N_m"),
    ("N_m", "torque", "Nm"), ("kN_m", "stiffness", "kN_m"), ("G", "acceleration", "gn"),
    ("g", "mass", "g"), ("F", "length", "ft"), ("F", "temperature", "F"),
])
def test_spelling_resolves_by_dimension(spelling, dimension, symbol):
    assert resolve_unit(spelling, dimension).symbol == symbol


def test_unknown_unit_is_refused_with_place_and_allowed_units():
    with pytest.raises(UnitError, match=r"run7\.csv column 'depth_furlong': unknown unit 'furlong' \(one of m, mm"):
        resolve_unit("furlong", "length", where="run7.csv column 'depth_furlong'")


def test_wrong_dimension_is_refused():
    with pytest.raises(UnitError, match="'psi' is a pressure unit, expected force"):
        resolve_unit("psi", "force")
    with pytest.raises(UnitError, match="unit 'kN' is a force unit, expected length"):
        convert(1.0, "mm", "kN")
    with pytest.raises(UnitError, match="has an offset"):
        factor("C", "K")


def test_every_canonical_column_has_a_known_unit():
    for q in QUANTITIES.values():
        assert UNITS[q.unit].dimension == q.dimension, q
        assert canonical_column(q.name) in ALL_COLUMNS


# ---------------------------------------------------------------------------
# The unit table against NIST SP 811 (2008 edition, Appendix B.8/B.9 conversion
# factors). SP 811 prints its factors to 7 significant digits, so a factor quoted
# from it is good to +-5 in the 8th digit: tolerance rel 1e-6. Exact definitions
# (ft, in, kgf, bar, lb, the SI prefixes, degF) are held to rel 1e-12.
# ---------------------------------------------------------------------------
SP811 = 1e-6
EXACT = 1e-12
SI = {"force": "N", "pressure": "Pa", "length": "m", "flow_rate": "m3_s", "velocity": "m_s",
      "torque": "Nm", "rotational_speed": "rad_s", "mass": "kg", "density": "kg_m3",
      "acceleration": "m_s2", "frequency": "Hz", "temperature": "K"}


@pytest.mark.parametrize("spelling, dimension, si_per_unit, tol, source", [
    # force
    ("lbf", "force", 4.448222, SP811, "SP 811: pound-force (lbf) = 4.448 222 E+00 N"),
    ("kip", "force", 4.448222e3, SP811, "SP 811: kip (1 kip = 1000 lbf) = 4.448 222 E+03 N"),
    ("kips", "force", 4.448222e3, SP811, "SP 811: kip"),
    ("klbf", "force", 4.448222e3, SP811, "SP 811: kip"),
    ("klb", "force", 4.448222e3, SP811, "SP 811: kip (WOB in klb is a force)"),
    ("kgf", "force", 9.80665, EXACT, "SP 811: kilogram-force (kgf) = 9.806 65 E+00 N, exact"),
    ("kkgf", "force", 9.80665e3, EXACT, "1000 kgf (SP 811 kgf, exact)"),
    ("KKGF", "force", 9.80665e3, EXACT, "LAS spelling of 1000 kgf"),
    ("kN", "force", 1e3, EXACT, "SI prefix"),
    # pressure
    ("psi", "pressure", 6.894757e3, SP811, "SP 811: pound-force per square inch (psi) = "
                                           "6.894 757 E+03 Pa"),
    ("ksi", "pressure", 6.894757e6, SP811, "SP 811: kip per square inch (ksi) = "
                                           "6.894 757 E+06 Pa"),
    ("bar", "pressure", 1e5, EXACT, "SP 811: bar = 1.0 E+05 Pa, exact"),
    ("BAR", "pressure", 1e5, EXACT, "LAS spelling of bar"),
    ("kPa", "pressure", 1e3, EXACT, "SI prefix"), ("MPa", "pressure", 1e6, EXACT, "SI prefix"),
    ("kgf_cm2", "pressure", 9.80665e4, EXACT, "SP 811: kilogram-force per square centimeter "
                                              "= 9.806 65 E+04 Pa, exact"),
    # length
    ("ft", "length", 0.3048, EXACT, "SP 811: foot = 3.048 E-01 m, exact"),
    ("in", "length", 0.0254, EXACT, "SP 811: inch = 2.54 E-02 m, exact"),
    ("mm", "length", 1e-3, EXACT, "SI prefix"), ("um", "length", 1e-6, EXACT, "SI prefix"),
    ("F", "length", 0.3048, EXACT, "LAS 'F' on a depth is feet"),
    # mass
    ("lb", "mass", 0.4535924, SP811, "SP 811: pound (avoirdupois) = 4.535 924 E-01 kg"),
    # flow rate
    ("gpm", "flow_rate", 6.309020e-5, SP811, "SP 811: gallon (U.S.) per minute (gpm) = "
                                             "6.309 020 E-05 m3/s"),
    ("gal_per_min", "flow_rate", 6.309020e-5, SP811, "SP 811: gpm"),
    ("GAL/MIN", "flow_rate", 3.785412e-3 / 60, SP811, "SP 811: gallon (U.S.) = 3.785 412 E-03 "
                                                       "m3, per 60 s"),
    ("L_per_min", "flow_rate", 1e-3 / 60, EXACT, "SP 811: liter = 1.0 E-03 m3, exact"),
    ("L/min", "flow_rate", 1e-3 / 60, EXACT, "SP 811: liter"),
    ("LPM", "flow_rate", 1e-3 / 60, EXACT, "LAS spelling of L/min"),
    ("bbl_min", "flow_rate", 1.589873e-1 / 60, SP811, "SP 811: barrel [for petroleum, 42 "
                                                      "gallons (U.S.)] = 1.589 873 E-01 m3"),
    # velocity (ROP)
    ("ft_per_h", "velocity", 8.466667e-5, SP811, "SP 811: foot per hour (ft/h) = "
                                                 "8.466 667 E-05 m/s"),
    ("ft/hr", "velocity", 8.466667e-5, SP811, "SP 811: ft/h"),
    ("m_per_h", "velocity", 1 / 3600, EXACT, "1 h = 3600 s"),
    ("m/h", "velocity", 1 / 3600, EXACT, "1 h = 3600 s"),
    ("M/HR", "velocity", 1 / 3600, EXACT, "LAS spelling of m/h"),
    # torque
    ("ftlb", "torque", 1.355818, SP811, "SP 811: pound-force foot (lbf ft) = 1.355 818 E+00 N m"),
    ("ft_lb", "torque", 1.355818, SP811, "SP 811: lbf ft"),
    ("kft_lb", "torque", 1.355818e3, SP811, "SP 811: lbf ft x 1000"),
    ("KFT.LBF", "torque", 1.355818e3, SP811, "SP 811: lbf ft x 1000"),
    ("inlb", "torque", 1.129848e-1, SP811, "SP 811: pound-force inch = 1.129 848 E-01 N m"),
    ("kN_m", "torque", 1e3, EXACT, "kN m (SI prefix)"),
    ("KMN", "torque", 1e3, EXACT, "SLB's LAS spelling of kN m"),
    # rotational speed
    ("rpm", "rotational_speed", 1.047198e-1, SP811, "SP 811: revolution per minute (rpm) = "
                                                    "1.047 198 E-01 rad/s"),
    # density, acceleration, frequency
    ("g_cm3", "density", 1e3, EXACT, "SP 811: gram per cubic centimeter = 1.0 E+03 kg/m3"),
    ("G/C3", "density", 1e3, EXACT, "LAS spelling of g/cm3"),
    ("ppg", "density", 1.198264e2, SP811, "SP 811: pound per gallon (U.S.) = "
                                          "1.198 264 E+02 kg/m3"),
    ("G", "acceleration", 9.80665, EXACT, "SP 811: standard acceleration of gravity (gn) = "
                                          "9.806 65 E+00 m/s2, exact"),
    ("spm", "frequency", 1 / 60, EXACT, "one stroke per 60 s"),
])
def test_unit_table_matches_nist_sp811(spelling, dimension, si_per_unit, tol, source):
    assert convert(1.0, spelling, SI[dimension], dimension) == pytest.approx(
        si_per_unit, rel=tol), source
    # and back, on an array
    x = np.array([0.5, 2.0, 1234.5])
    np.testing.assert_allclose(convert(x * si_per_unit, SI[dimension], spelling, dimension),
                               x, rtol=tol)


@pytest.mark.parametrize("value, spelling, kelvin, source", [
    (32.0, "degF", 273.15, "SP 811: t/degC = (t/degF - 32)/1.8; T/K = t/degC + 273.15"),
    (212.0, "F", 373.15, "SP 811 degF"), (-40.0, "DEGF", 233.15, "SP 811 degF"),
    (21.5, "degC", 294.65, "SP 811: T/K = t/degC + 273.15"), (21.5, "DEGC", 294.65, "LAS"),
])
def test_temperatures_match_nist_sp811(value, spelling, kelvin, source):
    assert convert(value, spelling, "K", "temperature") == pytest.approx(kelvin, rel=EXACT), \
        source


def test_every_unit_round_trips_through_si():
    for sym, u in UNITS.items():
        si = convert(3.25, sym, SI.get(u.dimension, sym), u.dimension) if u.dimension in SI \
            else 3.25 * u.factor + u.offset
        assert si == pytest.approx(3.25 * u.factor + u.offset, rel=1e-13), sym
        if u.dimension in SI:
            assert convert(si, SI[u.dimension], sym, u.dimension) == pytest.approx(
                3.25, rel=1e-12), sym


def test_aliases_point_into_the_table():
    from labdata.units import ALIASES, ALIASES_BY_DIMENSION
    for spelling, target in ALIASES.items():
        assert spelling == spelling.lower() and target in UNITS, spelling
        assert resolve_unit(spelling.upper(), UNITS[target].dimension).symbol == target
    for (dim, spelling), target in ALIASES_BY_DIMENSION.items():
        assert UNITS[target].dimension == dim and resolve_unit(spelling, dim).symbol == target


def test_unknown_or_wrong_unit_lists_the_allowed_ones():
    with pytest.raises(UnitError, match=r"curve 'SWOB' unit: unknown unit 'KMN' \(one of N, kN, "
                                        r"MN, lbf, klbf, kip, kgf, kkgf, tf\)"):
        resolve_unit("KMN", "force", where="curve 'SWOB' unit")
    with pytest.raises(UnitError, match=r"unknown unit 'kips_per_fortnight' \(one of .*m_per_h"):
        resolve_unit("kips_per_fortnight", "velocity")


def test_field_column_names_parse():
    """Column names with US and field units are recognised and converted (naming)."""
    from labdata.io.naming import parse_name
    for name, col, unit in [("force_kip", "force_kN", "kip"), ("wob_kips", "wob_kN", "kip"),
                            ("torque_kft_lb", "torque_Nm", "kftlb"),
                            ("torque_kN_m", "torque_Nm", "kNm"),
                            ("rop_ft_per_h", "rop_m_per_h", "ft_per_h"),
                            ("flow_gal_per_min", "flow_gpm", "gpm"),
                            ("flow_L_per_min", "flow_gpm", "lpm"),
                            ("spp_bar", "spp_psi", "bar"), ("wob_kkgf", "wob_kN", "kkgf"),
                            ("ucs_ksi", "ucs_MPa", "ksi"), ("temperature_degF",
                                                            "temperature_C", "degF")]:
        q, u = parse_name(name)
        assert (q.column, u.symbol) == (col, unit), name
