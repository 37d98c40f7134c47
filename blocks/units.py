"""Units of block parameters, ports and states: the project's one units table and parser,
:mod:`siunits` (atoms, conventions, grammar ``N.m``, ``m/s2``, ``rad/s``, ``rpm``, ``km/h``), under
the names ``blocks`` has always offered. A value ``v`` in unit ``u`` is ``u.factor * v + u.offset``
in SI base units (kg, m, s, A, K, mol, cd, rad, as FMI 2.0 ``BaseUnit``).
"""
from siunits import BASE_UNITS, IncompatibleUnitsError, Unit, UnitError, parse_unit

__all__ = ["BASE_UNITS", "IncompatibleUnitsError", "Unit", "UnitError", "parse_unit"]
