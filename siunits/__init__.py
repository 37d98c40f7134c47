"""siunits: the one units table and parser of the project, shared by ``blocks`` (block ports and
parameters, the FMUs' ``UnitDefinitions``) and ``cosim`` (the units FMUs declare, conversions on
connections and parameters).

It imports nothing of the project, so every layer may use it (``cosim`` imports no ``blocks``,
``blocks`` knows no FMI); ``fmu.build`` packs it into the FMUs beside ``blocks``.

* :mod:`siunits.table`: the atoms (``m``, ``N``, ``rpm``, ``%`` ...) with their SI base-unit
  exponents, factor and offset, and the conventions chosen where a name is ambiguous;
* :mod:`siunits.unit`: :class:`Unit`, :func:`parse_unit`, :func:`conversion`.
"""
from .table import ATOMS, BASE_UNITS
from .unit import IncompatibleUnitsError, Unit, UnitError, conversion, dimension_string, parse_unit

__all__ = ["ATOMS", "BASE_UNITS", "IncompatibleUnitsError", "Unit", "UnitError", "conversion",
           "dimension_string", "parse_unit"]
