"""The units table: every unit atom the project understands, as SI base-unit exponents with the
affine map to SI (``v_SI = factor * v + offset``).

The base units are those of the FMI 2.0 ``BaseUnit`` element, in its order: kg, m, s, A, K, mol,
cd, rad. The angle ``rad`` is a base unit there (not dimensionless), so ``rad/s`` and ``Hz`` are
different dimensions, and ``rpm`` is ``rad/s`` with the factor 2*pi/60.

Choices where a name could mean two things (the copies this table replaced, in ``blocks`` and in
``cosim``, disagreed on the first four):

* ``%``  percent: dimensionless, factor 0.01 (FMI: a ``BaseUnit`` with no exponents and
  ``factor="0.01"``).
* ``V``  volt: kg m2 s-3 A-1 (W/A).
* ``t``  tonne (metric ton, accepted for use with the SI): 1000 kg; never time.
* ``us`` microsecond (ASCII for the SI symbol with the micro sign): 1e-6 s; ``um`` likewise is
  the micrometre.
* ``g``  gram, 1e-3 kg: the base unit of mass is the kilogram.
* ``L``  litre, 1e-3 m3; ``min`` minute, 60 s; ``h`` hour, 3600 s.
* ``deg`` the angle degree, pi/180 rad; ``degC`` the temperature degree Celsius, K with offset
  273.15; ``rev`` one revolution, 2*pi rad; ``rpm`` revolutions per minute.
* ``kph`` kilometre per hour, the same as ``km/h``.
* ``1`` is dimensionless with factor 1. A whole unit string ``""`` or ``-`` means ``1``
  (:mod:`siunits.unit`).

An atom with an offset (``degC``) stands only alone: in a product, a quotient or with an exponent
it could mean a temperature level or a difference, so :func:`siunits.parse_unit` refuses it.
"""
from __future__ import annotations

import math

__all__ = ["BASE_UNITS", "ATOMS"]

#: the SI base units of an FMI 2.0 ``BaseUnit``, in the order of :attr:`siunits.Unit.exponents`
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _dim(**exps: int) -> tuple[int, ...]:
    return tuple(exps.get(b, 0) for b in BASE_UNITS)


_MASS, _LENGTH, _TIME, _ANGLE = _dim(kg=1), _dim(m=1), _dim(s=1), _dim(rad=1)
_FORCE, _PRESSURE, _ENERGY, _POWER = (_dim(kg=1, m=1, s=-2), _dim(kg=1, m=-1, s=-2),
                                      _dim(kg=1, m=2, s=-2), _dim(kg=1, m=2, s=-3))

#: atom -> (exponents of :data:`BASE_UNITS`, factor, offset): ``v_SI = factor * v + offset``
ATOMS: dict[str, tuple[tuple[int, ...], float, float]] = {
    "1": (_dim(), 1.0, 0.0), "%": (_dim(), 0.01, 0.0),
    "kg": (_MASS, 1.0, 0.0), "g": (_MASS, 1e-3, 0.0), "t": (_MASS, 1e3, 0.0),
    "m": (_LENGTH, 1.0, 0.0), "mm": (_LENGTH, 1e-3, 0.0), "um": (_LENGTH, 1e-6, 0.0),
    "cm": (_LENGTH, 1e-2, 0.0), "km": (_LENGTH, 1e3, 0.0),
    "s": (_TIME, 1.0, 0.0), "ms": (_TIME, 1e-3, 0.0), "us": (_TIME, 1e-6, 0.0),
    "min": (_TIME, 60.0, 0.0), "h": (_TIME, 3600.0, 0.0),
    "A": (_dim(A=1), 1.0, 0.0), "K": (_dim(K=1), 1.0, 0.0), "degC": (_dim(K=1), 1.0, 273.15),
    "mol": (_dim(mol=1), 1.0, 0.0), "cd": (_dim(cd=1), 1.0, 0.0),
    "rad": (_ANGLE, 1.0, 0.0), "deg": (_ANGLE, math.pi / 180.0, 0.0), "rev": (_ANGLE, 2.0 * math.pi, 0.0),
    "rpm": (_dim(rad=1, s=-1), 2.0 * math.pi / 60.0, 0.0),
    "Hz": (_dim(s=-1), 1.0, 0.0),
    "kph": (_dim(m=1, s=-1), 1000.0 / 3600.0, 0.0),
    "N": (_FORCE, 1.0, 0.0), "kN": (_FORCE, 1e3, 0.0),
    "Pa": (_PRESSURE, 1.0, 0.0), "kPa": (_PRESSURE, 1e3, 0.0), "MPa": (_PRESSURE, 1e6, 0.0),
    "bar": (_PRESSURE, 1e5, 0.0),
    "J": (_ENERGY, 1.0, 0.0), "kJ": (_ENERGY, 1e3, 0.0),
    "W": (_POWER, 1.0, 0.0), "kW": (_POWER, 1e3, 0.0),
    "V": (_dim(kg=1, m=2, s=-3, A=-1), 1.0, 0.0),
    "L": (_dim(m=3), 1e-3, 0.0),
}
