"""Units: parse unit strings into SI base-unit exponents with a factor and offset.

A unit string is a product of atoms separated by ``.`` with at most one ``/``;
each atom may carry an integer exponent (``m2``, ``s-1``). Examples: ``N.m``,
``m/s2``, ``m3/s``, ``kg.m2``, ``rad/s``, ``rpm``, ``km/h``, ``1`` (dimensionless).

The base units are those of FMI 2.0 ``BaseUnit``: kg, m, s, A, K, mol, cd, rad.
A value ``v`` in unit ``u`` is ``v * u.factor + u.offset`` in SI base units.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitError(ValueError):
    """A unit string cannot be parsed."""


def _dim(**exps: int) -> tuple[int, ...]:
    return tuple(exps.get(b, 0) for b in BASE_UNITS)


# atom -> (exponents, factor, offset)
_ATOMS: dict[str, tuple[tuple[int, ...], float, float]] = {
    "1": (_dim(), 1.0, 0.0),
    "kg": (_dim(kg=1), 1.0, 0.0),
    "g": (_dim(kg=1), 1e-3, 0.0),
    "m": (_dim(m=1), 1.0, 0.0),
    "mm": (_dim(m=1), 1e-3, 0.0),
    "um": (_dim(m=1), 1e-6, 0.0),
    "cm": (_dim(m=1), 1e-2, 0.0),
    "km": (_dim(m=1), 1e3, 0.0),
    "s": (_dim(s=1), 1.0, 0.0),
    "ms": (_dim(s=1), 1e-3, 0.0),
    "min": (_dim(s=1), 60.0, 0.0),
    "h": (_dim(s=1), 3600.0, 0.0),
    "A": (_dim(A=1), 1.0, 0.0),
    "K": (_dim(K=1), 1.0, 0.0),
    "degC": (_dim(K=1), 1.0, 273.15),
    "mol": (_dim(mol=1), 1.0, 0.0),
    "cd": (_dim(cd=1), 1.0, 0.0),
    "rad": (_dim(rad=1), 1.0, 0.0),
    "deg": (_dim(rad=1), math.pi / 180.0, 0.0),
    "rev": (_dim(rad=1), 2.0 * math.pi, 0.0),
    "rpm": (_dim(rad=1, s=-1), 2.0 * math.pi / 60.0, 0.0),
    "Hz": (_dim(s=-1), 1.0, 0.0),
    "N": (_dim(kg=1, m=1, s=-2), 1.0, 0.0),
    "kN": (_dim(kg=1, m=1, s=-2), 1e3, 0.0),
    "Pa": (_dim(kg=1, m=-1, s=-2), 1.0, 0.0),
    "kPa": (_dim(kg=1, m=-1, s=-2), 1e3, 0.0),
    "MPa": (_dim(kg=1, m=-1, s=-2), 1e6, 0.0),
    "bar": (_dim(kg=1, m=-1, s=-2), 1e5, 0.0),
    "J": (_dim(kg=1, m=2, s=-2), 1.0, 0.0),
    "kJ": (_dim(kg=1, m=2, s=-2), 1e3, 0.0),
    "W": (_dim(kg=1, m=2, s=-3), 1.0, 0.0),
    "kW": (_dim(kg=1, m=2, s=-3), 1e3, 0.0),
    "L": (_dim(m=3), 1e-3, 0.0),
}

_ATOM_RE = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


@dataclass(frozen=True)
class Unit:
    """A parsed unit: its string, SI base exponents, and the affine map to SI."""

    name: str
    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0

    @property
    def dimensionless(self) -> bool:
        return not any(self.exponents)

    def compatible(self, other: "Unit") -> bool:
        """Same physical dimension (convertible by factor and offset)."""
        return self.exponents == other.exponents

    def conversion_to(self, other: "Unit") -> tuple[float, float]:
        """(factor, offset) with ``value_in_other = factor * value_in_self + offset``."""
        if not self.compatible(other):
            raise UnitError(f"cannot convert '{self.name}' to '{other.name}': different dimensions")
        f = self.factor / other.factor
        o = (self.offset - other.offset) / other.factor
        return f, o

    def base_unit_exponents(self) -> dict[str, int]:
        """Non-zero exponents by base-unit name (as in an FMI ``BaseUnit`` element)."""
        return {b: e for b, e in zip(BASE_UNITS, self.exponents) if e}


_cache: dict[str, Unit] = {}


def parse_unit(text: str) -> Unit:
    """Parse a unit string; raise :class:`UnitError` naming the string when it is unknown."""
    if text in _cache:
        return _cache[text]
    s = text.strip()
    if s in ("", "-"):
        s = "1"
    num, slash, den = s.partition("/")
    if "/" in den:
        raise UnitError(f"unit '{text}': at most one '/' is allowed")
    exps = [0] * len(BASE_UNITS)
    factor, offset, n_atoms = 1.0, 0.0, 0
    for part, sign in ((num, 1), (den, -1)):
        if sign < 0 and slash and not part:
            raise UnitError(f"unit '{text}': nothing after '/'")
        for atom in filter(None, part.split(".")):
            m = _ATOM_RE.match(atom)
            if atom == "1":
                continue
            if not m or m.group(1) not in _ATOMS:
                raise UnitError(f"unit '{text}': unknown unit '{atom}'")
            a_exps, a_factor, a_offset = _ATOMS[m.group(1)]
            power = sign * int(m.group(2) or 1)
            exps = [e + power * ae for e, ae in zip(exps, a_exps)]
            factor *= a_factor**power
            offset = a_offset
            n_atoms += 1
    if offset and n_atoms != 1:
        raise UnitError(f"unit '{text}': an offset unit cannot be combined with others")
    unit = Unit(text, tuple(exps), factor, offset)
    _cache[text] = unit
    return unit
