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


def test_lower_case_metadata_units_resolve_by_dimension():
    assert resolve_unit("kn", "force").symbol == "kN"
    assert resolve_unit("mpa", "pressure").symbol == "MPa"
    assert resolve_unit("hz", "frequency").symbol == "Hz"
    # "nm" is nanometre for a length and newton metre for a torque
    assert resolve_unit("nm", "length").symbol == "nm"
    assert resolve_unit("nm", "torque").symbol == "Nm"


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
