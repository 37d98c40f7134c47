"""What ``run.json`` says: how the run went and what produced it.

``run_record(execution, end_time)`` is the whole record (status, error, times and where they came
from, every run setting with its origin (``settings``), the warnings of plain exchange
(``accuracy_warnings``), the warnings logged while the FMUs were initialized
(``initialization_warnings``), the ``error_estimate`` of ``--estimate-error``, tolerances, algorithm,
engine, signal, ..., ``files``: what the run wrote into its folder) with its ``provenance`` entry,
``provenance(system, descriptions)``: ``{"packages": {...}, "fmus": {component: {...}}}``, the
versions of Python, numpy, scipy, fmpy, pyarrow, lxml and this project
(``wetclutch-cosim``; ``None`` for one that is not installed), and per component the FMU file,
its ``guid``, FMI version and model name and the sha256 of the ``.fmu`` file as it was when the run was prepared
(None for a component whose FMU was not loaded), so a result can be traced to the exact archive
that made it.
"""
from __future__ import annotations

import functools
import hashlib
import os
import platform
import stat
from importlib import metadata
from pathlib import Path
from typing import Mapping

from .results.result_files import written

__all__ = ["run_record", "settings_record", "provenance", "package_versions", "sha256_of"]

#: the distributions whose versions are recorded (besides Python itself)
PACKAGES = ("numpy", "scipy", "fmpy", "pyarrow", "lxml")
#: this project's distribution name (see pyproject.toml)
PROJECT = "wetclutch-cosim"


def package_versions() -> dict[str, str | None]:
    """``{"python": "3.11.x", "numpy": ..., ..., "wetclutch-cosim": ...}``; None where not installed.
    Read once per process (importlib.metadata takes about 8 ms; the versions do not change while
    a process runs, its imported modules stay what they are)."""
    return dict(_installed_versions())


@functools.lru_cache(maxsize=1)
def _installed_versions() -> tuple[tuple[str, str | None], ...]:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES + (PROJECT,):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return tuple(out.items())


def sha256_of(path: str | Path, chunk: int = 1 << 20) -> str | None:
    """The hex sha256 of a regular file, read in ``chunk`` bytes; None for anything else (a FIFO or
    a device is never read: opened without blocking, checked with fstat)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        h = hashlib.sha256()
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def provenance(system, descriptions: Mapping) -> dict:
    """``run.json``'s ``provenance`` entry (see the module docstring)."""
    fmus = {}
    for comp in system.components:
        d = descriptions.get(comp.name)
        path = Path(d.path) if d is not None else comp.path
        try:
            digest = sha256_of(path) if d is not None else None     # only an FMU that was loaded
        except OSError as e:
            digest = f"unreadable: {e.strerror or e}"
        fmus[comp.name] = {"path": str(path), "guid": d.guid if d is not None else None,
                           "fmi_version": d.fmi_version if d is not None else None,
                           "model_name": d.model_name if d is not None else None, "sha256": digest}
    return {"packages": package_versions(), "fmus": fmus}


def settings_record(ex) -> dict:
    """``{setting: {"value": ..., "origin": ...}}``: every run setting (:mod:`cosim.run_settings`) and
    the experiment's start, stop and base step [s] (:mod:`cosim.experiment`), each with its origin."""
    out = ex.settings.record()
    exp = ex.experiment
    if exp is not None:
        for key, name in (("start_time", "start"), ("stop_time", "stop"), ("base_step", "step")):
            out[key] = {"value": getattr(exp, name), "origin": exp.origins[name]}
    return out


def run_record(ex, end_time: float | None = None) -> dict:
    """The content of ``run.json`` for the :class:`cosim.execution.Execution` ``ex`` (see docs/cosim.md)."""
    rep = ex.check
    e = ex.error
    v = ex.settings.values
    alg = ex.algorithm
    return {
        "status": ex.status,
        "system": ex.system.name,
        "source": str(ex.system.source_file) if ex.system.source_file else None,
        "algorithm": ex.algorithm_name,
        "algorithm_options": {k: x for k, x in alg.option_values.items() if k not in v},
        "engine": ex.engine,
        "engine_note": ex.engine_note,
        "order": ex.order,
        "extrapolation": v["extrapolation"],
        "feedthrough": v["feedthrough"],
        "feedthrough_tolerance": v["feedthrough_tolerance"],
        "feedthrough_sweeps_made": getattr(getattr(alg, "refresh", None), "sweeps", None),
        "signal": ex.stop_request.name if ex.status == "interrupted" else None,
        "start_time": getattr(ex, "t0", None),
        "stop_time": getattr(ex, "stop", None),
        "experiment_origins": ex.experiment.origins if ex.experiment is not None else None,
        "settings": settings_record(ex),
        "accuracy_warnings": getattr(ex, "accuracy_warnings", []),
        "error_estimate": getattr(ex, "error_estimate", None),
        "tolerances": {name: {"tolerance": tol, "origin": origin} for name, (tol, origin) in ex.tolerances.items()},
        "end_time": end_time,
        "base_step": getattr(ex, "h", None),
        "steps": ex.k,
        "step_multiples": getattr(ex, "multiples", None),
        "record_every": ex.record_every,
        "rows": ex.recorder.rows if ex.recorder is not None else 0,
        "initialization": ex.initialization,
        "initialization_iterations": ex.init_iterations,
        "initialization_warnings": list(getattr(ex, "initialization_warnings", [])),
        "wall_time_s": ex.wall_time_s,
        "unit_conversions": [str(n) for n in rep.notes] if rep is not None else [],
        "warnings": [str(w) for w in rep.warnings] if rep is not None else [],
        "parameters": {k: str(v) for k, v in ex.parameters.items()},
        "terminated_by": getattr(ex, "terminated_by", None),
        "algorithm_statistics": ex.algorithm.statistics() if ex.algorithm is not None else None,
        "isolated": getattr(ex.slave_factory, "isolated", {}),
        "interfaces": getattr(ex.slave_factory, "interfaces", {}),
        **_slave_records(ex.slaves),
        "error": None if e is None else {"message": str(e), "type": type(e).__name__,
                                          "component": e.component, "variable": e.variable, "time": e.time},
        "units": ex.recorder.units if ex.recorder is not None else {},
        "files": written(ex.output_dir) if ex.output_dir is not None else [],   # the manifest (result_files)
        "provenance": ex.provenance or provenance(ex.system, rep.descriptions if rep is not None else {}),
    }


def _slave_records(slaves) -> dict:
    """What each slave's ``record()`` keeps, filed under its interface (``capabilities.interface``):
    ``model_exchange`` (solver, statistics, event log) and ``co_simulation`` (an FMI 3.0 FMU's
    events in event mode)."""
    out: dict = {"model_exchange": {}, "co_simulation": {}}
    for s in slaves:
        record = s.record()
        if record is not None:
            key = "model_exchange" if s.capabilities.interface == "ModelExchange" else "co_simulation"
            out[key][s.name] = record
    return out
