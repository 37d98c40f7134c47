"""cosim.fmi.units: units from the FMUs' UnitDefinitions and names, and conversions between them."""
import math

import pytest

from cosim.fmi.units import IncompatibleUnitsError, Unit, conversion, parse_unit, unit_from_fmpy


@pytest.mark.parametrize("src,dst,factor,offset", [
    ("rpm", "rad/s", 2 * math.pi / 60, 0.0),
    ("km/h", "m/s", 1 / 3.6, 0.0),
    ("m/s", "km/h", 3.6, 0.0),
    ("bar", "Pa", 1e5, 0.0),
    ("N.m", "kN.m", 1e-3, 0.0),
    ("degC", "K", 1.0, 273.15),
    ("K", "degC", 1.0, -273.15),
    ("L/min", "m3/s", 1e-3 / 60, 0.0),
    ("mm", "m", 1e-3, 0.0),
])
def test_conversions(src, dst, factor, offset):
    f, o = conversion(parse_unit(src), parse_unit(dst))
    assert f == pytest.approx(factor, rel=1e-15)
    assert o == pytest.approx(offset, abs=1e-12)


def test_same_unit_needs_no_conversion():
    assert conversion(parse_unit("m/s2"), parse_unit("m/s2")) is None
    assert conversion(parse_unit("N.m"), parse_unit("J")) is None      # same dimension, factor 1


@pytest.mark.parametrize("src,dst", [("m", "Pa"), ("rpm", "m/s"), ("N.m", "N")])
def test_incompatible(src, dst):
    with pytest.raises(IncompatibleUnitsError, match="different dimensions"):
        conversion(parse_unit(src), parse_unit(dst))


def test_unit_definitions_take_precedence():
    class B:  # FMPy BaseUnit-like
        kg = m = s = A = K = mol = cd = 0
        rad, factor, offset = 1, 0.5, 0.0

    class U:
        name, baseUnit = "halfrad", B()

    u = unit_from_fmpy("halfrad", [U()])
    assert u.exponents == (0, 0, 0, 0, 0, 0, 0, 1) and u.factor == 0.5
    unknown = unit_from_fmpy("furlong", [])
    assert not unknown.known
    with pytest.raises(IncompatibleUnitsError, match="not defined"):
        conversion(unknown, parse_unit("m"))
    assert conversion(unknown, Unit("furlong", None)) is None
    assert unit_from_fmpy(None, []) is None
