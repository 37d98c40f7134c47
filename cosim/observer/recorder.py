"""The time-series files: :class:`TimeSeriesRecorder` writes ``timeseries.csv`` and
``timeseries.parquet`` as the run goes (used by :class:`cosim.observer.timeseries.TimeSeriesObserver`
and by any writer of results in the same format).

:class:`TimeSeriesRecorder` takes one row per recording instant (a ``time`` value and the chosen
variables, read from the master's published-output arrays by precomputed indices: one ``numpy.take``
per kind per row) into a preallocated block of ``block_rows`` rows; an event at a communication
point has two instants with the same time, before and after it (:mod:`cosim.observer.timeseries`). Columns are named
``component.variable`` plus ``time``; Real columns are float64, Integer int64 and Boolean bool in
Parquet, with the unit of each column in the Parquet field metadata (``unit``) and in
:attr:`TimeSeriesRecorder.units` (for ``run.json``).

Files and what a crash leaves (the flush policy):

* ``timeseries.csv``: a plain table whose first line is the header (names CSV-quoted where needed,
  ``\\n`` line ends), so ``pandas.read_csv(path)`` reads it with no options. The rows reach the
  operating system every ``flush_rows`` rows (256) and at the first row recorded more than
  ``flush_seconds`` (1 s) after the CSV's last write, and when a block is full (the compiled loop
  hands its rows back at least as often, :meth:`TimeSeriesRecorder.free_rows`): each write is whole
  rows ending in a newline, made with ``os.write`` (no buffer in the process, no fsync). So a crash of
  the process, an FMU's segfault or a SIGKILL keeps the CSV up to its last write (it loses at most the
  last 255 rows, fewer when rows come slower than 256 a second); a write that fails midway (disk
  full, a signal) is cut back to the last whole row with ``ftruncate``.
* ``timeseries.parquet``: written as ``timeseries.parquet.part`` (one row group per full block) and
  renamed with ``os.replace`` at :meth:`TimeSeriesRecorder.close` after an fsync, so a
  ``timeseries.parquet`` is always a closed, readable file; an interrupted process leaves only the
  ``.part``. Opening a recorder removes an earlier ``timeseries.parquet`` of the folder. Both files
  are created exclusively, never through a link planted under their names
  (:func:`cosim.output.result_files.create_exclusive`).
* A failing write (``ENOSPC`` and any other ``OSError``) raises :class:`RecordingError` naming the file
  and the simulation time of the first row not written; the CSV keeps its whole rows, the
  ``.part`` is removed (it has no footer, and its space is wanted for ``run.json``) and nothing more is
  written.

:func:`read_timeseries` reads a results folder back (Parquet if present, else CSV; it also reads the
older CSVs whose first line is ``# units: ...``, and drops a last line a crash cut short).
"""
from __future__ import annotations

import csv
import io
import json
import os
import time as _time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import CosimError
from ..output.result_files import create_exclusive, note_removed, note_renamed
from .column_types import (BIT_TYPES, VALUE_TYPES, arrow_array, arrow_type, column_values, csv_format, numpy_values,
                           stored_values)

__all__ = ["TimeSeriesRecorder", "TimeSeries", "RecordingError", "read_timeseries"]


class RecordingError(CosimError):
    """Writing the results failed (disk full, an I/O error): names the file and the simulation time of
    the first row not written (``time``, s) and says what the files on disk hold."""


class TimeSeries:
    """An in-memory result table: ``time``, columns by name, units."""

    def __init__(self, columns: Sequence[str], data: np.ndarray, units: dict[str, str] | None = None,
                 types: dict[str, str] | None = None, values: dict[str, np.ndarray] | None = None):
        self.columns = list(columns)
        self.data = data
        self.values = dict(values or {})      # String and Binary columns: object arrays (str, bytes)
        self.units = dict(units or {})
        self.types = dict(types or {})
        self._index = {c: i for i, c in enumerate(self.columns)}

    @property
    def time(self) -> np.ndarray:
        return self.data[:, 0]

    def __getitem__(self, name: str) -> np.ndarray:
        """The column ``name``: float64, the int64/uint64 values of a 64-bit integer type
        (:mod:`cosim.observer.column_types`), or the str/bytes objects of a String/Binary column."""
        if name in self.values:
            return self.values[name]
        try:
            column = self.data[:, self._index[name]]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None
        t = self.types.get(name)
        return column_values(column, t) if t in BIT_TYPES else column

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.data)

    def to_dict(self) -> dict[str, np.ndarray]:
        return {c: self[c] for c in self.columns}


class TimeSeriesRecorder:
    """Records rows ``[time, values...]`` and writes them to ``output_dir`` as the run goes.

    ``sources``: per column (after ``time``) a pair ``(array, index)``: the value is
    ``array[index]`` at each :meth:`record`; the arrays are the master's published-output arrays
    (they must not be reallocated). ``units`` and ``types`` (``Real``/``Integer``/``Boolean``) per
    column. ``output_dir=None`` keeps the rows in memory only. ``block_rows``: rows buffered and
    written as one Parquet row group; ``flush_rows`` and ``flush_seconds`` (s of wall-clock time):
    how often the CSV gets the rows (module docstring).

    ``units``: ``{column: unit}`` (``time``: ``s``; ``""`` when none), for ``run.json``;
    ``csv_path`` and ``parquet_path``: the files (final names; None without ``output_dir``).

    Kept rows (``keep_in_memory``) are written once: the block is a window of a chunk of memory
    kept whole for :meth:`table` (``expected_rows`` rows or more, a whole number of blocks, at most
    :data:`CHUNK_BYTES`; the next window after each full block, a new chunk when one is full), so
    a run of one chunk's rows is its table without a copy.
    """

    def __init__(self, columns: Sequence[str], sources: Sequence[tuple[np.ndarray, int]],
                 units: Sequence[str | None] = (), types: Sequence[str] = (),
                 output_dir: str | os.PathLike | None = None,
                 block_rows: int = 4096, flush_seconds: float = 1.0, keep_in_memory: bool = True,
                 formats: Sequence[str] = ("csv", "parquet"), flush_rows: int = 256,
                 expected_rows: int | None = None):
        self.columns = ["time"] + list(columns)
        unit_list = ["s"] + [u or "" for u in (list(units) + [None] * len(columns))[:len(columns)]]
        self.units = dict(zip(self.columns, unit_list))
        self.types = ["Real"] + list((list(types) + ["Real"] * len(columns))[:len(columns)])
        self.output_dir = Path(output_dir) if output_dir is not None else None
        self.block_rows = int(block_rows)
        self.flush_rows = max(1, int(flush_rows))
        self.flush_seconds = float(flush_seconds)
        self.keep = keep_in_memory
        self.formats = tuple(formats)
        # group the sources by array so a row is one take per array; a callable source is a value
        # column (String, Binary: read per row, kept in an object block beside the numbers)
        groups: dict[int, tuple[np.ndarray, list[int], list[int]]] = {}
        self._polled = [(col, src) for col, src in enumerate(sources, start=1) if callable(src)]
        self._polled_cols = np.array([col for col, _ in self._polled], dtype=np.intp)
        for col, src in enumerate(sources, start=1):
            if callable(src):
                continue
            arr, i = src
            g = groups.setdefault(id(arr), (arr, [], []))
            g[1].append(int(i))
            g[2].append(col)
        self._groups = [(arr, np.array(idx, dtype=np.intp), np.array(cols, dtype=np.intp))
                        for arr, idx, cols in groups.values()]
        # per group: the source indices (a slice where they are contiguous: no gather per row) and
        # the row's columns (a slice where contiguous)
        self._contiguous = [(arr, _as_slice(idx) or idx, cols, _as_slice(cols)) for arr, idx, cols in self._groups]
        self._chunk_rows = _chunk_rows(self.block_rows, expected_rows if self.keep else None, len(self.columns))
        self._chunks: list[tuple[np.ndarray, np.ndarray]] = []   # kept: the full chunks (rows, value columns)
        self._new_chunk()
        self._n = 0                    # rows in the block
        self._csv_done = 0             # rows of the block already in the CSV
        self._rows_written = 0
        self._last_flush = _time.perf_counter()
        self._csv = None               # unbuffered binary file: whole rows reach the OS in one write
        self._csv_size = 0             # bytes of whole rows in the CSV
        self._csv_last: float | None = None   # time of the CSV's last row
        self._csv_fmt = [csv_format(t) for t in self.types]
        self._bit_columns = [(j, t) for j, t in enumerate(self.types) if t in BIT_TYPES]
        self._pq = None
        self._part_file = None         # the .part, created exclusively, written through by self._pq
        self._schema = None
        self.closed = False
        self.csv_path = self.parquet_path = self._part = None
        if self.output_dir is not None:
            self._open_files(unit_list)
        self._due = self._next_due()

    def _open_files(self, unit_list: list[str]) -> None:
        """Create the CSV (header written) and the Parquet ``.part``; RecordingError when they cannot be."""
        out = self.output_dir
        self.csv_path = out / "timeseries.csv"
        self.parquet_path = out / "timeseries.parquet"
        self._part = out / "timeseries.parquet.part"
        path = out
        try:
            out.mkdir(parents=True, exist_ok=True)
            path = self.parquet_path
            self.parquet_path.unlink(missing_ok=True)          # never an earlier run's beside this one
            if "csv" in self.formats:
                path = self.csv_path
                self._csv = create_exclusive(self.csv_path)       # never through a link (cosim.output.result_files)
                self._write_csv(header_line(self.columns).encode(), None)
            if "parquet" in self.formats:
                import pyarrow as pa
                import pyarrow.parquet as pq
                fields = [pa.field(c, arrow_type(t), metadata={"unit": u, "type": t})
                          for c, t, u in zip(self.columns, self.types, unit_list)]
                self._schema = pa.schema(fields)
                path = self._part
                self._part_file = create_exclusive(self._part)
                self._pq = pq.ParquetWriter(self._part_file, self._schema)
        except OSError as e:
            self._abandon()
            raise RecordingError(f"cannot create {path}: {_reason(e)}") from None

    def _new_chunk(self) -> None:
        """A new chunk of rows (and of value columns: String, Binary) with the block at its start."""
        self._chunk = np.empty((self._chunk_rows, len(self.columns)))
        self._chunk_values = np.empty((self._chunk_rows, len(self._polled)), dtype=object)
        self._base = 0                 # rows of the chunk before the block
        self._window()

    def _window(self) -> None:
        self._block = self._chunk[self._base:self._base + self.block_rows]
        self._values = self._chunk_values[self._base:self._base + self.block_rows]

    def _next_due(self) -> int:
        """The row count of the block at which the next write is due."""
        if self._csv is None:
            return self.block_rows
        return min(self._csv_done + self.flush_rows, self.block_rows)

    @property
    def rows(self) -> int:
        return self._rows_written + self._n

    @property
    def last_time(self) -> float | None:
        if self._n:
            return float(self._block[self._n - 1, 0])
        if self._base:
            return float(self._chunk[self._base - 1, 0])
        if self._chunks:
            return float(self._chunks[-1][0][-1, 0])
        return None

    def record(self, t: float) -> None:
        """Append a row at time ``t`` (s) with the current values of the sources."""
        row = self._block[self._n]
        row[0] = t
        for arr, idx, cols, sl in self._contiguous:
            if sl is not None:
                row[sl] = arr[idx]
            else:
                row[cols] = arr[idx]
        if self._polled:
            row[self._polled_cols] = np.nan
            self._values[self._n] = [f() for _, f in self._polled]
        self._n += 1
        if self._n >= self._due or (_time.perf_counter() - self._last_flush) > self.flush_seconds:
            self._write_due()

    def free_rows(self) -> np.ndarray:
        """The free rows of the current block up to the next due CSV write (a C-contiguous float64
        view, at least one row): a writer that fills rows itself (``time`` then the columns) calls
        :meth:`commit` after, so the CSV gets its rows as often as from :meth:`record`."""
        return self._block[self._n:self._due]

    def commit(self, rows: int) -> None:
        """``rows`` rows written into :meth:`free_rows` are part of the results (written as
        :meth:`record` writes)."""
        if rows <= 0:
            return
        if self._n + rows > self.block_rows:
            raise ValueError(f"commit of {rows} rows: only {self.block_rows - self._n} were free")
        self._n += rows
        if self._n >= self._due or (_time.perf_counter() - self._last_flush) > self.flush_seconds:
            self._write_due()

    def _write_due(self) -> None:
        if self._n == self.block_rows:
            self.flush()
        else:
            self._flush_csv()

    def _flush_csv(self) -> None:
        """Append the block's rows not yet in the CSV (whole rows, one write)."""
        self._last_flush = _time.perf_counter()
        lo, hi = self._csv_done, self._n
        if self._csv is not None and hi > lo:
            rows = self._block[lo:hi]
            if self._bit_columns or self._polled:     # 64-bit integers: their own values, not the float bits
                rows = rows.astype(object)
                for j, t in self._bit_columns:
                    rows[:, j] = column_values(self._block[lo:hi, j], t).tolist()
            buf = io.StringIO()
            if self._polled:
                _value_rows(buf, rows, self._values[lo:hi], self._polled, self._csv_fmt)
            else:
                np.savetxt(buf, rows, delimiter=",", fmt=self._csv_fmt)
            self._write_csv(buf.getvalue().encode(), float(rows[0, 0]))
            self._csv_last = float(rows[-1, 0])
        self._csv_done = hi
        self._due = self._next_due()

    def _write_csv(self, data: bytes, t: float | None) -> None:
        """Write ``data`` (whole lines) to the CSV; on any failure cut it back to its whole rows.
        ``t``: the time of the first row in ``data`` (None for the header)."""
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._csv.fileno(), view):]
        except OSError as e:
            self._fail(self.csv_path, e, t)
        except BaseException:          # e.g. KeyboardInterrupt between two partial writes
            os.ftruncate(self._csv.fileno(), self._csv_size)
            raise
        self._csv_size += len(data)

    def flush(self) -> None:
        """Write the buffered rows to disk (CSV append, one Parquet row group)."""
        self._flush_csv()
        n = self._n
        if n == 0:
            return
        block, values = self._block[:n], self._values[:n]   # kept in the chunk, or the block's to the end
        self._n = self._csv_done = 0
        if self.keep:                  # the next rows after these in the chunk, or in a new one
            self._base += n
            if self._base + self.block_rows > self._chunk_rows:
                self._chunks.append((self._chunk[:self._base], self._chunk_values[:self._base]))
                self._new_chunk()
            else:
                self._window()
        self._due = self._next_due()
        self._rows_written += n
        if self._pq is not None:
            import pyarrow as pa
            arrays = [None if t in VALUE_TYPES else arrow_array(column_values(block[:, i], t), arrow_type(t))
                      for i, t in enumerate(self.types)]
            for k, (col, _) in enumerate(self._polled):
                arrays[col] = pa.array(values[:, k].tolist(), type=arrow_type(self.types[col]))
            try:
                self._pq.write_table(pa.Table.from_arrays(arrays, schema=self._schema))
            except OSError as e:
                self._fail(self._part, e, float(block[0, 0]))

    def close(self) -> None:
        """Flush, close the files and move the Parquet to its final name (safe to call twice)."""
        if self.closed:
            return
        try:
            self.flush()
        finally:
            self.closed = True
            if self._csv is not None:
                self._csv.close()
                self._csv = None
            if self._pq is not None:
                self._close_parquet()

    def _close_parquet(self) -> None:
        """Write the Parquet footer, fsync, and move the ``.part`` to ``timeseries.parquet``."""
        try:
            self._pq.close()
            f, self._part_file = self._part_file, None
            with f:
                f.flush()
                os.fsync(f.fileno())
            os.replace(self._part, self.parquet_path)
            note_renamed(self._part, self.parquet_path)
        except OSError as e:
            self._fail(self._part, e, self.last_time)
        self._pq = None

    def _abandon(self) -> None:
        """Close the files after a failure: the CSV cut back to its whole rows, the .part removed."""
        if self._csv is not None:
            try:
                os.ftruncate(self._csv.fileno(), self._csv_size)
            except OSError:
                pass               # the CSV holds whole rows up to where the write failed
            self._csv.close()
            self._csv = None
        part = self._pq is not None or self._part_file is not None
        if self._pq is not None:
            try:
                self._pq.close()
            except OSError:
                pass               # its footer does not fit: the file is removed next
            self._pq = None
        if self._part_file is not None:
            try:
                self._part_file.close()
            except OSError:
                pass
            self._part_file = None
        if part:
            self._part.unlink(missing_ok=True)
            note_removed(self._part)

    def _fail(self, path: Path, exc: OSError, t: float | None):
        """Abandon the files and raise the RecordingError of a failed write to ``path`` at ``t``."""
        self._abandon()
        self._due = self.block_rows
        at = f" at t = {t:.9g} s" if t is not None else ""
        held = []
        if "csv" in self.formats:
            held.append(f"{self.csv_path} holds the rows up to t = {self._csv_last:.9g} s"
                        if self._csv_last is not None else f"{self.csv_path} holds no rows")
        if "parquet" in self.formats:
            held.append("no timeseries.parquet was written")
        raise RecordingError(f"cannot write {path}{at}: {_reason(exc)}; {', '.join(held)}",
                             time=t) from None

    def table(self) -> TimeSeries:
        """The rows recorded so far (kept and buffered) as a :class:`TimeSeries`: without
        ``keep_in_memory`` those of the block. A view of the recorder's chunk where the rows are in
        one (rows recorded are never written again), else one copy of them all."""
        if self.keep:
            used = self._base + self._n
            parts = [*self._chunks, (self._chunk[:used], self._chunk_values[:used])] if used else list(self._chunks)
        else:
            parts = [(self._block[:self._n].copy(), self._values[:self._n].copy())] if self._n else []
        if len(parts) == 1:
            data, values = parts[0]
        else:
            data = np.vstack([p[0] for p in parts]) if parts else np.empty((0, len(self.columns)))
            values = (np.vstack([p[1] for p in parts]) if parts
                      else np.empty((0, len(self._polled)), dtype=object))
        return TimeSeries(self.columns, data, dict(self.units), dict(zip(self.columns, self.types)),
                          {self.columns[col]: values[:, k] for k, (col, _) in enumerate(self._polled)})


#: [bytes] the most memory one chunk of kept rows takes (a longer run keeps several)
CHUNK_BYTES = 256 * 1024 ** 2


def _chunk_rows(block_rows: int, expected_rows: int | None, columns: int) -> int:
    """The rows of a chunk: ``expected_rows`` rounded up to whole blocks, at least one block and at
    most :data:`CHUNK_BYTES` (whole blocks; at least one)."""
    blocks = -(-max(int(expected_rows or 0), 1) // block_rows)
    most = max(1, CHUNK_BYTES // (8 * max(columns, 1) * block_rows))
    return min(blocks, most) * block_rows


def _value_rows(buf, rows: np.ndarray, values: np.ndarray, polled, formats) -> None:
    """CSV rows with value columns (String as CSV-quoted text, Binary as hex) into ``buf``."""
    writer = csv.writer(buf, lineterminator="\n")
    at = {col: k for k, (col, _) in enumerate(polled)}
    for i, row in enumerate(rows):
        cells = []
        for j, (x, fmt) in enumerate(zip(row, formats)):
            if j in at:
                v = values[i, at[j]]
                cells.append(v.hex() if isinstance(v, (bytes, bytearray)) else "" if v is None else str(v))
            else:
                cells.append(fmt % x)
        writer.writerow(cells)


def header_line(columns: Sequence[str]) -> str:
    """The CSV header: names CSV-quoted where needed, and always those of array elements
    (``"A.table[1,2]"``, ``"A.u[1]"``: FMI 3.0's structured names), ending in a newline."""
    cells = []
    for c in columns:
        one = io.StringIO()
        csv.writer(one, lineterminator="", quoting=csv.QUOTE_ALL if "[" in c else csv.QUOTE_MINIMAL).writerow([c])
        cells.append(one.getvalue())
    return ",".join(cells) + "\n"


def _reason(exc: OSError) -> str:
    """``No space left on device``: the text of the errno (pyarrow's own messages are longer)."""
    return os.strerror(exc.errno) if exc.errno else str(exc)


def _as_slice(cols: np.ndarray):
    if len(cols) and np.all(np.diff(cols) == 1):
        return slice(int(cols[0]), int(cols[-1]) + 1)
    return None


def read_timeseries(path: str | os.PathLike) -> TimeSeries:
    """Read ``timeseries.parquet`` (or ``timeseries.csv``) from a results folder or a file.

    A CSV's units come from its ``# units:`` first line (older files) or from the ``units`` mapping
    of the ``run.json`` beside it; a last line without its newline (cut by a crash) is dropped."""
    p = Path(path)
    if p.is_dir():
        pq_file, csv_file = p / "timeseries.parquet", p / "timeseries.csv"
    else:
        pq_file, csv_file = (p, None) if p.suffix == ".parquet" else (None, p)
    if pq_file is not None and pq_file.is_file():
        import pyarrow.parquet as pq
        table = pq.ParquetFile(str(pq_file)).read()       # read_table (datasets) imports pandas
        cols = table.column_names
        types = {f.name: (f.metadata or {}).get(b"type", b"").decode() for f in table.schema}
        values = {c: np.array(table.column(c).to_pylist(), dtype=object) for c in cols if types[c] in VALUE_TYPES}
        data = np.column_stack([np.full(table.num_rows, np.nan) if c in values else
                                stored_values(numpy_values(table.column(c)), types[c]) for c in cols]) \
            if table.num_rows else np.empty((0, len(cols)))
        units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
        return TimeSeries(cols, data, units, {c: t for c, t in types.items() if t}, values)
    if csv_file is None or not csv_file.is_file():
        raise FileNotFoundError(f"no timeseries.parquet or timeseries.csv in {p}")
    with open(csv_file, newline="") as fh:
        text = fh.read()
    text = text[:text.rfind("\n") + 1]                    # whole lines only
    unit_line = None
    if text.startswith("# units:"):
        first, _, text = text.partition("\n")
        unit_line = first[len("# units:"):].strip().split(",")
    head, _, rest = text.partition("\n")
    header = next(csv.reader([head]))
    units = dict(zip(header, unit_line)) if unit_line else _run_json_units(csv_file.parent / "run.json")
    if not rest.strip():
        return TimeSeries(header, np.empty((0, len(header))), units)
    try:
        data = np.loadtxt(io.StringIO(rest), delimiter=",", ndmin=2)
    except ValueError:        # text columns (String, Binary as hex): read cell by cell
        return _text_table(header, rest, units)
    return TimeSeries(header, data, units)


def _text_table(header: list[str], rest: str, units) -> TimeSeries:
    """A CSV body with text columns: the columns whose every cell is a number as float64, the others
    as their text (Binary stays hex) in ``TimeSeries.values``."""
    rows = list(csv.reader(io.StringIO(rest)))
    columns = list(zip(*rows)) if rows else [()] * len(header)
    data, values = np.full((len(rows), len(header)), np.nan), {}
    for j, (name, cells) in enumerate(zip(header, columns)):
        try:
            data[:, j] = [float(c) for c in cells]
        except ValueError:
            values[name] = np.array(cells, dtype=object)
    return TimeSeries(header, data, units, values=values)


def _run_json_units(path: Path) -> dict[str, str] | None:
    """The ``units`` mapping of a ``run.json`` (None when there is none)."""
    try:
        units = json.loads(path.read_text()).get("units")
    except (OSError, ValueError, AttributeError):
        return None
    return units if isinstance(units, dict) else None
