"""Checked values of a ``SystemStructure.ssd`` (the reading side of :mod:`cosim.ssp.ssp_read`).

* numbers: finite (``INF``, ``nan`` and non-numbers are a :class:`SystemStructureError` naming the
  file, the element and the attribute); experiment times [s] >= 0 and a stop time after the start
  time; step sizes (``baseStepSize``, ``stepSize``, ``osp:StepSizeHint``) [s] > 0;
* this master's component annotation (``org.wetclutch.cosim``): ``wc:Isolation process timeout``
  (a time-out [s] > 0 and at most :data:`MAX_TIMEOUT`) and ``wc:Solver tolerance``;
* sources inside an ``.ssp`` archive: an FMU or ``.ssv`` source that resolves outside the
  extracted archive is refused (:func:`check_inside`).
"""
from __future__ import annotations

import math
from pathlib import Path

from ..errors import SystemStructureError, UnsafeInputError
from .ssp_names import NS, OSP_ANNOTATION
from .system_model import Component, SystemStructure

#: the longest time-out of an FMI call of an isolated FMU [s] (about 11.6 days; wc:Isolation timeout,
#: --step-timeout): a longer one overflows the operating system's timers
MAX_TIMEOUT = 1e6


__all__ = ["float_attr", "seconds_attr", "check_inside", "read_isolation", "read_solver", "read_experiment"]


def float_attr(el, name: str, where: str) -> float | None:
    """The attribute ``name`` of ``el`` as a finite float (None if absent)."""
    v = el.get(name)
    if v is None:
        return None
    try:
        x = float(v)
    except ValueError:
        raise SystemStructureError(f"{where}: attribute {name}={v!r} is not a number") from None
    if not math.isfinite(x):
        raise SystemStructureError(f"{where}: attribute {name}={v!r} is not a finite number")
    return x


def check_inside(archive: tuple[Path, Path] | None, target: Path, what: str, source: str,
                  component: str | None) -> None:
    """Refuse ``target`` (the resolved ``source`` of ``what``) outside the extracted archive
    ``archive`` = (the .ssp, its extraction folder); None: no archive, nothing refused."""
    if archive is None:
        return
    ssp, root = archive
    if root != target and root not in target.parents:
        raise UnsafeInputError(f"{ssp}: {what}: source {source!r} resolves to {target}, outside the archive; "
                               f"refused (an .ssp archive may load only the files it holds; "
                               f"--allow-external-sources / allow_external_sources=True permits it)", component)


def seconds_attr(el, name: str, where: str, positive: bool = False) -> float | None:
    """A time or step size attribute [s]: a finite number (``positive``: > 0, for step sizes; a time
    may be negative, as FMI allows a negative startTime), or None if absent."""
    v = float_attr(el, name, where)
    if v is not None and not (math.isfinite(v) and (v > 0 or not positive)):
        raise SystemStructureError(f"{where}: attribute {name}={el.get(name)!r} must be a "
                                   f"{'positive ' if positive else ''}finite number of seconds")
    return v


def read_solver(ann, comp: Component, ssd: Path) -> None:
    """``<wc:Solver tolerance="1e-6"/>`` in an org.wetclutch.cosim annotation: the relative tolerance
    given to the FMU in fmi2SetupExperiment."""
    el = ann.find("wc:Solver", NS)
    if el is None:
        return
    where = f"{ssd}: component '{comp.name}' wc:Solver"
    tol = float_attr(el, "tolerance", where)
    if tol is not None and not (tol > 0 and math.isfinite(tol)):
        raise SystemStructureError(f"{where}: tolerance={el.get('tolerance')!r} must be a positive finite number",
                                   comp.name)
    comp.tolerance = tol


def read_isolation(ann, comp: Component, ssd: Path) -> None:
    """``<wc:Isolation process="true|false" timeout="seconds"/>`` in an org.wetclutch.cosim annotation."""
    iso = ann.find("wc:Isolation", NS)
    if iso is None:
        return
    where = f"{ssd}: component '{comp.name}' wc:Isolation"
    process = iso.get("process")
    if process is not None:
        if process.strip().lower() not in ("true", "false", "1", "0"):
            raise SystemStructureError(f"{where}: process={process!r} is not true or false", comp.name)
        comp.isolate = process.strip().lower() in ("true", "1")
    timeout = float_attr(iso, "timeout", where)
    if timeout is not None:
        if not 0 < timeout <= MAX_TIMEOUT:
            raise SystemStructureError(f"{where}: timeout={iso.get('timeout')!r} must be a positive number of "
                                       f"seconds, at most {MAX_TIMEOUT:g}", comp.name)
        comp.step_timeout = timeout


def read_experiment(root, sys_el, system: SystemStructure, ssd: Path) -> None:
    """``ssd:DefaultExperiment startTime stopTime`` and the base step (``osp:FixedStepAlgorithm
    baseStepSize``, else ``ssd:FixedStepMaster stepSize``) into ``system``."""
    de = root.find("ssd:DefaultExperiment", NS)
    if de is not None:
        system.start_time = seconds_attr(de, "startTime", f"{ssd}: DefaultExperiment")
        system.stop_time = seconds_attr(de, "stopTime", f"{ssd}: DefaultExperiment")
        if system.stop_time is not None and not system.stop_time > (system.start_time or 0.0):
            raise SystemStructureError(f"{ssd}: DefaultExperiment: stopTime={de.get('stopTime')!r} is not after "
                                       f"startTime={de.get('startTime') or '0'!r}")
        for ann in de.findall("ssd:Annotations/ssc:Annotation", NS):
            if ann.get("type") == OSP_ANNOTATION:
                fs = ann.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
                if fs is not None:
                    system.base_step = seconds_attr(fs, "baseStepSize", f"{ssd}: osp:FixedStepAlgorithm",
                                                    positive=True)
    if system.base_step is None:
        fsm = sys_el.find("ssd:SimulationInformation/ssd:FixedStepMaster", NS)
        if fsm is not None:
            system.base_step = seconds_attr(fsm, "stepSize", f"{ssd}: FixedStepMaster", positive=True)
