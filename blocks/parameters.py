"""The catalog of the nominal parameters (``blocks/data/nominal.toml``) and overrides of it.

The catalog is the one source of each nominal parameter's value, unit, physical range
(inclusive ``min``, ``max``), description and source. A block parameter declared with a key
(:class:`blocks.core.Parameter`) takes its unit, range and description from here; a block may
narrow the range with a stated reason, never widen it.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from .errors import ParameterError
from .units import UnitError, parse_unit

NOMINAL_FILE = Path(__file__).with_name("data") / "nominal.toml"

#: the fields of a catalog entry: numbers, then strings
_NUMBERS = ("value", "min", "max")
_TEXTS = ("unit", "symbol", "description", "source", "range_basis")


@dataclass(frozen=True)
class CatalogEntry:
    """One nominal parameter: ``value`` in ``unit`` (SI), its physical range [``min``, ``max``]
    (same unit), the paper's ``symbol``, a ``description``, the ``source`` of the value and the
    ``range_basis`` (why the range is what it is); ``section`` groups the keys in the file."""

    key: str
    section: str
    value: float
    unit: str
    min: float
    max: float
    symbol: str
    description: str
    source: str
    range_basis: str


def _entry(path: Path, section: str, key: str, fields) -> CatalogEntry:
    where = f"parameter file {path}: [{section}.{key}]"
    if not isinstance(fields, dict):
        raise ParameterError(f"{where} must be a table with the fields {', '.join(_NUMBERS + _TEXTS)}")
    missing = [f for f in _NUMBERS + _TEXTS if f not in fields]
    unknown = sorted(set(fields) - set(_NUMBERS + _TEXTS))
    if missing or unknown:
        raise ParameterError(f"{where}: " + "; ".join(
            ([f"missing field(s) {', '.join(missing)}"] if missing else [])
            + ([f"unknown field(s) {', '.join(unknown)}"] if unknown else [])))
    for name in _NUMBERS:
        v = fields[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(f"{where} {name} = {v!r} is not a finite number")
    for name in _TEXTS:
        if not isinstance(fields[name], str) or not fields[name].strip():
            raise ParameterError(f"{where} {name} = {fields[name]!r} is not a non-empty string")
    try:
        parse_unit(fields["unit"])
    except UnitError as exc:
        raise ParameterError(f"{where} unit: {exc}") from None
    value, lo, hi = (float(fields[n]) for n in _NUMBERS)
    if not lo <= value <= hi:
        raise ParameterError(f"{where} value = {value:g} {fields['unit']} lies outside its range "
                             f"[{lo:g}, {hi:g}]")
    return CatalogEntry(key, section, value, fields["unit"], lo, hi,
                        *(fields[n] for n in _TEXTS[1:]))


def load_catalog(path: str | Path = NOMINAL_FILE) -> dict[str, CatalogEntry]:
    """Read a catalog file (TOML, one table ``[section.key]`` per parameter) into
    ``{key: CatalogEntry}``; a bad file is one :class:`ParameterError` naming file, key and field.
    Sections only group the keys; a key must be unique across sections."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            tree = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"parameter file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"parameter file {path}: {exc}") from None
    entries: dict[str, CatalogEntry] = {}
    for section, table in tree.items():
        if not isinstance(table, dict):
            raise ParameterError(f"parameter file {path}: '{section}' must be a section of keys")
        for key, fields in table.items():
            if key in entries:
                raise ParameterError(f"parameter file {path}: key '{key}' appears in two sections")
            entries[key] = _entry(path, section, key, fields)
    return entries


@lru_cache(maxsize=1)
def catalog() -> Mapping[str, CatalogEntry]:
    """The catalog of ``blocks/data/nominal.toml`` (read once; a read-only mapping)."""
    return MappingProxyType(load_catalog(NOMINAL_FILE))


def catalog_entry(key: str) -> CatalogEntry:
    """The catalog entry of ``key``; an unknown key is a :class:`ParameterError` naming it."""
    try:
        return catalog()[key]
    except KeyError:
        raise ParameterError(f"parameter file {NOMINAL_FILE}: no key '{key}' in the catalog") from None


def load_parameter_set(path: str | Path = NOMINAL_FILE) -> dict[str, float]:
    """The values of a catalog file as a flat ``{key: value}`` dict (SI units)."""
    return {key: entry.value for key, entry in load_catalog(path).items()}


def nominal_parameters() -> dict[str, float]:
    """The nominal parameter set of MODEL.md section 10 (a fresh copy)."""
    return {key: entry.value for key, entry in catalog().items()}


def with_overrides(base: Mapping[str, float], overrides: Mapping[str, float]) -> dict[str, float]:
    """``base`` updated by ``overrides``; an unknown key is refused, naming it."""
    unknown = sorted(k for k in overrides if k not in base)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(base))}")
    merged = dict(base)
    merged.update({k: float(v) for k, v in overrides.items()})
    return merged
