"""How each variable type is kept in a result table, written to the CSV and to Parquet, and read
back (:mod:`cosim.observer.recorder` and :class:`~cosim.observer.recorder.TimeSeries`).

A table is one float64 block (a row per recorded instant). Real, Float32, Float64 and the integers
up to 32 bits are held as their float64 values (exact). The 64-bit integer kinds (FMI 3.0's
UInt32 and Int64 travel as Int64, UInt64 as UInt64: :data:`cosim.fmi.slave.KINDS`) are held **bit for
bit** (the int64/uint64 pattern stored in the float64 cell), so 2**64 - 1 survives; a column of
such a type is read through :func:`column_values`, never as a float.

Parquet gets each column's native type (:data:`ARROW_TYPES`: Float32 as float32, UInt64 as uint64,
Boolean as bool, String as string, Binary as binary; FMI 2.0 Integer as int64, as before); the CSV
writes integers and Booleans as integers (``%d``), floats with 17 significant digits (``%.17g``),
String as (CSV-quoted) text and Binary as hex. String and Binary values are not numbers: they are
kept as objects beside the float64 block (``TimeSeries.values``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["VALUE_TYPES", "BIT_TYPES", "ARROW_TYPES", "csv_format", "column_values", "source_view", "arrow_type",
           "arrow_array", "numpy_values", "stored_values"]

#: the variable types whose values are objects (str, bytes), not numbers: read per row from the FMU
VALUE_TYPES = ("String", "Binary")
#: the variable types whose values are held bit for bit in the float64 block, with their dtype
BIT_TYPES = {"Int64": np.int64, "UInt64": np.uint64, "UInt32": np.int64}
#: the Parquet (Arrow) type of each variable type (by name; a float64 column for the others)
ARROW_TYPES = {"Real": "float64", "Float64": "float64", "Float32": "float32", "Integer": "int64",
               "Enumeration": "int64", "Int8": "int8", "UInt8": "uint8", "Int16": "int16", "UInt16": "uint16",
               "Int32": "int32", "UInt32": "uint32", "Int64": "int64", "UInt64": "uint64", "Boolean": "bool",
               "String": "string", "Binary": "binary"}
_INTEGER = {"Integer", "Enumeration", "Boolean", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
            "UInt64"}


def csv_format(t: str) -> str:
    """The ``numpy.savetxt`` format of a column of type ``t``."""
    return "%d" if t in _INTEGER else "%.17g"


def arrow_type(t: str):
    """The pyarrow type of a column of type ``t``."""
    import pyarrow as pa
    name = ARROW_TYPES.get(t, "float64")
    return pa.bool_() if name == "bool" else pa.string() if name == "string" else getattr(pa, name)()


def arrow_array(values: np.ndarray, target):
    """``pyarrow.array(values, type=target)`` of a numeric or Boolean numpy array, built from its
    buffer: ``pyarrow.array`` asks pandas about every argument and so imports it (0.4 s of CPU in
    each command that writes Parquet). The same values and the same safe cast (an integer outside
    the target type's range is an ``ArrowInvalid``)."""
    import pyarrow as pa
    values = np.ascontiguousarray(values)
    if values.dtype == np.bool_:
        source, data = pa.bool_(), np.packbits(values, bitorder="little")
    else:
        source, data = pa.from_numpy_dtype(values.dtype), values
    array = pa.Array.from_buffers(source, len(values), [None, pa.py_buffer(data)])
    return array if array.type == target else array.cast(target)


def numpy_values(column) -> np.ndarray:
    """``column.to_numpy()`` of a pyarrow column (Array or ChunkedArray) of a numeric or Boolean type,
    read from its buffers: pyarrow's ``to_numpy`` imports pandas, as ``pyarrow.array`` does. A column
    with nulls (never written by the recorder) goes through pyarrow's own conversion."""
    import pyarrow as pa
    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if array.null_count:
        return array.to_numpy(zero_copy_only=False)
    dtype, n, offset = np.dtype(array.type.to_pandas_dtype()), len(array), array.offset
    data = array.buffers()[1]
    if n == 0 or data is None:
        return np.empty(0, dtype)
    if dtype == np.bool_:
        return np.unpackbits(np.frombuffer(data, np.uint8), bitorder="little")[offset:offset + n].astype(bool)
    return np.frombuffer(data, dtype, count=n, offset=offset * dtype.itemsize)


def source_view(array: np.ndarray) -> np.ndarray:
    """The array the recorder takes values from: a float64 view of a 64-bit integer array (bits
    copied, not values converted), the array itself otherwise."""
    if array.dtype in (np.int64, np.uint64):
        return array.view(np.float64)
    return array


def column_values(column: np.ndarray, t: str) -> np.ndarray:
    """The values of a table column of type ``t`` (a float64 column of the block) in their own
    dtype: the bits of a 64-bit integer type reinterpreted (UInt32 as int64), an integer type as
    int64, a Boolean as bool, a float as it is."""
    dtype = BIT_TYPES.get(t)
    if dtype is not None:
        return column.view(dtype)
    if t == "Boolean":
        return column != 0
    if t in _INTEGER:
        return column.astype(np.int64)
    if t == "Float32":
        return column.astype(np.float32)
    return column


def stored_values(values: np.ndarray, t: str) -> np.ndarray:
    """The float64 column of a table holding ``values`` of type ``t`` (read from Parquet): the bits
    of a 64-bit integer type, the values as float64 otherwise (the inverse of :func:`column_values`)."""
    dtype = BIT_TYPES.get(t)
    if dtype is not None:
        return np.ascontiguousarray(values, dtype=dtype).view(np.float64)
    return np.asarray(values).astype(float)
