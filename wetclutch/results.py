"""The result files of a ``wetclutch`` run, the same for both engines.

A co-simulated run's time series and ``run.json`` are the master's (``cosim.observer.recorder``,
``cosim.provenance``). A monolithic run writes the same files with the same writers:

* ``timeseries.csv``: the header (``time`` and every port and state, ``path.name``) is the first
  line, so ``pandas.read_csv(path)`` reads it with no options;
* ``timeseries.parquet``: the same table, the unit of each column in its field metadata
  (``unit``), written under a temporary name and renamed when whole;
* ``run.json``: how the run went (status, error, solver statistics, overrides), the ``units``
  of every column and the package versions (``provenance``);

and both engines write ``kpis.json`` (:func:`write_kpis`). Every file is written whole under a
temporary name and renamed, never through a link, and named in ``run.json``'s ``files``
(:mod:`cosim.output.result_files`), so ``--overwrite`` removes exactly these.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping

from cosim.observer.run_record import write_run_json
from cosim.observer.recorder import TimeSeriesRecorder
from cosim.provenance import package_versions
from cosim.output.result_files import refresh_manifest, write_whole

from .scenarios import finite_or_none

__all__ = ["write_monolithic", "write_kpis"]


def _write_timeseries(folder: Path, result) -> dict[str, str]:
    """``timeseries.csv`` and ``timeseries.parquet`` of a :class:`blocks.Result` (all columns
    float64); returns ``{column: unit}``."""
    names = result.columns[1:]
    n = len(result)
    recorder = TimeSeriesRecorder(names, [], [result.units[c] for c in names], output_dir=folder,
                                  block_rows=max(n, 1), flush_rows=max(n, 1), keep_in_memory=False)
    try:
        if n:
            recorder.free_rows()[:n] = result.data
            recorder.commit(n)
    finally:
        recorder.close()
    return recorder.units


def write_monolithic(folder: str | Path, result, run_info: Mapping) -> None:
    """The time series (when ``result`` has rows) and ``run.json`` of a monolithic run into
    ``folder``; ``run_info`` is the run's record (as in ``kpis.json``). Raises
    :class:`cosim.observer.recorder.RecordingError` when a file cannot be written."""
    folder = Path(folder)
    units = _write_timeseries(folder, result) if result is not None else {}
    record = dict(run_info)
    if result is not None and len(result):
        record.update(start_time=float(result.time[0]), end_time=float(result.time[-1]), rows=len(result))
    record.update(units=units, provenance={"packages": package_versions()})
    write_run_json(folder, record)         # whole, never through a link, with the manifest (files)


def write_kpis(folder: str | Path, kpi_values: Mapping, run_info: Mapping) -> None:
    """``kpis.json``: ``{"kpis": {...}, "run": {...}}`` (non-finite KPI values as null)."""
    payload = {"kpis": finite_or_none(dict(kpi_values)), "run": dict(run_info)}
    write_whole(Path(folder) / "kpis.json", json.dumps(payload, indent=2) + "\n")
    refresh_manifest(folder)               # run.json's files: what the run wrote, kpis.json included
