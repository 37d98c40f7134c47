"""One run of a sweep, on a Dask worker (or in process): the task of :meth:`Sweep.tasks` in, its
row out. The master is ``cosim.run`` (:mod:`cosim.api`), imported when a run starts (not when this module
is), so a test may replace it and a worker imports the master only to run."""
from __future__ import annotations

import os
import socket
import time
from typing import Mapping

from .kpis import flatten, load_kpi
from .errors import SweepError
from .rows import STATUS_FAILED, STATUS_INTERRUPTED, STATUS_OK, assemble_row, error_text

__all__ = ["execute_run"]


def execute_run(task: Mapping) -> dict:
    """Run one task of :meth:`Sweep.tasks` and return its row (never raises for a failed run: a
    failure of the master or of the KPI function is a row with status ``failed`` and the error; a
    run stopped by a signal has status ``interrupted``). ``wall_time_s``: the run and its KPIs [s]."""
    from cosim.error_estimate import estimate_columns
    from cosim.api import run as cosim_run
    t0 = time.perf_counter()
    row = {"run_id": task["run_id"], "index": int(task["index"]), "status": STATUS_FAILED, "error": None,
           "end_time": None, "steps": None, "wall_time_s": None, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    kpis: dict = {}
    try:
        options = dict(task.get("run") or {})
        result = cosim_run(task["system"], parameters=dict(task["parameters"]), record=task.get("record"),
                           output_dir=task.get("output_dir"), raise_errors=False, given_by="sweep file", **options)
        row["end_time"] = float(result.end_time)
        row["steps"] = int(result.steps)
        if result.status == "failed":
            row["error"] = error_text(result.error) if result.error is not None else "failed"
        elif result.status == STATUS_INTERRUPTED:
            row["status"] = STATUS_INTERRUPTED
            row["error"] = f"interrupted by {result.info.get('signal', 'a signal')} at t = {result.end_time:g} s"
        else:
            if task.get("kpi"):
                table = result.table.to_dict() if result.table is not None else {}
                values = load_kpi(task["kpi"])(table)
                if not isinstance(values, Mapping):
                    raise SweepError(f"the KPI function {task['kpi']} returned {type(values).__name__}, not a dict")
                kpis = flatten(values)
            kpis.update(estimate_columns(result.info))          # [run] estimate_error = true
            row["status"] = STATUS_OK
    except Exception as e:      # a failed run is a result, never an exception of the task
        row["error"] = error_text(e)
        kpis = {}
    row["wall_time_s"] = time.perf_counter() - t0
    return assemble_row(row, task, kpis)
