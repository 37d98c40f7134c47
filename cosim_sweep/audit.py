"""What a resumed sweep trusts of its results folder: nothing it has not checked.

Before a sweep skips a run because its row is in the table, every file of the table
(``results.parquet`` and ``parts/*.parquet``) is checked against the sweep and the row schema
(:mod:`cosim_sweep.rows`):

* the file is a readable Parquet table with the columns ``run_id`` and ``status`` as text and
  ``index`` an integer; the other base columns (:data:`BASE_COLUMNS`), where present, ``error``
  and ``worker`` text and ``end_time``, ``steps``, ``wall_time_s`` numbers (or all empty);
* every row has a run id, a status ``ok`` or ``failed`` (``interrupted`` is never a row), and its
  run id once in the file (a part holds one row);
* a row whose run id is one of the sweep's runs has that run's factor values (the run id is a
  hash of the parameters: a row that carries other values was not made by this run);
* its columns fit those of the files before it (the same KPI has one type throughout).

A file that fails is moved to ``rejected/`` in the results folder (kept for inspection, never
read again) with a warning naming the file and the fault; its runs are then not in the table, so
the sweep computes them again. ``results.parquet`` whose schema is whole keeps its good rows (written
back whole) and only the bad rows' runs are computed again. Rows of run ids that are not the
sweep's (an earlier version of the sweep file: changing a factor's values adds runs) stay in the
table; they count for nothing in this sweep's report and make it skip nothing.
"""
from __future__ import annotations

import logging
import os
import time
from pathlib import Path
from typing import Mapping

from .rows import BASE_COLUMNS, STATUS_FAILED, STATUS_OK

__all__ = ["audit_table", "set_aside", "REJECTED"]

log = logging.getLogger("cosim_sweep")

#: the folder (in the results folder) that holds the files set aside
REJECTED = "rejected"
_REQUIRED = ("run_id", "index", "status")
_TEXT = ("run_id", "status")
_TEXT_OR_EMPTY = ("error", "worker")
_NUMBER_OR_EMPTY = ("end_time", "steps", "wall_time_s")


def _schema_fault(schema) -> str | None:
    import pyarrow as pa
    t = pa.types
    missing = [c for c in _REQUIRED if c not in schema.names]
    if missing:
        return f"no column {', '.join(missing)}"
    for c in (c for c in BASE_COLUMNS if c in schema.names):
        typ = schema.field(c).type
        text = t.is_string(typ) or t.is_large_string(typ)
        number = t.is_integer(typ) or t.is_floating(typ)
        ok = (text if c in _TEXT else text or t.is_null(typ) if c in _TEXT_OR_EMPTY
              else t.is_integer(typ) if c == "index" else number or t.is_null(typ))
        if not ok:
            return f"column {c!r} is {typ}, not {'text' if c in _TEXT + _TEXT_OR_EMPTY else 'a number'}"
    return None


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True                   # NaN
    return a == b


def _row_fault(row: Mapping, expected: Mapping[str, Mapping], seen: set) -> str | None:
    rid = row.get("run_id")
    if not rid:
        return "a row without a run id"
    if rid in seen:
        return f"run {rid} more than once"
    seen.add(rid)
    if row.get("status") not in (STATUS_OK, STATUS_FAILED):
        return f"run {rid}: status {row.get('status')!r} is neither {STATUS_OK!r} nor {STATUS_FAILED!r}"
    task = expected.get(rid)
    if task is not None:
        for k, v in (task.get("factors") or {}).items():
            want = v if v is not None else task["parameters"].get(k)
            if k not in row or not _same(row[k], want):
                return f"run {rid}: {k} = {row.get(k)!r}, but this sweep's run {rid} has {k} = {want!r}"
    return None


def set_aside(folder: Path, path: Path) -> Path:
    """Move ``path`` into ``folder/rejected/`` (a new name: ``NAME.<ns>``); returns where it went."""
    dest_dir = folder / REJECTED
    dest_dir.mkdir(exist_ok=True)
    if dest_dir.is_symlink() or not dest_dir.is_dir():
        raise OSError(f"{dest_dir} is not a folder")
    dest = dest_dir / f"{path.name}.{time.time_ns()}"
    os.replace(path, dest)
    return dest


def audit_table(store, expected: Mapping[str, Mapping], move: bool = True) -> list[str]:
    """Check the files of ``store`` (a :class:`cosim_sweep.store.ResultStore`) against the runs
    ``expected`` (``{run_id: task}``), set aside the bad ones (module docstring) and return the
    warnings (also logged). ``move=False`` (``--dry-run``) moves nothing: the bad files are only
    left out of the store's table (``store.excluded``; the good rows of ``results.parquet``:
    ``store.kept``)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    notes: list[str] = []
    schema = None
    files = ([store.path] if store.path.is_file() else []) + store.part_files()
    for f in files:
        keep = None
        try:
            t = pq.read_table(f)
            fault = _schema_fault(t.schema)
            if fault is None and f != store.path and t.num_rows != 1:
                fault = f"{t.num_rows} rows (a part holds one run)"
            if fault is None:
                seen: set = set()
                faults = [_row_fault(r, expected, seen) for r in t.to_pylist()]
                bad = [x for x in faults if x is not None]
                if bad and f == store.path:
                    keep = t.filter(pa.array([x is None for x in faults]))
                fault = bad[0] + (f" (and {len(bad) - 1} more)" if len(bad) > 1 else "") if bad else None
            if fault is None or keep is not None:
                merged = (keep if keep is not None else t).schema
                schema = merged if schema is None else pa.unify_schemas([schema, merged], promote_options="permissive")
        except (pa.ArrowException, OSError, ValueError) as e:
            fault, keep = f"cannot be read as this sweep's table ({str(e).splitlines()[0]})", None
        if fault is None:
            continue
        if not move:
            if keep is not None:
                store.kept = keep
            else:
                store.excluded.add(f)
            notes.append(f"{f}: {fault}; it would be set aside and its runs computed again")
            log.warning("%s", notes[-1])
            continue
        dest = set_aside(store.folder, f)
        what = (f"the runs of its {t.num_rows - keep.num_rows} bad rows are computed again, its "
                f"{keep.num_rows} others kept") if keep is not None else "its runs are computed again"
        notes.append(f"{f}: {fault}; set aside as {dest}, {what}")
        log.warning("%s", notes[-1])
        if keep is not None:
            from .guard import write_parquet_atomic
            write_parquet_atomic(keep, store.path)
    return notes
