"""The results folder of a sweep: ``parts/*.parquet`` (one per result, written atomically as the
results arrive) and ``results.parquet`` (the compacted table); a resumed sweep checks them first
(:meth:`ResultStore.check`, :mod:`cosim_sweep.audit`)."""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Mapping, Sequence

from .guard import write_parquet_atomic
from .rows import BASE_COLUMNS, STATUS_OK, TEXT_COLUMNS

__all__ = ["ResultStore"]


class ResultStore:
    """The results folder. :meth:`table` reads the compacted table and the parts, one row per run
    id (the last written wins). ``compact_every``: results appended between compactions (0: only
    on :meth:`compact`)."""

    def __init__(self, folder: str | os.PathLike, compact_every: int = 256):
        self.folder = Path(folder)
        self.parts = self.folder / "parts"
        self.path = self.folder / "results.parquet"
        self.parts.mkdir(parents=True, exist_ok=True)
        if self.parts.is_symlink():           # never write through a link planted as parts/
            raise OSError(f"{self.parts} is a symbolic link, not the sweep's folder of parts; remove it")
        self.compact_every = compact_every
        self.excluded: set[Path] = set()     # files left out of the table (check(move=False))
        self.kept = None                     # the good rows of results.parquet instead of it (the same)
        self.appended = 0                    # rows appended by this object

    def append(self, row: Mapping) -> Path:
        """Write one row as a part (atomically); compact every ``compact_every`` rows."""
        import pyarrow as pa
        final = write_parquet_atomic(pa.Table.from_pylist([dict(row)]),
                                     self.parts / f"{time.time_ns():020d}-{row['run_id']}.parquet")
        self.appended += 1
        if self.compact_every and self.appended % self.compact_every == 0:
            self.compact()
        return final

    def check(self, tasks: Sequence[Mapping], move: bool = True) -> list[str]:
        """Check the table against the sweep's ``tasks`` before it is trusted; set aside what fails
        (``move=False``: only leave it out of the table) (:mod:`cosim_sweep.audit`); returns the warnings."""
        from .audit import audit_table
        return audit_table(self, {t["run_id"]: t for t in tasks}, move)

    def part_files(self) -> list[Path]:
        """The parts not compacted yet, oldest first."""
        return sorted(self.parts.glob("*.parquet"))

    def table(self, files: Sequence[Path] | None = None):
        """The results as a ``pyarrow.Table``, one row per run id, in the sweep's order (``index``)."""
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.parquet as pq
        tables = []
        if self.path.is_file() and self.path not in self.excluded:
            tables.append(self.kept if self.kept is not None else pq.read_table(self.path))
        for f in (self.part_files() if files is None else files):
            if f not in self.excluded:
                tables.append(pq.read_table(f))
        if not tables:
            return pa.table({c: pa.array([], pa.string() if c in TEXT_COLUMNS else pa.float64()) for c in BASE_COLUMNS})
        t = pa.concat_tables(tables, promote_options="permissive")
        ids = t.column("run_id").to_pylist()
        last = {rid: i for i, rid in enumerate(ids)}
        if len(last) != len(ids):
            t = t.take(sorted(last.values()))
        order = pc.sort_indices(t, sort_keys=[("index", "ascending"), ("run_id", "ascending")])
        t = t.take(order)
        cols = [c for c in BASE_COLUMNS if c in t.column_names] + [c for c in t.column_names if c not in BASE_COLUMNS]
        return t.select(cols)

    def rows(self) -> list[dict]:
        """The table as a list of dicts, one per run."""
        return self.table().to_pylist()

    def done(self, include_failed: bool = True) -> dict[str, str]:
        """``{run_id: status}`` of the runs in the table (with ``include_failed=False`` only ok ones)."""
        t = self.table()
        out = dict(zip(t.column("run_id").to_pylist(), t.column("status").to_pylist()))
        return out if include_failed else {k: v for k, v in out.items() if v == STATUS_OK}

    def compact(self) -> Path:
        """Merge the parts into ``results.parquet`` (atomically) and remove them."""
        files = self.part_files()
        if not files and self.path.is_file():
            return self.path
        write_parquet_atomic(self.table(files), self.path)
        for f in files:
            f.unlink(missing_ok=True)
        return self.path
