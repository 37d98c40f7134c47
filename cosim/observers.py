"""Result recording: time series to ``timeseries.csv`` and ``timeseries.parquet`` as the run goes.

:class:`TimeSeriesRecorder` takes one row per recording instant (a ``time`` value and the chosen
variables, read from the master's published-output arrays by precomputed indices: one ``numpy.take``
per kind per row). Rows go into a preallocated block; a full block (or one older than
``flush_seconds``) is appended to the CSV file and written as a Parquet row group, so a run that
fails at time t has everything up to its last flush on disk, and :meth:`close` (called on success
and on failure) writes the rest. Columns are named ``component.variable`` plus ``time``; Real
columns are float64, Integer int64 and Boolean bool in Parquet, with the unit of each column in
the Parquet field metadata (``unit``) and in the CSV's first line ``# units: ...`` (as the project's
other result tables).

:func:`read_timeseries` reads a results folder back (Parquet if present, else CSV).
"""
from __future__ import annotations

import csv
import io
import os
import time as _time
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["TimeSeriesRecorder", "TimeSeries", "read_timeseries"]


class TimeSeries:
    """An in-memory result table: ``time``, columns by name, units."""

    def __init__(self, columns: Sequence[str], data: np.ndarray, units: dict[str, str] | None = None,
                 types: dict[str, str] | None = None):
        self.columns = list(columns)
        self.data = data
        self.units = dict(units or {})
        self.types = dict(types or {})
        self._index = {c: i for i, c in enumerate(self.columns)}

    @property
    def time(self) -> np.ndarray:
        return self.data[:, 0]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self._index[name]]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.data)

    def to_dict(self) -> dict[str, np.ndarray]:
        return {c: self.data[:, i] for i, c in enumerate(self.columns)}


class TimeSeriesRecorder:
    """Records rows ``[time, values...]`` and writes them to ``output_dir`` as the run goes.

    ``sources``: per column (after ``time``) a pair ``(array, index)``: the value is
    ``array[index]`` at each :meth:`record`; the arrays are the master's published-output arrays
    (they must not be reallocated). ``units`` and ``types`` (``Real``/``Integer``/``Boolean``) per
    column. ``output_dir=None`` keeps the rows in memory only.
    """

    def __init__(self, columns: Sequence[str], sources: Sequence[tuple[np.ndarray, int]],
                 units: Sequence[str | None] = (), types: Sequence[str] = (), output_dir: str | os.PathLike | None = None,
                 block_rows: int = 4096, flush_seconds: float = 2.0, keep_in_memory: bool = True,
                 formats: Sequence[str] = ("csv", "parquet")):
        self.columns = ["time"] + list(columns)
        self.units = ["s"] + [u or "" for u in (list(units) + [None] * len(columns))[:len(columns)]]
        self.types = ["Real"] + list((list(types) + ["Real"] * len(columns))[:len(columns)])
        self.output_dir = Path(output_dir) if output_dir is not None else None
        self.block_rows = int(block_rows)
        self.flush_seconds = float(flush_seconds)
        self.keep = keep_in_memory
        self.formats = tuple(formats)
        # group the sources by array so a row is one take per array
        groups: dict[int, tuple[np.ndarray, list[int], list[int]]] = {}
        for col, (arr, i) in enumerate(sources, start=1):
            g = groups.setdefault(id(arr), (arr, [], []))
            g[1].append(int(i))
            g[2].append(col)
        self._groups = [(arr, np.array(idx, dtype=np.intp), np.array(cols, dtype=np.intp))
                        for arr, idx, cols in groups.values()]
        self._contiguous = [(arr, idx, cols, _as_slice(cols)) for arr, idx, cols in self._groups]
        self._block = np.empty((self.block_rows, len(self.columns)))
        self._n = 0
        self._blocks: list[np.ndarray] = []
        self._rows_written = 0
        self._last_flush = _time.perf_counter()
        self._csv = None
        self._pq = None
        self._schema = None
        self.closed = False
        if self.output_dir is not None:
            self.output_dir.mkdir(parents=True, exist_ok=True)
            if "csv" in self.formats:
                self._csv = open(self.output_dir / "timeseries.csv", "w", newline="")
                self._csv.write("# units: " + ",".join(self.units) + "\n")
                csv.writer(self._csv).writerow(self.columns)
                self._csv.flush()
            if "parquet" in self.formats:
                import pyarrow as pa
                import pyarrow.parquet as pq
                arrow = {"Real": pa.float64(), "Integer": pa.int64(), "Boolean": pa.bool_()}
                fields = [pa.field(c, arrow.get(t, pa.float64()), metadata={"unit": u})
                          for c, t, u in zip(self.columns, self.types, self.units)]
                self._schema = pa.schema(fields)
                self._pq = pq.ParquetWriter(str(self.output_dir / "timeseries.parquet"), self._schema)

    @property
    def rows(self) -> int:
        return self._rows_written + self._n

    @property
    def last_time(self) -> float | None:
        if self._n:
            return float(self._block[self._n - 1, 0])
        if self._blocks:
            return float(self._blocks[-1][-1, 0])
        return None

    def record(self, t: float) -> None:
        """Append a row at time ``t`` with the current values of the sources."""
        row = self._block[self._n]
        row[0] = t
        for arr, idx, cols, sl in self._contiguous:
            if sl is not None:
                row[sl] = arr[idx]
            else:
                row[cols] = arr[idx]
        self._n += 1
        if self._n == self.block_rows or (_time.perf_counter() - self._last_flush) > self.flush_seconds:
            self.flush()

    def free_rows(self) -> np.ndarray:
        """The free rows of the current block (a C-contiguous float64 view, at least one row):
        a writer that fills rows itself (``time`` then the columns) calls :meth:`commit` after."""
        return self._block[self._n:]

    def commit(self, rows: int) -> None:
        """``rows`` rows written into :meth:`free_rows` are part of the results (flushed as
        :meth:`record` flushes)."""
        if rows <= 0:
            return
        if self._n + rows > self.block_rows:
            raise ValueError(f"commit of {rows} rows: only {self.block_rows - self._n} were free")
        self._n += rows
        if self._n == self.block_rows or (_time.perf_counter() - self._last_flush) > self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows to disk (CSV append, one Parquet row group)."""
        n = self._n
        self._last_flush = _time.perf_counter()
        if n == 0:
            return
        block = self._block[:n].copy()
        self._n = 0
        if self.keep:
            self._blocks.append(block)
        self._rows_written += n
        if self._csv is not None:
            buf = io.StringIO()
            int_cols = [i for i, t in enumerate(self.types) if t in ("Integer", "Boolean")]
            if int_cols:
                fmt = ["%d" if i in int_cols else "%.17g" for i in range(len(self.columns))]
                np.savetxt(buf, block, delimiter=",", fmt=fmt)
            else:
                np.savetxt(buf, block, delimiter=",", fmt="%.17g")
            self._csv.write(buf.getvalue())
            self._csv.flush()
        if self._pq is not None:
            import pyarrow as pa
            arrays = []
            for i, t in enumerate(self.types):
                col = block[:, i]
                if t == "Integer":
                    arrays.append(pa.array(col.astype(np.int64)))
                elif t == "Boolean":
                    arrays.append(pa.array(col != 0))
                else:
                    arrays.append(pa.array(col))
            self._pq.write_table(pa.Table.from_arrays(arrays, schema=self._schema))

    def close(self) -> None:
        """Flush and close the files (safe to call twice)."""
        if self.closed:
            return
        try:
            self.flush()
        finally:
            self.closed = True
            if self._csv is not None:
                self._csv.close()
            if self._pq is not None:
                self._pq.close()

    def table(self) -> TimeSeries:
        """The rows recorded so far (flushed and buffered) as a :class:`TimeSeries`."""
        blocks = list(self._blocks)
        if self._n:
            blocks.append(self._block[:self._n].copy())
        data = np.vstack(blocks) if blocks else np.empty((0, len(self.columns)))
        return TimeSeries(self.columns, data, dict(zip(self.columns, self.units)),
                          dict(zip(self.columns, self.types)))


def _as_slice(cols: np.ndarray):
    if len(cols) and np.all(np.diff(cols) == 1):
        return slice(int(cols[0]), int(cols[-1]) + 1)
    return None


def read_timeseries(path: str | os.PathLike) -> TimeSeries:
    """Read ``timeseries.parquet`` (or ``timeseries.csv``) from a results folder or a file."""
    p = Path(path)
    if p.is_dir():
        pq_file, csv_file = p / "timeseries.parquet", p / "timeseries.csv"
    else:
        pq_file, csv_file = (p, None) if p.suffix == ".parquet" else (None, p)
    if pq_file is not None and pq_file.is_file():
        import pyarrow.parquet as pq
        table = pq.read_table(str(pq_file))
        cols = table.column_names
        data = np.column_stack([table.column(c).to_numpy().astype(float) for c in cols]) if table.num_rows \
            else np.empty((0, len(cols)))
        units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
        return TimeSeries(cols, data, units)
    if csv_file is None or not csv_file.is_file():
        raise FileNotFoundError(f"no timeseries.parquet or timeseries.csv in {p}")
    with open(csv_file) as fh:
        first = fh.readline()
        units = first[len("# units: "):].strip().split(",") if first.startswith("# units:") else None
        header = next(csv.reader([fh.readline() if units is not None else first]))
        rest = fh.read()
    data = np.loadtxt(io.StringIO(rest), delimiter=",", ndmin=2) if rest.strip() else np.empty((0, len(header)))
    return TimeSeries(header, data, dict(zip(header, units)) if units else None)
