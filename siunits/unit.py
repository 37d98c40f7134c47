"""Units: a unit string parsed into SI base-unit exponents with the affine map to SI, and the
conversion between two units.

A unit string is a product of atoms of :data:`siunits.table.ATOMS` separated by ``.``, with at
most one ``/`` (``N.m``, ``m/s2``, ``kg.m2``, ``N.s/m``, ``1/s``, ``m3/rev``); each atom may carry
an integer exponent (``m2``, ``s-1``). The whole strings ``""`` and ``-`` mean ``1``
(dimensionless). The factor of a product is the product of its atoms' factors raised to their
exponents, that of a quotient the numerator's divided by the denominator's.

A value ``v`` in unit ``u`` is ``u.factor * v + u.offset`` in SI base units; a conversion from
unit ``a`` to unit ``b`` is the affine map ``v_b = factor * v_a + offset`` (the form of SSP's
``ssc:LinearTransformation``).
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from .table import ATOMS, BASE_UNITS

__all__ = ["Unit", "UnitError", "IncompatibleUnitsError", "parse_unit", "conversion", "dimension_string"]


class UnitError(ValueError):
    """A unit string cannot be parsed, or a unit is not defined."""


class IncompatibleUnitsError(UnitError):
    """Two units have different (or unknown) dimensions: no conversion between them."""


def dimension_string(exponents: tuple[int, ...] | None) -> str:
    """``kg.m2.s-2`` style rendering of base-unit exponents (``1``: dimensionless, ``?``: unknown)."""
    if exponents is None:
        return "?"
    parts = [b if e == 1 else f"{b}{e}" for b, e in zip(BASE_UNITS, exponents) if e]
    return ".".join(parts) if parts else "1"


@dataclass(frozen=True)
class Unit:
    """A unit: its name, the exponents of :data:`BASE_UNITS` (None: unknown, a name nothing
    defines) and the affine map to SI: ``v_SI = factor * v + offset``."""

    name: str
    exponents: tuple[int, ...] | None
    factor: float = 1.0
    offset: float = 0.0

    @property
    def known(self) -> bool:
        """The dimension is known."""
        return self.exponents is not None

    @property
    def dimensionless(self) -> bool:
        """Known, with no base-unit exponent (``1``, ``%``)."""
        return self.known and not any(self.exponents)

    def compatible(self, other: "Unit") -> bool:
        """Same known dimension (convertible by factor and offset)."""
        return self.known and other.known and self.exponents == other.exponents

    def conversion_to(self, other: "Unit") -> tuple[float, float]:
        """(factor, offset) with ``value_in_other = factor * value_in_self + offset``; raises
        :class:`IncompatibleUnitsError` when the dimensions differ or one is unknown."""
        if not (self.known and other.known):
            unknown = self.name if not self.known else other.name
            raise IncompatibleUnitsError(f"cannot convert {self.name!r} to {other.name!r}: "
                                         f"unit {unknown!r} is not defined")
        if self.exponents != other.exponents:
            raise IncompatibleUnitsError(
                f"{self.name!r} ({dimension_string(self.exponents)}) and {other.name!r} "
                f"({dimension_string(other.exponents)}) have different dimensions")
        return self.factor / other.factor, (self.offset - other.offset) / other.factor

    def base_unit_exponents(self) -> dict[str, int]:
        """Non-zero exponents by base-unit name (the attributes of an FMI ``BaseUnit`` element)."""
        return {b: e for b, e in zip(BASE_UNITS, self.exponents or ()) if e}

    def __str__(self) -> str:
        return self.name


def conversion(src: Unit, dst: Unit) -> tuple[float, float] | None:
    """(factor, offset) with ``v_dst = factor * v_src + offset``; None when no conversion is
    needed (same name, or factor 1 and offset 0). Raises :class:`IncompatibleUnitsError` when
    the dimensions differ or one is unknown and the names differ."""
    if src.name == dst.name:
        return None
    factor, offset = src.conversion_to(dst)
    if factor == 1.0 and offset == 0.0:
        return None
    return factor, offset


_ATOM_RE = re.compile(r"^([A-Za-z%]+)(-?\d+)?$|^(1)$")


def _product(text: str, part: str) -> tuple[list[int], float, float]:
    """Exponents, factor and offset of ``part``, a ``.``-separated product of atoms of the unit
    ``text`` (stripped; an offset only where ``part`` is the whole of ``text``, one atom, no
    exponent)."""
    exps, factor, offset = [0] * len(BASE_UNITS), 1.0, 0.0
    for atom in (a.strip() for a in part.split(".")):
        if not atom:
            raise UnitError(f"unit {text!r}: an empty factor (two '.' or a '.' at an end)")
        m = _ATOM_RE.match(atom)
        name = (m.group(1) or m.group(3)) if m else None
        if name not in ATOMS:
            raise UnitError(f"unit {text!r}: unknown unit {atom!r}")
        a_exps, a_factor, offset = ATOMS[name]
        if offset and (m.group(2) or atom != text):
            raise UnitError(f"unit {text!r}: the affine unit {name!r} (it has an offset) "
                            "stands only alone, without exponent, product or quotient")
        power = int(m.group(2) or 1)
        exps = [e + power * ae for e, ae in zip(exps, a_exps)]
        factor *= a_factor**power
    return exps, factor, offset


@functools.cache
def parse_unit(text: str) -> Unit:
    """The :class:`Unit` of a unit string (its ``name`` is ``text`` as given); raises
    :class:`UnitError` with a one-line message naming the string and what is wrong. Results are
    cached (a Unit is immutable)."""
    s = text.strip()
    if s in ("", "-"):
        s = "1"
    num, slash, den = s.partition("/")
    if "/" in den:
        raise UnitError(f"unit {text!r}: at most one '/' is allowed")
    if slash and not (num.strip() and den.strip()):
        raise UnitError(f"unit {text!r}: a '/' needs a unit on each side (write 1/s for s-1)")
    exps, factor, offset = _product(s, num)
    if slash:
        d_exps, d_factor, _ = _product(s, den)
        exps, factor = [a - b for a, b in zip(exps, d_exps)], factor / d_factor
    return Unit(text, tuple(exps), factor, offset)
