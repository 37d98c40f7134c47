"""Parameter sweeps: many independent runs of one system, on a local process pool or a Dask cluster.

A sweep is described by a TOML file (see docs/sweeps.md)::

    name = "oscillator"
    system = "oscillator/SystemStructure.ssd"   # relative to the sweep file
    kpi = "final_values"                       # built-in, cosim.kpis entry point or PATH.py:FUNCTION
    record = ["M1.x", "M2.x"]

    [run]                                       # options of cosim.run
    step_size = 1e-3
    stop_time = 4.0

    [parameters]                                # every run
    "M1.x0" = 1.0

    [design]
    kind = "grid"                               # grid | random | one-at-a-time
    samples = 50                                # random: number of draws
    seed = 1                                    # random
    centre = false                              # also run the base point

    [factors]
    "M1.k" = { values = [0.5, 1.0, 2.0] }
    "M2.m" = { distribution = "uniform", low = -0.2, high = 0.2, relative = true }
    "M2.k" = { distribution = "normal", mean = 2.0, std = 0.1 }

Execution has one code path: a :class:`dask.distributed.Client`, on a ``LocalCluster`` of
single-threaded worker processes by default, or on the cluster whose scheduler is given
(``tcp://HOST:PORT``). Every run is one ``client.submit`` (``pure=False``); results are taken
with ``as_completed`` and each is written by the driver to the results folder at once (one small
Parquet file per result in ``parts/``, written atomically), then compacted into
``results.parquet``. A run has a stable id (a hash of its parameters and the sweep's run
settings), so a sweep started again skips the ids already in the table. A worker that dies is
handled by Dask: its task is rescheduled, and with ``distributed.scheduler.allowed-failures = 1``
(set on the local cluster; for a remote one, start its scheduler with it) a run that kills its
worker a second time is recorded as failed with the ``KilledWorker`` error. A run that fails in
the master (an FMU error, a non-finite value, a failed check) is recorded as failed with its
error; it is not retried (the runs are deterministic).

The KPI function receives the run's table: a ``dict`` of numpy arrays, ``"time"`` and the
master's column names (``"Component.variable"``), and returns a dict (nested dicts are
flattened with ``.``); this module imports no application code.
"""
from __future__ import annotations

import sys

import argparse
import hashlib
import itertools
import json
import logging
import math
import os
import socket
import time as _time
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import CosimError
from .plugins import PluginError, check_plugin, load_plugin
from .sweep_guard import SweepInterrupted, remove_stale_temporaries, stop_on_signals, write_parquet_atomic

__all__ = ["Factor", "Sweep", "SweepError", "SweepReport", "ResultStore", "read_sweep", "run_sweep", "write_sweep",
           "execute_run", "final_values", "make_client", "add_sweep_parser", "run_sweep_command",
           "DESIGNS", "STATUS_OK", "STATUS_FAILED"]

log = logging.getLogger("cosim.sweep")

DESIGNS = ("grid", "random", "one-at-a-time")
DISTRIBUTIONS = ("uniform", "normal")
RUN_OPTIONS = ("step_size", "start_time", "stop_time", "algorithm", "order", "extrapolation", "feedthrough",
               "feedthrough_tolerance", "feedthrough_sweeps", "record_every", "initialization", "init_max_iterations",
               "init_tolerance", "check_finite", "tolerance", "estimate_error")   # else the system's (cosim.run_settings)
STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_INTERRUPTED = "interrupted"   # a run stopped by a signal on its worker: never in the table, run again
KPI_GROUP = "cosim.kpis"             # the entry-point group of KPI functions
#: the fixed columns of the results table (then the factors, then the KPIs)
BASE_COLUMNS = ("run_id", "index", "status", "error", "end_time", "steps", "wall_time_s", "worker")


class SweepError(ValueError):
    """A sweep file or a sweep request is wrong (the message says where)."""


# ---------------------------------------------------------------------------- the sweep file
@dataclass
class Factor:
    """A varied parameter: grid ``values`` or a ``distribution`` (uniform ``low``/``high``,
    normal ``mean``/``std``). ``relative``: the values are deviations, the parameter is
    ``nominal * (1 + value)`` (nominal: the sweep's base parameters, else the system's parameter
    binding, else the FMU's start value)."""

    name: str
    values: list | None = None
    distribution: str | None = None
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    relative: bool = False

    @classmethod
    def from_dict(cls, name: str, d: Any) -> "Factor":
        if isinstance(d, list):
            d = {"values": d}
        if not isinstance(d, dict):
            raise SweepError(f"factor {name!r}: give a table ({{values = [...]}} or {{distribution = ...}})")
        unknown = set(d) - {"values", "distribution", "low", "high", "mean", "std", "relative"}
        if unknown:
            raise SweepError(f"factor {name!r}: unknown keys {sorted(unknown)}")
        if "." not in name:
            raise SweepError(f"factor {name!r}: name a component variable, COMPONENT.VARIABLE")
        f = cls(name, values=list(d["values"]) if "values" in d else None, distribution=d.get("distribution"),
                low=d.get("low"), high=d.get("high"), mean=d.get("mean"), std=d.get("std"),
                relative=bool(d.get("relative", False)))
        if (f.values is None) == (f.distribution is None):
            raise SweepError(f"factor {name!r}: give either values or a distribution")
        if f.values is not None and not f.values:
            raise SweepError(f"factor {name!r}: values is empty")
        if f.distribution is not None:
            if f.distribution not in DISTRIBUTIONS:
                raise SweepError(f"factor {name!r}: distribution must be one of {DISTRIBUTIONS}")
            need = ("low", "high") if f.distribution == "uniform" else ("mean", "std")
            missing = [k for k in need if getattr(f, k) is None]
            if missing:
                raise SweepError(f"factor {name!r}: a {f.distribution} distribution needs {', '.join(need)}")
        return f

    def draw(self, rng: np.random.Generator, n: int) -> list:
        if self.values is not None:
            return [self.values[i] for i in rng.integers(0, len(self.values), n)]
        if self.distribution == "uniform":
            return [float(x) for x in rng.uniform(self.low, self.high, n)]
        return [float(x) for x in rng.normal(self.mean, self.std, n)]

    def levels(self) -> list:
        if self.values is None:
            raise SweepError(f"factor {self.name!r}: this design needs values, not a distribution")
        return list(self.values)


@dataclass
class Sweep:
    """A parsed sweep (see the module docstring for the file)."""

    system: str                                  # path of the system (.ssp, folder, .ssd), absolute
    kpi: str | None = None                       # built-in, entry point, "PATH.py:FUNCTION" (absolute)
    name: str = "sweep"
    record: list[str] | None = None
    run: dict = field(default_factory=dict)      # cosim.run options
    parameters: dict = field(default_factory=dict)
    factors: list[Factor] = field(default_factory=list)
    design: str = "grid"
    samples: int = 0
    seed: int | None = None
    centre: bool = False
    output: str | None = None
    save_timeseries: bool = False
    source: str | None = None                    # the sweep file

    @classmethod
    def from_dict(cls, d: Mapping, base_dir: str | os.PathLike = ".", source: str | None = None) -> "Sweep":
        d = dict(d)
        known = {"name", "system", "kpi", "record", "run", "parameters", "factors", "design", "output",
                 "save_timeseries"}
        unknown = set(d) - known
        if unknown:
            raise SweepError(f"unknown keys {sorted(unknown)} (known: {sorted(known)})")
        if "system" not in d:
            raise SweepError("no system: give system = \"PATH\" (.ssp, folder or .ssd)")
        base = Path(base_dir)
        system = Path(d["system"])
        if not system.is_absolute():
            system = base / system
        run = dict(d.get("run", {}))
        bad = set(run) - set(RUN_OPTIONS)
        if bad:
            raise SweepError(f"[run]: unknown options {sorted(bad)} (known: {', '.join(RUN_OPTIONS)})")
        design = d.get("design", {})
        if isinstance(design, str):
            design = {"kind": design}
        bad = set(design) - {"kind", "samples", "seed", "centre"}
        if bad:
            raise SweepError(f"[design]: unknown keys {sorted(bad)}")
        kind = design.get("kind", "grid")
        if kind not in DESIGNS:
            raise SweepError(f"[design] kind must be one of {DESIGNS}, got {kind!r}")
        factors = [Factor.from_dict(k, v) for k, v in dict(d.get("factors", {})).items()]
        parameters = dict(d.get("parameters", {}))
        for k in parameters:
            if "." not in k:
                raise SweepError(f"[parameters] {k!r}: name a component variable, COMPONENT.VARIABLE")
        output = d.get("output")
        if output is not None and not Path(output).is_absolute():
            output = str(base / output)
        s = cls(system=str(system.resolve()), kpi=d.get("kpi"), name=str(d.get("name", Path(source or "sweep").stem)),
                record=list(d["record"]) if d.get("record") else None, run=run, parameters=parameters,
                factors=factors, design=kind, samples=int(design.get("samples", 0)), seed=design.get("seed"),
                centre=bool(design.get("centre", False)), output=output,
                save_timeseries=bool(d.get("save_timeseries", False)), source=source)
        if s.design == "random" and s.samples < 1:
            raise SweepError("[design] kind = \"random\" needs samples >= 1")
        if s.kpi is not None:
            try:
                s.kpi = check_plugin(s.kpi, KPI_GROUP, builtins=KPI_BUILTINS, base_dir=base, key="kpi")
            except PluginError as e:
                raise SweepError(str(e)) from None
        return s

    # ---- the runs
    def settings(self) -> dict:
        """What besides the parameters makes a run: part of its id."""
        return {"system": self.system, "run": self.run, "record": self.record, "kpi": self.kpi}

    def nominal(self, name: str, system=None) -> float:
        """The nominal value of a parameter (base parameters, system binding, FMU start value)."""
        if name in self.parameters:
            return float(self.parameters[name])
        from .slave import describe_fmu
        from .system import read_ssp
        system = system if system is not None else read_ssp(self.system)
        comp_name, _, var = name.partition(".")
        if not system.has_component(comp_name):
            raise SweepError(f"factor {name!r}: no component {comp_name!r} in the system")
        comp = system.component(comp_name)
        if var in comp.parameters:
            return float(comp.parameters[var].value)
        v = describe_fmu(comp.path).variables.get(var)
        if v is None:
            raise SweepError(f"factor {name!r}: component {comp_name!r} has no variable {var!r}")
        if v.start is None:
            raise SweepError(f"factor {name!r}: relative, but {name} has no start value; give it in [parameters]")
        return float(v.start)

    def points(self) -> list[dict]:
        """The factor values of each run, in order: a list of ``{factor: value}`` (absolute values)."""
        names = [f.name for f in self.factors]
        if self.design == "grid":
            pts = [dict(zip(names, combo)) for combo in itertools.product(*(f.levels() for f in self.factors))]
        elif self.design == "random":
            rng = np.random.default_rng(self.seed)
            columns = [f.draw(rng, self.samples) for f in self.factors]
            pts = [dict(zip(names, row)) for row in zip(*columns)] if columns else [{} for _ in range(self.samples)]
        else:   # one-at-a-time: each factor through its levels, the others at base
            pts = [{f.name: v} for f in self.factors for v in f.levels()]
        if self.centre or self.design == "one-at-a-time":
            pts.insert(0, {})
        system = None
        if any(f.relative for f in self.factors):
            from .system import read_ssp
            system = read_ssp(self.system)
        nominal = {f.name: self.nominal(f.name, system) for f in self.factors if f.relative}
        out = []
        for p in pts:
            values = {}
            for f in self.factors:
                if f.name in p:
                    v = p[f.name]
                    values[f.name] = nominal[f.name] * (1.0 + float(v)) if f.relative else v
                elif f.relative or f.name in self.parameters:
                    values[f.name] = nominal[f.name] if f.relative else self.parameters[f.name]
                else:
                    values[f.name] = None      # the system's own value (one-at-a-time centre)
            out.append(values)
        return out

    def tasks(self, output_dir: str | os.PathLike | None = None) -> list[dict]:
        """One task per distinct run (duplicates of a point are dropped), each with its ``run_id``."""
        tasks, seen = [], set()
        settings = self.settings()
        for i, point in enumerate(self.points()):
            params = dict(self.parameters)
            params.update({k: v for k, v in point.items() if v is not None})
            rid = run_id(params, settings)
            if rid in seen:
                continue
            seen.add(rid)
            ts_dir = str(Path(output_dir) / "timeseries" / rid) if (self.save_timeseries and output_dir) else None
            tasks.append({"run_id": rid, "index": i, "system": self.system, "parameters": params,
                          "factors": point, "record": self.record, "kpi": self.kpi, "run": dict(self.run),
                          "output_dir": ts_dir})
        return tasks


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items() if x is not None) + " }"
    raise SweepError(f"cannot write {v!r} to TOML")


def write_sweep(sweep: Sweep, path: str | os.PathLike) -> Path:
    """Write a sweep as a sweep file (the system path absolute; read it back with :func:`read_sweep`)."""
    lines = [f"name = {_toml_value(sweep.name)}", f"system = {_toml_value(sweep.system)}"]
    if sweep.kpi:
        lines.append(f"kpi = {_toml_value(sweep.kpi)}")
    if sweep.record:
        lines.append("record = [\n" + "".join(f"  {_toml_value(r)},\n" for r in sweep.record) + "]")
    if sweep.save_timeseries:
        lines.append("save_timeseries = true")
    if sweep.output:
        lines.append(f"output = {_toml_value(sweep.output)}")
    lines += ["", "[run]"] + [f"{k} = {_toml_value(v)}" for k, v in sweep.run.items() if v is not None]
    lines += ["", "[parameters]"] + [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in sweep.parameters.items()]
    lines += ["", "[design]", f"kind = {_toml_value(sweep.design)}"]
    if sweep.samples:
        lines.append(f"samples = {sweep.samples}")
    if sweep.seed is not None:
        lines.append(f"seed = {int(sweep.seed)}")
    lines.append(f"centre = {_toml_value(sweep.centre)}")
    lines += ["", "[factors]"]
    for f in sweep.factors:
        d = {"values": f.values, "distribution": f.distribution, "low": f.low, "high": f.high, "mean": f.mean,
             "std": f.std, "relative": f.relative or None}
        lines.append(f"{json.dumps(f.name)} = {_toml_value(d)}")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def read_sweep(path: str | os.PathLike) -> Sweep:
    """Read a sweep file (TOML); paths in it are relative to its folder."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise SweepError(f"no sweep file {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: {e}") from None
    try:
        return Sweep.from_dict(data, base_dir=path.resolve().parent, source=str(path.resolve()))
    except SweepError as e:
        raise SweepError(f"{path}: {e}") from None


def _canonical(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return value


def run_id(parameters: Mapping, settings: Mapping | None = None) -> str:
    """The stable id of a run: SHA-256 (16 hex digits) of its parameters and the run settings."""
    text = json.dumps({"parameters": _canonical(dict(parameters)), "settings": _canonical(dict(settings or {}))},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------- one run (on a worker)
def final_values(table: Mapping[str, np.ndarray]) -> dict:
    """A generic KPI function: the last, minimum and maximum value of every column."""
    out = {}
    for name, values in table.items():
        if name == "time":
            out["end_time"] = float(values[-1])
            continue
        a = np.asarray(values, dtype=float)
        out[name] = {"final": float(a[-1]), "min": float(np.min(a)), "max": float(np.max(a))}
    return out


#: the built-in KPI functions (a sweep file's kpi: these, a cosim.kpis entry point or PATH.py:FUNCTION)
KPI_BUILTINS = {"final_values": final_values, "cosim.sweep:final_values": final_values}


def flatten(d: Mapping, prefix: str = "") -> dict:
    """Nested dicts -> ``a.b`` keys; numpy scalars -> Python; non-finite floats -> None; lists -> JSON."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
            continue
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        elif isinstance(v, (list, tuple, np.ndarray)):
            v = json.dumps(_canonical(list(np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)))
        elif v is not None and not isinstance(v, (bool, int, float, str)):
            v = str(v)
        out[key] = v
    return out


def _error_text(e: BaseException) -> str:
    text = f"{type(e).__name__}: {e}"
    return text if len(text) <= 2000 else text[:2000] + " ..."


def execute_run(task: Mapping) -> dict:
    """Run one task of :meth:`Sweep.tasks` and return its row (never raises for a failed run)."""
    from .error_estimate import estimate_columns
    from .execution import run as cosim_run
    t0 = _time.perf_counter()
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
            row["error"] = _error_text(result.error) if result.error is not None else "failed"
        elif result.status == STATUS_INTERRUPTED:
            row["status"] = STATUS_INTERRUPTED
            row["error"] = f"interrupted by {result.info.get('signal', 'a signal')} at t = {result.end_time:g} s"
        else:
            if task.get("kpi"):
                table = result.table.to_dict() if result.table is not None else {}
                values = load_plugin(task["kpi"], KPI_GROUP, builtins=KPI_BUILTINS, key="kpi")(table)
                if not isinstance(values, Mapping):
                    raise SweepError(f"the KPI function {task['kpi']} returned {type(values).__name__}, not a dict")
                kpis = flatten(values)
            kpis.update(estimate_columns(result.info))          # [run] estimate_error = true
            row["status"] = STATUS_OK
    except Exception as e:      # a failed run is a result, never an exception of the task
        row["error"] = _error_text(e)
        kpis = {}
    row["wall_time_s"] = _time.perf_counter() - t0
    return _assemble(row, task, kpis)


def _assemble(row: dict, task: Mapping, kpis: Mapping) -> dict:
    out = dict(row)
    for k, v in (task.get("factors") or {}).items():
        out[k] = v if v is not None else task["parameters"].get(k)
    for k, v in kpis.items():
        out[k if k not in out else f"kpi.{k}"] = v
    return out


def failed_row(task: Mapping, error: str) -> dict:
    row = {"run_id": task["run_id"], "index": int(task["index"]), "status": STATUS_FAILED, "error": error,
           "end_time": None, "steps": None, "wall_time_s": None, "worker": None}
    return _assemble(row, task, {})


# ---------------------------------------------------------------------------- the results table
class ResultStore:
    """The results folder: ``parts/*.parquet`` (one per result, written atomically as results
    arrive) and ``results.parquet`` (the compacted table). :meth:`table` reads both, one row per
    run id (the last written wins)."""

    def __init__(self, folder: str | os.PathLike, compact_every: int = 256):
        self.folder = Path(folder)
        self.parts = self.folder / "parts"
        self.path = self.folder / "results.parquet"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.compact_every = compact_every
        self._written = 0

    def append(self, row: Mapping) -> Path:
        import pyarrow as pa
        final = write_parquet_atomic(pa.Table.from_pylist([dict(row)]),
                                     self.parts / f"{_time.time_ns():020d}-{row['run_id']}.parquet")
        self._written += 1
        if self.compact_every and self._written % self.compact_every == 0:
            self.compact()
        return final

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("*.parquet"))

    def table(self, files: Sequence[Path] | None = None):
        """The results as a ``pyarrow.Table``, one row per run id, in the sweep's order (``index``)."""
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.parquet as pq
        tables = []
        if self.path.is_file():
            tables.append(pq.read_table(self.path))
        for f in (self._part_files() if files is None else files):
            tables.append(pq.read_table(f))
        if not tables:
            return pa.table({c: pa.array([], pa.string() if c in ("run_id", "status", "error", "worker") else pa.float64())
                             for c in BASE_COLUMNS})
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
        return self.table().to_pylist()

    def done(self, include_failed: bool = True) -> dict[str, str]:
        """``{run_id: status}`` of the runs in the table (with ``include_failed=False`` only ok ones)."""
        t = self.table()
        out = dict(zip(t.column("run_id").to_pylist(), t.column("status").to_pylist()))
        return out if include_failed else {k: v for k, v in out.items() if v == STATUS_OK}

    def compact(self) -> Path:
        """Merge the parts into ``results.parquet`` (atomically) and remove them."""
        files = self._part_files()
        if not files and self.path.is_file():
            return self.path
        write_parquet_atomic(self.table(files), self.path)
        for f in files:
            f.unlink(missing_ok=True)
        return self.path


# ---------------------------------------------------------------------------- the driver
@dataclass
class SweepReport:
    """What a call of :func:`run_sweep` did."""

    output: Path
    total: int              # distinct runs of the sweep
    skipped: int            # already in the table at the start
    computed: int           # results received in this call
    ok: int                 # runs ok in the table at the end
    failed: int             # runs failed in the table at the end
    wall_time_s: float
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        return self.ok + self.failed == self.total

    def __str__(self) -> str:
        s = (f"{self.ok + self.failed}/{self.total} runs in {self.output / 'results.parquet'}: {self.ok} ok, "
             f"{self.failed} failed ({self.computed} run now, {self.skipped} already done; {self.wall_time_s:.1f} s)")
        missing = self.total - self.ok - self.failed
        return s + ("; interrupted: run again to resume" if self.interrupted else
                    f"; {missing} stopped by a signal on their worker: run again to resume" if missing else "")


def make_client(scheduler: str | None = None, workers: int | None = None, allowed_failures: int = 1):
    """A ``dask.distributed.Client``: on ``scheduler`` (``tcp://HOST:PORT``) when given, else on a
    new ``LocalCluster`` of ``workers`` single-threaded processes on the loopback interface.
    Returns ``(client, cluster or None)``."""
    import dask
    from dask.distributed import Client, LocalCluster
    if scheduler:
        client = Client(scheduler)
        try:
            af = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures)
            if af != allowed_failures:
                log.warning("the scheduler has allowed-failures = %s (a run whose worker dies is retried %s "
                            "times); start it with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=%s for %s",
                            af, af, allowed_failures, allowed_failures)
        except Exception:   # the scheduler may refuse run_on_scheduler
            pass
        return client, None
    with dask.config.set({"distributed.scheduler.allowed-failures": int(allowed_failures),
                          # one task per worker thread: only the run in progress is blamed when a worker dies
                          "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=int(workers or os.cpu_count() or 1), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        client = Client(cluster)
    return client, cluster


def _preflight(sweep: Sweep, tasks: Sequence[Mapping]) -> None:
    """Check the system and the parameters of the first run once, before anything is submitted."""
    from .system import check_system, read_ssp
    if not tasks:
        return
    system = read_ssp(sweep.system)
    rep = check_system(system, overrides=dict(tasks[0]["parameters"]), base_step=sweep.run.get("step_size"))
    rep.raise_if_errors()
    if sweep.kpi:
        load_plugin(sweep.kpi, KPI_GROUP, builtins=KPI_BUILTINS, source=sweep.source, key="kpi")


def default_output(sweep: Sweep) -> Path:
    return Path(sweep.output) if sweep.output else Path("results") / f"sweep-{sweep.name}"


def run_sweep(sweep: Sweep | str | os.PathLike, output: str | os.PathLike | None = None, *,
              scheduler: str | None = None, workers: int | None = None, client=None,
              retry_failed: bool = False, progress: bool = True, allowed_failures: int = 1,
              on_result: Callable[[dict], None] | None = None) -> SweepReport:
    """Run the runs of ``sweep`` that are not in the results table yet and append their rows.

    ``client``: an existing ``dask.distributed.Client`` (else one is made by :func:`make_client`
    from ``scheduler``/``workers`` and closed at the end). ``retry_failed``: run again the runs
    recorded as failed. ``on_result(row)`` is called after each row is written. On
    ``KeyboardInterrupt`` (SIGTERM and SIGHUP too: :class:`SweepInterrupted`) the runs in flight are
    cancelled, the table is compacted and the interrupt is raised again (a later call resumes). A
    run stopped by a signal on its worker (status ``interrupted``) is submitted once more, then left
    to a later call; it is never a row.
    """
    with stop_on_signals():
        if not isinstance(sweep, Sweep):
            sweep = read_sweep(sweep)
        out = Path(output) if output is not None else default_output(sweep)
        out.mkdir(parents=True, exist_ok=True)
        store = ResultStore(out)
        for f in remove_stale_temporaries(store.parts) + remove_stale_temporaries(out):
            log.info("removed %s, left by a sweep that did not finish", f)
        tasks = sweep.tasks(out)
        (out / "sweep.json").write_text(json.dumps({
            "name": sweep.name, "source": sweep.source, "settings": _canonical(sweep.settings()),
            "parameters": _canonical(sweep.parameters), "design": sweep.design, "samples": sweep.samples,
            "seed": sweep.seed, "factors": [f.__dict__ for f in sweep.factors],
            "runs": [{"run_id": t["run_id"], "index": t["index"], "factors": _canonical(t["factors"])} for t in tasks],
        }, indent=1, default=str) + "\n")
        done = store.done(include_failed=not retry_failed)
        pending = [t for t in tasks if t["run_id"] not in done]
        skipped = len(tasks) - len(pending)
        t0 = _time.perf_counter()
        computed = 0
        interrupted = False
        if pending:
            _preflight(sweep, pending)
            own = client is None
            cluster = None
            if own:
                client, cluster = make_client(scheduler, workers, allowed_failures)
            bar = _Bar(len(tasks), skipped, progress, store)
            futures = []
            try:
                from dask.distributed import as_completed
                session = uuid.uuid4().hex[:8]
                by_key = {}

                def submit(t, attempt=""):
                    f = client.submit(execute_run, t, key=f"run-{t['run_id']}-{session}{attempt}", pure=False, retries=1)
                    by_key[f.key] = t
                    futures.append(f)
                    return f

                queue = as_completed([submit(t) for t in pending])
                for f in queue:
                    t = by_key[f.key]
                    row = _row_of(f, t)
                    if row is None:
                        # it had finished, but its result was lost with its worker before it was read:
                        # the scheduler computes it again elsewhere; wait for it again
                        queue.add(f)
                        continue
                    f.release()
                    if row["status"] == STATUS_INTERRUPTED:     # not a result: once more, else a later call
                        log.warning("run %s: %s", t["run_id"], row["error"])
                        if not f.key.endswith("-again"):
                            queue.add(submit(t, "-again"))
                        continue
                    store.append(row)
                    computed += 1
                    bar.update(row["status"])
                    if on_result is not None:
                        on_result(row)
            except KeyboardInterrupt:
                interrupted = True
                raise
            finally:
                if interrupted or computed < len(pending):
                    try:
                        client.cancel(futures)
                    except Exception:
                        pass
                bar.close()
                if own:
                    client.close()
                    if cluster is not None:
                        cluster.close()
                store.compact()
        else:
            store.compact()
        return _write_report(store, out, tasks, skipped, computed, t0, interrupted)


def _row_of(future, task: Mapping) -> dict | None:
    """The result row of a future that ``as_completed`` returned: its run's row; a failed row for
    a task that failed (its worker died ``allowed-failures + 1`` times: ``KilledWorker``) or was
    cancelled; None when it is not done after all (a result lost with its worker is being
    computed again)."""
    if future.status == "finished":
        try:
            return future.result()
        except Exception:              # lost, failed or cancelled between the status and the read
            pass
    if future.status not in ("error", "cancelled"):
        return None
    try:
        exc = future.exception()
    except Exception as e:             # cancelled, lost scheduler
        exc = e
    return failed_row(task, "worker died or task failed: " + _error_text(exc))


def _write_report(store: ResultStore, out: Path, tasks, skipped, computed, t0, interrupted) -> SweepReport:
    wanted = {t["run_id"] for t in tasks}
    done = {k: v for k, v in store.done().items() if k in wanted}
    ok = sum(1 for v in done.values() if v == STATUS_OK)
    rep = SweepReport(out, len(tasks), skipped, computed, ok, len(done) - ok, _time.perf_counter() - t0, interrupted)
    return rep


class _Bar:
    """tqdm progress bar: runs done (with ok/failed counts) and the time left."""

    def __init__(self, total: int, initial: int, enabled: bool, store: ResultStore):
        done = store.done()
        self.ok = sum(1 for v in done.values() if v == STATUS_OK)
        self.failed = sum(1 for v in done.values() if v != STATUS_OK)
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit="run", desc="sweep", file=sys.stderr,
                            dynamic_ncols=True, smoothing=0.1)
            self.bar.set_postfix(ok=self.ok, failed=self.failed)

    def update(self, status: str) -> None:
        if status == STATUS_OK:
            self.ok += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.set_postfix(ok=self.ok, failed=self.failed, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------------- CLI
def add_sweep_parser(subparsers) -> argparse.ArgumentParser:
    """The ``sweep`` subcommand (``cosim sweep FILE ...``)."""
    p = subparsers.add_parser("sweep", help="run a parameter sweep (TOML file) on a local pool or a Dask cluster",
                              description="Run the runs of a sweep file that are not in its results table yet "
                                          "(docs/sweeps.md). Results: OUTPUT/results.parquet.")
    p.add_argument("sweep_file", type=Path, metavar="FILE", help="the sweep file (TOML)")
    p.add_argument("--output", "-o", type=Path, metavar="DIR",
                   help="results folder (default: the file's output, else results/sweep-<name>/)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="the Dask scheduler of a cluster (default: a local cluster of --workers processes)")
    p.add_argument("--workers", "-j", type=int, metavar="N", help="local worker processes (default: the CPU count)")
    p.add_argument("--retry-failed", action="store_true", help="run the runs recorded as failed again")
    p.add_argument("--dry-run", action="store_true", help="print the runs (done and to do) and stop")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_sweep_command)
    return p


def run_sweep_command(args) -> int:
    """``cosim sweep``: 0 when every run of the sweep is in the table (ok or failed), 1 on an
    error of the sweep file or system, 128 + the signal when interrupted (SIGINT 130, SIGTERM 143,
    SIGHUP 129), 75 (EX_TEMPFAIL) when runs stopped by a signal on their workers are left to do."""
    logging.getLogger("distributed").setLevel(logging.WARNING)   # not the cluster's start/stop chatter
    # the local workers start as `python -c ...`: not with the working directory first on their sys.path
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        sweep = read_sweep(args.sweep_file)
        out = args.output or default_output(sweep)
        if args.dry_run:
            tasks = sweep.tasks(out)
            done = ResultStore(out).done() if (Path(out) / "parts").exists() or (Path(out) / "results.parquet").exists() else {}
            print(f"{sweep.name}: {len(tasks)} runs ({sweep.design}), {sum(t['run_id'] in done for t in tasks)} done, "
                  f"results in {out}")
            for t in tasks:
                state = done.get(t["run_id"], "todo")
                print(f"  {t['index']:5d} {t['run_id']} {state:6s} " +
                      " ".join(f"{k}={v!r}" for k, v in t["factors"].items()))
            return 0
        rep = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                        retry_failed=args.retry_failed, progress=not args.no_progress)
    except KeyboardInterrupt as e:
        print(f"cosim sweep: {e if isinstance(e, SweepInterrupted) else 'interrupted'}; the finished runs are in "
              "the table, run the same command to resume", file=sys.stderr)
        return getattr(e, "exit_status", 130)
    except (SweepError, OSError, CosimError) as e:
        print(f"cosim sweep: error: {e}", file=sys.stderr)
        return 1
    print(rep)
    return 0 if rep.complete else 75


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cosim.sweep FILE ...`` (the same as ``cosim sweep``)."""
    parser = argparse.ArgumentParser(prog="cosim")
    sub = parser.add_subparsers(dest="command", required=True)
    add_sweep_parser(sub)
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s: %(message)s")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
