"""Units of FMU variables and the conversions between them.

A unit is what an FMU declares: the ``unit`` attribute of a variable (or of its declared type),
defined in the modelDescription's ``UnitDefinitions`` by a ``BaseUnit`` (exponents of the SI base
units kg, m, s, A, K, mol, cd, rad with a ``factor`` and ``offset``: ``v_SI = factor * v + offset``).
Where an FMU names a unit without a ``BaseUnit``, the name is parsed with the project's one units
table (:mod:`siunits`, which imports nothing of the project: ``cosim`` still imports no ``blocks``).

A conversion from unit ``a`` to unit ``b`` is the affine map ``v_b = factor * v_a + offset``, the
same form as SSP's ``ssc:LinearTransformation`` (:func:`conversion`).
"""
from __future__ import annotations

from siunits import (BASE_UNITS, IncompatibleUnitsError, Unit, UnitError, conversion, dimension_string,
                     parse_unit)

__all__ = ["BASE_UNITS", "Unit", "UnitError", "IncompatibleUnitsError", "parse_unit", "unit_from_fmpy",
           "conversion", "dimension_string"]


def unit_from_fmpy(name: str | None, definitions) -> Unit | None:
    """The unit ``name`` as defined by an FMU (``definitions``: FMPy ``unitDefinitions``).

    Returns None for a variable without a unit. A unit defined with a ``BaseUnit`` uses it;
    otherwise the name is parsed; an unparsable name gives a Unit with unknown exponents
    (which only matches a unit of the same name).
    """
    if not name:
        return None
    for u in definitions or ():
        if u.name == name and u.baseUnit is not None:
            b = u.baseUnit
            exps = tuple(int(getattr(b, k) or 0) for k in BASE_UNITS)
            return Unit(name, exps, float(b.factor if b.factor is not None else 1.0),
                        float(b.offset if b.offset is not None else 0.0))
    try:
        return parse_unit(name)
    except UnitError:
        return Unit(name, None)
