"""The master's rules for the variable types of FMI 2.0 and 3.0 in connections and parameter values,
written once (the system check, :mod:`cosim.ssp.system_check`, applies them; docs/cosim.md states them).

A connection joins two variables of one exchange kind (:data:`cosim.fmi.fmu_description.KIND_OF_TYPE`):

* **Real**: FMI 2.0 Real, FMI 3.0 Float32 and Float64. Float64 (or Real) into Float32 rounds to
  the nearest float32: a warning at check time.
* **Integer**: FMI 2.0 Integer and Enumeration, FMI 3.0 Int8, UInt8, Int16, UInt16, Int32 and
  Enumeration. An output whose range is wider than the input's (Int32 into Int8, Int8 into
  UInt8, ...) is a warning at check time, and each value is range-checked when it is set (a value
  out of the input's range stops the run with an error naming the input and the value).
* **Int64**: FMI 3.0 UInt32 and Int64 (the same range rule). **UInt64**: FMI 3.0 UInt64.
* **Boolean**: FMI 2.0 and 3.0 Boolean.

Variables of different kinds (a UInt64 into an Int32, an Int64 into a Float64, ...) are refused at
check time: a silent overflow or rounding would be worse than an explicit conversion component.
String and Binary variables are not connected (they are set and read by value).

A parameter or start value (:func:`parse_typed`, :func:`finite_float`) of a float type must be
finite (NaN and infinities are refused, as is a Float32 value beyond float32's range); an integer
value must lie in its type's range (:data:`INTEGER_RANGES`: FMI 2.0 Integer and Enumeration are
Int32, so 4294967301 is refused rather than wrapped to 5).
"""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["connection_notes", "parse_typed", "finite_float", "INTEGER_RANGES"]

#: the value range of each integer type (FMI 2.0 Integer and Enumeration are Int32)
INTEGER_RANGES = {"Integer": (-2 ** 31, 2 ** 31 - 1), "Enumeration": (-2 ** 31, 2 ** 31 - 1),
                  **{t: (int(np.iinfo(t.lower()).min), int(np.iinfo(t.lower()).max))
                     for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")}}
_FLOAT_BITS = {"Real": 64, "Float64": 64, "Float32": 32}


def connection_notes(src_type: str, dst_type: str) -> str | None:
    """The warning of a connection from a ``src_type`` output to a ``dst_type`` input of one kind
    (module docstring), or None."""
    if src_type in _FLOAT_BITS and dst_type in _FLOAT_BITS and _FLOAT_BITS[src_type] > _FLOAT_BITS[dst_type]:
        return f"{src_type} into {dst_type}: the values are rounded to {dst_type} precision"
    a, b = INTEGER_RANGES.get(src_type), INTEGER_RANGES.get(dst_type)
    if a and b and (a[0] < b[0] or a[1] > b[1]):
        return (f"{src_type} into {dst_type}: a value outside [{b[0]}, {b[1]}] stops the run when it is set "
                f"(range-checked, never wrapped)")
    return None


def finite_float(text: Any, t: str = "Float64") -> float:
    """``text`` as a finite float of type ``t`` (Real, Float64, Float32); ValueError for NaN, an
    infinity, or a value that overflows ``t``."""
    value = float(text.strip() if isinstance(text, str) else text)
    if not np.isfinite(value):
        raise ValueError(f"{text!r} is not a finite number ({t} parameters and start values must be finite)")
    if t == "Float32" and abs(value) > float(np.finfo(np.float32).max):
        raise ValueError(f"{text!r} is out of the range of Float32 (at most {float(np.finfo(np.float32).max):.9g})")
    return value


def parse_typed(text: Any, t: str) -> Any:
    """A value of FMI 3.0 type ``t`` (Float32/64, the integers, Binary as hex text or bytes) from text
    or a Python value; ValueError when it is not one (an integer out of the type's range included)."""
    if t == "Binary":
        if isinstance(text, (bytes, bytearray)):
            return bytes(text)
        s = str(text).strip()
        s = s[2:] if s.lower().startswith("0x") else s
        try:
            return bytes.fromhex(s)
        except ValueError:
            raise ValueError(f"{text!r} is not hexadecimal binary data (e.g. 0badc0de)") from None
    if t in ("Float32", "Float64"):
        return finite_float(text, t)
    lo_hi = INTEGER_RANGES.get(t)
    if lo_hi is not None:
        if isinstance(text, str):
            s = text.strip()
            value = int(s) if s.lstrip("+-").isdigit() else float(s)
        else:
            value = text
        if isinstance(value, float):
            if not value.is_integer():
                raise ValueError(f"{text!r} is not an integer")
            value = int(value)
        value = int(value)
        if not lo_hi[0] <= value <= lo_hi[1]:
            raise ValueError(f"{value} is out of the range [{lo_hi[0]}, {lo_hi[1]}] of {t}")
        return value
    raise ValueError(f"no parser for type {t}")
