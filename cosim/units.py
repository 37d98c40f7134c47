"""Units of FMU variables and the conversions between them.

A unit is what an FMU declares: the ``unit`` attribute of a variable (or of its declared type),
defined in the modelDescription's ``UnitDefinitions`` by a ``BaseUnit`` (exponents of the SI base
units kg, m, s, A, K, mol, cd, rad with a ``factor`` and ``offset``: ``v_SI = factor * v + offset``).
Where an FMU names a unit without a ``BaseUnit``, the name is parsed (``N.m``, ``m/s2``, ``rpm``,
``km/h`` ...) with a small table of common atoms.

A conversion from unit ``a`` to unit ``b`` is the affine map ``v_b = factor * v_a + offset``, the
same form as SSP's ``ssc:LinearTransformation``.

This module is independent of the rest of the project (``cosim`` imports no ``blocks``).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

__all__ = ["BASE_UNITS", "Unit", "UnitError", "IncompatibleUnitsError", "parse_unit", "unit_from_fmpy",
           "conversion", "dimension_string"]

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitError(ValueError):
    """A unit cannot be understood."""


class IncompatibleUnitsError(UnitError):
    """Two units have different dimensions."""


@dataclass(frozen=True)
class Unit:
    """A unit: its name, the exponents of the SI base units (None: unknown) and the map to SI."""

    name: str
    exponents: tuple[int, ...] | None
    factor: float = 1.0
    offset: float = 0.0

    @property
    def known(self) -> bool:
        return self.exponents is not None

    def same_dimension(self, other: "Unit") -> bool:
        return self.known and other.known and self.exponents == other.exponents

    def __str__(self) -> str:
        return self.name


def dimension_string(exponents: tuple[int, ...] | None) -> str:
    """``kg.m2.s-2`` style rendering of base-unit exponents (``1`` for dimensionless)."""
    if exponents is None:
        return "?"
    parts = [b if e == 1 else f"{b}{e}" for b, e in zip(BASE_UNITS, exponents) if e]
    return ".".join(parts) if parts else "1"


def _dim(**exps: int) -> tuple[int, ...]:
    return tuple(exps.get(b, 0) for b in BASE_UNITS)


# atom -> (exponents, factor, offset)
_ATOMS: dict[str, tuple[tuple[int, ...], float, float]] = {
    "1": (_dim(), 1.0, 0.0), "-": (_dim(), 1.0, 0.0), "%": (_dim(), 0.01, 0.0),
    "kg": (_dim(kg=1), 1.0, 0.0), "g": (_dim(kg=1), 1e-3, 0.0), "t": (_dim(kg=1), 1e3, 0.0),
    "m": (_dim(m=1), 1.0, 0.0), "mm": (_dim(m=1), 1e-3, 0.0), "um": (_dim(m=1), 1e-6, 0.0),
    "cm": (_dim(m=1), 1e-2, 0.0), "km": (_dim(m=1), 1e3, 0.0),
    "s": (_dim(s=1), 1.0, 0.0), "ms": (_dim(s=1), 1e-3, 0.0), "us": (_dim(s=1), 1e-6, 0.0),
    "min": (_dim(s=1), 60.0, 0.0), "h": (_dim(s=1), 3600.0, 0.0),
    "A": (_dim(A=1), 1.0, 0.0), "K": (_dim(K=1), 1.0, 0.0), "degC": (_dim(K=1), 1.0, 273.15),
    "mol": (_dim(mol=1), 1.0, 0.0), "cd": (_dim(cd=1), 1.0, 0.0),
    "rad": (_dim(rad=1), 1.0, 0.0), "deg": (_dim(rad=1), math.pi / 180.0, 0.0),
    "rev": (_dim(rad=1), 2.0 * math.pi, 0.0), "rpm": (_dim(rad=1, s=-1), 2.0 * math.pi / 60.0, 0.0),
    "Hz": (_dim(s=-1), 1.0, 0.0),
    "N": (_dim(kg=1, m=1, s=-2), 1.0, 0.0), "kN": (_dim(kg=1, m=1, s=-2), 1e3, 0.0),
    "Pa": (_dim(kg=1, m=-1, s=-2), 1.0, 0.0), "kPa": (_dim(kg=1, m=-1, s=-2), 1e3, 0.0),
    "MPa": (_dim(kg=1, m=-1, s=-2), 1e6, 0.0), "bar": (_dim(kg=1, m=-1, s=-2), 1e5, 0.0),
    "J": (_dim(kg=1, m=2, s=-2), 1.0, 0.0), "kJ": (_dim(kg=1, m=2, s=-2), 1e3, 0.0),
    "W": (_dim(kg=1, m=2, s=-3), 1.0, 0.0), "kW": (_dim(kg=1, m=2, s=-3), 1e3, 0.0),
    "V": (_dim(kg=1, m=2, s=-3, A=-1), 1.0, 0.0), "L": (_dim(m=3), 1e-3, 0.0),
}
# whole names that the atom grammar does not cover
_NAMES: dict[str, tuple[tuple[int, ...], float, float]] = {
    "km/h": (_dim(m=1, s=-1), 1000.0 / 3600.0, 0.0),
    "kph": (_dim(m=1, s=-1), 1000.0 / 3600.0, 0.0),
    "L/min": (_dim(m=3, s=-1), 1e-3 / 60.0, 0.0),
}
_ATOM_RE = re.compile(r"^([A-Za-z%]+|1|-)(-?\d+)?$")


def _parse_product(text: str) -> tuple[tuple[int, ...], float]:
    exps = [0] * len(BASE_UNITS)
    factor = 1.0
    for atom in text.split("."):
        m = _ATOM_RE.match(atom.strip())
        if not m or m.group(1) not in _ATOMS:
            raise UnitError(f"unknown unit atom {atom!r}")
        e, f, off = _ATOMS[m.group(1)]
        if off:
            raise UnitError(f"the affine unit {m.group(1)!r} cannot be part of a product")
        p = int(m.group(2)) if m.group(2) else 1
        for i, x in enumerate(e):
            exps[i] += x * p
        factor *= f ** p
    return tuple(exps), factor


def parse_unit(name: str) -> Unit:
    """Parse a unit name into exponents, factor and offset (raises UnitError)."""
    text = name.strip()
    if text in _NAMES:
        e, f, o = _NAMES[text]
        return Unit(name, e, f, o)
    m = _ATOM_RE.match(text)
    if m and m.group(1) in _ATOMS and not m.group(2):
        e, f, o = _ATOMS[m.group(1)]
        return Unit(name, e, f, o)
    num, _, den = text.partition("/")
    if "/" in den:
        raise UnitError(f"unit {name!r}: at most one '/'")
    e1, f1 = _parse_product(num)
    if den:
        e2, f2 = _parse_product(den)
        return Unit(name, tuple(a - b for a, b in zip(e1, e2)), f1 / f2, 0.0)
    return Unit(name, e1, f1, 0.0)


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


def conversion(src: Unit, dst: Unit) -> tuple[float, float] | None:
    """(factor, offset) with ``v_dst = factor * v_src + offset``; None when no conversion is needed.

    Raises IncompatibleUnitsError when the dimensions differ (or are unknown and the names differ).
    """
    if src.name == dst.name:
        return None
    if not (src.known and dst.known):
        unknown = src.name if not src.known else dst.name
        raise IncompatibleUnitsError(f"cannot convert {src.name!r} to {dst.name!r}: "
                                     f"unit {unknown!r} is not defined")
    if src.exponents != dst.exponents:
        raise IncompatibleUnitsError(
            f"{src.name!r} ({dimension_string(src.exponents)}) and {dst.name!r} "
            f"({dimension_string(dst.exponents)}) have different dimensions")
    factor = src.factor / dst.factor
    offset = (src.offset - dst.offset) / dst.factor
    if factor == 1.0 and offset == 0.0:
        return None
    return factor, offset
