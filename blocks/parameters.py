"""The nominal parameter set (``blocks/data/nominal.toml``) and overrides of it."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Mapping

from .core import ParameterError

NOMINAL_FILE = Path(__file__).with_name("data") / "nominal.toml"


def load_parameter_set(path: str | Path = NOMINAL_FILE) -> dict[str, float]:
    """Load a parameter file (TOML, SI units) into a flat ``{key: value}`` dict.

    Sections only group the keys; a key must be unique across sections."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            tree = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"parameter file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"parameter file {path}: {exc}") from None
    flat: dict[str, float] = {}
    for section, entries in tree.items():
        if not isinstance(entries, dict):
            raise ParameterError(f"parameter file {path}: '{section}' must be a section of keys")
        for key, value in entries.items():
            if key in flat:
                raise ParameterError(f"parameter file {path}: key '{key}' appears in two sections")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"parameter file {path}: [{section}] {key} = {value!r} is not a finite number")
            flat[key] = float(value)
    return flat


def nominal_parameters() -> dict[str, float]:
    """The nominal parameter set of MODEL.md section 10 (a fresh copy)."""
    return load_parameter_set(NOMINAL_FILE)


def with_overrides(base: Mapping[str, float], overrides: Mapping[str, float]) -> dict[str, float]:
    """``base`` updated by ``overrides``; an unknown key is refused, naming it."""
    unknown = sorted(k for k in overrides if k not in base)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(base))}")
    merged = dict(base)
    merged.update({k: float(v) for k, v in overrides.items()})
    return merged
