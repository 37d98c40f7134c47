"""A run's row of the results table: the fixed columns, the statuses, how factors and KPIs join them."""
from __future__ import annotations

from typing import Mapping

__all__ = ["STATUS_OK", "STATUS_FAILED", "STATUS_INTERRUPTED", "BASE_COLUMNS", "TEXT_COLUMNS", "error_text",
           "assemble_row", "failed_row"]

STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_INTERRUPTED = "interrupted"   # a run stopped by a signal on its worker: never in the table, run again
#: the fixed columns of the results table (then the factors, then the KPIs); ``end_time`` [s],
#: ``steps`` (base steps), ``wall_time_s`` [s], ``worker`` (``host:pid``)
BASE_COLUMNS = ("run_id", "index", "status", "error", "end_time", "steps", "wall_time_s", "worker")
TEXT_COLUMNS = ("run_id", "status", "error", "worker")   # the others are numbers
ERROR_CHARS = 2000                   # an error text longer than this is cut


def error_text(e: BaseException) -> str:
    """``Type: message`` of an exception, at most :data:`ERROR_CHARS` characters (and `` ...``)."""
    text = f"{type(e).__name__}: {e}"
    return text if len(text) <= ERROR_CHARS else text[:ERROR_CHARS] + " ..."


def assemble_row(row: Mapping, task: Mapping, kpis: Mapping) -> dict:
    """The base columns ``row``, then the task's factors (a factor at the system's own value: the
    parameter given, else None), then the KPIs (a KPI named like a column before it: ``kpi.NAME``)."""
    out = dict(row)
    for k, v in (task.get("factors") or {}).items():
        out[k] = v if v is not None else task["parameters"].get(k)
    for k, v in kpis.items():
        out[k if k not in out else f"kpi.{k}"] = v
    return out


def failed_row(task: Mapping, error: str) -> dict:
    """The row of a task that failed outside its run (its worker died, it was cancelled)."""
    row = {"run_id": task["run_id"], "index": int(task["index"]), "status": STATUS_FAILED, "error": error,
           "end_time": None, "steps": None, "wall_time_s": None, "worker": None}
    return assemble_row(row, task, {})
