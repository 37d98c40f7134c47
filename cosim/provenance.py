"""What ``run.json`` says: how the run went and what produced it.

``run_record(record, end_time)`` (of the run's :class:`cosim.run_state.RunRecord`) is the whole
record (status, error, times and where they came from, every run setting with its origin
(``settings``), the warnings of plain exchange (``accuracy_warnings``), the warnings logged
while the FMUs were initialized (``initialization_warnings``), the ``error_estimate`` of
``--estimate-error``, tolerances, algorithm, engine, signal, ..., ``files``: what the run wrote
into its folder) with its ``provenance`` entry, ``provenance(system, descriptions)``:
``{"packages": {...}, "fmus": {component: {...}}}``, the versions of Python, numpy, scipy, fmpy,
pyarrow, lxml and this project (``wetclutch-cosim``; ``None`` for one that is not installed), and
per component the FMU file, its ``guid``, FMI version and model name and the sha256 of the
``.fmu`` file as it was when the run was prepared (None for a component whose FMU was not
loaded), so a result can be traced to the exact archive that made it.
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

from .output.result_files import written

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


def settings_record(rec) -> dict:
    """``{setting: {"value": ..., "origin": ...}}``: every run setting (:mod:`cosim.run_settings`) and
    the experiment's start, stop and base step [s] (:mod:`cosim.experiment`), each with its origin."""
    out = rec.settings.record()
    exp = rec.experiment
    if exp is not None:
        for key, name in (("start_time", "start"), ("stop_time", "stop"), ("base_step", "step")):
            out[key] = {"value": getattr(exp, name), "origin": exp.origins[name]}
    return out


def run_record(rec, end_time: float | None = None) -> dict:
    """The content of ``run.json`` for the run record ``rec`` (:class:`cosim.run_state.RunRecord`;
    see docs/cosim.md)."""
    rep = rec.check
    e = rec.error
    v = rec.settings.values
    alg = rec.algorithm
    report = alg.report() if alg is not None else {}
    recorder = rec.recorder
    return {
        "status": rec.status,
        "system": rec.system.name,
        "source": str(rec.system.source_file) if rec.system.source_file else None,
        "algorithm": v["algorithm"],
        "algorithm_options": {k: x for k, x in alg.option_values.items() if k not in v},
        "engine": rec.engine,
        "engine_note": rec.engine_note,
        "order": report.get("order"),
        "extrapolation": v["extrapolation"],
        "feedthrough": v["feedthrough"],
        "feedthrough_tolerance": v["feedthrough_tolerance"],
        "feedthrough_sweeps_made": report.get("feedthrough_sweeps_made"),
        "signal": rec.signal if rec.status == "interrupted" else None,
        "start_time": rec.start_time,
        "stop_time": rec.stop_time,
        "experiment_origins": rec.experiment.origins if rec.experiment is not None else None,
        "settings": settings_record(rec),
        "accuracy_warnings": rec.accuracy_warnings,
        "error_estimate": rec.error_estimate,
        "tolerances": {name: {"tolerance": tol, "origin": origin} for name, (tol, origin) in rec.tolerances.items()},
        "end_time": end_time,
        "base_step": rec.base_step,
        "steps": rec.step,
        "step_multiples": rec.multiples,
        "record_every": rec.record_every,
        "rows": recorder.rows if recorder is not None else 0,
        "initialization": rec.initialization,
        "initialization_iterations": rec.init_iterations,
        "initialization_warnings": list(rec.initialization_warnings),
        "wall_time_s": rec.wall_time_s,
        "unit_conversions": [str(n) for n in rep.notes] if rep is not None else [],
        "warnings": [str(w) for w in rep.warnings] if rep is not None else [],
        "parameters": {k: str(v) for k, v in rec.parameters.items()},
        "terminated_by": rec.terminated_by,
        "algorithm_statistics": report.get("statistics"),
        "isolated": rec.isolated,
        "interfaces": rec.interfaces,
        **_component_records(rec.components),
        "error": None if e is None else {"message": str(e), "type": type(e).__name__,
                                          "component": e.component, "variable": e.variable, "time": e.time},
        "units": recorder.units if recorder is not None else {},
        "files": written(rec.output_dir) if rec.output_dir is not None else [],   # the manifest (result_files)
        "provenance": rec.provenance or provenance(rec.system, rep.descriptions if rep is not None else {}),
    }


def _component_records(components) -> dict:
    """What each component's slave keeps (its ``record()``, :attr:`ComponentRecord.statistics`),
    filed under its interface: ``model_exchange`` (solver, statistics, event log) and
    ``co_simulation`` (an FMI 3.0 FMU's events in event mode)."""
    out: dict = {"model_exchange": {}, "co_simulation": {}}
    for c in components:
        record = c.statistics() if c.statistics is not None else None
        if record is not None:
            key = "model_exchange" if c.interface == "ModelExchange" else "co_simulation"
            out[key][c.name] = record
    return out
